//! The all-orders path tracer against the single-scattering reference,
//! against closed forms and conservation of energy, and against itself.

use glam::Vec3;
use orrery_systems::atmosphere::accuracy::standard_views;
use orrery_systems::atmosphere::{
    Atmosphere, trace_irradiance, trace_radiance, trace_segment, trace_sky_irradiance,
    trace_transmittance,
};

/// A preset without its ozone, the model the single-scattering reference
/// integrates.
fn without_ozone(atmosphere: Atmosphere) -> Atmosphere {
    Atmosphere {
        ozone_absorption: Vec3::ZERO,
        ..atmosphere
    }
}

/// No atmosphere at all over the planet.
fn vacuum() -> Atmosphere {
    Atmosphere {
        rayleigh_scattering: Vec3::ZERO,
        mie_scattering: Vec3::ZERO,
        mie_extinction: Vec3::ZERO,
        ..without_ozone(Atmosphere::earth())
    }
}

/// A thin, non-absorbing shell on a planet so large that it is locally
/// plane-parallel, of vertical optical depth `depth` (RGB), Rayleigh and
/// forward-scattering Mie mixed one to two.
fn thin_conservative_shell(depth: Vec3) -> Atmosphere {
    let mie = depth * 2.0 / 3.0 / 1_000.0;
    Atmosphere {
        planet_radius: 1.0e8,
        top_radius: 1.0e8 + 20_000.0,
        rayleigh_scattering: depth / 3.0 / 2_000.0,
        rayleigh_scale_height: 2_000.0,
        mie_scattering: mie,
        mie_extinction: mie,
        mie_scale_height: 1_000.0,
        mie_g: 0.7,
        ..vacuum()
    }
}

/// The unit vector toward a sun at `zenith_deg` from the z axis, in the x-z plane.
fn sun_at_zenith_angle(zenith_deg: f32) -> Vec3 {
    let zenith = zenith_deg.to_radians();
    Vec3::new(zenith.sin(), 0.0, zenith.cos())
}

#[test]
fn single_scattering_matches_the_reference() {
    // The tracer's error is that of single plus multiple, so the spread of
    // single scattering alone is measured over independent seeds.
    const SEEDS: u64 = 16;
    const PATHS: u32 = 100;
    for (name, atmosphere) in [
        ("Earth", without_ozone(Atmosphere::earth())),
        ("Mars-like", Atmosphere::mars_like()),
    ] {
        let mut compared = 0;
        for view in standard_views(&atmosphere, 3) {
            for (&vertex, reference) in view.vertices.iter().zip(&view.reference) {
                let dir = (vertex - view.camera).normalize();
                let expected = reference.radiance(dir, view.to_light, atmosphere.mie_g, Vec3::ONE);
                let singles: Vec<Vec3> = (0..SEEDS)
                    .map(|seed| {
                        trace_segment(
                            &atmosphere,
                            Vec3::splat(0.3),
                            view.camera,
                            vertex,
                            view.to_light,
                            PATHS,
                            seed,
                        )
                        .single
                    })
                    .collect();
                let mean = singles.iter().sum::<Vec3>() / SEEDS as f32;
                let spread = singles
                    .iter()
                    .map(|s| (*s - mean) * (*s - mean))
                    .sum::<Vec3>()
                    / (SEEDS - 1) as f32;
                let error = (spread / SEEDS as f32).powf(0.5);
                for c in 0..3 {
                    let allowed = 5.0 * error[c] + 1e-3 * expected[c] + 1e-12;
                    assert!(
                        (mean[c] - expected[c]).abs() <= allowed,
                        "{name} {:?} sun {}°, vertex {vertex}, channel {c}: traced {} ± {}, \
                         reference {}",
                        view.place,
                        view.sun_elevation_deg,
                        mean[c],
                        error[c],
                        expected[c]
                    );
                    compared += usize::from(expected[c] > 0.0);
                }
            }
        }
        assert!(compared > 100, "{name}: only {compared} channels lit");
    }
}

