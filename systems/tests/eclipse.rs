//! `visible_fraction` against a direct integral over the star's disc: rings
//! round the star's centre, weighted by their solid angle, each covered
//! over the azimuths where some occluder's cap reaches it; and the vertex
//! colours in an eclipse against the reference with the same occlusion at
//! every point of its integral.

use glam::{DVec3, Vec3};
use orrery_systems::atmosphere::accuracy::{
    ErrorStats, eclipsed_errors, eclipsed_views, standard_views,
};
use orrery_systems::atmosphere::{
    Atmosphere, InstructionSet, MultipleScatteringTable, Occlusion, OpticalDepthTable, Scattering,
    scatter_all_orders_many, scatter_eclipsed_many, scatter_many, visible_fraction_many,
};
use orrery_systems::eclipse::{Occluder, may_shadow, visible_fraction};

/// Haversine, sin^2(x / 2): angular distances by it keep their digits at
/// microradians, where cosines round to 1.
fn hav(x: f64) -> f64 {
    (0.5 * x).sin().powi(2)
}

/// A disc on the sky seen from the origin with the star along +z: angular
/// radius, angle from the star's centre and azimuth round it, radians.
#[derive(Clone, Copy, Debug)]
struct SkyDisc {
    radius: f64,
    from_star: f64,
    azimuth: f64,
}

/// The visible share of a star of angular radius `star` past `discs`, by
/// `rings` rings across the disc.
fn integrated_fraction(star: f64, discs: &[SkyDisc], rings: usize) -> f64 {
    let (mut seen, mut total) = (0.0, 0.0);
    let mut covered = Vec::new();
    for i in 0..rings {
        let theta = star * (i as f64 + 0.5) / rings as f64;
        let weight = theta.sin();
        covered.clear();
        for d in discs {
            // hav(distance) = hav(theta - c) + sin(theta) sin(c) hav(dphi)
            let k = (hav(d.radius) - hav(theta - d.from_star)) / (theta.sin() * d.from_star.sin());
            if k >= 1.0 || (d.from_star == 0.0 && theta < d.radius) {
                covered.push((-4.0, 4.0));
            } else if k > 0.0 {
                let half = 2.0 * k.sqrt().asin();
                covered.push((d.azimuth - half, d.azimuth + half));
            }
        }
        seen += weight * (1.0 - covered_turn(&covered));
        total += weight;
    }
    seen / total
}

/// The share of a full turn that a union of azimuth intervals (radians)
/// covers: each cut where it wraps past a turn, then merged in order.
fn covered_turn(intervals: &[(f64, f64)]) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut pieces = Vec::new();
    for &(lo, hi) in intervals {
        if hi - lo >= tau {
            return 1.0;
        }
        let start = lo.rem_euclid(tau);
        let end = start + (hi - lo);
        if end > tau {
            pieces.push((start, tau));
            pieces.push((0.0, end - tau));
        } else {
            pieces.push((start, end));
        }
    }
    pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut total, mut reach) = (0.0, 0.0f64);
    for (lo, hi) in pieces {
        let from = lo.max(reach);
        if hi > from {
            total += hi - from;
        }
        reach = reach.max(hi);
    }
    total / tau
}

/// The same sky in world space: the point at the origin, the star
/// `star_distance` away along +z, each disc's sphere at its own distance.
fn world(star: f64, star_distance: f64, discs: &[(SkyDisc, f64)]) -> (DVec3, f64, Vec<Occluder>) {
    let occluders = discs
        .iter()
        .map(|(d, distance)| {
            let direction = DVec3::new(
                d.from_star.sin() * d.azimuth.cos(),
                d.from_star.sin() * d.azimuth.sin(),
                d.from_star.cos(),
            );
            Occluder {
                centre: direction * *distance,
                radius: distance * d.radius.sin(),
            }
        })
        .collect();
    (
        DVec3::Z * star_distance,
        star_distance * star.sin(),
        occluders,
    )
}

/// A small deterministic generator, uniform in [0, 1).
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Log-uniform in [lo, hi].
    fn log_between(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.next()).exp()
    }
}

