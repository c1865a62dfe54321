//! The basic UI over the 3D view: frame rate, adapter, where the camera is,
//! whether it stands in the night, and a line of controls; F1 opens the full list (`crate::ui::help`).

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use orrery_systems::camera::CameraRig;
use orrery_systems::view::solar_hour;

use super::AppInfo;
use crate::compare::CompareState;
use crate::window::input::{COMPARE_HINT, CONTROLS_HINT};

/// Builds the overlay from the world; a UI hook for [`crate::window::run`].
pub fn show(ctx: &egui::Context, world: &mut World) {
    let place = camera_place(world);
    let night = super::bodies::night_status(world);
    let comparing = world
        .get_resource::<CompareState>()
        .and_then(CompareState::shown)
        .is_some();
    let Some(status) = world.get_resource::<AppInfo>() else {
        return;
    };
    egui::Area::new(egui::Id::unique(super::dock::FIXED_AREAS[1]))
        .anchor(egui::Align2::LEFT_BOTTOM, [8.0, -8.0])
        .interactable(false)
        .show(ctx, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.label(format!("{:.0} frames/s", status.fps));
                ui.label(&status.adapter);
                ui.label(place);
                if let Some(night) = night {
                    ui.label(night);
                }
                if let Some(news) = &status.status {
                    ui.label(news);
                }
                ui.weak(if comparing {
                    COMPARE_HINT
                } else {
                    CONTROLS_HINT
                });
            });
        });
}

/// The window's title: what is in view, e.g. "Orrery: Mars, landed, 16:00
/// local".
pub fn title(world: &World) -> String {
    let what = match (compared(world), world.get_resource::<CameraRig>()) {
        (Some(compared), _) => compared,
        (None, Some(CameraRig::Body(view))) if view.rotates_with_body => {
            match solar_hour(world, view) {
                Ok(hour) => {
                    // Whole minutes, rounded down, so 23:59.9 is not "24:00".
                    let minutes = (hour * 60.0).floor() as u32 % (24 * 60);
                    format!(
                        "{}, landed, {:02}:{:02} local",
                        name(world, view.body),
                        minutes / 60,
                        minutes % 60
                    )
                }
                Err(_) => format!("{}, landed", name(world, view.body)),
            }
        }
        (None, Some(CameraRig::Body(view))) => format!("{}, in orbit", name(world, view.body)),
        (None, rig) => moving(world, rig),
    };
    format!("Orrery: {what}")
}

/// Where the camera is, in words: at a body, flying to one, or free; in
/// compare mode, the bodies compared.
fn camera_place(world: &World) -> String {
    match (compared(world), world.get_resource::<CameraRig>()) {
        (Some(compared), _) => compared,
        (None, Some(CameraRig::Body(view))) => format!("at {}", name(world, view.body)),
        (None, rig) => moving(world, rig),
    }
}

/// "comparing A, B" while compare mode is shown.
fn compared(world: &World) -> Option<String> {
    let comparison = world
        .get_resource::<CompareState>()
        .and_then(CompareState::shown)?;
    let bodies: Vec<&str> = comparison
        .viewports
        .iter()
        .map(|v| v.choice.body.as_str())
        .collect();
    Some(format!("comparing {}", bodies.join(", ")))
}

/// A camera off any body: in flight to one, or free.
fn moving(world: &World, rig: Option<&CameraRig>) -> String {
    match rig {
        Some(CameraRig::Flight(flight)) => format!("flying to {}", name(world, flight.to.body)),
        _ => "free flight".to_owned(),
    }
}

fn name(world: &World, body: Entity) -> String {
    world
        .get::<Name>(body)
        .map_or_else(|| "an unnamed body".to_owned(), |name| name.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use orrery_systems::camera::BodyView;

    /// Runs the overlay on a headless context, returning the text it drew.
    fn draw(world: &mut World) -> String {
        let ctx = egui::Context::default();
        // Every character of the overlay must be in the shipped fonts.
        ctx.set_fonts(crate::ui::fonts());
        ctx.set_missing_glyph_policy(egui::MissingGlyphPolicy::Panic);
        // The first frame loads the fonts and sizes the areas; the second
        // is what a user sees.
        let mut frame = || {
            let mut output = ctx.run_pass(egui::RawInput::default(), |ctx| show(ctx, world));
            // Nothing is painted, so the font atlas goes nowhere.
            output.textures_delta.clear();
            output
        };
        frame();
        let output = frame();
        output
            .shapes
            .iter()
            .filter_map(|clipped| match &clipped.shape {
                egui::Shape::Text(text) => Some(text.galley.text().to_owned()),
                _ => None,
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn shows_rate_adapter_and_focus() {
        let mut world = World::new();
        let earth = world.spawn(Name::new("Earth")).id();
        world.insert_resource(CameraRig::Body(BodyView::orbit(earth, 1e7)));
        world.insert_resource(AppInfo {
            adapter: "llvmpipe (Vulkan, Cpu)".into(),
            fps: 59.6,
            status: Some("saved orrery-0001.png".into()),
            ..AppInfo::default()
        });
        let text = draw(&mut world);
        for expected in [
            "60 frames/s",
            "llvmpipe (Vulkan, Cpu)",
            "at Earth",
            "saved orrery-0001.png",
            "F1",
        ] {
            assert!(text.contains(expected), "{expected} missing from {text}");
        }
        world.insert_resource(CameraRig::default());
        assert!(draw(&mut world).contains("free flight"));
    }
}
