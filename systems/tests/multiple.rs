//! The multiple-scattering table: its validation, its flux budget, the
//! ground's part in it, its sign on every preset, and the path tracer.

mod support {
    pub mod traced_mean;
}

use std::f32::consts::PI;

use glam::Vec3;
use orrery_systems::atmosphere::accuracy::presets;
use orrery_systems::atmosphere::{Atmosphere, MultipleScatteringTable, trace_sky_irradiance};
use rayon::prelude::*;
use support::traced_mean::traced_mean;

#[test]
fn an_albedo_outside_zero_to_one_or_not_finite_is_rejected() {
    let earth = Atmosphere::earth();
    for albedo in [
        Vec3::new(0.3, 1.2, 0.3),
        Vec3::new(-0.1, 0.3, 0.3),
        Vec3::new(0.3, f32::NAN, 0.3),
        Vec3::splat(f32::INFINITY),
    ] {
        let error = MultipleScatteringTable::new(&earth, albedo).unwrap_err();
        assert_eq!(error.field, "ground_albedo", "{albedo}");
    }
    let mut broken = earth;
    broken.top_radius = broken.planet_radius * 0.5;
    assert!(MultipleScatteringTable::new(&broken, Vec3::ZERO).is_err());
}

/// The sun's vertical transmittance through a pure exponential Rayleigh
/// layer, closed form.
fn vertical_transmittance(atmosphere: &Atmosphere) -> Vec3 {
    let h = atmosphere.rayleigh_scale_height;
    let column = h * (1.0 - (-atmosphere.thickness() / h).exp());
    (-(atmosphere.rayleigh_scattering + atmosphere.mie_extinction) * column).exp()
}

/// A non-absorbing layer over a black ground with the light overhead: what
/// the top reflects, what reaches the ground diffusely and the direct light
/// add up to the light that came in. The net downward diffuse flux is
/// `4 pi / 3` times the dipole's vertical component.
#[test]
fn a_conservative_layer_over_black_ground_keeps_its_energy() {
    let mut air = Atmosphere::earth();
    air.mie_scattering = Vec3::ZERO;
    air.mie_extinction = Vec3::ZERO;
    air.ozone_absorption = Vec3::ZERO;
    // Thick enough in the blue for many orders.
    air.rayleigh_scattering *= 4.0;
    let table = MultipleScatteringTable::new(&air, Vec3::ZERO).unwrap();
    let top = table.at(air.top_radius, 1.0);
    let ground = table.at(air.planet_radius, 1.0);
    let reflected = -top.up * (4.0 * PI / 3.0);
    let budget = reflected + ground.irradiance + vertical_transmittance(&air);
    for c in 0..3 {
        assert!((budget[c] - 1.0).abs() < 0.01, "channel {c}: {budget}");
    }
    // Over a black ground nothing comes up, so the ground's irradiance is
    // its net flux.
    let net = ground.up * (4.0 * PI / 3.0);
    assert!((net - ground.irradiance).abs().max_element() < 0.01 * ground.irradiance.max_element());
}

/// A bright ground lights the sky from below and returns light to itself:
/// more irradiance on the ground, and more light going up at the top.
#[test]
fn a_bright_ground_brightens_the_sky() {
    let earth = Atmosphere::earth();
    let black = MultipleScatteringTable::new(&earth, Vec3::ZERO).unwrap();
    let bright = MultipleScatteringTable::new(&earth, Vec3::splat(0.8)).unwrap();
    assert_eq!(bright.ground_albedo(), Vec3::splat(0.8));
    for mu in [1.0, 0.5, 0.1] {
        let (b, w) = (
            black.at(earth.planet_radius, mu),
            bright.at(earth.planet_radius, mu),
        );
        assert!(w.irradiance.cmpgt(b.irradiance * 1.01).all(), "mu {mu}");
        let (b, w) = (
            black.at(earth.top_radius, mu),
            bright.at(earth.top_radius, mu),
        );
        assert!(w.up.cmplt(b.up).all(), "mu {mu}");
    }
}

/// Symmetry: with the light overhead the field has no horizontal dipole;
/// deep below the horizon at the ground there is no light at all of the
/// first order, and what is left is small.
#[test]
fn the_field_is_symmetric_and_dark_in_the_night() {
    let earth = Atmosphere::earth();
    let table = MultipleScatteringTable::new(&earth, Vec3::splat(0.3)).unwrap();
    let noon = table.at(earth.planet_radius + 1_000.0, 1.0);
    assert!(noon.sun.abs().max_element() < 1e-3 * noon.mean.max_element());
    let night = table.at(earth.planet_radius, -1.0);
    assert!(night.mean.max_element() < 1e-4 * noon.mean.max_element());
    // Above the top and below the ground the lookup clamps into the shell.
    assert_eq!(
        table.at(earth.top_radius * 2.0, 0.5),
        table.at(earth.top_radius, 0.5)
    );
    assert_eq!(table.at(0.0, 0.5), table.at(earth.planet_radius, 0.5));
}

#[test]
fn the_display_texels_hold_the_mean_and_the_irradiance_luminance() {
    let earth = Atmosphere::earth();
    let table = MultipleScatteringTable::new(&earth, Vec3::splat(0.3)).unwrap();
    let texels = table.texels();
    assert_eq!(texels.len(), table.width() * table.height() * 4);
    // The last texel is the top of the atmosphere with the light overhead.
    let last = &texels[texels.len() - 4..];
    let sample = table.at(earth.top_radius, 1.0);
    assert_eq!(&last[..3], &sample.mean.to_array());
    let luminance = sample.irradiance.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    assert!((last[3] - luminance).abs() <= 1e-6 * luminance.max(1e-6));
}

