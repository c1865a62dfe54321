//! How far the table path is from the reference: a fixed set of views and
//! the error statistics over them. Tests assert on these, the benchmark and
//! `orrery accuracy` print them. The same views traced with every order
//! score all-orders methods, and single scattering alone, by the radiance.

use glam::Vec3;
use rayon::prelude::*;

use super::multiple::MultipleScatteringTable;
use super::occlusion::Occlusion;
use super::parameters::Atmosphere;
use super::path_tracer::{TracedScattering, trace_segment};
use super::reference::{scatter_eclipsed_reference, scatter_reference};
use super::scatter::{Scattering, scatter, scatter_all_orders, scatter_eclipsed_many};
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
    errors_against(
        views,
        |view| view,
        |view, vertex| {
            scatter(
                atmosphere,
                table,
                view.camera,
                vertex,
                view.to_light,
                samples,
            )
        },
    )
}

/// One of the [`standard_views`] in an eclipse, its reference recomputed
/// with the light dimmed by `occlusion` at every point
/// ([`scatter_eclipsed_reference`]).
#[derive(Clone, Debug)]
pub struct EclipsedView {
    pub view: View,
    pub occlusion: Occlusion,
}

/// `views`, each in the eclipse `occlusion` gives for it.
pub fn eclipsed_views(
    atmosphere: &Atmosphere,
    views: Vec<View>,
    occlusion: impl Fn(&View) -> Occlusion,
) -> Vec<EclipsedView> {
    views
        .into_iter()
        .map(|mut view| {
            let occlusion = occlusion(&view);
            view.reference = view
                .vertices
                .par_iter()
                .map(|&vertex| {
                    scatter_eclipsed_reference(
                        atmosphere,
                        None,
                        view.camera,
                        vertex,
                        view.to_light,
                        &occlusion,
                    )
                })
                .collect();
            EclipsedView { view, occlusion }
        })
        .collect()
}

/// Errors of [`scatter_eclipsed_many`] with `table` and `samples`, one vertex
/// at a time, against each eclipsed view's reference.
pub fn eclipsed_errors(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    samples: u32,
    views: &[EclipsedView],
) -> Vec<f32> {
    errors_against(
        views,
        |eclipsed| &eclipsed.view,
        |eclipsed, vertex| {
            let view = &eclipsed.view;
            let mut out = [Scattering::NONE];
            scatter_eclipsed_many(
                atmosphere,
                table,
                None,
                view.camera,
                view.to_light,
                samples,
                &eclipsed.occlusion,
                &[vertex],
                &mut out,
            );
            out[0]
        },
    )
}

/// Relative errors of `colour(item, vertex)` against the reference of each
/// item's view, as [`vertex_error`] measures them.
fn errors_against<V>(
    items: &[V],
    view_of: impl Fn(&V) -> &View,
    colour: impl Fn(&V, Vec3) -> Scattering,
) -> Vec<f32> {
    let mut errors = Vec::new();
    for item in items {
        let view = view_of(item);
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
                .map(|(&vertex, reference)| vertex_error(&colour(item, vertex), reference, &floor)),
        );
    }
    errors
}

impl ErrorStats {
    pub fn of(mut errors: Vec<f32>) -> Self {
        errors.sort_by(f32::total_cmp);
        let at = |q| quantile(&errors, q);
        Self {
            median: at(0.5),
            p99: at(0.99),
            worst: at(1.0),
            vertices: errors.len(),
        }
    }
}

