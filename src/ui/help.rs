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
    ("R / F or Ctrl", "free flight: up / down"),
    ("Space", "pause or resume the clock"),
    (
        ", / .",
        "slower / faster: the clock's rate down or up 1x, 2x, 5x, 10x, ... to 10^7x",
    ),
    ("/", "reverse the clock"),
    (
        "T",
        "when landed, turn the body to 10 h local time, mid-morning",
    ),
    ("F1", "show or hide this help"),
    (
        "F12 or Screenshot",
        "save the view, without the panels, as a PNG and beside it the view file that `orrery render --view` redraws it from; the status line names the folder",
    ),
    ("Esc", "quit"),
    (
        "Bodies panel",
        "click a body to fly to it; Land (at 10 h local time facing the star, or at this latitude and longitude), Take off, Follow, Free flight",
    ),
    (
        "Time panel",
        "date (TT) and days from J2000; pause, rate 1x to 10^7x, reverse, step, time of day when landed; Next eclipse for the focused body",
    ),
    (
        "Light panel",
        "exposure: Auto or Manual, compensation in EV, the EV in use; single scattering or every order; light by one star, all stars, or a custom light dragged to any direction",
    ),
    (
        "Atmosphere panel",
        "edit the focused body's atmosphere, reset it, view its table, save it",
    ),
    (
        "Stats panel",
        "frames per second, CPU time per system, table rebuilds, adapter",
    ),
    (
        "Bookmarks panel",
        "save the current view under a name; click a name to fly back to it, at its time and in its light; Delete forgets it",
    ),
    (
        "Labels",
        "show or hide body names over the view; a name with no room is a dot, named under the pointer",
    ),
    (
        "Tidy panels",
        "dock every panel down the sides again; a panel dragged away stays where it is put, also in the next run",
    ),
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
    // Narrow enough to fit between the panels docked down both sides.
    let width = (ctx.content_rect().width() - 2.0 * 340.0).max(280.0);
    egui::Window::new("Help")
        .open(open)
        .collapsible(false)
        .max_width(width)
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
    fn the_readme_lists_every_control_and_no_other() {
        let readme = include_str!("../../README.md");
        let table = readme
            .split("| control | what it does |\n| --- | --- |\n")
            .nth(1)
            .expect("README.md has the controls table");
        let rows: Vec<&str> = table.lines().take_while(|l| l.starts_with('|')).collect();
        let wanted: Vec<String> = CONTROLS
            .iter()
            .map(|(key, action)| format!("| {key} | {action} |"))
            .collect();
        assert_eq!(
            rows, wanted,
            "README.md's controls table and CONTROLS differ"
        );
    }
}
