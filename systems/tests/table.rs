//! The optical-depth table against an independent 10,000-step integral.

use glam::Vec3;
use orrery_systems::atmosphere::{
    Atmosphere, InstructionSet, OpticalDepthTable, TableLayout, scatter_reference,
    transmittance_many,
};

/// Optical lengths (metres) of the ray from `radius` with direction cosine
/// `mu` to the top, by the midpoint rule with 10,000 steps on each stretch
/// outside the planet (split where it enters and leaves the ground) and the
/// ground density through the planet, as the table defines it.
fn brute_force_lengths(atmosphere: &Atmosphere, radius: f64, mu: f64) -> [f64; 3] {
    let ground = atmosphere.planet_radius as f64;
    let top = atmosphere.top_radius as f64;
    let (hr, hm) = (
        atmosphere.rayleigh_scale_height as f64,
        atmosphere.mie_scale_height as f64,
    );
    let b = radius * mu;
    let exit = -b + (b * b - radius * radius + top * top).max(0.0).sqrt();
    let ground_disc = b * b - radius * radius + ground * ground;
    let mut stretches = vec![];
    let mut inside = 0.0;
    if mu < 0.0 && ground_disc > 0.0 {
        let (enter, leave) = (-b - ground_disc.sqrt(), -b + ground_disc.sqrt());
        stretches.push((0.0, enter));
        stretches.push((leave, exit));
        inside = leave - enter;
    } else {
        stretches.push((0.0, exit));
    }
    let (mut rayleigh, mut mie) = (inside, inside);
    // The tent, written out again here so that the test does not borrow it.
    let center = atmosphere.ozone_center_height as f64;
    let half = 0.5 * atmosphere.ozone_width as f64;
    let tent = |h: f64| {
        if half > 0.0 {
            (1.0 - (h - center).abs() / half).max(0.0)
        } else {
            0.0
        }
    };
    let mut ozone = inside * tent(0.0);
    for (from, to) in stretches {
        let step = (to - from) / 10_000.0;
        for i in 0..10_000 {
            let s = from + (i as f64 + 0.5) * step;
            let r = (radius * radius + 2.0 * radius * mu * s + s * s).sqrt();
            let h = (r - ground).max(0.0);
            rayleigh += (-h / hr).exp() * step;
            mie += (-h / hm).exp() * step;
            ozone += tent(h) * step;
        }
    }
    [rayleigh, mie, ozone]
}

fn assert_texels_match_brute_force(atmosphere: &Atmosphere, layout: TableLayout) {
    let table = OpticalDepthTable::with_size(atmosphere, 256, 256, layout).unwrap();
    let mut worst = 0.0f64;
    // Every 8th column and row, plus the rows on both sides of the horizon.
    let rows = (0..256).step_by(8).chain([126, 127, 128, 129, 255]);
    for row in rows {
        for column in (0..256).step_by(8).chain([1, 255]) {
            let (radius, mu) = table.texel_ray(column, row);
            let [rayleigh, mie, ozone] = brute_force_lengths(atmosphere, radius, mu);
            let texel = table.texel(column, row);
            // No plane, no ozone.
            let plane = table.ozone();
            let got_ozone = plane
                .get(row * table.width() + column)
                .map_or(0.0, |&o| o as f64);
            let pairs = [
                (texel[1] as f64, rayleigh),
                (texel[3] as f64, mie),
                (got_ozone, ozone),
            ];
            for (got, want) in pairs {
                // A millimetre of slack for the rays that leave at once from the top.
                let error =
                    (got - want).abs() / (want + 1e-3 * atmosphere.thickness() as f64 / 60_000.0);
                worst = worst.max(error);
                assert!(
                    error < 1e-3,
                    "{layout:?} texel ({column}, {row}): {got} vs {want}"
                );
            }
        }
    }
    assert!(worst > 0.0, "the comparison compared nothing");
}

#[test]
fn earth_texels_are_within_a_tenth_of_a_percent() {
    assert_texels_match_brute_force(&Atmosphere::earth(), TableLayout::Horizon);
    assert_texels_match_brute_force(&Atmosphere::earth(), TableLayout::Uniform);
}

