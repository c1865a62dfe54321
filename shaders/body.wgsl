// Per-body and per-light constants and the phase functions, shared by the
// ground and sky shaders. Keep `Body` in sync with `BodyUniform` and `Light`
// with `LightUniform` in systems/src/frame.rs (src/render/layout.rs checks
// that they agree), and the phase functions with
// systems/src/atmosphere/phase.rs.

struct Body {
    // Body frame to world axes: the body's rotation alone.
    world_from_body: mat4x4<f32>,
    // The camera in the body frame (metres), as the nearest f32 and what is
    // left of it; w unused.
    camera_high: vec4<f32>,
    camera_low: vec4<f32>,
    // Surface albedo, linear RGB; w unused.
    albedo: vec4<f32>,
    // Planet radius (m), top radius (m), Mie asymmetry g, 1 if there is an
    // atmosphere else 0.
    shape: vec4<f32>,
}

struct Light {
    // Unit vector toward the light, world axes; w unused.
    to_light: vec4<f32>,
    // Irradiance at the body, linear RGB (the Sun at 1 AU is 20); w unused.
    irradiance: vec4<f32>,
    // The star: centre relative to the camera (m), radius (m) in w, 0 for a
    // light with no disc.
    star: vec4<f32>,
    // Spheres that may hide part of the star, as `star`; w 0 past the last.
    occluders: array<vec4<f32>, 4>,
}

@group(1) @binding(0) var<uniform> body: Body;
@group(2) @binding(0) var<uniform> light: Light;

// Rayleigh phase function 3 / (16 pi) (1 + mu^2), 1/sr.
fn rayleigh_phase(mu: f32) -> f32 {
    return 3.0 / (16.0 * PI) * (1.0 + mu * mu);
}

// Cornette-Shanks phase function, normalised, 1/sr.
fn mie_phase(mu: f32, g: f32) -> f32 {
    let g2 = g * g;
    // The floor keeps g = 1, mu = 1 finite instead of dividing by zero.
    let denominator = max(1.0 + g2 - 2.0 * g * mu, 1e-30);
    return 3.0 / (8.0 * PI) * (1.0 - g2) * (1.0 + mu * mu)
        / ((2.0 + g2) * denominator * sqrt(denominator));
}

// Camera-relative world position (metres) of a body-frame position, as
// `BodyUniform::world_position`: the camera's high part first, which leaves
// a vertex near the camera exact, then the rest, then the rotation.
fn world_position(position: vec3<f32>) -> vec3<f32> {
    let relative = (position - body.camera_high.xyz) - body.camera_low.xyz;
    return (body.world_from_body * vec4<f32>(relative, 0.0)).xyz;
}

// Light scattered toward the camera along the segment whose unit-intensity
// integrals are `rayleigh` and `mie`, with `world` the far end of the
// segment relative to the camera. The phase is evaluated here, per pixel,
// so that the Mie halo around the light stays sharp on a coarse mesh; the
// higher orders, `multiple`, come with theirs applied.
fn in_scattered(rayleigh: vec3<f32>, mie: vec3<f32>, multiple: vec3<f32>, world: vec3<f32>) -> vec3<f32> {
    let mu = dot(normalize(world), light.to_light.xyz);
    return light.irradiance.rgb
        * (rayleigh * rayleigh_phase(mu) + mie * mie_phase(mu, body.shape.z) + multiple);
}
