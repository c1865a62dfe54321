// Ground spheres (src/render/ground.rs): a depth pass that also paints the
// disc black, then one additive pass per light.

// `SurfaceUniform` in systems/src/frame.rs: the generator, and the camera's
// place over the ground for the detail finer than the bake.
struct Surface {
    generator: Generator,
    // The camera's nadir, unit, body frame; its distance from the centre
    // (m) in w.
    nadir: vec4<f32>,
    // Per octave of the hills, the lattice cell of the nadir and where in
    // it the nadir lies.
    anchor_cell: array<vec4<u32>, 24>,
    anchor_fraction: array<vec4<f32>, 24>,
}

@group(3) @binding(0) var<uniform> surface: Surface;
// The bake: albedo (rgb) with the height (a, m), and the height's surface
// gradient (xyz, body frame) with the height again (w).
@group(3) @binding(1) var surface_albedo: texture_cube<f32>;
@group(3) @binding(2) var surface_relief: texture_cube<f32>;
@group(3) @binding(3) var surface_sampler: sampler;

// Octaves of detail evaluated per pixel past the bake: the finest that
// the pixel resolves and this many coarser, which fade as the next finer
// ones come in.
const DETAIL_WINDOW: u32 = 5u;
// The same for craters, whose levels are two octaves apart: the two
// finest levels.
const CRATER_WINDOW: u32 = 3u;
// The open sea's roughness, GGX alpha, after Cox and Munk's slopes for a
// breeze of a few metres a second, and water's reflectance head on.
const SEA_ROUGHNESS: f32 = 0.2;
const WATER_F0: f32 = 0.02;

struct GroundIn {
    // Body frame, metres.
    @location(0) position: vec3<f32>,
    // Per-vertex `Scattering` for a light of unit intensity.
    @location(1) rayleigh: vec3<f32>,
    @location(2) mie: vec3<f32>,
    @location(3) transmittance: vec3<f32>,
    @location(5) multiple: vec3<f32>,
    // Transmittance from the vertex toward the light, zero in shadow.
    @location(4) sunlight: vec3<f32>,
    // Irradiance from the sky for unit irradiance, zero with one order.
    @location(6) skylight: vec3<f32>,
}

struct GroundOut {
    // Invariant so that the lit passes meet the depth pass's depth exactly.
    @invariant @builtin(position) clip: vec4<f32>,
    // Camera-relative world position, metres.
    @location(0) world: vec3<f32>,
    // Sphere normal, world axes, not yet normalised.
    @location(1) normal: vec3<f32>,
    @location(2) rayleigh: vec3<f32>,
    @location(3) mie: vec3<f32>,
    @location(4) transmittance: vec3<f32>,
    @location(5) sunlight: vec3<f32>,
    // Distance from the camera to the vertex, metres, interpolated.
    @location(6) vertex_distance: f32,
    @location(7) multiple: vec3<f32>,
    @location(8) skylight: vec3<f32>,
    // Body-frame position, metres: the direction the ground is painted by.
    @location(9) local: vec3<f32>,
}

struct DepthOut {
    @invariant @builtin(position) clip: vec4<f32>,
}

@vertex
fn vs_depth(@location(0) position: vec3<f32>) -> DepthOut {
    return DepthOut(globals.clip_from_world * vec4<f32>(world_position(position), 1.0));
}

// Black, so that whatever the background left under the disc is covered
// before the lights add up.
@fragment
fn fs_depth() -> @location(0) vec4<f32> {
    return vec4<f32>(0.0, 0.0, 0.0, 1.0);
}

@vertex
fn vs_lit(in: GroundIn) -> GroundOut {
    let world = world_position(in.position);
    var out: GroundOut;
    out.clip = globals.clip_from_world * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = (body.world_from_body * vec4<f32>(in.position, 0.0)).xyz;
    out.rayleigh = in.rayleigh;
    out.mie = in.mie;
    out.transmittance = in.transmittance;
    out.sunlight = in.sunlight;
    out.multiple = in.multiple;
    out.skylight = in.skylight;
    out.vertex_distance = length(world);
    out.local = in.position;
    return out;
}

// The per-vertex colours describe the air between the camera and each
// vertex. A pixel on a large flat triangle can be much nearer than the
// vertices (the ground round a landed camera is tens of kilometres of one
// triangle), so shorten the path to the pixel's distance as if the air
// along it were uniform: transmittance T becomes T^r, and in-scatter
// (1 - T^r) / (1 - T) of the vertex value, with r the ratio of distances.
// Seen from orbit r is 1 and nothing changes.
struct Shortened {
    rayleigh: vec3<f32>,
    mie: vec3<f32>,
    multiple: vec3<f32>,
    transmittance: vec3<f32>,
}

