// The bake of a procedural ground (src/render/surface.rs): one triangle per
// cube face and mip level, drawn into that face's square of an atlas, each
// texel the generator at its direction with the octaves under a texel
// faded, so every level is its own prefiltered picture and the ground
// shader needs only a lookup. A second pass takes the height's slope from
// the neighbouring texels of the cube copied from the first, across the
// faces' edges too.

struct BakeTarget {
    // Cube face (0 to 5: +x, -x, +y, -y, +z, -z), mip level, texels a side
    // at that level, and the atlas row where the level starts; its faces
    // lie side by side from column 0.
    face: u32,
    level: u32,
    texels: u32,
    row: u32,
}

// Six faces for each of at most four levels, as `BakeTarget` in
// src/render/surface.rs.
const BAKE_TARGETS: u32 = 24u;

@group(0) @binding(0) var<uniform> generator: Generator;
// Instance i draws the texels of targets[i]. They reach the fragments as a
// flat varying, not a uniform read there, because lavapipe compiles the
// fragment shader again for every new value of a uniform it can inline.
@group(0) @binding(1) var<uniform> targets: array<BakeTarget, BAKE_TARGETS>;
// The slope pass's input: the first pass, every level.
@group(0) @binding(2) var baked: texture_cube<f32>;
@group(0) @binding(3) var baked_sampler: sampler;
// The first pass's picture, where one paints the albedo: equirectangular,
// sRGB, mipmapped, repeating across the date line.
@group(0) @binding(4) var albedo_map: texture_2d<f32>;
@group(0) @binding(5) var albedo_map_sampler: sampler;

const ALBEDO_MAP_KIND: u32 = 8u;

// The generator this pipeline paints, `generator.kind.x & 7`.
override GENERATOR: u32 = 0u;

struct Texel {
    @builtin(position) pixel: vec4<f32>,
    // The target's face, level, texels and row.
    @location(0) @interpolate(flat) place: vec4<u32>,
}

// A triangle over the whole viewport, which is the target's square.
@vertex
fn vs_bake(@builtin(vertex_index) index: u32, @builtin(instance_index) instance: u32) -> Texel {
    let corner = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    let t = targets[instance];
    return Texel(vec4<f32>(corner * 2.0 - 1.0, 0.0, 1.0), vec4<u32>(t.face, t.level, t.texels, t.row));
}

// As `cube_direction` in systems/src/surface.rs: WebGPU's cube layout, `v`
// growing downward.
fn cube_direction(face: u32, u: f32, v: f32) -> vec3<f32> {
    var d: vec3<f32>;
    switch face {
        case 0u: { d = vec3<f32>(1.0, -v, -u); }
        case 1u: { d = vec3<f32>(-1.0, -v, u); }
        case 2u: { d = vec3<f32>(u, 1.0, v); }
        case 3u: { d = vec3<f32>(u, -1.0, -v); }
        case 4u: { d = vec3<f32>(u, -v, 1.0); }
        default: { d = vec3<f32>(-u, -v, -1.0); }
    }
    return normalize(d);
}

// Albedo, linear RGB, and the height (m) in a.
@fragment
fn fs_bake(texel: Texel) -> @location(0) vec4<f32> {
    let d = texel_direction(texel, vec2<f32>(0.0));
    let texels = f32(texel.place.z);
    // As the ground shader's texel: a face spans two radii at its centre.
    let footprint_m = 2.0 * generator.colour.w / texels;
    let sample = surface_at(generator, GENERATOR, d, footprint_m);
    if ((generator.kind.x & ALBEDO_MAP_KIND) == 0u) {
        return sample;
    }
    // The picture's level whose rows are about a texel of the bake apart.
    let rows = f32(textureDimensions(albedo_map).y);
    let lod = max(log2(rows * 2.0 / (texels * PI)), 0.0);
    let picture = textureSampleLevel(albedo_map, albedo_map_sampler, equirectangular(d), lod);
    return vec4<f32>(picture.rgb, sample.a);
}

// As `albedo_map::equirectangular`: longitude 0 at +z, east toward +x,
// -180 degrees at the left edge, north at the top.
fn equirectangular(d: vec3<f32>) -> vec2<f32> {
    let longitude = atan2(d.x, d.z);
    let latitude = asin(clamp(d.y, -1.0, 1.0));
    return vec2<f32>(longitude / (2.0 * PI) + 0.5, 0.5 - latitude / PI);
}

// The height's surface gradient in the body frame (dimensionless: the
// normal tilts by minus it) from central differences a texel either side,
// after Mikkelsen's surface gradient; the height (m) in w.
@fragment
fn fs_slope(texel: Texel) -> @location(0) vec4<f32> {
    let d = texel_direction(texel, vec2<f32>(0.0));
    let east = texel_direction(texel, vec2<f32>(1.0, 0.0));
    let west = texel_direction(texel, vec2<f32>(-1.0, 0.0));
    let south = texel_direction(texel, vec2<f32>(0.0, 1.0));
    let north = texel_direction(texel, vec2<f32>(0.0, -1.0));
    let level = f32(texel.place.y);
    let radius = generator.colour.w;
    let sx = (east - west) * radius;
    let sy = (south - north) * radius;
    let dhx = height_at(east, level) - height_at(west, level);
    let dhy = height_at(south, level) - height_at(north, level);
    let r1 = cross(sy, d);
    let r2 = cross(d, sx);
    let det = dot(sx, r1);
    let slope = (dhx * r1 + dhy * r2) / select(1.0, det, abs(det) > 0.0);
    return vec4<f32>(slope, height_at(d, level));
}

fn height_at(d: vec3<f32>, level: f32) -> f32 {
    return textureSampleLevel(baked, baked_sampler, d, level).a;
}

// The direction through the centre of `texel`, moved by `step` texels,
// which may leave the face.
fn texel_direction(texel: Texel, step: vec2<f32>) -> vec3<f32> {
    let face = texel.place.x;
    let texels = texel.place.z;
    let origin = vec2<f32>(f32(face * texels), f32(texel.place.w));
    let uv = (texel.pixel.xy - origin + step) / f32(texels) * 2.0 - 1.0;
    return cube_direction(face, uv.x, uv.y);
}
