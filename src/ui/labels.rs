//! Body names drawn over the view at the bodies' projected positions,
//! placed so that no two overlap and none lies under a panel.

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use egui::{Pos2, Rect, Vec2};
use glam::{DVec2, DVec3};
use orrery_systems::body::{Radius, WorldPosition};
use orrery_systems::camera::{Camera, Viewport};

/// Where the world point `point_m` (metres) lands in normalised device
/// coordinates (x right, y up, both in [-1, 1] on screen), or `None` when
/// it is behind the camera. The offset from the camera is taken in f64
/// before anything else, so that points 10^11 m from the origin project as
/// precisely as points near it.
pub fn project(camera: &Camera, viewport: &Viewport, point_m: DVec3) -> Option<DVec2> {
    let local = camera.orientation.inverse() * (point_m - camera.position);
    let depth = -local.z;
    if depth <= 0.0 {
        return None;
    }
    let tan_y = (camera.fov_y_rad * 0.5).tan();
    let tan_x = tan_y * viewport.aspect();
    let ndc = DVec2::new(local.x / (depth * tan_x), local.y / (depth * tan_y));
    ndc.is_finite().then_some(ndc)
}

/// Text height of a label, points.
const FONT_SIZE_PT: f32 = 14.0;
/// Gap between a disc's edge and its label, points.
const GAP_PT: f32 = 4.0;
/// Radius of the dot that stands in for a label with no room, points, and
/// how near the pointer must come to it for the dot to show its name.
pub const MARKER_RADIUS_PT: f32 = 3.0;
const MARKER_HOVER_PT: f32 = 8.0;
/// Apparent radii, as fractions of half the view's smaller side, at which a
/// label starts to fade and at which it is gone: a body that fills the view
/// needs no name.
const FADE_START: f32 = 0.4;
const FADE_END: f32 = 1.0;

/// A body to label, as the screen sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelBody {
    /// The disc's centre, screen points.
    pub centre: Pos2,
    /// The disc's apparent radius, points.
    pub disc_radius_pt: f32,
    /// From the camera, metres: of two equal discs the nearer is named
    /// first.
    pub distance_m: f64,
    /// The label's text size, points.
    pub text_size: Vec2,
}

/// What a body gets over the view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// Its name in `rect` (screen points), drawn with opacity `alpha` in
    /// (0, 1].
    Label { rect: Rect, alpha: f32 },
    /// A dot at its centre, which names it when the pointer is over it: its
    /// label would have covered another or a panel.
    Marker,
    /// Nothing: its disc fills the view.
    Hidden,
}

/// A label's opacity for a disc of apparent radius `disc_radius_pt` on
/// `screen`: 1 for small discs, falling to 0 as the disc grows to fill the
/// view, never rising with the radius.
pub fn fade_alpha(disc_radius_pt: f32, screen: Rect) -> f32 {
    let half = 0.5 * screen.width().min(screen.height());
    let fraction = disc_radius_pt / half.max(1.0);
    let alpha = (FADE_END - fraction) / (FADE_END - FADE_START);
    if alpha.is_nan() {
        0.0
    } else {
        alpha.clamp(0.0, 1.0)
    }
}

/// Places the labels of `bodies` on `screen`, clear of `panels` (screen
/// points), one placement per body in the same order. The larger discs
/// choose first, then the nearer; each label sits above its disc (below it
/// when above would leave the screen), and one that would touch a label
/// already placed or a panel gives way to a marker.
pub fn place_labels(bodies: &[LabelBody], screen: Rect, panels: &[Rect]) -> Vec<Placement> {
    let mut order: Vec<usize> = (0..bodies.len()).collect();
    order.sort_by(|&a, &b| {
        let (a, b) = (&bodies[a], &bodies[b]);
        b.disc_radius_pt
            .total_cmp(&a.disc_radius_pt)
            .then(a.distance_m.total_cmp(&b.distance_m))
    });
    let mut placements = vec![Placement::Hidden; bodies.len()];
    let mut taken: Vec<Rect> = Vec::new();
    for i in order {
        let body = &bodies[i];
        let alpha = fade_alpha(body.disc_radius_pt, screen);
        if alpha <= 0.0 {
            continue;
        }
        let lift = body.disc_radius_pt.min(screen.height()) + GAP_PT;
        let left = body.centre.x - 0.5 * body.text_size.x;
        let above = Rect::from_min_size(
            egui::pos2(left, body.centre.y - lift - body.text_size.y),
            body.text_size,
        );
        let rect = if screen.contains_rect(above) {
            above
        } else {
            Rect::from_min_size(egui::pos2(left, body.centre.y + lift), body.text_size)
        };
        let clear = screen.contains_rect(rect)
            && !panels
                .iter()
                .chain(&taken)
                .any(|other| other.intersects(rect));
        placements[i] = if clear {
            taken.push(rect);
            Placement::Label { rect, alpha }
        } else {
            Placement::Marker
        };
    }
    placements
}

