//! The sliders for every parameter of an atmosphere, each within its valid
//! range: the Atmosphere panel and the compare window's variant editor
//! both show them.

use std::ops::RangeInclusive;

use orrery_systems::atmosphere::Atmosphere;

/// The largest scattering or extinction coefficient offered, 1/m: an
/// optical depth of 100 per kilometre, far thicker than Venus's clouds.
const MAX_COEFFICIENT_PER_M: f32 = 0.1;
/// The smallest non-zero coefficient the log sliders reach, 1/m.
const MIN_COEFFICIENT_PER_M: f64 = 1e-10;
/// Shell thickness and scale heights as fractions of the body's radius:
/// wide enough for every scene atmosphere (Titan's haze is 0.23 radii
/// thick), and small enough that the shell stays a thin layer.
const MAX_THICKNESS_RADII: f32 = 0.5;
const MAX_SCALE_HEIGHT_RADII: f32 = 0.1;
/// The thinnest shell and smallest scale height offered, metres.
const MIN_LENGTH_M: f32 = 1.0;
/// Mie asymmetry stays off +-1, where the phase function is a delta.
const MAX_MIE_G: f32 = 0.999;

/// A slider for every parameter of `current` within its valid range;
/// returns the edited copy.
pub fn atmosphere_sliders(ui: &mut egui::Ui, current: Atmosphere) -> Atmosphere {
    let mut a = current;
    let radius = a.planet_radius;
    ui.label(format!(
        "Ground radius {:.1} km (the body's radius, fixed)",
        radius / 1e3
    ));
    let mut thickness = a.thickness();
    length(
        ui,
        &mut thickness,
        MAX_THICKNESS_RADII * radius,
        "top of the atmosphere above the ground",
    );
    a.top_radius = radius + thickness;
    ui.separator();
    ui.strong("Rayleigh (molecules)");
    let rayleigh_max = [MAX_COEFFICIENT_PER_M; 3];
    coefficients(
        ui,
        &mut a.rayleigh_scattering,
        [0.0; 3],
        rayleigh_max,
        "Rayleigh scattering",
    );
    let max_scale_height = MAX_SCALE_HEIGHT_RADII * radius;
    length(
        ui,
        &mut a.rayleigh_scale_height,
        max_scale_height,
        "Rayleigh scale height",
    );
    ui.separator();
    ui.strong("Mie (aerosols)");
    // Extinction is scattering plus absorption, so each bounds the other:
    // neither slider can cross the other's value.
    let (scattering, extinction) = (a.mie_scattering.to_array(), a.mie_extinction.to_array());
    let extinction_max = extinction.map(|e| e.min(MAX_COEFFICIENT_PER_M));
    coefficients(
        ui,
        &mut a.mie_scattering,
        [0.0; 3],
        extinction_max,
        "Mie scattering",
    );
    coefficients(
        ui,
        &mut a.mie_extinction,
        scattering,
        rayleigh_max,
        "Mie extinction",
    );
    length(
        ui,
        &mut a.mie_scale_height,
        max_scale_height,
        "Mie scale height",
    );
    ui.add(
        egui::Slider::new(&mut a.mie_g, -MAX_MIE_G..=MAX_MIE_G)
            .clamping(egui::SliderClamping::Edits)
            .text("Mie asymmetry g (> 0 scatters forward)"),
    );
    a
}

/// One slider per RGB channel of a coefficient in 1/m, each between its
/// channel of `low` and `high`, on a log scale that still reaches zero.
fn coefficients(
    ui: &mut egui::Ui,
    value: &mut glam::Vec3,
    low: [f32; 3],
    high: [f32; 3],
    what: &str,
) {
    for (c, channel) in ["R", "G", "B"].into_iter().enumerate() {
        let range = f64::from(low[c])..=f64::from(high[c]);
        let mut v = f64::from(value[c]);
        let text = format!("{what} {channel} (1/m)");
        if ui
            .add(log_slider(&mut v, range, MIN_COEFFICIENT_PER_M, text))
            .changed()
        {
            value[c] = v as f32;
        }
    }
}

/// A length in metres, from [`MIN_LENGTH_M`] to `max_m`, on a log scale.
fn length(ui: &mut egui::Ui, value: &mut f32, max_m: f32, what: &str) {
    let range = f64::from(MIN_LENGTH_M)..=f64::from(max_m.max(MIN_LENGTH_M));
    let mut v = f64::from(*value);
    let text = format!("{what} (m)");
    if ui
        .add(log_slider(&mut v, range, f64::from(MIN_LENGTH_M), text))
        .changed()
    {
        *value = v as f32;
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
