//! The error of the per-vertex colours against the reference, for every
//! preset, broken down by camera place and sun elevation: where in the
//! standard view set the tail of the distribution comes from.
//!
//! Two floors below which a reference value is not counted: the project's
//! ([`scatter_errors`], "view": a thousandth of the view's largest, and
//! nothing below the visible), and a stricter one ("strict"), a thousandth
//! of the view's largest alone, which counts the dim skies of thick
//! atmospheres seen from the ground. With `DUMP` set, every Ground and Low
//! vertex at 64 samples is printed, its blue reference and error.
//!
//! `cargo run --release -p orrery-systems --example scatter_breakdown -- [directions] [preset ...]`
//!
//! The reference views are kept in the system's temporary folder, since
//! they are by far the slowest part and the same for every build.

use std::path::PathBuf;

use glam::Vec3;
use orrery_systems::atmosphere::accuracy::{
    CameraPlace, SUN_ELEVATIONS_DEG, View, presets, scatter_errors, standard_views,
};
use orrery_systems::atmosphere::{Atmosphere, OpticalDepthTable, Scattering, scatter};

/// Sample counts measured unless `SAMPLES` lists others, comma-separated.
const SAMPLES: [u32; 3] = [4, 16, 64];

/// The value at quantile `q` of sorted `errors`, 0 when there are none.
fn quantile(errors: &[f32], q: f32) -> f32 {
    errors
        .get(((errors.len() as f32 - 1.0) * q).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

/// `standard_views`, from the cache when a run before made them. The
/// cache's name holds the size of a [`Scattering`], whose bytes it stores.
fn views(name: &str, atmosphere: &Atmosphere, directions: usize) -> Vec<View> {
    let slug: String = name.chars().filter(char::is_ascii_alphanumeric).collect();
    let bytes = size_of::<Scattering>();
    let path: PathBuf =
        std::env::temp_dir().join(format!("orrery-views-{slug}-{directions}-{bytes}.bin"));
    if let Ok(bytes) = std::fs::read(&path) {
        return decode(&bytes);
    }
    let views = standard_views(atmosphere, directions);
    std::fs::write(&path, encode(&views)).expect("a writable temporary folder");
    views
}

fn encode(views: &[View]) -> Vec<u8> {
    let mut out = Vec::new();
    for view in views {
        let place = CameraPlace::ALL
            .iter()
            .position(|&p| p == view.place)
            .unwrap() as f32;
        let head = [place, view.sun_elevation_deg, view.vertices.len() as f32];
        out.extend_from_slice(bytemuck::cast_slice(&head));
        out.extend_from_slice(bytemuck::cast_slice(&[view.camera, view.to_light]));
        out.extend_from_slice(bytemuck::cast_slice(&view.vertices));
        out.extend_from_slice(bytemuck::cast_slice(&view.reference));
    }
    out
}

/// `bytes` as values of `T`, whatever their alignment.
fn pods<T: bytemuck::Pod>(bytes: &[u8]) -> Vec<T> {
    bytes
        .chunks_exact(size_of::<T>())
        .map(bytemuck::pod_read_unaligned)
        .collect()
}

fn decode(bytes: &[u8]) -> Vec<View> {
    let mut at = 0;
    let mut take = |n: usize| {
        at += n;
        bytes[at - n..at].to_vec()
    };
    let mut views = Vec::new();
    for _ in 0..CameraPlace::ALL.len() * SUN_ELEVATIONS_DEG.len() {
        let head: Vec<f32> = pods(&take(12));
        let n = head[2] as usize;
        let ends: Vec<Vec3> = pods(&take(24));
        let vertices = pods(&take(n * 12));
        let reference = pods(&take(n * size_of::<Scattering>()));
        views.push(View {
            place: CameraPlace::ALL[head[0] as usize],
            sun_elevation_deg: head[1],
            camera: ends[0],
            to_light: ends[1],
            vertices,
            reference,
        });
    }
    views
}

/// The quantities compared, RGB each.
fn quantities(s: &Scattering) -> [Vec3; 3] {
    [s.rayleigh, s.mie, s.transmittance]
}

/// A thousandth of the largest of each quantity and channel in `view`.
fn view_floor(view: &View) -> [Vec3; 3] {
    let mut floor = [Vec3::ZERO; 3];
    for r in &view.reference {
        for (f, q) in floor.iter_mut().zip(quantities(r)) {
            *f = f.max(q * 1e-3);
        }
    }
    floor
}

/// The largest relative error of each vertex of `view` over the quantities
/// and channels whose reference is above `floor`, with the result.
fn strict_errors(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    samples: u32,
    view: &View,
    floor: &[Vec3; 3],
) -> Vec<(f32, Scattering)> {
    view.vertices
        .iter()
        .zip(&view.reference)
        .map(|(&vertex, reference)| {
            let got = scatter(
                atmosphere,
                table,
                view.camera,
                vertex,
                view.to_light,
                samples,
            );
            let mut error = 0.0f32;
            for ((x, r), f) in quantities(&got)
                .iter()
                .zip(quantities(reference))
                .zip(floor)
            {
                for c in 0..3 {
                    if r[c] > f[c] && r[c] > 0.0 {
                        error = error.max((x[c] - r[c]).abs() / r[c]);
                    }
                }
            }
            (error, got)
        })
        .collect()
}

fn percent(x: f32) -> String {
    format!("{:.2}%", x * 100.0)
}

fn row(name: &str, group: &str, samples: u32, mut errors: Vec<f32>) -> String {
    errors.sort_by(f32::total_cmp);
    format!(
        "| {name} | {group} | {samples} | {} | {} | {} | {} | {} |",
        percent(quantile(&errors, 0.5)),
        percent(quantile(&errors, 0.9)),
        percent(quantile(&errors, 0.99)),
        percent(quantile(&errors, 1.0)),
        errors.len()
    )
}

fn main() {
    let mut args = std::env::args().skip(1);
    let directions = args
        .next()
        .map_or(60, |d| d.parse().expect("a number of directions"));
    let chosen: Vec<String> = args.collect();
    let dump = std::env::var("DUMP").is_ok();
    for (name, atmosphere) in presets() {
        if !chosen.is_empty() && !chosen.iter().any(|c| name.starts_with(c.as_str())) {
            continue;
        }
        let views = views(name, &atmosphere, directions);
        let table = OpticalDepthTable::new(&atmosphere).expect("a valid preset");
        println!("\n{name}\n");
        println!(
            "| atmosphere | view (floor) | samples | median | 90th | 99th | worst | vertices |\n\
             | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"
        );
        for samples in std::env::var("SAMPLES").map_or(SAMPLES.to_vec(), |s| {
            s.split(',').map(|x| x.parse().unwrap()).collect()
        }) {
            let (mut all, mut all_strict) = (Vec::new(), Vec::new());
            for view in &views {
                let errors =
                    scatter_errors(&atmosphere, &table, samples, std::slice::from_ref(view));
                let strict = strict_errors(&atmosphere, &table, samples, view, &view_floor(view));
                let group = format!("{:?} {}°", view.place, view.sun_elevation_deg);
                println!(
                    "{}",
                    row(name, &format!("{group} (view)"), samples, errors.clone())
                );
                let strict_only: Vec<f32> = strict.iter().map(|e| e.0).collect();
                println!(
                    "{}",
                    row(
                        name,
                        &format!("{group} (strict)"),
                        samples,
                        strict_only.clone()
                    )
                );
                if dump
                    && samples == 64
                    && matches!(view.place, CameraPlace::Ground | CameraPlace::Low)
                {
                    println!(
                        "    {group}: elevation, then per quantity (ref blue, relative error blue)"
                    );
                    for ((_, got), (v, r)) in
                        strict.iter().zip(view.vertices.iter().zip(&view.reference))
                    {
                        let up = (*v - view.camera).normalize().dot(view.camera.normalize());
                        let cells: Vec<String> = quantities(got)
                            .iter()
                            .zip(quantities(r))
                            .map(|(x, r)| {
                                format!("{:9.2e} {:>8}", r.z, percent(((x.z - r.z) / r.z).abs()))
                            })
                            .collect();
                        println!("    {:6.2}° {}", up.asin().to_degrees(), cells.join(" | "));
                    }
                }
                all.extend(errors);
                all_strict.extend(strict_only);
            }
            println!(
                "{}",
                row(&format!("**{name}**"), "all (view)", samples, all)
            );
            println!(
                "{}",
                row(&format!("**{name}**"), "all (strict)", samples, all_strict)
            );
        }
    }
}
