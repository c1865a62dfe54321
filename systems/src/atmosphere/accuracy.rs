//! How far the table path is from the reference: a fixed set of views and
//! the error statistics over them. Tests assert on these, the benchmark and
//! `orrery accuracy` print them.

use glam::Vec3;
use rayon::prelude::*;

use super::parameters::Atmosphere;
use super::reference::scatter_reference;
use super::scatter::{Scattering, scatter};
use super::table::OpticalDepthTable;

/// Every preset the accuracy is measured on, by name: the two thin ones
/// the targets were first set on, then dusty Mars and thick Venus and Titan.
pub fn presets() -> [(&'static str, Atmosphere); 5] {
    [
        ("Earth", Atmosphere::earth()),
        ("O'Neil 2004", Atmosphere::oneil_2004()),
        ("Mars-like", Atmosphere::mars_like()),
        ("Venus-like", Atmosphere::venus_like()),
        ("Titan-like", Atmosphere::titan_like()),
    ]
}

/// Where the camera sits, as a height above the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraPlace {
    /// Four top radii from the centre.
    Far,
    /// 5 % of the thickness above the top.
    JustOutside,
    /// 70 % of the way up the atmosphere.
    HighInside,
    /// 2 % of the way up (1.2 km on Earth).
    Low,
    /// 2 m above the ground, scaled with the thickness for other bodies
    /// (2 m on Earth's 60 km shell).
    Ground,
}

impl CameraPlace {
    pub const ALL: [Self; 5] = [
        Self::Far,
        Self::JustOutside,
        Self::HighInside,
        Self::Low,
        Self::Ground,
    ];

    /// Height above the ground, metres.
    pub fn height(self, atmosphere: &Atmosphere) -> f32 {
        let thickness = atmosphere.thickness();
        match self {
            Self::Far => 4.0 * atmosphere.top_radius - atmosphere.planet_radius,
            Self::JustOutside => 1.05 * thickness,
            Self::HighInside => 0.7 * thickness,
            Self::Low => 0.02 * thickness,
            Self::Ground => 2.0 * thickness / 60_000.0,
        }
    }
}

/// Sun elevations above the camera's horizontal plane, degrees: high, low,
/// and just below the horizon.
pub const SUN_ELEVATIONS_DEG: [f32; 3] = [60.0, 5.0, -2.0];

/// One camera and light with the vertices it sees.
#[derive(Clone, Debug)]
pub struct View {
    pub place: CameraPlace,
    /// degrees
    pub sun_elevation_deg: f32,
    /// metres, body frame
    pub camera: Vec3,
    /// unit vector
    pub to_light: Vec3,
    /// Ground vertices (on the planet) and sky vertices (on the top sphere)
    /// that the camera sees, metres.
    pub vertices: Vec<Vec3>,
    /// The reference result at each vertex.
    pub reference: Vec<Scattering>,
}

/// The standard view set for one atmosphere: every [`CameraPlace`] with
/// every sun elevation, each looking at `directions` rays' worth of vertices.
pub fn standard_views(atmosphere: &Atmosphere, directions: usize) -> Vec<View> {
    let mut views = Vec::new();
    for place in CameraPlace::ALL {
        for sun_elevation_deg in SUN_ELEVATIONS_DEG {
            let camera = Vec3::Z * (atmosphere.planet_radius + place.height(atmosphere));
            let elevation = sun_elevation_deg.to_radians();
            // Azimuth off the x axis, so that the sun is not in a symmetry plane of the grid.
            let to_light = Vec3::new(
                elevation.cos() * 0.8,
                elevation.cos() * 0.6,
                elevation.sin(),
            );
            let vertices = visible_vertices(atmosphere, camera, directions);
            let reference = vertices
                .par_iter()
                .map(|&vertex| scatter_reference(atmosphere, camera, vertex, to_light))
                .collect();
            views.push(View {
                place,
                sun_elevation_deg,
                camera,
                to_light,
                vertices,
                reference,
            });
        }
    }
    views
}

