//! Exposure like a camera: the tone curve keeps colour at the top, the
//! adaptation follows an eye's exponential, and auto exposure, metered on a
//! real adapter (lavapipe will do; never skipped), exposes a scene ten
//! times brighter the same and keeps Mars's sky from clipping in compare
//! mode.

use std::path::PathBuf;

use glam::Vec3;
use orrery::compare::ViewportExposure;
use orrery::compare::split::{self, SplitViews};
use orrery::exposure::{ADAPTATION_TIME_S, adapt};
use orrery::gpu::{self, Gpu};
use orrery::offscreen::{self, FORMAT, Headless, Image};
use orrery::render::tonemap::pbr_neutral;
use orrery::render::{Pipelines, PixelRect};
use orrery_systems::camera::{Camera, Viewport};
use orrery_systems::compare::{Comparison, SameView, ViewportChoice};
use orrery_systems::frame::FrameData;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::view::ViewSpec;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn gpu() -> Gpu {
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.describe());
    gpu
}

fn scene() -> Scene {
    Scene::load(&root().join("assets/solar_system.ron")).unwrap()
}

/// sRGB-encoded `v` (0 to 1) to linear, as a display shows it.
fn linear(v: u8) -> f64 {
    let v = f64::from(v) / 255.0;
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// The mean linear luminance the pixels of `rect` show.
fn shown_luminance(image: &Image, rect: PixelRect) -> f64 {
    let mut sum = 0.0;
    for y in rect.y..rect.y + rect.height {
        for x in rect.x..rect.x + rect.width {
            let [r, g, b, _] = image.pixel(x, y).unwrap();
            sum += 0.2126 * linear(r) + 0.7152 * linear(g) + 0.0722 * linear(b);
        }
    }
    sum / f64::from(rect.width * rect.height)
}

#[test]
fn the_tone_curve_rises_everywhere_and_joins_at_the_knee() {
    let grey = |x: f32| pbr_neutral(Vec3::splat(x)).x;
    let mut last = grey(0.0);
    assert_eq!(last, 0.0);
    let mut x = 1e-4f32;
    while x < 1e5 {
        let y = grey(x);
        assert!(
            y > last || (y == last && y > 0.9999),
            "{x}: {y} after {last}"
        );
        assert!(y < 1.0, "{x} is white: {y}");
        last = y;
        x *= 1.01;
    }
    // The knee, where the compression starts: grey 0.76. Value and slope
    // agree on both sides.
    let (below, above) = (grey(0.76 - 1e-4), grey(0.76 + 1e-4));
    assert!((above - below - 2e-4).abs() < 2e-5, "{below} {above}");
    // Below the knee a colour is kept as it is, dark ones too: there is no
    // toe to take the dimmest channel off the others.
    for kept in [Vec3::new(0.6, 0.3, 0.1), Vec3::new(0.07, 0.03, 0.01)] {
        assert!(
            (pbr_neutral(kept) - kept).abs().max_element() < 1e-7,
            "{kept}"
        );
    }
    // So light added to a dark coloured pixel never darkens a channel.
    let (dusk, brighter) = (Vec3::new(0.07, 0.03, 0.01), Vec3::new(0.072, 0.04, 0.035));
    assert!((pbr_neutral(brighter) - pbr_neutral(dusk)).min_element() > 0.0);
    // Nothing sends a NaN or a negative number to the screen.
    for bad in [f32::NAN, f32::INFINITY, -1.0, f32::MAX] {
        let out = pbr_neutral(Vec3::new(bad, 0.5, 0.5));
        assert!(out.is_finite() && out.min_element() >= 0.0, "{bad}: {out}");
    }
}

#[test]
fn the_tone_curve_keeps_colour_at_the_top() {
    // Mars's butterscotch and the Earth's blue, ever brighter.
    for colour in [Vec3::new(1.0, 0.55, 0.3), Vec3::new(0.25, 0.5, 1.0)] {
        let mut last = Vec3::ZERO;
        for step in 0..400 {
            let scale = 0.1 * 1.03f32.powi(step);
            let out = pbr_neutral(colour * scale);
            // Every channel rises, the strongest too: none is pinned.
            assert!(
                (out - last).min_element() > 0.0 || out.max_element() > 0.9999,
                "{colour} x {scale}: {out} after {last}"
            );
            // The strongest channel shows as 255 only once the colour is
            // nearly white: channels reach the top together.
            let encoded = out.to_array().map(|c| {
                let srgb = if c <= 0.003_130_8 {
                    12.92 * c
                } else {
                    1.055 * c.powf(1.0 / 2.4) - 0.055
                };
                (srgb * 255.0).round()
            });
            if encoded.contains(&255.0) {
                assert!(
                    encoded.iter().all(|&c| c >= 200.0),
                    "{colour} x {scale}: {encoded:?}"
                );
            }
            // Below the knee the hue (the channels' ratios) is the
            // input's.
            if scale * colour.max_element() < 0.76 {
                let ratio = out / (colour * scale);
                assert!((ratio - Vec3::ONE).abs().max_element() < 1e-5, "{ratio}");
            }
            last = out;
        }
        // The clipping it replaces: min(k L, 1) pins the strongest channel
        // while the others still rise; here the strongest still rises
        // where the clip would pin it.
        let (a, b) = (pbr_neutral(colour * 2.0), pbr_neutral(colour * 3.0));
        assert!(b.max_element() > a.max_element());
    }
}

#[test]
fn adaptation_follows_an_exponential_in_stops() {
    let (dark, bright) = (1.0f32, 16.0f32);
    // One time constant goes 63 % of the four stops.
    let one = adapt(dark, bright, ADAPTATION_TIME_S);
    let stops = f64::from(one.log2());
    assert!(
        (stops - 4.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-4,
        "{stops}"
    );
    // About a second: between half and all of a second for the time
    // constant.
    assert!((0.5..=1.0).contains(&ADAPTATION_TIME_S));
    // Frame by frame at 60 Hz: monotone, never past the target either way,
    // and the same as one step of the whole time.
    for (from, to) in [(dark, bright), (bright, dark)] {
        let mut k = from;
        for _ in 0..60 {
            let next = adapt(k, to, 1.0 / 60.0);
            assert!((next - k) * (to - from) >= 0.0, "{k} to {next}");
            assert!((next - to) * (from - to) >= 0.0, "{next} past {to}");
            k = next;
        }
        let whole = adapt(from, to, 1.0);
        assert!((k.log2() - whole.log2()).abs() < 1e-4, "{k} {whole}");
        // Long after, at the target.
        assert_eq!(adapt(from, to, f64::INFINITY), to);
        assert!((adapt(from, to, 20.0) / to - 1.0).abs() < 1e-6);
    }
    // No time, no change; bad input never makes a NaN.
    assert_eq!(adapt(dark, bright, 0.0), dark);
    for (k, target, delta_s) in [
        (f32::NAN, bright, 0.1),
        (dark, f32::NAN, 0.1),
        (dark, bright, f64::NAN),
        (dark, bright, -1.0),
        (0.0, bright, 0.1),
        (dark, 0.0, 0.1),
        (f32::INFINITY, f32::INFINITY, 0.1),
    ] {
        let next = adapt(k, target, delta_s);
        assert!(
            next.is_finite() && next > 0.0,
            "{k} {target} {delta_s}: {next}"
        );
    }
    assert_eq!(adapt(dark, bright, f64::NAN), dark);
    assert_eq!(adapt(f32::NAN, bright, 0.1), bright);
}

/// The frame of the shipped view `name` at `size`.
fn view_frame(name: &str, size: (u32, u32)) -> FrameData {
    let view = ViewSpec::load(&root().join(format!("assets/views/{name}.ron"))).unwrap();
    let mut sim = Simulation::new(&scene(), 5);
    sim.world.insert_resource(Viewport {
        width_px: size.0,
        height_px: size.1,
    });
    view.apply(&mut sim).unwrap_or_else(|e| panic!("{e}"));
    sim.frame().clone()
}

/// `frame` with every light `factor` times as strong: the irradiance each
/// body gets, and the stars' discs.
fn brighter(frame: &FrameData, factor: f32) -> FrameData {
    let mut frame = frame.clone();
    for body in &mut frame.bodies {
        for light in &mut body.lights {
            for c in &mut light.uniform.irradiance[..3] {
                *c *= factor;
            }
        }
    }
    for star in &mut frame.stars {
        for c in &mut star.radiance[..3] {
            *c *= factor;
        }
    }
    frame
}

#[test]
fn a_scene_ten_times_brighter_is_shown_as_bright_after_adaptation() {
    let size = (160, 90);
    let mut headless = Headless::new(gpu()).unwrap_or_else(|e| panic!("{e}"));
    // Views filled by lit sky and ground: in space the starfield, which the
    // factor leaves alone, would make the scene less than ten times as
    // bright.
    for name in ["mars_noon", "earth_sunset", "earth_noon"] {
        let frame = view_frame(name, size);
        let (base, k) = headless.render_auto(&frame, size, 0.0).unwrap();
        let (bright, k_bright) = headless
            .render_auto(&brighter(&frame, 10.0), size, 0.0)
            .unwrap();
        let whole = PixelRect::whole(size);
        let (shown, shown_bright) = (
            shown_luminance(&base, whole),
            shown_luminance(&bright, whole),
        );
        let stops = (shown_bright / shown).log2();
        eprintln!(
            "{name}: k {k} and {k_bright} ten times brighter; shown {shown:.4} and {shown_bright:.4}, {stops:+.3} stops"
        );
        assert!(shown > 0.01, "{name}: black at k {k}");
        assert!(
            (f64::from(k / k_bright).log2() - 10f64.log2()).abs() < 0.1,
            "{name}: k {k} against {k_bright}"
        );
        assert!(stops.abs() < 0.1, "{name}: {stops} stops apart");
    }
}

#[test]
fn a_small_lit_planet_in_black_space_is_exposed_for_the_planet() {
    // The Earth from 15 000 km, most of the frame black space.
    let size = (160, 90);
    let mut headless = Headless::new(gpu()).unwrap_or_else(|e| panic!("{e}"));
    let (image, k) = headless
        .render_auto(&view_frame("earth_orbit", size), size, 0.0)
        .unwrap();
    let lit: Vec<f64> = image
        .rgba
        .chunks_exact(4)
        .map(|p| 0.2126 * linear(p[0]) + 0.7152 * linear(p[1]) + 0.0722 * linear(p[2]))
        .filter(|&l| l > 0.01)
        .collect();
    let black = image.rgba.chunks_exact(4).len() - lit.len();
    let log_mean = lit.iter().map(|l| l.log2()).sum::<f64>() / lit.len() as f64;
    eprintln!(
        "earth_orbit at k {k}: {} lit pixels, {black} dark, shown log2 mean {log_mean:.2}",
        lit.len()
    );
    // Middle grey is log2 0.18 = -2.5; the planet is
    // within two stops of it, not dimmed by the black around it.
    assert!((log_mean - 0.18f64.log2()).abs() < 2.0, "{log_mean}");
}

/// Earth, Mars and Titan side by side at `elevation_deg`, exposed `how`.
fn compare_at(elevation_deg: f64, how: ViewportExposure) -> (Comparison, Image, Vec<PixelRect>) {
    let size = (3 * 120 + 2 * split::SEPARATOR_PX, 160);
    let choices = ["Earth", "Mars", "Titan"].map(ViewportChoice::of);
    let same = SameView {
        sun_elevation_deg: elevation_deg,
        ..SameView::default()
    };
    let mut comparison = Comparison::new(&scene(), &choices, same, 4).unwrap();
    comparison.update(0.0, &split::viewport_sizes(&comparison, size));
    let gpu = gpu();
    let pipelines = Pipelines::new(&gpu.device, &gpu.queue, &[FORMAT]).unwrap();
    let mut views = SplitViews::new(FORMAT);
    views
        .expose_now(&pipelines, &mut comparison, size, how, 0.0)
        .unwrap_or_else(|e| panic!("{e}"));
    let image = offscreen::capture(&pipelines, size, |encoder, target| {
        views.encode(&pipelines, encoder, &comparison, target, size)?;
        Ok(())
    })
    .unwrap_or_else(|e| panic!("{e}"));
    (comparison, image, split::split(3, size))
}

/// The fraction of `rect`'s pixels at 255 in any channel.
fn clipped(image: &Image, rect: PixelRect) -> f64 {
    let mut count = 0;
    for y in rect.y..rect.y + rect.height {
        for x in rect.x..rect.x + rect.width {
            let p = image.pixel(x, y).unwrap();
            count += usize::from(p[..3].contains(&255));
        }
    }
    count as f64 / f64::from(rect.width * rect.height)
}

#[test]
fn marss_sky_does_not_clip_beside_the_earths_at_a_30_degree_light() {
    let (comparison, image, rects) = compare_at(30.0, ViewportExposure::Own);
    let exposures: Vec<f32> = comparison
        .viewports
        .iter()
        .map(|v| v.sim.world.resource::<Camera>().exposure)
        .collect();
    let fractions: Vec<f64> = rects.iter().map(|&r| clipped(&image, r)).collect();
    eprintln!("exposures {exposures:?}, at 255: {fractions:?}");
    assert!(
        fractions[1] < 0.02,
        "Mars: {:.1} % at 255",
        fractions[1] * 100.0
    );
    // Each viewport exposed for itself: none is black.
    for (rect, body) in rects.iter().zip(["Earth", "Mars", "Titan"]) {
        let shown = shown_luminance(&image, *rect);
        assert!(shown > 0.03, "{body}: {shown}");
    }
}

#[test]
fn shared_exposure_is_one_for_every_viewport_and_keeps_their_light_apart() {
    let (comparison, image, rects) = compare_at(3.0, ViewportExposure::Shared);
    let exposures: Vec<f32> = comparison
        .viewports
        .iter()
        .map(|v| v.sim.world.resource::<Camera>().exposure)
        .collect();
    assert!(
        exposures.iter().all(|&k| k == exposures[0]),
        "{exposures:?}"
    );
    assert!(
        (comparison.viewports[2].sim.frame().camera.exposure - exposures[0]).abs() == 0.0,
        "the frame drawn carries it"
    );
    // Titan gets about 1 % of the Earth's sunlight: at one exposure its
    // sunset is far darker than the Earth's.
    let (earth, titan) = (
        shown_luminance(&image, rects[0]),
        shown_luminance(&image, rects[2]),
    );
    eprintln!(
        "shared k {}: Earth {earth:.4}, Titan {titan:.4}",
        exposures[0]
    );
    assert!(titan * 8.0 < earth, "Earth {earth}, Titan {titan}");
    let (_, own, _) = compare_at(3.0, ViewportExposure::Own);
    let titan_own = shown_luminance(&own, rects[2]);
    assert!(
        titan_own > 4.0 * titan,
        "Titan {titan} shared, {titan_own} own"
    );
}
