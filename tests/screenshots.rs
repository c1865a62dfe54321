//! Every shipped view rendered headless and compared with its stored
//! snapshot, plus checks of what a viewer must see that hold whatever the
//! snapshots say: a blue noon sky on Earth, a red-orange horizon at sunset,
//! a butterscotch noon sky on Mars, Titan orange from the ground, a dark
//! night side and black space, and the four eclipses: each darker than the
//! same view without its eclipse.
//!
//! Runs on any adapter, software ones included. A failed comparison writes
//! the actual image and the difference to target/snapshots/; set
//! `ORRERY_UPDATE_SNAPSHOTS=1` to store the current images as the
//! references.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use orrery::gpu::{self, Gpu};
use orrery::offscreen::screenshot::render_view;
use orrery::offscreen::{Headless, Image};
use orrery_systems::scene::Scene;
use orrery_systems::tables::Orders;
use orrery_systems::view::ViewSpec;

/// Small images keep software rendering quick.
const SIZE: (u32, u32) = (160, 90);
/// Coarser meshes than the window's, for the same reason.
const SUBDIVISIONS: u32 = 5;
/// Largest mean absolute difference from the snapshot, in 8-bit levels per
/// channel: room for rounding between software and hardware rasterisers,
/// far below what a change of colour or framing makes.
const MEAN_TOLERANCE: f64 = 2.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One device for all the tests in this file; they take turns with it.
fn headless() -> &'static Mutex<Headless> {
    static HEADLESS: OnceLock<Mutex<Headless>> = OnceLock::new();
    HEADLESS.get_or_init(|| {
        let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
        eprintln!("adapter: {}", gpu.describe());
        Mutex::new(Headless::new(gpu).unwrap_or_else(|e| panic!("{e}")))
    })
}

fn render(view_name: &str) -> Image {
    let (scene, view) = scene_and_view(view_name);
    render_scene(&scene, &view, view_name, SUBDIVISIONS)
}

/// The default scene and the shipped view called `view_name`.
fn scene_and_view(view_name: &str) -> (Scene, ViewSpec) {
    let scene = Scene::load(&root().join("assets/solar_system.ron")).unwrap();
    let view = ViewSpec::load(&root().join("assets/views").join(format!("{view_name}.ron")))
        .unwrap_or_else(|e| panic!("{e}"));
    (scene, view)
}

fn render_scene(scene: &Scene, view: &ViewSpec, view_name: &str, subdivisions: u32) -> Image {
    let mut headless = headless().lock().unwrap_or_else(|e| e.into_inner());
    // What the window draws unless told otherwise.
    let orders = Orders::default();
    render_view(&mut headless, scene, view, SIZE, subdivisions, orders)
        .unwrap_or_else(|e| panic!("{view_name}: {e}"))
}

fn read_png(path: &Path) -> Option<Image> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).ok()?));
    let mut reader = decoder.read_info().ok()?;
    let mut rgba = vec![0; reader.output_buffer_size()?];
    let info = reader.next_frame(&mut rgba).ok()?;
    (info.color_type == png::ColorType::Rgba).then_some(Image {
        width: info.width,
        height: info.height,
        rgba,
    })
}

/// Mean absolute difference per channel, and the difference image.
fn compare(actual: &Image, expected: &Image) -> (f64, Image) {
    let difference: Vec<u8> = actual
        .rgba
        .chunks(4)
        .zip(expected.rgba.chunks(4))
        .flat_map(|(a, e)| {
            let d = |i: usize| a[i].abs_diff(e[i]).saturating_mul(8);
            [d(0), d(1), d(2), 255]
        })
        .collect();
    let total: u64 = actual
        .rgba
        .chunks(4)
        .zip(expected.rgba.chunks(4))
        .map(|(a, e)| (0..3).map(|i| a[i].abs_diff(e[i]) as u64).sum::<u64>())
        .sum();
    let mean = total as f64 / (3 * actual.width * actual.height) as f64;
    let image = Image {
        width: actual.width,
        height: actual.height,
        rgba: difference,
    };
    (mean, image)
}

const VIEWS: [&str; 19] = [
    "earth_orbit",
    "earth_day",
    "earth_low",
    "moon_orbit",
    "moon_ground",
    "mars_orbit",
    "mars_low",
    "earth_sunset",
    "earth_noon",
    "mars_noon",
    "mars_sunset",
    "venus_orbit",
    "titan_orbit",
    "titan_ground",
    "oneil_space",
    "earth_total_eclipse",
    "earth_moon_shadow",
    "titan_saturn_shadow",
    "moon_lunar_eclipse",
];

