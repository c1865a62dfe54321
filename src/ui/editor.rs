//! The atmosphere editor for the focused body: a slider for every parameter
//! within its valid range, Reset to the scene's values, the lookup table's
//! four channels as images, and Save into the scene file.
//!
//! The editor works on a copy and writes the `Atmosphere` component only
//! when a value really changed and the whole passes `validate()`, so that
//! change detection rebuilds that body's table and nothing else.

use std::collections::HashMap;
use std::ops::RangeInclusive;

use bevy_ecs::change_detection::{DetectChanges, Tick};
use bevy_ecs::prelude::*;
use orrery_systems::atmosphere::{Atmosphere, OpticalDepthTable};
use orrery_systems::scene::save_atmosphere;
use orrery_systems::tables::TableError;

use super::{AppInfo, UiState, focus, name_of};
use crate::table_image::channel_strip;

/// The largest scattering or extinction coefficient offered, 1/m: an
/// optical depth of 100 per kilometre, far thicker than Venus's clouds.
const MAX_COEFFICIENT_PER_M: f32 = 0.1;
/// The smallest non-zero coefficient the log sliders reach, 1/m.
const MIN_COEFFICIENT_PER_M: f64 = 1e-10;
/// Shell thickness and scale heights as fractions of the body's radius:
/// wide enough for every scene atmosphere (Titan's haze is 0.23 radii
/// thick), and small enough that the shell stays a thin layer.
const MAX_THICKNESS_RADII: f32 = 0.5;
const MAX_SCALE_HEIGHT_RADII: f32 = 0.1;
/// The thinnest shell and smallest scale height offered, metres.
const MIN_LENGTH_M: f32 = 1.0;
/// Mie asymmetry stays off +-1, where the phase function is a delta.
const MAX_MIE_G: f32 = 0.999;
/// Width of the table images, points.
const TABLE_WIDTH_PT: f32 = 420.0;

/// The editor's memory between frames.
#[derive(Default)]
pub struct EditorState {
    /// Each body's atmosphere as the scene gave it (or as last saved), for
    /// Reset. A body is added the first time the editor sees it, which is
    /// before any edit, since edits come only through the editor.
    loaded: HashMap<Entity, Atmosphere>,
    /// The outcome of the latest refused edit or save: `Ok` says what
    /// happened, `Err` why not.
    message: Option<Result<String, String>>,
    table: Option<TableTexture>,
}

/// The channel strip of one body's table as an egui texture, and the tick
/// at which that table last changed, so it is rebuilt only when the table
/// is.
struct TableTexture {
    body: Entity,
    changed: Tick,
    texture: egui::TextureHandle,
}

pub(super) fn window(ctx: &egui::Context, world: &mut World, state: &mut UiState) {
    let mut open = state.editor_open;
    egui::Window::new("Atmosphere")
        .open(&mut open)
        .default_pos(egui::pos2(560.0, 40.0))
        .default_height(700.0)
        .vscroll(true)
        .show(ctx, |ui| {
            let Some(body) = focus(world) else {
                ui.label("Click a body to edit its atmosphere.");
                return;
            };
            let Some(current) = world.get::<Atmosphere>(body).copied() else {
                ui.label(format!("{} has no atmosphere.", name_of(world, body)));
                return;
            };
            edit(ui, world, &mut state.editor, body, current);
        });
    state.editor_open = open;
}

