//! The bodies panel: a tree of stars, planets and moons, and the buttons
//! that move the camera among them.

use bevy_ecs::prelude::*;
use glam::DQuat;
use orrery_systems::body::{Radius, Spin, WorldPosition};
use orrery_systems::camera::{BodyView, Camera, CameraRig, MIN_ALTITUDE_M, fly_to, local_axes};
use orrery_systems::orbit::Orbit;
use orrery_systems::system::SolarSystem;
use orrery_systems::view::{light_elevation, plan_morning_landing, solar_hour};

use super::dock::{self, Side};
use super::{UiState, focus, name_of};

/// How far from a body its orbit view sits, in radii above the surface:
/// far enough to frame the whole disc in a 50 degree view.
const ORBIT_ALTITUDE_RADII: f64 = 2.0;

pub(super) fn window(ctx: &egui::Context, world: &mut World, state: &mut UiState) {
    let mut open = state.bodies_open;
    dock::window(ctx, "Bodies", Side::Left, &mut open).show(ctx, |ui| {
        let Some(system) = world.get_resource::<SolarSystem>().cloned() else {
            ui.label("No scene is loaded.");
            return;
        };
        let focused = focus(world);
        let mut clicked = None;
        let roots = system
            .bodies
            .iter()
            .copied()
            .filter(|&b| world.get::<Orbit>(b).is_none());
        for root in roots {
            tree(ui, world, &system, root, focused, &mut clicked);
        }
        if let Some(body) = clicked {
            let view = orbit_view(world, body);
            fly_to(world, view);
        }
        ui.separator();
        controls(ui, world, state, focused);
    });
    state.bodies_open = open;
}

/// One body and, indented beneath it, the bodies that orbit it, in scene
/// order.
fn tree(
    ui: &mut egui::Ui,
    world: &World,
    system: &SolarSystem,
    body: Entity,
    focused: Option<Entity>,
    clicked: &mut Option<Entity>,
) {
    if ui
        .selectable_label(focused == Some(body), name_of(world, body))
        .clicked()
    {
        *clicked = Some(body);
    }
    let children: Vec<Entity> = system
        .bodies
        .iter()
        .copied()
        .filter(|&c| world.get::<Orbit>(c).is_some_and(|o| o.parent == body))
        .collect();
    if !children.is_empty() {
        ui.indent(body, |ui| {
            for child in children {
                tree(ui, world, system, child, focused, clicked);
            }
        });
    }
}

/// The view from orbit over `body`'s point at latitude and longitude 0.
pub(super) fn orbit_view(world: &World, body: Entity) -> BodyView {
    let radius = world.get::<Radius>(body).map_or(1.0, |r| r.0);
    BodyView::orbit(body, ORBIT_ALTITUDE_RADII * radius)
}

/// Land, Take off, Follow and Free flight for the focused body.
fn controls(ui: &mut egui::Ui, world: &mut World, state: &mut UiState, focused: Option<Entity>) {
    let Some(body) = focused else {
        ui.label("Click a body to fly to it.");
        return;
    };
    let rig = world.get_resource::<CameraRig>().copied();
    let landed = matches!(rig, Some(CameraRig::Body(v)) if v.rotates_with_body);
    ui.horizontal(|ui| {
        ui.add(
            egui::DragValue::new(&mut state.land_latitude_deg)
                .range(-90.0..=90.0)
                .suffix(" deg N"),
        );
        ui.add_enabled(
            state.land_exact,
            egui::DragValue::new(&mut state.land_longitude_deg)
                .range(-180.0..=180.0)
                .suffix(" deg E"),
        );
        let hover = if state.land_exact {
            "2 m above the ground at this latitude and longitude, facing north"
        } else {
            "2 m above the ground at this latitude, where it will be mid-morning on arrival, \
             facing the star"
        };
        if ui.button("Land").on_hover_text(hover).clicked() {
            state.landing_note = land(world, state, body);
        }
    });
    ui.checkbox(&mut state.land_exact, "at this latitude and longitude")
        .on_hover_text("land exactly there, by day or by night");
    if let Some(note) = &state.landing_note {
        ui.label(note.as_str());
    }
    ui.horizontal(|ui| {
        if ui
            .add_enabled(landed, egui::Button::new("Take off"))
            .clicked()
        {
            let view = orbit_view(world, body);
            fly_to(world, view);
        }
        let mut follow = !matches!(rig, Some(CameraRig::Absolute { .. }));
        if ui
            .checkbox(&mut follow, "Follow")
            .on_hover_text("keep the camera with the body as it orbits")
            .changed()
        {
            if follow {
                if let Some(view) = view_from_camera(world, body) {
                    world.insert_resource(CameraRig::Body(view));
                }
            } else {
                release(world);
            }
        }
        if ui
            .button("Free flight")
            .on_hover_text("WASD to fly, R/F up and down, drag to look")
            .clicked()
        {
            release(world);
        }
    });
}

