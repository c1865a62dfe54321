//! The time panel: pause, rate, single steps, the simulated date and, when
//! landed, the time of day.

use bevy_ecs::prelude::*;
use orrery_systems::camera::CameraRig;
use orrery_systems::clock::Clock;
use orrery_systems::view::{set_solar_hour, solar_hour};

/// Single steps offered, as (label, simulated seconds).
const STEPS: &[(&str, f64)] = &[("+1 min", 60.0), ("+1 h", 3_600.0), ("+1 day", 86_400.0)];

pub(super) fn window(ctx: &egui::Context, world: &mut World, open: &mut bool) {
    egui::Window::new("Time")
        .open(open)
        .default_pos(egui::pos2(8.0, 420.0))
        .show(ctx, |ui| {
            let Some(mut clock) = world.get_resource::<Clock>().copied() else {
                ui.label("No clock.");
                return;
            };
            ui.label(format!("Simulated: {}", date(clock.time_s)));
            ui.horizontal(|ui| {
                ui.checkbox(&mut clock.paused, "Paused");
                for &(label, seconds) in STEPS {
                    if ui.button(label).clicked() {
                        clock.pending_step_s += seconds;
                    }
                }
            });
            ui.add(
                egui::Slider::new(&mut clock.rate, 1.0..=1e6)
                    .logarithmic(true)
                    .clamping(egui::SliderClamping::Always)
                    .suffix(" x")
                    .text("rate (simulated s per real s)"),
            );
            let before = *world.resource::<Clock>();
            if clock != before {
                *world.resource_mut::<Clock>() = clock;
            }
            time_of_day(ui, world);
        });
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

/// Simulated seconds since the scene's epoch as days and a clock time.
fn date(time_s: f64) -> String {
    if !time_s.is_finite() {
        return "unknown".into();
    }
    let when = if time_s < 0.0 { "before" } else { "after" };
    let total = time_s.abs().floor() as u64;
    let (days, rest) = (total / 86_400, total % 86_400);
    format!(
        "day {days}, {:02}:{:02}:{:02} {when} the epoch",
        rest / 3_600,
        rest / 60 % 60,
        rest % 60
    )
}

#[cfg(test)]
mod tests {
    use super::date;

    #[test]
    fn dates_count_days_and_hours() {
        assert_eq!(date(0.0), "day 0, 00:00:00 after the epoch");
        assert_eq!(
            date(86_400.0 * 3.0 + 3_723.9),
            "day 3, 01:02:03 after the epoch"
        );
        assert_eq!(date(-60.0), "day 0, 00:01:00 before the epoch");
        assert_eq!(date(f64::NAN), "unknown");
    }
}
