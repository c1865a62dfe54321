//! The time panel: pause, rate and its direction, single steps, the
//! simulated date, the next eclipse and, when landed, the time of day; and
//! the keys that drive the clock.

use std::task::Poll;
use std::time::Duration;

use bevy_ecs::prelude::*;
use glam::DQuat;
use orrery_systems::body::Spin;
use orrery_systems::camera::{BodyView, CameraRig, MIN_ALTITUDE_M, fly_to};
use orrery_systems::clock::{CalendarTime, Clock, DAY_S, MAX_RATE};
use orrery_systems::eclipse::{
    EclipseEvent, EclipseKind, Ephemeris, SEARCH_SPAN_S, find_eclipses_with_progress,
};
use orrery_systems::progress::Job;
use orrery_systems::view::{MORNING_HOUR, set_solar_hour, solar_hour};

use super::bodies::orbit_view;
use super::dock::{self, Side};
use super::{UiState, focus, name_of, progress};

/// Single steps offered, as (label, simulated seconds).
const STEPS: &[(&str, f64)] = &[("+1 min", 60.0), ("+1 h", 3_600.0), ("+1 day", 86_400.0)];

pub(super) fn window(ctx: &egui::Context, world: &mut World, state: &mut UiState) {
    let mut open = state.time_open;
    dock::window(ctx, "Time", Side::Left, &mut open).show(ctx, |ui| {
        let Some(mut clock) = world.get_resource::<Clock>().copied() else {
            ui.label("No clock.");
            return;
        };
        ui.label(date(clock.time_s))
            .on_hover_text("Terrestrial Time; UTC is about a minute behind it");
        ui.horizontal(|ui| {
            ui.checkbox(&mut clock.paused, "Paused");
            for &(label, seconds) in STEPS {
                if ui.button(label).clicked() {
                    clock.pending_step_s += seconds;
                }
            }
        });
        ui.horizontal(|ui| {
            let mut magnitude = clock.rate.abs();
            ui.add(
                egui::Slider::new(&mut magnitude, 1.0..=MAX_RATE)
                    .logarithmic(true)
                    .clamping(egui::SliderClamping::Always)
                    .suffix(" x")
                    .text("rate (simulated s per real s)"),
            );
            let mut reverse = clock.rate < 0.0;
            ui.checkbox(&mut reverse, "Reverse")
                .on_hover_text("run time backwards");
            clock.rate = if reverse { -magnitude } else { magnitude };
        });
        let before = *world.resource::<Clock>();
        if clock != before {
            *world.resource_mut::<Clock>() = clock;
        }
        next_eclipse(ui, world, &mut state.eclipse_status);
        time_of_day(ui, world);
    });
    state.time_open = open;
}

/// The Time panel's eclipse search: what the last one found, and the one
/// under way.
#[derive(Default)]
pub struct EclipseSearch {
    status: Option<String>,
    running: Option<(Entity, Job<Option<Vec<EclipseEvent>>>)>,
}

/// Seconds in a Julian year.
const YEAR_S: f64 = 365.25 * 86_400.0;

/// How long a click on "Next eclipse" waits for the search within the
/// frame before it goes on in the background with a progress bar: the
/// shipped scenes' searches take tens of milliseconds alone, and several
/// times that on a loaded machine.
const IN_FRAME_SEARCH: Duration = Duration::from_secs(1);

/// The "Next eclipse" button for the focused body, the search's progress
/// while it runs, and what the last search found.
fn next_eclipse(ui: &mut egui::Ui, world: &mut World, search: &mut EclipseSearch) {
    let focused = focus(world);
    let clicked = ui
        .add_enabled(
            focused.is_some() && search.running.is_none(),
            egui::Button::new("Next eclipse"),
        )
        .on_hover_text(
            "jump to the next time another body hides part of a star from the focused body's \
             ground, paused at greatest eclipse",
        )
        .clicked();
    if clicked && let Some(body) = focused {
        let from_s = world.resource::<Clock>().time_s;
        let ephemeris = Ephemeris::from_world(world);
        let mut job = Job::spawn(move |progress| {
            find_eclipses_with_progress(&ephemeris, body, from_s, SEARCH_SPAN_S, 1, progress)
        });
        // A search that ends at once applies at once, with no bar to flash.
        match job.wait_for(IN_FRAME_SEARCH) {
            Poll::Ready(found) => search.status = Some(apply_search(world, body, found)),
            Poll::Pending => search.running = Some((body, job)),
        }
    }
    if let Some((body, job)) = &mut search.running {
        let body = *body;
        match job.poll() {
            Poll::Ready(found) => {
                search.running = None;
                search.status = Some(apply_search(world, body, found));
            }
            Poll::Pending => {
                let what = format!("Searching {:.0} years ahead", SEARCH_SPAN_S / YEAR_S);
                if progress::bar(ui, &what, job.progress(), true) {
                    // Dropping the search stops it.
                    search.running = None;
                    search.status = Some("Eclipse search cancelled.".to_owned());
                }
            }
        }
    }
    if let Some(text) = &search.status {
        ui.label(text.as_str());
    }
}

/// What an ended search `found` for `body` does: the jump to its eclipse,
/// or word that it stopped short (its thread failed, or it was cancelled).
fn apply_search(
    world: &mut World,
    body: Entity,
    found: Option<Option<Vec<EclipseEvent>>>,
) -> String {
    match found.flatten() {
        Some(found) => jump_to_next_eclipse(world, body, found.first().copied()),
        None => "The eclipse search stopped short.".to_owned(),
    }
}

