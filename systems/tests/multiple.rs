//! The multiple-scattering table: its validation, its flux budget and the
//! ground's part in it.

use std::f32::consts::PI;

use glam::Vec3;
use orrery_systems::atmosphere::{Atmosphere, MultipleScatteringTable};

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