#[test]
fn views_match_their_snapshots() {
    let update = std::env::var_os("ORRERY_UPDATE_SNAPSHOTS").is_some();
    let out = root().join("target/snapshots");
    let mut failures = Vec::new();
    for name in VIEWS {
        let actual = render(name);
        let reference = root().join("tests/snapshots").join(format!("{name}.png"));
        if update {
            actual.write_png(&reference).unwrap();
            continue;
        }
        let expected = read_png(&reference).unwrap_or_else(|| {
            panic!(
                "no snapshot at {}; run with ORRERY_UPDATE_SNAPSHOTS=1 to store one",
                reference.display()
            )
        });
        assert_eq!(
            (expected.width, expected.height),
            SIZE,
            "{name}: snapshot size"
        );
        let (mean, difference) = compare(&actual, &expected);
        if mean > MEAN_TOLERANCE {
            std::fs::create_dir_all(&out).unwrap();
            actual
                .write_png(&out.join(format!("{name}.actual.png")))
                .unwrap();
            difference
                .write_png(&out.join(format!("{name}.difference.png")))
                .unwrap();
            failures.push(format!("{name}: mean difference {mean:.2} levels"));
        }
    }
    assert!(
        failures.is_empty(),
        "{failures:?}; images in {}",
        out.display()
    );
}

/// Mean colour of a block of pixels, 0-255 per channel.
fn mean_colour(image: &Image, (x0, y0): (u32, u32), (x1, y1): (u32, u32)) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut count = 0.0;
    for y in y0..y1 {
        for x in x0..x1 {
            let p = image.pixel(x, y).unwrap();
            for c in 0..3 {
                sum[c] += p[c] as f64;
            }
            count += 1.0;
        }
    }
    sum.map(|s| s / count)
}

/// The row where a view direction `elevation_deg` above the camera's
/// horizontal, for a camera pitched `pitch_deg` with vertical field
/// `fov_deg`, crosses the image.
fn row_at(elevation_deg: f64, pitch_deg: f64, fov_deg: f64) -> u32 {
    let t = (elevation_deg - pitch_deg).to_radians().tan() / (fov_deg / 2.0).to_radians().tan();
    ((1.0 - t) * 0.5 * SIZE.1 as f64)
        .round()
        .clamp(0.0, SIZE.1 as f64 - 1.0) as u32
}

#[test]
fn earth_noon_zenith_is_blue() {
    let image = render("earth_noon");
    // The view is pitched 45 degrees with a 90 degree field: the top rows
    // are the zenith.
    let [r, g, b] = mean_colour(&image, (70, 0), (90, 3));
    assert!(b > g && g > r, "zenith is ({r:.0}, {g:.0}, {b:.0})");
    assert!(b > 100.0, "zenith is too dark to call blue: {b:.0}");
}

#[test]
fn earth_sunset_horizon_is_red_orange() {
    let image = render("earth_sunset");
    // A degree above the horizon, beside the Sun (which is in the middle).
    let row = row_at(1.0, 8.0, 70.0);
    let [r, g, b] = mean_colour(&image, (20, row - 1), (50, row + 1));
    assert!(
        r > g && g > b && r > 1.3 * b,
        "sunset horizon is ({r:.0}, {g:.0}, {b:.0})"
    );
}

#[test]
fn mars_noon_sky_is_butterscotch() {
    let image = render("mars_noon");
    let [r, g, b] = mean_colour(&image, (0, 0), (SIZE.0, 30));
    assert!(
        r > g && g > b,
        "Mars's noon sky is ({r:.0}, {g:.0}, {b:.0})"
    );
}

/// Lit almost wholly by its sky, Titan's ground and sky are orange, and
/// bright enough to see at the view's exposure, where single scattering
/// alone left them black.
#[test]
fn titan_from_the_ground_is_orange_and_not_black() {
    let image = render("titan_ground");
    for (what, from, to) in [
        ("sky", (0, 0), (SIZE.0, 20)),
        ("ground", (0, SIZE.1 - 15), (SIZE.0, SIZE.1)),
    ] {
        let [r, g, b] = mean_colour(&image, from, to);
        assert!(
            r > g && g > b && r > 40.0,
            "Titan's {what} is ({r:.0}, {g:.0}, {b:.0})"
        );
    }
}

#[test]
fn night_side_is_dark_and_space_is_black() {
    let image = render("earth_orbit");
    // The camera is over the night side; the bottom middle of the disc
    // faces away from the Sun.
    let [r, g, b] = mean_colour(&image, (75, 84), (85, 90));
    assert!(
        r.max(g).max(b) < 8.0,
        "night side is ({r:.0}, {g:.0}, {b:.0})"
    );
    // Away from the Sun and the planet, space is black but for stars.
    let mut lit = 0;
    let mut total = 0;
    for y in 0..30 {
        for x in (0..30).chain(130..160) {
            let p = image.pixel(x, y).unwrap();
            lit += (p[0].max(p[1]).max(p[2]) > 4) as u32;
            total += 1;
        }
    }
    assert!(
        lit * 20 < total,
        "{lit} of {total} pixels of empty space are not black"
    );
}