fn shorten(in: GroundOut) -> Shortened {
    let r = clamp(length(in.world) / max(in.vertex_distance, 1e-3), 0.0, 1.0);
    let t = clamp(in.transmittance, vec3<f32>(1e-30), vec3<f32>(1.0));
    let t_r = pow(t, vec3<f32>(r));
    let opaque = 1.0 - t;
    // Where the air is almost clear, the fraction tends to r itself.
    let fraction = select((1.0 - t_r) / max(opaque, vec3<f32>(1e-30)), vec3<f32>(r), opaque < vec3<f32>(1e-4));
    return Shortened(in.rayleigh * fraction, in.mie * fraction, in.multiple * fraction, t_r);
}

// The ground under a pixel: albedo, the normal bent by the relief, and
// how much of it is open water.
// A point in the lattice of octave k: its cell and the fraction of it.
struct Anchored {
    cell: vec3<u32>,
    fraction: vec3<f32>,
}

// Where `delta`, the point's offset from the camera's nadir (unit
// directions), lies in the lattice of octave `k`, of `frequency` cells a
// radius, from the nadir's anchors there.
fn anchored(k: i32, delta: vec3<f32>, frequency: f32) -> Anchored {
    let q = surface.anchor_fraction[k].xyz + delta * frequency;
    let floor_q = floor(q);
    return Anchored(surface.anchor_cell[k].xyz + bitcast<vec3<u32>>(vec3<i32>(floor_q)), q - floor_q);
}

// How much of an octave of `wavelength` (m) the pixel adds: what it
// resolves of its `footprint` (m) less what the bake already holds, fading
// as the octave `window` octaves finer comes in.
fn detail_weight(wavelength: f32, footprint: f32, baked_footprint: f32, window: u32) -> f32 {
    return octave_weight(wavelength, footprint)
        * (1.0 - octave_weight(wavelength, baked_footprint))
        * (1.0 - octave_weight(wavelength / exp2(f32(window)), footprint));
}

struct Ground {
    albedo: vec3<f32>,
    normal: vec3<f32>,
    water: f32,
}

