// Sky shells (src/render/sky.rs), drawn from their far side: a pass that
// multiplies what is behind by the transmittance, then one additive pass of
// in-scattered light per light.

struct SkyIn {
    // Body frame, metres.
    @location(0) position: vec3<f32>,
    // Per-vertex `Scattering` for a light of unit intensity.
    @location(1) rayleigh: vec3<f32>,
    @location(2) mie: vec3<f32>,
    @location(3) transmittance: vec3<f32>,
    @location(5) multiple: vec3<f32>,
}

struct SkyOut {
    @builtin(position) clip: vec4<f32>,
    // Camera-relative world position, metres.
    @location(0) world: vec3<f32>,
    @location(1) rayleigh: vec3<f32>,
    @location(2) mie: vec3<f32>,
    @location(3) transmittance: vec3<f32>,
    @location(4) multiple: vec3<f32>,
}

@vertex
fn vs_main(in: SkyIn) -> SkyOut {
    let world = world_position(in.position);
    return SkyOut(
        globals.clip_from_world * vec4<f32>(world, 1.0),
        world,
        in.rayleigh,
        in.mie,
        in.transmittance,
        in.multiple,
    );
}

// Blended as destination * source: space and stars seen through the air.
@fragment
fn fs_transmit(in: SkyOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.transmittance, 1.0);
}

@fragment
fn fs_light(in: SkyOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in_scattered(in.rayleigh, in.mie, in.multiple, in.world), 0.0);
}
