//! The eclipse search against eclipses worked out by hand from the orbital
//! elements of small test scenes, against a brute-force sampling of the
//! default scene, and for its speed.

use std::f64::consts::{PI, TAU};
use std::path::PathBuf;
use std::time::Instant;

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use orrery_systems::body::{Radius, Spin};
use orrery_systems::camera::local_axes;
use orrery_systems::eclipse::{
    EclipseEvent, EclipseKind, Ephemeris, Occluder, find_eclipses, may_shadow, visible_fraction,
};
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;

const DAY_S: f64 = 86_400.0;
const YEAR_S: f64 = 365.25 * DAY_S;

// The test system: a Sun-like star, an Earth-like planet and a moon a little
// larger than ours, so that its umbra reaches the planet. Every orbit is
// circular.
const STAR_RADIUS_M: f64 = 7.0e8;
const PLANET_RADIUS_M: f64 = 6.4e6;
const PLANET_ORBIT_M: f64 = 1.5e11;
const PLANET_PERIOD_D: f64 = 365.25;
const PLANET_SPIN_H: f64 = 24.0;
const MOON_RADIUS_M: f64 = 1.9e6;
const MOON_ORBIT_M: f64 = 3.8e8;
const MOON_PERIOD_D: f64 = 27.3;

/// The test system's scene, with the planet's mean anomaly at the epoch and
/// the moon's inclination and mean anomaly, degrees.
fn two_body_scene(planet_phase_deg: f64, moon_inclination_deg: f64, moon_phase_deg: f64) -> String {
    format!(
        "(
    distance_scale: 1.0,
    bodies: [
        (name: \"Star\", radius_m: {STAR_RADIUS_M:?},
         star: Some((temperature_k: 5772.0, luminosity_suns: 1.0))),
        (name: \"Planet\", parent: Some(\"Star\"), radius_m: {PLANET_RADIUS_M:?},
         orbit: Some((semi_major_axis_m: {PLANET_ORBIT_M:?}, period_days: {PLANET_PERIOD_D:?},
                      phase_deg: {planet_phase_deg:?})),
         spin: Some((period_hours: {PLANET_SPIN_H:?}))),
        (name: \"Moon\", parent: Some(\"Planet\"), radius_m: {MOON_RADIUS_M:?},
         orbit: Some((semi_major_axis_m: {MOON_ORBIT_M:?}, period_days: {MOON_PERIOD_D:?},
                      inclination_deg: {moon_inclination_deg:?}, phase_deg: {moon_phase_deg:?}))),
    ],
)"
    )
}

struct World3 {
    sim: Simulation,
    ephemeris: Ephemeris,
}

impl World3 {
    fn new(scene: &Scene) -> Self {
        let sim = Simulation::new(scene, 0);
        let ephemeris = Ephemeris::from_world(&sim.world);
        Self { sim, ephemeris }
    }

    fn parse(text: &str) -> Self {
        Self::new(&Scene::parse(text, "test scene").unwrap())
    }

    fn body(&mut self, name: &str) -> Entity {
        self.sim.body_named(name).unwrap()
    }

    fn radius(&self, body: Entity) -> f64 {
        self.sim.world.get::<Radius>(body).unwrap().0
    }

    fn eclipses(&mut self, focus: &str, from_s: f64, span_s: f64) -> Vec<EclipseEvent> {
        let focus = self.body(focus);
        find_eclipses(&self.ephemeris, focus, from_s, span_s, usize::MAX)
    }
}

fn synodic_period_s() -> f64 {
    DAY_S / (1.0 / MOON_PERIOD_D - 1.0 / PLANET_PERIOD_D)
}

/// The classical eclipse limit: the elongation, seen from the centre of an
/// observing body of radius `observer_m`, at which the occluder's disc first
/// touches the star's somewhere on the observer's surface. It is the sum of
/// the two semi-diameters and the difference of the two parallaxes, in
/// small angles; the terms left out are of third order, under 1e-3 of it
/// here.
fn eclipse_limit_rad(
    star_distance_m: f64,
    occluder_m: f64,
    occluder_distance_m: f64,
    observer_m: f64,
) -> f64 {
    STAR_RADIUS_M / star_distance_m
        + occluder_m / occluder_distance_m
        + observer_m / occluder_distance_m
        - observer_m / star_distance_m
}

