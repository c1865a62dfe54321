//! The help overlay, and the one list of controls that it and the README
//! show.

use super::UiState;

/// Every control, as (key or place, what it does). The README copies this
/// list.
pub const CONTROLS: &[(&str, &str)] = &[
    (
        "Mouse drag",
        "orbit the focus body; on the ground or in free flight, look round",
    ),
    (
        "Mouse wheel",
        "zoom in proportion to the altitude, down to 2 m above the ground",
    ),
    ("1-9, 0", "fly to the 1st to 10th body in scene order"),
    (
        "W A S D",
        "free flight: forward, left, back, right, at a speed scaled to the altitude",
    ),
    ("C", "leave the focus body for free flight"),
    ("R or Space / F or Ctrl", "free flight: up / down"),
    ("F1", "show or hide this help"),
    ("Esc", "quit"),
    (
        "Bodies panel",
        "click a body to fly to it; Land, Take off, Follow, Free flight",
    ),
    (
        "Time panel",
        "pause, rate 1x to 10^6x, step, time of day when landed; Next eclipse for the focused body",
    ),
    (
        "Light panel",
        "exposure; single scattering or every order; light by one star, all stars, or a custom light dragged to any direction",
    ),
    (
        "Atmosphere panel",
        "edit the focused body's atmosphere, reset it, view its table, save it",
    ),
    (
        "Stats panel",
        "frames per second, CPU time per system, table rebuilds, adapter",
    ),
    ("Labels", "show or hide body names over the view"),
    (
        "Cancel",
        "beside a progress bar: stop an eclipse search or the method comparison's reference",
    ),
    (
        "Compare window",
        "split the view into two to four atmospheres under the same view; drag in any to turn them all, wheel to move them all up or down; Edit varies one; single or all orders per viewport, or Single vs all orders of one body side by side",
    ),
];

/// F1 toggles the overlay.
pub(super) fn handle_keys(ctx: &egui::Context, state: &mut UiState) {
    if ctx.input(|i| i.key_pressed(egui::Key::F1)) {
        state.help_open = !state.help_open;
    }
}

pub(super) fn window(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Help")
        .open(open)
        .collapsible(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
        .show(ctx, |ui| {
            egui::Grid::new("controls").striped(true).show(ui, |ui| {
                for (key, action) in CONTROLS {
                    ui.strong(*key);
                    ui.label(*action);
                    ui.end_row();
                }
            });
        });
}

#[cfg(test)]
mod tests {
    use super::CONTROLS;

    #[test]
    fn the_readme_lists_every_control() {
        let readme = include_str!("../../README.md");
        for (key, action) in CONTROLS {
            let row = format!("| {key} | {action} |");
            assert!(readme.contains(&row), "README.md lacks the row `{row}`");
        }
    }
}
