// The bake of a procedural ground (src/render/surface.rs): one fullscreen
// triangle per cube face and mip level, each texel the generator at its
// direction with the octaves under a texel faded, so every level is its own
// prefiltered picture and the ground shader needs only a lookup. A second
// pass per face and level takes the height's slope from the neighbouring
// texels, across the faces' edges too.

struct BakeTarget {
    // Cube face (0 to 5: +x, -x, +y, -y, +z, -z), texels a side at this
    // level, the ground a texel covers (m); w unused.
    face: u32,
    texels: u32,
    footprint_m: f32,
    unused: f32,
}

@group(0) @binding(0) var<uniform> generator: Generator;
@group(0) @binding(1) var<uniform> bake: BakeTarget;
// The slope pass's input: this level of the first pass.
@group(0) @binding(2) var baked: texture_cube<f32>;
@group(0) @binding(3) var baked_sampler: sampler;
// The first pass's picture, where one paints the albedo: equirectangular,
// sRGB, mipmapped, repeating across the date line.
@group(0) @binding(4) var albedo_map: texture_2d<f32>;
@group(0) @binding(5) var albedo_map_sampler: sampler;

const ALBEDO_MAP_KIND: u32 = 8u;

@vertex
fn vs_bake(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    let corner = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(corner * 2.0 - 1.0, 0.0, 1.0);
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
fn fs_bake(@builtin(position) pixel: vec4<f32>) -> @location(0) vec4<f32> {
    let d = texel_direction(pixel.xy, vec2<f32>(0.0));
    let sample = surface_at(generator, d, bake.footprint_m);
    if ((generator.kind.x & ALBEDO_MAP_KIND) == 0u) {
        return sample;
    }
    // The picture's level whose rows are about a texel of the bake apart.
    let rows = f32(textureDimensions(albedo_map).y);
    let lod = max(log2(rows * 2.0 / (f32(bake.texels) * PI)), 0.0);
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
fn fs_slope(@builtin(position) pixel: vec4<f32>) -> @location(0) vec4<f32> {
    let d = texel_direction(pixel.xy, vec2<f32>(0.0));
    let east = texel_direction(pixel.xy, vec2<f32>(1.0, 0.0));
    let west = texel_direction(pixel.xy, vec2<f32>(-1.0, 0.0));
    let south = texel_direction(pixel.xy, vec2<f32>(0.0, 1.0));
    let north = texel_direction(pixel.xy, vec2<f32>(0.0, -1.0));
    let radius = generator.colour.w;
    let sx = (east - west) * radius;
    let sy = (south - north) * radius;
    let dhx = height_at(east) - height_at(west);
    let dhy = height_at(south) - height_at(north);
    let r1 = cross(sy, d);
    let r2 = cross(d, sx);
    let det = dot(sx, r1);
    let slope = (dhx * r1 + dhy * r2) / select(1.0, det, abs(det) > 0.0);
    return vec4<f32>(slope, height_at(d));
}

fn height_at(d: vec3<f32>) -> f32 {
    return textureSampleLevel(baked, baked_sampler, d, 0.0).a;
}

// The direction through the centre of the texel at `pixel` (a fragment's
// position), moved by `step` texels, which may leave the face.
fn texel_direction(pixel: vec2<f32>, step: vec2<f32>) -> vec3<f32> {
    let uv = (pixel + step) / f32(bake.texels) * 2.0 - 1.0;
    return cube_direction(bake.face, uv.x, uv.y);
}