/// Angular radii from a distant star seen past a small moon to the Sun seen
/// from Venus (0.0064 rad) and Saturn seen from Titan (0.048 rad), and a
/// star close enough to be 0.2 rad wide.
fn random_disc(random: &mut Random, star: f64) -> SkyDisc {
    let radius = random.log_between(1e-4, 0.3);
    SkyDisc {
        radius,
        from_star: (star + radius) * 1.2 * random.next(),
        azimuth: std::f64::consts::TAU * random.next(),
    }
}

#[test]
fn one_occluder_hides_what_the_integral_over_the_disc_says() {
    let mut random = Random(17);
    let mut worst = 0.0f64;
    for _ in 0..300 {
        let star = random.log_between(1e-5, 0.2);
        let disc = random_disc(&mut random, star);
        let star_distance = 1.5e11;
        let (star_centre, star_radius, occluders) =
            world(star, star_distance, &[(disc, 4e8 * (1.0 + random.next()))]);
        let fraction = visible_fraction(DVec3::ZERO, star_centre, star_radius, &occluders);
        let integral = integrated_fraction(star, &[disc], 4000);
        worst = worst.max((fraction - integral).abs());
        assert!(
            (fraction - integral).abs() < 1e-5,
            "star {star:.3e} rad, {disc:?}: {fraction} against {integral}"
        );
    }
    println!("worst difference, one occluder: {worst:.2e}");
}

#[test]
fn apart_on_the_star_two_occluders_are_exact_and_overlapping_close() {
    let mut random = Random(5);
    let (mut apart, mut overlapping) = (0, 0);
    for _ in 0..300 {
        let star = random.log_between(1e-4, 0.05);
        let discs = [
            random_disc(&mut random, star),
            random_disc(&mut random, star),
        ];
        let (star_centre, star_radius, occluders) =
            world(star, 1.5e11, &[(discs[0], 3e8), (discs[1], 9e8)]);
        let fraction = visible_fraction(DVec3::ZERO, star_centre, star_radius, &occluders);
        let integral = integrated_fraction(star, &discs, 2000);
        let between = occluders[0]
            .centre
            .normalize()
            .angle_between(occluders[1].centre.normalize());
        let tolerance = if between < discs[0].radius + discs[1].radius {
            overlapping += 1;
            0.005
        } else {
            apart += 1;
            1e-4
        };
        assert!(
            (fraction - integral).abs() < tolerance,
            "star {star:.3e} rad, {discs:?}: {fraction} against {integral}"
        );
    }
    assert!(
        apart > 30 && overlapping > 30,
        "{apart} apart, {overlapping} overlapping"
    );
}

#[test]
fn tangent_discs_hide_nothing_and_a_covering_disc_everything() {
    let star = 4.65e-3;
    let tangent = SkyDisc {
        radius: 4.5e-3,
        from_star: 4.65e-3 + 4.5e-3,
        azimuth: 1.0,
    };
    let (star_centre, star_radius, occluders) = world(star, 1.5e11, &[(tangent, 3.8e8)]);
    let fraction = visible_fraction(DVec3::ZERO, star_centre, star_radius, &occluders);
    assert!((fraction - 1.0).abs() < 1e-9, "{fraction}");
    // Internally tangent: the occluder's disc just holds the star's.
    let holding = SkyDisc {
        radius: 5e-3,
        from_star: 5e-3 - 4.65e-3,
        azimuth: 2.0,
    };
    let (star_centre, star_radius, occluders) = world(star, 1.5e11, &[(holding, 3.8e8)]);
    let fraction = visible_fraction(DVec3::ZERO, star_centre, star_radius, &occluders);
    assert!(fraction.abs() < 1e-9, "{fraction}");
    // Half the disc: an occluder so large its edge is straight across the star.
    let wall = SkyDisc {
        radius: 0.4,
        from_star: 0.4,
        azimuth: 0.0,
    };
    let (star_centre, star_radius, occluders) = world(1e-5, 1.5e11, &[(wall, 1e6)]);
    let fraction = visible_fraction(DVec3::ZERO, star_centre, star_radius, &occluders);
    assert!((fraction - 0.5).abs() < 1e-4, "{fraction}");
}