#[test]
fn seed_demo_texels_are_within_a_tenth_of_a_percent() {
    assert_texels_match_brute_force(&Atmosphere::oneil_2004(), TableLayout::Horizon);
    assert_texels_match_brute_force(&Atmosphere::oneil_2004(), TableLayout::Uniform);
}

#[test]
fn density_channels_are_zero_exactly_where_rays_hit_the_planet() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let ground = atmosphere.planet_radius as f64;
    for row in 0..table.height() {
        for column in (0..table.width()).step_by(5) {
            let (radius, mu) = table.texel_ray(column, row);
            let hits = mu < 0.0 && radius * radius * (1.0 - mu * mu) < ground * ground;
            let texel = table.texel(column, row);
            let height = radius - ground;
            if hits {
                assert_eq!((texel[0], texel[2]), (0.0, 0.0), "texel ({column}, {row})");
            } else {
                let rayleigh = (-height / atmosphere.rayleigh_scale_height as f64).exp();
                let mie = (-height / atmosphere.mie_scale_height as f64).exp();
                assert!(
                    (texel[0] as f64 - rayleigh).abs() <= 1e-6 * rayleigh.max(1e-30),
                    "{texel:?}"
                );
                assert!(
                    (texel[2] as f64 - mie).abs() <= 1e-6 * mie.max(1e-30),
                    "{texel:?}"
                );
            }
        }
    }
}

#[test]
fn horizon_layout_splits_every_height_at_its_horizon() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let half = table.height() / 2;
    for column in 0..table.width() {
        // The upper half of the rows miss the planet, the lower half hit it.
        assert!(table.texel(column, half - 1)[0] > 0.0, "column {column}");
        assert_eq!(table.texel(column, half)[0], 0.0, "column {column}");
        // On either side of the horizon the optical length is the grazing
        // ray's: the pretend-it-missed values join continuously.
        let (above, below) = (
            table.texel(column, half - 1)[1],
            table.texel(column, half)[1],
        );
        assert!(
            (above - below).abs() < 0.02 * above,
            "column {column}: {above} vs {below}"
        );
    }
}

#[test]
fn optical_lengths_of_hit_rays_are_finite_and_continuous_in_angle() {
    for layout in [TableLayout::Horizon, TableLayout::Uniform] {
        let atmosphere = Atmosphere::earth();
        let table = OpticalDepthTable::with_size(&atmosphere, 64, 64, layout).unwrap();
        assert!(table.texels().iter().all(|v| v.is_finite() && *v >= 0.0));
        // Along a fine sweep of angles through the horizon at 1 km, the
        // interpolated length never jumps by more than its own scale.
        let radius = atmosphere.planet_radius + 1_000.0;
        let mut previous = table.lookup(radius, 0.0)[1];
        for i in 1..=2_000 {
            let mu = -0.2 * i as f32 / 2_000.0;
            let now = table.lookup(radius, mu)[1];
            assert!(
                (now - previous).abs() < 0.05 * previous.max(now),
                "{layout:?} at mu {mu}: {previous} -> {now}"
            );
            previous = now;
        }
    }
}

#[test]
fn every_instruction_set_builds_the_same_table() {
    let atmosphere = Atmosphere::earth();
    let build = |set: InstructionSet| {
        set.limit(|| {
            // 100 columns: not a multiple of either batch width.
            OpticalDepthTable::with_size(&atmosphere, 100, 64, TableLayout::Horizon).unwrap()
        })
    };
    let portable = build(InstructionSet::Portable);
    for set in InstructionSet::ALL {
        if set <= InstructionSet::detected() {
            assert_eq!(build(set), portable, "{set:?}");
        }
    }
}

#[test]
fn texture_export_is_tightly_packed_rgba() {
    let table =
        OpticalDepthTable::with_size(&Atmosphere::earth(), 32, 16, TableLayout::Horizon).unwrap();
    assert_eq!((table.width(), table.height()), (32, 16));
    assert_eq!(table.texels().len(), 32 * 16 * 4);
    let i = (5 * 32 + 7) * 4;
    assert_eq!(
        table.texel(7, 5),
        [0, 1, 2, 3].map(|c| table.texels()[i + c])
    );
}

