//! The stats panel: frame rate, CPU time per system, vertex colours, table
//! rebuilds and the adapter.

use bevy_ecs::prelude::*;
use orrery_systems::timings::Timings;

use super::AppInfo;
use super::dock::{self, Side};

pub(super) fn window(ctx: &egui::Context, world: &World, open: &mut bool) {
    dock::window(ctx, "Stats", Side::Right, open).show(ctx, |ui| {
        let info = world.get_resource::<AppInfo>();
        let fps = info.map(|i| i.fps).filter(|f| f.is_finite() && *f > 0.0);
        ui.label(match fps {
            Some(fps) => format!("{fps:.1} frames per second ({:.2} ms)", 1e3 / fps),
            None => "frames per second: unknown".into(),
        });
        let adapter = info.map(|i| i.adapter.as_str()).filter(|a| !a.is_empty());
        ui.label(format!("Adapter: {}", adapter.unwrap_or("unknown")));
        let Some(timings) = world.get_resource::<Timings>() else {
            return;
        };
        ui.separator();
        egui::Grid::new("system times")
            .striped(true)
            .show(ui, |ui| {
                ui.strong("system");
                ui.strong("CPU ms");
                ui.end_row();
                for (name, time) in &timings.systems {
                    ui.label(*name);
                    ui.label(format!("{:.3}", time.as_secs_f64() * 1e3));
                    ui.end_row();
                }
            });
        ui.separator();
        let per_frame = timings.vertex_colours;
        let per_second = fps.map_or_else(
            || "unknown".to_string(),
            |fps| format!("{:.3e}", per_frame as f64 * fps),
        );
        ui.label(format!(
            "Vertex colours: {per_frame} per frame, {per_second} per second"
        ));
        ui.label(format!(
            "Tables: latest rebuild {:.1} ms, {} built in all",
            timings.last_table_rebuild.as_secs_f64() * 1e3,
            timings.tables_built_total
        ));
    });
}
