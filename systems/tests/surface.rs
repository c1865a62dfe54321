//! The procedural ground's CPU reference: deterministic, seamless at the
//! poles and the date line, the shares the scene asks for, octaves that fade
//! under a pixel, and finite colours in [0, 1] for any input.

use glam::{DVec3, UVec3, Vec3};
use orrery_systems::frame::{
    BAKE_LEVELS, MAX_BAKE_TEXELS, MIN_BAKE_TEXELS, SurfaceUniform, bake_texels,
};
use orrery_systems::surface::{
    BASE_FREQUENCY, CRATER_LEVELS, ICE_EDGE_JITTER, MAX_OCTAVES, RELIEF_OCTAVES, SurfaceGenerator,
    SurfaceSpec, TONE_CONTRAST, crater_cells, crater_depth_m, crater_freshness, crater_offset,
    cube_direction, fbm, fibonacci_direction, palette,
};
use proptest::prelude::*;

const EARTH_RADIUS_M: f32 = 6.36e6;

fn terran(sea_level: f32) -> SurfaceGenerator {
    SurfaceGenerator::new(SurfaceSpec::Terran {
        seed: 7,
        sea_level,
        ice_caps_deg: 70.0,
    })
}

fn all_generators() -> Vec<SurfaceGenerator> {
    [
        SurfaceSpec::Terran {
            seed: 1,
            sea_level: 0.7,
            ice_caps_deg: 70.0,
        },
        SurfaceSpec::Desert {
            seed: 2,
            dark_share: 0.4,
            polar_caps_deg: 80.0,
        },
        SurfaceSpec::Cratered {
            seed: 3,
            maria: 0.16,
            craters: 0.3,
        },
        SurfaceSpec::Hazy {
            seed: 4,
            colour: [0.12, 0.1, 0.08],
            contrast: 0.3,
        },
    ]
    .into_iter()
    .map(SurfaceGenerator::new)
    .collect()
}

/// Directions uniform on the sphere from a small LCG, independent of the
/// spiral the generator calibrates on.
fn random_directions(n: usize, mut state: u64) -> Vec<Vec3> {
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let y = 2.0 * next() - 1.0;
            let phi = std::f64::consts::TAU * next();
            let r = (1.0 - y * y).sqrt();
            Vec3::new((r * phi.cos()) as f32, y as f32, (r * phi.sin()) as f32)
        })
        .collect()
}

#[test]
fn the_same_inputs_give_the_same_bits() {
    for generator in all_generators() {
        let again = SurfaceGenerator::new(generator.spec);
        assert_eq!(generator, again, "calibration is not deterministic");
        for d in random_directions(200, 1) {
            for footprint in [0.0, 30.0, 1e4] {
                let a = generator.albedo_at(d, EARTH_RADIUS_M, footprint);
                let b = again.albedo_at(d, EARTH_RADIUS_M, footprint);
                assert_eq!(
                    a.to_array().map(f32::to_bits),
                    b.to_array().map(f32::to_bits)
                );
                let h = generator.height_at(d, EARTH_RADIUS_M, footprint);
                let g = again.height_at(d, EARTH_RADIUS_M, footprint);
                assert_eq!(h.to_bits(), g.to_bits());
            }
        }
    }
}

#[test]
fn seeds_give_different_worlds() {
    let a = terran(0.7);
    let b = SurfaceGenerator::new(SurfaceSpec::Terran {
        seed: 8,
        sea_level: 0.7,
        ice_caps_deg: 70.0,
    });
    let directions = random_directions(2000, 2);
    let differ = directions
        .iter()
        .filter(|&&d| {
            (a.height_at(d, EARTH_RADIUS_M, 0.0) < 0.0)
                != (b.height_at(d, EARTH_RADIUS_M, 0.0) < 0.0)
        })
        .count();
    // Independent seas of 70 % disagree on 2 * 0.7 * 0.3 = 42 % of the ground.
    assert!(differ > 2000 / 4, "only {differ} of 2000 differ");
}

