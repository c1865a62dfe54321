//! The light panel: the exposure (auto or manual), which orders of scattering the colours
//! carry, which star lights the scene, how strongly each reaches the
//! focused body, and the custom light's direction, colour and strength.

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};
use orrery_systems::body::{Light, SUN_AT_1_AU_UNITS, WorldPosition};
use orrery_systems::camera::{Camera, CameraRig};
use orrery_systems::light::{CustomLight, LightSelection};
use orrery_systems::system::SolarSystem;
use orrery_systems::tables::ScatterSettings;
use orrery_systems::view::selected_light_direction;

use super::dock::{self, Side};
use super::{focus, name_of};
use crate::exposure::{COMPENSATION_RANGE_EV, ExposureControl, ExposureMode, exposure_value};

/// Side of the custom light's direction pad, points.
const PAD_SIZE: egui::Vec2 = egui::vec2(180.0, 90.0);

pub(super) fn window(ctx: &egui::Context, world: &mut World, open: &mut bool) {
    dock::window(ctx, "Light", Side::Right, open).show(ctx, |ui| {
        let Some(before) = world.get_resource::<LightSelection>().copied() else {
            ui.label("No light selection.");
            return;
        };
        exposure(ui, world);
        orders(ui, world);
        let mut selection = before;
        let stars = world
            .get_resource::<SolarSystem>()
            .map(|s| s.stars.clone())
            .unwrap_or_default();
        let target = focus(world);
        for star in stars {
            ui.horizontal(|ui| {
                ui.radio_value(
                    &mut selection,
                    LightSelection::Star(star),
                    name_of(world, star),
                );
                if let Some(light) = world.get::<Light>(star) {
                    swatch(ui, light.colour);
                    if let Some(irradiance) = target.and_then(|b| irradiance_at(world, star, b)) {
                        ui.label(format!(
                            "{irradiance:.3} at {}",
                            name_of(world, target.unwrap_or(star))
                        ));
                    }
                }
            });
        }
        ui.radio_value(
            &mut selection,
            LightSelection::AllStars,
            "All stars, summed",
        );
        ui.radio_value(&mut selection, LightSelection::Custom, "Custom light");
        ui.small(format!(
            "Irradiance in renderer units: the Sun at 1 AU is {SUN_AT_1_AU_UNITS}."
        ));
        if selection != before {
            world.insert_resource(selection);
        }
        elevation(ui, world);
        if selection == LightSelection::Custom {
            ui.separator();
            custom(ui, world);
        }
    });
}

/// A small square of a linear-RGB colour.
fn swatch(ui: &mut egui::Ui, colour: Vec3) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(14.0, 14.0), egui::Sense::hover());
    let linear = egui::Rgba::from_rgb(colour.x, colour.y, colour.z);
    ui.painter()
        .rect_filled(rect, 2.0, egui::Color32::from(linear));
}

/// The star's irradiance at `body`, the largest of its RGB components
/// (which is the whole, since star colours peak at 1), in renderer units.
fn irradiance_at(world: &World, star: Entity, body: Entity) -> Option<f32> {
    let light = world.get::<Light>(star)?;
    let scale = world.get_resource::<SolarSystem>()?.distance_scale;
    let world_distance =
        (world.get::<WorldPosition>(star)?.0 - world.get::<WorldPosition>(body)?.0).length();
    // Orbits are compressed for travel; light falls off over real distance.
    let irradiance = light.irradiance_at(world_distance / scale).max_element();
    irradiance.is_finite().then_some(irradiance)
}

/// The selected light's height above the horizon where the camera stands,
/// shown only when landed.
fn elevation(ui: &mut egui::Ui, world: &World) {
    let Some(CameraRig::Body(view)) = world.get_resource::<CameraRig>().copied() else {
        return;
    };
    if !view.rotates_with_body {
        return;
    }
    let (Some(camera), Some(centre)) = (
        world.get_resource::<Camera>(),
        world.get::<WorldPosition>(view.body),
    ) else {
        return;
    };
    let up = (camera.position - centre.0).normalize_or(DVec3::Y);
    match selected_light_direction(world, view.body) {
        Ok(to_light) => {
            let degrees = up.dot(to_light).clamp(-1.0, 1.0).asin().to_degrees();
            ui.label(format!("Light elevation at the camera: {degrees:.1} deg"));
        }
        Err(e) => {
            ui.label(format!("Light elevation unknown: {e}"));
        }
    }
}

