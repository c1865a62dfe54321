// The procedural ground's generators, the WGSL twin of systems/src/surface.rs
// (keep the two in step; tests/surface_bake.rs compares them): u32 hashing
// and f32 arithmetic only, so that every machine paints the same world.
// Prepended to the bake (surface_bake.wgsl) and to the ground shader.

// A body's generator: `SurfaceUniform`'s first three fields in
// systems/src/frame.rs.
struct Generator {
    // The generator (0 none, 1 Terran, 2 Desert, 3 Cratered, 4 Hazy; plus 8
    // where a picture paints the albedo), its seed, the bake's cube faces in
    // texels a side, the bake's mip levels.
    kind: vec4<u32>,
    // Threshold of the large-scale field, sine of the ice's latitude,
    // craters or contrast, the hills' slope.
    params: vec4<f32>,
    // Hazy's mean albedo, linear RGB; the body's radius (m) in w.
    colour: vec4<f32>,
}

const BASE_FREQUENCY: f32 = 2.0;
const MAX_OCTAVES: u32 = 16u;
const RELIEF_OCTAVES: u32 = 24u;
const ICE_EDGE_JITTER: f32 = 0.03;
const TERRAN_RELIEF_M: f32 = 8000.0;
const DESERT_RELIEF_M: f32 = 6000.0;
const HAZY_RELIEF_M: f32 = 2000.0;
const CRATER_DEPTH_PER_CELL: f32 = 0.1;
const MAX_CRATER_DEPTH_M: f32 = 4000.0;
const CRATER_LEVELS: u32 = 11u;
const FRESH_LEVEL: f32 = 4.0;
const MAX_HILL_M: f32 = 300.0;
const TONE_CONTRAST: f32 = 0.25;

const DEEP_SEA: vec3<f32> = vec3<f32>(0.02, 0.04, 0.09);
const SHALLOW_SEA: vec3<f32> = vec3<f32>(0.04, 0.09, 0.14);
const FOREST: vec3<f32> = vec3<f32>(0.06, 0.11, 0.04);
const GRASSLAND: vec3<f32> = vec3<f32>(0.14, 0.17, 0.07);
const SAND: vec3<f32> = vec3<f32>(0.38, 0.30, 0.19);
const ICE: vec3<f32> = vec3<f32>(0.75, 0.78, 0.82);
const MARS_BRIGHT: vec3<f32> = vec3<f32>(0.40, 0.19, 0.08);
const MARS_DARK: vec3<f32> = vec3<f32>(0.16, 0.09, 0.05);
const MARS_CAP: vec3<f32> = vec3<f32>(0.70, 0.66, 0.62);
const HIGHLANDS: vec3<f32> = vec3<f32>(0.16, 0.15, 0.14);
const MARIA: vec3<f32> = vec3<f32>(0.07, 0.065, 0.06);

// Jarzynski and Olano's pcg3d; u32 arithmetic wraps in WGSL as in the
// reference's wrapping_* calls.
fn pcg3d(seed: vec3<u32>) -> vec3<u32> {
    var v = seed * 1664525u + 1013904223u;
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v ^= v >> vec3<u32>(16u);
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    return v;
}

fn unit_float(h: u32) -> f32 {
    return f32(h >> 8u) / 16777216.0;
}

// The dot product of `f` with one of Perlin's twelve cube-edge gradients
// (four repeated), picked by the hash's top four bits: his reference
// `grad`, the same set and order as the CPU's table, without a table.
fn gradient_dot(hash: u32, f: vec3<f32>) -> f32 {
    let h = hash >> 28u;
    let u = select(f.y, f.x, h < 8u);
    let v = select(select(f.z, f.x, h == 12u || h == 14u), f.y, h < 4u);
    return select(-u, u, (h & 1u) == 0u) + select(-v, v, (h & 2u) == 0u);
}

fn octave_offset(seed: u32, octave: u32) -> vec3<u32> {
    return pcg3d(vec3<u32>(seed, octave, 0x5eed0c7au));
}