/// One body's label as drawn in the latest frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedLabel {
    pub body: Entity,
    pub name: String,
    /// The disc's centre, screen points.
    pub centre: Pos2,
    pub placement: Placement,
}

/// The labels of the latest frame that drew them, for tests and
/// screenshots to measure; `pass` is egui's pass number of that frame, so
/// that a layout older than the current pass is known to be no longer shown.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct LabelLayout {
    pub pass: u64,
    pub labels: Vec<PlacedLabel>,
}

/// The screen rectangles of the windows and areas shown over the view.
fn panel_rects(ctx: &egui::Context) -> Vec<Rect> {
    ctx.memory(|memory| {
        memory
            .areas()
            .visible_layer_ids()
            .into_iter()
            .filter(|layer| matches!(layer.order, egui::Order::Middle | egui::Order::Foreground))
            .filter_map(|layer| memory.area_rect(layer.id))
            .collect()
    })
}

/// Places and paints each on-screen body's name beneath the panels, and
/// records the layout in [`LabelLayout`]; with `shown` false, paints
/// nothing and records an empty layout.
pub(super) fn draw(ctx: &egui::Context, world: &mut World, shown: bool) {
    let pass = ctx.cumulative_pass_nr();
    let (Some(camera), Some(viewport), true) = (
        world.get_resource::<Camera>().copied(),
        world.get_resource::<Viewport>().copied(),
        shown,
    ) else {
        world.insert_resource(LabelLayout {
            pass,
            labels: Vec::new(),
        });
        return;
    };
    let screen = ctx.content_rect();
    let layer = egui::LayerId::new(egui::Order::Background, egui::Id::unique("body labels"));
    let painter = ctx.layer_painter(layer);
    let font = egui::FontId::proportional(FONT_SIZE_PT);
    let colour = egui::Color32::from_gray(230);
    let mut named = Vec::new();
    let mut bodies = Vec::new();
    let mut query = world.query::<(Entity, &Name, &WorldPosition, &Radius)>();
    for (entity, name, position, radius) in query.iter(world) {
        let Some(ndc) = project(&camera, &viewport, position.0) else {
            continue;
        };
        if ndc.x.abs() > 1.0 || ndc.y.abs() > 1.0 {
            continue;
        }
        let distance = (position.0 - camera.position).length();
        // The disc's angular radius in screen points.
        let disc = (radius.0 / distance.max(radius.0)).asin() / camera.fov_y_rad
            * f64::from(screen.height());
        let galley = painter.layout_no_wrap(name.to_string(), font.clone(), colour);
        named.push((entity, name.to_string()));
        bodies.push(LabelBody {
            centre: egui::pos2(
                screen.center().x + (ndc.x as f32) * 0.5 * screen.width(),
                screen.center().y - (ndc.y as f32) * 0.5 * screen.height(),
            ),
            disc_radius_pt: disc as f32,
            distance_m: distance,
            text_size: galley.size(),
        });
    }
    let placements = place_labels(&bodies, screen, &panel_rects(ctx));
    // The pointer names a marker only where no panel covers it.
    let pointer = ctx
        .pointer_hover_pos()
        .filter(|&at| ctx.layer_id_at(at).is_none_or(|over| over == layer));
    let mut labels = Vec::with_capacity(bodies.len());
    for (((body, name), placed), placement) in named.into_iter().zip(&bodies).zip(placements) {
        match placement {
            Placement::Label { rect, alpha } => {
                painter.text(
                    rect.min,
                    egui::Align2::LEFT_TOP,
                    &name,
                    font.clone(),
                    colour.gamma_multiply(alpha),
                );
            }
            Placement::Marker => {
                painter.circle_filled(placed.centre, MARKER_RADIUS_PT, colour);
                if pointer.is_some_and(|at| at.distance(placed.centre) <= MARKER_HOVER_PT) {
                    painter.text(
                        placed.centre + egui::vec2(MARKER_HOVER_PT, 0.0),
                        egui::Align2::LEFT_CENTER,
                        &name,
                        font.clone(),
                        colour,
                    );
                }
            }
            Placement::Hidden => {}
        }
        labels.push(PlacedLabel {
            body,
            name,
            centre: placed.centre,
            placement,
        });
    }
    world.insert_resource(LabelLayout { pass, labels });
}

#[cfg(test)]
mod tests {
    use glam::DQuat;

    use super::*;

    const SCREEN: Rect = Rect {
        min: Pos2::ZERO,
        max: egui::pos2(1280.0, 720.0),
    };

    fn body(x: f32, y: f32, disc_radius_pt: f32, distance_m: f64) -> LabelBody {
        LabelBody {
            centre: egui::pos2(x, y),
            disc_radius_pt,
            distance_m,
            text_size: egui::vec2(40.0, 16.0),
        }
    }

