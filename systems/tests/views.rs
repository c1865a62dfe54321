//! View files: every shipped view applies to the default scene, and puts the
//! camera and the light where it says.

use std::path::PathBuf;

use bevy_ecs::name::Name;
use orrery_systems::body::{Radius, WorldPosition};
use orrery_systems::camera::{Camera, CameraRig};
use orrery_systems::clock::Clock;
use orrery_systems::light::{CustomLight, LightSelection};
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::view::{CameraSpec, ViewError, ViewSpec, set_solar_hour};

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

fn views() -> Vec<(String, ViewSpec)> {
    let mut views: Vec<(String, ViewSpec)> = std::fs::read_dir(assets().join("views"))
        .unwrap()
        .map(|entry| {
            let path = entry.unwrap().path();
            let view = ViewSpec::load(&path).unwrap_or_else(|e| panic!("{e}"));
            (
                path.file_name().unwrap().to_string_lossy().into_owned(),
                view,
            )
        })
        .collect();
    views.sort_by(|a, b| a.0.cmp(&b.0));
    views
}

#[test]
fn the_issue_s_views_are_shipped() {
    let names: Vec<String> = views().into_iter().map(|(name, _)| name).collect();
    for expected in [
        "earth_orbit.ron",
        "earth_sunset.ron",
        "earth_noon.ron",
        "mars_noon.ron",
        "mars_sunset.ron",
        "venus_orbit.ron",
        "titan_orbit.ron",
        "oneil_space.ron",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing from {names:?}"
        );
    }
}

#[test]
fn views_place_the_camera_and_the_light() {
    let scene = Scene::load(&assets().join("solar_system.ron")).unwrap();
    for (name, view) in views() {
        let mut sim = Simulation::new(&scene, 2);
        view.apply(&mut sim)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let camera = *sim.world.resource::<Camera>();
        let focus = camera.focus.expect("a body view focuses its body");
        let centre = sim.world.get::<WorldPosition>(focus).unwrap().0;
        let radius = sim.world.get::<Radius>(focus).unwrap().0;
        let LightSelection::Star(star) = *sim.world.resource::<LightSelection>() else {
            panic!("{name}: the shipped views use one star")
        };
        let to_light = (sim.world.get::<WorldPosition>(star).unwrap().0 - centre).normalize();
        let up = (camera.position - centre).normalize();
        let CameraSpec::Body {
            altitude_m,
            pitch_deg,
            sun_elevation_deg,
            ..
        } = view.camera
        else {
            continue;
        };
        let altitude = (camera.position - centre).length() - radius;
        assert!(
            (altitude - altitude_m).abs() < 1e-3 * altitude_m.max(1.0) + 0.01,
            "{name}: altitude {altitude}"
        );
        let pitch = camera
            .forward()
            .dot(up)
            .clamp(-1.0, 1.0)
            .asin()
            .to_degrees();
        assert!((pitch - pitch_deg).abs() < 0.01, "{name}: pitch {pitch}");
        if let Some(elevation) = sun_elevation_deg {
            let measured = to_light.dot(up).asin().to_degrees();
            assert!(
                (measured - elevation).abs() < 0.05,
                "{name}: the light is at {measured} degrees, not {elevation}"
            );
        }
        assert!((camera.fov_y_rad.to_degrees() - view.fov_deg).abs() < 1e-9);
        assert!(
            sim.frame().bodies.iter().any(|b| b.body == focus),
            "{name}: the focus is not in view"
        );
    }
}

#[test]
fn unknown_names_are_refused_with_the_known_ones() {
    let scene = Scene::load(&assets().join("solar_system.ron")).unwrap();
    let mut sim = Simulation::new(&scene, 1);
    let mut view = views().remove(0).1;
    view.focus = "Vulcan".into();
    let error = view.apply(&mut sim).unwrap_err();
    assert!(matches!(error, ViewError::UnknownBody(_)), "{error}");
    let message = error.to_string();
    assert!(
        message.contains("Vulcan") && message.contains("Earth"),
        "{error}"
    );
}

