//! The multiple-scattering table against the path tracer: the sky's
//! irradiance on a horizontal surface and the mean radiance, per preset, at
//! a few heights and light angles, over a ground of albedo 0.3, with the
//! tracer's standard error. At the ground the traced mean leaves out the
//! ground's own radiance, which the table's holds.
//!
//! `cargo run --release -p orrery-systems --example ms_vs_tracer -- [paths] [directions]`

#[path = "../tests/support/traced_mean.rs"]
mod traced_mean;

use glam::Vec3;
use orrery_systems::atmosphere::accuracy::presets;
use orrery_systems::atmosphere::{MultipleScatteringTable, trace_sky_irradiance};
use traced_mean::traced_mean;

/// Heights as fractions of the shell's thickness, and cosines of the
/// light's zenith angle.
const HEIGHTS: [f32; 3] = [0.0, 0.05, 0.3];
const COSINES: [f32; 4] = [1.0, 0.5, 0.2, -0.05];
/// Paths per direction of the traced mean.
const MEAN_PATHS: u32 = 40;

fn main() {
    let mut args = std::env::args().skip(1);
    let paths: u32 = args.next().map_or(400, |a| a.parse().expect("paths"));
    let directions: usize = args.next().map_or(32, |a| a.parse().expect("directions"));
    let albedo = Vec3::splat(0.3);
    println!(
        "albedo 0.3; irradiance from {paths} paths, mean from {directions} directions of {MEAN_PATHS} paths"
    );
    println!(
        "| preset | h/thickness | mu | E table | E traced ± 1 sigma | mean table | mean traced ± 1 sigma |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for (name, atmosphere) in presets() {
        let table = MultipleScatteringTable::new(&atmosphere, albedo).expect("preset");
        for h in HEIGHTS {
            let radius = atmosphere.planet_radius + h * atmosphere.thickness();
            let point = Vec3::new(0.0, 0.0, radius);
            for mu in COSINES {
                let to_light = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
                let sample = table.at(radius, mu);
                let (e, e_error) =
                    trace_sky_irradiance(&atmosphere, albedo, point, to_light, paths, 1);
                let (mean, mean_error) =
                    traced_mean(&atmosphere, albedo, point, to_light, directions, MEAN_PATHS);
                let rgb = |v: Vec3| format!("{:.3e} {:.3e} {:.3e}", v.x, v.y, v.z);
                println!(
                    "| {name} | {h} | {mu} | {} | {} ± {} | {} | {} ± {} |",
                    rgb(sample.irradiance),
                    rgb(e),
                    rgb(e_error),
                    rgb(sample.mean),
                    rgb(mean),
                    rgb(mean_error),
                );
            }
        }
    }
}
