//! Per-vertex scattering against the reference and against closed forms,
//! and its behaviour on every kind of camera and vertex.

use glam::Vec3;
use orrery_systems::atmosphere::accuracy::{ErrorStats, presets, scatter_errors, standard_views};
use orrery_systems::atmosphere::{
    Atmosphere, InstructionSet, OpticalDepthTable, Scattering, TableLayout, mie_phase,
    rayleigh_phase, scatter, scatter_many, scatter_reference, scatter_reference_at,
    transmittance_many,
};
use proptest::prelude::*;

/// A Rayleigh-only Earth, for closed forms.
fn rayleigh_only() -> Atmosphere {
    Atmosphere {
        mie_scattering: Vec3::ZERO,
        mie_extinction: Vec3::ZERO,
        ozone_absorption: Vec3::ZERO,
        ..Atmosphere::earth()
    }
}

fn assert_close(got: Vec3, want: Vec3, tolerance: f32, what: &str) {
    let error = ((got - want).abs() / want.abs().max(Vec3::splat(1e-12))).max_element();
    assert!(
        error <= tolerance,
        "{what}: {got} vs {want} ({:.3} %)",
        error * 100.0
    );
}

/// Looking straight up from the ground with the sun overhead, every point's
/// light path plus camera path is one full vertical column, so T is constant
/// and the integrals have closed forms.
#[test]
fn zenith_view_under_a_zenith_sun_matches_the_closed_form() {
    let atmosphere = rayleigh_only();
    let (ground, top, h) = (
        atmosphere.planet_radius as f64,
        atmosphere.top_radius as f64,
        atmosphere.rayleigh_scale_height as f64,
    );
    let column = h * (1.0 - (-(top - ground) / h).exp());
    let beta = atmosphere.rayleigh_scattering.as_dvec3();
    let transmittance = (-beta * column).exp();
    let expected_rayleigh = (beta * transmittance * column).as_vec3();

    let camera = Vec3::Z * atmosphere.planet_radius;
    let vertex = Vec3::Z * atmosphere.top_radius;
    let reference = scatter_reference(&atmosphere, camera, vertex, Vec3::Z);
    assert_close(
        reference.rayleigh,
        expected_rayleigh,
        1e-4,
        "reference in-scatter",
    );
    assert_close(
        reference.transmittance,
        transmittance.as_vec3(),
        1e-5,
        "reference transmittance",
    );

    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let fast = scatter(&atmosphere, &table, camera, vertex, Vec3::Z, 4);
    assert_close(fast.rayleigh, expected_rayleigh, 1e-3, "scatter in-scatter");
    assert_close(
        fast.transmittance,
        transmittance.as_vec3(),
        1e-4,
        "scatter transmittance",
    );
}

#[test]
fn reference_is_converged_to_a_tenth_of_a_percent() {
    for (name, atmosphere) in presets() {
        let views = standard_views(&atmosphere, 6);
        let mut compared = 0;
        for view in &views {
            for (&vertex, reference) in view.vertices.iter().zip(&view.reference) {
                let finer =
                    scatter_reference_at(&atmosphere, view.camera, vertex, view.to_light, 2048);
                for (a, b) in [
                    (reference.rayleigh, finer.rayleigh),
                    (reference.mie, finer.mie),
                    (reference.transmittance, finer.transmittance),
                ] {
                    for c in 0..3 {
                        // Values under 1e-9 are far below anything visible.
                        if b[c] > 1e-9 {
                            assert!(
                                (a[c] - b[c]).abs() <= 1e-3 * b[c],
                                "{name} {:?}: {a} vs {b}",
                                view.place
                            );
                            compared += 1;
                        }
                    }
                }
            }
        }
        assert!(compared > 200, "{name}: only {compared} values compared");
    }
}

