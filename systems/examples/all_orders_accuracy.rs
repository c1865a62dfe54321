//! How much light the second and higher orders carry on each preset, and
//! how far single scattering alone is from every order, against the path
//! tracer on the standard views, over a black and a bright ground.
//!
//! `cargo run --release -p orrery-systems --example all_orders_accuracy -- [paths] [directions]`

use std::time::Instant;

use glam::Vec3;
use orrery_systems::atmosphere::OpticalDepthTable;
use orrery_systems::atmosphere::accuracy::{
    RadianceErrors, TracedView, multiple_share, presets, single_scattering_errors, traced_noise,
    traced_views,
};

/// Samples along the view segment for single scattering, as in the table.
const SAMPLES: u32 = 16;

fn main() {
    let mut args = std::env::args().skip(1);
    let paths: u32 = args.next().map_or(1000, |a| a.parse().expect("paths"));
    let directions: usize = args.next().map_or(16, |a| a.parse().expect("directions"));
    println!("{paths} paths per vertex and channel, {directions} directions per view");
    println!(
        "| atmosphere | ground | 2nd+ orders' share | single alone at {SAMPLES} samples | \
         reference noise | channels | tracing time |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for (name, atmosphere) in presets() {
        let table = OpticalDepthTable::new(&atmosphere).expect("preset");
        let mut both: Vec<TracedView> = Vec::new();
        let mut seconds = 0.0;
        for albedo in [0.0, 0.3] {
            let start = Instant::now();
            let views = traced_views(&atmosphere, Vec3::splat(albedo), directions, paths);
            let elapsed = start.elapsed().as_secs_f64();
            seconds += elapsed;
            let single = single_scattering_errors(&atmosphere, &table, SAMPLES, &views);
            row(name, &format!("{albedo}"), &views, single, elapsed);
            both.extend(views);
        }
        let single = single_scattering_errors(&atmosphere, &table, SAMPLES, &both);
        row(name, "both", &both, single, seconds);
    }
}

fn row(name: &str, ground: &str, views: &[TracedView], single: RadianceErrors, seconds: f64) {
    let pair = |e: RadianceErrors| format!("{:.1} % / {:.1} %", e.median * 100.0, e.p90 * 100.0);
    let share = multiple_share(views);
    println!(
        "| {name} | {ground} | {} | {} | {} | {} | {seconds:.1} s |",
        pair(share),
        pair(single),
        pair(traced_noise(views)),
        share.channels,
    );
}
