//! The solar system in the ECS: orbits, per-body tables, vertex colours in
//! each body's frame, light selection and the order of the schedule.

use std::path::PathBuf;

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};
use orrery_systems::atmosphere::{
    Atmosphere, MultipleScatteringTable, OpticalDepthTable, scatter_all_orders,
};
use orrery_systems::body::{Orientation, WorldPosition};
use orrery_systems::camera::{BodyView, Camera, CameraRig, Viewport};
use orrery_systems::clock::Clock;
use orrery_systems::colours::{VertexColours, visible_vertex_indices};
use orrery_systems::light::{LightSelection, LightSource};
use orrery_systems::mesh::{Shell, ShellKind, Shells};
use orrery_systems::orbit::{Orbit, eccentric_anomaly};
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::timings::Timings;

/// Small meshes keep these tests quick; the physics does not depend on it.
const SUBDIVISIONS: u32 = 3;

fn scene(name: &str) -> Scene {
    Scene::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../assets")
            .join(name),
    )
    .unwrap()
}

fn simulation() -> Simulation {
    Simulation::new(&scene("solar_system.ron"), SUBDIVISIONS)
}

fn body(sim: &mut Simulation, name: &str) -> Entity {
    let mut query = sim.world.query::<(Entity, &Name)>();
    query
        .iter(&sim.world)
        .find(|(_, n)| n.as_str() == name)
        .map(|(e, _)| e)
        .unwrap()
}

fn position(sim: &Simulation, entity: Entity) -> DVec3 {
    sim.world.get::<WorldPosition>(entity).unwrap().0
}

fn set_time(sim: &mut Simulation, time_s: f64) {
    let mut clock = sim.world.resource_mut::<Clock>();
    clock.time_s = time_s;
    clock.paused = true;
    sim.update(0.0);
}

/// Orbit the camera around `name` looking at its limb, so that the sky and
/// ground are both in view.
fn look_at(sim: &mut Simulation, name: &str, altitude_m: f64) {
    let entity = body(sim, name);
    let view = BodyView {
        pitch_rad: -1.2,
        ..BodyView::orbit(entity, altitude_m)
    };
    sim.world.insert_resource(CameraRig::Body(view));
}

fn ground_colours(sim: &mut Simulation, entity: Entity) -> VertexColours {
    let shells = *sim.world.get::<Shells>(entity).unwrap();
    sim.world
        .get::<VertexColours>(shells.ground)
        .unwrap()
        .clone()
}

#[test]
fn a_body_returns_to_its_start_after_one_period() {
    let mut sim = simulation();
    let mars = body(&mut sim, "Mars");
    let orbit = *sim.world.get::<Orbit>(mars).unwrap();
    let sun = orbit.parent;
    set_time(&mut sim, 1.0e6);
    let start = position(&sim, mars) - position(&sim, sun);
    set_time(&mut sim, 1.0e6 + orbit.period_s);
    let after = position(&sim, mars) - position(&sim, sun);
    assert!(
        (after - start).length() < 1e-6 * start.length(),
        "{start} vs {after}"
    );
    set_time(&mut sim, 1.0e6 + 0.5 * orbit.period_s);
    let half = position(&sim, mars) - position(&sim, sun);
    assert!(
        (half - start).length() > start.length(),
        "half a period later Mars must be across the Sun"
    );
}

#[test]
fn a_moon_follows_its_parent() {
    let mut sim = simulation();
    let earth = body(&mut sim, "Earth");
    let moon = body(&mut sim, "Moon");
    let moon_orbit = *sim.world.get::<Orbit>(moon).unwrap();
    for time_s in [0.0, 3.0e6, 1.0e7, 2.5e7] {
        set_time(&mut sim, time_s);
        let offset = position(&sim, moon) - position(&sim, earth);
        let expected = moon_orbit.offset_at(time_s);
        assert!(
            (offset - expected).length() < 1.0,
            "at {time_s} s the Moon is {offset}, expected {expected}"
        );
        let r = offset.length();
        let a = moon_orbit.semi_major_axis_m;
        let e = moon_orbit.eccentricity;
        assert!(r >= a * (1.0 - e) - 1.0 && r <= a * (1.0 + e) + 1.0, "{r}");
    }
    // Over a month the Earth moves 2.5e9 m (compressed), far more than the
    // Moon's orbit, and the Moon stays with it.
    set_time(&mut sim, 0.0);
    let earth_before = position(&sim, earth);
    set_time(&mut sim, moon_orbit.period_s);
    assert!((position(&sim, earth) - earth_before).length() > 1e9);
    assert!((position(&sim, moon) - position(&sim, earth)).length() < 4.1e8);
}