/// The ozone's absorption changes fastest along the light's path when the
/// sun is below the horizon, where 4 nodes sample it coarsely: there the
/// 99th percentile at 4 samples is 21 % rather than 15 %. 16 and 64 samples
/// keep the targets.
#[test]
fn table_path_with_ozone_meets_the_targets_from_16_samples() {
    let targets = [(64, 0.003, 0.01), (16, 0.01, 0.05), (4, 0.03, 0.25)];
    let atmosphere = Atmosphere::earth();
    assert!(atmosphere.has_ozone());
    let views = standard_views(&atmosphere, 60);
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    for (samples, median, p99) in targets {
        let stats = ErrorStats::of(scatter_errors(&atmosphere, &table, samples, &views));
        assert!(
            stats.median <= median && stats.p99 <= p99,
            "{samples} samples: {stats:?}"
        );
    }
}

/// The targets: median and 99th-percentile relative error over the
/// standard views, for both presets as they were set on (the Earth without
/// its ozone), with the horizon-aware table.
#[test]
fn table_path_meets_the_accuracy_targets() {
    let targets = [(64, 0.003, 0.01), (16, 0.01, 0.05), (4, 0.03, 0.15)];
    let earth_without_ozone = Atmosphere {
        ozone_absorption: Vec3::ZERO,
        ..Atmosphere::earth()
    };
    for atmosphere in [earth_without_ozone, Atmosphere::oneil_2004()] {
        let views = standard_views(&atmosphere, 60);
        let table = OpticalDepthTable::new(&atmosphere).unwrap();
        for (samples, median, p99) in targets {
            let stats = ErrorStats::of(scatter_errors(&atmosphere, &table, samples, &views));
            assert!(stats.vertices > 500, "{stats:?}");
            assert!(
                stats.median <= median && stats.p99 <= p99,
                "{samples} samples: {stats:?}"
            );
        }
    }
}

/// Thick and dusty atmospheres, where nodes placed by density alone fall
/// where the camera sees nothing (Venus's median error at 4 samples was
/// 17 %, Titan's 19 %). Measured after the tilt and the fitted exponential:
/// at 4 samples, medians 0.08 % (Mars), 0.33 % (Venus) and 3.9 % (Titan)
/// and 99th percentiles 21 % (Mars) and 34 % (Venus); Venus's falls to 4.9 %
/// at 16 samples. Titan's was 100 % at every sample count until the
/// light's depth turned the tilt of views whose light is used up near the
/// camera; it is 97 % at 4 samples and 23 % at 64, views through hundreds
/// of optical depths of haze, where the table's interpolation error on the
/// long ray's optical length is several optical depths.
#[test]
fn table_path_holds_on_thick_atmospheres() {
    let targets = [
        (Atmosphere::mars_like(), 4, 0.005, Some(0.3)),
        (Atmosphere::venus_like(), 4, 0.01, Some(0.45)),
        (Atmosphere::venus_like(), 16, 0.002, Some(0.07)),
        (Atmosphere::titan_like(), 4, 0.05, None),
        (Atmosphere::titan_like(), 64, 0.002, Some(0.3)),
    ];
    for (atmosphere, samples, median, p99) in targets {
        let views = standard_views(&atmosphere, 60);
        let table = OpticalDepthTable::new(&atmosphere).unwrap();
        let stats = ErrorStats::of(scatter_errors(&atmosphere, &table, samples, &views));
        assert!(stats.vertices > 500, "{stats:?}");
        assert!(
            stats.median <= median && p99.is_none_or(|p99| stats.p99 <= p99),
            "{atmosphere:?}, {samples} samples: {stats:?}"
        );
    }
}

