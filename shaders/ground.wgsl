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
    out.normal = (body.world_from_body * vec4<f32>(in.position, 0.0)).xyz;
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
    // The eclipse per pixel: an umbra may be narrower than a triangle.
    let received = in.sunlight * (cosine * star_seen(in.world)) + in.skylight;
    let reflected = body.albedo.rgb / PI * irradiance * received * air.transmittance;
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
