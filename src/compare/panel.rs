//! The compare window: which bodies, variants and orders of scattering,
//! the shared view's controls, the variant editor, and the table method
//! beside the reference.

use bevy_ecs::prelude::*;
use orrery_systems::atmosphere::Atmosphere;
use orrery_systems::compare::{ALTITUDE_RANGE_M, CompareError, MAX_VIEWPORTS, ViewportChoice};
use orrery_systems::scene::Scene;
use orrery_systems::tables::Orders;

use super::method::{self, MethodComparison};
use super::split;
use super::{CompareState, LoadedScene, ViewportExposure};
use crate::exposure::{ExposureControl, ExposureMode};
use crate::offscreen::Image;
use crate::ui::orders;
use crate::ui::progress;
use crate::ui::sliders::atmosphere_sliders;

/// The atmosphere viewport `index` shows or will show: its variant, or its
/// body's own; `None` for an airless body.
fn shown_atmosphere(state: &CompareState, scene: &Scene, index: usize) -> Option<Atmosphere> {
    let choice = state.choices.get(index)?;
    choice.variant.or_else(|| {
        let spec = scene.bodies.iter().find(|b| b.name == choice.body)?;
        Some(spec.atmosphere?.atmosphere(spec.radius_m as f32))
    })
}

/// Draws the compare window when it is open, and the labels of the
/// viewports the window's view is split into.
pub fn show(ctx: &egui::Context, world: &mut World) {
    let Some(scene) = world.get_resource::<LoadedScene>().map(|s| s.0.clone()) else {
        return;
    };
    // The window's default when it has not said.
    let auto = world
        .get_resource::<ExposureControl>()
        .is_none_or(|control| control.mode == ExposureMode::Auto);
    let mut state = world.get_resource_or_insert_with(CompareState::default);
    if !state.open {
        return;
    }
    let state = &mut *state;
    if let Some(comparison) = &state.comparison {
        split::show_labels(ctx, comparison);
    }
    let mut open = true;
    egui::Window::new("Compare atmospheres")
        .open(&mut open)
        .default_width(320.0)
        // Over the last viewport's ground, clear of the skies, which are
        // what compare mode is for; the main view's panels are hidden.
        .default_pos(ctx.content_rect().right_bottom() - egui::vec2(340.0, 330.0))
        .show(ctx, |ui| {
            controls(ui, state, &scene, auto);
            if let Some(error) = &state.error {
                ui.colored_label(egui::Color32::LIGHT_RED, error);
            }
            method(ui, state);
        });
    state.open = open;
    variant_editor(ctx, state, &scene);
}

/// The editor of one viewport's variant: every parameter of the body's
/// atmosphere, applied to that viewport live, and Reset to the body's own.
fn variant_editor(ctx: &egui::Context, state: &mut CompareState, scene: &Scene) {
    let Some(index) = state.editing.filter(|&i| i < state.choices.len()) else {
        state.editing = None;
        return;
    };
    let body = state.choices[index].body.clone();
    let mut open = true;
    egui::Window::new(format!("Variant of {body} (viewport {})", index + 1))
        .id(egui::Id::unique("variant editor"))
        .open(&mut open)
        .default_pos(egui::pos2(40.0, 120.0))
        .default_height(600.0)
        .vscroll(true)
        .show(ctx, |ui| {
            let Some(current) = shown_atmosphere(state, scene, index) else {
                ui.label(format!("{body} has no atmosphere to vary."));
                return;
            };
            let is_variant = state.choices[index].variant.is_some();
            let reset = ui
                .add_enabled(is_variant, egui::Button::new("Reset"))
                .on_hover_text(format!("back to {body}'s own atmosphere"))
                .clicked();
            ui.separator();
            let edited = atmosphere_sliders(ui, current);
            let variant = if reset {
                None
            } else if edited != current {
                Some(edited)
            } else {
                return;
            };
            set_variant(state, index, variant);
        });
    if !open {
        state.editing = None;
    }
}

/// Gives viewport `index` `variant` (or its body's own atmosphere), in the
/// choices and, when it shows that body, live in the built comparison.
fn set_variant(state: &mut CompareState, index: usize, variant: Option<Atmosphere>) {
    let choice = &mut state.choices[index];
    let live = state
        .comparison
        .as_mut()
        .and_then(|c| c.viewports.get_mut(index))
        .filter(|viewport| viewport.choice.body == choice.body);
    let outcome = match (live, variant) {
        (Some(viewport), _) => viewport.set_variant(variant),
        (None, Some(edited)) => edited
            .validate()
            .map_err(|error| CompareError::InvalidVariant {
                body: choice.body.clone(),
                error,
            }),
        (None, None) => Ok(()),
    };
    match outcome {
        Ok(()) => {
            choice.variant = variant;
            state.error = None;
        }
        Err(error) => state.error = Some(format!("Refused: {error}")),
    }
}