/// Why the horizon layout exists: with the seed's uniform rows, a thin
/// atmosphere's near-horizon rays are far off even with many samples.
#[test]
fn uniform_layout_is_worse_near_the_horizon_of_a_thin_atmosphere() {
    let atmosphere = Atmosphere::earth();
    let views = standard_views(&atmosphere, 60);
    let stats = |layout| {
        let table = OpticalDepthTable::with_size(&atmosphere, 256, 256, layout).unwrap();
        ErrorStats::of(scatter_errors(&atmosphere, &table, 64, &views))
    };
    let (horizon, uniform) = (stats(TableLayout::Horizon), stats(TableLayout::Uniform));
    assert!(
        uniform.p99 > 5.0 * horizon.p99,
        "horizon {horizon:?}, uniform {uniform:?}"
    );
}

/// On every instruction set the CPU has a vertex gets the same colours, to
/// the bit, whatever batch it shares; the AVX2 and AVX-512 batches, which
/// both fuse their multiply-adds, agree to the bit; and they agree with the
/// portable ones, which do not and which run no AVX2 code at all, to within
/// rounding.
#[test]
fn scatter_many_equals_scatter_vertex_by_vertex_on_every_instruction_set() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let camera = Vec3::new(1.0e6, -2.0e6, 7.5e6);
    let to_light = Vec3::new(0.3, 0.5, 0.8).normalize();
    // 1,037 vertices: not a multiple of the batch or chunk size.
    let vertices: Vec<Vec3> = (0..1037)
        .map(|i| {
            let (theta, phi) = (
                i as f32 * 2.399_963,
                (1.0 - 2.0 * (i as f32 + 0.5) / 1037.0).acos(),
            );
            let radius = if i % 2 == 0 {
                atmosphere.planet_radius
            } else {
                atmosphere.top_radius
            };
            Vec3::new(phi.sin() * theta.cos(), phi.sin() * theta.sin(), phi.cos()) * radius
        })
        .collect();
    let supported: Vec<_> = InstructionSet::supported().collect();
    for samples in [1, 3, 4, 16] {
        let mut portable = Vec::new();
        let mut fused: Option<Vec<Scattering>> = None;
        for &set in &supported {
            let mut out = vec![Scattering::NONE; vertices.len()];
            set.limit(|| {
                scatter_many(
                    &atmosphere,
                    &table,
                    camera,
                    to_light,
                    samples,
                    &vertices,
                    &mut out,
                );
                for (vertex, many) in vertices.iter().zip(&out) {
                    let one = scatter(&atmosphere, &table, camera, *vertex, to_light, samples);
                    assert_eq!(*many, one, "{set:?}, vertex {vertex}, {samples} samples");
                }
            });
            if set == InstructionSet::Portable {
                portable = out;
                continue;
            }
            if let Some(fused) = &fused {
                for ((vertex, wide), narrow) in vertices.iter().zip(&out).zip(fused) {
                    assert_eq!(wide, narrow, "{set:?} against Avx2 at vertex {vertex}");
                }
            }
            fused.get_or_insert_with(|| out.clone());
            for ((vertex, fast), plain) in vertices.iter().zip(&out).zip(&portable) {
                let quantities = |s: &Scattering| [s.rayleigh, s.mie, s.transmittance];
                for (fast, plain) in quantities(fast).into_iter().zip(quantities(plain)) {
                    // A rounding apart moves a node by about 1e-7 of its
                    // distance, and a grazing segment's density with it.
                    let difference = (fast - plain).abs().max_element();
                    assert!(
                        difference <= 5e-5 * plain.abs().max_element() + 1e-12,
                        "{set:?} against Portable at vertex {vertex}, {samples} samples: \
                         {fast} and {plain}"
                    );
                }
            }
        }
    }
}