#[test]
fn positions_match_kepler() {
    let orbit = Orbit {
        parent: Entity::PLACEHOLDER,
        semi_major_axis_m: 1.0e11,
        eccentricity: 0.6,
        inclination_rad: 0.0,
        ascending_node_rad: 0.0,
        periapsis_rad: 0.0,
        period_s: 1000.0,
        phase_rad: 0.0,
    };
    // Periapsis at time zero, apoapsis half a period later.
    assert!((orbit.offset_at(0.0) - DVec3::new(0.4e11, 0.0, 0.0)).length() < 1.0);
    assert!((orbit.offset_at(500.0) - DVec3::new(-1.6e11, 0.0, 0.0)).length() < 1.0);
    // Kepler's equation holds, and the second law: equal areas in equal
    // times, whatever the eccentric anomaly.
    for m in [0.1, 1.0, 2.0, 3.0, 5.0, 6.2] {
        let e_anomaly = eccentric_anomaly(m, 0.6);
        assert!((e_anomaly - 0.6 * e_anomaly.sin() - m).abs() < 1e-12);
    }
    let area_rate = |t: f64| {
        let r = orbit.offset_at(t);
        let v = (orbit.offset_at(t + 1e-3) - orbit.offset_at(t - 1e-3)) / 2e-3;
        r.cross(v).length()
    };
    let reference = area_rate(10.0);
    for t in [100.0, 250.0, 499.0, 700.0, 950.0] {
        assert!(
            (area_rate(t) / reference - 1.0).abs() < 1e-5,
            "area rate at {t}"
        );
    }
    // Counter-clockwise seen from +y: angular momentum along +y.
    let r = orbit.offset_at(0.0);
    let v = orbit.offset_at(1.0) - r;
    assert!(r.cross(v).y > 0.0);
}

#[test]
fn every_atmosphere_has_its_own_table_and_airless_bodies_none() {
    let mut sim = simulation();
    sim.update(0.0);
    let mut with_air = sim
        .world
        .query::<(&Name, &Atmosphere, &OpticalDepthTable)>();
    let mut seen = Vec::new();
    for (name, atmosphere, table) in with_air.iter(&sim.world) {
        let own = OpticalDepthTable::new(atmosphere).unwrap();
        assert_eq!(
            table.texels(),
            own.texels(),
            "{name}'s table is not built from its own atmosphere"
        );
        seen.push(name.as_str().to_string());
    }
    seen.sort();
    assert_eq!(seen, ["Earth", "Mars", "Oneil", "Titan", "Venus"]);
    let mut airless = sim
        .world
        .query_filtered::<&Name, (Without<Atmosphere>, With<OpticalDepthTable>)>();
    assert_eq!(airless.iter(&sim.world).count(), 0);
    // The tables really differ.
    let mars = body(&mut sim, "Mars");
    let earth = body(&mut sim, "Earth");
    let mars_table = sim
        .world
        .get::<OpticalDepthTable>(mars)
        .unwrap()
        .texels()
        .to_vec();
    assert_ne!(
        sim.world.get::<OpticalDepthTable>(earth).unwrap().texels(),
        &mars_table[..]
    );
}

#[test]
fn changing_one_atmosphere_rebuilds_exactly_its_table() {
    let mut sim = simulation();
    sim.update(0.0);
    assert_eq!(sim.world.resource::<Timings>().tables_built, 5);
    sim.update(0.0);
    assert_eq!(
        sim.world.resource::<Timings>().tables_built,
        0,
        "nothing changed, nothing rebuilt"
    );
    let mars = body(&mut sim, "Mars");
    let earth = body(&mut sim, "Earth");
    let earth_before = sim.world.get::<OpticalDepthTable>(earth).unwrap().clone();
    let mars_before = sim.world.get::<OpticalDepthTable>(mars).unwrap().clone();
    sim.world
        .get_mut::<Atmosphere>(mars)
        .unwrap()
        .mie_scale_height *= 2.0;
    sim.update(0.0);
    let timings = sim.world.resource::<Timings>();
    assert_eq!(timings.tables_built, 1);
    assert_eq!(timings.tables_built_total, 6);
    assert_eq!(
        sim.world.get::<OpticalDepthTable>(earth).unwrap(),
        &earth_before
    );
    assert_ne!(
        sim.world.get::<OpticalDepthTable>(mars).unwrap(),
        &mars_before
    );
}

