//! A frame drawn offscreen at 1280 × 720 with the ground's generators and
//! with the same scene's bodies painted flat, on whatever adapter the
//! machine has (the README's figures are llvmpipe's): what the procedural
//! ground costs the renderer, apart from the schedule, which it leaves
//! alone.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use orrery::gpu::{self, Gpu};
use orrery::offscreen::Headless;
use orrery_systems::camera::Viewport;
use orrery_systems::mesh::DEFAULT_SUBDIVISIONS;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::view::ViewSpec;

const SIZE: (u32, u32) = (1280, 720);

fn frame(c: &mut Criterion) {
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.describe());
    let mut headless = Headless::new(gpu).unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::load(Path::new("assets/solar_system.ron")).expect("the default scene");
    let mut flat = scene.clone();
    for body in &mut flat.bodies {
        body.surface = None;
    }
    let mut group = c.benchmark_group("ground_frame");
    group.sample_size(10);
    for view in ["earth_low", "earth_day", "moon_ground"] {
        let spec =
            ViewSpec::load(Path::new(&format!("assets/views/{view}.ron"))).expect("a shipped view");
        for (name, scene) in [("flat", &flat), ("surfaces", &scene)] {
            let mut sim = Simulation::new(scene, DEFAULT_SUBDIVISIONS);
            sim.world.insert_resource(Viewport {
                width_px: SIZE.0,
                height_px: SIZE.1,
            });
            spec.apply(&mut sim).expect("the view fits the scene");
            let frame = sim.frame().clone();
            // The first frame bakes the grounds in view.
            headless.render(&frame, SIZE.0, SIZE.1).expect("a frame");
            group.bench_function(format!("{view}/{name}"), |b| {
                b.iter(|| headless.render(&frame, SIZE.0, SIZE.1).expect("a frame"))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
