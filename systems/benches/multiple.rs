//! Build time of the multiple-scattering table for every preset, on all cores.
//!
//! `cargo bench -p orrery-systems --bench multiple`

use std::time::Duration;

use criterion::{BenchmarkId, Criterion};
use glam::Vec3;
use orrery_systems::atmosphere::MultipleScatteringTable;
use orrery_systems::atmosphere::accuracy::presets;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("multiple_scattering_table");
    for (name, atmosphere) in presets() {
        group.bench_function(BenchmarkId::new("build", name), |b| {
            b.iter(|| MultipleScatteringTable::new(&atmosphere, Vec3::splat(0.3)).unwrap())
        });
    }
    group.finish();
}

criterion::criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion::criterion_main!(benches);