/// Largest change between neighbouring samples of `f` along the great
/// circle through `a` and `b` (orthonormal), from angle `from` to `to` in
/// steps of `step` radians.
fn largest_step(f: &dyn Fn(Vec3) -> Vec3, a: Vec3, b: Vec3, from: f32, to: f32, step: f32) -> f32 {
    let mut largest: f32 = 0.0;
    let at = |t: f32| a * t.cos() + b * t.sin();
    let mut previous = f(at(from));
    let mut t = from + step;
    while t <= to {
        let value = f(at(t));
        largest = largest.max((value - previous).abs().max_element());
        previous = value;
        t += step;
    }
    largest
}

#[test]
fn no_seam_at_the_poles_or_the_date_line() {
    const STEP: f32 = 1e-4;
    const WINDOW: f32 = 0.01;
    // The body's frame has its spin axis along +y; longitude +-180 degrees
    // is the -x half of the x-z plane.
    let paths = [
        ("north pole", Vec3::Z, Vec3::Y, std::f32::consts::FRAC_PI_2),
        ("south pole", Vec3::X, -Vec3::Y, std::f32::consts::FRAC_PI_2),
        (
            "date line on the equator",
            Vec3::Z,
            -Vec3::X,
            std::f32::consts::FRAC_PI_2,
        ),
        (
            "date line at 40 degrees",
            Vec3::new(0.0, 0.64, 0.77).normalize(),
            -Vec3::X,
            std::f32::consts::FRAC_PI_2,
        ),
    ];
    for generator in all_generators() {
        for footprint in [0.0, 500.0] {
            let albedo = |d: Vec3| generator.albedo_at(d, EARTH_RADIUS_M, footprint);
            let height = |d: Vec3| Vec3::splat(generator.height_at(d, EARTH_RADIUS_M, footprint));
            for (name, a, b, seam) in paths {
                let b = (b - a * a.dot(b)).normalize();
                for (what, f) in [
                    ("albedo", &albedo as &dyn Fn(Vec3) -> Vec3),
                    ("height", &height),
                ] {
                    let across = largest_step(f, a, b, seam - WINDOW, seam + WINDOW, STEP);
                    let elsewhere =
                        largest_step(f, a, b, seam - 40.0 * WINDOW, seam - 2.0 * WINDOW, STEP).max(
                            largest_step(f, a, b, seam + 2.0 * WINDOW, seam + 40.0 * WINDOW, STEP),
                        );
                    assert!(
                        across <= 3.0 * elsewhere + 1e-6,
                        "{:?} {what} jumps {across} across the {name}, at most {elsewhere} elsewhere",
                        generator.spec
                    );
                }
            }
        }
    }
}

#[test]
fn steps_are_bounded_by_the_finest_octave() {
    // A gradient-noise octave of f cycles per radius changes by at most
    // about 2.5 f per radian; over the fBm's normalisation that bounds a
    // 1e-4 rad step of the whole sum.
    const STEP: f32 = 1e-4;
    let bound: f32 = (0..MAX_OCTAVES)
        .map(|o| 2.5 * 2f32.powi(o as i32 + 1) * 0.5f32.powi(o as i32) * STEP)
        .sum::<f32>()
        / (2.0 - 0.5f32.powi(MAX_OCTAVES as i32 - 1));
    let f = |d: Vec3| Vec3::splat(fbm(d, 9, MAX_OCTAVES, 1.0, 0.0));
    let largest = largest_step(&f, Vec3::Z, Vec3::Y, 0.0, std::f32::consts::PI, STEP);
    assert!(largest <= bound, "step {largest} above the bound {bound}");
    assert!(largest > 0.0);
}

