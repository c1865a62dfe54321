// Tone map (src/render/tonemap.rs): HDR radiance to the output, 1 - exp(-k L).
// Keep `Tonemap` in sync with `TonemapUniform` in src/render/tonemap.rs;
// src/render/layout.rs checks that they agree.

struct Tonemap {
    // Exposure k, dimensionless.
    exposure: f32,
    // 1 when the output format is not sRGB and the shader must encode.
    encode_srgb: u32,
    // Top-left corner of the output rectangle, pixels: the HDR texture
    // covers only that rectangle.
    origin_px: vec2<u32>,
}

@group(0) @binding(0) var<uniform> tonemap: Tonemap;
@group(0) @binding(1) var hdr: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_clip(index);
}

fn srgb(linear: vec3<f32>) -> vec3<f32> {
    let low = linear * 12.92;
    let high = 1.055 * pow(linear, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, low, linear <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let radiance = max(textureLoad(hdr, vec2<i32>(position.xy) - vec2<i32>(tonemap.origin_px), 0).rgb, vec3<f32>(0.0));
    var mapped = 1.0 - exp(-tonemap.exposure * radiance);
    if tonemap.encode_srgb == 1u {
        mapped = srgb(mapped);
    }
    return vec4<f32>(mapped, 1.0);
}