#[test]
fn camera_moves_and_time_change_the_colours_in_the_same_frame() {
    let mut sim = simulation();
    look_at(&mut sim, "Earth", 2.0e7);
    sim.update(0.0);
    let earth = body(&mut sim, "Earth");
    let before = ground_colours(&mut sim, earth);
    assert!(sim.world.resource::<Timings>().vertex_colours > 0);
    // Nothing moved: the next frame computes nothing and keeps the colours.
    sim.world.resource_mut::<Clock>().paused = true;
    sim.update(0.016);
    assert_eq!(sim.world.resource::<Timings>().vertex_colours, 0);
    if let CameraRig::Body(view) = &mut *sim.world.resource_mut::<CameraRig>() {
        view.altitude_m = 5.0e6;
    }
    sim.update(0.016);
    let moved = ground_colours(&mut sim, earth);
    assert_ne!(
        moved.lights[0].scattering, before.lights[0].scattering,
        "the camera move did not recolour"
    );
    assert_ne!(moved.lights[0].revision, before.lights[0].revision);
    // Time turns the planet under the Sun.
    sim.world.resource_mut::<Clock>().pending_step_s = 3600.0;
    sim.update(0.016);
    let later = ground_colours(&mut sim, earth);
    assert_ne!(
        later.lights[0].scattering, moved.lights[0].scattering,
        "advancing time did not recolour"
    );
}

/// Camera and light in the body frame from the world, independently of the
/// system under test.
fn body_frame(sim: &Simulation, entity: Entity, star: Entity) -> (Vec3, Vec3) {
    let centre = position(sim, entity);
    let to_body = sim.world.get::<Orientation>(entity).unwrap().0.inverse();
    let camera = sim.world.resource::<Camera>().position;
    let to_light = (position(sim, star) - centre).normalize();
    (
        (to_body * (camera - centre)).as_vec3(),
        (to_body * to_light).as_vec3(),
    )
}

#[test]
fn vertex_colours_equal_scatter_in_the_body_frame() {
    let mut sim = simulation();
    sim.world.resource_mut::<Clock>().time_s = 4.0e6;
    look_at(&mut sim, "Mars", 4.0e6);
    sim.update(0.0);
    let mars = body(&mut sim, "Mars");
    let LightSelection::Star(sun) = *sim.world.resource::<LightSelection>() else {
        panic!("one star selected")
    };
    let (camera, to_light) = body_frame(&sim, mars, sun);
    let atmosphere = *sim.world.get::<Atmosphere>(mars).unwrap();
    let table = sim.world.get::<OpticalDepthTable>(mars).unwrap().clone();
    // Every order is the default.
    let ms = sim
        .world
        .get::<MultipleScatteringTable>(mars)
        .unwrap()
        .clone();
    let shells = *sim.world.get::<Shells>(mars).unwrap();
    for shell_entity in [shells.ground, shells.sky.unwrap()] {
        let shell = sim.world.get::<Shell>(shell_entity).unwrap().clone();
        let colours = sim.world.get::<VertexColours>(shell_entity).unwrap();
        assert_eq!(colours.lights.len(), 1);
        let light = &colours.lights[0];
        assert!((light.to_light - to_light).length() < 1e-6);
        let mut compared = 0;
        for (i, &vertex) in shell.mesh.positions.iter().enumerate() {
            // Only vertices in front of the planet are coloured.
            if (vertex - camera).dot(vertex) > 0.0 && shell.kind == ShellKind::Ground {
                continue;
            }
            let visible = light.scattering[i] != orrery_systems::atmosphere::Scattering::NONE;
            if !visible {
                continue;
            }
            let direct = scatter_all_orders(&atmosphere, &table, &ms, camera, vertex, to_light, 4);
            assert_eq!(
                light.scattering[i], direct,
                "vertex {i} of the {:?} shell",
                shell.kind
            );
            compared += 1;
        }
        assert!(compared > 20, "only {compared} vertices compared");
    }
}