#[test]
fn the_sea_covers_the_share_asked_for() {
    let directions = random_directions(20_000, 3);
    for sea_level in [0.3, 0.7] {
        let generator = terran(sea_level);
        let under = directions
            .iter()
            .filter(|&&d| generator.height_at(d, EARTH_RADIUS_M, 0.0) < 0.0)
            .count() as f32
            / directions.len() as f32;
        assert!(
            (under - sea_level).abs() < 0.02,
            "{under} under the sea for sea_level {sea_level}"
        );
    }
}

#[test]
fn ice_lies_above_the_ice_caps_latitude_and_not_far_below() {
    let generator = terran(0.7);
    let ice_sine = 70f32.to_radians().sin();
    let mut above = 0;
    for d in random_directions(20_000, 4) {
        let albedo = generator.albedo_at(d, EARTH_RADIUS_M, 1e4);
        if d.y.abs() > ice_sine + ICE_EDGE_JITTER + 0.01 {
            assert!(
                (albedo - palette::ICE).abs().max_element() < 1e-6,
                "no ice at {d}: {albedo}"
            );
            above += 1;
        } else if d.y.abs() < ice_sine - ICE_EDGE_JITTER - 0.01 {
            assert!(albedo.x < 0.5, "ice at {d}: {albedo}");
        }
    }
    assert!(above > 100, "only {above} samples above the caps");
}

#[test]
fn maria_cover_the_share_asked_for_and_are_dark() {
    let generator = SurfaceGenerator::new(SurfaceSpec::Cratered {
        seed: 5,
        maria: 0.16,
        craters: 0.3,
    });
    let middle = (palette::MARIA.x + palette::HIGHLANDS.x) / 2.0;
    let radius_m = 1.7374e6;
    let directions = random_directions(20_000, 5);
    // Seen from far enough that craters and fine detail have faded.
    let albedos: Vec<Vec3> = directions
        .iter()
        .map(|&d| generator.albedo_at(d, radius_m, radius_m / 2.0))
        .collect();
    let dark: Vec<&Vec3> = albedos.iter().filter(|a| a.x < middle).collect();
    let share = dark.len() as f32 / albedos.len() as f32;
    assert!((share - 0.16).abs() < 0.02, "maria cover {share}");
    let mean = |set: &[&Vec3]| set.iter().map(|a| a.x).sum::<f32>() / set.len() as f32;
    let bright: Vec<&Vec3> = albedos.iter().filter(|a| a.x >= middle).collect();
    assert!(mean(&dark) < 0.7 * mean(&bright));
}

#[test]
fn craters_dent_the_ground() {
    let generator = SurfaceGenerator::new(SurfaceSpec::Cratered {
        seed: 5,
        maria: 0.16,
        craters: 0.3,
    });
    let none = SurfaceGenerator::new(SurfaceSpec::Cratered {
        seed: 5,
        maria: 0.16,
        craters: 0.0,
    });
    let radius_m = 1.7374e6;
    let depths: Vec<f32> = random_directions(5_000, 6)
        .iter()
        .map(|&d| generator.height_at(d, radius_m, 0.0) - none.height_at(d, radius_m, 0.0))
        .collect();
    let lowered = depths.iter().filter(|&&h| h < -100.0).count();
    assert!(lowered > 250, "only {lowered} of 5000 in craters");
}

#[test]
fn a_large_footprint_keeps_only_the_coarse_octaves() {
    let radius_m = EARTH_RADIUS_M;
    for d in random_directions(500, 7) {
        // Octaves 0..=3 have wavelengths of radius / 2 to radius / 16, at
        // least four pixels of radius / 64; octave 4 (radius / 32) is two
        // pixels, where the fading reaches zero.
        let far = fbm(d, 3, MAX_OCTAVES, radius_m, radius_m / 64.0);
        let coarse = fbm(d, 3, 4, radius_m, 0.0) * (2.0 - 0.5f32.powi(3))
            / (2.0 - 0.5f32.powi(MAX_OCTAVES as i32 - 1));
        assert!((far - coarse).abs() < 1e-6, "{far} vs {coarse}");
        let all = fbm(d, 3, MAX_OCTAVES, radius_m, 0.0);
        let near = fbm(d, 3, MAX_OCTAVES, radius_m, 1e-3);
        assert_eq!(all, near, "a millimetre footprint drops nothing");
    }
}

