//! Compare mode on a real adapter: the viewports, split across one target,
//! differ by their atmosphere alone, and the table method stays close to
//! the reference.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use orrery::compare::method::{MethodComparison, MethodViews};
use orrery::compare::split::{self, SEPARATOR_PX, SplitViews};
use orrery::gpu::{self, Gpu};
use orrery::offscreen::{self, FORMAT, Image};
use orrery::render::Pipelines;
use orrery_systems::camera::Viewport;
use orrery_systems::compare::{Comparison, SameView, ViewportChoice};
use orrery_systems::scene::Scene;
use orrery_systems::tables::{Orders, ScatterSettings};

const SIZE: (u32, u32) = (80, 45);

/// `bodies` side by side at a sunset from 2 m, with meshes of `subdivisions`.
fn comparison(bodies: &[&str], subdivisions: u32) -> Comparison {
    let choices: Vec<ViewportChoice> = bodies.iter().map(|b| ViewportChoice::of(b)).collect();
    comparison_of(&choices, subdivisions)
}

/// [`comparison`] of `choices`.
fn comparison_of(choices: &[ViewportChoice], subdivisions: u32) -> Comparison {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/solar_system.ron");
    let mut comparison = Comparison::new(
        &Scene::load(&path).unwrap(),
        choices,
        SameView::default(),
        subdivisions,
    )
    .unwrap();
    comparison.update(
        0.0,
        &[Viewport {
            width_px: SIZE.0,
            height_px: SIZE.1,
        }],
    );
    comparison
}

/// Pipelines for offscreen pictures on a device of their own.
fn pipelines() -> Pipelines {
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    Pipelines::new(&gpu.device, &gpu.queue, &[FORMAT]).unwrap_or_else(|e| panic!("{e}"))
}

/// Mean sRGB value of the pixels of `image` in `rect`.
fn mean(image: &Image, rect: orrery::render::PixelRect) -> [f64; 3] {
    let mut sum = [0.0; 3];
    for y in rect.y..rect.y + rect.height {
        for x in rect.x..rect.x + rect.width {
            let p = image.pixel(x, y).unwrap();
            for c in 0..3 {
                sum[c] += p[c] as f64;
            }
        }
    }
    sum.map(|s| s / f64::from(rect.width * rect.height))
}

