//! The whole per-frame schedule on the default scene at the default mesh
//! size, with the camera orbiting the Earth-like planet and time running,
//! with every order of scattering (the default) and with single scattering.
//!
//! `cargo bench -p orrery-systems --bench schedule` prints criterion's
//! figures, then a Markdown table of the mean CPU time per system with
//! every order.

use std::path::PathBuf;
use std::time::Duration;

use bevy_ecs::name::Name;
use criterion::Criterion;
use glam::Vec2;
use orrery_systems::camera::{BodyView, CameraInput, CameraRig};
use orrery_systems::clock::Clock;
use orrery_systems::mesh::DEFAULT_SUBDIVISIONS;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::tables::{Orders, ScatterSettings};
use orrery_systems::timings::Timings;

const FRAME_S: f64 = 1.0 / 60.0;

/// The default scene with the whole Earth in view from 12 000 km, looking
/// at its centre, the clock at 1000x, warmed up so the tables exist. With
/// the whole disc on screen this is the most vertices one planet needs.
fn moving_scene() -> Simulation {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/solar_system.ron");
    let scene = Scene::load(&path).expect("the default scene loads");
    let mut sim = Simulation::new(&scene, DEFAULT_SUBDIVISIONS);
    let mut names = sim.world.query::<(bevy_ecs::entity::Entity, &Name)>();
    let earth = names
        .iter(&sim.world)
        .find(|(_, name)| name.as_str() == "Earth")
        .map(|(entity, _)| entity)
        .expect("the default scene has the Earth");
    let view = BodyView::orbit(earth, 1.2e7);
    sim.world.insert_resource(CameraRig::Body(view));
    sim.world.resource_mut::<Clock>().rate = 1000.0;
    sim.update(FRAME_S);
    sim
}

/// One frame with the camera dragged a little, as a user orbiting does.
fn moving_frame(sim: &mut Simulation) {
    sim.world.resource_mut::<CameraInput>().drag_px = Vec2::new(3.0, 0.5);
    sim.update(FRAME_S);
}

fn schedule(c: &mut Criterion) {
    for (name, orders) in [
        ("every order", Orders::All),
        ("single scattering", Orders::Single),
    ] {
        let mut sim = moving_scene();
        sim.world.resource_mut::<ScatterSettings>().orders = orders;
        sim.update(FRAME_S);
        c.bench_function(
            &format!("frame/default scene, camera moving, {name}"),
            |b| b.iter(|| moving_frame(&mut sim)),
        );
    }
}

/// Mean per-system CPU time over `frames` frames, as a Markdown table.
fn print_per_system(frames: u32) {
    let mut sim = moving_scene();
    let mut totals: Vec<(&'static str, Duration)> = Vec::new();
    let mut vertex_colours = 0u64;
    for _ in 0..frames {
        moving_frame(&mut sim);
        let timings = sim.world.resource::<Timings>();
        vertex_colours += timings.vertex_colours;
        for &(name, time) in &timings.systems {
            match totals.iter_mut().find(|(n, _)| *n == name) {
                Some(entry) => entry.1 += time,
                None => totals.push((name, time)),
            }
        }
    }
    println!("\n| system | mean CPU time per frame |\n|---|---|");
    let mut sum = Duration::ZERO;
    for (name, total) in &totals {
        println!(
            "| `{name}` | {:.3} ms |",
            total.as_secs_f64() * 1e3 / frames as f64
        );
        sum += *total;
    }
    println!(
        "| all systems | {:.3} ms |",
        sum.as_secs_f64() * 1e3 / frames as f64
    );
    println!(
        "\nVertex colours per frame: {}",
        vertex_colours / frames as u64
    );
}

fn main() {
    let mut criterion = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5))
        .sample_size(20)
        .configure_from_args();
    schedule(&mut criterion);
    criterion.final_summary();
    print_per_system(200);
}