fn edit(
    ui: &mut egui::Ui,
    world: &mut World,
    state: &mut EditorState,
    body: Entity,
    current: Atmosphere,
) {
    let loaded = *state.loaded.entry(body).or_insert(current);
    let name = name_of(world, body);
    ui.heading(&name);
    // The buttons and their outcome come first, where they stay in view
    // however far the sliders and the table reach down.
    let mut reset = false;
    ui.horizontal(|ui| {
        reset = ui
            .add_enabled(current != loaded, egui::Button::new("Reset"))
            .on_hover_text("back to the scene file's values")
            .clicked();
        save_button(ui, world, state, &name, current);
    });
    match &state.message {
        Some(Ok(text)) => {
            ui.label(text);
        }
        Some(Err(text)) => {
            ui.colored_label(ui.visuals().error_fg_color, text);
        }
        None => {}
    }
    ui.separator();
    let edited = if reset {
        loaded
    } else {
        atmosphere_sliders(ui, current)
    };
    if edited != current {
        match edited.validate() {
            Ok(()) => {
                if let Some(mut atmosphere) = world.get_mut::<Atmosphere>(body) {
                    *atmosphere = edited;
                }
                state.message = None;
            }
            Err(e) => state.message = Some(Err(format!("Refused: {e}"))),
        }
    }
    ui.separator();
    table_view(ui, world, state, body);
}

/// Every parameter as a slider over its valid range; returns the edited
/// copy.
/// A slider for every parameter of `current` within its valid range,
/// shared with compare mode's variant editor; returns the edited copy.
pub(crate) fn atmosphere_sliders(ui: &mut egui::Ui, current: Atmosphere) -> Atmosphere {
    let mut a = current;
    let radius = a.planet_radius;
    ui.label(format!(
        "Ground radius {:.1} km (the body's radius, fixed)",
        radius / 1e3
    ));
    let mut thickness = a.thickness();
    length(
        ui,
        &mut thickness,
        MAX_THICKNESS_RADII * radius,
        "top of the atmosphere above the ground",
    );
    a.top_radius = radius + thickness;
    ui.separator();
    ui.strong("Rayleigh (molecules)");
    let rayleigh_max = [MAX_COEFFICIENT_PER_M; 3];
    coefficients(
        ui,
        &mut a.rayleigh_scattering,
        [0.0; 3],
        rayleigh_max,
        "Rayleigh scattering",
    );
    let max_scale_height = MAX_SCALE_HEIGHT_RADII * radius;
    length(
        ui,
        &mut a.rayleigh_scale_height,
        max_scale_height,
        "Rayleigh scale height",
    );
    ui.separator();
    ui.strong("Mie (aerosols)");
    // Extinction is scattering plus absorption, so each bounds the other:
    // neither slider can cross the other's value.
    let (scattering, extinction) = (a.mie_scattering.to_array(), a.mie_extinction.to_array());
    let extinction_max = extinction.map(|e| e.min(MAX_COEFFICIENT_PER_M));
    coefficients(
        ui,
        &mut a.mie_scattering,
        [0.0; 3],
        extinction_max,
        "Mie scattering",
    );
    coefficients(
        ui,
        &mut a.mie_extinction,
        scattering,
        rayleigh_max,
        "Mie extinction",
    );
    length(
        ui,
        &mut a.mie_scale_height,
        max_scale_height,
        "Mie scale height",
    );
    ui.add(
        egui::Slider::new(&mut a.mie_g, -MAX_MIE_G..=MAX_MIE_G)
            .clamping(egui::SliderClamping::Edits)
            .text("Mie asymmetry g (> 0 scatters forward)"),
    );
    a
}

/// One slider per RGB channel of a coefficient in 1/m, each between its
/// channel of `low` and `high`, on a log scale that still reaches zero.
fn coefficients(
    ui: &mut egui::Ui,
    value: &mut glam::Vec3,
    low: [f32; 3],
    high: [f32; 3],
    what: &str,
) {
    for (c, channel) in ["R", "G", "B"].into_iter().enumerate() {
        let range = f64::from(low[c])..=f64::from(high[c]);
        let mut v = f64::from(value[c]);
        let text = format!("{what} {channel} (1/m)");
        if ui
            .add(log_slider(&mut v, range, MIN_COEFFICIENT_PER_M, text))
            .changed()
        {
            value[c] = v as f32;
        }
    }
}

