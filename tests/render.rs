//! The renderer on a real adapter (lavapipe or llvmpipe will do): a small
//! synthetic planet with table-computed colours, drawn headless and checked
//! for what a viewer would see. With no adapter these tests fail, naming
//! what to install; they are never skipped.

use std::path::Path;
use std::sync::Arc;

use bevy_ecs::entity::Entity;
use glam::{DVec3, Quat, Vec3};
use orrery::gpu::{self, Gpu};
use orrery::offscreen::{Headless, Image};
use orrery::render::{ColourKind, FrameProblem, RenderError};
use orrery_systems::atmosphere::{Atmosphere, OpticalDepthTable, Scattering, scatter};
use orrery_systems::body::{Orientation, Radius, WorldPosition};
use orrery_systems::camera::{Camera, CameraRig, Viewport, look_rotation};
use orrery_systems::clock::Clock;
use orrery_systems::frame::{
    BodyDraw, BodyLight, BodyUniform, CameraData, FrameData, LightUniform, MAX_OCCLUDERS,
    ShellMesh, StarDraw, SurfaceUniform,
};
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;

const WIDTH: u32 = 96;
const HEIGHT: u32 = 64;
const FOV_Y_RADIANS: f32 = 50.0 * std::f32::consts::PI / 180.0;
/// The Sun at 1 AU in the renderer's units.
const SUN_IRRADIANCE: f32 = 20.0;
/// Camera distance from the planet's centre, in planet radii.
const CAMERA_RADII: f64 = 3.0;
/// The marker star: its pixel, and radiance in renderer units.
const STAR_PIXEL: (u32, u32) = (14, 10);
const STAR_RADIANCE: f32 = 50.0;
const STAR_DISTANCE_M: f64 = 1e12;
/// Its angular radius, radians: about a pixel and a half.
const STAR_ANGULAR_RADIUS: f64 = 0.02;

fn headless() -> Headless {
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.describe());
    Headless::new(gpu).unwrap_or_else(|e| panic!("{e}"))
}

/// A UV sphere, counter-clockwise seen from outside.
fn sphere(radius: f32, rings: u32, segments: u32) -> ShellMesh {
    let mut positions = Vec::new();
    for ring in 0..=rings {
        let theta = std::f32::consts::PI * ring as f32 / rings as f32;
        for segment in 0..=segments {
            let phi = std::f32::consts::TAU * segment as f32 / segments as f32;
            positions.push(
                radius
                    * Vec3::new(
                        theta.sin() * phi.cos(),
                        theta.cos(),
                        theta.sin() * phi.sin(),
                    ),
            );
        }
    }
    let index = |ring: u32, segment: u32| ring * (segments + 1) + segment;
    let mut indices = Vec::new();
    for ring in 0..rings {
        for segment in 0..segments {
            let a = index(ring, segment);
            let b = index(ring + 1, segment);
            let c = index(ring, segment + 1);
            let d = index(ring + 1, segment + 1);
            indices.extend([a, c, d, a, d, b]);
        }
    }
    ShellMesh { positions, indices }
}

/// One arrangement of the scene: world positions in f64 metres, the
/// camera's orientation and the direction to the light (world axes, which
/// are also the body's).
struct Placement {
    body: DVec3,
    camera: DVec3,
    orientation: Quat,
    to_light: Vec3,
}

impl Placement {
    /// The camera on the body's +z side, looking down -z at it, with the
    /// light from +x (the right of the image).
    fn at(body: DVec3) -> Self {
        let radius = f64::from(Atmosphere::earth().planet_radius);
        Self {
            body,
            camera: body + DVec3::new(0.0, 0.0, CAMERA_RADII * radius),
            orientation: Quat::IDENTITY,
            to_light: Vec3::X,
        }
    }