#[test]
fn fading_is_continuous_in_the_footprint() {
    let generator = terran(0.7);
    let d = Vec3::new(0.3, 0.2, 0.9).normalize();
    let mut footprint = 1.0f32;
    let mut previous = generator.albedo_at(d, EARTH_RADIUS_M, footprint);
    let mut previous_height = generator.height_at(d, EARTH_RADIUS_M, footprint);
    while footprint < 1e6 {
        footprint *= 1.001;
        let albedo = generator.albedo_at(d, EARTH_RADIUS_M, footprint);
        let height = generator.height_at(d, EARTH_RADIUS_M, footprint);
        assert!(
            (albedo - previous).abs().max_element() < 0.01,
            "albedo jumps at {footprint} m"
        );
        assert!(
            (height - previous_height).abs() < 20.0,
            "height jumps at {footprint} m"
        );
        previous = albedo;
        previous_height = height;
    }
}

#[test]
fn shares_are_measured_on_an_even_spiral() {
    let directions: Vec<Vec3> = (0..1000).map(|i| fibonacci_direction(i, 1000)).collect();
    let north = directions.iter().filter(|d| d.y > 0.0).count();
    assert_eq!(north, 500);
    assert!(directions.iter().all(|d| (d.length() - 1.0).abs() < 1e-5));
}

/// Cube face and texel coordinates of `d` by the major-axis table of the
/// Vulkan and WebGPU specifications (sc, tc over |ma|), which the bake's
/// faces must follow for the sampler to find them.
fn cube_coordinates(d: Vec3) -> (u32, f32, f32) {
    let a = d.abs();
    let (face, sc, tc, ma) = if a.x >= a.y && a.x >= a.z {
        if d.x > 0.0 {
            (0, -d.z, -d.y, a.x)
        } else {
            (1, d.z, -d.y, a.x)
        }
    } else if a.y >= a.z {
        if d.y > 0.0 {
            (2, d.x, d.z, a.y)
        } else {
            (3, d.x, -d.z, a.y)
        }
    } else if d.z > 0.0 {
        (4, d.x, -d.y, a.z)
    } else {
        (5, -d.x, -d.y, a.z)
    };
    (face, sc / ma, tc / ma)
}

#[test]
fn cube_faces_follow_the_samplers_layout() {
    for d in random_directions(5000, 8) {
        let (face, u, v) = cube_coordinates(d);
        let back = cube_direction(face, u, v);
        assert!(
            (back - d).length() < 1e-5,
            "{d} -> face {face} ({u}, {v}) -> {back}"
        );
    }
}

#[test]
fn anchors_place_the_nadir_in_every_octave() {
    let generator = terran(0.7);
    let camera = DVec3::new(0.3, 0.8, -0.52).normalize() * (f64::from(EARTH_RADIUS_M) + 2.0);
    let uniform = SurfaceUniform::new(Some(&generator), false, EARTH_RADIUS_M, camera, 64);
    assert_eq!(uniform.kind[..2], [1, 7]);
    assert_eq!(uniform.kind[2], 64);
    // 64, 32, 16 and 8 texels a side: every bake has `BAKE_LEVELS`.
    assert_eq!(uniform.kind[3], BAKE_LEVELS);
    let nadir = camera.normalize();
    assert!((f64::from(uniform.nadir[3]) - camera.length()).abs() < 1.0);
    for octave in 0..RELIEF_OCTAVES {
        let frequency = f64::from(BASE_FREQUENCY) * 2f64.powi(octave as i32);
        for axis in 0..3 {
            let fraction = f64::from(uniform.anchor_fraction[octave][axis]);
            assert!((0.0..=1.0).contains(&fraction));
            let lattice = f64::from(uniform.anchor_cell[octave][axis] as i32) + fraction;
            let expected = nadir[axis] * frequency;
            assert!(
                (lattice - expected).abs() < 1e-6,
                "octave {octave} axis {axis}: {lattice} vs {expected}"
            );
        }
    }
    assert_eq!(
        SurfaceUniform::new(None, false, EARTH_RADIUS_M, camera, 64).kind[0],
        0,
        "no generator paints the flat albedo"
    );
}

