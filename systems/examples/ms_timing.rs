//! Build time of the multiple-scattering table per preset, on every core:
//! the presets take turns round after round, so that a noisy machine slows
//! them alike, and the best and the median round are printed.
//!
//! `cargo run -p orrery-systems --example ms_timing -- [rounds]`

use std::time::Instant;

use glam::Vec3;
use orrery_systems::atmosphere::MultipleScatteringTable;
use orrery_systems::atmosphere::accuracy::presets;

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .map_or(7, |a| a.parse().expect("rounds"));
    let presets = presets();
    let mut times = vec![Vec::new(); presets.len()];
    for _ in 0..rounds {
        for ((_, atmosphere), times) in presets.iter().zip(&mut times) {
            let start = Instant::now();
            let table = MultipleScatteringTable::new(atmosphere, Vec3::splat(0.3)).expect("preset");
            times.push(start.elapsed().as_secs_f64() * 1e3);
            std::hint::black_box(table);
        }
    }
    for ((name, _), times) in presets.iter().zip(&mut times) {
        times.sort_by(f64::total_cmp);
        println!(
            "{name:12} best {:7.1} ms  median {:7.1} ms",
            times[0],
            times[times.len() / 2]
        );
    }
}