/// With nothing to absorb light and a black ground, what comes in through
/// the top leaves again through the top or is absorbed by the ground.
fn assert_energy_is_conserved(depth: Vec3, zenith_deg: f32, paths: u32) {
    let atmosphere = thin_conservative_shell(depth);
    let black = Vec3::ZERO;
    let to_light = sun_at_zenith_angle(zenith_deg);
    let incident = to_light.z;
    let top = Vec3::Z * atmosphere.top_radius;
    let ground = Vec3::Z * atmosphere.planet_radius;

    let (up, up_error) = trace_irradiance(&atmosphere, black, top, -Vec3::Z, to_light, paths, 1);
    let (sky, sky_error) = trace_sky_irradiance(&atmosphere, black, ground, to_light, paths, 2);
    let direct = incident * trace_transmittance(&atmosphere, ground, to_light);

    // The direct beam through a plane-parallel layer: Beer-Lambert along
    // the slant path (the curvature shortens it by about 1e-4 here).
    let beer = incident * (-depth / incident).exp();
    for c in 0..3 {
        assert!(
            (direct[c] - beer[c]).abs() <= 5e-4 * beer[c] + 1e-7,
            "depth {depth}, zenith {zenith_deg}°, channel {c}: direct {} vs Beer-Lambert {}",
            direct[c],
            beer[c]
        );
        let total = up[c] + sky[c] + direct[c];
        let error = (up_error[c].powi(2) + sky_error[c].powi(2)).sqrt();
        assert!(
            (total - incident).abs() <= 4.0 * error + 2e-3 * incident,
            "depth {depth}, zenith {zenith_deg}°, channel {c}: up {} + sky {} + direct {} \
             = {total}, incident {incident} (± {error})",
            up[c],
            sky[c],
            direct[c]
        );
        // Every part carries a real share of the light.
        assert!(up[c] > 0.02 && sky[c] > 0.02, "channel {c}: {up} {sky}");
    }
}

#[test]
fn a_conservative_layer_over_a_black_ground_conserves_energy() {
    let depth = Vec3::new(0.3, 0.9, 2.5);
    assert_energy_is_conserved(depth, 0.0, 4_000);
    assert_energy_is_conserved(depth, 60.0, 4_000);
}

/// Light that diffuses through tens of mean free paths, as in Venus's
/// clouds, is conserved too.
#[test]
fn a_thick_conservative_layer_conserves_energy() {
    assert_energy_is_conserved(Vec3::new(5.0, 12.0, 30.0), 30.0, 2_000);
}

#[test]
fn the_error_falls_as_one_over_the_square_root_of_the_paths() {
    let atmosphere = without_ozone(Atmosphere::mars_like());
    let camera = Vec3::Z * (atmosphere.planet_radius + 3.0);
    let to_light = Vec3::new(0.8, 0.0, 0.2).normalize();
    let vertex = Vec3::new(0.3, 0.5, 0.6).normalize() * atmosphere.top_radius;
    let albedo = Vec3::splat(0.25);
    let few = trace_segment(&atmosphere, albedo, camera, vertex, to_light, 1_000, 3);
    let many = trace_segment(&atmosphere, albedo, camera, vertex, to_light, 16_000, 4);
    let ratio = few.error / many.error;
    for c in 0..3 {
        // 16 times the paths: a quarter of the error, give or take the
        // noise of the error estimates themselves.
        assert!(
            (3.0..5.3).contains(&ratio[c]),
            "channel {c}: error {} at 1000 paths, {} at 16000",
            few.error[c],
            many.error[c]
        );
        let (a, b) = (few.single + few.multiple, many.single + many.multiple);
        let allowed = 4.0 * (few.error[c].powi(2) + many.error[c].powi(2)).sqrt();
        assert!(
            (a[c] - b[c]).abs() <= allowed,
            "channel {c}: {} vs {} (allowed {allowed})",
            a[c],
            b[c]
        );
        assert!(many.multiple[c] > 0.0 && many.error[c] > 0.0);
    }
}

#[test]
fn seeds_give_independent_estimates_that_agree() {
    let atmosphere = without_ozone(Atmosphere::earth());
    let ground = Vec3::new(0.0, 0.6, 0.8) * atmosphere.planet_radius;
    let to_light = Vec3::new(0.0, 0.3, 1.0).normalize();
    let albedo = Vec3::splat(0.3);
    let runs: Vec<(Vec3, Vec3)> = (0..4)
        .map(|seed| trace_sky_irradiance(&atmosphere, albedo, ground, to_light, 1_000, seed))
        .collect();
    let again = trace_sky_irradiance(&atmosphere, albedo, ground, to_light, 1_000, 2);
    assert_eq!(again, runs[2], "the same seed gives the same estimate");
    for pair in runs.windows(2) {
        let ((a, ea), (b, eb)) = (pair[0], pair[1]);
        assert_ne!(a, b, "different seeds draw different paths");
        for c in 0..3 {
            let allowed = 4.0 * (ea[c].powi(2) + eb[c].powi(2)).sqrt();
            assert!(
                (a[c] - b[c]).abs() <= allowed,
                "channel {c}: {a} ± {ea} vs {b} ± {eb}"
            );
        }
    }
}

