//! The compare window driven through egui with synthetic input, as a user
//! would: pressing "Same view" puts every viewport's camera at the same
//! altitude and light elevation relative to its own body.

use std::path::PathBuf;

use bevy_ecs::world::World;
use orrery::compare::{CompareState, LoadedScene, show};
use orrery_systems::body::{Radius, WorldPosition};
use orrery_systems::camera::Camera;
use orrery_systems::light::LightSelection;
use orrery_systems::scene::Scene;

/// The centre of the first piece of text equal to `text` drawn in `output`.
fn find_text(output: &egui::FullOutput, text: &str) -> Option<egui::Pos2> {
    output
        .shapes
        .iter()
        .find_map(|clipped| match &clipped.shape {
            egui::Shape::Text(shape) if shape.galley.text() == text => {
                Some(shape.visual_bounding_rect().center())
            }
            _ => None,
        })
}

fn frame(ctx: &egui::Context, world: &mut World, events: Vec<egui::Event>) -> egui::FullOutput {
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1600.0, 1200.0),
        )),
        events,
        ..Default::default()
    };
    let mut output = ctx.run_ui(input, |ctx| show(ctx, world));
    // No renderer takes the texture uploads here.
    output.textures_delta.clear();
    output
}

fn click(ctx: &egui::Context, world: &mut World, at: egui::Pos2) {
    frame(ctx, world, vec![egui::Event::PointerMoved(at)]);
    let button = |pressed| egui::Event::PointerButton {
        pos: at,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: egui::Modifiers::NONE,
    };
    frame(ctx, world, vec![button(true)]);
    frame(ctx, world, vec![button(false)]);
}

#[test]
fn same_view_puts_every_viewport_alike() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/solar_system.ron");
    let mut world = World::new();
    world.insert_resource(LoadedScene(Scene::load(&path).unwrap()));
    let mut state = CompareState::default();
    state.open = true;
    world.insert_resource(state);
    let ctx = egui::Context::default();
    // A window lays itself out unseen in its first frame.
    frame(&ctx, &mut world, Vec::new());
    let output = frame(&ctx, &mut world, Vec::new());
    let button =
        find_text(&output, "Same view").expect("the compare window has a Same view button");
    click(&ctx, &mut world, button);
    let state = world.resource::<CompareState>();
    assert_eq!(state.error, None);
    let comparison = state
        .comparison
        .as_ref()
        .expect("pressing Same view builds the viewports");
    assert_eq!(comparison.viewports.len(), 3);
    let same = state.same_view;
    for viewport in &comparison.viewports {
        let world = &viewport.sim.world;
        let camera = *world.resource::<Camera>();
        let body = camera.focus.unwrap();
        let centre = world.get::<WorldPosition>(body).unwrap().0;
        let radius = world.get::<Radius>(body).unwrap().0;
        let LightSelection::Star(star) = *world.resource::<LightSelection>() else {
            panic!()
        };
        let up = (camera.position - centre).normalize();
        let to_light = (world.get::<WorldPosition>(star).unwrap().0 - centre).normalize();
        let altitude = (camera.position - centre).length() - radius;
        let elevation = to_light.dot(up).asin().to_degrees();
        assert!(
            (altitude - same.altitude_m).abs() < 0.01,
            "{}: {altitude} m",
            viewport.choice.body
        );
        assert!(
            (elevation - same.sun_elevation_deg).abs() < 0.05,
            "{}: {elevation}°",
            viewport.choice.body
        );
    }
    // The viewports' labels name each body and its parameters, from the
    // frame after their first, in which they measure themselves.
    frame(&ctx, &mut world, Vec::new());
    let output = frame(&ctx, &mut world, Vec::new());
    for body in ["Earth", "Mars", "Titan"] {
        assert!(find_text(&output, body).is_some(), "no label for {body}");
    }
    let rayleigh_lines = output
        .shapes
        .iter()
        .filter(|c| matches!(&c.shape, egui::Shape::Text(t) if t.galley.text().starts_with("Rayleigh β ")))
        .count();
    assert_eq!(rayleigh_lines, 3);
}
