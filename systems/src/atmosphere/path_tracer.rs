//! The all-orders reference: a Monte Carlo path tracer of the same model as
//! [`super::scatter_reference`], with the ozone layer and a Lambertian ground
//! added, in f64.
//!
//! Each RGB channel is traced as its own scalar problem, backward from the
//! camera. A path's first scattering point on a view segment is drawn with
//! a pdf proportional to extinction times transmittance, truncated to the
//! segment, so every path scatters at least once; later flights run free
//! and may leave the atmosphere. Every scattering point and every ground
//! bounce takes next-event estimation toward the sun, and its phase
//! function or the ground's cosine lobe is sampled exactly, so a path's
//! weight changes only by the single-scattering albedo (or the ground's
//! albedo) at each event. Russian roulette ends long paths without bias.
//!
//! Free flights use delta tracking: rays are cut into bands by spheres a
//! scale height apart (and at the ozone tent's kinks), each with its
//! largest extinction as the majorant. The first point on a segment, whose
//! pdf must be truncated, inverts the optical depth instead: 5-point
//! Gauss-Legendre over pieces two scale heights tall, then safeguarded
//! Newton within the piece. The transmittance toward the sun uses the same
//! quadrature, so the only bias is the quadrature's, far below the noise.
//!
//! The planet is opaque: a segment or path that meets the ground ends there.

use std::f64::consts::PI;
use std::ops::ControlFlow;

use glam::{DVec3, Vec3};

use super::parameters::Atmosphere;
use super::phase::{mie_phase, rayleigh_phase};

/// The all-orders in-scatter along a view segment, split by order, for a
/// light of unit irradiance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracedScattering {
    /// Radiance toward the camera scattered once (direct sunlight, one
    /// scattering on the segment), phase applied, for unit irradiance; RGB.
    pub single: Vec3,
    /// Radiance toward the camera scattered on the segment after two or more
    /// events (scatterings or ground bounces) in all; RGB.
    pub multiple: Vec3,
    /// Standard error of `single + multiple`, RGB.
    pub error: Vec3,
}

/// All-orders in-scatter along the view segment from `camera` to `vertex`
/// (metres, body frame) for a unit irradiance toward `to_light`, from
/// `paths` paths per channel drawn from `seed`.
///
/// The segment is the part of camera -> vertex inside the atmosphere, up to
/// where it first meets the ground; a camera below the ground is lifted onto
/// it. Light reflected by the ground at a ground vertex itself is not
/// included: the renderer adds the ground's own radiance.
pub fn trace_segment(
    atmosphere: &Atmosphere,
    ground_albedo: Vec3,
    camera: Vec3,
    vertex: Vec3,
    to_light: Vec3,
    paths: u32,
    seed: u64,
) -> TracedScattering {
    let camera = onto_ground(atmosphere, camera.as_dvec3());
    let offset = vertex.as_dvec3() - camera;
    let distance = offset.length();
    let light = (ground_albedo, to_light);
    let segment = |medium: &Medium, view: &Stretch, track: &Track, random: &mut Random| {
        medium.segment_path(view, track, random)
    };
    if !(distance > 0.0 && distance.is_finite()) {
        return along_ray(
            atmosphere,
            light,
            camera,
            DVec3::Z,
            0.0,
            paths,
            seed,
            segment,
        );
    }
    let dir = offset / distance;
    along_ray(
        atmosphere, light, camera, dir, distance, paths, seed, segment,
    )
}

/// Radiance arriving at `point` (metres, body frame) from the unit direction
/// `from` (pointing away from the point, toward where the light comes from),
/// of every scattered order (at least one scattering or ground bounce; the
/// direct sun excluded), for unit irradiance toward `to_light`; RGB, with its
/// standard error. A point outside the atmosphere sees it from outside.
pub fn trace_radiance(
    atmosphere: &Atmosphere,
    ground_albedo: Vec3,
    point: Vec3,
    from: Vec3,
    to_light: Vec3,
    paths: u32,
    seed: u64,
) -> (Vec3, Vec3) {
    let point = onto_ground(atmosphere, point.as_dvec3());
    let from = from.as_dvec3().normalize_or_zero();
    let traced = along_ray(
        atmosphere,
        (ground_albedo, to_light),
        point,
        from,
        f64::INFINITY,
        paths,
        seed,
        |medium, view, track, random| (medium.radiance_path(view, track, random), 0.0),
    );
    (traced.single, traced.error)
}