/// The colours are written into the arrays of the frame before last; after
/// several moves, with every frame handed on as the renderer gets it, the
/// vertices in view have this view's colours and no other vertex has any.
#[test]
fn after_several_moves_only_the_vertices_in_view_have_colours() {
    let mut sim = simulation();
    let mars = body(&mut sim, "Mars");
    // The first frame is kept, as a slow renderer might, so that a later
    // write finds its arrays still held and copies them.
    let mut first = None;
    for (altitude_m, longitude_rad) in [(4.0e6, 0.0), (9.0e6, 0.7), (2.5e6, -0.4), (6.0e6, 1.9)] {
        let view = BodyView {
            pitch_rad: -1.2,
            longitude_rad,
            ..BodyView::orbit(mars, altitude_m)
        };
        sim.world.insert_resource(CameraRig::Body(view));
        sim.update(0.0);
        first.get_or_insert_with(|| sim.frame().clone());
    }
    let LightSelection::Star(sun) = *sim.world.resource::<LightSelection>() else {
        panic!("one star selected")
    };
    let (camera, to_light) = body_frame(&sim, mars, sun);
    let atmosphere = *sim.world.get::<Atmosphere>(mars).unwrap();
    let table = sim.world.get::<OpticalDepthTable>(mars).unwrap().clone();
    let ms = sim
        .world
        .get::<MultipleScatteringTable>(mars)
        .unwrap()
        .clone();
    let centre = position(&sim, mars);
    let orientation = sim.world.get::<Orientation>(mars).unwrap().0;
    let shells = *sim.world.get::<Shells>(mars).unwrap();
    for shell_entity in [shells.ground, shells.sky.unwrap()] {
        let shell = sim.world.get::<Shell>(shell_entity).unwrap().clone();
        let visible = visible_vertex_indices(
            &shell,
            &atmosphere,
            sim.world.resource::<Camera>(),
            sim.world.resource::<Viewport>(),
            centre,
            orientation,
        );
        assert!(
            visible.len() > 20,
            "{:?}: {} in view",
            shell.kind,
            visible.len()
        );
        let light = &sim.world.get::<VertexColours>(shell_entity).unwrap().lights[0];
        let mut in_view = vec![false; shell.mesh.positions.len()];
        for &i in &visible {
            in_view[i as usize] = true;
        }
        for (i, &vertex) in shell.mesh.positions.iter().enumerate() {
            let expected = if in_view[i] {
                scatter_all_orders(&atmosphere, &table, &ms, camera, vertex, to_light, 4)
            } else {
                orrery_systems::atmosphere::Scattering::NONE
            };
            assert_eq!(
                light.scattering[i], expected,
                "vertex {i} of the {:?} shell",
                shell.kind
            );
            if shell.kind == ShellKind::Ground && !in_view[i] {
                assert_eq!(light.sunlight[i], Vec3::ONE, "vertex {i}");
            }
        }
    }
}

#[test]
fn switching_the_light_changes_every_body_and_all_stars_sum() {
    let mut sim = simulation();
    look_at(&mut sim, "Earth", 3.0e7);
    sim.update(0.0);
    let stars = sim.system().stars.clone();
    let earth = body(&mut sim, "Earth");
    let sun_only = ground_colours(&mut sim, earth);
    sim.world.insert_resource(LightSelection::Star(stars[1]));
    sim.update(0.0);
    let ember_only = ground_colours(&mut sim, earth);
    assert_eq!(ember_only.lights.len(), 1);
    assert_eq!(ember_only.lights[0].source, LightSource::Star(stars[1]));
    assert!(
        ember_only.lights[0]
            .to_light
            .dot(sun_only.lights[0].to_light)
            < 0.999
    );
    let (_, expected) = body_frame(&sim, earth, stars[1]);
    assert!((ember_only.lights[0].to_light - expected).length() < 1e-6);
    // Every body in the frame is lit by the companion now.
    let frame = sim.frame();
    assert!(!frame.bodies.is_empty());
    for body in &frame.bodies {
        assert_eq!(body.lights.len(), 1);
    }
    sim.world.insert_resource(LightSelection::AllStars);
    sim.update(0.0);
    let both = ground_colours(&mut sim, earth);
    assert_eq!(both.lights.len(), 2);
    let view_dir = Vec3::new(0.3, -0.9, 0.2).normalize();
    let mut lit = 0;
    for vertex in 0..both.lights[0].scattering.len() {
        let sum =
            sun_only.radiance(vertex, view_dir, 0.8) + ember_only.radiance(vertex, view_dir, 0.8);
        let all = both.radiance(vertex, view_dir, 0.8);
        assert!(
            (all - sum).abs().max_element() <= 1e-6 * sum.max_element().max(1e-12),
            "vertex {vertex}"
        );
        lit += (sum.max_element() > 0.0) as usize;
    }
    assert!(lit > 20);
}

