//! The Surface section of the editor: the focused body's ground generator
//! with a control for each of its parameters, changed live (the renderer
//! bakes the ground again), Reset to the scene's values, and Save into the
//! scene file beside the atmosphere.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use orrery_systems::albedo_map::AlbedoMap;
use orrery_systems::scene::save_surface;
use orrery_systems::surface::{SurfaceGenerator, SurfaceSpec};

use super::editor::{scene_save_button, show_outcome};

/// The section's memory between frames.
#[derive(Default)]
pub struct SurfaceEditorState {
    /// Each body's generator as the scene gave it (or as last saved).
    loaded: HashMap<Entity, SurfaceSpec>,
    /// The outcome of the latest save.
    message: Option<Result<String, String>>,
}

/// The section for `body`, or nothing when its ground is one flat colour.
/// A picture in the scene is named; it is edited outside Orrery.
pub(super) fn section(
    ui: &mut egui::Ui,
    world: &mut World,
    state: &mut SurfaceEditorState,
    body: Entity,
    name: &str,
) {
    let generator = world.get::<SurfaceGenerator>(body).map(|g| g.spec);
    let picture = world.get::<AlbedoMap>(body).map(|m| (m.width, m.height));
    if generator.is_none() && picture.is_none() {
        return;
    }
    egui::CollapsingHeader::new("Surface")
        .default_open(false)
        .show(ui, |ui| {
            if let Some((width, height)) = picture {
                ui.label(format!(
                    "Albedo from the scene's picture ({width}×{height}), relief from the generator"
                ));
            }
            let Some(current) = generator else {
                return;
            };
            let loaded = *state.loaded.entry(body).or_insert(current);
            let mut reset = false;
            ui.horizontal(|ui| {
                reset = ui
                    .add_enabled(current != loaded, egui::Button::new("Reset surface"))
                    .on_hover_text("back to the scene file's values")
                    .clicked();
                save_button(ui, world, state, body, name, current);
            });
            show_outcome(ui, &state.message);
            let edited = if reset { loaded } else { controls(ui, current) };
            // The controls keep every value in range, so an edit always
            // validates; the check stays for what a slider may round to.
            if edited != current
                && edited.validate().is_ok()
                && let Some(mut generator) = world.get_mut::<SurfaceGenerator>(body)
            {
                *generator = SurfaceGenerator::new(edited);
            }
        });
}

fn save_button(
    ui: &mut egui::Ui,
    world: &World,
    state: &mut SurfaceEditorState,
    body: Entity,
    name: &str,
    current: SurfaceSpec,
) {
    if let Some(path) = scene_save_button(ui, world, "Save surface") {
        state.message = Some(match save_surface(&path, name, &current) {
            Ok(()) => {
                state.loaded.insert(body, current);
                Ok(format!("Saved {name}'s surface into {}", path.display()))
            }
            Err(e) => Err(format!("Not saved: {e}")),
        });
    }
}

/// A control for every parameter of `current`; returns the edited copy.
fn controls(ui: &mut egui::Ui, current: SurfaceSpec) -> SurfaceSpec {
    let mut edited = current;
    let share = |ui: &mut egui::Ui, value: &mut f32, label: &str| {
        ui.add(egui::Slider::new(value, 0.0..=1.0).text(label));
    };
    let latitude = |ui: &mut egui::Ui, value: &mut f32, label: &str| {
        ui.add(egui::Slider::new(value, 0.0..=90.0).text(label).suffix("°"));
    };
    let seed = |ui: &mut egui::Ui, value: &mut u32| {
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(value));
            ui.label("seed");
        });
    };
    match &mut edited {
        SurfaceSpec::Terran {
            seed: s,
            sea_level,
            ice_caps_deg,
        } => {
            ui.label("Terran: oceans, continents, ice caps");
            seed(ui, s);
            share(ui, sea_level, "sea level (share under the sea)");
            latitude(ui, ice_caps_deg, "ice caps from latitude");
        }
        SurfaceSpec::Desert {
            seed: s,
            dark_share,
            polar_caps_deg,
        } => {
            ui.label("Desert: bright and dark regions, polar caps");
            seed(ui, s);
            share(ui, dark_share, "dark regions (share)");
            latitude(ui, polar_caps_deg, "polar caps from latitude");
        }
        SurfaceSpec::Cratered {
            seed: s,
            maria,
            craters,
        } => {
            ui.label("Cratered: maria, highlands, craters");
            seed(ui, s);
            share(ui, maria, "maria (share)");
            share(ui, craters, "craters (share of cells)");
        }
        SurfaceSpec::Hazy {
            seed: s,
            colour,
            contrast,
        } => {
            ui.label("Hazy: a low-contrast ground");
            seed(ui, s);
            for (value, channel) in colour.iter_mut().zip(["R", "G", "B"]) {
                share(ui, value, &format!("albedo {channel}"));
            }
            share(ui, contrast, "contrast");
        }
    }
    edited
}