/// [`per_channel`] for paths that start on the part of `origin + t dir`,
/// t in [0, `distance`], inside the atmosphere, whose optical depth the
/// channel's paths share; `light` is the ground's albedo and the direction
/// to the light.
#[allow(clippy::too_many_arguments)]
fn along_ray(
    atmosphere: &Atmosphere,
    light: (Vec3, Vec3),
    origin: DVec3,
    dir: DVec3,
    distance: f64,
    paths: u32,
    seed: u64,
    sample: impl Fn(&Medium, &Stretch, &Track, &mut Random) -> (f64, f64),
) -> TracedScattering {
    per_channel(
        atmosphere,
        light.0,
        light.1,
        paths,
        seed,
        |medium| {
            let view = medium.clip(origin, dir, distance)?;
            Some((medium.track(&view), view))
        },
        |medium, (track, view), random| sample(medium, view, track, random),
    )
}

/// Diffuse irradiance from the sky (every order, the direct light excluded)
/// on a horizontal surface at `point` (its normal the local vertical), for
/// unit irradiance toward `to_light`; W/m² per W/m², RGB; with its standard
/// error.
pub fn trace_sky_irradiance(
    atmosphere: &Atmosphere,
    ground_albedo: Vec3,
    point: Vec3,
    to_light: Vec3,
    paths: u32,
    seed: u64,
) -> (Vec3, Vec3) {
    let up = point.normalize_or(Vec3::Z);
    trace_irradiance(atmosphere, ground_albedo, point, up, to_light, paths, seed)
}

/// Irradiance of the scattered light (every order, the direct sun excluded)
/// on a surface at `point` facing the unit vector `normal`, whatever its
/// tilt: with the normal pointing down at the top of the atmosphere, the
/// flux the atmosphere sends up and out. W/m² per W/m² of sunlight toward
/// `to_light`, RGB, with its standard error.
pub fn trace_irradiance(
    atmosphere: &Atmosphere,
    ground_albedo: Vec3,
    point: Vec3,
    normal: Vec3,
    to_light: Vec3,
    paths: u32,
    seed: u64,
) -> (Vec3, Vec3) {
    let point = onto_ground(atmosphere, point.as_dvec3());
    let normal = normal.as_dvec3().normalize_or(DVec3::Z);
    let traced = per_channel(
        atmosphere,
        ground_albedo,
        to_light,
        paths,
        seed,
        |_| Some(()),
        |medium, (), random| {
            // Cosine-weighted directions: the irradiance is pi times the
            // mean radiance.
            let from = random.cosine_direction(normal);
            let irradiance = medium.clip(point, from, f64::INFINITY).map_or(0.0, |view| {
                PI * medium.radiance_path(&view, &medium.track(&view), random)
            });
            (irradiance, 0.0)
        },
    );
    (traced.single, traced.error)
}

/// Transmittance (RGB in [0, 1]) from `point` (metres, body frame) along the
/// unit vector `direction` out of the atmosphere, zero where the planet is
/// in the way: the attenuation the tracer applies to sunlight, by the same
/// quadrature, with ozone.
pub fn trace_transmittance(atmosphere: &Atmosphere, point: Vec3, direction: Vec3) -> Vec3 {
    let point = onto_ground(atmosphere, point.as_dvec3());
    Vec3::from_array(std::array::from_fn(|channel| {
        Medium::new(atmosphere, channel, Vec3::ZERO, direction).sun(point) as f32
    }))
}

/// Per channel, the means over `paths` paths of the two parts of a path's
/// sample and the standard error of their sum; zero where `prepare` (the
/// work shared by a channel's paths) finds nothing to trace.
fn per_channel<P>(
    atmosphere: &Atmosphere,
    ground_albedo: Vec3,
    to_light: Vec3,
    paths: u32,
    seed: u64,
    prepare: impl Fn(&Medium) -> Option<P>,
    sample: impl Fn(&Medium, &P, &mut Random) -> (f64, f64),
) -> TracedScattering {
    let traced: [[f32; 3]; 3] = std::array::from_fn(|channel| {
        let medium = Medium::new(atmosphere, channel, ground_albedo, to_light);
        let Some(prepared) = prepare(&medium) else {
            return [0.0; 3];
        };
        let (mut first, mut second, mut total) =
            (Mean::default(), Mean::default(), Mean::default());
        for path in 0..paths {
            let (a, b) = sample(&medium, &prepared, &mut Random::new(seed, channel, path));
            first.add(a);
            second.add(b);
            total.add(a + b);
        }
        [first.mean(), second.mean(), total.standard_error()].map(|x| x as f32)
    });
    let part = |i: usize| Vec3::from_array(traced.map(|channel| channel[i]));
    TracedScattering {
        single: part(0),
        multiple: part(1),
        error: part(2),
    }
}

