//! What the benchmarks share: the vertices they colour and a timer.

use std::time::{Duration, Instant};

use glam::Vec3;
use orrery_systems::atmosphere::Atmosphere;

/// Vertices of a sky shell and a ground sphere, 20,481 each (about the
/// default mesh of one body), spread evenly on a Fibonacci spiral.
pub fn body_vertices(atmosphere: &Atmosphere) -> Vec<Vec3> {
    let n = 20_481;
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    [atmosphere.top_radius, atmosphere.planet_radius]
        .into_iter()
        .flat_map(|radius| {
            (0..n).map(move |i| {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
                let s = (1.0 - z * z).sqrt();
                let phi = golden * i as f32;
                Vec3::new(s * phi.cos(), s * phi.sin(), z) * radius
            })
        })
        .collect()
}

/// Seconds per call of `f`, the best of several runs of at least 0.2 s.
pub fn seconds_per_call(mut f: impl FnMut()) -> f64 {
    f();
    (0..5)
        .map(|_| {
            let start = Instant::now();
            let mut calls = 0;
            while start.elapsed() < Duration::from_millis(200) {
                f();
                calls += 1;
            }
            start.elapsed().as_secs_f64() / calls as f64
        })
        .fold(f64::INFINITY, f64::min)
}