// Gradient noise in lattice cell `cell` at fraction `f` of it.
fn lattice_noise(cell: vec3<u32>, f: vec3<f32>, offset: vec3<u32>) -> f32 {
    let fade = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    let base = cell + offset;
    let c000 = gradient_dot(pcg3d(base).x, f);
    let c100 = gradient_dot(pcg3d(base + vec3<u32>(1u, 0u, 0u)).x, f - vec3<f32>(1.0, 0.0, 0.0));
    let c010 = gradient_dot(pcg3d(base + vec3<u32>(0u, 1u, 0u)).x, f - vec3<f32>(0.0, 1.0, 0.0));
    let c110 = gradient_dot(pcg3d(base + vec3<u32>(1u, 1u, 0u)).x, f - vec3<f32>(1.0, 1.0, 0.0));
    let c001 = gradient_dot(pcg3d(base + vec3<u32>(0u, 0u, 1u)).x, f - vec3<f32>(0.0, 0.0, 1.0));
    let c101 = gradient_dot(pcg3d(base + vec3<u32>(1u, 0u, 1u)).x, f - vec3<f32>(1.0, 0.0, 1.0));
    let c011 = gradient_dot(pcg3d(base + vec3<u32>(0u, 1u, 1u)).x, f - vec3<f32>(0.0, 1.0, 1.0));
    let c111 = gradient_dot(pcg3d(base + vec3<u32>(1u, 1u, 1u)).x, f - vec3<f32>(1.0, 1.0, 1.0));
    let y0 = mix(mix(c000, c100, fade.x), mix(c010, c110, fade.x), fade.y);
    let y1 = mix(mix(c001, c101, fade.x), mix(c011, c111, fade.x), fade.y);
    return clamp(mix(y0, y1, fade.z), -1.0, 1.0);
}

fn gradient_noise(p: vec3<f32>, offset: vec3<u32>) -> f32 {
    let floor_p = floor(p);
    return lattice_noise(bitcast<vec3<u32>>(vec3<i32>(floor_p)), p - floor_p, offset);
}

// 1 down to four pixels per wavelength, 0 at two; a zero footprint keeps
// every octave.
fn octave_weight(wavelength_m: f32, footprint_m: f32) -> f32 {
    if (footprint_m <= 0.0) {
        return 1.0;
    }
    return clamp((wavelength_m - 2.0 * footprint_m) / (2.0 * footprint_m), 0.0, 1.0);
}

fn fbm(d: vec3<f32>, seed: u32, octaves: u32, radius_m: f32, footprint_m: f32) -> f32 {
    var sum = 0.0;
    var total = 0.0;
    var frequency = BASE_FREQUENCY;
    var amplitude = 1.0;
    for (var octave = 0u; octave < octaves; octave++) {
        let weight = octave_weight(radius_m / frequency, footprint_m);
        if (weight > 0.0) {
            sum += weight * amplitude * gradient_noise(d * frequency, octave_offset(seed, octave));
        }
        total += amplitude;
        frequency *= 2.0;
        amplitude *= 0.5;
    }
    return sum / total;
}

fn large_scale(d: vec3<f32>, seed: u32) -> f32 {
    return fbm(d, seed, 6u, 1.0, 0.0);
}

fn ice(d: vec3<f32>, seed: u32, ice_sine: f32) -> f32 {
    let jitter = ICE_EDGE_JITTER * fbm(d, seed ^ 0x69636531u, 6u, 1.0, 0.0);
    return smoothstep(ice_sine - 0.005, ice_sine + 0.005, abs(d.y) + jitter);
}

// The hills' seed, as `SurfaceGenerator::hills_seed`.
fn hills_seed(g: Generator) -> u32 {
    return g.kind.y ^ 0x68696c6cu;
}

fn hills(g: Generator, d: vec3<f32>, footprint_m: f32) -> f32 {
    let radius_m = g.colour.w;
    let seed = hills_seed(g);
    var height = 0.0;
    var frequency = BASE_FREQUENCY;
    for (var octave = 0u; octave < RELIEF_OCTAVES; octave++) {
        let wavelength_m = radius_m / frequency;
        let weight = octave_weight(wavelength_m, footprint_m);
        if (weight == 0.0) {
            break;
        }
        height += weight * hill_m(wavelength_m, g.params.w) * gradient_noise(d * frequency, octave_offset(seed, octave));
        frequency *= 2.0;
    }
    return height;
}