/// A sky segment's in-scatter is the radiance arriving along it from the
/// sky: the segment and radiance estimators agree.
#[test]
fn a_sky_segment_carries_the_radiance_arriving_along_it() {
    let atmosphere = without_ozone(Atmosphere::titan_like());
    let camera = Vec3::Z * (atmosphere.planet_radius + 1_000.0);
    let dir = Vec3::new(0.6, 0.0, 0.8);
    let vertex = camera + dir * 4.0 * atmosphere.thickness();
    let to_light = Vec3::new(-0.5, 0.5, 0.7).normalize();
    let albedo = Vec3::splat(0.2);
    let segment = trace_segment(&atmosphere, albedo, camera, vertex, to_light, 2_000, 5);
    let (radiance, error) = trace_radiance(&atmosphere, albedo, camera, dir, to_light, 2_000, 6);
    let total = segment.single + segment.multiple;
    for c in 0..3 {
        let allowed = 4.0 * (segment.error[c].powi(2) + error[c].powi(2)).sqrt();
        assert!(
            (total[c] - radiance[c]).abs() <= allowed,
            "channel {c}: segment {total} vs radiance {radiance}"
        );
    }
}

/// In a vacuum, the radiance of a Lambertian ground lit at `mu_s` is
/// `albedo mu_s / pi`, and nothing else is scattered.
#[test]
fn a_lambertian_ground_in_a_vacuum_has_its_closed_form() {
    let atmosphere = vacuum();
    let albedo = Vec3::new(0.1, 0.4, 0.8);
    let to_light = sun_at_zenith_angle(50.0);
    let point = Vec3::Z * (atmosphere.planet_radius + 10_000.0);
    let (radiance, error) = trace_radiance(&atmosphere, albedo, point, -Vec3::Z, to_light, 50, 7);
    let expected = albedo * to_light.z / std::f32::consts::PI;
    assert!(
        ((radiance - expected).abs() / expected).max_element() < 1e-5,
        "{radiance} vs {expected}"
    );
    assert!(error.max_element() < 1e-6, "no noise in a vacuum: {error}");
    let (sky, _) = trace_sky_irradiance(&atmosphere, albedo, point, to_light, 50, 8);
    assert_eq!(sky, Vec3::ZERO, "a vacuum has no sky");
}

#[test]
fn the_ozone_layer_transmits_its_closed_form_vertically() {
    let absorption = Vec3::new(0.650e-6, 1.881e-6, 0.085e-6);
    let atmosphere = Atmosphere {
        ozone_absorption: absorption,
        ozone_center_height: 25_000.0,
        ozone_width: 30_000.0,
        ..vacuum()
    };
    let ground = Vec3::new(0.6, 0.0, 0.8) * atmosphere.planet_radius;
    let up = ground.normalize();
    let traced = trace_transmittance(&atmosphere, ground, up);
    let expected = (-absorption * atmosphere.ozone_width / 2.0).exp();
    assert!(
        ((traced - expected).abs() / expected).max_element() < 1e-5,
        "{traced} vs {expected}"
    );
    // Looking down from the top, the same column.
    let top = up * atmosphere.top_radius;
    let down = trace_transmittance(&atmosphere, top, -up);
    assert_eq!(down, Vec3::ZERO, "the planet stops the light");
    // An ozone layer dims the sky but scatters nothing itself.
    let with_air = |ozone| Atmosphere {
        ozone_absorption: ozone,
        ..Atmosphere::earth()
    };
    let to_light = sun_at_zenith_angle(80.0);
    let (clear, _) =
        trace_sky_irradiance(&with_air(Vec3::ZERO), Vec3::ZERO, ground, to_light, 200, 9);
    let (dimmed, _) =
        trace_sky_irradiance(&with_air(absorption), Vec3::ZERO, ground, to_light, 200, 9);
    assert!(
        dimmed.x < clear.x && dimmed.y < clear.y,
        "{dimmed} vs {clear}"
    );
}
