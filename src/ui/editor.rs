//! The atmosphere editor for the focused body (below its Surface section,
//! `surface_editor`): a slider for every parameter
//! within its valid range, Reset to the scene's values, the lookup tables
//! as images (the optical depths' four channels, the higher orders'
//! radiance and irradiance), and Save into the scene file.
//!
//! The editor works on a copy and writes the `Atmosphere` component only
//! when a value really changed and the whole passes `validate()`, so that
//! change detection rebuilds that body's table and nothing else. Where the
//! rebuild runs in the background, a progress bar shows it.

use std::collections::HashMap;

use bevy_ecs::change_detection::{DetectChanges, Tick};
use bevy_ecs::prelude::*;
use orrery_systems::atmosphere::{Atmosphere, MultipleScatteringTable, OpticalDepthTable};
use orrery_systems::scene::save_atmosphere;
use orrery_systems::tables::{TableBuilds, TableError};

use super::dock::{self, Side};
use super::sliders::atmosphere_sliders;
use super::{AppInfo, UiState, focus, name_of, progress, surface_editor};
use crate::ui::table_image::{channel_strip, multiple_scattering_strip};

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
    multiple: Option<TableTexture>,
}

/// The picture of one body's table as an egui texture, and the tick at
/// which that table last changed, so it is rebuilt only when the table is.
struct TableTexture {
    body: Entity,
    changed: Tick,
    texture: egui::TextureHandle,
}

impl EditorState {
    /// Lets go of the tables' textures, which a new renderer does not have,
    /// so that the next frame makes them again.
    pub(super) fn forget_textures(&mut self) {
        self.table = None;
        self.multiple = None;
    }
}

pub(super) fn window(ctx: &egui::Context, world: &mut World, state: &mut UiState) {
    let mut open = state.editor_open;
    dock::window(ctx, "Atmosphere", Side::Left, &mut open)
        .default_height(700.0)
        .vscroll(true)
        .show(ctx, |ui| {
            let Some(body) = focus(world) else {
                ui.label("Click a body to edit its atmosphere.");
                return;
            };
            let name = name_of(world, body);
            surface_editor::section(ui, world, &mut state.surface_editor, body, &name);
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
    show_outcome(ui, &state.message);
    // The old tables stay in use until the new ones are ready.
    if let Some(rebuild) = world
        .get_resource::<TableBuilds>()
        .and_then(|builds| builds.progress(body))
    {
        progress::bar(ui, "Rebuilding the tables", rebuild, false);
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

/// The outcome of the latest edit or save: `Ok` says what happened, `Err`
/// why not.
pub(super) fn show_outcome(ui: &mut egui::Ui, outcome: &Option<Result<String, String>>) {
    match outcome {
        Some(Ok(text)) => {
            ui.label(text);
        }
        Some(Err(text)) => {
            ui.colored_label(ui.visuals().error_fg_color, text);
        }
        None => {}
    }
}

/// A button `label` that saves into the scene file, disabled (saying why)
/// when the scene is the built-in default; the file's path when clicked.
pub(super) fn scene_save_button(
    ui: &mut egui::Ui,
    world: &World,
    label: &str,
) -> Option<std::path::PathBuf> {
    let path = world
        .get_resource::<AppInfo>()
        .and_then(|i| i.scene_path.clone());
    let button = ui
        .add_enabled(path.is_some(), egui::Button::new(label))
        .on_disabled_hover_text(
            "the scene is the built-in default, with no file to save into; \
             start Orrery with a scene file",
        );
    if path.is_none() {
        ui.small("(no scene file to save into)");
    }
    path.filter(|_| button.clicked())
}

/// Save into the scene file, or why that cannot be done.
fn save_button(
    ui: &mut egui::Ui,
    world: &World,
    state: &mut EditorState,
    name: &str,
    current: Atmosphere,
) {
    if let Some(path) = scene_save_button(ui, world, "Save") {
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

/// The body's tables as pictures, or why it has none.
fn table_view(ui: &mut egui::Ui, world: &World, state: &mut EditorState, body: Entity) {
    if let Some(error) = world.get::<TableError>(body) {
        ui.colored_label(
            ui.visuals().error_fg_color,
            format!("No table: {}", error.0),
        );
        return;
    }
    let entity = world.get_entity(body).ok();
    let (Some(table), Some(ms), Some(atmosphere)) = (
        entity.and_then(|e| e.get_ref::<OpticalDepthTable>()),
        entity.and_then(|e| e.get_ref::<MultipleScatteringTable>()),
        world.get::<Atmosphere>(body),
    ) else {
        ui.label("The tables are being built.");
        return;
    };
    let texture = cached(
        ui.ctx(),
        &mut state.table,
        body,
        table.last_changed(),
        || {
            let strip = channel_strip(&table, atmosphere);
            (
                "optical depth table",
                egui::ColorImage::from_gray([strip.width, strip.height], &strip.pixels),
            )
        },
    );
    ui.label(format!(
        "Lookup table, {}x{} texels: Rayleigh density | Rayleigh optical length | \
         Mie density | Mie optical length",
        table.width(),
        table.height()
    ));
    ui.small("Height across (ground at left), angle from vertical down (zenith at top).");
    show_texture(ui, &texture);
    ui.separator();
    let texture = cached(
        ui.ctx(),
        &mut state.multiple,
        body,
        ms.last_changed(),
        || {
            let strip = multiple_scattering_strip(&ms);
            (
                "multiple scattering table",
                egui::ColorImage::from_rgb([strip.width, strip.height], &strip.pixels),
            )
        },
    );
    ui.label(format!(
        "Multiple-scattering table, {}x{} texels: mean radiance of the second and \
         higher orders (colour) | the sky's irradiance on the ground (luminance, grey); \
         each on a log scale over four decades",
        ms.width(),
        ms.height()
    ));
    ui.small(
        "Columns: height as sqrt(h / thickness), ground at left. Rows: cosine of the \
         light's zenith angle, from -1 (light straight below) at top to 1 (overhead) \
         at bottom, crowded round the horizon.",
    );
    show_texture(ui, &texture);
}

/// The texture in `slot` if it is of `body`'s table as it was at
/// `changed`; otherwise a new one of the named picture `make` draws.
fn cached(
    ctx: &egui::Context,
    slot: &mut Option<TableTexture>,
    body: Entity,
    changed: Tick,
    make: impl FnOnce() -> (&'static str, egui::ColorImage),
) -> egui::TextureHandle {
    match slot {
        Some(cached) if cached.body == body && cached.changed == changed => cached.texture.clone(),
        _ => {
            let (name, image) = make();
            let texture = ctx.load_texture(name, image, egui::TextureOptions::NEAREST);
            *slot = Some(TableTexture {
                body,
                changed,
                texture: texture.clone(),
            });
            texture
        }
    }
}

/// `texture` [`TABLE_WIDTH_PT`] wide, at its own aspect.
fn show_texture(ui: &mut egui::Ui, texture: &egui::TextureHandle) {
    let size = texture.resolution_vec2();
    let shown = egui::vec2(TABLE_WIDTH_PT, TABLE_WIDTH_PT * size.y / size.x.max(1.0));
    ui.add(egui::Image::from_texture(egui::load::SizedTexture::new(
        texture.id(),
        shown,
    )));
}