// As `hill_m`: a quarter of the wavelength times the slope, capped.
fn hill_m(wavelength_m: f32, slope: f32) -> f32 {
    return min(0.25 * wavelength_m * slope, MAX_HILL_M);
}

// Craters: (height in metres, albedo brightening), as `crater_field`.
fn crater_field(d: vec3<f32>, seed: u32, craters: f32, radius_m: f32, footprint_m: f32) -> vec2<f32> {
    var field = vec2<f32>(0.0);
    for (var level = 0u; level < CRATER_LEVELS; level++) {
        let frequency = BASE_FREQUENCY * exp2(f32(2u * level + 2u));
        let wavelength_m = radius_m / frequency;
        let weight = octave_weight(wavelength_m, footprint_m);
        if (weight == 0.0) {
            break;
        }
        let p = d * frequency;
        let floor_p = floor(p);
        let cell = bitcast<vec3<u32>>(vec3<i32>(floor_p));
        field += weight * craters_scaled(crater_cells(cell, p - floor_p, crater_offset(seed, level), craters), level, wavelength_m);
    }
    return field;
}

fn crater_offset(seed: u32, level: u32) -> vec3<u32> {
    return octave_offset(seed ^ 0x63726174u, level);
}

// A level's (shape, rims) from `crater_cells` as (height in metres,
// brightening), as `crater_depth_m` and `crater_freshness`.
fn craters_scaled(cells: vec2<f32>, level: u32, cell_m: f32) -> vec2<f32> {
    let depth_m = min(CRATER_DEPTH_PER_CELL * cell_m, MAX_CRATER_DEPTH_M);
    let freshness = min(f32(level + 1u) / (FRESH_LEVEL + 1.0), 1.0);
    return vec2<f32>(depth_m * cells.x, freshness * cells.y);
}

// As `crater_cells`: the craters of the 2 x 2 x 2 cells nearest fraction
// `f` of lattice cell `cell`, (shape in crater depths, rims' brightening).
fn crater_cells(cell: vec3<u32>, f: vec3<f32>, offset: vec3<u32>, craters: f32) -> vec2<f32> {
    let near = select(vec3<u32>(0u), vec3<u32>(1u), f < vec3<f32>(0.5));
    var shape = 0.0;
    var rims = 0.0;
    for (var i = 0u; i < 8u; i++) {
        let step = vec3<u32>(i & 1u, (i >> 1u) & 1u, i >> 2u);
        let h = pcg3d(cell - near + step + offset);
        if (unit_float(h.x) < craters) {
            let jitter = vec3<f32>(unit_float(h.y), unit_float(h.z), unit_float(h.x ^ h.y));
            let from_centre = f + vec3<f32>(near) - vec3<f32>(step) - 0.25 - 0.5 * jitter;
            let radius = 0.25 + 0.2 * unit_float(h.z ^ h.x);
            let r = length(from_centre) / radius;
            let bowl = min(r * r - 1.0, 0.0);
            let edge = (r - 1.0) * 2.0;
            let rim_root = max(1.0 - edge * edge, 0.0);
            let rim = rim_root * rim_root;
            shape += bowl + 0.3 * rim;
            rims += 0.25 * rim;
        }
    }
    return vec2<f32>(shape, rims);
}

// Albedo (rgb, linear, in [0, 1]) and height above the radius (a, metres)
// of the ground in unit direction `d` seen with `footprint_m` metres a
// pixel: `SurfaceGenerator::albedo_at` and `height_at` at once, sharing the
// fields both read. `kind` is `g.kind.x & 7`, a constant in each of the
// bake's pipelines (`Baker` in src/render/surface.rs).
fn surface_at(g: Generator, kind: u32, d: vec3<f32>, footprint_m: f32) -> vec4<f32> {
    var sample = vec4<f32>(g.colour.rgb, 0.0);
    switch kind {
        case 1u: { sample = terran_at(g, d, footprint_m); }
        case 2u: { sample = desert_at(g, d, footprint_m); }
        case 3u: { sample = cratered_at(g, d, footprint_m); }
        case 4u: { sample = hazy_at(g, d, footprint_m); }
        default: {}
    }
    return vec4<f32>(clamp(sample.rgb, vec3<f32>(0.0), vec3<f32>(1.0)), sample.a);
}

