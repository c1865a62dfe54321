//! The progress bar of long work on another thread: what it is, how much
//! is done and about how long is left, with a Cancel button where
//! stopping makes sense.

use std::time::Duration;

use orrery_systems::progress::Progress;

/// How often the bar redraws while its work runs, so that the time left
/// counts down even when nothing else moves.
const REDRAW: Duration = Duration::from_millis(200);

/// Shows `what` and its `progress`, with a Cancel button if `cancellable`;
/// says whether Cancel was clicked (the caller stops the work).
pub fn bar(ui: &mut egui::Ui, what: &str, progress: &Progress, cancellable: bool) -> bool {
    let fraction = progress.fraction();
    let text = format!(
        "{what}: {:.0} %, {}",
        fraction * 100.0,
        time_left_text(progress.time_left())
    );
    ui.ctx().request_repaint_after(REDRAW);
    ui.horizontal(|ui| {
        let cancel = cancellable
            && ui
                .button("Cancel")
                .on_hover_text("stop this and throw away what it has done")
                .clicked();
        ui.add(egui::ProgressBar::new(fraction as f32).text(text));
        cancel
    })
    .inner
}

/// About how long is left, in words: seconds under two minutes, minutes
/// under two hours, hours beyond.
pub fn time_left_text(left: Option<Duration>) -> String {
    let Some(left) = left else {
        return "estimating the time left".to_owned();
    };
    let s = left.as_secs_f64();
    if s < 1.0 {
        "under a second left".to_owned()
    } else if s < 120.0 {
        format!("about {:.0} s left", s)
    } else if s < 7_200.0 {
        format!("about {:.0} min left", s / 60.0)
    } else {
        format!("about {:.0} h left", s / 3_600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text of every shape and whether Cancel was clicked, over two
    /// frames of a bar on a headless context: the second with a click at
    /// `click` if given.
    fn draw(progress: &Progress, click: Option<egui::Pos2>) -> (Vec<String>, bool, egui::Rect) {
        let ctx = egui::Context::default();
        let mut cancelled = false;
        let mut button = egui::Rect::NOTHING;
        let mut frame = |events: Vec<egui::Event>| {
            let input = egui::RawInput {
                events,
                ..Default::default()
            };
            let mut output = ctx.run_ui(input, |ui| {
                cancelled |= bar(ui, "Rebuilding the tables", progress, true);
                button = ui.min_rect();
            });
            output.textures_delta.clear();
            output
        };
        frame(Vec::new());
        let events = click.map_or_else(Vec::new, |at| {
            let press = |pressed| egui::Event::PointerButton {
                pos: at,
                button: egui::PointerButton::Primary,
                pressed,
                modifiers: egui::Modifiers::NONE,
            };
            vec![egui::Event::PointerMoved(at), press(true), press(false)]
        });
        let output = frame(events);
        let texts = output
            .shapes
            .iter()
            .filter_map(|clipped| match &clipped.shape {
                egui::Shape::Text(text) => Some(text.galley.text().to_owned()),
                _ => None,
            })
            .collect();
        (texts, cancelled, button)
    }

    #[test]
    fn the_bar_says_how_much_is_done_and_cancel_is_clicked() {
        let progress = Progress::new();
        progress.advance_to(0.25);
        let (texts, cancelled, area) = draw(&progress, None);
        assert!(!cancelled);
        assert!(texts.iter().any(|t| t == "Cancel"), "{texts:?}");
        let bar = texts
            .iter()
            .find(|t| t.starts_with("Rebuilding the tables: 25 %"))
            .unwrap_or_else(|| panic!("no bar in {texts:?}"));
        // Just started: too soon to tell the rate.
        assert!(bar.ends_with("estimating the time left"), "{bar}");
        // Cancel is the first widget of the row, at its left.
        let at = area.left_top() + egui::vec2(10.0, 8.0);
        assert!(draw(&progress, Some(at)).1, "Cancel not clicked at {at:?}");
    }

    #[test]
    fn the_time_left_reads_in_sensible_units() {
        let s = Duration::from_secs_f64;
        assert_eq!(time_left_text(None), "estimating the time left");
        assert_eq!(time_left_text(Some(s(0.4))), "under a second left");
        assert_eq!(time_left_text(Some(s(3.2))), "about 3 s left");
        assert_eq!(time_left_text(Some(s(90.0))), "about 90 s left");
        assert_eq!(time_left_text(Some(s(600.0))), "about 10 min left");
        assert_eq!(time_left_text(Some(s(5.0 * 3_600.0))), "about 5 h left");
    }
}
