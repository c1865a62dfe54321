//! The renderer on a real adapter (lavapipe or llvmpipe will do): a small
//! synthetic planet with table-computed colours, drawn headless and checked
//! for what a viewer would see. With no adapter these tests fail, naming
//! what to install; they are never skipped.

use std::path::Path;
use std::sync::Arc;

use bevy_ecs::entity::Entity;
use glam::{DVec3, Mat4, Quat, Vec3};
use orrery::gpu::{self, Gpu};
use orrery::offscreen::{Headless, Image};
use orrery::render::{ColourKind, FrameProblem, RenderError};
use orrery_systems::atmosphere::{Atmosphere, OpticalDepthTable, Scattering, scatter};
use orrery_systems::frame::{
    BodyDraw, BodyLight, BodyUniform, CameraData, FrameData, LightUniform, MAX_OCCLUDERS,
    ShellMesh, StarDraw,
};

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
    let world_from_body = Mat4::from_translation((placement.body - placement.camera).as_vec3());
    let star_direction = placement.orientation * pixel_direction(STAR_PIXEL);
    let star_centre = star_direction.as_dvec3() * STAR_DISTANCE_M;
    FrameData {
        camera: CameraData {
            orientation: placement.orientation,
            fov_y_radians: FOV_Y_RADIANS,
            exposure: 1.0,
        },
        bodies: vec![BodyDraw {
            body: Entity::from_raw_u32(7).expect("a valid index"),
            uniform: BodyUniform::new(
                world_from_body,
                Vec3::new(0.25, 0.3, 0.35),
                [
                    atmosphere.planet_radius,
                    atmosphere.top_radius,
                    atmosphere.mie_g,
                    1.0,
                ],
            ),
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