/// The custom light's direction pad, colour and irradiance.
fn custom(ui: &mut egui::Ui, world: &mut World) {
    let Some(before) = world.get_resource::<CustomLight>().copied() else {
        return;
    };
    let mut light = before;
    ui.label("Direction toward the light (world axes, +y ecliptic north): drag on the pad.");
    let (azimuth, elevation) = angles(light.to_light);
    let (rect, response) = ui.allocate_exact_size(PAD_SIZE, egui::Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
    painter.hline(
        rect.x_range(),
        rect.center().y,
        ui.visuals().widgets.noninteractive.bg_stroke,
    );
    let dot = egui::pos2(
        rect.left() + ((azimuth / std::f64::consts::TAU + 0.5) as f32) * rect.width(),
        rect.center().y - (elevation / std::f64::consts::PI) as f32 * rect.height(),
    );
    painter.circle_filled(
        dot,
        5.0,
        egui::Color32::from(egui::Rgba::from_rgb(
            light.colour.x,
            light.colour.y,
            light.colour.z,
        )),
    );
    if let Some(pointer) = response.interact_pointer_pos() {
        let u = f64::from(((pointer.x - rect.left()) / rect.width()).clamp(0.0, 1.0));
        let v = f64::from(((rect.center().y - pointer.y) / rect.height()).clamp(-0.5, 0.5));
        light.to_light = direction((u - 0.5) * std::f64::consts::TAU, v * std::f64::consts::PI);
    }
    ui.label(format!(
        "azimuth {:.0} deg, elevation {:.0} deg",
        azimuth.to_degrees(),
        elevation.to_degrees()
    ));
    let mut colour = light.colour.to_array();
    ui.horizontal(|ui| {
        ui.color_edit_button_rgb(&mut colour);
        ui.label("colour");
    });
    // Colours are normalised so the largest component is 1, as the stars'
    // are; black would be no light at all, which irradiance 0 already says.
    let peak = colour.iter().copied().fold(0.0f32, f32::max);
    if peak > 0.0 {
        light.colour = Vec3::from(colour) / peak;
    }
    ui.add(
        egui::Slider::new(&mut light.irradiance, 0.0..=1_000.0)
            .logarithmic(true)
            .smallest_positive(0.01)
            .clamping(egui::SliderClamping::Always)
            .text("irradiance (Sun at 1 AU = 20)"),
    );
    if light != before {
        world.insert_resource(light);
    }
}

/// Azimuth (from +z toward +x) and elevation (toward +y) of a direction,
/// radians.
fn angles(to_light: DVec3) -> (f64, f64) {
    let d = to_light.normalize_or(DVec3::Y);
    (d.x.atan2(d.z), d.y.clamp(-1.0, 1.0).asin())
}

/// The unit direction at an azimuth and elevation, radians.
fn direction(azimuth: f64, elevation: f64) -> DVec3 {
    let (sin_el, cos_el) = elevation.sin_cos();
    DVec3::new(cos_el * azimuth.sin(), sin_el, cos_el * azimuth.cos())
}

/// The exposure: automatic, from the frame's own luminance with a
/// compensation in stops, or manual, as a dim companion star or a far moon
/// may want; either way the exposure value in use. Moving the exposure
/// slider takes the exposure to manual, as turning a camera's dial does.
fn exposure(ui: &mut egui::Ui, world: &mut World) {
    let before = *world.get_resource_or_insert_with(ExposureControl::default);
    let mut control = before;
    ui.horizontal(|ui| {
        ui.label("Exposure");
        ui.selectable_value(&mut control.mode, ExposureMode::Auto, "Auto")
            .on_hover_text("expose for the frame's own light, adapting over about a second");
        ui.selectable_value(&mut control.mode, ExposureMode::Manual, "Manual")
            .on_hover_text("keep the exposure where the slider puts it");
    });
    let mut compensation = control.compensation_ev;
    ui.add_enabled(
        control.mode == ExposureMode::Auto,
        egui::Slider::new(&mut compensation, COMPENSATION_RANGE_EV)
            .step_by(0.1)
            .text("compensation (EV)"),
    )
    .on_hover_text("stops brighter (+) or darker (-) than auto exposure's choice");
    if compensation.is_finite() {
        control.compensation_ev = compensation;
    }
    if let Some(mut camera) = world.get_resource_mut::<Camera>() {
        let mut exposure = camera.exposure;
        // Auto exposure may go past the slider's range; only an edit is
        // clamped to it.
        let moved = ui
            .add(
                egui::Slider::new(&mut exposure, 0.05..=200.0)
                    .logarithmic(true)
                    .clamping(egui::SliderClamping::Edits)
                    .text("exposure"),
            )
            .changed();
        if moved && exposure != camera.exposure && exposure.is_finite() {
            camera.exposure = exposure;
            control.mode = ExposureMode::Manual;
        }
        ui.label(format!(
            "EV {:.1} at ISO 100 (k = {:.3})",
            exposure_value(camera.exposure),
            camera.exposure
        ))
        .on_hover_text(
            "the exposure value a camera's light meter would read for what this \
             exposure shows as middle grey, taking the Sun at 1 AU as 128 000 lux",
        );
    }
    if control != before {
        world.insert_resource(control);
    }
    ui.separator();
}

/// Whether the colours carry light scattered once or every order of it.
fn orders(ui: &mut egui::Ui, world: &mut World) {
    let Some(before) = world.get_resource::<ScatterSettings>().map(|s| s.orders) else {
        return;
    };
    let mut orders = before;
    ui.label("Orders of scattering");
    super::orders::radio_buttons(ui, &mut orders);
    if orders != before {
        world.resource_mut::<ScatterSettings>().orders = orders;
    }
    ui.separator();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_and_direction_round_trip() {
        for (az, el) in [(0.0, 0.0), (1.0, 0.5), (-2.5, -1.2), (3.0, 1.5)] {
            let (a, e) = angles(direction(az, el));
            assert!(
                (a - az).abs() < 1e-12 && (e - el).abs() < 1e-12,
                "{az} {el}"
            );
        }
    }
}