fn terran_at(g: Generator, d: vec3<f32>, footprint_m: f32) -> vec4<f32> {
    let seed = g.kind.y;
    let threshold = g.params.x;
    let radius_m = g.colour.w;
    let c = large_scale(d, seed);
    let sea = smoothstep(threshold - 0.1, threshold, c);
    let water = mix(DEEP_SEA, SHALLOW_SEA, sea);
    let moisture = fbm(d, seed ^ 0x6d6f6973u, MAX_OCTAVES, radius_m, footprint_m);
    let subtropic = 1.0 - smoothstep(0.1, 0.25, abs(abs(d.y) - 0.42));
    let dry = smoothstep(-0.1, 0.2, subtropic * 0.6 - moisture - 0.2);
    let green = mix(FOREST, GRASSLAND, smoothstep(-0.2, 0.3, moisture));
    let land_colour = mix(green, SAND, dry);
    let coast = smoothstep(threshold, threshold + 0.01, c);
    let albedo = mix(mix(water, land_colour, coast), ICE, ice(d, seed, g.params.y));
    let land = max(c - threshold, 0.0);
    let roughness = smoothstep(0.0, 0.05, land) * 0.05
        * fbm(d, seed ^ 0x6d6f756eu, MAX_OCTAVES, radius_m, footprint_m);
    let height = (c - threshold + max(roughness, -land)) * TERRAN_RELIEF_M
        + smoothstep(0.0, 0.02, land) * hills(g, d, footprint_m);
    return vec4<f32>(albedo, height);
}

fn desert_at(g: Generator, d: vec3<f32>, footprint_m: f32) -> vec4<f32> {
    let seed = g.kind.y;
    let threshold = g.params.x;
    let c = large_scale(d, seed);
    let detail = fbm(d, seed ^ 0x64757374u, MAX_OCTAVES, g.colour.w, footprint_m);
    let bright = smoothstep(threshold - 0.03, threshold + 0.03, c);
    let ground = mix(MARS_DARK, MARS_BRIGHT, bright) * (1.0 + 0.15 * detail);
    let albedo = mix(ground, MARS_CAP, ice(d, seed, g.params.y));
    return vec4<f32>(albedo, (c + 0.2 * detail) * DESERT_RELIEF_M + hills(g, d, footprint_m));
}

fn cratered_at(g: Generator, d: vec3<f32>, footprint_m: f32) -> vec4<f32> {
    let seed = g.kind.y;
    let threshold = g.params.x;
    let radius_m = g.colour.w;
    let c = large_scale(d, seed);
    let highland = smoothstep(threshold - 0.03, threshold + 0.03, c);
    let craters = crater_field(d, seed, g.params.z, radius_m, footprint_m);
    let detail = fbm(d, seed ^ 0x7265676fu, MAX_OCTAVES, radius_m, footprint_m);
    let albedo = mix(MARIA, HIGHLANDS, highland) * (1.0 + 0.1 * detail + craters.y);
    return vec4<f32>(albedo, craters.x + hills(g, d, footprint_m));
}

fn hazy_at(g: Generator, d: vec3<f32>, footprint_m: f32) -> vec4<f32> {
    let seed = g.kind.y;
    let radius_m = g.colour.w;
    let albedo = g.colour.rgb * (1.0 + g.params.z * fbm(d, seed, MAX_OCTAVES, radius_m, footprint_m));
    let height = fbm(d, seed ^ 0x68617a65u, MAX_OCTAVES, radius_m, footprint_m) * HAZY_RELIEF_M
        + hills(g, d, footprint_m);
    return vec4<f32>(albedo, height);
}