/// Pauses the clock at the greatest of `event`, the eclipse a search found
/// seen from `body`, and flies the camera there: onto the ground in the
/// umbra or antumbra where one reaches it, else into orbit over the
/// sunward side. Says what it found; `None` is none found.
fn jump_to_next_eclipse(world: &mut World, body: Entity, event: Option<EclipseEvent>) -> String {
    let Some(event) = event else {
        return format!(
            "No eclipse seen from {} within {:.0} years.",
            name_of(world, body),
            SEARCH_SPAN_S / YEAR_S
        );
    };
    {
        let mut clock = world.resource_mut::<Clock>();
        clock.time_s = event.greatest_s;
        clock.paused = true;
    }
    let landed = matches!(event.kind, EclipseKind::Total | EclipseKind::Annular);
    let view = if landed {
        BodyView {
            body,
            altitude_m: MIN_ALTITUDE_M,
            latitude_rad: event.ground.latitude_rad,
            longitude_rad: event.ground.longitude_rad,
            heading_rad: event.ground.star_heading_rad,
            pitch_rad: event.ground.star_elevation_rad,
            rotates_with_body: true,
        }
    } else {
        sunward_orbit(world, body, &event)
    };
    fly_to(world, view);
    format!(
        "{} eclipse of {} by {}, magnitude {:.3}: paused at greatest eclipse, {}.",
        capitalised(event.kind.name()),
        name_of(world, event.star),
        name_of(world, event.occluder),
        event.magnitude,
        if landed {
            "on the ground in the shadow"
        } else {
            "over the sunward side"
        }
    )
}

/// The orbit view of `body` looking down on the point under the eclipsed
/// star.
fn sunward_orbit(world: &World, body: Entity, event: &EclipseEvent) -> BodyView {
    // An orbit view's frame is the body's tilt without its spin.
    let tilt = world.get::<Spin>(body).map_or(0.0, |s| s.axial_tilt_rad);
    let up = DQuat::from_rotation_x(tilt).inverse() * event.star_direction;
    BodyView {
        latitude_rad: up.y.clamp(-1.0, 1.0).asin(),
        longitude_rad: up.x.atan2(up.z),
        ..orbit_view(world, body)
    }
}

fn capitalised(word: &str) -> String {
    let mut chars = word.chars();
    chars.next().map_or_else(String::new, |first| {
        first.to_uppercase().chain(chars).collect()
    })
}

/// The hour slider, shown only when standing on a body, since only then
/// does local solar time mean anything.
fn time_of_day(ui: &mut egui::Ui, world: &mut World) {
    let Some(CameraRig::Body(view)) = world.get_resource::<CameraRig>().copied() else {
        return;
    };
    if !view.rotates_with_body {
        ui.label("Land to set the time of day.");
        return;
    }
    match solar_hour(world, &view) {
        Ok(now) => {
            let mut hour = now;
            let changed = ui
                .add(
                    egui::Slider::new(&mut hour, 0.0..=24.0)
                        .clamping(egui::SliderClamping::Always)
                        .suffix(" h")
                        .text("local solar time (turns the body)"),
                )
                .changed();
            if changed
                && hour != now
                && let Err(e) = set_solar_hour(world, &view, hour)
            {
                ui.colored_label(ui.visuals().error_fg_color, e.to_string());
            }
        }
        Err(e) => {
            ui.label(format!("Time of day unknown: {e}"));
        }
    }
}

/// The time keys, acting on the clock whether or not the panel is open,
/// unless a widget has the keyboard: `,` and `.` step the rate down and up
/// its 1-2-5 ladder, `/` reverses it, Space pauses and resumes, and T, when
/// landed, turns the body to morning.
pub(super) fn handle_keys(ctx: &egui::Context, world: &mut World) {
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    let presses = |wanted: egui::Key| {
        ctx.input(|i| {
            i.events
                .iter()
                .filter(|event| {
                    matches!(event, egui::Event::Key { key, pressed: true, repeat: false, modifiers, .. }
                        if *key == wanted && !(modifiers.ctrl || modifiers.alt || modifiers.command))
                })
                .count()
        })
    };
    if let Some(mut clock) = world.get_resource_mut::<Clock>() {
        for _ in 0..presses(egui::Key::Comma) {
            clock.rate = clock.slower();
        }
        for _ in 0..presses(egui::Key::Period) {
            clock.rate = clock.faster();
        }
        if presses(egui::Key::Slash) % 2 == 1 {
            clock.rate = -clock.rate;
        }
        if presses(egui::Key::Space) % 2 == 1 {
            clock.paused = !clock.paused;
        }
    }
    if presses(egui::Key::T) > 0
        && let Some(CameraRig::Body(view)) = world.get_resource::<CameraRig>().copied()
        && view.rotates_with_body
    {
        // A body that does not spin has no time of day to set; the Time
        // panel's slider says so.
        let _ = set_solar_hour(world, &view, MORNING_HOUR);
    }
}

/// A simulated time as its calendar date and as days from J2000.0.
fn date(time_s: f64) -> String {
    match CalendarTime::from_j2000_s(time_s) {
        Some(calendar) => format!("{calendar}, J2000 {:+.3} d", time_s / DAY_S),
        None => "unknown".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::date;

    #[test]
    fn dates_read_as_calendar_and_days_from_j2000() {
        assert_eq!(date(0.0), "2000-01-01 12:00:00 TT, J2000 +0.000 d");
        assert_eq!(
            date(86_400.0 * 3.0 + 3_723.9),
            "2000-01-04 13:02:03 TT, J2000 +3.043 d"
        );
        assert_eq!(date(-60.0), "2000-01-01 11:59:00 TT, J2000 -0.001 d");
        assert_eq!(date(f64::NAN), "unknown");
    }
}