/// A point below the ground moved up onto it.
fn onto_ground(atmosphere: &Atmosphere, point: DVec3) -> DVec3 {
    let ground = f64::from(atmosphere.planet_radius);
    if point.length() < ground {
        point.normalize_or(DVec3::Z) * ground
    } else {
        point
    }
}

/// Events after which Russian roulette may end a path.
const ROULETTE_AFTER: u32 = 4;

/// Optical depth past which the transmittance is taken as zero: e^-60 is
/// below every contribution that can show beside the rest.
const OPAQUE: f64 = 60.0;

/// Largest height change across one band of a ray for delta tracking, in
/// local scale heights of the density: a band's majorant is at most about e
/// times the extinction anywhere in it, so most tentative collisions are real.
const BAND_SCALE_HEIGHTS: f64 = 1.0;

/// Largest height change across one piece of a ray for quadrature, in local
/// scale heights: 5-point Gauss-Legendre integrates such a piece to about
/// 1e-6 even where the ray is tangent to the shell.
const PIECE_SCALE_HEIGHTS: f64 = 2.0;

/// Gauss-Legendre nodes and weights on [0, 1].
const GAUSS: [(f64, f64); 5] = [
    (0.046_910_077_030_668, 0.118_463_442_528_094_5),
    (0.230_765_344_947_158_5, 0.239_314_335_249_683_2),
    (0.5, 0.284_444_444_444_444_4),
    (0.769_234_655_052_841_5, 0.239_314_335_249_683_2),
    (0.953_089_922_969_332, 0.118_463_442_528_094_5),
];

/// A ray `origin + t dir` with its perigee, where the height turns.
struct Ray {
    origin: DVec3,
    /// unit vector
    dir: DVec3,
    /// metres along the ray
    perigee_t: f64,
    /// squared radius at the perigee, m²
    perigee_r2: f64,
}

impl Ray {
    fn new(origin: DVec3, dir: DVec3) -> Self {
        let along = origin.dot(dir);
        Self {
            origin,
            dir,
            perigee_t: -along,
            perigee_r2: (origin.length_squared() - along * along).max(0.0),
        }
    }

    fn at(&self, t: f64) -> DVec3 {
        self.origin + self.dir * t
    }

    fn radius(&self, t: f64) -> f64 {
        (self.perigee_r2 + (t - self.perigee_t).powi(2)).sqrt()
    }

    /// The distances from the perigee to where the ray crosses the sphere of
    /// `radius` metres, if it does.
    fn half_chord(&self, radius: f64) -> Option<f64> {
        let squared = radius * radius - self.perigee_r2;
        (squared > 0.0).then(|| squared.sqrt())
    }
}

/// The part of a ray inside the atmosphere: it starts at `ray.origin` and
/// runs `length` metres, ending on the ground if `ground` is set.
struct Stretch {
    ray: Ray,
    /// metres
    length: f64,
    ground: bool,
}

/// A stretch's optical depth piece by piece, for drawing points on it in
/// proportion to extinction times transmittance.
struct Track {
    /// Each piece's ends (metres along the ray) and the optical depth
    /// before it.
    pieces: Vec<(f64, f64, f64)>,
    /// The whole stretch's optical depth.
    depth: f64,
}

/// One RGB channel of the atmosphere in f64, with the ground's albedo and
/// the light, as a scalar transport problem.
struct Medium<'a> {
    atmosphere: &'a Atmosphere,
    /// metres
    planet_radius: f64,
    /// metres
    top_radius: f64,
    /// 1/m, the inverse scale heights
    rayleigh_falloff: f64,
    mie_falloff: f64,
    /// 1/m at the ground (the ozone's at its peak)
    rayleigh: f64,
    mie_scattering: f64,
    mie_extinction: f64,
    ozone: f64,
    mie_g: f32,
    albedo: f64,
    /// unit vector toward the light
    light: DVec3,
    /// Radii (m) of the spheres that cut rays into bands for delta tracking,
    /// ascending from the ground to the top, ...
    band_radii: Vec<f64>,
    /// ... the largest extinction (1/m) in each band, ...
    majorants: Vec<f64>,
    /// ... and the vertical optical depth from each of the spheres to the
    /// top, which no ray from there to space has less of.
    columns: Vec<f64>,
    /// Radii (m) of the spheres that cut rays into pieces for quadrature.
    piece_radii: Vec<f64>,
}