fn ground_at(in: GroundOut, sphere_normal: vec3<f32>) -> Ground {
    let g = surface.generator;
    let distance = length(in.world);
    let view = in.world / max(distance, 1e-30);
    // The ground a pixel covers, stretched where it is seen edge on.
    let footprint = distance * globals.pixel.x / max(abs(dot(sphere_normal, view)), 0.1);
    let radius = g.colour.w;
    let texel = 2.0 * radius / f32(max(g.kind.z, 1u));
    let lod = clamp(log2(max(footprint / texel, 1e-30)), 0.0, f32(g.kind.w) - 1.0);
    let d = normalize(in.local);
    let albedo = textureSampleLevel(surface_albedo, surface_sampler, d, lod);
    let relief = textureSampleLevel(surface_relief, surface_sampler, d, lod);
    // The octaves finer than the bake, in lattice coordinates relative to
    // the camera's nadir, which f32 resolves at a millimetre.
    let r = (transpose(body.world_from_body) * vec4<f32>(in.world, 0.0)).xyz;
    let nadir = surface.nadir.xyz;
    let camera_distance = surface.nadir.w;
    let l = length(nadir * camera_distance + r);
    let delta = (r - nadir * ((2.0 * camera_distance * dot(nadir, r) + dot(r, r)) / (camera_distance + l))) / l;
    let baked_footprint = texel * exp2(lod);
    let finest = i32(ceil(log2(max(radius / (2.0 * footprint * BASE_FREQUENCY), 1e-30)))) - 1;
    var detail = 0.0;
    var tone = 0.0;
    var rims = 0.0;
    let first = max(finest - i32(DETAIL_WINDOW), 0);
    let last = min(finest, i32(RELIEF_OCTAVES) - 1);
    if (g.kind.x != 0u) {
        for (var k = first; k <= last; k++) {
            let frequency = BASE_FREQUENCY * exp2(f32(k));
            let wavelength = radius / frequency;
            let weight = detail_weight(wavelength, footprint, baked_footprint, DETAIL_WINDOW);
            if (weight > 0.0) {
                let at = anchored(k, delta, frequency);
                // The hills and, past the generators' detail, the tone
                // from the same noise; the bake has none of the tone's
                // octaves.
                let noise = lattice_noise(at.cell, at.fraction, octave_offset(hills_seed(g), u32(k)));
                detail += weight * hill_m(wavelength, g.params.w) * noise;
                if (u32(k) >= MAX_OCTAVES) {
                    tone += weight * TONE_CONTRAST * noise;
                }
            }
        }
    }
    // Craters of level l lie on the lattice of octave 2l + 2: the two
    // finest levels the pixel resolves, in a loop of their own, since a
    // software adapter runs a loop's body for every pixel of a batch.
    if ((g.kind.x & 7u) == 3u) {
        let finest_even = finest - (finest & 1);
        for (var j = 0; j < 2; j++) {
            let k = finest_even - 2 * j;
            let level = u32(max(k - 2, 0)) / 2u;
            if (k >= 2 && k <= last && level < CRATER_LEVELS) {
                let frequency = BASE_FREQUENCY * exp2(f32(k));
                let wavelength = radius / frequency;
                let weight = detail_weight(wavelength, footprint, baked_footprint, CRATER_WINDOW);
                let at = anchored(k, delta, frequency);
                let cells = crater_cells(at.cell, at.fraction, crater_offset(g.kind.y, level), g.params.z);
                let craters = weight * craters_scaled(cells, level, wavelength);
                detail += craters.x;
                rims += craters.y;
            }
        }
    }
    // The sea stays flat, as in the reference's hills.
    let land = select(1.0, smoothstep(0.0, 160.0, albedo.a), (g.kind.x & 7u) == 1u);
    detail *= land;
    tone *= land;
    // Mikkelsen's surface gradient of the detail, from its screen-space
    // differences; the bake's comes from the texture.
    let sx = dpdx(in.world);
    let sy = dpdy(in.world);
    let r1 = cross(sy, sphere_normal);
    let r2 = cross(sphere_normal, sx);
    let det = dot(sx, r1);
    let detail_slope = (dpdx(detail) * r1 + dpdy(detail) * r2) / select(1.0, det, abs(det) > 1e-30);
    let baked_slope = (body.world_from_body * vec4<f32>(relief.xyz, 0.0)).xyz;
    if (g.kind.x == 0u) {
        return Ground(body.albedo.rgb, sphere_normal, 0.0);
    }
    let water = select(0.0, 1.0 - smoothstep(-30.0, 0.0, albedo.a), (g.kind.x & 7u) == 1u);
    let bent = normalize(sphere_normal - baked_slope - detail_slope);
    let toned = clamp(albedo.rgb * (1.0 + tone) * (1.0 + rims), vec3<f32>(0.0), vec3<f32>(1.0));
    return Ground(toned, normalize(mix(bent, sphere_normal, water)), water);
}

// The sun's glint on open water: GGX with height-correlated Smith
// visibility and Schlick's Fresnel; BRDF times the cosine, 1/sr.
fn glint(n: vec3<f32>, to_camera: vec3<f32>, to_light: vec3<f32>) -> f32 {
    let n_l = dot(n, to_light);
    let n_v = dot(n, to_camera);
    if (n_l <= 0.0 || n_v <= 0.0) {
        return 0.0;
    }
    let h = normalize(to_camera + to_light);
    let n_h = max(dot(n, h), 0.0);
    let a2 = SEA_ROUGHNESS * SEA_ROUGHNESS;
    let lobe = n_h * n_h * (a2 - 1.0) + 1.0;
    let distribution = a2 / (PI * lobe * lobe);
    let visibility = 0.5 / (n_l * sqrt(n_v * n_v * (1.0 - a2) + a2) + n_v * sqrt(n_l * n_l * (1.0 - a2) + a2));
    let fresnel = WATER_F0 + (1.0 - WATER_F0) * pow(1.0 - max(dot(to_camera, h), 0.0), 5.0);
    return distribution * visibility * fresnel * n_l;
}