#[test]
fn the_time_of_day_control_turns_the_body_under_the_light() {
    use orrery_systems::camera::{BodyView, CameraRig, local_axes};
    use orrery_systems::view::{selected_light_direction, set_solar_hour, solar_hour};
    let scene = Scene::load(&assets().join("solar_system.ron")).unwrap();
    let mut sim = Simulation::new(&scene, 1);
    sim.update(0.0);
    let earth = sim.system().bodies[3];
    let view = BodyView {
        altitude_m: 2.0,
        latitude_rad: 0.6,
        longitude_rad: 1.0,
        pitch_rad: 0.0,
        rotates_with_body: true,
        ..BodyView::orbit(earth, 2.0)
    };
    sim.world.insert_resource(CameraRig::Body(view));
    // Elevation and eastward component of the light at the camera.
    let sky = |sim: &mut Simulation| {
        let orientation = sim
            .world
            .get::<orrery_systems::body::Orientation>(earth)
            .unwrap()
            .0;
        let (up, east) = local_axes(view.latitude_rad, view.longitude_rad);
        let light = selected_light_direction(&sim.world, earth).unwrap();
        let (up, east) = (orientation * up, orientation * east);
        (light.dot(up).asin().to_degrees(), light.dot(east))
    };
    let mut elevations = Vec::new();
    for hour in [6.5, 9.0, 12.0, 15.0, 17.5] {
        set_solar_hour(&mut sim.world, &view, hour).unwrap();
        sim.update(0.0);
        let measured = solar_hour(&sim.world, &view).unwrap();
        assert!(
            (measured - hour).abs() < 1e-6,
            "asked for {hour} h, got {measured} h"
        );
        elevations.push(sky(&mut sim));
    }
    let noon = elevations[2];
    assert!(
        elevations.iter().all(|e| e.0 <= noon.0 + 1e-9),
        "noon is the highest: {elevations:?}"
    );
    assert!(
        noon.1.abs() < 1e-6,
        "at noon the light is on the meridian: {noon:?}"
    );
    assert!(
        elevations[0].1 > 0.0 && elevations[4].1 < 0.0,
        "east in the morning, west in the evening"
    );
    assert!(
        (elevations[1].0 - elevations[3].0).abs() < 0.5,
        "9 h and 15 h are symmetric about noon"
    );
}

/// The eclipse views show eclipses: in totality on the ground the Sun's
/// glow goes out (the frame's share of its disc seen is 0); 20,000 km over
/// the Moon's shadow the camera is in the penumbra itself, and sees part of
/// the Sun; and the Moon is handed to the Earth's ground shading as the
/// body that may hide the Sun. At noon on an ordinary day none is.
#[test]
fn the_eclipse_views_are_at_their_eclipses() {
    let scene = Scene::load(&assets().join("solar_system.ron")).unwrap();
    let seen = |view_name: &str| {
        let view = ViewSpec::load(&assets().join("views").join(view_name)).unwrap();
        let mut sim = Simulation::new(&scene, 2);
        view.apply(&mut sim).unwrap();
        sim.update(0.0);
        let frame = sim.frame();
        let occluders: Vec<f32> = frame
            .bodies
            .iter()
            .flat_map(|b| b.lights.iter())
            .flat_map(|l| l.uniform.occluders.iter().map(|o| o[3]))
            .filter(|&r| r > 0.0)
            .collect();
        (frame.stars[0].radiance[3], occluders)
    };
    let (in_totality, moon) = seen("earth_total_eclipse.ron");
    assert_eq!(in_totality, 0.0);
    assert_eq!(moon, vec![1.7374e6]);
    let (from_space, moon) = seen("earth_moon_shadow.ron");
    assert!(from_space > 0.0 && from_space < 1.0, "{from_space}");
    assert!(moon.contains(&1.7374e6), "{moon:?}");
    let (at_noon, none) = seen("earth_noon.ron");
    assert_eq!(at_noon, 1.0);
    assert!(none.is_empty(), "{none:?}");
}

/// The camera's place and the light's direction at it, what a picture is
/// made of.
fn picture_of(sim: &Simulation) -> (glam::DVec3, glam::DQuat, f64, f32, LightSelection) {
    let camera = *sim.world.resource::<Camera>();
    let time_s = sim.world.resource::<Clock>().time_s;
    (
        camera.position,
        camera.orientation,
        time_s,
        camera.exposure,
        *sim.world.resource::<LightSelection>(),
    )
}

/// Captures `sim`'s view, writes it as text, reads it back and applies it
/// to a fresh simulation of `scene`, and checks that the camera, clock,
/// exposure and light are where they were.
fn assert_capture_reproduces(name: &str, scene: &Scene, sim: &Simulation) {
    let captured = ViewSpec::capture(&sim.world).unwrap_or_else(|e| panic!("{name}: {e}"));
    let text = captured.to_ron().unwrap();
    let read = ViewSpec::parse(&text, "captured.ron").unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(read, captured, "{name}: the text does not read back");
    let mut again = Simulation::new(scene, 2);
    read.apply(&mut again)
        .unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
    let (position, orientation, time_s, exposure, light) = picture_of(sim);
    let (position_2, orientation_2, time_2, exposure_2, light_2) = picture_of(&again);
    // Millimetres at up to 10^12 m from the origin; the angle in radians.
    let moved = (position - position_2).length();
    assert!(
        moved < 1e-3 + 1e-12 * position.length(),
        "{name}: camera moved {moved} m\n{text}"
    );
    let turned = orientation.angle_between(orientation_2);
    assert!(turned < 1e-7, "{name}: camera turned {turned} rad\n{text}");
    assert_eq!(time_s, time_2, "{name}");
    assert_eq!(exposure, exposure_2, "{name}");
    let star_name = |sim: &Simulation, light: LightSelection| match light {
        LightSelection::Star(star) => sim.world.get::<Name>(star).map(|n| n.to_string()),
        other => Some(format!("{other:?}")),
    };
    assert_eq!(star_name(sim, light), star_name(&again, light_2), "{name}");
}