#[test]
fn inside_an_occluder_nothing_is_seen_and_behind_the_star_nothing_hides() {
    let sun = DVec3::new(1.5e11, 0.0, 0.0);
    let earth = Occluder {
        centre: DVec3::ZERO,
        radius: 6.371e6,
    };
    let underground = DVec3::new(1e6, 2e6, -3e6);
    assert_eq!(visible_fraction(underground, sun, 6.957e8, &[earth]), 0.0);
    // A sphere beyond the star, in line with it.
    let beyond = Occluder {
        centre: sun * 2.0,
        radius: 7e9,
    };
    assert_eq!(visible_fraction(DVec3::ZERO, sun, 6.957e8, &[beyond]), 1.0);
}

#[test]
fn degenerate_input_gives_a_share_and_no_panic() {
    let sun = DVec3::new(1.5e11, 0.0, 0.0);
    let moon = Occluder {
        centre: DVec3::new(3.8e8, 0.0, 0.0),
        radius: 1.7374e6,
    };
    let nan = f64::NAN;
    let cases = [
        (DVec3::ZERO, sun, 0.0, vec![moon]),
        (
            DVec3::ZERO,
            sun,
            6.957e8,
            vec![Occluder {
                radius: 0.0,
                ..moon
            }],
        ),
        (sun, sun, 6.957e8, vec![moon]),
        (DVec3::splat(nan), sun, 6.957e8, vec![moon]),
        (DVec3::ZERO, DVec3::splat(nan), 6.957e8, vec![moon]),
        (DVec3::ZERO, sun, nan, vec![moon]),
        (
            DVec3::ZERO,
            sun,
            6.957e8,
            vec![Occluder {
                radius: nan,
                ..moon
            }],
        ),
        (
            DVec3::ZERO,
            sun,
            6.957e8,
            vec![Occluder {
                centre: DVec3::splat(nan),
                ..moon
            }],
        ),
        (DVec3::ZERO, sun, -1.0, vec![moon]),
        (DVec3::ZERO, sun, f64::INFINITY, vec![moon]),
        (DVec3::ZERO, DVec3::ZERO, 0.0, vec![]),
    ];
    for (point, star, radius, occluders) in cases {
        let fraction = visible_fraction(point, star, radius, &occluders);
        assert!(
            (0.0..=1.0).contains(&fraction),
            "{point} {star} {radius}: {fraction}"
        );
    }
    // A point star straight behind the Moon's centre is hidden; beside it, not.
    assert_eq!(visible_fraction(DVec3::ZERO, sun, 0.0, &[moon]), 0.0);
    let aside = Occluder {
        centre: DVec3::new(3.8e8, 1e7, 0.0),
        ..moon
    };
    assert_eq!(visible_fraction(DVec3::ZERO, sun, 0.0, &[aside]), 1.0);
}

#[test]
fn the_broad_phase_keeps_every_occluder_that_hides_something() {
    let mut random = Random(99);
    let sun = DVec3::ZERO;
    let sun_radius = 6.957e8;
    for _ in 0..2000 {
        // A moon near a planet, both near 1 AU, in every arrangement.
        let planet = Occluder {
            centre: DVec3::new(1.496e11, 0.0, 0.0),
            radius: 6.371e6 * random.log_between(0.1, 10.0),
        };
        let offset = DVec3::new(
            random.next() - 0.5,
            random.next() - 0.5,
            random.next() - 0.5,
        ) * 2.0;
        let moon = Occluder {
            centre: planet.centre + offset.normalize_or(DVec3::X) * random.log_between(1e7, 1e9),
            radius: 1.7374e6 * random.log_between(0.1, 10.0),
        };
        let kept = may_shadow(planet, moon, sun, sun_radius);
        // Points of the planet's surface the exact test can see shadowed.
        for k in 0..64 {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / 64.0;
            let phi = 2.399963 * k as f64;
            let ring = (1.0 - z * z).sqrt();
            let point = planet.centre
                + DVec3::new(ring * phi.cos(), ring * phi.sin(), z) * planet.radius * 1.0001;
            let fraction = visible_fraction(point, sun, sun_radius, &[moon]);
            assert!(
                kept || fraction == 1.0,
                "{planet:?} {moon:?}: dropped, yet {fraction} seen at {point}"
            );
        }
    }
}