/// Relative error allowed between the hand-worked contacts and the search:
/// the small-angle limit's neglected terms, with room.
const LIMIT_TOLERANCE: f64 = 1e-3;

#[test]
fn the_moons_shadow_crosses_the_planet_at_every_new_moon() {
    // Both at mean anomaly 0: full moon at the epoch, new moon half a
    // synodic month later.
    let mut w = World3::parse(&two_body_scene(0.0, 0.0, 0.0));
    let synodic = synodic_period_s();
    let events = w.eclipses("Planet", 0.0, 3.0 * synodic);
    let (star, moon) = (w.body("Star"), w.body("Moon"));
    assert_eq!(events.len(), 3, "{events:#?}");

    // From the planet's centre the moon's elongation from the star changes
    // at the synodic rate, 2 pi / P_syn; the penumbra touches the ground
    // while it is under the eclipse limit.
    let limit = eclipse_limit_rad(PLANET_ORBIT_M, MOON_RADIUS_M, MOON_ORBIT_M, PLANET_RADIUS_M);
    let half_duration_s = limit / TAU * synodic;
    // At greatest eclipse the sub-star point is under the axis: the star
    // is 1 planet radius nearer than the planet's centre, as is the moon.
    let star_angle = (STAR_RADIUS_M / (PLANET_ORBIT_M - PLANET_RADIUS_M)).asin();
    let moon_angle = (MOON_RADIUS_M / (MOON_ORBIT_M - PLANET_RADIUS_M)).asin();
    assert!(moon_angle > star_angle, "the test moon must cover the star");
    for (k, event) in events.iter().enumerate() {
        let greatest_s = (k as f64 + 0.5) * synodic;
        assert_eq!((event.star, event.occluder), (star, moon));
        assert!(
            (event.greatest_s - greatest_s).abs() < 1.0,
            "eclipse {k}: greatest at {} s, new moon at {greatest_s} s",
            event.greatest_s
        );
        println!(
            "eclipse {k}: greatest {:+.3} s, contacts {:+.1} s and {:+.1} s from the hand-worked times",
            event.greatest_s - greatest_s,
            event.start_s - (greatest_s - half_duration_s),
            event.end_s - (greatest_s + half_duration_s)
        );
        for (contact, expected) in [
            (event.start_s, greatest_s - half_duration_s),
            (event.end_s, greatest_s + half_duration_s),
        ] {
            assert!(
                (contact - expected).abs() < LIMIT_TOLERANCE * half_duration_s,
                "eclipse {k}: contact at {contact} s, by hand {expected} s ({} s apart)",
                contact - expected
            );
        }
        assert_eq!(event.kind, EclipseKind::Total);
        assert!(
            (event.magnitude - moon_angle / star_angle).abs() < 1e-6,
            "magnitude {} against {}",
            event.magnitude,
            moon_angle / star_angle
        );

        // The ground point is under the star: on the equator (the orbits
        // lie in it), at the longitude the spin has carried there.
        let ground = event.ground;
        assert!(ground.central);
        assert!(ground.latitude_rad.abs() < 1e-9, "{ground:?}");
        assert!(
            (ground.star_elevation_rad - PI / 2.0).abs() < 1e-6,
            "{ground:?}"
        );
        let planet_angle = TAU * greatest_s / (PLANET_PERIOD_D * DAY_S);
        // The planet sits at (cos, 0, -sin) of that angle; the star lies the
        // other way, and the body frame has turned by the spin angle.
        let star_longitude = (-planet_angle.cos()).atan2(planet_angle.sin());
        let spin_angle = TAU * (greatest_s / (PLANET_SPIN_H * 3_600.0)).fract();
        let expected = (star_longitude - spin_angle).rem_euclid(TAU);
        let difference = (ground.longitude_rad - expected).rem_euclid(TAU);
        let difference = difference.min(TAU - difference);
        // A second of spin is 7e-5 rad.
        assert!(
            difference < 1e-4,
            "longitude {} against {expected}",
            ground.longitude_rad
        );
    }
}