/// Flies the camera down onto `body`: at the panel's latitude and
/// longitude when it asks for them exactly, else at its latitude in the
/// morning, writing the chosen longitude back. Says what it had to change.
fn land(world: &mut World, state: &mut UiState, body: Entity) -> Option<String> {
    let exact = BodyView {
        body,
        altitude_m: MIN_ALTITUDE_M,
        latitude_rad: state.land_latitude_deg.to_radians(),
        longitude_rad: state.land_longitude_deg.to_radians(),
        heading_rad: 0.0,
        pitch_rad: 0.0,
        rotates_with_body: true,
    };
    if state.land_exact {
        fly_to(world, exact);
        return None;
    }
    match plan_morning_landing(world, body, exact.latitude_rad) {
        Ok(landing) => {
            fly_to(world, landing.view);
            state.land_longitude_deg = landing.view.longitude_rad.to_degrees();
            landing.moved_from_latitude_rad.map(|asked| {
                format!(
                    "The star never rises 5 deg at {:.1} deg N now: landing at {:.1} deg N, \
                     the nearest latitude where it does.",
                    asked.to_degrees(),
                    landing.view.latitude_rad.to_degrees()
                )
            })
        }
        Err(e) => {
            fly_to(world, exact);
            Some(format!("Landed at this longitude: no morning found ({e})."))
        }
    }
}

/// The status line's word on a landing in the dark: when standing on a body
/// with its light below the horizon, the local time and what brings the
/// morning.
pub(super) fn night_status(world: &World) -> Option<String> {
    let Some(CameraRig::Body(view)) = world.get_resource::<CameraRig>() else {
        return None;
    };
    if !view.rotates_with_body || light_elevation(world, view).ok()? >= 0.0 {
        return None;
    }
    // Rounded here, so that 23.96 h reads 0.0 rather than 24.0.
    let hour = (solar_hour(world, view).ok()? * 10.0)
        .round()
        .rem_euclid(240.0)
        / 10.0;
    Some(format!(
        "night: {hour:.1} h local time; drag the time of day or press T for morning"
    ))
}

/// Detaches the camera where it is, for free flight.
fn release(world: &mut World) {
    let Some(camera) = world.get_resource::<Camera>().copied() else {
        return;
    };
    world.insert_resource(CameraRig::Absolute {
        position_m: camera.position,
        orientation: camera.orientation,
    });
}

/// The body view, fixed against the stars, that puts the camera where it is
/// now and looking the same way, so that following starts without a jump.
fn view_from_camera(world: &World, body: Entity) -> Option<BodyView> {
    let camera = world.get_resource::<Camera>()?;
    let centre = world.get::<WorldPosition>(body)?.0;
    let radius = world.get::<Radius>(body)?.0;
    // An orbit view's frame is the body's tilt without its spin.
    let tilt = world.get::<Spin>(body).map_or(0.0, |s| s.axial_tilt_rad);
    let to_body = DQuat::from_rotation_x(tilt).inverse();
    let offset = to_body * (camera.position - centre);
    let distance = offset.length();
    if distance <= 0.0 {
        return None;
    }
    let up = offset / distance;
    let latitude_rad = up.y.clamp(-1.0, 1.0).asin();
    let longitude_rad = up.x.atan2(up.z);
    let (up, east) = local_axes(latitude_rad, longitude_rad);
    let north = up.cross(east);
    let forward = to_body * camera.forward();
    Some(BodyView {
        body,
        altitude_m: (distance - radius).max(MIN_ALTITUDE_M),
        latitude_rad,
        longitude_rad,
        heading_rad: forward.dot(east).atan2(forward.dot(north)),
        pitch_rad: forward.dot(up).clamp(-1.0, 1.0).asin(),
        rotates_with_body: false,
    })
}
