//! Compare mode's split of the window, on the CPU: where the viewports go
//! and what their labels say.

use std::path::PathBuf;

use orrery::compare::split::{self, SEPARATOR_PX, label, split};
use orrery::render::PixelRect;
use orrery_systems::atmosphere::Atmosphere;
use orrery_systems::compare::{Comparison, SameView, ViewportChoice};
use orrery_systems::scene::Scene;
use orrery_systems::tables::Orders;

fn overlap(a: &PixelRect, b: &PixelRect) -> bool {
    a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height
}

/// Checks that `rects` tile a `size` area as a `columns` × `rows` grid
/// with separators of [`SEPARATOR_PX`] and nothing else between them.
fn assert_tiles(rects: &[PixelRect], size: (u32, u32), columns: u32, rows: u32) {
    for (i, a) in rects.iter().enumerate() {
        assert!(
            a.x + a.width <= size.0 && a.y + a.height <= size.1,
            "{a:?} outside {size:?}"
        );
        for b in &rects[i + 1..] {
            assert!(!overlap(a, b), "{a:?} overlaps {b:?}");
        }
    }
    // Every pixel is in one viewport or on a separator line.
    let covered: u64 = rects.iter().map(|r| u64::from(r.width * r.height)).sum();
    let lines = u64::from((columns - 1) * SEPARATOR_PX * size.1)
        + u64::from((rows - 1) * SEPARATOR_PX * size.0)
        - u64::from((columns - 1) * (rows - 1) * SEPARATOR_PX * SEPARATOR_PX);
    let cells = u64::from(columns * rows);
    let empty_cells = cells - rects.len() as u64;
    assert_eq!(
        empty_cells,
        0,
        "a {columns} × {rows} grid for {} viewports",
        rects.len()
    );
    assert_eq!(
        covered + lines,
        u64::from(size.0) * u64::from(size.1),
        "{rects:?}"
    );
    // Fair shares: no viewport a pixel wider or taller than another but by
    // rounding.
    let widths = rects.iter().map(|r| r.width);
    let heights = rects.iter().map(|r| r.height);
    assert!(widths.clone().max().unwrap() - widths.min().unwrap() <= 1);
    assert!(heights.clone().max().unwrap() - heights.min().unwrap() <= 1);
}

#[test]
fn two_and_three_sit_side_by_side_along_the_long_side() {
    for size in [(1280, 720), (1281, 721), (1920, 1080)] {
        for count in [2, 3] {
            let rects = split(count, size);
            assert_eq!(rects.len(), count);
            assert_tiles(&rects, size, count as u32, 1);
            assert!(rects.iter().all(|r| r.y == 0 && r.height == size.1));
            assert!(
                rects
                    .windows(2)
                    .all(|w| w[0].x + w[0].width + SEPARATOR_PX == w[1].x)
            );
        }
    }
    // A portrait window stacks them.
    let rects = split(3, (600, 1000));
    assert_tiles(&rects, (600, 1000), 1, 3);
    assert!(rects.iter().all(|r| r.x == 0 && r.width == 600));
    assert!(rects.windows(2).all(|w| w[0].y < w[1].y));
}

#[test]
fn four_make_a_grid_first_two_on_top() {
    let size = (1280, 720);
    let rects = split(4, size);
    assert_tiles(&rects, size, 2, 2);
    assert_eq!(rects[0].y, rects[1].y);
    assert_eq!(rects[2].y, rects[3].y);
    assert!(rects[0].x < rects[1].x && rects[0].y < rects[2].y);
    assert_eq!(rects[0].x, rects[2].x);
    assert_eq!(split(1, size), vec![PixelRect::whole(size)]);
}

#[test]
fn a_window_too_small_for_the_separators_gives_empty_viewports() {
    let rects = split(4, (1, 1));
    assert_eq!(rects.len(), 4);
    assert!(rects.iter().all(PixelRect::is_empty));
    assert!(split(0, (1280, 720)).is_empty());
}