/// The `q` quantile of `sorted` (ascending), the nearest rank; 0 if empty.
fn quantile(sorted: &[f32], q: f32) -> f32 {
    sorted
        .get(((sorted.len() as f32 - 1.0) * q).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

/// A view with the all-orders reference at each of its vertices.
#[derive(Clone, Debug)]
pub struct TracedView {
    pub view: View,
    /// The ground's albedo the reference was traced with, RGB.
    pub ground_albedo: Vec3,
    /// The path tracer's in-scatter at each of `view.vertices`.
    pub traced: Vec<TracedScattering>,
}

/// [`standard_views`] with the all-orders reference traced at every vertex
/// from `paths` paths per channel, over a ground of `ground_albedo`; on all
/// cores, and the same on every run.
pub fn traced_views(
    atmosphere: &Atmosphere,
    ground_albedo: Vec3,
    directions: usize,
    paths: u32,
) -> Vec<TracedView> {
    standard_views(atmosphere, directions)
        .into_iter()
        .enumerate()
        .map(|(index, view)| {
            let traced = view
                .vertices
                .par_iter()
                .enumerate()
                .map(|(vertex_index, &vertex)| {
                    let seed = ((index as u64) << 32) | vertex_index as u64;
                    let to_light = view.to_light;
                    trace_segment(
                        atmosphere,
                        ground_albedo,
                        view.camera,
                        vertex,
                        to_light,
                        paths,
                        seed,
                    )
                })
                .collect();
            TracedView {
                view,
                ground_albedo,
                traced,
            }
        })
        .collect()
}

/// Median and 90th percentile over vertices and RGB channels of a
/// radiance's relative error against the all-orders reference, counting a
/// channel only where its reference is above a thousandth of the median
/// reference over all the views (the targets are set so).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadianceErrors {
    pub median: f32,
    pub p90: f32,
    pub worst: f32,
    /// Channels counted.
    pub channels: usize,
}

/// Errors of the total radiance (in-scatter toward the camera, phase
/// applied, for unit irradiance; one per vertex) that `radiance` gives for
/// each view, against the traced single plus multiple scattering.
pub fn total_radiance_errors(
    views: &[TracedView],
    radiance: impl Fn(&View) -> Vec<Vec3>,
) -> RadianceErrors {
    let results: Vec<Vec<Vec3>> = views.iter().map(|traced| radiance(&traced.view)).collect();
    over_counted_channels(views, |view, vertex, channel, reference| {
        (results[view][vertex][channel] - reference).abs() / reference
    })
}

/// [`total_radiance_errors`] of single scattering alone: `scatter` with
/// `table` and `samples`, its phase functions applied.
pub fn single_scattering_errors(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    samples: u32,
    views: &[TracedView],
) -> RadianceErrors {
    errors_of(atmosphere, views, |camera, vertex, to_light| {
        scatter(atmosphere, table, camera, vertex, to_light, samples)
    })
}

/// [`total_radiance_errors`] of every order: [`scatter_all_orders`] with
/// `table`, `ms` and `samples`, its phase functions applied. `ms` must have
/// been built for the views' ground albedo.
pub fn all_orders_errors(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    ms: &MultipleScatteringTable,
    samples: u32,
    views: &[TracedView],
) -> RadianceErrors {
    errors_of(atmosphere, views, |camera, vertex, to_light| {
        scatter_all_orders(atmosphere, table, ms, camera, vertex, to_light, samples)
    })
}

/// [`total_radiance_errors`] of the radiance of `colour(camera, vertex,
/// to_light)` at every vertex, its phase functions applied.
fn errors_of(
    atmosphere: &Atmosphere,
    views: &[TracedView],
    colour: impl Fn(Vec3, Vec3, Vec3) -> Scattering,
) -> RadianceErrors {
    total_radiance_errors(views, |view| {
        let (camera, to_light) = (view.camera, view.to_light);
        view.vertices
            .iter()
            .map(|&vertex| {
                let dir = (vertex - camera).normalize();
                colour(camera, vertex, to_light).radiance(
                    dir,
                    to_light,
                    atmosphere.mie_g,
                    Vec3::ONE,
                )
            })
            .collect()
    })
}

/// The share of the reference's radiance that the second and higher orders
/// carry, over the counted channels: the error of exact single scattering.
pub fn multiple_share(views: &[TracedView]) -> RadianceErrors {
    over_counted_channels(views, |view, vertex, channel, reference| {
        views[view].traced[vertex].multiple[channel] / reference
    })
}

/// The reference's own relative standard error over the counted channels,
/// the noise under every error measured against it.
pub fn traced_noise(views: &[TracedView]) -> RadianceErrors {
    over_counted_channels(views, |view, vertex, channel, reference| {
        views[view].traced[vertex].error[channel] / reference
    })
}

/// Statistics of `error(view, vertex, channel, reference)` over every
/// counted channel, `reference` being its total traced radiance.
fn over_counted_channels(
    views: &[TracedView],
    error: impl Fn(usize, usize, usize, f32) -> f32,
) -> RadianceErrors {
    let total = |traced: &TracedScattering| traced.single + traced.multiple;
    let mut references: Vec<f32> = views
        .iter()
        .flat_map(|view| view.traced.iter().flat_map(|t| total(t).to_array()))
        .collect();
    references.sort_by(f32::total_cmp);
    let floor = 1e-3 * quantile(&references, 0.5);
    let mut errors = Vec::new();
    for (v, view) in views.iter().enumerate() {
        for (i, traced) in view.traced.iter().enumerate() {
            for (c, reference) in total(traced).to_array().into_iter().enumerate() {
                if reference > floor && reference > 0.0 {
                    errors.push(error(v, i, c, reference));
                }
            }
        }
    }
    errors.sort_by(f32::total_cmp);
    RadianceErrors {
        median: quantile(&errors, 0.5),
        p90: quantile(&errors, 0.9),
        worst: quantile(&errors, 1.0),
        channels: errors.len(),
    }
}
