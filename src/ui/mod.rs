//! The egui panels over the 3D view. They keep their own state in ECS
//! resources and act only by reading and editing the world: the camera rig,
//! the clock, the light selection and the atmospheres. The window calls
//! [`show`] once a frame, after the simulation update and before rendering.

mod bodies;
mod editor;
pub mod help;
mod labels;
mod light;
pub mod orders;
pub mod overlay;
pub(crate) mod progress;
pub mod sliders;
mod stats;
pub mod table_image;
mod time;

use std::path::PathBuf;
use std::sync::Arc;

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;

pub use editor::EditorState;
pub use time::EclipseSearch;

use crate::compare::{self, CompareState};
pub use labels::project;

/// What the window knows and the panels show: the window keeps the frame
/// rate and the adapter up to date, and whoever loads the scene sets its
/// path. Without it the panels say "unknown" and cannot save.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct AppInfo {
    /// Frames per second, averaged by the window.
    pub fps: f64,
    /// The graphics adapter's name and backend, e.g. "llvmpipe (Vulkan)".
    pub adapter: String,
    /// The scene file the world was loaded from; `None` for the embedded
    /// default scene, which cannot be saved into.
    pub scene_path: Option<PathBuf>,
}

/// Which panels are open and what they are set to, kept in the world so
/// that the UI itself holds nothing between frames.
#[derive(Resource)]
pub struct UiState {
    pub bodies_open: bool,
    pub time_open: bool,
    pub light_open: bool,
    pub editor_open: bool,
    pub stats_open: bool,
    pub help_open: bool,
    /// Whether body names are drawn over the view.
    pub labels: bool,
    /// Where Land puts the camera, degrees.
    pub land_latitude_deg: f64,
    pub land_longitude_deg: f64,
    /// What the Time panel's last eclipse search found, and one under way.
    pub eclipse_status: EclipseSearch,
    pub editor: EditorState,
}

impl Default for UiState {
    fn default() -> Self {
        Self {
            bodies_open: true,
            time_open: true,
            light_open: false,
            editor_open: false,
            stats_open: false,
            help_open: false,
            labels: true,
            land_latitude_deg: 0.0,
            land_longitude_deg: 0.0,
            eclipse_status: EclipseSearch::default(),
            editor: EditorState::default(),
        }
    }
}

/// Builds every panel for this frame from `world`, and applies what the
/// user did to it.
pub fn show(ctx: &egui::Context, world: &mut World) {
    world.get_resource_or_insert_with(UiState::default);
    world.resource_scope(|world, mut state: Mut<UiState>| {
        let state = &mut *state;
        help::handle_keys(ctx, state);
        let mut compare = world.get_resource_or_insert_with(CompareState::default);
        let comparing = compare.shown().is_some();
        toolbar(ctx, state, &mut compare.open, comparing);
        // The main view's panels act on the main view, which compare mode
        // hides; they come back with it.
        if !comparing {
            if state.labels {
                labels::draw(ctx, world);
            }
            bodies::window(ctx, world, state);
            time::window(ctx, world, state);
            light::window(ctx, world, &mut state.light_open);
            editor::window(ctx, world, state);
        }
        stats::window(ctx, world, &mut state.stats_open);
        help::window(ctx, &mut state.help_open);
        compare::show(ctx, world);
    });
}

/// The row of toggles that opens and closes the panels; those of the main
/// view's panels are greyed out while `comparing` hides that view.
fn toolbar(ctx: &egui::Context, state: &mut UiState, compare_open: &mut bool, comparing: bool) {
    egui::Area::new(egui::Id::unique("orrery toolbar"))
        .anchor(egui::Align2::CENTER_TOP, egui::vec2(0.0, 4.0))
        .show(ctx, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.add_enabled_ui(!comparing, |ui| {
                        ui.toggle_value(&mut state.bodies_open, "Bodies");
                        ui.toggle_value(&mut state.time_open, "Time");
                        ui.toggle_value(&mut state.light_open, "Light");
                        ui.toggle_value(&mut state.editor_open, "Atmosphere");
                    });
                    ui.toggle_value(&mut state.stats_open, "Stats");
                    ui.toggle_value(compare_open, "Compare");
                    ui.add_enabled_ui(!comparing, |ui| {
                        ui.toggle_value(&mut state.labels, "Labels");
                    });
                    ui.toggle_value(&mut state.help_open, "Help (F1)");
                });
            });
        });
}

/// The display name of `entity`, or a placeholder for one without a name.
fn name_of(world: &World, entity: Entity) -> String {
    world
        .get::<Name>(entity)
        .map_or_else(|| format!("{entity}"), |n| n.as_str().to_owned())
}

/// The body the camera is attached to, if any.
fn focus(world: &World) -> Option<Entity> {
    world
        .get_resource::<orrery_systems::camera::Camera>()
        .and_then(|c| c.focus)
}

/// egui's usual fonts: Ubuntu Light for text, Hack for code.
pub fn fonts() -> egui::FontDefinitions {
    let mut fonts = egui::FontDefinitions::empty();
    for (name, bytes) in [
        ("Ubuntu-Light", epaint_default_fonts::UBUNTU_LIGHT),
        ("Hack", epaint_default_fonts::HACK_REGULAR),
    ] {
        fonts.font_data.insert(
            name.to_owned(),
            Arc::new(egui::FontData::from_static(bytes)),
        );
    }
    let family = |names: &[&str]| names.iter().map(|&name| name.to_owned()).collect();
    fonts.families.insert(
        egui::FontFamily::Proportional,
        family(&["Ubuntu-Light", "Hack"]),
    );
    fonts.families.insert(
        egui::FontFamily::Monospace,
        family(&["Hack", "Ubuntu-Light"]),
    );
    fonts
}