#[test]
fn the_bake_follows_the_size_on_screen() {
    assert_eq!(bake_texels(0.0), MIN_BAKE_TEXELS);
    assert_eq!(bake_texels(f64::NAN), MIN_BAKE_TEXELS);
    assert_eq!(bake_texels(f64::INFINITY), MAX_BAKE_TEXELS);
    assert_eq!(bake_texels(100.0), 128);
    assert_eq!(bake_texels(1e5), MAX_BAKE_TEXELS);
    let mut previous = 0;
    for radius_px in (0..400).map(f64::from) {
        let texels = bake_texels(radius_px);
        assert!(texels.is_power_of_two() && texels >= previous);
        previous = texels;
    }
}

#[test]
fn detail_rises_as_the_footprint_shrinks() {
    // Each quartering of the footprint from continents to a metre brings in
    // relief in proportion to it: the hills' slope times the new octaves'
    // wavelengths.
    for generator in all_generators() {
        let directions = random_directions(400, 9);
        let mut footprint = 1e5f32;
        while footprint >= 1.0 {
            let change: f32 = directions
                .iter()
                .map(|&d| {
                    let coarse = generator.height_at(d, EARTH_RADIUS_M, footprint);
                    let fine = generator.height_at(d, EARTH_RADIUS_M, footprint / 4.0);
                    (fine - coarse).powi(2)
                })
                .sum::<f32>()
                / directions.len() as f32;
            let rms = change.sqrt();
            // Past about ten kilometres the hills stop growing with their
            // wavelength (`MAX_HILL_M`), and the large-scale fields are
            // gentle.
            let share = if footprint <= 1e4 { 3e-3 } else { 3e-4 };
            assert!(
                rms > share * footprint,
                "{:?}: {rms} m more relief from {footprint} m to a quarter of it",
                generator.spec
            );
            footprint /= 4.0;
        }
    }
}

#[test]
fn the_ground_keeps_its_tone_as_the_camera_comes_down() {
    // Past the generators' own detail, each quartering of the footprint
    // brings in two octaves of the tone: brightness that varies as much at
    // a metre as at a hundred. The sea keeps its colour.
    let moon = 1.7374e6f32;
    for generator in all_generators() {
        let directions = random_directions(400, 10);
        let land: Vec<Vec3> = directions
            .into_iter()
            .filter(|&d| generator.height_at(d, moon, 1e3) > 200.0 || generator.kind() != 1)
            .collect();
        assert!(land.len() > 50, "{:?}: too little land", generator.spec);
        // From where the first of the tone's octaves starts to show.
        let first_m = moon / (BASE_FREQUENCY * (MAX_OCTAVES as f32).exp2());
        let mut footprint = first_m / 2.0;
        while footprint >= first_m / 64.0 {
            let change = land
                .iter()
                .map(|&d| {
                    let coarse = generator.albedo_at(d, moon, footprint);
                    let fine = generator.albedo_at(d, moon, footprint / 4.0);
                    ((fine - coarse) / coarse.max(Vec3::splat(1e-3))).length_squared()
                })
                .sum::<f32>()
                / land.len() as f32;
            let rms = change.sqrt();
            assert!(
                rms > 0.4 * TONE_CONTRAST,
                "{:?}: the albedo changes by {rms} from {footprint} m to a quarter of it",
                generator.spec
            );
            assert!(
                rms < 1.2 * TONE_CONTRAST,
                "{:?}: the albedo changes by {rms} from {footprint} m to a quarter of it",
                generator.spec
            );
            footprint /= 4.0;
        }
    }
    let terran = all_generators()[0];
    let sea: Vec<Vec3> = random_directions(400, 11)
        .into_iter()
        .filter(|&d| terran.height_at(d, moon, 1e3) < -2000.0)
        .collect();
    assert!(sea.len() > 50, "too little deep sea");
    for d in sea {
        assert_eq!(
            terran.albedo_at(d, moon, 1.0),
            terran.albedo_at(d, moon, 1e3)
        );
    }
}

