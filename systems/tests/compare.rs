//! Compare mode: every viewport under the same conditions, and the
//! reference computed in the background.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy_ecs::name::Name;
use glam::{DVec3, Vec2, Vec3};
use orrery_systems::atmosphere::{
    Atmosphere, MultipleScatteringTable, OpticalDepthTable, scatter_all_orders_reference,
    scatter_reference,
};
use orrery_systems::body::{Radius, WorldPosition};
use orrery_systems::camera::{Camera, CameraRig, look_rotation};
use orrery_systems::camera::{DRAG_RAD_PER_PX, Viewport};
use orrery_systems::clock::Clock;
use orrery_systems::compare::{
    CompareError, CompareViewport, Comparison, LeftOutProblem, ReferenceJob, SameView,
    ViewportChoice,
};
use orrery_systems::light::LightSelection;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::tables::Orders;
use orrery_systems::timings::Timings;
use orrery_systems::view::{CameraSpec, ViewSpec};

fn scene() -> Scene {
    Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/solar_system.ron"))
        .unwrap()
}

fn choice(body: &str) -> ViewportChoice {
    ViewportChoice::of(body)
}

/// A viewport's camera relative to its own body and light.
#[derive(Debug)]
struct Relative {
    altitude_m: f64,
    light_elevation_deg: f64,
    pitch_deg: f64,
    /// The view direction's azimuth from the light's, toward east, degrees.
    heading_deg: f64,
}

fn relative(viewport: &CompareViewport) -> Relative {
    let world = &viewport.sim.world;
    let camera = *world.resource::<Camera>();
    let body = camera.focus.unwrap();
    let centre = world.get::<WorldPosition>(body).unwrap().0;
    let radius = world.get::<Radius>(body).unwrap().0;
    let LightSelection::Star(star) = *world.resource::<LightSelection>() else {
        panic!()
    };
    let up = (camera.position - centre).normalize();
    let to_light = (world.get::<WorldPosition>(star).unwrap().0 - centre).normalize();
    let forward = camera.forward();
    // Both directions flattened onto the local horizontal plane.
    let flat = |v: DVec3| (v - up * v.dot(up)).normalize();
    let (light_flat, view_flat) = (flat(to_light), flat(forward));
    // East of the light's azimuth is clockwise seen from above.
    let east_of_light = light_flat.cross(up);
    Relative {
        altitude_m: (camera.position - centre).length() - radius,
        light_elevation_deg: to_light.dot(up).asin().to_degrees(),
        pitch_deg: forward.dot(up).asin().to_degrees(),
        heading_deg: view_flat
            .dot(east_of_light)
            .atan2(view_flat.dot(light_flat))
            .to_degrees(),
    }
}

#[test]
fn same_view_puts_every_camera_alike_relative_to_its_body() {
    let same = SameView::default();
    let comparison = Comparison::new(
        &scene(),
        &[choice("Earth"), choice("Mars"), choice("Titan")],
        same,
        1,
    )
    .unwrap();
    assert_eq!(comparison.viewports.len(), 3);
    for viewport in &comparison.viewports {
        let Relative {
            altitude_m: altitude,
            light_elevation_deg: elevation,
            pitch_deg: pitch,
            ..
        } = relative(viewport);
        let name = &viewport.choice.body;
        assert!(
            (altitude - same.altitude_m).abs() < 0.01,
            "{name}: altitude {altitude}"
        );
        assert!(
            (elevation - same.sun_elevation_deg).abs() < 0.05,
            "{name}: light at {elevation}"
        );
        assert!(
            (pitch - same.pitch_deg).abs() < 0.01,
            "{name}: pitch {pitch}"
        );
    }
}

