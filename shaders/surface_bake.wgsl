// The bake of a procedural ground (src/render/surface.rs): one fullscreen
// triangle per cube face and mip level, each texel the generator at its
// direction with the octaves under a texel faded, so every level is its own
// prefiltered picture and the ground shader needs only a lookup.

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

struct Baked {
    // Albedo, linear RGB; a unused.
    @location(0) albedo: vec4<f32>,
    // The height's surface gradient in the body frame (dimensionless: the
    // normal tilts by minus it) and the height (m) in w.
    @location(1) relief: vec4<f32>,
}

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

@fragment
fn fs_bake(@builtin(position) pixel: vec4<f32>) -> Baked {
    let uv = pixel.xy / f32(bake.texels) * 2.0 - 1.0;
    let d = cube_direction(bake.face, uv.x, uv.y);
    let sample = surface_at(generator, d, bake.footprint_m);
    // The height's slope from its differences to the neighbouring texels
    // (Mikkelsen's surface gradient), stored so that the ground shader
    // filters slopes rather than differentiating filtered heights.
    let p = d * generator.colour.w;
    let sx = dpdx(p);
    let sy = dpdy(p);
    let r1 = cross(sy, d);
    let r2 = cross(d, sx);
    let det = dot(sx, r1);
    let slope = (dpdx(sample.w) * r1 + dpdy(sample.w) * r2) / select(1.0, det, abs(det) > 0.0);
    return Baked(vec4<f32>(sample.rgb, 1.0), vec4<f32>(slope, sample.w));
}