#[test]
fn the_moon_passes_through_the_planets_shadow_at_every_full_moon() {
    let mut w = World3::parse(&two_body_scene(0.0, 0.0, 0.0));
    let synodic = synodic_period_s();
    // Full moon falls at the epoch: that eclipse is under way at the start
    // of the search and so not among those found.
    let events = w.eclipses("Moon", 0.0, 2.5 * synodic);
    let (star, planet) = (w.body("Star"), w.body("Planet"));
    assert_eq!(events.len(), 2, "{events:#?}");

    // From the moon, at distance A + a from the star, the planet's
    // elongation from the star is the moon's synodic angle times
    // A / (A + a).
    let star_distance = PLANET_ORBIT_M + MOON_ORBIT_M;
    let limit = eclipse_limit_rad(star_distance, PLANET_RADIUS_M, MOON_ORBIT_M, MOON_RADIUS_M);
    let rate = TAU / synodic * PLANET_ORBIT_M / star_distance;
    let half_duration_s = limit / rate;
    let star_angle = (STAR_RADIUS_M / (star_distance - MOON_RADIUS_M)).asin();
    let planet_angle = (PLANET_RADIUS_M / (MOON_ORBIT_M - MOON_RADIUS_M)).asin();
    for (k, event) in events.iter().enumerate() {
        let greatest_s = (k + 1) as f64 * synodic;
        assert_eq!((event.star, event.occluder), (star, planet));
        assert!((event.greatest_s - greatest_s).abs() < 1.0, "{event:?}");
        assert!(
            (event.end_s - event.start_s - 2.0 * half_duration_s).abs()
                < 2.0 * LIMIT_TOLERANCE * half_duration_s,
            "lasts {} s, by hand {} s",
            event.end_s - event.start_s,
            2.0 * half_duration_s
        );
        assert!((event.start_s + event.end_s - 2.0 * greatest_s).abs() < 1.0);
        assert_eq!(event.kind, EclipseKind::Total);
        assert!(
            (event.magnitude - planet_angle / star_angle).abs() < 1e-6,
            "{event:?}"
        );
    }
}

/// The moon's mean anomaly at the epoch (degrees) that puts it at its
/// ascending node, between planet and star, `t_s` after the epoch, with the
/// planet at mean anomaly `planet_phase_deg` then.
fn moon_phase_for_new_moon_at_node(planet_phase_deg: f64, t_s: f64) -> f64 {
    let planet_deg = planet_phase_deg + 360.0 * t_s / (PLANET_PERIOD_D * DAY_S);
    // The node line is the x axis; the moon is at its ascending node (angle
    // 0) when the star lies along +x from the planet, the planet at 180.
    assert!((planet_deg.rem_euclid(360.0) - 180.0).abs() < 1e-9);
    (-360.0 * t_s / (MOON_PERIOD_D * DAY_S)).rem_euclid(360.0)
}

