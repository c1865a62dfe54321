//! The table of atmosphere parameters: it covers every field of
//! `Atmosphere`, and what it allows and offers agrees with the presets.

use orrery_systems::atmosphere::{Atmosphere, Offered, PARAMETERS, parameter};

/// Every field of `atmosphere`, channel by channel. The destructure has no
/// `..`, so a new field fails to compile here until it is listed (an unused
/// one fails clippy), and then fails the test below until the table has it.
fn every_field(atmosphere: &Atmosphere) -> Vec<f32> {
    let Atmosphere {
        planet_radius,
        top_radius,
        rayleigh_scattering,
        rayleigh_scale_height,
        mie_scattering,
        mie_extinction,
        mie_scale_height,
        mie_g,
        ozone_absorption,
        ozone_center_height,
        ozone_width,
    } = *atmosphere;
    let mut values = vec![
        planet_radius,
        top_radius,
        rayleigh_scale_height,
        mie_scale_height,
        mie_g,
        ozone_center_height,
        ozone_width,
    ];
    for rgb in [
        rayleigh_scattering,
        mie_scattering,
        mie_extinction,
        ozone_absorption,
    ] {
        values.extend(rgb.to_array());
    }
    values
}

#[test]
fn the_table_writes_every_field_once() {
    // Each channel of each parameter gets its own number; between them they
    // must have set every field, each once.
    let mut written = Atmosphere::earth();
    let mut next = 0.0;
    for p in PARAMETERS {
        for c in 0..p.channels.count() {
            next += 1.0;
            (p.set)(&mut written, c, next);
            assert_eq!((p.get)(&written, c), next, "{} {c}", p.name);
        }
    }
    let mut fields = every_field(&written);
    fields.sort_by(f32::total_cmp);
    let expected: Vec<f32> = (1..=fields.len()).map(|i| i as f32).collect();
    assert_eq!(fields, expected);
}

#[test]
fn names_and_scene_keys_are_unique() {
    for (i, p) in PARAMETERS.iter().enumerate() {
        for q in &PARAMETERS[i + 1..] {
            assert_ne!(p.name, q.name);
            assert_ne!(p.scene_key, q.scene_key);
        }
        assert_eq!(
            parameter(p.name).map(|found| found.scene_key),
            Some(p.scene_key)
        );
    }
    assert!(parameter("ozone").is_none());
}

#[test]
fn the_given_value_round_trips() {
    let mut atmosphere = Atmosphere::earth();
    let top = parameter("top_radius").unwrap();
    assert_eq!(top.given(&atmosphere, 0), atmosphere.thickness());
    top.set_given(&mut atmosphere, 0, 80_000.0);
    assert_eq!(atmosphere.top_radius, atmosphere.planet_radius + 80_000.0);
}

#[test]
fn every_preset_is_allowed_and_inside_what_the_editor_offers() {
    // O'Neil's demo atmosphere is in its own units, 10 across, where the
    // editor's metre-sized steps do not apply; scaled to a planet it fits.
    let presets = [
        Atmosphere::earth(),
        Atmosphere::mars_like(),
        Atmosphere::venus_like(),
        Atmosphere::titan_like(),
        Atmosphere::oneil_2004().scaled_to(6.36e6),
    ];
    for atmosphere in presets {
        for p in PARAMETERS {
            p.check(&atmosphere).unwrap();
            let range = match p.offered {
                Offered::Body => continue,
                Offered::Log { range, .. } | Offered::Linear(range) => range,
            };
            for c in 0..p.channels.count() {
                let given = f64::from(p.given(&atmosphere, c));
                assert!(
                    range(&atmosphere, c).contains(&given),
                    "{} {c} = {given} outside {:?}",
                    p.name,
                    range(&atmosphere, c)
                );
            }
        }
    }
}

#[test]
fn a_violation_names_the_field_the_value_and_what_is_allowed() {
    let mut atmosphere = Atmosphere::earth();
    atmosphere.mie_extinction = atmosphere.mie_scattering * 0.5;
    let error = atmosphere.validate().unwrap_err();
    assert_eq!(error.field, "mie_extinction");
    assert_eq!(
        error.to_string(),
        "atmosphere field `mie_extinction` is [0.000001998, 0.000001998, 0.000001998], \
         but must be finite and >= mie_scattering ([0.000003996, 0.000003996, 0.000003996]) \
         1/m in every channel"
    );
    let mut atmosphere = Atmosphere::earth();
    atmosphere.top_radius = atmosphere.planet_radius;
    assert_eq!(
        atmosphere.validate().unwrap_err().to_string(),
        "atmosphere field `top_radius` is 6360000, but must be finite and > planet_radius \
         (6360000 m)"
    );
    let mut atmosphere = Atmosphere::earth();
    atmosphere.mie_g = f32::NAN;
    assert_eq!(
        atmosphere.validate().unwrap_err().to_string(),
        "atmosphere field `mie_g` is NaN, but must be finite and strictly between -1 and 1"
    );
    let mut atmosphere = Atmosphere::earth();
    atmosphere.rayleigh_scale_height = -1.0;
    assert_eq!(
        atmosphere.validate().unwrap_err().to_string(),
        "atmosphere field `rayleigh_scale_height` is -1, but must be finite and > 0 m"
    );
}