    /// The camera 1 km above the ground on the body's +z side, looking
    /// straight up, with the Sun 63 degrees high.
    fn noon_on_the_ground() -> Self {
        let radius = f64::from(Atmosphere::earth().planet_radius);
        Self {
            body: DVec3::ZERO,
            camera: DVec3::new(0.0, 0.0, radius + 1000.0),
            // Turns the camera's -z onto +z.
            orientation: Quat::from_rotation_x(std::f32::consts::PI),
            to_light: Vec3::new(0.5, 0.0, 1.0).normalize(),
        }
    }
}

/// The planet, its sky and the marker star in the upper left, built the way
/// `extract_frame` does: positions subtracted in f64, then made f32.
fn scene(placement: &Placement, revision: u64) -> FrameData {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).expect("Earth is valid");
    let to_light = placement.to_light;
    let camera_body = (placement.camera - placement.body).as_vec3();
    let ground = sphere(atmosphere.planet_radius, 24, 48);
    let sky = sphere(atmosphere.top_radius, 24, 48);
    let colours = |mesh: &ShellMesh| -> Vec<Scattering> {
        mesh.positions
            .iter()
            .map(|&vertex| scatter(&atmosphere, &table, camera_body, vertex, to_light, 4))
            .collect()
    };
    // Transmittance toward the light from the table's optical lengths.
    let sunlight = ground
        .positions
        .iter()
        .map(|&vertex| {
            let [_, rayleigh, _, mie] =
                table.lookup(vertex.length(), vertex.normalize().dot(to_light));
            let depth = atmosphere.rayleigh_scattering * rayleigh + atmosphere.mie_extinction * mie;
            Vec3::new((-depth.x).exp(), (-depth.y).exp(), (-depth.z).exp())
        })
        .collect();
    let star_direction = placement.orientation * pixel_direction(STAR_PIXEL);
    let star_centre = star_direction.as_dvec3() * STAR_DISTANCE_M;
    FrameData {
        camera: CameraData {
            orientation: placement.orientation,
            fov_y_radians: FOV_Y_RADIANS,
            exposure: 1.0,
            altitude_m: (placement.camera - placement.body).length() as f32
                - atmosphere.planet_radius,
        },
        bodies: vec![BodyDraw {
            body: Entity::from_raw_u32(7).expect("a valid index"),
            uniform: BodyUniform::new(
                Quat::IDENTITY,
                placement.camera - placement.body,
                Vec3::new(0.25, 0.3, 0.35),
                [
                    atmosphere.planet_radius,
                    atmosphere.top_radius,
                    atmosphere.mie_g,
                    1.0,
                ],
            ),
            // The flat albedo above: the procedural ground has tests of
            // its own.
            surface: SurfaceUniform::new(None, false, atmosphere.planet_radius, DVec3::ZERO, 16),
            albedo_map: None,
            ground: Arc::new(ground.clone()),
            sky: Some(Arc::new(sky.clone())),
            lights: vec![BodyLight {
                uniform: LightUniform {
                    to_light: to_light.extend(0.0).to_array(),
                    irradiance: [SUN_IRRADIANCE; 4],
                    // No star's disc: nothing to eclipse.
                    star: [0.0; 4],
                    occluders: [[0.0; 4]; MAX_OCCLUDERS],
                },
                ground: Arc::new(colours(&ground)),
                sky: Arc::new(colours(&sky)),
                ground_sunlight: Arc::new(sunlight),
                // Single scattering: the ground is lit by the light alone.
                ground_skylight: Arc::default(),
                revision,
            }],
        }],
        stars: vec![StarDraw {
            centre_radius: star_centre
                .as_vec3()
                .extend((STAR_DISTANCE_M * STAR_ANGULAR_RADIUS) as f32)
                .to_array(),
            radiance: [STAR_RADIANCE; 4],
        }],
    }
}