/// A length in metres, from [`MIN_LENGTH_M`] to `max_m`, on a log scale.
fn length(ui: &mut egui::Ui, value: &mut f32, max_m: f32, what: &str) {
    let range = f64::from(MIN_LENGTH_M)..=f64::from(max_m.max(MIN_LENGTH_M));
    let mut v = f64::from(*value);
    let text = format!("{what} (m)");
    if ui
        .add(log_slider(&mut v, range, f64::from(MIN_LENGTH_M), text))
        .changed()
    {
        *value = v as f32;
    }
}

/// A log slider that clamps what the user enters (typed or dragged) but
/// leaves an untouched value as it is, and shows numbers in scientific
/// notation, since the coefficients span ten orders of magnitude.
fn log_slider(
    value: &mut f64,
    range: RangeInclusive<f64>,
    smallest_positive: f64,
    text: String,
) -> egui::Slider<'_> {
    egui::Slider::new(value, range)
        .logarithmic(true)
        .smallest_positive(smallest_positive)
        .clamping(egui::SliderClamping::Edits)
        .custom_formatter(|v, _| format!("{v:.4e}"))
        .custom_parser(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .text(text)
}

/// Save into the scene file, or why that cannot be done.
fn save_button(
    ui: &mut egui::Ui,
    world: &World,
    state: &mut EditorState,
    name: &str,
    current: Atmosphere,
) {
    let path = world
        .get_resource::<AppInfo>()
        .and_then(|i| i.scene_path.clone());
    let button = ui
        .add_enabled(path.is_some(), egui::Button::new("Save"))
        .on_disabled_hover_text(
            "the scene is the built-in default, with no file to save into; \
             start Orrery with a scene file",
        );
    let Some(path) = path else {
        ui.small("(no scene file to save into)");
        return;
    };
    if button.clicked() {
        state.message = Some(match save_atmosphere(&path, name, &current) {
            Ok(()) => {
                if let Some(entity) = focus(world) {
                    state.loaded.insert(entity, current);
                }
                Ok(format!("Saved {name} into {}", path.display()))
            }
            Err(e) => Err(format!("Not saved: {e}")),
        });
    }
}

/// The four channels of the body's table, or why it has none.
fn table_view(ui: &mut egui::Ui, world: &World, state: &mut EditorState, body: Entity) {
    if let Some(error) = world.get::<TableError>(body) {
        ui.colored_label(
            ui.visuals().error_fg_color,
            format!("No table: {}", error.0),
        );
        return;
    }
    let (Some(table), Some(atmosphere)) = (
        world
            .get_entity(body)
            .ok()
            .and_then(|e| e.get_ref::<OpticalDepthTable>()),
        world.get::<Atmosphere>(body),
    ) else {
        ui.label("The table is being built.");
        return;
    };
    let changed = table.last_changed();
    let stale = state
        .table
        .as_ref()
        .is_none_or(|t| t.body != body || t.changed != changed);
    if stale {
        let strip = channel_strip(&table, atmosphere);
        let image = egui::ColorImage::from_gray([strip.width, strip.height], &strip.pixels);
        let texture =
            ui.ctx()
                .load_texture("optical depth table", image, egui::TextureOptions::NEAREST);
        state.table = Some(TableTexture {
            body,
            changed,
            texture,
        });
    }
    let Some(table_texture) = &state.table else {
        return;
    };
    ui.label(format!(
        "Lookup table, {}x{} texels: Rayleigh density | Rayleigh optical length | \
         Mie density | Mie optical length",
        table.width(),
        table.height()
    ));
    ui.small("Height across (ground at left), angle from vertical down (zenith at top).");
    let size = table_texture.texture.resolution_vec2();
    let shown = egui::vec2(TABLE_WIDTH_PT, TABLE_WIDTH_PT * size.y / size.x.max(1.0));
    ui.add(egui::Image::from_texture(egui::load::SizedTexture::new(
        table_texture.texture.id(),
        shown,
    )));
}
