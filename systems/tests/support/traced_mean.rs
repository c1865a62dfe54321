//! The mean radiance of every scattered order at a point, from the path
//! tracer, shared by the multiple-scattering test and the example that
//! prints the same comparison.

use glam::Vec3;
use orrery_systems::atmosphere::{Atmosphere, trace_radiance};
use rayon::prelude::*;

/// `(1 / 4 pi) integral L dw` at `point` (metres, body frame) over a
/// ground of albedo `albedo`, for unit irradiance toward `to_light`:
/// traced along a Fibonacci spiral of `directions` directions with `paths`
/// paths each, RGB, with the tracer's standard error (the spiral's own
/// error, from the horizon's edge in the field, is not in it).
pub fn traced_mean(
    atmosphere: &Atmosphere,
    albedo: Vec3,
    point: Vec3,
    to_light: Vec3,
    directions: usize,
    paths: u32,
) -> (Vec3, Vec3) {
    let golden = std::f32::consts::PI * (3.0 - 5.0f32.sqrt());
    let (sum, variance) = (0..directions)
        .into_par_iter()
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / directions as f32;
            let ring = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f32;
            let from = Vec3::new(ring * phi.cos(), ring * phi.sin(), z);
            let (radiance, error) =
                trace_radiance(atmosphere, albedo, point, from, to_light, paths, i as u64);
            (radiance, error * error)
        })
        .reduce(|| (Vec3::ZERO, Vec3::ZERO), |a, b| (a.0 + b.0, a.1 + b.1));
    let n = directions as f32;
    (sum / n, variance.powf(0.5) / n)
}