#[test]
fn an_inclined_moon_eclipses_only_near_its_nodes() {
    // The planet starts a quarter turn from the node line (the x axis), so
    // the star lies at right angles to it, and reaches the line a quarter
    // year later, when the moon is put at its node at new moon.
    let inclination_deg: f64 = 10.0;
    let node_s = 0.25 * PLANET_PERIOD_D * DAY_S;
    let moon_phase = moon_phase_for_new_moon_at_node(90.0, node_s);
    let mut w = World3::parse(&two_body_scene(90.0, inclination_deg, moon_phase));

    // For the first 60 days the planet is 90 to 149 degrees from the node
    // line, so at conjunction the moon stands at least
    // asin(sin 10 deg * sin 149 deg) = 5.1 degrees off the line to the star,
    // 3.4 times the eclipse limit.
    let limit = eclipse_limit_rad(PLANET_ORBIT_M, MOON_RADIUS_M, MOON_ORBIT_M, PLANET_RADIUS_M);
    let closest = (inclination_deg.to_radians().sin() * 149f64.to_radians().sin()).asin();
    assert!(closest > 3.0 * limit);
    assert_eq!(w.eclipses("Planet", 0.0, 60.0 * DAY_S), []);
    assert_eq!(w.eclipses("Moon", 0.0, 60.0 * DAY_S), []);

    // Over a year, eclipses come only where the star is near the node line:
    // |sin i sin u| under the limit puts u within 8.8 degrees of it, 8.9
    // days of the planet's orbit either side of each crossing.
    let season_half_s = (limit / inclination_deg.to_radians().sin())
        .asin()
        .to_degrees()
        / 360.0
        * PLANET_PERIOD_D
        * DAY_S;
    assert!((season_half_s / DAY_S - 8.9).abs() < 0.1);
    let crossings = [node_s, node_s + 0.5 * PLANET_PERIOD_D * DAY_S];
    for focus in ["Planet", "Moon"] {
        let events = w.eclipses(focus, 0.0, YEAR_S);
        for event in &events {
            let from_node = crossings
                .iter()
                .map(|c| (event.greatest_s - c).abs())
                .fold(f64::INFINITY, f64::min);
            // A day of room for the limit's approximations.
            assert!(
                from_node < season_half_s + DAY_S,
                "{focus}: an eclipse {} days from the node line",
                from_node / DAY_S
            );
        }
    }
    // The new moon at the node is central. (The full moons fall 14.75 days
    // either side of it, outside the season, and so 6.19 synodic months
    // later at the other node: no lunar eclipse this year.)
    let events = w.eclipses("Planet", 0.0, YEAR_S);
    let at_node = events
        .iter()
        .find(|e| (e.greatest_s - node_s).abs() < DAY_S)
        .expect("the eclipse at the node");
    assert!((at_node.greatest_s - node_s).abs() < 1.0, "{at_node:?}");
    assert_eq!(at_node.kind, EclipseKind::Total);
}

fn default_scene() -> Scene {
    Scene::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../assets")
            .join("solar_system.ron"),
    )
    .unwrap()
}

fn name(w: &World3, entity: Entity) -> String {
    w.sim.world.get::<Name>(entity).unwrap().as_str().to_owned()
}

/// The search over a year, and how long it took, seconds.
fn timed_year(w: &mut World3, focus: &str) -> (Vec<EclipseEvent>, f64) {
    let start = Instant::now();
    let events = w.eclipses(focus, 0.0, YEAR_S);
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "{focus}: {} eclipses in a year, searched in {:.1} ms",
        events.len(),
        seconds * 1e3
    );
    for e in &events {
        println!(
            "  {} {} by {}: day {:.3} to {:.3}, greatest {:.3}, magnitude {:.4}, central {}",
            e.kind,
            name(w, e.star),
            name(w, e.occluder),
            e.start_s / DAY_S,
            e.end_s / DAY_S,
            e.greatest_s / DAY_S,
            e.magnitude,
            e.ground.central
        );
    }
    (events, seconds)
}

#[test]
fn a_year_of_the_default_scene_is_searched_in_under_a_second() {
    let mut w = World3::new(&default_scene());
    let (sun, earth, moon) = (w.body("Sun"), w.body("Earth"), w.body("Moon"));
    for focus in ["Earth", "Moon", "Titan", "Venus", "Saturn"] {
        let (_, seconds) = timed_year(&mut w, focus);
        assert!(seconds < 1.0, "{focus}: a year took {seconds} s");
    }
    let (solar, _) = timed_year(&mut w, "Earth");
    assert!(solar.iter().any(|e| e.star == sun && e.occluder == moon));
    let (lunar, _) = timed_year(&mut w, "Moon");
    assert!(lunar.iter().any(|e| e.star == sun && e.occluder == earth));
    for e in solar.iter().chain(&lunar) {
        assert!(e.start_s < e.greatest_s && e.greatest_s < e.end_s, "{e:?}");
        assert!(e.magnitude > 0.0, "{e:?}");
    }
}