    fn rect(placement: Placement) -> Rect {
        match placement {
            Placement::Label { rect, .. } => rect,
            other => panic!("{other:?} is not a label"),
        }
    }

    #[test]
    fn labels_sit_above_their_discs_or_below_at_the_top_edge() {
        let placed = place_labels(
            &[body(300.0, 300.0, 20.0, 1e9), body(900.0, 10.0, 2.0, 1e9)],
            SCREEN,
            &[],
        );
        // Centred, 4 points above the disc's top, by hand.
        assert_eq!(
            rect(placed[0]),
            Rect::from_min_size(egui::pos2(280.0, 260.0), egui::vec2(40.0, 16.0))
        );
        assert_eq!(rect(placed[1]).min, egui::pos2(880.0, 16.0));
    }

    #[test]
    fn of_two_colliding_labels_the_larger_then_the_nearer_keeps_its_own() {
        // Ten points apart: labels 40 points wide would overlap.
        let small_near = body(400.0, 400.0, 1.0, 1e8);
        let large_far = body(410.0, 402.0, 5.0, 1e11);
        let placed = place_labels(&[small_near, large_far], SCREEN, &[]);
        assert_eq!(placed[0], Placement::Marker);
        assert!(matches!(placed[1], Placement::Label { alpha: 1.0, .. }));
        // Equal discs: the nearer, whichever comes first.
        let far = body(400.0, 400.0, 1.0, 2e8);
        let placed = place_labels(&[far, small_near], SCREEN, &[]);
        assert_eq!(placed[0], Placement::Marker);
        assert!(matches!(placed[1], Placement::Label { .. }));
        // Far apart, both keep their labels, and they do not touch.
        let placed = place_labels(&[small_near, body(800.0, 400.0, 1.0, 2e8)], SCREEN, &[]);
        assert!(!rect(placed[0]).intersects(rect(placed[1])));
    }

    #[test]
    fn a_label_under_a_panel_gives_way() {
        let panel = Rect::from_min_size(egui::pos2(0.0, 0.0), egui::vec2(300.0, 500.0));
        let placed = place_labels(&[body(290.0, 450.0, 1.0, 1e9)], SCREEN, &[panel]);
        assert_eq!(placed[0], Placement::Marker);
        let placed = place_labels(&[body(350.0, 450.0, 1.0, 1e9)], SCREEN, &[panel]);
        assert!(!rect(placed[0]).intersects(panel));
    }

    #[test]
    fn labels_fade_as_their_disc_fills_the_view() {
        // Half the smaller side is 360 points.
        let alphas: Vec<f32> = (0..=800).map(|r| fade_alpha(r as f32, SCREEN)).collect();
        assert!(alphas.windows(2).all(|w| w[1] <= w[0]), "not monotone");
        assert_eq!(alphas[0], 1.0);
        assert_eq!(alphas[144], 1.0);
        assert!(alphas[145] < 1.0 && alphas[359] > 0.0);
        assert_eq!(alphas[360], 0.0);
        // A disc that covers the whole view (radius beyond half the
        // diagonal, 734 points) has no label at all.
        let placed = place_labels(&[body(640.0, 360.0, 740.0, 1e7)], SCREEN, &[]);
        assert_eq!(placed[0], Placement::Hidden);
        let placed = place_labels(&[body(640.0, 360.0, 250.0, 1e7)], SCREEN, &[]);
        let Placement::Label { alpha, .. } = placed[0] else {
            panic!("{:?}", placed[0]);
        };
        assert!((alpha - fade_alpha(250.0, SCREEN)).abs() < 1e-6 && alpha < 1.0);
        assert_eq!(fade_alpha(f32::NAN, SCREEN), 0.0);
    }

    #[test]
    fn projects_ahead_centre_edges_and_behind() {
        let far = DVec3::new(1e11, -2e11, 3e11);
        let camera = Camera {
            position: far,
            orientation: DQuat::IDENTITY,
            fov_y_rad: 90f64.to_radians(),
            ..Camera::default()
        };
        let viewport = Viewport {
            width_px: 200,
            height_px: 100,
        };
        let at = |offset: DVec3| project(&camera, &viewport, far + offset);
        assert_eq!(at(DVec3::new(0.0, 0.0, -10.0)), Some(DVec2::ZERO));
        // tan 45 degrees is 1: one metre up at one metre away is the top.
        let top = at(DVec3::new(0.0, 1.0, -1.0)).unwrap();
        assert!((top - DVec2::new(0.0, 1.0)).length() < 1e-9, "{top}");
        let right = at(DVec3::new(2.0, 0.0, -1.0)).unwrap();
        assert!((right - DVec2::new(1.0, 0.0)).length() < 1e-9, "{right}");
        assert_eq!(at(DVec3::new(0.0, 0.0, 5.0)), None);
    }
}