/// The viewports of `comparison` split across a picture of `size` pixels.
fn picture(pipelines: &Pipelines, comparison: &mut Comparison, size: (u32, u32)) -> Image {
    comparison.update(0.0, &split::viewport_sizes(comparison, size));
    let mut split = SplitViews::new(FORMAT);
    offscreen::capture(pipelines, size, |encoder, target| {
        split.encode(pipelines, encoder, comparison, target, size)?;
        Ok(())
    })
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Red over blue of a mean sRGB colour.
fn warmth(colour: [f64; 3]) -> f64 {
    colour[0] / colour[2]
}

#[test]
fn viewports_show_their_own_atmospheres_side_by_side() {
    // Scattered once, as O'Neil's method has it; every order below.
    let choices = ["Earth", "Mars"].map(|body| ViewportChoice {
        orders: Orders::Single,
        ..ViewportChoice::of(body)
    });
    let mut comparison = comparison_of(&choices, 3);
    let size = (2 * SIZE.0 + SEPARATOR_PX, SIZE.1);
    let pipelines = pipelines();
    let image = picture(&pipelines, &mut comparison, size);
    let rects = split::split(2, size);
    assert_eq!((rects[0].width, rects[1].width), (SIZE.0, SIZE.0));
    let (earth, mars) = (mean(&image, rects[0]), mean(&image, rects[1]));
    // The separator between them is one dark grey, drawn by neither.
    let separator = image.pixel(SIZE.0, 0).unwrap();
    assert!(separator[..3].iter().all(|&c| c < 50), "{separator:?}");
    for y in 0..size.1 {
        for x in SIZE.0..SIZE.0 + SEPARATOR_PX {
            assert_eq!(image.pixel(x, y), Some(separator), "separator at {x},{y}");
        }
    }
    // Each viewport fills its own rectangle: no column of either is the
    // separator's colour throughout.
    for rect in &rects {
        for x in [rect.x, rect.x + rect.width - 1] {
            let column = (0..size.1).map(|y| image.pixel(x, y).unwrap());
            assert!(
                column.clone().any(|p| p[..3].iter().any(|&c| c > 60)),
                "column {x} is empty"
            );
        }
    }
    // The same sunset: orange on the Earth, bluish on Mars.
    assert!(warmth(earth) > 1.4, "Earth {earth:?}");
    assert!(
        warmth(earth) > 1.5 * warmth(mars),
        "Earth {earth:?}, Mars {mars:?}"
    );
}

/// Mean sRGB value of rows `rows` of `image`.
fn band(image: &Image, rows: std::ops::Range<u32>) -> [f64; 3] {
    let rect = orrery::render::PixelRect {
        x: 0,
        y: rows.start,
        width: image.width,
        height: rows.end - rows.start,
    };
    mean(image, rect)
}

#[test]
fn every_order_makes_the_earths_sunset_less_orange_than_single_scattering() {
    let pipelines = pipelines();
    let earth = |orders| {
        let choice = ViewportChoice {
            orders,
            ..ViewportChoice::of("Earth")
        };
        picture(&pipelines, &mut comparison_of(&[choice], 3), SIZE)
    };
    let (single, every) = (earth(Orders::Single), earth(Orders::All));
    let whole = |image: &Image| mean(image, orrery::render::PixelRect::whole(SIZE));
    let (single, all) = (whole(&single), whole(&every));
    eprintln!("Earth's sunset: single scattering {single:?}, every order {all:?}");
    // Scattered once the sunset is orange.
    assert!(warmth(single) > 1.4, "{single:?}");
    // The higher orders, a third of the sky's blue here (which the path
    // tracer confirms to a tenth), and the sky's blue light on the ground
    // add blue above all: every channel is brighter, blue the most, and
    // the whole warm still.
    for (a, s) in all.iter().zip(&single) {
        assert!(a > s, "single {single:?}, all {all:?}");
    }
    assert!(all[2] - single[2] > all[0] - single[0]);
    assert!((1.2..warmth(single)).contains(&warmth(all)), "{all:?}");
    // The sky reddens toward the horizon under the light, as the
    // reference has it: red over blue of the light's own direction falls
    // from about 16 at 1 degree up to 0.5 at 40 degrees.
    let (top, low) = (band(&every, 0..6), band(&every, 18..24));
    assert!(
        warmth(low) > 1.1 * warmth(top),
        "low sky {low:?}, top {top:?}"
    );
}

/// Mean error of the table method's picture against the reference's, for
/// a sunset on `body` at `samples` per view ray.
fn method_error(body: &str, samples: u32) -> f64 {
    // The window's meshes: coarser ones colour vertices far below the
    // horizon for the triangles that straddle it.
    let mut comparison = comparison(&[body], 6);
    let sim = &mut comparison.viewports[0].sim;
    sim.world.resource_mut::<ScatterSettings>().samples = samples;
    sim.update(0.0);
    let mut method = MethodComparison::start(&comparison).unwrap_or_else(|e| panic!("{e}"));
    let started = Instant::now();
    while !method.job.finished() {
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "the reference never finished"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    method
        .draw(&pipelines(), &mut MethodViews::default(), &comparison, SIZE)
        .unwrap_or_else(|e| panic!("{e}"));
    let heatmap = method.heatmap.as_ref().unwrap();
    let (table, reference) = (
        method.table_image.as_ref().unwrap(),
        method.reference_image.as_ref().unwrap(),
    );
    assert_ne!(
        table.rgba, reference.rgba,
        "the reference picture is the table's"
    );
    assert_eq!((heatmap.image.width, heatmap.image.height), SIZE);
    heatmap.mean_error
}

#[test]
fn the_method_comparison_shows_the_cost_of_few_samples() {
    for body in ["Earth", "Mars"] {
        let (few, many) = (method_error(body, 4), method_error(body, 32));
        eprintln!(
            "{body}: mean error of the picture {:.1} % at 4 samples, {:.1} % at 32",
            few * 100.0,
            many * 100.0
        );
        assert!(
            many < few,
            "{body}: more samples must come closer to the reference"
        );
        assert!(
            few < 0.05 && many < 0.02,
            "{body}: {few} at 4 samples, {many} at 32"
        );
    }
}
