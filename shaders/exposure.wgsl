// Auto exposure's meter (src/render/exposure.rs): a histogram of the HDR
// target's log2 luminance, counted per workgroup in shared memory and then
// added into the view's histogram. Keep the constants in sync with their
// twins in src/render/exposure.rs; src/render/layout.rs checks them.

// Bin 0 counts pixels below MIN_LOG2_LUMINANCE (space, night) and any that
// are not a number; bins 1 to BINS - 1 split the range evenly, and the last
// also counts everything brighter.
const BINS: u32 = 256u;
const MIN_LOG2_LUMINANCE: f32 = -10.0;
const MAX_LOG2_LUMINANCE: f32 = 14.0;

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var<storage, read_write> histogram: array<atomic<u32>, BINS>;

var<workgroup> counts: array<atomic<u32>, BINS>;

fn bin_of(radiance: vec3<f32>) -> u32 {
    // Rec. 709 luminance of linear RGB.
    let luminance = dot(radiance, vec3<f32>(0.2126, 0.7152, 0.0722));
    let position = (log2(luminance) - MIN_LOG2_LUMINANCE)
        * (f32(BINS - 1u) / (MAX_LOG2_LUMINANCE - MIN_LOG2_LUMINANCE));
    // Also false for zero (log2 is -inf) and for NaN.
    if !(luminance > 0.0 && position >= 0.0) {
        return 0u;
    }
    return 1u + u32(min(position, f32(BINS - 2u)));
}

// One invocation per pixel, and as many per workgroup as there are bins, so
// that each clears and adds one bin.
@compute @workgroup_size(16, 16)
fn compute_histogram(
    @builtin(global_invocation_id) pixel: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    atomicStore(&counts[local], 0u);
    workgroupBarrier();
    let size = textureDimensions(hdr);
    if pixel.x < size.x && pixel.y < size.y {
        let radiance = textureLoad(hdr, vec2<i32>(pixel.xy), 0).rgb;
        atomicAdd(&counts[bin_of(radiance)], 1u);
    }
    workgroupBarrier();
    let count = atomicLoad(&counts[local]);
    if count > 0u {
        atomicAdd(&histogram[local], count);
    }
}