/// The direction through a pixel's centre in camera space.
fn pixel_direction((x, y): (u32, u32)) -> Vec3 {
    let aspect = WIDTH as f32 / HEIGHT as f32;
    let half = (FOV_Y_RADIANS / 2.0).tan();
    let ndc_x = (x as f32 + 0.5) / WIDTH as f32 * 2.0 - 1.0;
    let ndc_y = 1.0 - (y as f32 + 0.5) / HEIGHT as f32 * 2.0;
    Vec3::new(ndc_x * half * aspect, ndc_y * half, -1.0).normalize()
}

fn render(headless: &mut Headless, frame: &FrameData, name: &str) -> Image {
    let image = headless
        .render(frame, WIDTH, HEIGHT)
        .unwrap_or_else(|e| panic!("{e}"));
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.png"));
    image.write_png(&path).unwrap_or_else(|e| panic!("{e}"));
    image
}

/// One scene, drawn on a device of its own.
fn render_once(placement: &Placement, name: &str) -> Image {
    render(&mut headless(), &scene(placement, 1), name)
}

fn rgb(image: &Image, x: u32, y: u32) -> [f32; 3] {
    let [r, g, b, _] = image.pixel(x, y).expect("inside the image");
    [f32::from(r), f32::from(g), f32::from(b)]
}

/// Mean of the three channels over a square of side `2 * half + 1`.
fn mean_brightness(image: &Image, (cx, cy): (u32, u32), half: u32) -> f32 {
    let mut total = 0.0;
    let mut count = 0.0;
    for y in cy - half..=cy + half {
        for x in cx - half..=cx + half {
            total += rgb(image, x, y).iter().sum::<f32>() / 3.0;
            count += 1.0;
        }
    }
    total / count
}

/// The planet's disc, centred, with a radius of asin(1/3) of the view.
fn planet_pixels() -> (u32, u32, u32) {
    let radius = ((1.0 / CAMERA_RADII).asin().tan() / (f64::from(FOV_Y_RADIANS) / 2.0).tan()
        * f64::from(HEIGHT)
        / 2.0) as u32;
    (WIDTH / 2, HEIGHT / 2, radius)
}

#[test]
fn lit_side_is_bright_and_night_side_dark() {
    let image = render_once(&Placement::at(DVec3::ZERO), "planet");
    let (cx, cy, radius) = planet_pixels();
    let lit = mean_brightness(&image, (cx + radius / 2, cy), 2);
    let night = mean_brightness(&image, (cx - radius / 2, cy), 2);
    assert!(lit > 60.0, "lit side {lit}");
    assert!(night < 3.0, "night side {night}");
}

#[test]
fn the_noon_zenith_from_the_ground_is_blue() {
    let image = render_once(&Placement::noon_on_the_ground(), "zenith");
    let [r, g, b] = rgb(&image, WIDTH / 2, HEIGHT / 2);
    assert!(b > g && g > r && b > 60.0, "zenith {r} {g} {b}");
}

#[test]
fn empty_space_is_black_but_for_stars() {
    let image = render_once(&Placement::at(DVec3::ZERO), "space");
    // The corners on the right, below and above, far from the planet and
    // the marker star: only the faint starfield may be there.
    let mut corner = Vec::new();
    for (x0, y0) in [(WIDTH - 12, 0), (WIDTH - 12, HEIGHT - 12), (0, HEIGHT - 12)] {
        for y in y0..y0 + 12 {
            for x in x0..x0 + 12 {
                corner.push(rgb(&image, x, y).into_iter().fold(0.0, f32::max));
            }
        }
    }
    let black = corner.iter().filter(|&&v| v == 0.0).count();
    assert!(
        black * 10 >= corner.len() * 8,
        "{black} of {} black",
        corner.len()
    );
    let brightest = corner.iter().copied().fold(0.0, f32::max);
    // The starfield peaks at radiance 0.06: about 41 after the tone map,
    // in PBR Neutral's toe.
    assert!(brightest < 80.0, "a background star at {brightest}");
}