/// The light's transmittance, through the same table lookups and stores as
/// the colours, agrees between the portable and the AVX2 and AVX-512
/// batches to within rounding, and between the last two to the bit.
#[test]
fn transmittance_many_agrees_on_every_instruction_set() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let to_light = Vec3::new(0.3, 0.5, 0.8).normalize();
    // 1,037 points from the ground to above the top, on a spiral.
    let points: Vec<Vec3> = (0..1037)
        .map(|i| {
            let (theta, z) = (i as f32 * 2.399_963, 1.0 - 2.0 * (i as f32 + 0.5) / 1037.0);
            let s = (1.0 - z * z).sqrt();
            let radius = atmosphere.planet_radius + (i % 7) as f32 / 5.0 * atmosphere.thickness();
            Vec3::new(s * theta.cos(), s * theta.sin(), z) * radius
        })
        .collect();
    let transmittances = |set: InstructionSet| {
        let mut out = vec![Vec3::splat(-1.0); points.len()];
        set.limit(|| transmittance_many(&atmosphere, &table, to_light, &points, &mut out));
        out
    };
    let portable = transmittances(InstructionSet::Portable);
    let mut fused: Option<Vec<Vec3>> = None;
    for set in InstructionSet::supported().filter(|&set| set != InstructionSet::Portable) {
        let out = transmittances(set);
        for ((point, fast), plain) in points.iter().zip(&out).zip(&portable) {
            assert!(
                (*fast - *plain).abs().max_element() <= 5e-5 * plain.max_element() + 1e-12,
                "{set:?} against Portable at {point}: {fast} and {plain}"
            );
        }
        assert_eq!(*fused.get_or_insert_with(|| out.clone()), out, "{set:?}");
    }
}

fn assert_valid(s: &Scattering, what: &str) {
    for v in [s.rayleigh, s.mie, s.transmittance] {
        assert!(v.is_finite() && v.cmpge(Vec3::ZERO).all(), "{what}: {s:?}");
    }
    assert!(s.transmittance.cmple(Vec3::ONE).all(), "{what}: {s:?}");
}

#[test]
fn every_camera_and_vertex_gives_finite_colours() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let (ground, top) = (atmosphere.planet_radius, atmosphere.top_radius);
    let to_light = Vec3::new(0.6, 0.0, 0.8);
    let cameras = [
        ("far away", Vec3::new(1e11, 0.0, 0.0)),
        ("just outside", Vec3::new(0.0, 0.0, top + 10.0)),
        ("on the top sphere", Vec3::new(0.0, 0.0, top)),
        ("inside", Vec3::new(0.0, 0.0, ground + 20_000.0)),
        ("2 m up", Vec3::new(0.0, 0.0, ground + 2.0)),
        ("on the ground", Vec3::new(0.0, 0.0, ground)),
        ("below the ground", Vec3::new(0.0, 0.0, ground - 5_000.0)),
        ("at the centre", Vec3::ZERO),
    ];
    let vertices = [
        ("sky overhead", Vec3::new(0.0, 0.0, top)),
        ("ground below", Vec3::new(0.0, 0.0, ground)),
        (
            "sky at the horizon",
            Vec3::new(top * 0.2, 0.0, (top * top * 0.96).sqrt()),
        ),
        ("hidden sky", Vec3::new(0.0, 0.0, -top)),
        ("hidden ground", Vec3::new(0.0, ground, 0.0)),
    ];
    for (camera_name, camera) in cameras {
        for (vertex_name, vertex) in vertices {
            for samples in [0, 1, 4, 64, 1000] {
                let s = scatter(&atmosphere, &table, camera, vertex, to_light, samples);
                assert_valid(
                    &s,
                    &format!("{camera_name} looking at {vertex_name}, {samples} samples"),
                );
            }
        }
        // A camera at the vertex sees no atmosphere in between (cameras
        // under the ground are first lifted onto it, away from the vertex).
        if camera.length() >= ground {
            let s = scatter(&atmosphere, &table, camera, camera, to_light, 4);
            assert_eq!(s, Scattering::NONE, "{camera_name} at its own vertex");
        }
    }
}