/// Mean brightness (the mean of the channels, 0-255) of the pixels in
/// `[x0, x1) x [y0, y1)`.
fn brightness(image: &Image, from: (u32, u32), to: (u32, u32)) -> f64 {
    mean_colour(image, from, to).iter().sum::<f64>() / 3.0
}

/// In the Moon's umbra the sky overhead is dark where, the same moment with
/// the Moon left out of the scene, it is bright; and the horizon glows warm
/// beneath it, where the view rays leave the umbra.
#[test]
fn a_total_eclipse_darkens_the_sky_overhead_and_leaves_a_glow_at_the_horizon() {
    let (scene, view) = scene_and_view("earth_total_eclipse");
    // The window's meshes: on coarser ones the sky's vertices round the
    // zenith lie outside the umbra, and their light spreads over it.
    let subdivisions = orrery_systems::mesh::DEFAULT_SUBDIVISIONS;
    let eclipse = render_scene(&scene, &view, "earth_total_eclipse", subdivisions);
    let mut no_moon = scene.clone();
    no_moon.bodies.retain(|b| b.name != "Moon");
    let without = "earth_total_eclipse without the Moon";
    let daylight = render_scene(&no_moon, &view, without, subdivisions);
    // The view is pitched 12 degrees with a 90 degree field.
    let overhead = ((60, 0), (100, 6));
    let dark = brightness(&eclipse, overhead.0, overhead.1);
    let day = brightness(&daylight, overhead.0, overhead.1);
    assert!(
        dark * 20.0 < day,
        "overhead: {dark:.1} eclipsed, {day:.1} without the Moon"
    );
    let row = row_at(2.0, 12.0, 90.0);
    let [r, g, b] = mean_colour(&eclipse, (0, row - 1), (SIZE.0, row + 1));
    assert!(
        (r + g + b) / 3.0 > 5.0 * dark.max(1.0) && r >= 0.8 * b,
        "horizon glow ({r:.0}, {g:.0}, {b:.0}) under a sky of {dark:.1}"
    );
}

/// From space the Moon's shadow is a dark spot on the day side, darkest at
/// its middle and with a soft edge: across it the brightness passes through
/// levels between the spot's and the day side's.
#[test]
fn the_moons_shadow_on_the_earth_is_a_dark_spot_with_a_soft_edge() {
    let image = render("earth_moon_shadow");
    let (cx, cy) = (SIZE.0 / 2, SIZE.1 / 2);
    let at = |x: u32, y: u32| brightness(&image, (x, y), (x + 1, y + 1));
    // The disc is about 24 pixels in radius; the spot lies within 8 of the centre.
    let (mut darkest, mut spot) = (f64::INFINITY, (cx, cy));
    for y in cy - 8..cy + 8 {
        for x in cx - 8..cx + 8 {
            if at(x, y) < darkest {
                darkest = at(x, y);
                spot = (x, y);
            }
        }
    }
    let day = brightness(&image, (cx - 20, cy - 2), (cx - 15, cy + 2)).max(brightness(
        &image,
        (cx + 15, cy - 2),
        (cx + 20, cy + 2),
    ));
    assert!(
        darkest < 0.7 * day,
        "spot {darkest:.0} against the day side's {day:.0}"
    );
    let between = (1..12)
        .map(|d| at(spot.0 + d, spot.1))
        .filter(|&b| b > darkest + 0.1 * (day - darkest) && b < day - 0.1 * (day - darkest))
        .count();
    assert!(
        between >= 2,
        "a hard edge: {between} pixels between the spot and the day side"
    );
}

/// An eclipse from orbit darkens part of the disc: the view at its moment is
/// darker than the same view eight hours earlier, before the eclipse, yet
/// still lit in part.
fn partly_eclipsed(view_name: &str) {
    let (scene, view) = scene_and_view(view_name);
    let eclipse = render_scene(&scene, &view, view_name, SUBDIVISIONS);
    let before = ViewSpec {
        time_s: view.time_s - 8.0 * 3600.0,
        ..view
    };
    let lit = render_scene(&scene, &before, view_name, SUBDIVISIONS);
    let whole = ((0, 0), SIZE);
    let (dark, full) = (
        brightness(&eclipse, whole.0, whole.1),
        brightness(&lit, whole.0, whole.1),
    );
    assert!(
        dark < 0.8 * full && dark > 0.1 * full,
        "{view_name}: {dark:.2} in the eclipse, {full:.2} before it"
    );
}

#[test]
fn titan_entering_saturns_shadow_is_partly_dark() {
    partly_eclipsed("titan_saturn_shadow");
}

#[test]
fn the_moon_in_the_earths_umbra_is_partly_dark() {
    partly_eclipsed("moon_lunar_eclipse");
}