impl<'a> Medium<'a> {
    fn new(atmosphere: &'a Atmosphere, channel: usize, albedo: Vec3, to_light: Vec3) -> Self {
        let mut medium = Self {
            atmosphere,
            planet_radius: f64::from(atmosphere.planet_radius),
            top_radius: f64::from(atmosphere.top_radius),
            rayleigh_falloff: 1.0 / f64::from(atmosphere.rayleigh_scale_height),
            mie_falloff: 1.0 / f64::from(atmosphere.mie_scale_height),
            rayleigh: f64::from(atmosphere.rayleigh_scattering[channel]),
            mie_scattering: f64::from(atmosphere.mie_scattering[channel]),
            mie_extinction: f64::from(atmosphere.mie_extinction[channel]),
            ozone: f64::from(atmosphere.ozone_absorption[channel]),
            mie_g: atmosphere.mie_g,
            albedo: f64::from(albedo[channel]),
            light: to_light.as_dvec3().normalize_or_zero(),
            band_radii: Vec::new(),
            majorants: Vec::new(),
            columns: Vec::new(),
            piece_radii: Vec::new(),
        };
        medium.piece_radii = medium.levels(PIECE_SCALE_HEIGHTS);
        medium.band_radii = medium.levels(BAND_SCALE_HEIGHTS);
        medium.majorants = medium
            .band_radii
            .windows(2)
            .map(|band| {
                // The exponentials peak at the bottom, the ozone tent (with
                // its kinks on band edges) at one end.
                let ozone = |radius: f64| {
                    atmosphere.ozone_density_f64(radius - medium.planet_radius) * medium.ozone
                };
                let (extinction, _, _) = medium.coefficients(band[0]);
                let ozone_bottom = ozone(band[0]);
                // Slightly above the largest value, for rays that start
                // within rounding of a band's lower edge.
                (extinction - ozone_bottom + ozone_bottom.max(ozone(band[1]))) * (1.0 + 1e-6)
            })
            .collect();
        medium.columns = medium
            .band_radii
            .iter()
            .map(|&radius| {
                let ray = Ray::new(DVec3::Z * radius, DVec3::Z);
                medium.depth(&ray, medium.top_radius - radius, f64::INFINITY)
            })
            .collect();
        medium
    }

    /// Heights stepping by `scale_heights` of the local scale height of the
    /// Rayleigh and Mie extinction, plus the ozone tent's three kinks, as
    /// radii.
    fn levels(&self, scale_heights: f64) -> Vec<f64> {
        let thickness = self.top_radius - self.planet_radius;
        let mut heights = vec![0.0];
        let mut height: f64 = 0.0;
        loop {
            let rayleigh = self.rayleigh * (-height * self.rayleigh_falloff).exp();
            let mie = self.mie_extinction * (-height * self.mie_falloff).exp();
            let falloff =
                (rayleigh * self.rayleigh_falloff + mie * self.mie_falloff) / (rayleigh + mie);
            let step = if falloff > 0.0 {
                scale_heights / falloff
            } else {
                thickness
            };
            height += step.min(0.25 * thickness);
            if height >= thickness {
                break;
            }
            heights.push(height);
        }
        heights.push(thickness);
        if self.ozone > 0.0 {
            let (centre, half) = (
                f64::from(self.atmosphere.ozone_center_height),
                0.5 * f64::from(self.atmosphere.ozone_width),
            );
            heights.extend(
                [centre - half, centre, centre + half]
                    .into_iter()
                    .filter(|h| (0.0..thickness).contains(h)),
            );
        }
        heights.sort_by(f64::total_cmp);
        heights.dedup();
        heights
            .into_iter()
            .map(|h| self.planet_radius + h)
            .collect()
    }

    /// Extinction, Rayleigh scattering and Mie scattering at `radius`
    /// metres, 1/m; the ground's below the ground, zero above the top.
    fn coefficients(&self, radius: f64) -> (f64, f64, f64) {
        if radius > self.top_radius {
            return (0.0, 0.0, 0.0);
        }
        let height = (radius - self.planet_radius).max(0.0);
        let rayleigh = self.rayleigh * (-height * self.rayleigh_falloff).exp();
        let mie = (-height * self.mie_falloff).exp();
        let ozone = if self.ozone > 0.0 {
            self.ozone * self.atmosphere.ozone_density_f64(height)
        } else {
            0.0
        };
        (
            rayleigh + self.mie_extinction * mie + ozone,
            rayleigh,
            self.mie_scattering * mie,
        )
    }

    fn extinction(&self, radius: f64) -> f64 {
        self.coefficients(radius).0
    }