/// The Sun, 1 AU from an Earth at the origin, toward `to_light`, with the
/// Moon `offset_m` off the line from `ground` (a point on the Earth's
/// surface, body frame) to the Sun: over `ground` at 0, its penumbra's edge
/// about 3,600 km out.
fn moon_over(ground: Vec3, to_light: Vec3, offset_m: f64) -> Occlusion {
    let light = to_light.as_dvec3().normalize();
    let across = light.any_orthonormal_pair().0;
    Occlusion {
        star_centre: light * 1.496e11,
        star_radius: 6.957e8,
        occluders: vec![Occluder {
            centre: ground.as_dvec3() + light * 3.7e8 + across * offset_m,
            radius: 1.7374e6,
        }],
    }
}

/// Inside the Moon's penumbra and at its edge the colours meet the
/// single-scattering targets from 16 samples on (median 1 %, 99th
/// percentile 5 %) against the reference eclipsed point by point. In
/// totality, where the nodes leave out the umbra but the penumbra's light
/// rises steeply beside it, the targets hold at 64 samples (16 give a 99th
/// percentile of 7 %, on the views from the ground and low down).
#[test]
fn eclipsed_colours_meet_the_single_scattering_targets() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let mut failed = Vec::new();
    for (offset_m, samples) in [(0.0, 64), (2.0e6, 16), (3.4e6, 16)] {
        let views = eclipsed_views(&atmosphere, standard_views(&atmosphere, 40), |view| {
            let ground = view.camera.normalize() * atmosphere.planet_radius;
            moon_over(ground, view.to_light, offset_m)
        });
        let (median, p99) = if samples == 64 {
            (0.003, 0.01)
        } else {
            (0.01, 0.05)
        };
        let stats = ErrorStats::of(eclipsed_errors(&atmosphere, &table, samples, &views));
        println!("Moon {offset_m:.1e} m off the axis, {samples} samples: {stats:?}");
        assert!(stats.vertices > 300, "{stats:?}");
        if stats.median > median || stats.p99 > p99 {
            failed.push((offset_m, samples, stats));
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

/// The Moon's umbra darkens the sky it covers: overhead in totality the
/// in-scatter falls to a small share of the uneclipsed sky's, by the
/// reference as by the vertex colours.
#[test]
fn the_umbra_darkens_the_sky_overhead() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let ground = Vec3::new(0.0, 0.0, atmosphere.planet_radius + 2.0);
    let to_light = Vec3::new(0.3, 0.1, 1.0).normalize();
    let zenith = [Vec3::new(0.0, 0.0, atmosphere.top_radius)];
    let occlusion = moon_over(ground, to_light, 0.0);
    let (mut clear, mut total) = ([Scattering::NONE], [Scattering::NONE]);
    scatter_many(
        &atmosphere,
        &table,
        ground,
        to_light,
        16,
        &zenith,
        &mut clear,
    );
    scatter_eclipsed_many(
        &atmosphere,
        &table,
        None,
        ground,
        to_light,
        16,
        &occlusion,
        &zenith,
        &mut total,
    );
    let share = total[0].rayleigh / clear[0].rayleigh;
    assert!(share.max_element() < 0.05, "{share}");
    assert_eq!(total[0].transmittance, clear[0].transmittance);
}

/// The lanes' share of the star, through the stereographic plane in f32,
/// against the exact f64 share, over points round the Earth in the Moon's
/// shadow and round Titan in Saturn's.
#[test]
fn visible_fraction_many_matches_the_exact_share() {
    let cases = [
        // Earth and Moon: body radius, Sun distance, occluder distance and radius
        (6.371e6, 1.496e11, 3.7e8, 1.7374e6),
        // Titan behind Saturn
        (2.575e6, 1.43e12, 1.22e9, 5.8232e7),
    ];
    let mut random = Random(3);
    for (radius, sun_distance, distance, occluder_radius) in cases {
        let to_sun = DVec3::new(0.6, 0.0, 0.8);
        let across = DVec3::Y;
        // The occluder's edge over the body's centre: the middle of the
        // penumbra.
        let occlusion = Occlusion {
            star_centre: to_sun * sun_distance,
            star_radius: 6.957e8,
            occluders: vec![Occluder {
                centre: to_sun * distance + across * occluder_radius,
                radius: occluder_radius,
            }],
        };
        let points: Vec<Vec3> = (0..4000)
            .map(|_| {
                let direction = DVec3::new(
                    random.next() - 0.5,
                    random.next() - 0.5,
                    random.next() - 0.5,
                );
                (direction.normalize() * radius * (1.0 + 0.1 * random.next())).as_vec3()
            })
            .collect();
        let mut fast = vec![-1.0; points.len()];
        visible_fraction_many(&occlusion, &points, &mut fast);
        let mut partial = 0;
        for (point, fast) in points.iter().zip(&fast) {
            let exact = occlusion.visible_fraction(point.as_dvec3());
            partial += (exact > 0.0 && exact < 1.0) as usize;
            assert!(
                (f64::from(*fast) - exact).abs() < 2e-4,
                "at {point}: {fast} against {exact}"
            );
        }
        assert!(partial > 200, "only {partial} points in the penumbra");
    }
}

/// In an eclipse a vertex's colour is the same to the bit alone or in any
/// batch, with every order as with one; without occluders it is the
/// uneclipsed colour to the bit; and the instruction sets agree to within
/// rounding.
#[test]
fn eclipsed_colours_are_the_same_alone_in_a_batch_and_on_every_instruction_set() {
    let atmosphere = Atmosphere::earth();
    let table = OpticalDepthTable::new(&atmosphere).unwrap();
    let ms = MultipleScatteringTable::new(&atmosphere, Vec3::splat(0.1)).unwrap();
    let camera = Vec3::new(0.0, 0.0, atmosphere.planet_radius + 1.0e6);
    let to_light = Vec3::new(0.2, 0.3, 0.9).normalize();
    let vertices: Vec<Vec3> = (0..613)
        .map(|i| {
            let (theta, z) = (i as f32 * 2.399_963, 0.2 + 0.8 * (i as f32 + 0.5) / 613.0);
            let s = (1.0 - z * z).sqrt();
            let radius = if i % 2 == 0 {
                atmosphere.planet_radius
            } else {
                atmosphere.top_radius
            };
            Vec3::new(s * theta.cos(), s * theta.sin(), z) * radius
        })
        .collect();
    // The Moon's penumbra's edge across the cap the camera sees.
    let occlusion = moon_over(
        Vec3::new(0.0, 0.0, atmosphere.planet_radius),
        to_light,
        1.5e6,
    );
    let none = Occlusion {
        occluders: Vec::new(),
        ..occlusion.clone()
    };
    for ms in [None, Some(&ms)] {
        let colours = |occlusion: &Occlusion, vertices: &[Vec3]| {
            let mut out = vec![Scattering::NONE; vertices.len()];
            scatter_eclipsed_many(
                &atmosphere,
                &table,
                ms,
                camera,
                to_light,
                16,
                occlusion,
                vertices,
                &mut out,
            );
            out
        };
        let mut plain = vec![Scattering::NONE; vertices.len()];
        match ms {
            Some(ms) => scatter_all_orders_many(
                &atmosphere,
                &table,
                ms,
                camera,
                to_light,
                16,
                &vertices,
                &mut plain,
            ),
            None => scatter_many(
                &atmosphere,
                &table,
                camera,
                to_light,
                16,
                &vertices,
                &mut plain,
            ),
        }
        assert_eq!(colours(&none, &vertices), plain);
        let mut portable = Vec::new();
        for set in InstructionSet::supported() {
            let out = set.limit(|| {
                let out = colours(&occlusion, &vertices);
                for (vertex, many) in vertices.iter().zip(&out) {
                    assert_eq!(
                        colours(&occlusion, &[*vertex])[0],
                        *many,
                        "{set:?} at {vertex}"
                    );
                }
                out
            });
            if set == InstructionSet::Portable {
                portable = out;
                continue;
            }
            for (fast, plain) in out.iter().zip(&portable) {
                for (fast, plain) in [fast.rayleigh, fast.mie, fast.multiple].into_iter().zip([
                    plain.rayleigh,
                    plain.mie,
                    plain.multiple,
                ]) {
                    let difference = (fast - plain).abs().max_element();
                    assert!(
                        difference <= 1e-4 * plain.abs().max_element() + 1e-12,
                        "{set:?}: {fast} and {plain}"
                    );
                }
            }
        }
    }
}
