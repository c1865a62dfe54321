//! What an eclipse costs the vertex colours: the Earth's ground and sky
//! coloured from orbit with no occluder, through the eclipsed path with an
//! empty list (the broad phase found none), and with the Moon's penumbra on
//! the disc; single scattering and every order, at 4 and 16 samples. After
//! criterion's report it prints the ratios as a Markdown table.
//!
//! `cargo bench -p orrery-systems --bench eclipse`

use std::time::Duration;

mod support;

use criterion::{BenchmarkId, Criterion, Throughput};
use glam::{DVec3, Vec3};
use orrery_systems::atmosphere::{
    Atmosphere, MultipleScatteringTable, Occlusion, OpticalDepthTable, Scattering,
    scatter_all_orders_many, scatter_eclipsed_many, scatter_many,
};
use orrery_systems::eclipse::Occluder;
use support::{body_vertices, seconds_per_call};

/// The camera three radii out, the Sun 45 degrees off it, and the Moon
/// between them with its penumbra's edge across the middle of the disc.
fn scene(atmosphere: &Atmosphere) -> (Vec3, Vec3, Occlusion) {
    let camera = Vec3::new(0.0, 0.0, 3.0 * atmosphere.planet_radius);
    let to_light = Vec3::new(1.0, 0.0, 1.0).normalize();
    let light = to_light.as_dvec3();
    let moon = Occlusion {
        star_centre: light * 1.496e11,
        star_radius: 6.957e8,
        occluders: vec![Occluder {
            centre: light * 3.84e8 + DVec3::Y * 3.0e6,
            radius: 1.7374e6,
        }],
    };
    (camera, to_light, moon)
}

/// The three cases: no occluder (today's path), the eclipsed path with none,
/// and with the Moon.
const CASES: [&str; 3] = ["uneclipsed", "no_candidate", "moon"];

fn colour(
    case: &str,
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    ms: Option<&MultipleScatteringTable>,
    samples: u32,
    vertices: &[Vec3],
    out: &mut [Scattering],
) {
    let (camera, to_light, moon) = scene(atmosphere);
    let occlusion = match case {
        "uneclipsed" => {
            return match ms {
                None => scatter_many(atmosphere, table, camera, to_light, samples, vertices, out),
                Some(ms) => scatter_all_orders_many(
                    atmosphere, table, ms, camera, to_light, samples, vertices, out,
                ),
            };
        }
        "no_candidate" => Occlusion {
            occluders: Vec::new(),
            ..moon
        },
        _ => moon,
    };
    scatter_eclipsed_many(
        atmosphere, table, ms, camera, to_light, samples, &occlusion, vertices, out,
    );
}

fn bench(c: &mut Criterion) {
    let earth = Atmosphere::earth();
    let table = OpticalDepthTable::new(&earth).unwrap();
    let ms = MultipleScatteringTable::new(&earth, Vec3::splat(0.3)).unwrap();
    let vertices = body_vertices(&earth);
    let mut out = vec![Scattering::NONE; vertices.len()];
    for (orders, ms) in [("single", None), ("all_orders", Some(&ms))] {
        let mut group = c.benchmark_group(format!("eclipse_{orders}"));
        group.throughput(Throughput::Elements(vertices.len() as u64));
        for samples in [4, 16] {
            for case in CASES {
                group.bench_function(BenchmarkId::new(case, samples), |b| {
                    b.iter(|| colour(case, &earth, &table, ms, samples, &vertices, &mut out))
                });
            }
        }
        group.finish();
    }
}

fn print_summary() {
    let earth = Atmosphere::earth();
    let table = OpticalDepthTable::new(&earth).unwrap();
    let ms = MultipleScatteringTable::new(&earth, Vec3::splat(0.3)).unwrap();
    let vertices = body_vertices(&earth);
    let mut out = vec![Scattering::NONE; vertices.len()];
    println!(
        "\n| orders | samples | uneclipsed | no candidate | the Moon | Moon / uneclipsed |\n| --- | --- | --- | --- | --- | --- |"
    );
    for (orders, ms) in [("single", None), ("all", Some(&ms))] {
        for samples in [4, 16] {
            // Alternated, so that the machine's drift falls on all three alike.
            let mut best = [f64::INFINITY; 3];
            for _ in 0..3 {
                for (best, case) in best.iter_mut().zip(CASES) {
                    let seconds = seconds_per_call(|| {
                        colour(case, &earth, &table, ms, samples, &vertices, &mut out)
                    });
                    *best = best.min(seconds);
                }
            }
            let ms_of = |s: f64| s * 1e3;
            println!(
                "| {orders} | {samples} | {:.2} ms | {:.2} ms | {:.2} ms | {:.2} |",
                ms_of(best[0]),
                ms_of(best[1]),
                ms_of(best[2]),
                best[2] / best[0]
            );
        }
    }
}

fn main() {
    let mut criterion = Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .sample_size(10)
        .configure_from_args();
    bench(&mut criterion);
    criterion.final_summary();
    print_summary();
}