#[test]
fn the_star_disc_is_where_its_direction_says() {
    let image = render_once(&Placement::at(DVec3::ZERO), "star");
    let (sx, sy) = STAR_PIXEL;
    let [r, g, b] = rgb(&image, sx, sy);
    assert!(
        r > 250.0 && g > 250.0 && b > 250.0,
        "disc centre {r} {g} {b}"
    );
    // The disc is about three pixels wide; six pixels out is the fading glow.
    let beyond = mean_brightness(&image, (sx + 6, sy + 6), 0);
    assert!(beyond < 100.0, "six pixels from the disc {beyond}");
    // The centroid of the saturated disc.
    let saturated: Vec<(u32, u32)> = (0..HEIGHT / 2)
        .flat_map(|y| (0..WIDTH / 3).map(move |x| (x, y)))
        .filter(|&(x, y)| rgb(&image, x, y).iter().all(|&v| v > 250.0))
        .collect();
    assert!(!saturated.is_empty());
    let n = saturated.len() as f32;
    let mean_x = saturated.iter().map(|p| p.0 as f32).sum::<f32>() / n;
    let mean_y = saturated.iter().map(|p| p.1 as f32).sum::<f32>() / n;
    assert!(
        (mean_x - sx as f32).abs() <= 1.0 && (mean_y - sy as f32).abs() <= 1.0,
        "disc centred at ({mean_x}, {mean_y}), {n} pixels"
    );
    // Partly covered edge pixels saturate too, but the disc stays small.
    assert!(n <= 25.0, "a disc of {n} pixels");
}

#[test]
fn a_body_far_from_the_origin_looks_the_same() {
    let mut headless = headless();
    let near = render(
        &mut headless,
        &scene(&Placement::at(DVec3::ZERO), 1),
        "origin",
    );
    // Far along an uneven direction, so no coordinate is round.
    let far_body =
        DVec3::new(0.8, -0.36, 0.48).normalize() * 1e11 + DVec3::new(1234.5, 67.25, -890.125);
    let far = render(&mut headless, &scene(&Placement::at(far_body), 1), "far");
    let differences: Vec<u32> = near
        .rgba
        .iter()
        .zip(&far.rgba)
        .map(|(&a, &b)| u32::from(a.abs_diff(b)))
        .collect();
    let largest = differences.iter().copied().max().unwrap_or(0);
    let mean = differences.iter().sum::<u32>() as f64 / differences.len() as f64;
    assert!(
        largest <= 2 && mean < 0.05,
        "largest {largest}, mean {mean}"
    );
    // And the image is not empty, so the comparison means something.
    let (cx, cy, radius) = planet_pixels();
    assert!(mean_brightness(&near, (cx + radius / 2, cy), 2) > 60.0);
}

#[test]
fn colours_are_uploaded_again_only_for_a_new_revision() {
    let mut headless = headless();
    let original = scene(&Placement::at(DVec3::ZERO), 1);
    let first = render(&mut headless, &original, "revision-1");
    // No sunlight in the colours, under the same revision: the cached
    // colours are still drawn, until the revision changes. The clone
    // shares the meshes, so only the colours differ.
    let mut frame = original.clone();
    let dark: Vec<Vec3> = frame.bodies[0].lights[0]
        .ground_sunlight
        .iter()
        .map(|_| Vec3::ZERO)
        .collect();
    frame.bodies[0].lights[0].ground_sunlight = Arc::new(dark);
    let cached = render(&mut headless, &frame, "revision-1-cached");
    assert_eq!(first, cached);
    frame.bodies[0].lights[0].revision = 2;
    let uploaded = render(&mut headless, &frame, "revision-2");
    let (cx, cy, radius) = planet_pixels();
    let sunlit = mean_brightness(&first, (cx + radius / 2, cy), 2);
    let lit = mean_brightness(&uploaded, (cx + radius / 2, cy), 2);
    // What is left is the air's in-scattering alone.
    assert!(
        lit < sunlit - 40.0,
        "sunlit {sunlit}, without sunlight {lit}"
    );
}