/// Two viewports of the first viewport's body (and variant), single
/// scattering beside every order, built at once.
fn single_vs_all_orders(state: &mut CompareState, scene: &Scene) {
    let first = state
        .choices
        .first()
        .cloned()
        .unwrap_or_else(|| ViewportChoice::of("Earth"));
    state.choices = [Orders::Single, Orders::All]
        .map(|orders| ViewportChoice {
            orders,
            ..first.clone()
        })
        .to_vec();
    state.apply(scene);
}

/// A menu of every other body in the scene, each ticked when the viewport
/// leaves it out; the change shows once the viewports are built again.
fn left_out_menu(ui: &mut egui::Ui, choice: &mut ViewportChoice, scene: &Scene) {
    let title = if choice.left_out.is_empty() {
        "Without…".to_owned()
    } else {
        format!("Without {}", choice.left_out.join(", "))
    };
    ui.menu_button(title, |ui| {
        ui.label("Build this viewport's world without:");
        for body in scene.bodies.iter().filter(|b| b.name != choice.body) {
            let mut without = choice.left_out.contains(&body.name);
            if ui.checkbox(&mut without, &body.name).changed() {
                if without {
                    choice.left_out.push(body.name.clone());
                } else {
                    choice.left_out.retain(|b| *b != body.name);
                }
            }
        }
    })
    .response
    .on_hover_text("bodies this viewport leaves out: not drawn, no shadow, no light; press Same view to rebuild");
}

fn controls(ui: &mut egui::Ui, state: &mut CompareState, scene: &Scene, auto: bool) {
    let names: Vec<&str> = scene
        .bodies
        .iter()
        .filter(|b| b.star.is_none())
        .map(|b| b.name.as_str())
        .collect();
    ui.horizontal(|ui| {
        ui.label("Viewports");
        for count in 2..=MAX_VIEWPORTS {
            if ui
                .selectable_label(state.choices.len() == count, count.to_string())
                .clicked()
            {
                let last = state.choices.last().cloned();
                state.choices.resize_with(count, || {
                    last.clone().unwrap_or_else(|| ViewportChoice::of("Earth"))
                });
            }
        }
    });
    for (i, choice) in state.choices.iter_mut().enumerate() {
        ui.horizontal(|ui| {
            let before = choice.body.clone();
            egui::ComboBox::from_id_salt(("compare body", i))
                .selected_text(&choice.body)
                .show_ui(ui, |ui| {
                    for name in &names {
                        ui.selectable_value(&mut choice.body, name.to_string(), *name);
                    }
                });
            // A variant is of one body's atmosphere, and a viewport keeps
            // the body it stands on.
            if choice.body != before {
                choice.variant = None;
                choice.left_out.retain(|b| *b != choice.body);
            }
            let editing = state.editing == Some(i);
            if ui
                .selectable_label(editing, "Edit")
                .on_hover_text("edit this viewport's atmosphere as a variant")
                .clicked()
            {
                state.editing = if editing { None } else { Some(i) };
            }
            let before = choice.orders;
            orders::radio_buttons(ui, &mut choice.orders);
            if choice.orders != before
                && let Some(viewport) = state
                    .comparison
                    .as_mut()
                    .and_then(|c| c.viewports.get_mut(i))
                    .filter(|viewport| viewport.choice.body == choice.body)
            {
                viewport.set_orders(choice.orders);
            }
            if choice.variant.is_some() {
                ui.label("variant");
            }
            left_out_menu(ui, choice, scene);
        });
    }
    ui.horizontal(|ui| {
        if ui
            .button("Same view")
            .on_hover_text(
                "Build the viewports from these bodies and variants, under the conditions below, \
                 or at the view they were placed by until the light elevation or latitude changes",
            )
            .clicked()
        {
            state.apply(scene);
        }
        if ui
            .button("Single vs all orders")
            .on_hover_text(
                "The first viewport's body twice, side by side: single scattering, then every order",
            )
            .clicked()
        {
            single_vs_all_orders(state, scene);
        }
        let can_compare = state.comparison.is_some();
        if ui
            .add_enabled(
                can_compare,
                egui::Button::new("Table vs reference (first viewport)"),
            )
            .clicked()
            && let Some(comparison) = &state.comparison
        {
            match MethodComparison::start(comparison) {
                Ok(method) => state.method = Some(method),
                Err(error) => state.error = Some(error.to_string()),
            }
        }
    });
    ui.label("Shared by every viewport; drag in any viewport to turn them all.");
    let mut same = state
        .comparison
        .as_ref()
        .map_or(state.same_view, |c| c.same_view);
    egui::Grid::new("same view").num_columns(2).show(ui, |ui| {
        // A view file may place the viewports beyond a slider's range; the
        // slider shows that value rather than change it.
        let row = |ui: &mut egui::Ui, name: &str, slider: egui::Slider<'_>| {
            let label = ui.label(name);
            ui.add(slider.clamping(egui::SliderClamping::Edits))
                .labelled_by(label.id);
            ui.end_row();
        };
        row(
            ui,
            "light elevation (°)",
            egui::Slider::new(&mut same.sun_elevation_deg, -10.0..=90.0),
        );
        row(
            ui,
            "altitude (m)",
            egui::Slider::new(&mut same.altitude_m, ALTITUDE_RANGE_M).logarithmic(true),
        );
        row(
            ui,
            "heading from the light (°)",
            egui::Slider::new(&mut same.heading_deg, -180.0..=180.0),
        );
        row(
            ui,
            "pitch (°)",
            egui::Slider::new(&mut same.pitch_deg, -90.0..=90.0),
        );
        row(
            ui,
            "latitude (°)",
            egui::Slider::new(&mut same.latitude_deg, -80.0..=80.0),
        );
        row(
            ui,
            "field of view (°)",
            egui::Slider::new(&mut same.fov_deg, 10.0..=120.0),
        );
        ui.add_enabled_ui(!auto, |ui| {
            row(
                ui,
                "exposure",
                egui::Slider::new(&mut same.exposure, 0.1..=50.0).logarithmic(true),
            );
        });
    });
    if auto {
        ui.horizontal(|ui| {
            ui.label("Auto exposure:");
            ui.radio_value(
                &mut state.viewport_exposure,
                ViewportExposure::Own,
                "each viewport its own",
            )
            .on_hover_text("each viewport exposes for its own sky");
            ui.radio_value(
                &mut state.viewport_exposure,
                ViewportExposure::Shared,
                "one for all",
            )
            .on_hover_text(
                "one exposure, metered over every viewport together, so that \
                 their brightness compares honestly",
            );
        });
    } else {
        ui.checkbox(
            &mut same.exposure_per_light,
            "expose for each body's own light",
        )
        .on_hover_text(
            "Divide the exposure by the light each body gets, so that the distance \
             from the light does not tell the viewports apart, only their atmospheres",
        );
    }
    match &mut state.comparison {
        Some(comparison) if same != comparison.same_view => {
            state.error = comparison.set_same_view(same).err().map(|e| e.to_string());
            state.same_view = comparison.same_view;
        }
        Some(_) => {}
        None => state.same_view = same,
    }
}