#[test]
fn the_custom_light_lights_every_body_from_its_direction() {
    use orrery_systems::light::CustomLight;
    let mut sim = simulation();
    look_at(&mut sim, "Earth", 3.0e7);
    let direction = DVec3::new(0.0, 1.0, 0.0);
    sim.world.insert_resource(CustomLight {
        to_light: direction,
        colour: Vec3::new(1.0, 0.5, 0.25),
        irradiance: 8.0,
    });
    sim.world.insert_resource(LightSelection::Custom);
    sim.update(0.0);
    let earth = body(&mut sim, "Earth");
    let colours = ground_colours(&mut sim, earth);
    assert_eq!(colours.lights.len(), 1);
    assert_eq!(colours.lights[0].source, LightSource::Custom);
    assert_eq!(colours.lights[0].irradiance, Vec3::new(8.0, 4.0, 2.0));
    let to_body = sim.world.get::<Orientation>(earth).unwrap().0.inverse();
    assert!((colours.lights[0].to_light - (to_body * direction).as_vec3()).length() < 1e-6);
    for body in &sim.frame().bodies {
        assert_eq!(body.lights.len(), 1);
        assert_eq!(body.lights[0].uniform.to_light, [0.0, 1.0, 0.0, 0.0]);
    }
}

#[test]
fn distance_scale_squeezes_orbits_round_stars_alone_and_keeps_the_light() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/solar_system.ron");
    let source = std::fs::read_to_string(&path).unwrap();
    let true_scale = Scene::parse(&source, "solar_system.ron").unwrap();
    assert_eq!(
        true_scale.distance_scale, 1.0,
        "the default scene is true scale"
    );
    let squeezed_source = source.replacen(
        "(\n    bodies: [",
        "(\n    distance_scale: 0.1,\n    bodies: [",
        1,
    );
    let squeezed = Scene::parse(&squeezed_source, "squeezed.ron").unwrap();
    assert_eq!(squeezed.distance_scale, 0.1);
    let mut sims = [true_scale, squeezed].map(|scene| {
        let mut sim = Simulation::new(&scene, 1);
        look_at(&mut sim, "Earth", 1.0e7);
        set_time(&mut sim, 0.0);
        sim
    });
    let measure = |sim: &mut Simulation| {
        let (sun, earth, moon) = (body(sim, "Sun"), body(sim, "Earth"), body(sim, "Moon"));
        let (sun_at, earth_at) = (position(sim, sun), position(sim, earth));
        let moon_distance = (position(sim, moon) - earth_at).length();
        let frame = sim.frame();
        let drawn = frame.bodies.iter().find(|b| b.body == earth).unwrap();
        let irradiance = drawn.lights[0].uniform.irradiance[0] as f64;
        // What the Sun's disc sends the camera: its radiance times its
        // solid angle.
        let camera = sim.world.resource::<Camera>().position;
        let star = frame.stars[0];
        let (sun_radius, radiance) = (star.centre_radius[3] as f64, star.radiance[0] as f64);
        let from_disc =
            radiance * std::f64::consts::PI * (sun_radius / (sun_at - camera).length()).powi(2);
        (
            (sun_at - earth_at).length(),
            moon_distance,
            irradiance,
            from_disc,
        )
    };
    let [real, squeezed] = sims.each_mut().map(measure);
    assert!(
        (squeezed.0 / real.0 - 0.1).abs() < 1e-9,
        "{} of {}",
        squeezed.0,
        real.0
    );
    assert!(
        (squeezed.1 / real.1 - 1.0).abs() < 1e-9,
        "the Moon stays where it is"
    );
    assert!(
        (squeezed.2 / real.2 - 1.0).abs() < 1e-6,
        "sunlight {} {}",
        squeezed.2,
        real.2
    );
    // The wider disc is dimmer, so the camera gets the same light from it,
    // within the camera's 16 000 km from the Earth's centre in 15 million.
    assert!(
        (squeezed.3 / real.3 - 1.0).abs() < 5e-3,
        "disc {} {}",
        squeezed.3,
        real.3
    );
}