#[test]
fn colours_that_do_not_match_the_mesh_are_an_error() {
    let mut headless = headless();
    let mut frame = scene(&Placement::at(DVec3::ZERO), 1);
    let light = &mut frame.bodies[0].lights[0];
    light.ground = Arc::new(light.ground[1..].to_vec());
    match headless.render(&frame, WIDTH, HEIGHT) {
        Err(orrery::offscreen::HeadlessError::Render(RenderError::Frame(error))) => {
            let message = error.to_string();
            assert!(message.contains("ground"), "{message}");
            assert!(
                matches!(
                    error.problem,
                    FrameProblem::ColourCount {
                        colours: ColourKind::Ground,
                        ..
                    }
                ),
                "{error:?}"
            );
        }
        other => panic!("expected a frame error, got {other:?}"),
    }
}

/// Two lights from the same direction, each with half the irradiance, add
/// up to one: the second light's passes add exactly where the first drew.
#[test]
fn lights_add_up() {
    let mut headless = headless();
    let one = scene(&Placement::at(DVec3::ZERO), 1);
    let mut two = one.clone();
    let body = &mut two.bodies[0];
    body.lights[0].uniform.irradiance = [SUN_IRRADIANCE / 2.0; 4];
    body.lights.push(body.lights[0].clone());
    let single = render(&mut headless, &one, "one-light");
    let double = render(&mut headless, &two, "two-lights");
    let largest = single
        .rgba
        .iter()
        .zip(&double.rgba)
        .map(|(&a, &b)| a.abs_diff(b))
        .max()
        .unwrap_or(0);
    assert!(largest <= 1, "largest difference {largest}");
}

// Numbers at the edges: the whole pipeline, from scene text through the
// simulation's frame schedule to pixels, far from the origin, a millimetre
// above the ground, and for bodies of 1 m and 10^9 m.

/// The planet's name in the edge scenes.
const WORLD: &str = "World";
/// Its distance from its star, metres: 1 AU.
const WORLD_ORBIT_M: f64 = 1.49598e11;

/// A star and one planet of `radius_m` at 1 AU round it, with the Earth's
/// air scaled to its size, a tilted, turned spin and a pale ground. With
/// `star_from_origin_m` the star orbits an airless speck at the world's
/// origin at that distance, so that the whole system sits that far out,
/// along an uneven direction.
fn edge_scene(radius_m: f64, star_from_origin_m: Option<f64>) -> Scene {
    let air = Atmosphere::earth().scaled_to(radius_m as f32);
    let rgb = |v: Vec3| format!("({:?}, {:?}, {:?})", v.x, v.y, v.z);
    let (anchor, star_orbit) = match star_from_origin_m {
        Some(distance_m) => (
            "(name: \"Anchor\", radius_m: 1.0),".to_string(),
            format!(
                "parent: Some(\"Anchor\"), orbit: Some((semi_major_axis_m: {distance_m:?}, \
                 inclination_deg: 37.0, ascending_node_deg: 123.0, phase_deg: 45.0, \
                 period_days: 1e12)),"
            ),
        ),
        None => (String::new(), String::new()),
    };
    let text = format!(
        "(bodies: [
            {anchor}
            (
                name: \"Sun\", radius_m: 6.957e8, {star_orbit}
                star: Some((temperature_k: 5772.0, luminosity_suns: 1.0)),
            ),
            (
                name: \"{WORLD}\", parent: Some(\"Sun\"), radius_m: {radius_m:?},
                albedo: (0.3, 0.3, 0.3),
                orbit: Some((semi_major_axis_m: {WORLD_ORBIT_M:?}, period_days: 365.256, phase_deg: 30.0)),
                spin: Some((period_hours: 23.9345, axial_tilt_deg: 23.44, phase_deg: 71.3)),
                atmosphere: Some(Layers(
                    height_m: {height:?},
                    rayleigh_scattering_per_m: {rayleigh},
                    rayleigh_scale_height_m: {rayleigh_height:?},
                    mie_scattering_per_m: {mie},
                    mie_extinction_per_m: {mie_extinction},
                    mie_scale_height_m: {mie_height:?},
                    mie_g: {g:?},
                    ozone_absorption_per_m: {ozone},
                    ozone_center_height_m: {ozone_height:?},
                    ozone_width_m: {ozone_width:?},
                )),
            ),
        ])",
        height = air.thickness(),
        rayleigh = rgb(air.rayleigh_scattering),
        rayleigh_height = air.rayleigh_scale_height,
        mie = rgb(air.mie_scattering),
        mie_extinction = rgb(air.mie_extinction),
        mie_height = air.mie_scale_height,
        g = air.mie_g,
        ozone = rgb(air.ozone_absorption),
        ozone_height = air.ozone_center_height,
        ozone_width = air.ozone_width,
    );
    Scene::parse(&text, "edge scene").unwrap_or_else(|e| panic!("{e}"))
}