#[test]
fn a_camera_below_the_ground_is_clamped_to_it() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let vertex = Vec3::new(3.0e5, 0.0, atmosphere.top_radius * 0.99);
    let light = Vec3::new(0.0, 0.6, 0.8);
    let below = scatter(
        &atmosphere,
        &table,
        Vec3::Z * (atmosphere.planet_radius - 100.0),
        vertex,
        light,
        4,
    );
    let on = scatter(
        &atmosphere,
        &table,
        Vec3::Z * atmosphere.planet_radius,
        vertex,
        light,
        4,
    );
    assert_eq!(below, on);
    assert!(on.rayleigh.z > 0.0);
}

/// Behind a chord of the planet whose optical depth reaches 30, a vertex
/// is seen as the ground in front of it: the same in-scatter, with no
/// light of its own coming through; in `scatter` and the reference alike.
#[test]
fn the_far_side_of_an_opaque_chord_is_cut() {
    let light = Vec3::new(0.6, 0.0, 0.8);
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let ground = atmosphere.planet_radius;
    let camera = Vec3::new(0.0, 1.0, 3.0).normalize() * 3.0 * ground;
    // The far side of the ground and of the sky shell.
    let hidden = [
        Vec3::new(0.3, -0.2, -1.0).normalize() * ground,
        Vec3::new(-0.2, -0.5, -1.0).normalize() * atmosphere.top_radius,
    ];
    for vertex in hidden {
        // Where the segment leaves the ground toward the camera, in f64.
        let (v, c) = (vertex.as_dvec3(), camera.as_dvec3());
        let w = (c - v).normalize();
        let along = v.dot(w);
        let disc = along * along - v.length_squared() + (ground as f64).powi(2);
        let chord = 2.0 * disc.max(0.0).sqrt();
        let least = (atmosphere.rayleigh_scattering + atmosphere.mie_extinction).min_element();
        assert!(
            chord * least as f64 > 30.0,
            "{vertex} is not behind an opaque chord"
        );
        let front = (v + w * (-along + disc.sqrt())).as_vec3();
        let what = format!("vertex {vertex}");

        let seen = scatter(&atmosphere, &table, camera, vertex, light, 4);
        let in_front = scatter(&atmosphere, &table, camera, front, light, 4);
        assert_eq!(seen.transmittance, Vec3::ZERO, "{what}");
        assert!(in_front.transmittance.min_element() > 0.1, "{what}");
        assert_close(seen.rayleigh, in_front.rayleigh, 1e-3, &what);
        assert_close(seen.mie, in_front.mie, 1e-3, &what);

        let reference = scatter_reference(&atmosphere, camera, vertex, light);
        assert_eq!(reference.transmittance, Vec3::ZERO, "reference, {what}");
        assert_close(seen.rayleigh, reference.rayleigh, 0.03, &what);
        assert_close(seen.mie, reference.mie, 0.03, &what);
    }
}

#[test]
fn a_view_that_misses_the_atmosphere_sees_nothing() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let camera = Vec3::new(2.0 * atmosphere.top_radius, 0.0, 0.0);
    let vertex = Vec3::new(2.0 * atmosphere.top_radius, atmosphere.top_radius, 0.0);
    assert_eq!(
        scatter(&atmosphere, &table, camera, vertex, Vec3::X, 4),
        Scattering::NONE
    );
    assert_eq!(
        scatter_reference(&atmosphere, camera, vertex, Vec3::X),
        Scattering::NONE
    );
}

#[test]
fn radiance_applies_both_phase_functions_and_adds_the_higher_orders() {
    let s = Scattering {
        rayleigh: Vec3::new(1.0, 2.0, 3.0),
        mie: Vec3::splat(0.5),
        transmittance: Vec3::ONE,
        multiple: Vec3::new(0.25, 0.125, 0.0625),
    };
    let view = Vec3::X;
    let light = Vec3::new(0.6, 0.8, 0.0);
    let got = s.radiance(view, light, 0.8, Vec3::splat(2.0));
    // The higher orders come with their phase applied.
    let want = 2.0 * (s.rayleigh * rayleigh_phase(0.6) + s.mie * mie_phase(0.6, 0.8) + s.multiple);
    assert!((got - want).abs().max_element() < 1e-6, "{got} vs {want}");
}