fn comparison(choices: &[ViewportChoice]) -> Comparison {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/solar_system.ron");
    Comparison::new(
        &Scene::load(&path).unwrap(),
        choices,
        SameView::default(),
        1,
    )
    .unwrap()
}

fn choice(body: &str, variant: Option<Atmosphere>) -> ViewportChoice {
    ViewportChoice {
        variant,
        ..ViewportChoice::of(body)
    }
}

#[test]
fn labels_name_the_body_its_orders_and_its_coefficients() {
    let mut thick = Atmosphere::earth();
    thick.rayleigh_scattering *= 2.0;
    thick.mie_g = 0.5;
    let single = ViewportChoice {
        orders: Orders::Single,
        ..choice("Earth", None)
    };
    let comparison = comparison(&[
        choice("Earth", None),
        choice("Earth", Some(thick)),
        choice("Moon", None),
        single,
    ]);
    let lines: Vec<Vec<String>> = comparison.viewports.iter().map(label).collect();
    // Earth's Rayleigh coefficients for 680, 550 and 440 nm, 5.802, 13.558
    // and 33.1 per megametre, to three figures; its scale heights 8 and
    // 1.2 km.
    assert_eq!(lines[0][0], "Earth");
    assert_eq!(lines[0][1], "every order of scattering");
    assert_eq!(lines[0][2], "Rayleigh β 5.80, 13.6, 33.1 /Mm · H 8.0 km");
    assert_eq!(
        lines[0][3],
        "Mie β 4.00, 4.00, 4.00 /Mm · H 1.2 km · g 0.80"
    );
    assert!(lines[0][4].starts_with("Ozone β "), "{:?}", lines[0]);
    assert!(lines[0][5].starts_with("light "), "{:?}", lines[0]);
    // The variant says so, and shows its own figures.
    assert_eq!(lines[1][0], "Earth (variant)");
    assert_eq!(lines[1][2], "Rayleigh β 11.6, 27.1, 66.2 /Mm · H 8.0 km");
    assert!(lines[1][3].ends_with("g 0.50"), "{:?}", lines[1]);
    assert_eq!(lines[2][0], "Moon: no atmosphere");
    assert_eq!(lines[3][..2], ["Earth", "single scattering"]);
}

#[test]
fn each_label_is_drawn_over_its_own_viewport() {
    let comparison = comparison(&[
        choice("Earth", None),
        choice("Mars", None),
        choice("Titan", None),
    ]);
    let ctx = egui::Context::default();
    ctx.set_fonts(orrery::ui::fonts());
    // Every character of the labels (β, ·) must be in the shipped fonts.
    ctx.set_missing_glyph_policy(egui::MissingGlyphPolicy::Panic);
    let screen = egui::vec2(1280.0, 720.0);
    let input = || egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, screen)),
        ..Default::default()
    };
    // An area measures itself in its first frame.
    ctx.run_ui(input(), |ctx| split::show_labels(ctx, &comparison))
        .textures_delta
        .clear();
    let mut output = ctx.run_ui(input(), |ctx| split::show_labels(ctx, &comparison));
    output.textures_delta.clear();
    let rects = split(3, (1280, 720));
    for (viewport, rect) in comparison.viewports.iter().zip(&rects) {
        let title = &viewport.choice.body;
        let bounds = output
            .shapes
            .iter()
            .find_map(|clipped| match &clipped.shape {
                egui::Shape::Text(text) if text.galley.text() == title.as_str() => {
                    Some(text.visual_bounding_rect())
                }
                _ => None,
            })
            .unwrap_or_else(|| panic!("no label titled {title}"));
        let viewport_rect = egui::Rect::from_min_size(
            egui::pos2(rect.x as f32, rect.y as f32),
            egui::vec2(rect.width as f32, rect.height as f32),
        );
        assert!(
            viewport_rect.contains_rect(bounds),
            "{title}: {bounds:?} not in {viewport_rect:?}"
        );
    }
}