/// A simulation of `scene` at the test's image size, its clock stopped.
fn edge_simulation(scene: &Scene) -> (Simulation, Entity) {
    let mut sim = Simulation::with_default_meshes(scene);
    sim.world.insert_resource(Viewport {
        width_px: WIDTH,
        height_px: HEIGHT,
    });
    sim.world.resource_mut::<Clock>().paused = true;
    sim.update(0.0);
    let world = sim.body_named(WORLD).unwrap_or_else(|e| panic!("{e}"));
    (sim, world)
}

/// Runs a frame with the camera at `rig` and draws it, after checking that
/// the frame data holds only finite numbers.
fn edge_render(headless: &mut Headless, sim: &mut Simulation, rig: CameraRig, name: &str) -> Image {
    sim.world.insert_resource(rig);
    sim.update(0.0);
    if let Some(problem) = sim.frame().first_non_finite() {
        panic!("{name}: {problem}");
    }
    assert!(!sim.frame().bodies.is_empty(), "{name}: nothing drawn");
    render(headless, sim.frame(), name)
}

/// The largest difference of any channel between two pictures, and the
/// mean over every channel.
fn difference(a: &Image, b: &Image) -> (u8, f64) {
    let largest = a.rgba.iter().zip(&b.rgba).map(|(&x, &y)| x.abs_diff(y));
    let sum: u64 = largest.clone().map(u64::from).sum();
    (largest.max().unwrap_or(0), sum as f64 / a.rgba.len() as f64)
}

/// Mean red, green and blue over rows `rows` of the picture.
fn mean_rgb(image: &Image, rows: std::ops::Range<u32>) -> [f32; 3] {
    let mut sum = [0.0; 3];
    let count = (rows.len() as u32 * image.width) as f32;
    for y in rows {
        for x in 0..image.width {
            for (total, value) in sum.iter_mut().zip(rgb(image, x, y)) {
                *total += value / count;
            }
        }
    }
    sum
}

/// A place on the ground by day, on the sphere over a vertex of the drawn
/// ground (where the two meet), with the star 20 degrees up: the place,
/// world metres, and the world directions of its up and of the horizon a
/// quarter turn from the star.
struct Site {
    ground: DVec3,
    up: DVec3,
    across: DVec3,
}