#[test]
fn lookups_at_texel_centres_return_the_texels() {
    let table =
        OpticalDepthTable::with_size(&Atmosphere::earth(), 64, 64, TableLayout::Horizon).unwrap();
    // Rows next to the horizon are left out: there f32 rounding of the angle
    // alone moves a lookup across the step in channels 0 and 2.
    for (column, row) in [(0, 0), (10, 20), (63, 29), (40, 40), (63, 63)] {
        let (radius, mu) = table.texel_ray(column, row);
        let got = table.lookup(radius as f32, mu as f32);
        let want = table.texel(column, row);
        for c in 0..4 {
            assert!(
                (got[c] - want[c]).abs() <= 2e-3 * want[c].abs() + 1e-6,
                "({column}, {row}) ch {c}: {got:?} vs {want:?}"
            );
        }
    }
}

#[test]
fn bad_sizes_and_parameters_are_refused_with_the_reason() {
    let earth = Atmosphere::earth();
    let width = OpticalDepthTable::with_size(&earth, 1, 64, TableLayout::Horizon).unwrap_err();
    assert_eq!(width.field, "table width");
    let odd = OpticalDepthTable::with_size(&earth, 64, 63, TableLayout::Horizon).unwrap_err();
    assert_eq!(odd.field, "table height");
    assert!(OpticalDepthTable::with_size(&earth, 64, 63, TableLayout::Uniform).is_ok());
    let broken = Atmosphere {
        mie_scale_height: -1.0,
        ..earth
    };
    let error = OpticalDepthTable::new(&broken).unwrap_err();
    assert_eq!(error.field, "mie_scale_height");
    assert!(error.to_string().contains("> 0"), "{error}");
}

#[test]
fn an_atmosphere_without_ozone_has_no_ozone_plane() {
    let table = OpticalDepthTable::new(&Atmosphere::mars_like()).unwrap();
    assert!(table.ozone().is_empty());
    assert_eq!(table.lookup_ozone(3.3895e6 + 1000.0, 0.5), 0.0);
    let earth = OpticalDepthTable::new(&Atmosphere::earth()).unwrap();
    assert_eq!(earth.ozone().len(), earth.width() * earth.height());
}

/// Straight up through the whole tent, the ozone's optical depth is its
/// peak absorption times half its width, the tent's area.
#[test]
fn vertical_ozone_transmittance_matches_its_closed_form() {
    let ozone_only = Atmosphere {
        rayleigh_scattering: Vec3::ZERO,
        mie_scattering: Vec3::ZERO,
        mie_extinction: Vec3::ZERO,
        ..Atmosphere::earth()
    };
    let table = OpticalDepthTable::new(&ozone_only).unwrap();
    let ground = Vec3::new(0.0, 0.0, ozone_only.planet_radius + 1.0);
    let mut got = [Vec3::ZERO];
    transmittance_many(&ozone_only, &table, Vec3::Z, &[ground], &mut got);
    let area = f64::from(ozone_only.ozone_width) / 2.0;
    for (c, (got, absorption)) in got[0]
        .to_array()
        .into_iter()
        .zip(ozone_only.ozone_absorption.to_array())
        .enumerate()
    {
        let want = (-f64::from(absorption) * area).exp();
        assert!(
            (f64::from(got) - want).abs() < 1e-5 * want,
            "channel {c}: {got} against exp(-{absorption} * {area}) = {want}",
        );
    }
    // The reference integrates the same tent its own way.
    let camera = ground * 1.000_001;
    let far = ground * 2.0;
    let reference = scatter_reference(&ozone_only, camera, far, Vec3::Z);
    for c in 0..3 {
        let want = (-f64::from(ozone_only.ozone_absorption[c]) * area).exp();
        assert!((f64::from(reference.transmittance[c]) - want).abs() < 1e-5 * want);
    }
}
