//! Camera controls: flights to bodies, zoom limits, free flight.

use std::path::PathBuf;

use bevy_ecs::entity::Entity;
use bevy_ecs::name::Name;
use glam::{DQuat, DVec3, Vec2};
use orrery_systems::body::{Radius, WorldPosition};
use orrery_systems::camera::{BodyView, Camera, CameraInput, CameraRig, MIN_ALTITUDE_M};
use orrery_systems::clock::Clock;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;

const FRAME_S: f64 = 1.0 / 60.0;

fn simulation() -> Simulation {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/solar_system.ron");
    Simulation::new(&Scene::load(&path).unwrap(), 1)
}

fn altitude_over(sim: &Simulation, body: Entity) -> f64 {
    let centre = sim.world.get::<WorldPosition>(body).unwrap().0;
    let radius = sim.world.get::<Radius>(body).unwrap().0;
    (sim.world.resource::<Camera>().position - centre).length() - radius
}

/// One frame of a flight: real seconds since it began, and the camera's
/// and every body's centre, world metres.
struct Sample {
    time_s: f64,
    camera: DVec3,
    from: DVec3,
    to: DVec3,
}

/// Puts the camera in orbit of `from` (two radii up, looking down), then
/// presses the number key of `to` and runs frames with the clock paused
/// until the flight arrives. Returns the frames flown and the flight's
/// planned duration.
fn fly(sim: &mut Simulation, from: Entity, to: Entity) -> (Vec<Sample>, f64) {
    let radius = sim.world.get::<Radius>(from).unwrap().0;
    fly_from(sim, BodyView::orbit(from, 2.0 * radius), to)
}

/// [`fly`] from the camera place `start`.
fn fly_from(sim: &mut Simulation, start: BodyView, to: Entity) -> (Vec<Sample>, f64) {
    let from = start.body;
    sim.world.insert_resource(CameraRig::Body(start));
    sim.world.resource_mut::<Clock>().paused = true;
    sim.update(FRAME_S);
    let index = sim.system().bodies.iter().position(|&b| b == to).unwrap();
    sim.world.resource_mut::<CameraInput>().focus_index = Some(index);
    let centre = |sim: &Simulation, body| sim.world.get::<WorldPosition>(body).unwrap().0;
    let mut samples = vec![Sample {
        time_s: 0.0,
        camera: sim.world.resource::<Camera>().position,
        from: centre(sim, from),
        to: centre(sim, to),
    }];
    sim.update(0.0);
    let CameraRig::Flight(flight) = *sim.world.resource::<CameraRig>() else {
        panic!("no flight started")
    };
    let mut frames = 0;
    while matches!(sim.world.resource::<CameraRig>(), CameraRig::Flight(_)) {
        assert!(frames < 3600, "still flying after a minute");
        sim.update(FRAME_S);
        frames += 1;
        samples.push(Sample {
            time_s: frames as f64 * FRAME_S,
            camera: sim.world.resource::<Camera>().position,
            from: centre(sim, from),
            to: centre(sim, to),
        });
    }
    (samples, flight.duration_s)
}

/// Camera speed at each step between samples, metres per real second.
fn speeds(samples: &[Sample]) -> Vec<f64> {
    samples
        .windows(2)
        .map(|w| (w[1].camera - w[0].camera).length() / (w[1].time_s - w[0].time_s))
        .collect()
}

/// The most distances from the nearer body a flight may cover in a second.
const MAX_RATE_PER_S: f64 = 20.0;