impl Site {
    fn by_day(sim: &mut Simulation, world: Entity) -> Self {
        let centre = sim.world.get::<WorldPosition>(world).unwrap().0;
        let orientation = sim.world.get::<Orientation>(world).unwrap().0;
        let radius = sim.world.get::<Radius>(world).unwrap().0;
        let sun = sim.body_named("Sun").unwrap();
        let sun = sim.world.get::<WorldPosition>(sun).unwrap().0;
        let to_sun = orientation.inverse() * (sun - centre).normalize();
        let drawn = sim.frame().bodies.iter().find(|b| b.body == world);
        let up = drawn
            .expect("the planet drawn")
            .ground
            .positions
            .iter()
            .map(|p| p.as_dvec3().normalize())
            .min_by(|a, b| {
                let off = |up: &DVec3| (up.dot(to_sun) - 20f64.to_radians().sin()).abs();
                off(a).total_cmp(&off(b))
            })
            .unwrap();
        Self {
            ground: centre + orientation * up * radius,
            up: orientation * up,
            across: orientation * up.cross(to_sun).normalize(),
        }
    }

    /// The camera `altitude_m` above the site, moved `aside_m` along the
    /// horizon, looking `pitch_rad` above it.
    fn camera(&self, altitude_m: f64, aside_m: f64, pitch_rad: f64) -> CameraRig {
        let forward = self.across * pitch_rad.cos() + self.up * pitch_rad.sin();
        CameraRig::Absolute {
            position_m: self.ground + self.up * altitude_m + self.across.cross(self.up) * aside_m,
            orientation: look_rotation(forward, self.up),
        }
    }
}

/// A millimetre over the site, looking along the horizon: sky above, lit
/// and blue, and ground below, lit. Moved along the ground by a millimetre
/// and by float-unfriendly steps up to a ten-millionth of the radius, which
/// cross f32's spacing at that distance from the centre, the picture does
/// not change, and looking down every pixel is ground. Every frame's data
/// is all finite numbers, at the ground and under it too.
fn assert_a_millimetre_up_is_steady(sim: &mut Simulation, world: Entity, label: &str) {
    let mut headless = headless();
    let site = Site::by_day(sim, world);
    let horizon = edge_render(
        &mut headless,
        sim,
        site.camera(1e-3, 0.0, 0.0),
        &format!("{label}-1mm"),
    );
    let [r, g, b] = mean_rgb(&horizon, 0..HEIGHT / 4);
    assert!(b > 40.0 && b > r && g > r, "{label}: sky {r} {g} {b}");
    let ground = mean_rgb(&horizon, HEIGHT * 3 / 4..HEIGHT);
    assert!(
        ground.iter().all(|&c| c > 20.0),
        "{label}: ground {ground:?}"
    );
    for altitude_m in [0.0, -1e-3] {
        edge_render(
            &mut headless,
            sim,
            site.camera(altitude_m, 0.0, 0.0),
            &format!("{label}-{altitude_m}m"),
        );
    }
    let largest_m = 1e-7 * sim.world.get::<Radius>(world).unwrap().0;
    let steps = [0.0, 1e-3, 0.0291 * largest_m, 0.3713 * largest_m, largest_m];
    for aside_m in steps.into_iter().filter(|&step| step <= largest_m) {
        let down = edge_render(
            &mut headless,
            sim,
            site.camera(1e-3, aside_m, -1.0),
            &format!("{label}-1mm-down-{aside_m}m"),
        );
        let darkest = (0..HEIGHT)
            .flat_map(|y| (0..WIDTH).map(move |x| (x, y)))
            .map(|(x, y)| rgb(&down, x, y).into_iter().fold(f32::MAX, f32::min))
            .fold(f32::MAX, f32::min);
        assert!(
            darkest > 20.0,
            "{label}: {aside_m} m aside, a pixel of the ground at {darkest}"
        );
        let moved = edge_render(
            &mut headless,
            sim,
            site.camera(1e-3, aside_m, 0.0),
            &format!("{label}-1mm-aside-{aside_m}m"),
        );
        let (largest, mean) = difference(&horizon, &moved);
        assert!(
            largest <= 2 && mean < 0.1,
            "{label}: {aside_m} m aside, largest {largest}, mean {mean}"
        );
    }
}

