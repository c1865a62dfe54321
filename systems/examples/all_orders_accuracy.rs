//! How much light the second and higher orders carry on each preset, and
//! how far single scattering alone is from every order, against the path
//! tracer on the standard views, over a black and a bright ground; and how
//! far every order from the tables is, at 16 and 4 samples, with the
//! median ratio of their higher orders to the traced ones.
//!
//! `cargo run --release -p orrery-systems --example all_orders_accuracy -- [paths] [directions]`

use std::time::Instant;

use glam::Vec3;
use orrery_systems::atmosphere::accuracy::{
    RadianceErrors, TracedView, all_orders_errors, multiple_share, presets,
    single_scattering_errors, traced_noise, traced_views,
};
use orrery_systems::atmosphere::{MultipleScatteringTable, OpticalDepthTable, scatter_all_orders};

/// Samples along the view segment, as in the table, and the fewest
/// the targets are set for.
const SAMPLES: u32 = 16;
const FEW_SAMPLES: u32 = 4;

fn main() {
    let mut args = std::env::args().skip(1);
    let paths: u32 = args.next().map_or(1000, |a| a.parse().expect("paths"));
    let directions: usize = args.next().map_or(16, |a| a.parse().expect("directions"));
    println!("{paths} paths per vertex and channel, {directions} directions per view");
    println!(
        "| atmosphere | ground | 2nd+ orders' share | single alone at {SAMPLES} samples | \
         all orders at {SAMPLES} | at {FEW_SAMPLES} | higher orders / traced | reference noise | \
         channels | tracing time |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (name, atmosphere) in presets() {
        let table = OpticalDepthTable::new(&atmosphere).expect("preset");
        for albedo in [0.0, 0.3] {
            let ground_albedo = Vec3::splat(albedo);
            let ms = MultipleScatteringTable::new(&atmosphere, ground_albedo).expect("preset");
            let start = Instant::now();
            let views = traced_views(&atmosphere, ground_albedo, directions, paths);
            let seconds = start.elapsed().as_secs_f64();
            let pair =
                |e: RadianceErrors| format!("{:.1} % / {:.1} %", e.median * 100.0, e.p90 * 100.0);
            let share = multiple_share(&views);
            let [all, few] = [SAMPLES, FEW_SAMPLES]
                .map(|samples| all_orders_errors(&atmosphere, &table, &ms, samples, &views));
            let ratio = higher_orders_ratio(&atmosphere, &table, &ms, &views);
            println!(
                "| {name} | {albedo} | {} | {} | {} | {} | {ratio:.2} | {} | {} | {seconds:.1} s |",
                pair(share),
                pair(single_scattering_errors(
                    &atmosphere,
                    &table,
                    SAMPLES,
                    &views
                )),
                pair(all),
                pair(few),
                pair(traced_noise(&views)),
                share.channels,
            );
        }
    }
}

/// The median over channels, where the traced higher orders carry at least
/// a tenth of the light, of the tables' higher orders over the traced ones.
fn higher_orders_ratio(
    atmosphere: &orrery_systems::atmosphere::Atmosphere,
    table: &OpticalDepthTable,
    ms: &MultipleScatteringTable,
    views: &[TracedView],
) -> f32 {
    let mut ratios = Vec::new();
    for traced in views {
        let view = &traced.view;
        for (&vertex, reference) in view.vertices.iter().zip(&traced.traced) {
            let all = scatter_all_orders(
                atmosphere,
                table,
                ms,
                view.camera,
                vertex,
                view.to_light,
                SAMPLES,
            );
            let total = reference.single + reference.multiple;
            for c in 0..3 {
                if reference.multiple[c] > 0.1 * total[c] && total[c] > 0.0 {
                    ratios.push(all.multiple[c] / reference.multiple[c]);
                }
            }
        }
    }
    ratios.sort_by(f32::total_cmp);
    ratios.get(ratios.len() / 2).copied().unwrap_or(f32::NAN)
}
