// Stars (src/render/star.rs): one camera-facing quad per star, wide enough
// for its glow, shaded per pixel from the angle to the star's centre. Keep
// `StarIn` in sync with `StarDraw` in systems/src/frame.rs;
// src/render/layout.rs checks that they agree.

struct StarIn {
    // Centre relative to the camera (m), world axes; w is the radius (m).
    @location(0) centre_radius: vec4<f32>,
    // Radiance of the disc, linear RGB; w is the share of the disc seen past
    // the bodies in front, which dims the glow.
    @location(1) radiance: vec4<f32>,
}

struct StarOut {
    @builtin(position) clip: vec4<f32>,
    // Camera-relative world position on the quad, metres.
    @location(0) world: vec3<f32>,
    // Unit direction to the star's centre.
    @location(1) @interpolate(flat) centre: vec3<f32>,
    // x: angular radius of the disc as drawn (at least a pixel), radians;
    // y: glow extent, radians; z: the true angular radius, radians.
    @location(2) @interpolate(flat) angles: vec3<f32>,
    @location(3) @interpolate(flat) radiance: vec3<f32>,
    @location(4) @interpolate(flat) seen: f32,
}

// Glow radiance is GLOW * E / angle^2, E the star's irradiance at the camera:
// a point-spread function standing in for scattering in the eye and lens.
const GLOW: f32 = 1e-5;
// The glow's quad ends where it falls to this radiance.
const GLOW_FLOOR: f32 = 1e-3;
// Widest glow, radians, so a bright star does not cover the whole view.
const GLOW_MAX: f32 = 0.6;

fn irradiance(radiance: vec3<f32>, angular_radius: f32) -> vec3<f32> {
    return radiance * PI * angular_radius * angular_radius;
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32, in: StarIn) -> StarOut {
    let distance = length(in.centre_radius.xyz);
    let centre = in.centre_radius.xyz / max(distance, 1e-30);
    let radius = in.centre_radius.w;
    // The camera inside a star sees no disc; the quad is then left empty.
    let inside = radius >= distance;
    let angular = asin(clamp(radius / max(distance, 1e-30), 0.0, 1.0));
    let drawn = max(angular, globals.pixel.x);
    let brightest = max(max(in.radiance.r, in.radiance.g), in.radiance.b);
    let glow = clamp(sqrt(GLOW * PI * angular * angular * brightest / GLOW_FLOOR), 2.0 * drawn, GLOW_MAX);
    // A basis perpendicular to the centre direction, from whichever axis is
    // not nearly parallel to it.
    let helper = select(vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0), abs(centre.y) > 0.9);
    let u = normalize(cross(centre, helper));
    let v = cross(centre, u);
    let corner = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    )[index % 6u];
    let spread = tan(glow) * select(1.0, 0.0, inside);
    let world = (centre + (u * corner.x + v * corner.y) * spread) * distance;
    var out: StarOut;
    out.clip = globals.clip_from_world * vec4<f32>(world, 1.0);
    out.world = world;
    out.centre = centre;
    out.angles = vec3<f32>(drawn, glow, angular);
    out.radiance = in.radiance.rgb;
    out.seen = in.radiance.w;
    return out;
}

@fragment
fn fs_main(in: StarOut) -> @location(0) vec4<f32> {
    let direction = normalize(in.world);
    // atan2 keeps small angles accurate where acos of a dot product would not.
    let angle = atan2(length(cross(direction, in.centre)), dot(direction, in.centre));
    let drawn = in.angles.x;
    let pixel = globals.pixel.x;
    // A disc narrower than a pixel is drawn a pixel wide and dimmed to keep
    // its irradiance.
    let dimming = (in.angles.z / drawn) * (in.angles.z / drawn);
    let coverage = clamp((drawn - angle) / pixel + 0.5, 0.0, 1.0);
    let disc = in.radiance * dimming * coverage;
    let fade = max(1.0 - (angle / in.angles.y) * (angle / in.angles.y), 0.0);
    let glow = GLOW * in.seen * irradiance(in.radiance, in.angles.z) / (angle * angle + drawn * drawn) * fade * fade;
    return vec4<f32>(disc + glow, 0.0);
}