/// The first surface each of `count` rays from the camera meets: the ground,
/// or else the far side of the top sphere (where a sky shell's visible
/// vertex is). Rays from a camera outside the atmosphere spread over the cone
/// that the top sphere fills.
fn visible_vertices(atmosphere: &Atmosphere, camera: Vec3, count: usize) -> Vec<Vec3> {
    let (ground, top) = (
        atmosphere.planet_radius as f64,
        atmosphere.top_radius as f64,
    );
    let c = camera.as_dvec3();
    let distance = c.length();
    let axis = -c / distance;
    // Directions are spread on a Fibonacci spiral over the cap cos >= min_cos.
    let min_cos = if distance > top {
        (1.0 - (top / distance).powi(2)).sqrt() * 1.0001
    } else {
        -1.0
    };
    let (u, v) = (axis.any_orthonormal_pair().0, axis.any_orthonormal_pair().1);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .filter_map(|i| {
            let cos = 1.0 - (1.0 - min_cos) * (i as f64 + 0.5) / count as f64;
            let sin = (1.0 - cos * cos).max(0.0).sqrt();
            let phi = golden * i as f64;
            let dir = axis * cos + (u * phi.cos() + v * phi.sin()) * sin;
            let hit = |radius: f64, far: bool| {
                let b = c.dot(dir);
                let disc = b * b - distance * distance + radius * radius;
                (disc > 0.0)
                    .then(|| {
                        if far {
                            -b + disc.sqrt()
                        } else {
                            -b - disc.sqrt()
                        }
                    })
                    .filter(|t| *t > 0.0)
            };
            let t = hit(ground, false).or_else(|| hit(top, true))?;
            Some((c + dir * t).as_vec3())
        })
        .collect()
}

/// In-scatter (for a light of unit intensity) below which a value cannot
/// show at any exposure the window offers: at its largest exposure, under a
/// star at Venus's distance and at the forward peak of a hazy Mie phase
/// function, 1e-9 tone-maps to 1e-5 of full scale, a tenth of the darkest
/// 8-bit sRGB level. Thick atmospheres put whole views of the night side
/// down at 1e-20, where relative errors say nothing.
const INVISIBLE: f32 = 1e-9;

/// Relative errors of a result against its reference: for each of
/// rayleigh, mie and transmittance and each RGB channel `|x - ref| / ref`,
/// the largest; values whose reference is below `floor` (the same quantity's
/// largest value in the view times 1e-3, too faint to show beside the rest,
/// and for the in-scatter at least [`INVISIBLE`]) are skipped.
fn vertex_error(result: &Scattering, reference: &Scattering, floor: &Scattering) -> f32 {
    let channel = |x: Vec3, r: Vec3, f: Vec3| {
        (0..3)
            .filter(|&i| r[i] > f[i] && r[i] > 0.0)
            .map(|i| (x[i] - r[i]).abs() / r[i])
            .fold(0.0f32, f32::max)
    };
    channel(result.rayleigh, reference.rayleigh, floor.rayleigh)
        .max(channel(result.mie, reference.mie, floor.mie))
        .max(channel(
            result.transmittance,
            reference.transmittance,
            floor.transmittance,
        ))
}

/// Median and 99th percentile of the per-vertex relative error, over views.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStats {
    pub median: f32,
    pub p99: f32,
    pub worst: f32,
    pub vertices: usize,
}

/// Errors of `scatter` with `table` and `samples` against each view's reference.
pub fn scatter_errors(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    samples: u32,
    views: &[View],
) -> Vec<f32> {
    let mut errors = Vec::new();
    for view in views {
        let mut floor = Scattering {
            rayleigh: Vec3::ZERO,
            mie: Vec3::ZERO,
            transmittance: Vec3::ZERO,
            multiple: Vec3::ZERO,
        };
        for r in &view.reference {
            floor.rayleigh = floor
                .rayleigh
                .max(r.rayleigh * 1e-3)
                .max(Vec3::splat(INVISIBLE));
            floor.mie = floor.mie.max(r.mie * 1e-3).max(Vec3::splat(INVISIBLE));
            floor.transmittance = floor.transmittance.max(r.transmittance * 1e-3);
        }
        errors.extend(
            view.vertices
                .iter()
                .zip(&view.reference)
                .map(|(&vertex, reference)| {
                    let result = scatter(
                        atmosphere,
                        table,
                        view.camera,
                        vertex,
                        view.to_light,
                        samples,
                    );
                    vertex_error(&result, reference, &floor)
                }),
        );
    }
    errors
}

impl ErrorStats {
    pub fn of(mut errors: Vec<f32>) -> Self {
        errors.sort_by(f32::total_cmp);
        let at = |q: f32| {
            errors
                .get(((errors.len() as f32 - 1.0) * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        Self {
            median: at(0.5),
            p99: at(0.99),
            worst: at(1.0),
            vertices: errors.len(),
        }
    }
}