/// The table method beside the reference for the first viewport, while
/// the view is the one the reference was started for.
fn method(ui: &mut egui::Ui, state: &mut CompareState) {
    let (Some(comparison), Some(method)) = (&state.comparison, &mut state.method) else {
        return;
    };
    if !method.is_for(comparison) {
        // The reference's colours are for the view and orders it started
        // from.
        state.method = None;
        state.method_textures.clear();
        return;
    }
    ui.separator();
    if !method.job.finished()
        && progress::bar(
            ui,
            "Brute-force reference",
            method.job.progress_handle(),
            true,
        )
    {
        // Dropping the comparison stops its reference.
        state.method = None;
        state.method_textures.clear();
        return;
    }
    let size = method::picture_size(comparison);
    // The window draws the pictures, on its device, before the UI runs.
    if std::mem::take(&mut state.method_redrawn) {
        let images = [
            ("table method", method.table_image.as_ref()),
            ("reference", method.reference_image.as_ref()),
            ("error", method.heatmap.as_ref().map(|h| &h.image)),
        ];
        state.method_textures = images
            .into_iter()
            .filter_map(|(name, image)| {
                let texture = ui.ctx().load_texture(
                    format!("method {name}"),
                    colour_image(image?),
                    egui::TextureOptions::LINEAR,
                );
                Some((name, texture))
            })
            .collect();
    }
    // Three across the window's width.
    let width = (ui.available_width() / 3.0 - 8.0).max(40.0);
    let shown = egui::vec2(width, width * size.1 as f32 / size.0 as f32);
    ui.horizontal(|ui| {
        for (name, texture) in &state.method_textures {
            ui.vertical(|ui| {
                ui.image((texture.id(), shown));
                ui.label(*name);
            });
        }
    });
    if let Some(heatmap) = &method.heatmap {
        ui.label(format!(
            "error of the table method: mean {:.2} %, 99th percentile {:.2} % (black 0.1 %, blue 1 %, green 10 %, red 100 %)",
            heatmap.mean_error * 100.0,
            heatmap.p99_error * 100.0
        ));
    }
}

fn colour_image(image: &Image) -> egui::ColorImage {
    egui::ColorImage::from_rgba_unmultiplied(
        [image.width as usize, image.height as usize],
        &image.rgba,
    )
}
