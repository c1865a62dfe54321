//! The sliders for every parameter of an atmosphere, each within the range
//! the table of [`PARAMETERS`] offers: the Atmosphere panel and the compare
//! window's variant editor both show them.

use std::ops::RangeInclusive;

use orrery_systems::atmosphere::{Atmosphere, Offered, PARAMETERS, Parameter, Unit};

/// A slider for every parameter of `current` within the range the table
/// offers, grouped under the table's headings; returns the edited copy.
pub fn atmosphere_sliders(ui: &mut egui::Ui, current: Atmosphere) -> Atmosphere {
    let mut edited = current;
    for group in PARAMETERS.chunk_by(|a, b| a.group == b.group) {
        if let Some(heading) = group[0].group.heading() {
            ui.separator();
            ui.strong(heading);
        }
        for parameter in group {
            sliders(ui, parameter, &current, &mut edited);
        }
    }
    edited
}

/// One slider per channel of `parameter`, each over the range the table
/// offers for `current`; a change is written into `edited`.
fn sliders(
    ui: &mut egui::Ui,
    parameter: &Parameter,
    current: &Atmosphere,
    edited: &mut Atmosphere,
) {
    // The log sliders' smallest non-zero value; `None` for a linear one.
    let (range, smallest_positive) = match parameter.offered {
        Offered::Body => {
            ui.label(format!(
                "{} {:.1} km (the body's radius, fixed)",
                parameter.label,
                (parameter.get)(current, 0) / 1e3
            ));
            return;
        }
        Offered::Log {
            range,
            smallest_positive,
        } => (range, Some(smallest_positive)),
        Offered::Linear(range) => (range, None),
    };
    let unit = match parameter.unit {
        Unit::Dimensionless => String::new(),
        unit => format!(" ({})", unit.symbol()),
    };
    for (c, channel) in parameter.channels.names().iter().enumerate() {
        let text = match *channel {
            "" => format!("{}{unit}", parameter.label),
            channel => format!("{} {channel}{unit}", parameter.label),
        };
        let mut value = f64::from(parameter.given(current, c));
        let slider = match smallest_positive {
            Some(smallest) => log_slider(&mut value, range(current, c), smallest, text),
            None => egui::Slider::new(&mut value, range(current, c))
                .clamping(egui::SliderClamping::Edits)
                .text(text),
        };
        if ui.add(slider).changed() {
            parameter.set_given(edited, c, value as f32);
        }
    }
}

/// A log slider that clamps what the user enters (typed or dragged) but
/// leaves an untouched value as it is, and shows numbers in scientific
/// notation, since the coefficients span ten orders of magnitude.
fn log_slider(
    value: &mut f64,
    range: RangeInclusive<f64>,
    smallest_positive: f64,
    text: String,
) -> egui::Slider<'_> {
    egui::Slider::new(value, range)
        .logarithmic(true)
        .smallest_positive(smallest_positive)
        .clamping(egui::SliderClamping::Edits)
        .custom_formatter(|v, _| format!("{v:.4e}"))
        .custom_parser(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .text(text)
}