#[test]
fn titan_passes_behind_saturn_near_saturns_equinox() {
    let mut w = World3::new(&default_scene());
    let (sun, saturn, titan) = (w.body("Sun"), w.body("Saturn"), w.body("Titan"));
    // Titan orbits in Saturn's equator, whose node line is the x axis, as
    // is that of Saturn's orbit (both have node 0, Saturn periapsis 0). The
    // Sun crosses that plane when Saturn's true anomaly is 0 or 180 degrees,
    // and so its mean anomaly too: from 60 degrees at the epoch, a third of
    // its period later.
    let saturn_period_s = 10755.7 * DAY_S;
    let equinox_s = saturn_period_s / 3.0;
    // Seen from Titan, Saturn can cover some of the Sun while the Sun
    // stands less than (R_Saturn + R_Titan) / r + the Sun's semi-diameter
    // off Titan's orbital plane, r Titan's distance at its nearest. That
    // plane is tilted 26.73 - 2.49 degrees from Saturn's orbit about the
    // same node line, so Saturn must be within asin(limit / sin 24.24 deg)
    // of the line, which it crosses near aphelion (mean anomaly 180) at
    // its mean rate times (1 - e)^2 / (1 - e^2)^1.5.
    let saturn_distance = 1.42667e11 * (1.0 + 0.0539);
    let titan_nearest = 1.22187e9 * (1.0 - 0.0288);
    let limit = (5.8232e7 + 2.5747e6) / titan_nearest + 6.957e8 / saturn_distance;
    let from_line = (limit / (26.73f64 - 2.49).to_radians().sin()).asin();
    let aphelion_rate =
        TAU / saturn_period_s * (1.0f64 - 0.0539).powi(2) / (1.0f64 - 0.0539 * 0.0539).powf(1.5);
    let season_half_s = from_line / aphelion_rate;
    assert!((season_half_s / YEAR_S - 0.71).abs() < 0.01);
    let start = Instant::now();
    let events = find_eclipses(&w.ephemeris, titan, 0.0, 12.0 * YEAR_S, usize::MAX);
    println!(
        "Titan: {} eclipses within 12 years, searched in {:.1} ms",
        events.len(),
        start.elapsed().as_secs_f64() * 1e3
    );
    let behind_saturn: Vec<&EclipseEvent> = events
        .iter()
        .filter(|e| e.star == sun && e.occluder == saturn)
        .collect();
    let (first, last) = (behind_saturn[0], behind_saturn[behind_saturn.len() - 1]);
    println!(
        "  {} behind Saturn, years {:.3} to {:.3}; the equinox at {:.3}",
        behind_saturn.len(),
        first.greatest_s / YEAR_S,
        last.greatest_s / YEAR_S,
        equinox_s / YEAR_S
    );
    // One every synodic period of Titan against the Sun, about 25 in a
    // season of over a year.
    let synodic_s = DAY_S / (1.0 / 15.945 - 1.0 / 10755.7);
    assert!(behind_saturn.len() > 20, "{behind_saturn:#?}");
    for e in &behind_saturn {
        let from_equinox_s = (e.greatest_s - equinox_s).abs();
        assert!(
            from_equinox_s < season_half_s,
            "Titan behind Saturn {} years from the equinox",
            from_equinox_s / YEAR_S
        );
        // Within 0.3 years of the equinox the Sun is at most
        // asin(sin 24.24 deg sin 3.3 deg) = 1.35 degrees off Titan's plane,
        // well inside Saturn's 2.7 degree radius less the Sun's 0.26.
        if from_equinox_s < 0.3 * YEAR_S {
            assert_eq!(e.kind, EclipseKind::Total, "{e:?}");
            // The axis passes at most 1.22e9 m * 0.0236 = 2.9e7 m from
            // Titan, and Saturn's umbra there is 5.3e7 m in radius: halfway
            // into it is at most 2.5e6 m off the point under the Sun, which
            // stands at least acos(2.5 / 2.57) = 13 degrees high there, and
            // hidden wholly by Saturn.
            assert!(e.ground.star_elevation_rad > 0.2, "{e:?}");
            let t = e.greatest_s;
            let at = |body| w.ephemeris.position_at(body, t).unwrap();
            let frame = w.sim.world.get::<Spin>(titan).unwrap().orientation_at(t);
            let (up, _) = local_axes(e.ground.latitude_rad, e.ground.longitude_rad);
            let ground = at(titan) + frame * up * w.radius(titan) * (1.0 + 1e-9);
            let saturn_sphere = Occluder {
                centre: at(saturn),
                radius: w.radius(saturn),
            };
            let seen = visible_fraction(ground, at(sun), w.radius(sun), &[saturn_sphere]);
            assert_eq!(seen, 0.0, "{e:?}");
        }
    }
    for pair in behind_saturn.windows(2) {
        let apart_s = pair[1].greatest_s - pair[0].greatest_s;
        assert!(
            (apart_s - synodic_s).abs() < 0.1 * DAY_S,
            "{} days apart",
            apart_s / DAY_S
        );
    }
}

