// Tone map (src/render/tonemap.rs): HDR radiance times the exposure k,
// through Khronos PBR Neutral, then sRGB encoded. Keep `Tonemap` in sync
// with `TonemapUniform` in src/render/tonemap.rs, and `pbr_neutral` with
// its CPU twin there; src/render/layout.rs checks the struct.

struct Tonemap {
    // Exposure k, dimensionless: the tone curve's input is k L.
    exposure: f32,
    // 1 when the output format is not sRGB and the shader must encode.
    encode_srgb: u32,
    // Top-left corner of the output rectangle, pixels: the HDR texture
    // covers only that rectangle.
    origin_px: vec2<u32>,
}

@group(0) @binding(0) var<uniform> tonemap: Tonemap;
@group(0) @binding(1) var hdr: texture_2d<f32>;

// Where PBR Neutral's highlight compression starts, and how fast it
// desaturates toward white past it.
const START_COMPRESSION: f32 = 0.76;
const DESATURATION: f32 = 0.15;
// The largest tone-curve input: keeps the compression finite, and is
// already white to the last bit.
const MAX_INPUT: f32 = 65504.0;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_clip(index);
}

// Khronos PBR Neutral (2024): linear, less a small toe, up to 0.76; above,
// the largest channel is compressed toward 1 with the hue kept, and the
// colour is mixed toward white as it is compressed.
// Khronos PBR Neutral without its toe, which would take a share of the
// dimmest channel off all three and so darken a dark sky that gains light.
fn pbr_neutral(input: vec3<f32>) -> vec3<f32> {
    var colour = input;
    let peak = max(colour.r, max(colour.g, colour.b));
    if peak < START_COMPRESSION {
        return colour;
    }
    let d = 1.0 - START_COMPRESSION;
    let new_peak = 1.0 - d * d / (peak + d - START_COMPRESSION);
    colour *= new_peak / peak;
    let g = 1.0 - 1.0 / (DESATURATION * (peak - new_peak) + 1.0);
    return mix(colour, vec3<f32>(new_peak), g);
}

fn srgb(linear: vec3<f32>) -> vec3<f32> {
    let low = linear * 12.92;
    let high = 1.055 * pow(linear, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, low, linear <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let radiance = max(textureLoad(hdr, vec2<i32>(position.xy) - vec2<i32>(tonemap.origin_px), 0).rgb, vec3<f32>(0.0));
    var mapped = pbr_neutral(min(tonemap.exposure * radiance, vec3<f32>(MAX_INPUT)));
    if tonemap.encode_srgb == 1u {
        mapped = srgb(mapped);
    }
    return vec4<f32>(mapped, 1.0);
}