#[test]
fn craters_pit_every_level_alike() {
    // Each level is the same crater field on a lattice four times finer,
    // so the share of ground in a bowl is the same from 200 km craters to
    // 20 cm ones, wherever on the lattice (the ground shader's cells are
    // far from the origin).
    let craters = 0.3;
    let shares: Vec<f32> = (0..CRATER_LEVELS)
        .map(|level| {
            let offset = crater_offset(7, level);
            let mut hash = 0x1234_5678u32 ^ level;
            let mut next = move || {
                hash ^= hash << 13;
                hash ^= hash >> 17;
                hash ^= hash << 5;
                hash
            };
            let samples = 20_000;
            (0..samples)
                .filter(|_| {
                    let cell = UVec3::new(next(), next(), next());
                    let f =
                        Vec3::new(next() as f32, next() as f32, next() as f32) / u32::MAX as f32;
                    crater_cells(cell, f.min(Vec3::splat(0.999_999)), offset, craters).0 < 0.0
                })
                .count() as f32
                / samples as f32
        })
        .collect();
    // About the share of cells cratered times a ball's volume.
    assert!((0.02..0.1).contains(&shares[0]), "{shares:?} in a bowl");
    for (level, share) in shares.iter().enumerate() {
        assert!(
            (share / shares[0] - 1.0).abs() < 0.15,
            "level {level}: {share} of the ground in a bowl, level 0 {}",
            shares[0]
        );
    }
    // Fresh rims brighten the small craters more.
    assert!(crater_freshness(0) < crater_freshness(4));
    assert_eq!(crater_freshness(CRATER_LEVELS - 1), 1.0);
    // The finest level's depth follows its cells, the coarsest is capped.
    assert!(crater_depth_m(0.2) < 0.03);
    assert_eq!(crater_depth_m(2e5), 4000.0);
}

fn any_direction() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        (-1e3f32..1e3, -1e3f32..1e3, -1e3f32..1e3).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
        Just(Vec3::ZERO),
        Just(Vec3::splat(f32::NAN)),
        Just(Vec3::new(f32::INFINITY, 0.0, 0.0)),
        Just(Vec3::splat(1e-30)),
        Just(Vec3::splat(1e30)),
    ]
}

proptest! {
    #[test]
    fn outputs_are_finite_and_albedo_lies_in_0_1(
        d in any_direction(),
        footprint in prop_oneof![Just(0.0f32), 0.0f32..1e7, Just(f32::INFINITY)],
        which in 0usize..4,
    ) {
        let generator = all_generators()[which];
        let albedo = generator.albedo_at(d, EARTH_RADIUS_M, footprint);
        prop_assert!(albedo.is_finite() && albedo.cmpge(Vec3::ZERO).all() && albedo.cmple(Vec3::ONE).all(), "{albedo}");
        prop_assert!(generator.height_at(d, EARTH_RADIUS_M, footprint).is_finite());
        let scaled = generator.albedo_at(d * 3.0, EARTH_RADIUS_M, footprint);
        // Finer than 2^16 cells a radius (the tone's octaves), an f32
        // direction does not resolve the lattice, and its length's
        // rounding moves it.
        let resolved = footprint >= EARTH_RADIUS_M / 65536.0;
        if d.length() > 1e-3 && d.length() < 1e3 && resolved {
            prop_assert!((scaled - albedo).abs().max_element() < 1e-5, "length changes the colour");
        }
    }
}
