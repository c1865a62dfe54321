// Ground spheres (src/render/ground.rs): a depth pass that also paints the
// disc black, then one additive pass per light.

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
    out.normal = (body.model * vec4<f32>(in.position, 0.0)).xyz;
    out.rayleigh = in.rayleigh;
    out.mie = in.mie;
    out.transmittance = in.transmittance;
    out.sunlight = in.sunlight;
    out.multiple = in.multiple;
    out.skylight = in.skylight;
    out.vertex_distance = length(world);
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

@fragment
fn fs_lit(in: GroundOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let irradiance = light.irradiance.rgb;
    let cosine = max(dot(n, light.to_light.xyz), 0.0);
    // Lambertian surface: radiance albedo / pi times the irradiance that
    // gets through the air, from the light and from the sky, dimmed again
    // on the way to the camera.
    let air = shorten(in);
    let received = in.sunlight * cosine + in.skylight;
    let reflected = body.albedo.rgb / PI * irradiance * received * air.transmittance;
    let scattered = in_scattered(air.rayleigh, air.mie, air.multiple, in.world);
    return vec4<f32>(reflected + scattered, 0.0);
}