    /// The part of `origin + t dir`, t in [0, `distance`], inside the
    /// atmosphere and before the ground, rebased to start where it enters.
    fn clip(&self, origin: DVec3, dir: DVec3, distance: f64) -> Option<Stretch> {
        let line = Ray::new(origin, dir);
        let top = line.half_chord(self.top_radius)?;
        let start = (line.perigee_t - top).max(0.0);
        let mut end = (line.perigee_t + top).min(distance);
        let mut ground = false;
        if let Some(half) = line.half_chord(self.planet_radius) {
            let hit = line.perigee_t - half;
            if hit >= start && hit <= end {
                (end, ground) = (hit, true);
            }
        }
        (end > start).then(|| Stretch {
            ray: Ray::new(line.at(start), dir),
            length: end - start,
            ground,
        })
    }

    /// Calls `visit` on consecutive pieces `[a, b]` of `[0, end]` along `ray`
    /// on which the height is monotonic and between two consecutive `levels`
    /// (radii), with the index of the lower one, until it breaks.
    fn pieces<B>(
        ray: &Ray,
        end: f64,
        levels: &[f64],
        mut visit: impl FnMut(f64, f64, usize) -> ControlFlow<B>,
    ) -> Option<B> {
        // A level this close to the current radius counts as passed.
        const SLACK: f64 = 1e-10;
        let last_band = levels.len().saturating_sub(2);
        let mut t = 0.0;
        while t < end {
            let radius = ray.radius(t);
            let (next, band) = if t < ray.perigee_t {
                let below = levels.partition_point(|&level| level < radius * (1.0 - SLACK));
                let next = below
                    .checked_sub(1)
                    .and_then(|k| ray.half_chord(levels[k]))
                    .map_or(ray.perigee_t, |half| ray.perigee_t - half);
                (next, below.saturating_sub(1))
            } else {
                let above = levels.partition_point(|&level| level <= radius * (1.0 + SLACK));
                let next = levels
                    .get(above)
                    .and_then(|&level| ray.half_chord(level))
                    .map_or(end, |half| ray.perigee_t + half);
                (next, above.saturating_sub(1))
            };
            let next = if next > t { next.min(end) } else { end };
            if let ControlFlow::Break(b) = visit(t, next, band.min(last_band)) {
                return Some(b);
            }
            t = next;
        }
        None
    }

    /// Optical depth along `ray` over `[a, b]`, a stretch of one piece.
    fn piece_depth(&self, ray: &Ray, a: f64, b: f64) -> f64 {
        let span = b - a;
        GAUSS
            .iter()
            .map(|(x, weight)| weight * self.extinction(ray.radius(a + span * x)))
            .sum::<f64>()
            * span
    }

