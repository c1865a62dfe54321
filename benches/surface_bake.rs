//! The GPU bake of a procedural ground (`render::surface`): every face and
//! mip level of a body's cube textures, on whatever adapter the machine has
//! (the README's figures are llvmpipe's). A bake runs when a body first
//! comes into view, when its size on screen outgrows the last one, and
//! after each edit of its generator.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use orrery::gpu::{self, Gpu};
use orrery::render::surface::{Bake, Baker, Picture};
use orrery_systems::frame::SurfaceUniform;
use orrery_systems::surface::{SurfaceGenerator, SurfaceSpec};

fn bake(c: &mut Criterion) {
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.describe());
    let baker = Baker::new(&gpu.device);
    let picture = Picture::new(&gpu.device, &gpu.queue, None);
    let worlds = [
        (
            "terran",
            SurfaceSpec::Terran {
                seed: 1,
                sea_level: 0.71,
                ice_caps_deg: 66.0,
            },
            6.371e6,
        ),
        (
            "cratered",
            SurfaceSpec::Cratered {
                seed: 2,
                maria: 0.16,
                craters: 0.3,
            },
            1.7374e6,
        ),
    ];
    let mut group = c.benchmark_group("surface_bake");
    group.sample_size(10);
    for (name, spec, radius_m) in worlds {
        let generator = SurfaceGenerator::new(spec);
        for texels in [64, 256] {
            let uniform =
                SurfaceUniform::new(Some(&generator), false, radius_m, DVec3::Y * 1e8, texels);
            group.bench_function(format!("{name}/{texels}"), |b| {
                b.iter(|| {
                    let bake = Bake::new(&gpu.device, uniform.kind[2], uniform.kind[3]);
                    let mut encoder = gpu
                        .device
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
                    bake.record(&gpu.device, &baker, &mut encoder, &uniform, &picture.view);
                    gpu.queue.submit([encoder.finish()]);
                    gpu.device
                        .poll(wgpu::PollType::wait_indefinitely())
                        .expect("the device answers");
                    bake
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bake);
criterion_main!(benches);