#[test]
fn a_captured_view_puts_a_fresh_simulation_where_the_camera_was() {
    let scene = Scene::load(&assets().join("solar_system.ron")).unwrap();
    for (name, view) in views() {
        let mut sim = Simulation::new(&scene, 2);
        view.apply(&mut sim).unwrap();
        assert_capture_reproduces(&name, &scene, &sim);
    }
    // A time of day turned by hand on the ground, which the body's spin
    // alone would not give back.
    let mut sim = Simulation::new(&scene, 2);
    let ground = views()
        .into_iter()
        .find(|(name, _)| name == "mars_sunset.ron")
        .unwrap()
        .1;
    ground.apply(&mut sim).unwrap();
    let CameraRig::Body(view) = *sim.world.resource::<CameraRig>() else {
        panic!("mars_sunset.ron is a body view")
    };
    set_solar_hour(&mut sim.world, &view, 15.5).unwrap();
    sim.update(0.0);
    assert_capture_reproduces("Mars at 15:30", &scene, &sim);
    // Free flight with a rolled camera, lit by a custom light.
    let mut sim = Simulation::new(&scene, 2);
    sim.update(0.0);
    let position = glam::DVec3::new(3.0e11, -2.0e10, 7.0e11);
    let orientation = glam::DQuat::from_euler(glam::EulerRot::YXZ, 0.3, -0.2, 0.7);
    sim.world.insert_resource(CameraRig::Absolute {
        position_m: position,
        orientation,
    });
    sim.world.resource_mut::<CustomLight>().to_light = glam::DVec3::new(0.6, 0.0, 0.8);
    sim.world.insert_resource(LightSelection::Custom);
    sim.world.resource_mut::<Camera>().exposure = 7.5;
    sim.update(0.0);
    assert_capture_reproduces("free flight", &scene, &sim);
    assert_eq!(
        again_custom_light(&scene, &sim),
        glam::DVec3::new(0.6, 0.0, 0.8)
    );
}

/// The custom light's direction after `sim`'s captured view is applied to
/// a fresh simulation.
fn again_custom_light(scene: &Scene, sim: &Simulation) -> glam::DVec3 {
    let mut again = Simulation::new(scene, 2);
    ViewSpec::capture(&sim.world)
        .unwrap()
        .apply(&mut again)
        .unwrap();
    again.world.resource::<CustomLight>().to_light
}

#[test]
fn flying_to_a_captured_view_ends_where_applying_it_puts_the_camera() {
    let scene = Scene::load(&assets().join("solar_system.ron")).unwrap();
    let mut sim = Simulation::new(&scene, 2);
    let (_, ground) = views()
        .into_iter()
        .find(|(name, _)| name == "mars_sunset.ron")
        .unwrap();
    ground.apply(&mut sim).unwrap();
    let CameraRig::Body(view) = *sim.world.resource::<CameraRig>() else {
        panic!("mars_sunset.ron is a body view")
    };
    set_solar_hour(&mut sim.world, &view, 9.0).unwrap();
    sim.update(0.0);
    let bookmark = ViewSpec::capture(&sim.world).unwrap();
    let relative = |sim: &Simulation| {
        let focus = sim.world.resource::<Camera>().focus.unwrap();
        sim.world.resource::<Camera>().position - sim.world.get::<WorldPosition>(focus).unwrap().0
    };
    let wanted = relative(&sim);

    // From the Earth's orbit, a day earlier, the flight goes back there.
    let mut sim = Simulation::new(&scene, 2);
    let (_, orbit) = views()
        .into_iter()
        .find(|(name, _)| name == "earth_orbit.ron")
        .unwrap();
    ViewSpec {
        time_s: bookmark.time_s - 86_400.0,
        ..orbit
    }
    .apply(&mut sim)
    .unwrap();
    bookmark.fly(&mut sim.world).unwrap();
    assert_eq!(sim.world.resource::<Clock>().time_s, bookmark.time_s);
    for _ in 0..600 {
        sim.update(1.0 / 60.0);
    }
    assert!(matches!(
        *sim.world.resource::<CameraRig>(),
        CameraRig::Body(_)
    ));
    let missed = (relative(&sim) - wanted).length();
    assert!(missed < 1.0, "the flight ends {missed} m from the bookmark");
}