/// Three radii from the centre on the day side, looking at the centre,
/// the camera sees a lit disc in dark space, and the same picture when
/// moved a hundred-millionth of a radius aside.
fn assert_the_disc_is_lit(sim: &mut Simulation, world: Entity, label: &str) {
    let mut headless = headless();
    let radius = sim.world.get::<Radius>(world).unwrap().0;
    let centre = sim.world.get::<WorldPosition>(world).unwrap().0;
    let sun = sim.body_named("Sun").unwrap();
    let to_sun = (sim.world.get::<WorldPosition>(sun).unwrap().0 - centre).normalize();
    let place = |offset: DVec3| CameraRig::Absolute {
        position_m: centre + to_sun * 3.0 * radius + offset,
        orientation: look_rotation(-to_sun, to_sun.any_orthonormal_vector()),
    };
    let image = edge_render(&mut headless, sim, place(DVec3::ZERO), label);
    let (cx, cy, _) = planet_pixels();
    assert!(
        mean_brightness(&image, (cx, cy), 2) > 60.0,
        "{label}: the disc's centre"
    );
    assert!(
        mean_brightness(&image, (4, 4), 3) < 20.0,
        "{label}: space in the corner"
    );
    let moved = edge_render(
        &mut headless,
        sim,
        place(to_sun.any_orthonormal_vector() * 1e-8 * radius),
        &format!("{label}-aside"),
    );
    let (largest, mean) = difference(&image, &moved);
    assert!(
        largest <= 2 && mean < 0.1,
        "{label}: largest {largest}, mean {mean}"
    );
}

#[test]
fn edges_the_camera_far_from_the_origin_sees_what_it_sees_at_the_origin() {
    let mut headless = headless();
    let (mut near, near_world) = edge_simulation(&edge_scene(6.36e6, None));
    let (mut far, far_world) = edge_simulation(&edge_scene(6.36e6, Some(1e12)));
    let far_camera = far.world.resource::<Camera>().position.length();
    // The star 10^12 m out and the planet 1 AU from it.
    assert!(far_camera > 0.8e12, "the camera {far_camera} m out");
    for (label, altitude_m, pitch_rad) in [("ground", 2.0, 0.1), ("orbit", 2e6, -1.2)] {
        let mut draw = |sim: &mut Simulation, world, name: &str| {
            let site = Site::by_day(sim, world);
            edge_render(
                &mut headless,
                sim,
                site.camera(altitude_m, 0.0, pitch_rad),
                &format!("far-{label}-{name}"),
            )
        };
        let at_origin = draw(&mut near, near_world, "origin");
        let out_there = draw(&mut far, far_world, "1e12");
        let (largest, mean) = difference(&at_origin, &out_there);
        assert!(
            largest <= 2 && mean < 0.05,
            "{label}: largest {largest}, mean {mean}"
        );
        assert!(
            mean_brightness(&at_origin, (WIDTH / 2, HEIGHT * 3 / 4), 4) > 20.0,
            "{label}: the ground"
        );
    }
    assert_a_millimetre_up_is_steady(&mut far, far_world, "far");
}

#[test]
fn edges_a_millimetre_above_the_ground_sky_and_ground_are_steady() {
    let (mut sim, world) = edge_simulation(&edge_scene(6.36e6, None));
    assert_a_millimetre_up_is_steady(&mut sim, world, "earth");
}

#[test]
fn edges_a_body_of_one_metre_draws() {
    let (mut sim, world) = edge_simulation(&edge_scene(1.0, None));
    assert_the_disc_is_lit(&mut sim, world, "1m-orbit");
    assert_a_millimetre_up_is_steady(&mut sim, world, "1m");
}

#[test]
fn edges_a_body_of_a_billion_metres_draws() {
    let (mut sim, world) = edge_simulation(&edge_scene(1e9, None));
    assert_the_disc_is_lit(&mut sim, world, "1e9m-orbit");
    assert_a_millimetre_up_is_steady(&mut sim, world, "1e9m");
}