#[test]
fn a_variant_changes_only_its_viewport() {
    let mut thin = Atmosphere::earth();
    thin.rayleigh_scattering *= 0.25;
    let variant = ViewportChoice {
        variant: Some(thin),
        ..choice("Earth")
    };
    let comparison = Comparison::new(
        &scene(),
        &[choice("Earth"), variant],
        SameView::default(),
        1,
    )
    .unwrap();
    let atmosphere = |i: usize| {
        let sim = &comparison.viewports[i].sim;
        let earth = sim.world.resource::<Camera>().focus.unwrap();
        *sim.world.get::<Atmosphere>(earth).unwrap()
    };
    assert_eq!(atmosphere(0), Atmosphere::earth());
    assert_eq!(atmosphere(1), thin);
    let mut broken = thin;
    broken.mie_g = 2.0;
    let refused = Comparison::new(
        &scene(),
        &[ViewportChoice {
            variant: Some(broken),
            ..choice("Earth")
        }],
        SameView::default(),
        1,
    );
    let refused = refused.err().unwrap();
    assert!(
        matches!(&refused, CompareError::InvalidVariant { error, .. } if error.field == "mie_g"),
        "{refused}"
    );
    assert!(refused.to_string().contains("mie_g"), "{refused}");
    assert!(Comparison::new(&scene(), &[choice("Moon")], SameView::default(), 1).is_ok());
    assert!(Comparison::new(&scene(), &[], SameView::default(), 1).is_err());
    let unknown = Comparison::new(&scene(), &[choice("Vulcan")], SameView::default(), 1);
    let unknown = unknown.err().unwrap();
    assert!(matches!(unknown, CompareError::UnknownBody(_)), "{unknown}");
    assert!(unknown.to_string().contains("Vulcan"), "{unknown}");
}

/// The body's atmosphere and table as viewport `i`'s world holds them.
fn shown(comparison: &Comparison, i: usize) -> (Atmosphere, Vec<f32>) {
    let world = &comparison.viewports[i].sim.world;
    let body = world.resource::<Camera>().focus.unwrap();
    (
        *world.get::<Atmosphere>(body).unwrap(),
        world
            .get::<OpticalDepthTable>(body)
            .unwrap()
            .texels()
            .to_vec(),
    )
}

#[test]
fn editing_a_variant_live_rebuilds_only_its_viewports_table() {
    let mut comparison = Comparison::new(
        &scene(),
        &[choice("Earth"), choice("Earth"), choice("Moon")],
        SameView::default(),
        1,
    )
    .unwrap();
    comparison.update(0.0, &[]);
    let before: Vec<_> = (0..2).map(|i| shown(&comparison, i)).collect();
    let mut hazy = Atmosphere::earth();
    hazy.mie_scale_height *= 3.0;
    comparison.viewports[1].set_variant(Some(hazy)).unwrap();
    comparison.update(0.0, &[]);
    let built = |comparison: &Comparison, i: usize| {
        comparison.viewports[i]
            .sim
            .world
            .resource::<Timings>()
            .tables_built
    };
    assert_eq!((built(&comparison, 0), built(&comparison, 1)), (0, 1));
    assert_eq!(shown(&comparison, 0), before[0]);
    let (atmosphere, texels) = shown(&comparison, 1);
    assert_eq!(atmosphere, hazy);
    assert_ne!(texels, before[1].1);
    assert_eq!(comparison.viewports[1].choice.variant, Some(hazy));

    // Setting the same variant again rebuilds nothing.
    comparison.viewports[1].set_variant(Some(hazy)).unwrap();
    comparison.update(0.0, &[]);
    assert_eq!(built(&comparison, 1), 0);

    // An invalid edit is refused and the variant stays.
    let mut broken = hazy;
    broken.mie_extinction = broken.mie_scattering * 0.5;
    let refused = comparison.viewports[1].set_variant(Some(broken));
    assert!(refused.unwrap_err().to_string().contains("mie_extinction"));
    assert_eq!(shown(&comparison, 1).0, hazy);

    // Back to the body's own, which is the scene's.
    comparison.viewports[1].set_variant(None).unwrap();
    comparison.update(0.0, &[]);
    assert_eq!(shown(&comparison, 1), before[1]);
    assert_eq!(comparison.viewports[1].choice.variant, None);

    // The airless Moon has nothing to vary.
    let refused = comparison.viewports[2].set_variant(Some(hazy));
    let refused = refused.unwrap_err();
    assert!(
        matches!(refused, CompareError::NoAtmosphere(_)),
        "{refused}"
    );
    assert!(refused.to_string().contains("no atmosphere"), "{refused}");
    assert_eq!(comparison.viewports[2].own_atmosphere(), None);
}

