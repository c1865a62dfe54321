//! Table build time, vertex colours per second on one core and on all (single
//! scattering, and every order beside it), the
//! reference's cost per vertex, and the error against the reference; after
//! criterion's own report it prints the whole as Markdown tables, with the
//! speeds for every instruction set the CPU has.
//!
//! `cargo bench -p orrery-systems --bench atmosphere`

use std::time::Duration;

mod support;

use criterion::{BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use orrery_systems::atmosphere::accuracy::{ErrorStats, presets, scatter_errors, standard_views};
use orrery_systems::atmosphere::{
    Atmosphere, InstructionSet, MultipleScatteringTable, OpticalDepthTable, Scattering,
    TableLayout, scatter_all_orders_many, scatter_many, scatter_reference,
};
use support::{body_vertices, seconds_per_call};

const LAYOUTS: [TableLayout; 2] = [TableLayout::Horizon, TableLayout::Uniform];
const SIZES: [usize; 2] = [128, 256];
const SAMPLES: [u32; 4] = [3, 4, 8, 16];

/// A camera in orbit, three planet radii out, with the sun 45 degrees off.
fn orbit(atmosphere: &Atmosphere) -> (Vec3, Vec3) {
    (
        Vec3::new(0.0, 0.0, 3.0 * atmosphere.planet_radius),
        Vec3::new(
            std::f32::consts::FRAC_1_SQRT_2,
            0.0,
            std::f32::consts::FRAC_1_SQRT_2,
        ),
    )
}

fn single_thread() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool")
}

/// Single scattering without `ms`, every order with it.
fn colour_all(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    ms: Option<&MultipleScatteringTable>,
    samples: u32,
    vertices: &[Vec3],
    out: &mut [Scattering],
) {
    let (camera, to_light) = orbit(atmosphere);
    match ms {
        None => scatter_many(atmosphere, table, camera, to_light, samples, vertices, out),
        Some(ms) => scatter_all_orders_many(
            atmosphere, table, ms, camera, to_light, samples, vertices, out,
        ),
    }
}

fn earth_ms() -> MultipleScatteringTable {
    MultipleScatteringTable::new(&Atmosphere::earth(), Vec3::splat(0.3)).unwrap()
}

fn bench(c: &mut Criterion) {
    let earth = Atmosphere::earth();
    let mut group = c.benchmark_group("table_build");
    for layout in LAYOUTS {
        for size in SIZES {
            group.bench_with_input(
                BenchmarkId::new(format!("{layout:?}"), size),
                &size,
                |b, &size| {
                    b.iter(|| OpticalDepthTable::with_size(&earth, size, size, layout).unwrap())
                },
            );
        }
    }
    group.finish();

    let table = OpticalDepthTable::new(&earth).unwrap();
    let vertices = body_vertices(&earth);
    let mut out = vec![Scattering::NONE; vertices.len()];
    let one = single_thread();
    let ms = earth_ms();
    for (name, ms) in [
        ("scatter_many", None),
        ("scatter_all_orders_many", Some(&ms)),
    ] {
        let mut group = c.benchmark_group(name);
        group.throughput(Throughput::Elements(vertices.len() as u64));
        for samples in SAMPLES {
            group.bench_function(BenchmarkId::new("all_cores", samples), |b| {
                b.iter(|| colour_all(&earth, &table, ms, samples, &vertices, &mut out))
            });
            group.bench_function(BenchmarkId::new("one_core", samples), |b| {
                b.iter(|| {
                    one.install(|| colour_all(&earth, &table, ms, samples, &vertices, &mut out))
                })
            });
        }
        group.finish();
    }

    let (camera, to_light) = orbit(&earth);
    c.bench_function("reference_per_vertex", |b| {
        b.iter(|| scatter_reference(&earth, camera, vertices[20_481], to_light))
    });
}

fn print_summary() {
    let earth = Atmosphere::earth();
    println!("\n| table build (Earth) | instructions | 128² | 256² |\n| --- | --- | --- | --- |");
    for layout in LAYOUTS {
        for set in InstructionSet::supported() {
            let ms = SIZES.map(|size| {
                1e3 * set.limit(|| {
                    seconds_per_call(|| {
                        drop(OpticalDepthTable::with_size(&earth, size, size, layout).unwrap())
                    })
                })
            });
            println!(
                "| {layout:?} | {set:?} | {:.2} ms | {:.2} ms |",
                ms[0], ms[1]
            );
        }
    }

    let table = OpticalDepthTable::new(&earth).unwrap();
    let vertices = body_vertices(&earth);
    let mut out = vec![Scattering::NONE; vertices.len()];
    let one = single_thread();
    let ms = earth_ms();
    println!(
        "\n| samples | instructions | orders | vertex colours/s, 1 core | all {} cores |\n| --- | --- | --- | --- | --- |",
        rayon::current_num_threads()
    );
    for samples in SAMPLES {
        for set in InstructionSet::supported() {
            for (orders, ms) in [("single", None), ("all", Some(&ms))] {
                let rate = |seconds: f64| vertices.len() as f64 / seconds / 1e6;
                let colour = |out: &mut [Scattering]| {
                    set.limit(|| colour_all(&earth, &table, ms, samples, &vertices, out))
                };
                let single = rate(seconds_per_call(|| one.install(|| colour(&mut out))));
                let all = rate(seconds_per_call(|| colour(&mut out)));
                println!("| {samples} | {set:?} | {orders} | {single:.1} M | {all:.1} M |");
            }
        }
    }

    let (camera, to_light) = orbit(&earth);
    let reference = seconds_per_call(|| {
        std::hint::black_box(scatter_reference(
            &earth,
            camera,
            vertices[20_481],
            to_light,
        ));
    });
    println!("\nreference: {:.2} ms per vertex", reference * 1e3);

    println!(
        "\n| atmosphere | layout | samples | median error | 99th percentile |\n| --- | --- | --- | --- | --- |"
    );
    for (name, atmosphere) in presets() {
        let views = standard_views(&atmosphere, 60);
        for layout in LAYOUTS {
            let table = OpticalDepthTable::with_size(&atmosphere, 256, 256, layout).unwrap();
            for samples in [3, 4, 8, 16, 64] {
                let stats = ErrorStats::of(scatter_errors(&atmosphere, &table, samples, &views));
                println!(
                    "| {name} | {layout:?} | {samples} | {:.2} % | {:.2} % |",
                    stats.median * 100.0,
                    stats.p99 * 100.0
                );
            }
        }
    }
}

fn main() {
    let mut criterion = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(10)
        .configure_from_args();
    bench(&mut criterion);
    criterion.final_summary();
    print_summary();
}