@fragment
fn fs_lit(in: GroundOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let ground = ground_at(in, n);
    let irradiance = light.irradiance.rgb;
    let to_light = light.to_light.xyz;
    // The relief tilts the ground toward the light, but no hill lights up
    // past the terminator of the sphere the air's tables assume.
    let cosine = max(dot(ground.normal, to_light), 0.0) * smoothstep(-0.02, 0.02, dot(n, to_light));
    // Lambertian surface: radiance albedo / pi times the irradiance that
    // gets through the air, from the light and from the sky, dimmed again
    // on the way to the camera; open water adds the sun's glint.
    let air = shorten(in);
    // The eclipse per pixel: an umbra may be narrower than a triangle.
    let sun = in.sunlight * star_seen(in.world);
    // A slope tilted by b from the vertical sees (1 + cos b) / 2 of the
    // sky, taken as even, and the lit ground round it with the rest.
    let tilt = dot(ground.normal, n);
    let surroundings = ground.albedo * (sun * max(dot(n, to_light), 0.0) + in.skylight);
    let received = sun * cosine + mix(surroundings, in.skylight, 0.5 + 0.5 * tilt);
    let specular = ground.water * glint(n, -normalize(in.world), to_light);
    let reflected = (ground.albedo / PI * received + sun * specular) * irradiance * air.transmittance;
    let scattered = in_scattered(air.rayleigh, air.mie, air.multiple, in.world);
    return vec4<f32>(reflected + scattered, 0.0);
}

// The share of the star seen from camera-relative `point` (metres) past
// `light.occluders`: as `Shade::visible` in systems/src/atmosphere/
// occlusion.rs, the overlap of two flat discs in the stereographic plane
// round the star's direction, where both caps are exact circles.
fn star_seen(point: vec3<f32>) -> f32 {
    if (light.star.w <= 0.0) {
        return 1.0;
    }
    let to_star = light.star.xyz - point;
    let star_distance = length(to_star);
    let star_direction = to_star / star_distance;
    let sin_a = min(light.star.w / star_distance, 1.0);
    let star = 2.0 * sin_a / (sqrt(1.0 - sin_a * sin_a) + 1.0);
    var hidden = 0.0;
    for (var i = 0; i < 4; i++) {
        let occluder = light.occluders[i];
        if (occluder.w <= 0.0) {
            break;
        }
        let to_occluder = occluder.xyz - point;
        let distance = length(to_occluder);
        if (distance <= occluder.w) {
            return 0.0;
        }
        let toward = to_occluder / distance;
        let sin_b = min(occluder.w / distance, 1.0);
        let cos_b = sqrt(max(1.0 - sin_b * sin_b, 0.0));
        let cos_c = dot(toward, star_direction);
        let sin_c = length(cross(toward, star_direction));
        let near = half_angle_tangent(sin_c * cos_b - cos_c * sin_b, cos_c * cos_b + sin_c * sin_b);
        let far = half_angle_tangent(sin_c * cos_b + cos_c * sin_b, cos_c * cos_b - sin_c * sin_b);
        if (distance < star_distance && cos_c > 0.0 && near < star) {
            hidden += disc_share(star, near, far);
        }
    }
    return max(1.0 - hidden, 0.0);
}

// 2 tan(x / 2) from sin x and cos x.
fn half_angle_tangent(s: f32, c: f32) -> f32 {
    return 2.0 * s / max(c + 1.0, 1e-30);
}

// The share of a disc of radius `star` at the origin that a disc reaching
// from `near` to `far` along one axis covers.
fn disc_share(star: f32, near: f32, far: f32) -> f32 {
    if (near <= -star) {
        return 1.0;
    }
    let radius = 0.5 * (far - near);
    let ratio = radius / star;
    if (far <= star) {
        return ratio * ratio;
    }
    let distance = 0.5 * (near + far);
    let star_sq = star * star;
    let to_chord = (near * far + star_sq) / max(near + far, 1e-30);
    let half_chord = sqrt(max(star_sq - to_chord * to_chord, 0.0));
    let other = distance - to_chord;
    let star_side = segment_share(atan2(half_chord, to_chord), half_chord * to_chord / max(star_sq, 1e-37));
    let occluder_side = segment_share(atan2(half_chord, other), half_chord * other / max(radius * radius, 1e-37));
    return clamp((star_side + ratio * ratio * occluder_side) / PI, 0.0, 1.0);
}

// theta - sin theta cos theta, by its series where the difference cancels.
fn segment_share(theta: f32, sin_cos: f32) -> f32 {
    if (theta < 0.4) {
        let t2 = theta * theta;
        return theta * t2 * (((t2 * (-2.0 / 2835.0) + 4.0 / 315.0) * t2 - 2.0 / 15.0) * t2 + 2.0 / 3.0);
    }
    return theta - sin_cos;
}