#[test]
fn the_reference_runs_in_the_background_and_matches_scatter_reference() {
    for orders in [Orders::Single, Orders::All] {
        the_reference_matches_a_direct_call(orders);
    }
}

/// The reference job of a Mars viewport drawing `orders` computes each
/// vertex as the brute-force reference of those orders does.
fn the_reference_matches_a_direct_call(orders: Orders) {
    let same = SameView {
        altitude_m: 2.0e6,
        pitch_deg: -40.0,
        sun_elevation_deg: 30.0,
        ..SameView::default()
    };
    let mars = ViewportChoice {
        orders,
        ..choice("Mars")
    };
    let comparison = Comparison::new(&scene(), &[mars], same, 1).unwrap();
    let sim = &comparison.viewports[0].sim;
    let started = Instant::now();
    let job = ReferenceJob::start(sim).expect("Mars has colours to compare");
    // Starting returns at once; the work happens on its own thread.
    assert!(started.elapsed() < Duration::from_millis(500));
    while !job.finished() {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "the reference never finished"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(job.progress(), 1.0);
    let frame = job.frame(sim.frame());
    let mars = sim.world.resource::<Camera>().focus.unwrap();
    let drawn = frame.bodies.iter().find(|b| b.body == mars).unwrap();
    // Spot-check a vertex the reference touched against a direct call.
    let world = &sim.world;
    let shells = *world.get::<orrery_systems::mesh::Shells>(mars).unwrap();
    let shell = world
        .get::<orrery_systems::mesh::Shell>(shells.ground)
        .unwrap();
    let colours = world
        .get::<orrery_systems::colours::VertexColours>(shells.ground)
        .unwrap();
    let atmosphere = *world.get::<Atmosphere>(mars).unwrap();
    let ms = world.get::<MultipleScatteringTable>(mars).unwrap();
    let orientation = world
        .get::<orrery_systems::body::Orientation>(mars)
        .unwrap()
        .0;
    let centre = world.get::<WorldPosition>(mars).unwrap().0;
    let camera = (orientation.inverse() * (world.resource::<Camera>().position - centre)).as_vec3();
    let (mut checked, mut with_higher_orders) = (0, 0);
    for (i, &p) in shell.mesh.positions.iter().enumerate() {
        if drawn.lights[0].ground[i] != colours.lights[0].scattering[i] {
            let to_light = colours.lights[0].to_light;
            let expected = match orders {
                Orders::Single => scatter_reference(&atmosphere, camera, p, to_light),
                Orders::All => scatter_all_orders_reference(&atmosphere, ms, camera, p, to_light),
            };
            assert_eq!(drawn.lights[0].ground[i], expected, "{orders:?}");
            if orders == Orders::Single {
                assert_eq!(expected.multiple, Vec3::ZERO, "{expected:?}");
            }
            // Hidden vertices, and dust seen away from the sun, where the
            // expansion of the field is cut at zero, have none.
            with_higher_orders += (expected.multiple != Vec3::ZERO) as usize;
            checked += 1;
        }
    }
    assert!(checked > 0, "{orders:?}: the reference changed no vertex");
    assert_eq!(
        with_higher_orders > 0,
        orders == Orders::All,
        "{orders:?}: {with_higher_orders} of {checked} vertices have higher orders"
    );
}

#[test]
fn each_viewport_draws_its_own_orders() {
    let single = ViewportChoice {
        orders: Orders::Single,
        ..choice("Earth")
    };
    let mut comparison =
        Comparison::new(&scene(), &[single, choice("Earth")], SameView::default(), 1).unwrap();
    let sky = |comparison: &Comparison, i: usize| {
        let world = &comparison.viewports[i].sim.world;
        let earth = world.resource::<Camera>().focus.unwrap();
        let sky = world
            .get::<orrery_systems::mesh::Shells>(earth)
            .unwrap()
            .sky
            .unwrap();
        world
            .get::<orrery_systems::colours::VertexColours>(sky)
            .unwrap()
            .lights[0]
            .scattering
            .clone()
    };
    let (once, every) = (sky(&comparison, 0), sky(&comparison, 1));
    assert!(once.iter().all(|s| s.multiple == Vec3::ZERO));
    assert!(every.iter().any(|s| s.multiple.min_element() > 0.0));
    // The single scattering is the same in both.
    for (a, b) in once.iter().zip(every.iter()) {
        assert_eq!((a.rayleigh, a.mie), (b.rayleigh, b.mie));
    }
    comparison.viewports[0].set_orders(Orders::All);
    assert_eq!(comparison.viewports[0].choice.orders, Orders::All);
    comparison.update(0.0, &[]);
    assert_eq!(sky(&comparison, 0), sky(&comparison, 1));
}

fn earth_mars_titan(same: SameView) -> Comparison {
    Comparison::new(
        &scene(),
        &[choice("Earth"), choice("Mars"), choice("Titan")],
        same,
        1,
    )
    .unwrap()
}

fn assert_close(found: f64, expected: f64, tolerance: f64, what: &str) {
    assert!(
        (found - expected).abs() < tolerance,
        "{what}: {found}, expected {expected}"
    );
}

#[test]
fn a_drag_turns_every_viewport_alike_relative_to_its_horizon() {
    let mut comparison = earth_mars_titan(SameView::default());
    let before: Vec<Relative> = comparison.viewports.iter().map(relative).collect();
    for r in &before {
        assert_close(r.heading_deg, 0.0, 0.05, "heading before");
    }
    // Right and up, as the camera on the ground turns for the same drag.
    let drag = Vec2::new(120.0, -40.0);
    comparison.turn(drag);
    comparison.update(0.0, &[]);
    let turn_deg = (f64::from(drag.x) * DRAG_RAD_PER_PX).to_degrees();
    let tilt_deg = (f64::from(drag.y) * DRAG_RAD_PER_PX).to_degrees();
    let same = comparison.same_view;
    assert_close(same.heading_deg, turn_deg, 1e-9, "shared heading");
    assert_close(same.pitch_deg, 8.0 + tilt_deg, 1e-9, "shared pitch");
    for (viewport, old) in comparison.viewports.iter().zip(&before) {
        let new = relative(viewport);
        let name = &viewport.choice.body;
        assert_close(new.heading_deg, turn_deg, 0.05, name);
        assert_close(new.pitch_deg, old.pitch_deg + tilt_deg, 0.05, name);
        // Turning the head moves neither the camera nor the light.
        assert_close(new.altitude_m, old.altitude_m, 1e-3, name);
        assert_close(new.light_elevation_deg, old.light_elevation_deg, 1e-6, name);
    }
    // A full turn and more comes back round, and the pitch stops short of
    // the nadir (a drag up looks down, as it does on the ground).
    comparison.turn(Vec2::new(
        (std::f64::consts::TAU / DRAG_RAD_PER_PX) as f32,
        -1.0e5,
    ));
    assert!((-180.0..=180.0).contains(&comparison.same_view.heading_deg));
    assert_close(comparison.same_view.heading_deg, turn_deg, 1e-3, "wrapped");
    assert!(comparison.same_view.pitch_deg > -90.0);
    comparison.update(0.0, &[]);
    for viewport in &comparison.viewports {
        let r = relative(viewport);
        assert_close(r.heading_deg, turn_deg, 0.05, &viewport.choice.body);
        assert!(r.pitch_deg > -89.0 && r.pitch_deg < -85.0, "{r:?}");
    }
}

#[test]
fn the_shared_view_changes_live_and_refuses_the_impossible() {
    let mut comparison = earth_mars_titan(SameView::default());
    // The cheap path: only the cameras move.
    let mut same = comparison.same_view;
    same.altitude_m = 500.0;
    same.fov_deg = 40.0;
    same.heading_deg = -30.0;
    comparison.set_same_view(same).unwrap();
    comparison.update(0.0, &[]);
    for viewport in &comparison.viewports {
        let r = relative(viewport);
        let name = &viewport.choice.body;
        assert_close(r.altitude_m, 500.0, 0.01, name);
        assert_close(r.heading_deg, -30.0, 0.05, name);
        let camera = viewport.sim.world.resource::<Camera>();
        assert_close(camera.fov_y_rad.to_degrees(), 40.0, 1e-9, name);
        assert_close(
            f64::from(viewport.sim.frame().camera.fov_y_radians).to_degrees(),
            40.0,
            1e-4,
            name,
        );
    }
    // A new light elevation places every viewport again.
    same.sun_elevation_deg = 20.0;
    comparison.set_same_view(same).unwrap();
    for viewport in &comparison.viewports {
        let r = relative(viewport);
        let name = &viewport.choice.body;
        assert_close(r.light_elevation_deg, 20.0, 0.05, name);
        assert_close(r.altitude_m, 500.0, 0.01, name);
        assert_close(r.heading_deg, -30.0, 0.05, name);
    }
    // At 80 degrees latitude a light on a body tilted at most 27 degrees
    // never climbs past 37 degrees.
    let mut impossible = same;
    impossible.latitude_deg = 80.0;
    impossible.sun_elevation_deg = 60.0;
    let error = comparison.set_same_view(impossible).unwrap_err();
    assert!(error.to_string().contains("never reaches"), "{error}");
    assert_eq!(comparison.same_view, same);
    for viewport in &comparison.viewports {
        assert_close(
            relative(viewport).light_elevation_deg,
            20.0,
            0.05,
            &viewport.choice.body,
        );
    }
}

#[test]
fn exposure_follows_each_bodys_light_unless_told_otherwise() {
    let same = SameView::default();
    let comparison = earth_mars_titan(same);
    let exposure = |c: &Comparison, i: usize| f64::from(c.viewports[i].sim.frame().camera.exposure);
    // The Sun's irradiance falls as the inverse square of the distance: the
    // Earth is within 2 % of 1 AU, Saturn (and so Titan) 9.0 to 10.1 AU out.
    let earth = exposure(&comparison, 0) / f64::from(same.exposure);
    assert!((0.96..1.04).contains(&earth), "Earth's exposure × {earth}");
    let titan = exposure(&comparison, 2) / exposure(&comparison, 0);
    assert!(
        (9.0f64.powi(2) * 0.96..10.1f64.powi(2) * 1.04).contains(&titan),
        "Titan × {titan}"
    );
    // Mars: 1.38 to 1.67 AU.
    let mars = exposure(&comparison, 1) / exposure(&comparison, 0);
    assert!(
        (1.38f64.powi(2) * 0.96..1.67f64.powi(2) * 1.04).contains(&mars),
        "Mars × {mars}"
    );

    let mut fixed = earth_mars_titan(same);
    fixed
        .set_same_view(SameView {
            exposure_per_light: false,
            ..same
        })
        .unwrap();
    fixed.update(0.0, &[]);
    for i in 0..3 {
        assert_eq!(exposure(&fixed, i), f64::from(same.exposure));
    }
}

#[test]
fn each_viewport_gets_its_own_size_and_stars_are_refused() {
    let mut comparison = earth_mars_titan(SameView::default());
    let sizes = [
        Viewport {
            width_px: 426,
            height_px: 720,
        },
        Viewport {
            width_px: 425,
            height_px: 720,
        },
    ];
    comparison.update(0.0, &sizes);
    let size = |i: usize| *comparison.viewports[i].sim.world.resource::<Viewport>();
    assert_eq!(size(0), sizes[0]);
    assert_eq!(size(1), sizes[1]);
    // Past the end of the sizes, a viewport keeps its own.
    assert_eq!(size(2), Viewport::default());
    let star = Comparison::new(&scene(), &[choice("Sun")], SameView::default(), 1);
    assert!(star.err().unwrap().to_string().contains("is a star"));
}

#[test]
fn the_wheel_moves_every_viewport_up_or_down_alike() {
    let mut comparison = earth_mars_titan(SameView {
        altitude_m: 1_000.0,
        ..SameView::default()
    });
    // Five steps out: the altitude grows by 1 / 0.85^5, about 2.25 times.
    comparison.zoom(-5.0);
    let expected = 1_000.0 / 0.85f64.powi(5);
    assert_close(
        comparison.same_view.altitude_m,
        expected,
        1e-9,
        "shared altitude",
    );
    comparison.update(0.0, &[]);
    for viewport in &comparison.viewports {
        let altitude = relative(viewport).altitude_m;
        assert_close(altitude, expected, 1e-3, &viewport.choice.body);
    }
    // Never below the ground's 2 m, nor for a NaN step.
    comparison.zoom(1e4);
    assert_eq!(comparison.same_view.altitude_m, 2.0);
    comparison.zoom(f32::NAN);
    assert_eq!(comparison.same_view.altitude_m, 2.0);
}

/// The names of the bodies in a viewport's frame data.
fn drawn(viewport: &CompareViewport) -> Vec<String> {
    let world = &viewport.sim.world;
    viewport
        .sim
        .frame()
        .bodies
        .iter()
        .map(|b| world.get::<Name>(b.body).unwrap().to_string())
        .collect()
}

#[test]
fn a_viewport_without_the_moon_has_none_and_everything_else_where_it_was() {
    let mut comparison = Comparison::new(
        &scene(),
        &[choice("Earth"), choice("Earth").without(&["Moon"])],
        SameView::default(),
        1,
    )
    .unwrap();
    let [full, without] = &mut comparison.viewports[..] else {
        panic!()
    };
    assert!(without.sim.body_named("Moon").is_err());
    assert_eq!(without.choice.left_out, ["Moon"]);
    // The same camera in both, between the Earth and the Moon, facing the
    // Moon, with the Earth behind.
    let earth = full.sim.body_named("Earth").unwrap();
    let moon = full.sim.body_named("Moon").unwrap();
    let position = |sim: &orrery_systems::simulation::Simulation, body| {
        sim.world.get::<WorldPosition>(body).unwrap().0
    };
    let (earth_at, moon_at) = (position(&full.sim, earth), position(&full.sim, moon));
    let without_earth = without.sim.body_named("Earth").unwrap();
    assert_eq!(position(&without.sim, without_earth), earth_at);
    let camera = earth_at + (moon_at - earth_at) * 0.5;
    let rig = CameraRig::Absolute {
        position_m: camera,
        orientation: look_rotation(moon_at - camera, DVec3::Y),
    };
    for viewport in [&mut *full, &mut *without] {
        viewport.sim.world.insert_resource(rig);
        viewport.sim.update(0.0);
    }
    let (seen, seen_without) = (drawn(full), drawn(without));
    assert!(seen.iter().any(|n| n == "Moon"), "{seen:?}");
    let expected: Vec<String> = seen.into_iter().filter(|n| n != "Moon").collect();
    assert_eq!(seen_without, expected);
}

#[test]
fn leaving_out_what_cannot_be_left_out_says_why() {
    let refused = |left_out: &[&str]| {
        Comparison::new(
            &scene(),
            &[choice("Earth").without(left_out)],
            SameView::default(),
            1,
        )
        .err()
        .expect("refused")
    };
    let unknown = refused(&["Moon", "Vulcan"]);
    assert!(
        matches!(&unknown, CompareError::LeftOut { left_out, problem: LeftOutProblem::Unknown { .. }, .. } if left_out == "Vulcan"),
        "{unknown}"
    );
    let message = unknown.to_string();
    assert!(
        message.starts_with("Earth without Vulcan: ") && message.contains("Moon, Mars"),
        "{message}"
    );
    let own = refused(&["Earth"]);
    assert!(
        matches!(
            own,
            CompareError::LeftOut {
                problem: LeftOutProblem::OwnBody,
                ..
            }
        ),
        "{own}"
    );
    let orphan = refused(&["Saturn"]);
    assert_eq!(
        orphan.to_string(),
        "Earth without Saturn: Titan orbits Saturn, so leave Titan out too"
    );
    // With its moon as well it goes.
    let comparison = Comparison::new(
        &scene(),
        &[choice("Earth").without(&["Saturn", "Titan"])],
        SameView::default(),
        1,
    )
    .unwrap();
    let mut sim = comparison.viewports.into_iter().next().unwrap().sim;
    assert!(sim.body_named("Saturn").is_err() && sim.body_named("Titan").is_err());
    assert!(sim.body_named("Moon").is_ok());
}

fn eclipse_view() -> ViewSpec {
    let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets");
    ViewSpec::load(&assets.join("views/earth_total_eclipse.ron")).unwrap()
}

/// The camera's position relative to the centre of its viewport's Earth,
/// metres.
fn camera_from_earth(sim: &mut Simulation) -> DVec3 {
    let earth = sim.body_named("Earth").unwrap();
    let centre = sim.world.get::<WorldPosition>(earth).unwrap().0;
    sim.world.resource::<Camera>().position - centre
}

/// Sunlight reaching the Earth's ground at the vertex nearest the camera,
/// in a viewport's frame data, summed over the channels.
/// The sky's light on the Earth's ground vertex nearest the camera, summed
/// over RGB, and the Earth's first light's occluders' radii (metres): what
/// the frame tells of the eclipse there (the ground's direct sunlight is
/// eclipsed per pixel, in the shader, from those occluders).
fn earth_eclipse_below_camera(viewport: &CompareViewport) -> (f32, Vec<f32>) {
    let world = &viewport.sim.world;
    let earth = viewport
        .sim
        .frame()
        .bodies
        .iter()
        .find(|b| world.get::<Name>(b.body).map(|n| n.as_str()) == Some("Earth"))
        .expect("the Earth drawn");
    let nearest = (0..earth.ground.positions.len())
        .min_by(|&a, &b| {
            let distance = |i: usize| {
                earth
                    .uniform
                    .world_position(earth.ground.positions[i])
                    .length()
            };
            distance(a).total_cmp(&distance(b))
        })
        .unwrap();
    let light = &earth.lights[0];
    let skylight = light.ground_skylight[nearest];
    let occluders = light
        .uniform
        .occluders
        .iter()
        .map(|o| o[3])
        .filter(|&r| r > 0.0);
    (skylight.x + skylight.y + skylight.z, occluders.collect())
}

#[test]
fn a_view_places_each_viewport_at_its_moment_and_place_even_without_the_moon() {
    let scene = scene();
    let view = eclipse_view();
    // Placed at sunset first, as compare mode opens, which turns each
    // Earth: the view must not inherit that turn.
    let mut comparison = Comparison::new(
        &scene,
        &[choice("Earth"), choice("Earth").without(&["Moon"])],
        SameView::default(),
        // Vertices a few hundred kilometres apart, so that the one nearest
        // the camera is well inside the Moon's penumbra.
        4,
    )
    .unwrap();
    comparison.place_view(&view).unwrap();
    // The reference: the view applied to the whole scene, as the window
    // applies it.
    let mut reference = Simulation::new(&scene, 1);
    view.apply(&mut reference).unwrap();
    let expected = camera_from_earth(&mut reference);
    for viewport in &mut comparison.viewports {
        let sim = &mut viewport.sim;
        assert_eq!(sim.world.resource::<Clock>().time_s, view.time_s);
        let found = camera_from_earth(sim);
        assert!((found - expected).length() < 1e-3, "{found} vs {expected}");
        let camera = *sim.world.resource::<Camera>();
        assert_eq!(camera.exposure, view.exposure);
        assert_close(camera.fov_y_rad.to_degrees(), view.fov_deg, 1e-9, "fov");
    }
    let [full, without] = &mut comparison.viewports[..] else {
        panic!()
    };
    // The view faces the horizon, away from the Sun and the Moon before it.
    assert!(full.sim.body_named("Moon").is_ok());
    assert!(
        !drawn(without).iter().any(|n| n == "Moon"),
        "{:?}",
        drawn(without)
    );
    // The Moon's shadow on the ground below: the sky's light there well
    // under that of the same moment without the Moon, and the Moon handed
    // to the ground's shading as the one occluder.
    let (eclipsed, moon) = earth_eclipse_below_camera(full);
    let (daylight, none) = earth_eclipse_below_camera(without);
    assert!(eclipsed < 0.2 * daylight, "{eclipsed} vs {daylight}");
    assert_eq!(moon, vec![1.7374e6]);
    assert!(none.is_empty(), "{none:?}");
}

#[test]
fn after_a_view_drags_and_controls_go_on_from_it_until_the_light_elevation_changes() {
    let view = eclipse_view();
    let CameraSpec::Body {
        latitude_deg,
        pitch_deg,
        altitude_m,
        ..
    } = view.camera
    else {
        panic!()
    };
    let mut comparison = Comparison::with_view(
        &scene(),
        &[choice("Earth"), choice("Earth").without(&["Moon"])],
        &view,
        1,
    )
    .unwrap();
    let same = comparison.same_view;
    assert_eq!(
        (
            same.altitude_m,
            same.latitude_deg,
            same.pitch_deg,
            same.fov_deg
        ),
        (altitude_m, latitude_deg, pitch_deg, view.fov_deg)
    );
    assert_eq!(
        (same.exposure, same.exposure_per_light),
        (view.exposure, false)
    );
    // The shared heading and light elevation are the camera's, measured
    // from the light.
    let placed = relative(&comparison.viewports[0]);
    assert_close(same.heading_deg, placed.heading_deg, 1e-6, "heading");
    assert_close(
        same.sun_elevation_deg,
        placed.light_elevation_deg,
        1e-6,
        "elevation",
    );
    assert_eq!(comparison.placed_by(), Some(&view));

    comparison.turn(Vec2::new(40.0, 0.0));
    comparison.zoom(-2.0);
    let mut brighter = comparison.same_view;
    brighter.exposure = 30.0;
    comparison.set_same_view(brighter).unwrap();
    comparison.update(0.0, &[]);
    let turn_deg = (40.0 * DRAG_RAD_PER_PX).to_degrees();
    for viewport in &comparison.viewports {
        let moved = relative(viewport);
        assert_close(
            moved.heading_deg,
            placed.heading_deg + turn_deg,
            1e-6,
            "heading",
        );
        assert_close(moved.pitch_deg, pitch_deg, 1e-6, "pitch");
        assert!(moved.altitude_m > altitude_m, "{moved:?}");
        let world = &viewport.sim.world;
        assert_eq!(world.resource::<Clock>().time_s, view.time_s);
        assert_eq!(world.resource::<Camera>().exposure, 30.0);
    }
    assert_eq!(comparison.placed_by(), Some(&view));

    // A new light elevation is the shared rule's, at the view's moment.
    let mut evening = comparison.same_view;
    evening.sun_elevation_deg = 3.0;
    comparison.set_same_view(evening).unwrap();
    comparison.update(0.0, &[]);
    assert_eq!(comparison.placed_by(), None);
    for viewport in &comparison.viewports {
        let world = &viewport.sim.world;
        assert_eq!(world.resource::<Clock>().time_s, view.time_s);
        assert_close(
            relative(viewport).light_elevation_deg,
            3.0,
            1e-6,
            "elevation",
        );
    }
}

#[test]
fn a_view_from_a_fixed_world_position_is_refused() {
    let view = ViewSpec {
        camera: CameraSpec::Absolute {
            position_m: [0.0, 0.0, 1e12],
            look_at_m: [0.0; 3],
            up: None,
        },
        ..eclipse_view()
    };
    let refused = Comparison::with_view(&scene(), &[choice("Earth")], &view, 1).err();
    assert_eq!(refused, Some(CompareError::AbsoluteCamera));
}