/// The least distance from `centre` to the camera's way, taken as straight
/// between frames, since a step of a fast frame can cross a whole body.
fn closest_approach(samples: &[Sample], centre: DVec3) -> f64 {
    samples
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].camera, w[1].camera);
            let t = ((centre - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            let t = if t.is_finite() { t } else { 0.0 };
            (a + (b - a) * t - centre).length()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn flights_between_every_two_bodies_take_seconds_and_ease_in_and_out() {
    let mut sim = simulation();
    sim.update(FRAME_S);
    let bodies = sim.system().bodies.clone();
    let spheres: Vec<(Entity, f64)> = bodies
        .iter()
        .map(|&b| (b, sim.world.get::<Radius>(b).unwrap().0))
        .collect();
    let name = |sim: &Simulation, body| sim.world.get::<Name>(body).unwrap().to_string();
    let (mut shortest, mut longest) = (f64::INFINITY, 0.0f64);
    let (mut worst_rate, mut widest_spread) = (0.0f64, 0.0f64);
    for &from in &bodies {
        for &to in bodies.iter().filter(|&&b| b != from) {
            let (samples, duration_s) = fly(&mut sim, from, to);
            let pair = format!("{} to {}", name(&sim, from), name(&sim, to));
            shortest = shortest.min(duration_s);
            longest = longest.max(duration_s);
            assert!((1.5..=6.0).contains(&duration_s), "{pair}: {duration_s} s");
            let flown = samples.last().unwrap().time_s;
            assert!(
                flown <= duration_s + 1.5 * FRAME_S,
                "{pair}: arrived after {flown} s"
            );
            // Never through any body's sphere, the clock being paused.
            for &(body, radius) in &spheres {
                let centre = sim.world.get::<WorldPosition>(body).unwrap().0;
                let closest = closest_approach(&samples, centre);
                assert!(
                    closest > radius,
                    "{pair}: {closest} m from {}'s centre",
                    name(&sim, body)
                );
            }
            // Speed proportional to the distance from the nearer of the two
            // bodies' centres: the camera never covers more than a few such
            // distances a second, so it never leaps away from the body it
            // leaves, and over the middle half of the flight the rate
            // changes by less than a factor of five, so it never crawls.
            let speed = speeds(&samples);
            let rates: Vec<(f64, f64)> = samples
                .windows(2)
                .zip(&speed)
                .map(|(w, v)| {
                    let nearer = (w[0].camera - w[0].from)
                        .length()
                        .min((w[0].camera - w[0].to).length());
                    (w[0].time_s / duration_s, v / nearer)
                })
                .collect();
            let fastest = rates.iter().map(|r| r.1).fold(0.0, f64::max);
            let middle = rates.iter().filter(|r| (0.25..=0.75).contains(&r.0));
            let slowest = middle.map(|r| r.1).fold(f64::INFINITY, f64::min);
            assert!(
                fastest < MAX_RATE_PER_S && slowest > fastest / 5.0,
                "{pair}: {slowest} to {fastest} distances per second"
            );
            worst_rate = worst_rate.max(fastest);
            widest_spread = widest_spread.max(fastest / slowest);
            // Slow at both ends: in the first and last 3 % of the time the
            // camera moves at under 5 % of its fastest.
            let peak = speed.iter().cloned().fold(0.0, f64::max);
            let n = speed.len();
            let ends = (n as f64 * 0.03).floor().max(1.0) as usize;
            for &v in speed[..ends].iter().chain(&speed[n - ends..]) {
                assert!(
                    v < 0.05 * peak,
                    "{pair}: {v} m/s at an end, {peak} m/s at most"
                );
            }
            // Arrived at the target's view, framed.
            let CameraRig::Body(view) = *sim.world.resource::<CameraRig>() else {
                panic!("{pair}: the flight did not arrive")
            };
            assert_eq!(view.body, to);
            let radius = sim.world.get::<Radius>(to).unwrap().0;
            let altitude = altitude_over(&sim, to);
            assert!(
                (altitude - 2.0 * radius).abs() < 1e-6 * radius,
                "{pair}: {altitude} m up"
            );
            let camera = *sim.world.resource::<Camera>();
            assert_eq!(camera.focus, Some(to));
            let to_centre =
                (sim.world.get::<WorldPosition>(to).unwrap().0 - camera.position).normalize();
            assert!(camera.forward().dot(to_centre) > 0.9999, "{pair}");
        }
    }
    println!(
        "flights take {shortest:.2} s to {longest:.2} s; at most {worst_rate:.1} distances \
         a second, varying at most {widest_spread:.1} times over the middle half"
    );
}

/// A star with two planets on opposite sides of it, so that the straight way
/// from one to the other runs through the star.
const STAR_BETWEEN: &str = r#"(
    bodies: [
        (name: "Star", radius_m: 7.0e8, star: Some((temperature_k: 5800.0, luminosity_suns: 1.0))),
        (name: "Near", parent: Some("Star"), radius_m: 6.0e6,
         orbit: Some((semi_major_axis_m: 1.5e11, period_days: 365.0))),
        (name: "Far", parent: Some("Star"), radius_m: 6.0e6,
         orbit: Some((semi_major_axis_m: 2.3e11, period_days: 690.0, phase_deg: 180.0))),
    ],
)"#;

#[test]
fn a_flight_goes_round_a_star_in_the_way() {
    let mut sim = Simulation::new(&Scene::parse(STAR_BETWEEN, "star_between.ron").unwrap(), 1);
    sim.update(0.0);
    let [star, near, far] = sim.system().bodies[..] else {
        panic!()
    };
    let centre = |body| sim.world.get::<WorldPosition>(body).unwrap().0;
    // The star lies on the segment between the planets, within a kilometre.
    let (a, b, s) = (centre(near), centre(far), centre(star));
    let along = (s - a).dot((b - a).normalize());
    let off_line = ((s - a) - (b - a).normalize() * along).length();
    assert!(
        along > 0.0 && along < (b - a).length() && off_line < 1e3,
        "{off_line}"
    );
    let (samples, _) = fly(&mut sim, near, far);
    let closest = closest_approach(&samples, s);
    assert!(
        closest > 7.0e8 && closest < 1.0e10,
        "passed {closest} m from the star's centre"
    );
    let CameraRig::Body(view) = *sim.world.resource::<CameraRig>() else {
        panic!("the flight did not arrive")
    };
    assert_eq!(view.body, far);
    // From standing on the ground, facing the star: round it the same way,
    // never into the ground.
    let ground = BodyView {
        altitude_m: MIN_ALTITUDE_M,
        pitch_rad: 0.0,
        rotates_with_body: true,
        ..BodyView::orbit(near, 0.0)
    };
    let (samples, duration_s) = fly_from(&mut sim, ground, far);
    assert!((1.5..=6.0).contains(&duration_s), "{duration_s} s");
    let radius = sim.world.get::<Radius>(near).unwrap().0;
    for sample in &samples {
        assert!((sample.camera - sample.from).length() > radius);
    }
    // Round the star, but by no more than a few of its radii.
    let round = closest_approach(&samples, s);
    assert!(
        round > 7.0e8 && round < 1.0e10,
        "passed {round} m from its centre"
    );
}

#[test]
fn zoom_stops_two_metres_above_the_ground() {
    let mut sim = simulation();
    sim.update(FRAME_S);
    for _ in 0..200 {
        sim.world.resource_mut::<CameraInput>().zoom_steps = 5.0;
        sim.update(FRAME_S);
    }
    let CameraRig::Body(view) = *sim.world.resource::<CameraRig>() else {
        panic!()
    };
    assert_eq!(view.altitude_m, MIN_ALTITUDE_M);
    assert!((altitude_over(&sim, view.body) - MIN_ALTITUDE_M).abs() < 0.01);
}

#[test]
fn free_flight_speed_scales_with_altitude() {
    let mut sim = simulation();
    sim.update(FRAME_S);
    let venus = sim.system().bodies[2];
    let centre = sim.world.get::<WorldPosition>(venus).unwrap().0;
    let radius = sim.world.get::<Radius>(venus).unwrap().0;
    let step_at = |sim: &mut Simulation, altitude: f64| {
        let position = centre + DVec3::X * (radius + altitude);
        sim.world.insert_resource(CameraRig::Absolute {
            position_m: position,
            orientation: DQuat::IDENTITY,
        });
        sim.world.resource_mut::<Clock>().paused = true;
        sim.world.resource_mut::<CameraInput>().fly = DVec3::Z;
        sim.update(FRAME_S);
        sim.world.resource::<Camera>().position - position
    };
    let low = step_at(&mut sim, 1000.0);
    let high = step_at(&mut sim, 1.0e6);
    // Forward is -z in camera space, and the camera is unrotated.
    assert!(low.z < 0.0 && low.x.abs() < 1e-6 * low.length());
    let ratio = high.length() / low.length();
    assert!((ratio / 1000.0 - 1.0).abs() < 0.02, "speed ratio {ratio}");
    // Dragging looks round in free flight.
    sim.world.resource_mut::<CameraInput>().drag_px = Vec2::new(100.0, 0.0);
    sim.update(FRAME_S);
    let CameraRig::Absolute { orientation, .. } = *sim.world.resource::<CameraRig>() else {
        panic!()
    };
    assert!(orientation.angle_between(DQuat::IDENTITY) > 0.4);
}