/// Every moment, one minute apart over `span_s`, when the Moon's penumbra
/// reaches the Earth by the broad phase's own cone test, grouped into
/// intervals of consecutive minutes: a brute-force list to check the
/// search's against.
fn sampled_intervals(w: &mut World3, span_s: f64) -> Vec<(f64, f64)> {
    let (sun, earth, moon) = (w.body("Sun"), w.body("Earth"), w.body("Moon"));
    let (sun_r, earth_r, moon_r) = (w.radius(sun), w.radius(earth), w.radius(moon));
    let mut intervals: Vec<(f64, f64)> = Vec::new();
    let mut previous_inside = false;
    let step_s = 60.0;
    let mut time_s = 0.0;
    while time_s < span_s {
        let at = |body| w.ephemeris.position_at(body, time_s).unwrap();
        let inside = may_shadow(
            Occluder {
                centre: at(earth),
                radius: earth_r,
            },
            Occluder {
                centre: at(moon),
                radius: moon_r,
            },
            at(sun),
            sun_r,
        );
        match (previous_inside, inside) {
            (false, true) => intervals.push((time_s, time_s)),
            (true, true) => intervals.last_mut().unwrap().1 = time_s,
            _ => {}
        }
        previous_inside = inside;
        time_s += step_s;
    }
    intervals
}

#[test]
fn the_search_finds_every_solar_eclipse_that_minute_sampling_finds() {
    let mut w = World3::new(&default_scene());
    let (sun, moon) = (w.body("Sun"), w.body("Moon"));
    let span_s = YEAR_S;
    let sampled = sampled_intervals(&mut w, span_s);
    let found: Vec<EclipseEvent> = w
        .eclipses("Earth", 0.0, span_s)
        .into_iter()
        .filter(|e| e.star == sun && e.occluder == moon)
        .collect();
    assert!(!sampled.is_empty());
    assert_eq!(
        found.len(),
        sampled.len(),
        "sampled {sampled:?}, found {found:#?}"
    );
    for ((first, last), event) in sampled.iter().zip(&found) {
        // The contacts lie within the minute before the first sample in
        // and the minute after the last.
        assert!(
            event.start_s <= *first && event.start_s > first - 60.0,
            "{first} {event:?}"
        );
        assert!(
            event.end_s >= *last && event.end_s < last + 60.0,
            "{last} {event:?}"
        );
    }
    // At greatest eclipse the Sun is partly hidden from the ground point.
    let earth = w.body("Earth");
    for event in &found {
        let t = event.greatest_s;
        let at = |body| w.ephemeris.position_at(body, t).unwrap();
        let frame = w.sim.world.get::<Spin>(earth).unwrap().orientation_at(t);
        let (up, _) = local_axes(event.ground.latitude_rad, event.ground.longitude_rad);
        let ground = at(earth) + frame * up * w.radius(earth) * (1.0 + 1e-9);
        let occluder = Occluder {
            centre: at(moon),
            radius: w.radius(moon),
        };
        let seen = visible_fraction(ground, at(sun), w.radius(sun), &[occluder]);
        assert!(seen < 1.0, "{event:?} leaves {seen} of the Sun");
    }
}