/// Every texel of every preset, over a black and a grey ground, is finite,
/// its mean and irradiance are not negative, and its dipole is no longer
/// than a non-negative field's can be (three times its mean).
#[test]
fn every_texel_of_every_preset_is_finite_and_not_negative() {
    for (name, atmosphere) in presets() {
        for albedo in [0.0, 0.3] {
            let table = MultipleScatteringTable::new(&atmosphere, Vec3::splat(albedo)).unwrap();
            for (i, texel) in table.texels().chunks(4).enumerate() {
                assert!(
                    texel.iter().all(|v| v.is_finite() && *v >= 0.0),
                    "{name}, albedo {albedo}, texel {i}: {texel:?}"
                );
            }
            // Finer than the table, so that every texel's channels show.
            for i in 0..=96 {
                let radius =
                    atmosphere.planet_radius + (i as f32 / 96.0).powi(2) * atmosphere.thickness();
                for j in 0..=96 {
                    let mu = -1.0 + j as f32 / 48.0;
                    let s = table.at(radius, mu);
                    let at = format!("{name}, albedo {albedo}, radius {radius}, mu {mu}: {s:?}");
                    assert!(
                        [s.mean, s.up, s.sun, s.irradiance]
                            .iter()
                            .all(|v| v.is_finite()),
                        "{at}"
                    );
                    assert!(s.mean.min_element() >= 0.0, "{at}");
                    assert!(s.irradiance.min_element() >= 0.0, "{at}");
                    // hypot, as squares of the night's radiances underflow
                    let dipole = Vec3::from_array(std::array::from_fn(|c| s.up[c].hypot(s.sun[c])));
                    assert!(dipole.cmple(s.mean * 3.0001 + 1e-30).all(), "{at}");
                }
            }
        }
    }
}

/// How far the table may be from the path tracer on one preset, as a share
/// of the traced value, on top of three standard errors of the tracer and a
/// floor of a thousandth of the brightest channel at that point: with the
/// light above the horizon and just below it, and the lowest height (a
/// fraction of the thickness) the table is held to at all.
struct ModelError {
    day: f32,
    twilight: f32,
    lowest: f32,
}

/// Measured with `ms_vs_tracer`. Deep in thick haze (Venus below 30 % of
/// its shell, Titan at the ground) 32 columns over tens of optical depths
/// spread the light too far: there the table is up to twice (Titan) or
/// twenty times (Venus, green) too bright, and is not held to the tracer.
/// Venus's nearly conservative clouds (albedo 0.983 in the blue) make it up
/// to 1.8 times too bright in the blue even at 30 % of the shell, and far
/// more below the horizon: there it is held only to its order of magnitude.
fn model_error(name: &str) -> ModelError {
    let (day, twilight, lowest) = match name {
        "Earth" => (0.05, 0.3, 0.0),
        "O'Neil 2004" => (0.06, 0.3, 0.0),
        "Mars-like" => (0.15, 0.4, 0.0),
        "Venus-like" => (1.0, 12.0, 0.3),
        "Titan-like" => (0.25, 1.2, 0.05),
        _ => panic!("no model error for {name}"),
    };
    ModelError {
        day,
        twilight,
        lowest,
    }
}

/// Within its model error of the path tracer, the table's irradiance and
/// mean radiance at the ground, low and high in the shell, with the light
/// high, low and just below the horizon. At the ground the tracer's mean
/// leaves out the ground's own radiance, which the table's holds, so there
/// only the irradiance is compared.
#[test]
fn the_table_matches_the_path_tracer_on_every_preset() {
    let albedo = Vec3::splat(0.3);
    for (name, atmosphere) in presets() {
        let table = MultipleScatteringTable::new(&atmosphere, albedo).unwrap();
        let error = model_error(name);
        let points: Vec<(f32, f32)> = [0.0, 0.05, 0.3]
            .into_iter()
            .filter(|&h| h >= error.lowest)
            .flat_map(|h| [1.0, 0.5, 0.2, -0.05].map(|mu| (h, mu)))
            .collect();
        let failures: Vec<String> = points
            .par_iter()
            .filter_map(|&(h, mu)| {
                let radius = atmosphere.planet_radius + h * atmosphere.thickness();
                let point = Vec3::new(0.0, 0.0, radius);
                let to_light = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
                let share = if mu < 0.0 { error.twilight } else { error.day };
                let off = |table: Vec3, (traced, sigma): (Vec3, Vec3)| {
                    let allowed = sigma * 3.0 + traced * share + traced.max_element() * 1e-3;
                    (table - traced).abs().cmpgt(allowed).any()
                };
                let sample = table.at(radius, mu);
                let e = trace_sky_irradiance(&atmosphere, albedo, point, to_light, 400, 1);
                let mean = traced_mean(&atmosphere, albedo, point, to_light, 32, 40);
                (off(sample.irradiance, e) || (h > 0.0 && off(sample.mean, mean))).then(|| {
                    format!(
                        "h {h} mu {mu}: irradiance {} against {:?}, mean {} against {:?}",
                        sample.irradiance, e, sample.mean, mean
                    )
                })
            })
            .collect();
        assert!(failures.is_empty(), "{name}:\n{}", failures.join("\n"));
    }
}