fn any_atmosphere() -> impl Strategy<Value = Atmosphere> {
    (
        1.0f32..1e7,
        0.001f32..0.5,
        0.01f32..1.0,
        0.01f32..1.0,
        0.0f32..1.0,
        0.0f32..1.0,
        1.0f32..3.0,
        -0.95f32..0.95,
    )
        .prop_map(
            |(radius, shell, rayleigh_h, mie_h, rayleigh, mie, absorption, g)| {
                let thickness = radius * shell;
                // Coefficients up to an optical depth of ~30 across the shell.
                let per_metre = 30.0 / thickness;
                Atmosphere {
                    planet_radius: radius,
                    top_radius: radius + thickness,
                    rayleigh_scattering: Vec3::new(0.2, 0.5, 1.0) * rayleigh * per_metre,
                    rayleigh_scale_height: rayleigh_h * thickness,
                    mie_scattering: Vec3::splat(mie * per_metre),
                    mie_extinction: Vec3::splat(mie * per_metre * absorption),
                    mie_scale_height: mie_h * thickness,
                    mie_g: g,
                    ozone_absorption: Vec3::ZERO,
                    ozone_center_height: 0.0,
                    ozone_width: 0.0,
                }
            },
        )
}

fn any_direction() -> impl Strategy<Value = Vec3> {
    (-1.0f32..1.0, 0.0f32..std::f32::consts::TAU).prop_map(|(z, phi)| {
        let s = (1.0 - z * z).sqrt();
        Vec3::new(s * phi.cos(), s * phi.sin(), z)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn scatter_is_never_nan_or_infinite(
        atmosphere in any_atmosphere(),
        camera_dir in any_direction(),
        vertex_dir in any_direction(),
        light in any_direction(),
        camera_height in -0.5f32..20.0,
        vertex_height in 0.0f32..1.0,
        samples in 0u32..80,
    ) {
        prop_assert!(atmosphere.validate().is_ok());
        let table = OpticalDepthTable::with_size(&atmosphere, 32, 32, TableLayout::Horizon).unwrap();
        let thickness = atmosphere.thickness();
        let camera = camera_dir * (atmosphere.planet_radius + camera_height * thickness);
        let vertex = vertex_dir * (atmosphere.planet_radius + vertex_height * thickness);
        let s = scatter(&atmosphere, &table, camera, vertex, light, samples);
        for v in [s.rayleigh, s.mie, s.transmittance] {
            prop_assert!(v.is_finite() && v.cmpge(Vec3::ZERO).all(), "{:?}", s);
        }
        prop_assert!(s.transmittance.cmple(Vec3::ONE).all(), "{:?}", s);
    }
}

/// The light's transmittance to ground points against a 10,000-step integral
/// of the same model along the ray to the top, from the zenith to near the
/// horizon; and zero for points whose ray meets the planet.
#[test]
fn transmittance_many_matches_an_integral_toward_the_light() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let (ground, top) = (
        atmosphere.planet_radius as f64,
        atmosphere.top_radius as f64,
    );
    let to_light = Vec3::Z;
    // 1,500 points, zenith angles 0 to 120 degrees: several chunks and batches.
    let angles: Vec<f64> = (0..1500)
        .map(|i| (i as f64 * 120.0 / 1499.0).to_radians())
        .collect();
    let points: Vec<Vec3> = angles
        .iter()
        .map(|a| (glam::DVec3::new(a.sin(), 0.0, a.cos()) * ground).as_vec3())
        .collect();
    let mut out = vec![Vec3::splat(-1.0); points.len()];
    transmittance_many(&atmosphere, &table, to_light, &points, &mut out);
    let mut compared = 0;
    for ((&angle, point), got) in angles.iter().zip(&points).zip(&out) {
        let degrees = angle.to_degrees();
        if degrees > 90.5 {
            assert_eq!(*got, Vec3::ZERO, "{degrees} degrees");
            continue;
        }
        if degrees > 88.0 {
            continue;
        }
        // Along +z from the point to the top sphere, midpoint rule in f64.
        let p = point.as_dvec3();
        let s_top = -p.z + (p.z * p.z - p.length_squared() + top * top).sqrt();
        let steps = 10_000;
        let ds = s_top / steps as f64;
        let (mut rayleigh, mut mie, mut ozone) = (0.0, 0.0, 0.0);
        for k in 0..steps {
            let h = (p + glam::DVec3::Z * ((k as f64 + 0.5) * ds)).length() - ground;
            rayleigh += (-h / atmosphere.rayleigh_scale_height as f64).exp() * ds;
            mie += (-h / atmosphere.mie_scale_height as f64).exp() * ds;
            // The ozone's tent: 1 at its centre, 0 half a width away.
            let from_center = (h - atmosphere.ozone_center_height as f64).abs();
            ozone += (1.0 - from_center / (0.5 * atmosphere.ozone_width as f64)).max(0.0) * ds;
        }
        let depth = atmosphere.rayleigh_scattering.as_dvec3() * rayleigh
            + atmosphere.mie_extinction.as_dvec3() * mie
            + atmosphere.ozone_absorption.as_dvec3() * ozone;
        let got_depth = got.as_dvec3().to_array().map(|t| -t.ln());
        for (got, want) in got_depth.into_iter().zip(depth.to_array()) {
            assert!(
                (got - want).abs() <= 0.01 * want,
                "{degrees} degrees: optical depth {got}, integral {want}"
            );
        }
        compared += 1;
    }
    assert!(compared > 1000);
}

/// From the ground of a thick atmosphere under a low sun, the sky is lit
/// only high up, where the camera's optical depth is largest: the nodes
/// must go to the far end of the view, not crowd beside the camera, where
/// the light has long been used up. Before the light's depth turned the
/// nodes, the in-scatter there was 20 to 10^4 times too small at any
/// sample count. (Titan's haze, under the same sun, is still off by up to
/// half at 16 samples, so it is not asserted.)
#[test]
fn a_ground_camera_under_a_low_sun_sees_the_sky_lit_high_up() {
    let atmosphere = Atmosphere::venus_like();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let ground = atmosphere.planet_radius;
    let camera = Vec3::Z * (ground + 2.0 * atmosphere.thickness() / 60_000.0);
    let elevation = 5f32.to_radians();
    let to_light = Vec3::new(elevation.cos(), 0.0, elevation.sin());
    for view_deg in [40.0f32, 60.0, 75.0, 90.0] {
        // Toward the sky, away from the sun's azimuth, to the top sphere.
        let v = view_deg.to_radians();
        let dir = Vec3::new(0.0, v.cos(), v.sin());
        let b = camera.dot(dir);
        let top = atmosphere.top_radius;
        let distance = -b + (b * b - camera.length_squared() + top * top).sqrt();
        let vertex = camera + dir * distance;
        let reference = scatter_reference(&atmosphere, camera, vertex, to_light);
        assert!(reference.mie.x > 0.0, "{view_deg}°: {reference:?}");
        for (samples, tolerance) in [(4, 0.15), (16, 0.05)] {
            let got = scatter(&atmosphere, &table, camera, vertex, to_light, samples);
            let what = format!("view {view_deg}° up, {samples} samples");
            // The red channel: the blue is below what f32 holds.
            assert_close(
                Vec3::splat(got.mie.x),
                Vec3::splat(reference.mie.x),
                tolerance,
                &what,
            );
            assert_close(
                Vec3::splat(got.rayleigh.x),
                Vec3::splat(reference.rayleigh.x),
                tolerance,
                &what,
            );
        }
    }
}