    /// Optical depth along `ray` over `[0, end]`, stopping once it passes
    /// `enough`.
    fn depth(&self, ray: &Ray, end: f64, enough: f64) -> f64 {
        let mut depth = 0.0;
        Self::pieces(ray, end, &self.piece_radii, |a, b, _| {
            depth += self.piece_depth(ray, a, b);
            if depth > enough {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        depth
    }

    fn track(&self, stretch: &Stretch) -> Track {
        let mut pieces = Vec::new();
        let mut depth = 0.0;
        Self::pieces::<()>(
            &stretch.ray,
            stretch.length,
            &self.piece_radii,
            |a, b, _| {
                pieces.push((a, b, depth));
                depth += self.piece_depth(&stretch.ray, a, b);
                ControlFlow::Continue(())
            },
        );
        Track { pieces, depth }
    }

    /// Where along `ray` the optical depth from its origin reaches `target`,
    /// at most `track.depth`: Newton's method on the monotonic depth within
    /// the piece that holds it, falling back to bisection when a step leaves
    /// the bracket.
    fn invert(&self, ray: &Ray, track: &Track, target: f64) -> f64 {
        let k = track
            .pieces
            .partition_point(|piece| piece.2 <= target)
            .saturating_sub(1);
        let (a, b, before) = track.pieces[k];
        let after = track.pieces.get(k + 1).map_or(track.depth, |piece| piece.2);
        let target = target - before;
        let (mut low, mut high) = (a, b);
        // Start from an extinction exponential in t between the ends.
        let share = (target / (after - before)).clamp(0.0, 1.0);
        let growth = (self.extinction(ray.radius(b)) / self.extinction(ray.radius(a))).ln();
        let fraction = if growth.is_finite() && growth.abs() > 1e-6 {
            (share * growth.exp_m1()).ln_1p() / growth
        } else {
            share
        };
        let mut t = a + (b - a) * fraction.clamp(0.0, 1.0);
        for _ in 0..50 {
            let excess = self.piece_depth(ray, a, t) - target;
            if excess.abs() <= 1e-12 * target.max(1.0) {
                break;
            }
            if excess > 0.0 {
                high = t;
            } else {
                low = t;
            }
            let newton = t - excess / self.extinction(ray.radius(t));
            t = if newton > low && newton < high {
                newton
            } else {
                0.5 * (low + high)
            };
            if high - low <= 1e-9 * (b - a) {
                break;
            }
        }
        t
    }

    /// Delta tracking: where along `stretch` a path flying free collides,
    /// or `None` if it gets through. Tentative collisions come at the rate of
    /// each band's majorant and are real in proportion to the extinction.
    fn flight(&self, stretch: &Stretch, random: &mut Random) -> Option<f64> {
        Self::pieces(
            &stretch.ray,
            stretch.length,
            &self.band_radii,
            |a, b, band| {
                let majorant = self.majorants[band];
                if majorant <= 0.0 {
                    return ControlFlow::Continue(());
                }
                let mut t = a;
                loop {
                    t -= (1.0 - random.uniform()).ln() / majorant;
                    if t >= b {
                        return ControlFlow::Continue(());
                    }
                    if random.uniform() * majorant < self.extinction(stretch.ray.radius(t)) {
                        return ControlFlow::Break(t);
                    }
                }
            },
        )
    }

    /// Transmittance of the direct sunlight to `point`, zero where the
    /// planet is in the way.
    fn sun(&self, point: DVec3) -> f64 {
        if self.light == DVec3::ZERO {
            return 0.0;
        }
        // Every way out from below a sphere crosses at least its column.
        let above = self
            .band_radii
            .partition_point(|&radius| radius <= point.length());
        if self
            .columns
            .get(above)
            .is_some_and(|&column| column > OPAQUE)
        {
            return 0.0;
        }
        match self.clip(point, self.light, f64::INFINITY) {
            Some(stretch) if stretch.ground => 0.0,
            Some(stretch) => {
                let depth = self.depth(&stretch.ray, stretch.length, OPAQUE);
                if depth > OPAQUE { 0.0 } else { (-depth).exp() }
            }
            // Outside the atmosphere, or on its edge looking out: the
            // planet, inside the top sphere, cannot be in the way either.
            None => 1.0,
        }
    }

    /// The phase function, 1/sr, of a mixture scattering `rayleigh` and
    /// `mie` (1/m), for the cosine `mu` between the traced direction and the
    /// light.
    fn phase(&self, rayleigh: f64, mie: f64, mu: f64) -> f64 {
        let mu = mu as f32;
        (rayleigh * f64::from(rayleigh_phase(mu)) + mie * f64::from(mie_phase(mu, self.mie_g)))
            / (rayleigh + mie)
    }

    /// One path's (single, multiple) sample of the in-scatter along
    /// `stretch`, whose optical depth is tracked by `track`.
    fn segment_path(&self, stretch: &Stretch, track: &Track, random: &mut Random) -> (f64, f64) {
        // Truncated to the segment: every path scatters on it.
        let reach = -(-track.depth).exp_m1();
        if reach <= 0.0 {
            return (0.0, 0.0);
        }
        let ray = &stretch.ray;
        let target = -(-reach * random.uniform()).ln_1p();
        let t = self.invert(ray, track, target);
        match self.scatter(ray.at(t), ray.dir, reach, random) {
            Some(event) => (
                event.light,
                self.walk(event.point, event.dir, event.weight, random),
            ),
            None => (0.0, 0.0),
        }
    }

    /// One path's sample of the radiance arriving at `stretch.ray.origin`
    /// from along the stretch: the in-scatter on it, and what the ground at
    /// its end reflects.
    fn radiance_path(&self, stretch: &Stretch, track: &Track, random: &mut Random) -> f64 {
        let (single, multiple) = self.segment_path(stretch, track, random);
        let mut total = single + multiple;
        if stretch.ground && track.depth < OPAQUE {
            let transmittance = (-track.depth).exp();
            let event = self.reflect(stretch.ray.at(stretch.length), transmittance, random);
            total += event.light + self.walk(event.point, event.dir, event.weight, random);
        }
        total
    }

    /// The scattered radiance arriving at `point` from `dir`, times `weight`:
    /// free flights from event to event, next-event estimation at each.
    fn walk(&self, mut point: DVec3, mut dir: DVec3, weight: f64, random: &mut Random) -> f64 {
        let start = weight;
        let mut weight = weight;
        let mut total = 0.0;
        let mut events = 0;
        while weight > 0.0 {
            let Some(stretch) = self.clip(point, dir, f64::INFINITY) else {
                break;
            };
            let event = match self.flight(&stretch, random) {
                Some(t) => self.scatter(stretch.ray.at(t), dir, weight, random),
                None if stretch.ground => {
                    Some(self.reflect(stretch.ray.at(stretch.length), weight, random))
                }
                None => None,
            };
            let Some(event) = event else {
                break;
            };
            total += event.light;
            (point, dir, weight) = (event.point, event.dir, event.weight);
            events += 1;
            if events >= ROULETTE_AFTER {
                let survival = (weight / start).min(1.0);
                if random.uniform() >= survival {
                    break;
                }
                weight /= survival;
            }
        }
        total
    }

    /// A path arriving with `weight` along `dir` scatters at `point`: the
    /// sunlight it scatters back along the path, and how it goes on; `None`
    /// where nothing scatters there.
    fn scatter(&self, point: DVec3, dir: DVec3, weight: f64, random: &mut Random) -> Option<Event> {
        let (extinction, rayleigh, mie) = self.coefficients(point.length());
        if rayleigh + mie <= 0.0 {
            return None;
        }
        let weight = weight * (rayleigh + mie) / extinction;
        Some(Event {
            light: weight * self.phase(rayleigh, mie, dir.dot(self.light)) * self.sun(point),
            point,
            dir: self.scatter_direction(dir, rayleigh, mie, random),
            weight,
        })
    }

    /// A path arriving with `weight` at the ground near `point` bounces off
    /// it: the sunlight the ground reflects back along the path, and how it
    /// goes on.
    fn reflect(&self, point: DVec3, weight: f64, random: &mut Random) -> Event {
        let normal = point.normalize();
        let point = normal * self.planet_radius;
        let lit = normal.dot(self.light).max(0.0);
        Event {
            light: if lit > 0.0 {
                weight * self.albedo / PI * lit * self.sun(point)
            } else {
                0.0
            },
            point,
            dir: random.cosine_direction(normal),
            weight: weight * self.albedo,
        }
    }

    /// A new traced direction after scattering off `dir`, from the mixture
    /// of Rayleigh and Mie in proportion to their scattering coefficients.
    fn scatter_direction(&self, dir: DVec3, rayleigh: f64, mie: f64, random: &mut Random) -> DVec3 {
        let mu = if random.uniform() * (rayleigh + mie) < rayleigh {
            random.rayleigh_cosine()
        } else {
            random.cornette_shanks_cosine(f64::from(self.mie_g))
        };
        random.around(dir, mu)
    }
}

/// What one scattering or bounce gives a path.
struct Event {
    /// The sunlight sent back along the path, by next-event estimation,
    /// times the path's weight.
    light: f64,
    /// Where the path goes on from, metres, and which way (unit vector).
    point: DVec3,
    dir: DVec3,
    /// The path's weight from here on.
    weight: f64,
}

/// Running mean and variance of one estimator's samples.
#[derive(Default)]
struct Mean {
    count: f64,
    sum: f64,
    squares: f64,
}

impl Mean {
    fn add(&mut self, x: f64) {
        self.count += 1.0;
        self.sum += x;
        self.squares += x * x;
    }

    fn mean(&self) -> f64 {
        if self.count > 0.0 {
            self.sum / self.count
        } else {
            0.0
        }
    }

    fn standard_error(&self) -> f64 {
        if self.count < 2.0 {
            return 0.0;
        }
        let mean = self.mean();
        let variance = (self.squares - self.count * mean * mean).max(0.0) / (self.count - 1.0);
        (variance / self.count).sqrt()
    }
}

/// SplitMix64 (Steele, Lea and Flood 2014): small, fast, and each path gets
/// its own stream, so results do not depend on the order paths run in.
struct Random(u64);

impl Random {
    fn new(seed: u64, channel: usize, path: u32) -> Self {
        let stream = ((channel as u64) << 32) | u64::from(path);
        Self(mix(seed ^ mix(stream.wrapping_add(0x5851_f42d_4c95_7f2d))))
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix(self.0)
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A unit vector at cosine `mu` from `axis`, uniform in azimuth.
    fn around(&mut self, axis: DVec3, mu: f64) -> DVec3 {
        let (u, v) = axis.any_orthonormal_pair();
        let phi = 2.0 * PI * self.uniform();
        let sin = (1.0 - mu * mu).max(0.0).sqrt();
        (axis * mu + (u * phi.cos() + v * phi.sin()) * sin).normalize()
    }

    /// A direction about `normal` with pdf cos(theta) / pi.
    fn cosine_direction(&mut self, normal: DVec3) -> DVec3 {
        let mu = self.uniform().sqrt();
        self.around(normal, mu)
    }

    /// A cosine drawn from the Rayleigh phase function, by inverting its
    /// cumulative distribution (a cubic, solved by Cardano's formula).
    fn rayleigh_cosine(&mut self) -> f64 {
        let q = 2.0 - 4.0 * self.uniform();
        let root = (q * q + 1.0).sqrt();
        ((root - q).cbrt() - (root + q).cbrt()).clamp(-1.0, 1.0)
    }

    /// A cosine drawn from the Cornette-Shanks phase function: a
    /// Henyey-Greenstein draw kept with probability (1 + mu^2) / 2, since
    /// Cornette-Shanks is Henyey-Greenstein times (1 + mu^2).
    fn cornette_shanks_cosine(&mut self, g: f64) -> f64 {
        loop {
            let u = self.uniform();
            let mu = if g.abs() < 1e-4 {
                2.0 * u - 1.0
            } else {
                let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
                ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
            };
            if 2.0 * self.uniform() < 1.0 + mu * mu {
                return mu;
            }
        }
    }
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean of `f(mu)` under a phase function, by the midpoint rule.
    fn phase_mean(phase: impl Fn(f32) -> f32, f: impl Fn(f64) -> f64) -> f64 {
        let steps = 100_000;
        (0..steps)
            .map(|i| {
                let mu = -1.0 + 2.0 * (i as f64 + 0.5) / steps as f64;
                f(mu) * f64::from(phase(mu as f32)) * 2.0 * PI * 2.0 / steps as f64
            })
            .sum()
    }

    fn sample_mean(draw: impl Fn(&mut Random) -> f64, f: impl Fn(f64) -> f64) -> f64 {
        let mut random = Random::new(11, 0, 0);
        let n = 200_000;
        (0..n).map(|_| f(draw(&mut random))).sum::<f64>() / n as f64
    }

    #[test]
    fn phase_sampling_draws_the_phase_functions() {
        // Moments that tell the shapes apart, to about 3 standard errors.
        for f in [|mu: f64| mu, |mu: f64| mu * mu, |mu: f64| mu.powi(4)] {
            let want = phase_mean(rayleigh_phase, f);
            let got = sample_mean(Random::rayleigh_cosine, f);
            assert!((got - want).abs() < 3e-3, "Rayleigh: {got} vs {want}");
            for g in [-0.3, 0.0, 0.65, 0.9] {
                let want = phase_mean(|mu| mie_phase(mu, g as f32), f);
                let got = sample_mean(|r| r.cornette_shanks_cosine(g), f);
                assert!((got - want).abs() < 3e-3, "g = {g}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn drawn_points_sit_where_the_optical_depth_reaches_its_target() {
        let atmosphere = Atmosphere::earth();
        let medium = Medium::new(&atmosphere, 1, Vec3::ZERO, Vec3::Z);
        let camera = DVec3::Z * (f64::from(atmosphere.planet_radius) + 2.0);
        // Up, along the horizon, and down to the ground.
        for dir in [
            DVec3::new(0.0, 0.6, 0.8),
            DVec3::X,
            DVec3::new(0.9, 0.0, -0.1),
        ] {
            let stretch = medium.clip(camera, dir.normalize(), f64::INFINITY).unwrap();
            let track = medium.track(&stretch);
            for share in [0.01, 0.3, 0.7, 0.999] {
                let target = share * track.depth;
                let t = medium.invert(&stretch.ray, &track, target);
                let depth = medium.depth(&stretch.ray, t, f64::INFINITY);
                assert!(
                    (depth - target).abs() < 1e-8 * track.depth,
                    "{dir}: depth {depth} at {t} m, wanted {target}"
                );
            }
        }
    }

    #[test]
    fn free_flights_escape_in_proportion_to_the_transmittance() {
        let atmosphere = Atmosphere::earth();
        for channel in 0..3 {
            let medium = Medium::new(&atmosphere, channel, Vec3::ZERO, Vec3::Z);
            let point = DVec3::new(0.0, 0.0, f64::from(atmosphere.planet_radius) + 500.0);
            let dir = DVec3::new(0.95, 0.0, 0.05).normalize();
            let stretch = medium.clip(point, dir, f64::INFINITY).unwrap();
            let transmittance = (-medium.track(&stretch).depth).exp();
            let mut random = Random::new(3, channel, 0);
            let n = 100_000;
            let escaped = (0..n)
                .filter(|_| medium.flight(&stretch, &mut random).is_none())
                .count() as f64
                / n as f64;
            let error = (transmittance * (1.0 - transmittance) / n as f64).sqrt();
            assert!(
                (escaped - transmittance).abs() < 4.0 * error + 1e-4,
                "channel {channel}: {escaped} escaped, transmittance {transmittance}"
            );
        }
    }
}
