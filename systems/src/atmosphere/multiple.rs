//! The per-body multiple-scattering table: the radiance field of every
//! scattered order at a point, as its mean and its dipole, and the sky's
//! irradiance on a horizontal surface, per height and cosine of the light's
//! zenith angle.
//!
//! The field is built by successive orders of scattering in the true
//! spherical shell (the planet's shadow, twilight, the ground), not by
//! Hillaire's (2020) `1 / (1 - f_ms)` series, which assumes every order
//! looks like the second and fails in thick, forward-scattering haze.
//!
//! At every texel the radiance arriving from each direction of a fixed
//! quadrature is a march along the ray to the top or to the ground. The
//! first order's source is the sunlight scattered once, with the exact
//! phase functions; the ground adds the albedo times its irradiance. Every
//! later order's source is the previous order's field scattered once more,
//! from its mean and dipole (the phase function's first two Legendre terms),
//! interpolated from the previous order's table. The orders are summed by
//! solving `(I - K) x = first order` with GMRES, `K` being the step from one
//! order to the next: deep in thick haze successive orders shrink by little
//! more than the single-scattering albedo, and neither the plain series nor
//! a geometric tail per texel converges in a few dozen steps there.
//!
//! The rays' geometry (where every node is, its height and transmittance
//! back to the texel) depends only on the texel's height and the ray's
//! zenith angle, so it is worked out once for every column and zenith
//! angle; the orders then only look up and sum.
//!
//! Columns run over the height `h` as `sqrt(h / thickness)`, crowded toward
//! the ground where the density changes fastest; rows over the cosine
//! `mu_s` of the light's zenith angle, crowded around the horizon where
//! twilight changes fastest (see [`row_coord`]).

use std::f64::consts::PI;
use std::ops::{Add, Mul, Sub};

use glam::{Vec3, Vec3A};
use rayon::prelude::*;

use super::instructions::{Instructions, Portable};
use super::lanes::{Lanes, Lanes3, each};
use super::parameters::{Atmosphere, AtmosphereError};
use super::phase::{mie_phase, rayleigh_phase};
use super::quadrature::gauss_legendre;
use crate::progress::Progress;

/// Channels of a texel: mean, up and sun components of the dipole, and
/// irradiance, each RGB.
const CHANNELS: usize = 12;
type Texel = [f32; CHANNELS];

/// How strongly the rows crowd around the horizon: the spacing in `mu_s` at
/// the horizon is `1 / (1 + c)` of an even spacing, and at the zenith
/// `1 + c` times it.
const MU_CROWDING: f32 = 1.5;

/// How finely one pass samples the directions from a texel and the rays
/// along them.
#[derive(Clone, Copy)]
struct Quadrature {
    /// Zenith-angle nodes: Gauss-Legendre in the cosine on the sky above
    /// the horizontal, on the sky below it down to the ground's horizon,
    /// and on the ground, so that no rule straddles a discontinuity of the
    /// field.
    sky: usize,
    limb: usize,
    ground: usize,
    /// Azimuth nodes over a half turn (the field is symmetric about the
    /// plane of the vertical and the light); the midpoint rule is exact for
    /// the low harmonics of a smooth periodic field.
    azimuths: usize,
    /// Nodes along each ray, spread evenly in the transmittance of its
    /// clearest channel (see [`Column::ray`]).
    ray_nodes: usize,
}

/// The first order, whose source is the sunlight with its sharp phase
/// functions and the planet's shadow.
const FIRST_ORDER: Quadrature = Quadrature {
    sky: 6,
    limb: 3,
    ground: 3,
    azimuths: 6,
    ray_nodes: 16,
};

/// The step from one order to the next, whose source is the smooth field
/// of the orders before it: mean and dipole only.
const LATER_ORDERS: Quadrature = Quadrature {
    sky: 6,
    limb: 3,
    ground: 3,
    azimuths: 4,
    ray_nodes: 16,
};

/// Intervals of the fine profile each ray's nodes are placed on.
const PROFILE_STEPS: usize = 128;
/// Share of each ray's node placement spread evenly in distance rather than
/// in transmittance, so that the far part of a thick ray is not left bare.
const EVEN_SHARE: f64 = 0.1;

/// The shares of a build's time that its steps end at, for its progress
/// (fractions of the whole build):
/// the rays of every column, the first order with each texel's light, the
/// row blocks of the preconditioner, and the sum of the orders; the last
/// order takes the rest.
const BUILD_SHARE: f64 = 0.1;
const FIRST_ORDER_SHARE: f64 = 0.27;
const BLOCKS_SHARE: f64 = 0.55;
const SOLVE_SHARE: f64 = 0.9;

/// The vertical optical depth of the clearest channel above which the sum
/// of the orders is preconditioned (see [`RowBlocks`]). Below it the
/// orders shrink fast and plain GMRES takes only two steps more than it
/// would preconditioned, which costs less than building the blocks.
const PRECONDITIONED_DEPTH: f64 = 1.0;

/// Steps from one order to the next that the sum of the orders may take at
/// most, and the Krylov dimension before GMRES restarts.
const MAX_STEPS: usize = 60;
const KRYLOV_DIMENSION: usize = 30;
/// The sum stops where its residual is this fraction of the first order,
/// per colour.
const SOLVE_TOLERANCE: f64 = 1e-5;

/// The sun's transmittance table: heights by cosines above the horizon.
const SUN_COLUMNS: usize = 64;
const SUN_ROWS: usize = 64;
/// Gauss-Legendre nodes per monotonic stretch of a ray to the top.
const LENGTH_NODES: usize = 24;

/// One point's multiple-scattering field: the radiance of every scattered
/// order (the direct light excluded) from direction `w` is about
/// `mean + up * w_up + sun * w_sun`, with `w_up` and `w_sun` the components
/// of `w` along the vertical and the horizontal toward the light; all per
/// steradian for a light of unit irradiance, RGB.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MultipleSample {
    /// `(1 / 4 pi) integral L dw`, 1/sr, RGB.
    pub mean: Vec3,
    /// Vertical component of `(3 / 4 pi) integral L w dw`, 1/sr, RGB.
    pub up: Vec3,
    /// Component toward the light's azimuth of `(3 / 4 pi) integral L w dw`,
    /// 1/sr, RGB.
    pub sun: Vec3,
    /// Irradiance on a horizontal surface from the sky, every order:
    /// `integral over the upper hemisphere of L cos`, W/m² per W/m², RGB.
    pub irradiance: Vec3,
}

/// The field of [`MultipleSample`] for N points: what the vertex colours
/// scatter toward the camera, without the irradiance.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MultipleLanes<const N: usize> {
    pub mean: Lanes3<N>,
    pub up: Lanes3<N>,
    pub sun: Lanes3<N>,
}

/// A body's multiple-scattering table; see the module documentation.
#[derive(Clone, Debug, PartialEq, bevy_ecs::component::Component)]
pub struct MultipleScatteringTable {
    width: usize,
    height: usize,
    /// Row-major: `texels[row * width + column]`.
    texels: Vec<Texel>,
    /// See [`MultipleScatteringTable::texels`].
    display: Vec<f32>,
    /// metres
    planet_radius: f32,
    /// metres
    thickness: f32,
    ground_albedo: Vec3,
}

/// The first Legendre moment of the normalised Cornette-Shanks phase
/// function, the mean cosine of its scattering angle: its dipole term is
/// `3 k1 mu / (4 pi)`.
pub(crate) fn mie_first_moment(g: f32) -> f32 {
    let g2 = g * g;
    3.0 * g * (4.0 + g2) / (5.0 * (2.0 + g2))
}

impl MultipleScatteringTable {
    /// Heights, columns.
    pub const WIDTH: usize = 32;
    /// Cosines of the light's zenith angle, rows.
    pub const HEIGHT: usize = 32;

    /// Builds the table for `atmosphere` over a ground of the given albedo
    /// (Lambertian, RGB in [0, 1]).
    pub fn new(atmosphere: &Atmosphere, ground_albedo: Vec3) -> Result<Self, AtmosphereError> {
        Self::with_progress(atmosphere, ground_albedo, &Progress::new())
    }

    /// [`Self::new`], saying on `progress` how far the build has got. A
    /// build cancelled on `progress` stops short of convergence, and its
    /// table is only fit to be thrown away.
    pub fn with_progress(
        atmosphere: &Atmosphere,
        ground_albedo: Vec3,
        progress: &Progress,
    ) -> Result<Self, AtmosphereError> {
        Self::with_steps(atmosphere, ground_albedo, MAX_STEPS, progress)
    }

    /// [`Self::with_progress`] with at most `max_steps` steps from one
    /// order to the next, for convergence studies.
    pub(crate) fn with_steps(
        atmosphere: &Atmosphere,
        ground_albedo: Vec3,
        max_steps: usize,
        progress: &Progress,
    ) -> Result<Self, AtmosphereError> {
        atmosphere.validate()?;
        if !ground_albedo.is_finite()
            || ground_albedo.min_element() < 0.0
            || ground_albedo.max_element() > 1.0
        {
            return Err(AtmosphereError {
                field: "ground_albedo",
                allowed: "finite and in [0, 1] in every channel".to_owned(),
                value: format!("{ground_albedo}"),
            });
        }
        let (width, height) = (Self::WIDTH, Self::HEIGHT);
        let build = Build::new(atmosphere, ground_albedo, width, height);
        progress.advance_to(BUILD_SHARE);
        let texels = build.run(max_steps, progress);
        let display = texels
            .iter()
            .flat_map(|t| {
                let luminance = 0.2126 * t[9] + 0.7152 * t[10] + 0.0722 * t[11];
                [t[0], t[1], t[2], luminance]
            })
            .collect();
        Ok(Self {
            width,
            height,
            texels,
            display,
            planet_radius: atmosphere.planet_radius,
            thickness: atmosphere.thickness(),
            ground_albedo,
        })
    }

    /// Number of columns (heights).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows (cosines of the light's zenith angle).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The table for display, tightly packed RGBA f32, row-major,
    /// `width * height * 4` values: RGB is the mean radiance
    /// ([`MultipleSample::mean`]), A the luminance (Rec. 709 weights) of the
    /// sky's irradiance on a horizontal surface.
    pub fn texels(&self) -> &[f32] {
        &self.display
    }

    /// The ground's albedo the table was built for.
    pub fn ground_albedo(&self) -> Vec3 {
        self.ground_albedo
    }

    /// The field at `radius_m` metres from the centre (clamped into the
    /// shell) where the light's direction has cosine `mu_light` with the
    /// local vertical; bilinear between texels.
    pub fn at(&self, radius_m: f32, mu_light: f32) -> MultipleSample {
        let texel = self.filter::<1, CHANNELS, Portable>(Lanes([radius_m]), Lanes([mu_light]));
        MultipleSample {
            mean: rgb(&texel, 0).lane(0),
            up: rgb(&texel, 3).lane(0),
            sun: rgb(&texel, 6).lane(0),
            irradiance: rgb(&texel, 9).lane(0),
        }
    }

    /// The field of [`Self::at`] for N points.
    #[inline(always)]
    pub(crate) fn lookup_lanes<const N: usize, S: Instructions>(
        &self,
        radius: Lanes<N>,
        mu_light: Lanes<N>,
    ) -> MultipleLanes<N> {
        let field = self.filter::<N, 9, S>(radius, mu_light);
        MultipleLanes {
            mean: rgb(&field, 0),
            up: rgb(&field, 3),
            sun: rgb(&field, 6),
        }
    }

    /// The first `C` channels of a texel for N points, bilinear between
    /// texels.
    #[inline(always)]
    fn filter<const N: usize, const C: usize, S: Instructions>(
        &self,
        radius: Lanes<N>,
        mu_light: Lanes<N>,
    ) -> [Lanes<N>; C] {
        let height = (radius - self.planet_radius).clamp(0.0, self.thickness);
        let x = (height * (1.0 / self.thickness)).sqrt() * (self.width - 1) as f32;
        let mu = mu_light.clamp(-1.0, 1.0);
        let y = row_coord(mu) * (self.height - 1) as f32;
        // Clamped on both sides, which also maps NaN to 0 (`Lanes::max`).
        let column = x.floor().clamp(0.0, (self.width - 2) as f32);
        let row = y.floor().clamp(0.0, (self.height - 2) as f32);
        let (fx, fy) = (x - column, y - row);
        let mut out = [Lanes::<N>::splat(0.0); C];
        for lane in 0..N {
            // Whole numbers in range (above), so the casts are exact.
            let at = row.0[lane] as usize * self.width + column.0[lane] as usize;
            let [a, b, d, e] =
                [at, at + 1, at + self.width, at + self.width + 1].map(|i| &self.texels[i]);
            let (fx, fy) = (fx.0[lane], fy.0[lane]);
            for (c, out) in out.iter_mut().enumerate() {
                let left = S::mul_add(d[c] - a[c], fy, a[c]);
                let right = S::mul_add(e[c] - b[c], fy, b[c]);
                out.0[lane] = S::mul_add(right - left, fx, left);
            }
        }
        out
    }
}

/// The three channels from `first` of filtered texels, as RGB.
#[inline(always)]
fn rgb<const N: usize, const C: usize>(channels: &[Lanes<N>; C], first: usize) -> Lanes3<N> {
    Lanes3 {
        x: channels[first],
        y: channels[first + 1],
        z: channels[first + 2],
    }
}

/// The row coordinate in [0, 1] of a cosine of the light's zenith angle:
/// `v = mu (1 + c) / (1 + c |mu|)` spread from -1..1 onto 0..1.
#[inline(always)]
fn row_coord<const N: usize>(mu: Lanes<N>) -> Lanes<N> {
    let c = MU_CROWDING;
    (mu * (1.0 + c) / (mu.abs() * c + 1.0) + 1.0) * 0.5
}

/// The inverse of [`row_coord`].
fn row_mu(v: f64) -> f64 {
    let c = f64::from(MU_CROWDING);
    let v = 2.0 * v - 1.0;
    v / (1.0 + c * (1.0 - v.abs()))
}

/// The atmosphere's coefficients in f64, for building.
struct Medium {
    /// metres
    planet_radius: f64,
    /// metres
    top_radius: f64,
    /// 1/m per channel: Rayleigh scattering, Mie extinction, ozone
    /// absorption at its peak
    rayleigh: [f64; 3],
    mie_extinction: [f64; 3],
    ozone: [f64; 3],
    /// metres
    rayleigh_scale_height: f64,
    mie_scale_height: f64,
    atmosphere: Atmosphere,
}

impl Medium {
    fn new(atmosphere: &Atmosphere) -> Self {
        let rgb = |v: Vec3| v.as_dvec3().to_array();
        Self {
            planet_radius: f64::from(atmosphere.planet_radius),
            top_radius: f64::from(atmosphere.top_radius),
            rayleigh: rgb(atmosphere.rayleigh_scattering),
            mie_extinction: rgb(atmosphere.mie_extinction),
            ozone: rgb(atmosphere.ozone_absorption),
            rayleigh_scale_height: f64::from(atmosphere.rayleigh_scale_height),
            mie_scale_height: f64::from(atmosphere.mie_scale_height),
            atmosphere: *atmosphere,
        }
    }

    /// Rayleigh, Mie and ozone densities at `height` metres (dimensionless).
    fn densities(&self, height: f64) -> [f64; 3] {
        let h = height.max(0.0);
        [
            (-h / self.rayleigh_scale_height).exp(),
            (-h / self.mie_scale_height).exp(),
            self.atmosphere.ozone_density_f64(h),
        ]
    }

    /// Optical depth per channel of the given Rayleigh, Mie and ozone
    /// optical lengths (metres).
    fn depth(&self, lengths: [f64; 3]) -> [f64; 3] {
        each(|c| {
            self.rayleigh[c] * lengths[0]
                + self.mie_extinction[c] * lengths[1]
                + self.ozone[c] * lengths[2]
        })
    }

    /// Height (metres) at distance `t` along the ray from radius `r` with
    /// direction cosine `mu`.
    fn height_along(&self, r: f64, mu: f64, t: f64) -> f64 {
        (r * r + t * t + 2.0 * r * t * mu).max(0.0).sqrt() - self.planet_radius
    }

    /// Cosine of the ground's horizon seen from radius `r` (0 at the ground).
    fn horizon(&self, r: f64) -> f64 {
        let h = (r - self.planet_radius).max(0.0);
        -(h * (h + 2.0 * self.planet_radius)).sqrt() / r
    }

    /// Distance from radius `r` along direction cosine `mu` to the top.
    fn to_top(&self, r: f64, mu: f64) -> f64 {
        let b = r * mu;
        -b + (b * b - r * r + self.top_radius * self.top_radius)
            .max(0.0)
            .sqrt()
    }

    /// Distance to the ground, if the ray meets it.
    fn to_ground(&self, r: f64, mu: f64) -> Option<f64> {
        let b = r * mu;
        let disc = b * b - r * r + self.planet_radius * self.planet_radius;
        (mu < 0.0 && disc >= 0.0).then(|| (-b - disc.sqrt()).max(0.0))
    }

    /// Rayleigh, Mie and ozone optical lengths (metres) from radius `r`
    /// along direction cosine `mu` to the top, for a ray that misses the
    /// ground: Gauss-Legendre on each monotonic stretch, with the nodes
    /// crowded cubically toward its low end.
    fn lengths_to_top(&self, rule: &[(f64, f64)], r: f64, mu: f64) -> [f64; 3] {
        let end = self.to_top(r, mu).max(0.0);
        let perigee = (-r * mu).clamp(0.0, end);
        let mut lengths = [0.0; 3];
        // (low end, signed span): down to the perigee, then up from it.
        for (low, span) in [(perigee, -perigee), (perigee, end - perigee)] {
            if span == 0.0 {
                continue;
            }
            for &(u, w) in rule {
                let t = low + span * u * u * u;
                let dt = 3.0 * span.abs() * u * u * w;
                let density = self.densities(self.height_along(r, mu, t));
                for (length, density) in lengths.iter_mut().zip(density) {
                    *length += density * dt;
                }
            }
        }
        lengths
    }
}

/// The sun's transmittance (RGB, ozone included) from a point toward the
/// light: columns over `sqrt(h / thickness)`, rows over
/// `sqrt((mu - mu_horizon) / (1 - mu_horizon))`; zero below the horizon.
struct SunTable {
    texels: Vec<[f32; 3]>,
    planet_radius: f64,
    thickness: f64,
}

/// Where one point falls on the sun table's columns.
#[derive(Clone, Copy, Default)]
struct SunHeight {
    column: u32,
    fx: f32,
    mu_horizon: f32,
    inverse_span: f32,
}

impl SunTable {
    fn new(medium: &Medium, rule: &[(f64, f64)]) -> Self {
        let thickness = medium.top_radius - medium.planet_radius;
        let mut texels = vec![[0.0; 3]; SUN_COLUMNS * SUN_ROWS];
        texels
            .par_chunks_mut(SUN_ROWS)
            .enumerate()
            .for_each(|(column, texels)| {
                let u = column as f64 / (SUN_COLUMNS - 1) as f64;
                let r = medium.planet_radius + u * u * thickness;
                let horizon = medium.horizon(r);
                for (row, texel) in texels.iter_mut().enumerate() {
                    let t = row as f64 / (SUN_ROWS - 1) as f64;
                    let mu = horizon + (1.0 - horizon) * t * t;
                    let depth = medium.depth(medium.lengths_to_top(rule, r, mu));
                    *texel = depth.map(|d| (-d).exp() as f32);
                }
            });
        Self {
            texels,
            planet_radius: medium.planet_radius,
            thickness,
        }
    }

    fn height(&self, radius: f64) -> SunHeight {
        let h = (radius - self.planet_radius).clamp(0.0, self.thickness);
        let x = (h / self.thickness).sqrt() * (SUN_COLUMNS - 1) as f64;
        let column = x.floor().min((SUN_COLUMNS - 2) as f64);
        let r = self.planet_radius + h;
        let mu_horizon = -(h * (h + 2.0 * self.planet_radius)).sqrt() / r;
        SunHeight {
            column: column as u32,
            fx: (x - column) as f32,
            mu_horizon: mu_horizon as f32,
            inverse_span: (1.0 / (1.0 - mu_horizon)) as f32,
        }
    }

    /// Transmittance toward a light whose direction has cosine `mu` with the
    /// vertical, at a point placed by `height`.
    fn at(&self, height: &SunHeight, mu: f32) -> [f32; 3] {
        if mu < height.mu_horizon {
            return [0.0; 3];
        }
        let y = (((mu - height.mu_horizon) * height.inverse_span).min(1.0)).sqrt()
            * (SUN_ROWS - 1) as f32;
        let row = y.floor().min((SUN_ROWS - 2) as f32);
        let fy = y - row;
        let at = height.column as usize * SUN_ROWS + row as usize;
        let [a, b, d, e] = [at, at + 1, at + SUN_ROWS, at + SUN_ROWS + 1].map(|i| self.texels[i]);
        each(|c| {
            let near = a[c] + (b[c] - a[c]) * fy;
            let far = d[c] + (e[c] - d[c]) * fy;
            near + (far - near) * height.fx
        })
    }
}

/// One node along a ray from a texel, in the frame of the texel: vertical
/// `up`, horizontal `sun_h` toward the light's azimuth, and `side`.
#[derive(Clone, Copy, Default)]
struct Node {
    /// The node's vertical is `(a cos phi, a sin phi, b)` for a ray of
    /// azimuth `phi` from `sun_h`.
    a: f32,
    b: f32,
    /// Component along the node's vertical of the direction back toward the
    /// texel.
    back_up: f32,
    /// The table column left of the node, and its fraction of the way to
    /// the next.
    column: u32,
    fx: f32,
    sun: SunHeight,
    /// Quadrature weight (metres) times the transmittance back to the texel
    /// times the Rayleigh and the Mie scattering coefficient (1/m), RGB.
    rayleigh: [f32; 3],
    mie: [f32; 3],
}

/// Where a ray meets the ground.
#[derive(Clone, Copy)]
struct Ground {
    /// as [`Node::a`] and [`Node::b`]
    a: f32,
    b: f32,
    /// transmittance from the ground back to the texel, RGB
    transmittance: [f32; 3],
}

/// One zenith angle of the direction quadrature from one column's height.
struct Ray {
    /// cosine and sine of the angle from the vertical
    cos: f32,
    sin: f32,
    /// weight of the rule in the cosine
    weight: f32,
    nodes: Vec<Node>,
    ground: Option<Ground>,
}

/// One column of texels: its height and the rays of its direction quadrature.
struct Column {
    /// metres
    radius: f64,
    rays: Vec<Ray>,
    /// cosine and weight (radians) of every azimuth node over a half turn,
    /// the same for every ray, the weights doubled for the mirror half
    azimuths: Vec<(f32, f32)>,
}

impl Column {
    fn new(build: &Build, radius: f64, quadrature: Quadrature) -> Self {
        let medium = &build.medium;
        let horizon = medium.horizon(radius);
        let mut rays = Vec::new();
        for (from, to, nodes) in [
            (0.0, 1.0, quadrature.sky),
            (horizon, 0.0, quadrature.limb),
            (-1.0, horizon, quadrature.ground),
        ] {
            for (u, w) in gauss_legendre(nodes) {
                let mu = from + (to - from) * u;
                let weight = (to - from) * w;
                rays.push(Self::ray(build, radius, mu, weight, quadrature.ray_nodes));
            }
        }
        Self {
            radius,
            rays,
            azimuths: azimuths(quadrature.azimuths),
        }
    }

    /// The ray from radius `r` whose direction has cosine `mu` with the
    /// vertical, with its quadrature weight `weight` in the cosine.
    ///
    /// The nodes are the midpoints of an even division of
    /// `s(t) = 1 - T(t) + e t / length`, with `T` the transmittance of the
    /// channel with the least extinction and `e` a tenth of `s`'s range:
    /// each node carries about the same share of the light the ray gathers,
    /// however thick the air, and some go evenly over the whole ray.
    fn ray(build: &Build, r: f64, mu: f64, weight: f64, nodes: usize) -> Ray {
        let medium = &build.medium;
        let sin = (1.0 - mu * mu).max(0.0).sqrt();
        let ground = medium.to_ground(r, mu);
        let length = ground.unwrap_or_else(|| medium.to_top(r, mu)).max(0.0);
        let mut ray = Ray {
            cos: mu as f32,
            sin: sin as f32,
            weight: weight as f32,
            nodes: Vec::with_capacity(nodes),
            ground: None,
        };
        let clearest = build.clearest;
        // The fine profile: distance, optical depth per channel.
        let distance = |i: usize| length * (i as f64 / PROFILE_STEPS as f64).powi(3);
        let extinction = |t: f64| {
            let density = medium.densities(medium.height_along(r, mu, t));
            medium.depth(density)
        };
        let mut profile = Vec::with_capacity(PROFILE_STEPS + 1);
        let (mut depth, mut previous) = ([0.0f64; 3], extinction(0.0));
        profile.push((0.0, depth));
        for i in 1..=PROFILE_STEPS {
            let (t, sigma) = (distance(i), extinction(distance(i)));
            let dt = t - distance(i - 1);
            depth = each(|c| depth[c] + 0.5 * (sigma[c] + previous[c]) * dt);
            previous = sigma;
            profile.push((t, depth));
        }
        let total = 1.0 - (-depth[clearest]).exp();
        let even = EVEN_SHARE * total + 1e-12;
        let s = |t: f64, depth: &[f64; 3]| {
            1.0 - (-depth[clearest]).exp() + even * t / length.max(f64::MIN_POSITIVE)
        };
        let s_total = s(length, &depth);
        let mut caught = [0.0f64; 3];
        if length > 0.0 {
            let mut i = 0;
            for k in 0..nodes {
                let target = (k as f64 + 0.5) / nodes as f64 * s_total;
                while i + 1 < PROFILE_STEPS && s(profile[i + 1].0, &profile[i + 1].1) < target {
                    i += 1;
                }
                let (t0, d0) = profile[i];
                let (t1, d1) = profile[i + 1];
                let (s0, s1) = (s(t0, &d0), s(t1, &d1));
                let f = if s1 > s0 {
                    ((target - s0) / (s1 - s0)).clamp(0.0, 1.0)
                } else {
                    0.5
                };
                let t = t0 + (t1 - t0) * f;
                let depth: [f64; 3] = each(|c| d0[c] + (d1[c] - d0[c]) * f);
                let sigma = extinction(t);
                let slope = sigma[clearest] * (-depth[clearest]).exp() + even / length;
                let step = s_total / nodes as f64 / slope;
                for c in 0..3 {
                    caught[c] += step * sigma[c] * (-depth[c]).exp();
                }
                ray.nodes.push(build.node(r, mu, sin, t, step, depth));
            }
        }
        // The nodes are scaled to catch exactly the light the ray does not
        // let through, so that every step from one order to the next keeps
        // the energy it should: in thick haze light scatters hundreds of
        // times, and a small excess or shortfall per step compounds.
        let scale: [f32; 3] = each(|c| {
            let absorbed = 1.0 - (-depth[c]).exp();
            if caught[c] > 0.0 {
                (absorbed / caught[c]) as f32
            } else {
                1.0
            }
        });
        for node in &mut ray.nodes {
            for (c, scale) in scale.iter().enumerate() {
                node.rayleigh[c] *= scale;
                node.mie[c] *= scale;
            }
        }
        if ground.is_some() {
            let ground_radius = medium.planet_radius;
            ray.ground = Some(Ground {
                a: (length * sin / ground_radius) as f32,
                b: ((r + length * mu) / ground_radius) as f32,
                transmittance: depth.map(|d| (-d).exp() as f32),
            });
        }
        ray
    }
}

/// Everything the orders share.
struct Build {
    medium: Medium,
    sun: SunTable,
    /// the channel with the least extinction at the ground
    clearest: usize,
    /// that channel's optical depth from the ground straight up to the top
    vertical_depth: f64,
    width: usize,
    height: usize,
    /// per column of texels, the rays of the first order and of the step
    /// from one order to the next
    first_columns: Vec<Column>,
    columns: Vec<Column>,
    /// albedo / pi, RGB
    ground_reflectance: [f32; 3],
    mie_g: f32,
    k1: f32,
    /// Rayleigh and Mie scattering, 1/m, RGB
    rayleigh: [f32; 3],
    mie: [f32; 3],
    length_rule: Vec<(f64, f64)>,
}

/// What a texel's rays need of the light's direction in every order, worked
/// out in the first: per ray, azimuth and node the node's row in the table,
/// and per ray and azimuth that of the ground it meets.
struct Light {
    nodes: Vec<LitNode>,
    ground_rows: Vec<Row>,
}

/// A row coordinate: the row above it and the fraction of the way to the next.
#[derive(Clone, Copy)]
struct Row {
    row: u32,
    fy: f32,
}

/// A node as one texel's light sees it.
#[derive(Clone, Copy)]
struct LitNode {
    row: Row,
    /// The component, along the horizontal toward the light at the node,
    /// of the direction back to the texel.
    back_sun: f32,
}

impl Build {
    fn new(atmosphere: &Atmosphere, albedo: Vec3, width: usize, height: usize) -> Self {
        let medium = Medium::new(atmosphere);
        let length_rule = gauss_legendre(LENGTH_NODES);
        let sun = SunTable::new(&medium, &length_rule);
        let ground_extinction = medium.depth(medium.densities(0.0));
        let clearest = (0..3)
            .min_by(|&a, &b| ground_extinction[a].total_cmp(&ground_extinction[b]))
            .unwrap_or(0);
        let vertical = medium.lengths_to_top(&length_rule, medium.planet_radius, 1.0);
        let vertical_depth = medium.depth(vertical)[clearest];
        let mut build = Self {
            medium,
            sun,
            clearest,
            vertical_depth,
            width,
            height,
            first_columns: Vec::new(),
            columns: Vec::new(),
            ground_reflectance: (albedo / std::f32::consts::PI).to_array(),
            mie_g: atmosphere.mie_g,
            k1: mie_first_moment(atmosphere.mie_g),
            rayleigh: atmosphere.rayleigh_scattering.to_array(),
            mie: atmosphere.mie_scattering.to_array(),
            length_rule,
        };
        let columns = |quadrature| {
            (0..width)
                .into_par_iter()
                .map(|column| Column::new(&build, build.column_radius(column), quadrature))
                .collect()
        };
        let (first, later) = (columns(FIRST_ORDER), columns(LATER_ORDERS));
        (build.first_columns, build.columns) = (first, later);
        build
    }

    fn column_radius(&self, column: usize) -> f64 {
        let u = column as f64 / (self.width - 1) as f64;
        let thickness = self.medium.top_radius - self.medium.planet_radius;
        self.medium.planet_radius + u * u * thickness
    }

    fn row_cos(&self, row: usize) -> f64 {
        row_mu(row as f64 / (self.height - 1) as f64)
    }

    /// The node at distance `t` along the ray from radius `r` with direction
    /// cosine `mu` (sine `sin`), of quadrature weight `step` metres and
    /// optical depth `depth` back to the texel.
    fn node(&self, r: f64, mu: f64, sin: f64, t: f64, step: f64, depth: [f64; 3]) -> Node {
        let medium = &self.medium;
        let radius = (r * r + t * t + 2.0 * r * t * mu).sqrt();
        let [rayleigh, mie, _] = medium.densities(radius - medium.planet_radius);
        let weight = depth.map(|d| step * (-d).exp());
        let thickness = medium.top_radius - medium.planet_radius;
        let height = (radius - medium.planet_radius).clamp(0.0, thickness);
        let x = (height / thickness).sqrt() * (self.width - 1) as f64;
        let column = x.floor().min((self.width - 2) as f64);
        Node {
            a: (t * sin / radius) as f32,
            b: ((r + t * mu) / radius) as f32,
            back_up: (-(t + r * mu) / radius) as f32,
            column: column as u32,
            fx: (x - column) as f32,
            sun: self.sun.height(radius),
            rayleigh: each(|c| (weight[c] * rayleigh) as f32 * self.rayleigh[c]),
            mie: each(|c| (weight[c] * mie) as f32 * self.mie[c]),
        }
    }

    /// Every order, summed: the solution of `(I - K) x = first`, with `K`
    /// the step from one order to the next, by GMRES per colour,
    /// preconditioned in thick air with the part of `I - K` within each row
    /// (see [`RowBlocks`]). Deep in thick haze successive orders shrink by
    /// little more than the single-scattering albedo and light crosses the
    /// haze only after hundreds of orders: unpreconditioned, a few dozen
    /// steps of `K` leave the ground's texels far from converged, of either
    /// sign.
    ///
    /// The last order is scattered from the sum clipped to fields that a
    /// mean and a dipole can carry without negative radiance, so that no
    /// texel's mean or irradiance is negative however small it is.
    fn run(&self, max_steps: usize, progress: &Progress) -> Vec<Texel> {
        let cells = self.width * self.height;
        let first: Vec<Texel> = (0..cells)
            .into_par_iter()
            .map(|cell| self.first_order(cell))
            .collect();
        let lights: Vec<Light> = (0..cells)
            .into_par_iter()
            .map(|cell| self.light(cell))
            .collect();
        progress.advance_to(FIRST_ORDER_SHARE);
        let step = |x: &[Texel]| -> Vec<Texel> {
            let fields = fields(x);
            lights
                .par_iter()
                .enumerate()
                .map(|(cell, light)| self.next_order(cell, light, &fields, x))
                .collect()
        };
        let blocks =
            (self.vertical_depth > PRECONDITIONED_DEPTH).then(|| RowBlocks::new(self, &lights));
        // Without blocks the sum takes their share of the time as well.
        let solve_from = if blocks.is_some() {
            BLOCKS_SHARE
        } else {
            FIRST_ORDER_SHARE
        };
        progress.advance_to(solve_from);
        let sum = solve(
            &widen(&first),
            |x| widen(&step(&narrow(x))),
            |x| {
                blocks
                    .as_ref()
                    .map_or_else(|| x.to_vec(), |blocks| blocks.solve(x))
            },
            max_steps,
            &progress.part(solve_from, SOLVE_SHARE),
        );
        let admissible: Vec<Texel> = sum.iter().map(|t| self.admissible(t)).collect();
        let last = step(&admissible);
        progress.finish();
        first
            .iter()
            .zip(&last)
            .map(|(b, k)| each(|i| b[i] + k[i]))
            .collect()
    }

    /// A texel of the sum as the last order sees it: mean and irradiance
    /// not below zero, and the dipole no longer than the Mie phase
    /// function's first moment allows before the radiance it scatters
    /// from the mean and the dipole turns negative.
    fn admissible(&self, texel: &Wide) -> Texel {
        let k1 = f64::from(self.k1.abs());
        let mut out = texel.map(|v| v as f32);
        for c in 0..3 {
            let mean = texel[c].max(0.0);
            let dipole = texel[3 + c].hypot(texel[6 + c]);
            let shrink = if k1 * dipole > mean {
                mean / (k1 * dipole)
            } else {
                1.0
            };
            out[c] = mean as f32;
            out[3 + c] = (texel[3 + c] * shrink) as f32;
            out[6 + c] = (texel[6 + c] * shrink) as f32;
            out[9 + c] = texel[9 + c].max(0.0) as f32;
        }
        out
    }

    /// The coefficients of the step from one order to the next at one
    /// texel on the texels of its own row: per colour and output channel
    /// (mean, up, sun, irradiance), per input column and channel;
    /// `[(colour * 4 + output) * 4 * width + column * 4 + input]`. The
    /// same sums as [`Self::next_order`], kept apart per input.
    fn row_coefficients(&self, cell: usize, light: &Light) -> Vec<f64> {
        let (column_index, row) = self.cell(cell);
        let column = &self.columns[column_index];
        let size = 4 * self.width;
        let mut k = vec![0.0f64; 3 * 4 * size];
        let row_weight = |r: Row| {
            if r.row as usize == row {
                Some(1.0 - f64::from(r.fy))
            } else if r.row as usize + 1 == row {
                Some(f64::from(r.fy))
            } else {
                None
            }
        };
        let (mut nodes, mut ground_rows) = (0, 0);
        let k1 = f64::from(self.k1);
        for ray in &column.rays {
            for &(cos_phi, weight) in &column.azimuths {
                let w = f64::from(weight * ray.weight);
                let (up, sun) = (f64::from(ray.cos), f64::from(ray.sin * cos_phi));
                let dipole = 3.0 / (4.0 * PI);
                let factors = [
                    w / (4.0 * PI),
                    w * up * dipole,
                    w * sun * dipole,
                    if up > 0.0 { w * up } else { 0.0 },
                ];
                let lights = &light.nodes[nodes..nodes + ray.nodes.len()];
                nodes += ray.nodes.len();
                for (node, lit) in ray.nodes.iter().zip(lights) {
                    let Some(wy) = row_weight(lit.row) else {
                        continue;
                    };
                    let fx = f64::from(node.fx);
                    let (back_up, back_sun) = (f64::from(node.back_up), f64::from(lit.back_sun));
                    for (input_column, wx) in [
                        (node.column as usize, 1.0 - fx),
                        (node.column as usize + 1, fx),
                    ] {
                        for c in 0..3 {
                            let (rayleigh, mie) =
                                (f64::from(node.rayleigh[c]), f64::from(node.mie[c]));
                            let a = [rayleigh + mie, -mie * k1 * back_up, -mie * k1 * back_sun];
                            for (o, factor) in factors.iter().enumerate() {
                                let out = (c * 4 + o) * size + input_column * 4;
                                for (input, a) in a.iter().enumerate() {
                                    k[out + input] += factor * wy * wx * a;
                                }
                            }
                        }
                    }
                }
                if let Some(ground) = &ray.ground {
                    let rows = light.ground_rows[ground_rows];
                    ground_rows += 1;
                    let Some(wy) = row_weight(rows) else {
                        continue;
                    };
                    for c in 0..3 {
                        let a = f64::from(self.ground_reflectance[c] * ground.transmittance[c]);
                        for (o, factor) in factors.iter().enumerate() {
                            k[(c * 4 + o) * size + 3] += factor * wy * a;
                        }
                    }
                }
            }
        }
        k
    }

    /// The column and row of a cell.
    fn cell(&self, cell: usize) -> (usize, usize) {
        (cell % self.width, cell / self.width)
    }

    /// The first order at one texel: sunlight scattered once, and the
    /// ground's reflection of the direct light.
    fn first_order(&self, cell: usize) -> Texel {
        let (column_index, row) = self.cell(cell);
        let column = &self.first_columns[column_index];
        let (mu_s, sin_s) = self.light_cos_sin(row);
        let mut moments = Moments::default();
        // How much of each phase function the directions catch: the rest is
        // the forward peak between them, added along the light below.
        let (mut caught_rayleigh, mut caught_mie) = (0.0, 0.0);
        for ray in &column.rays {
            for &(cos_phi, weight) in &column.azimuths {
                let weight = weight * ray.weight;
                let w_sun = ray.sin * cos_phi;
                let cos_light = w_sun * sin_s + ray.cos * mu_s;
                let (mut rayleigh, mut mie) = ([0.0f32; 3], [0.0f32; 3]);
                for node in &ray.nodes {
                    let node_mu = (node.a * cos_phi * sin_s + node.b * mu_s).clamp(-1.0, 1.0);
                    let sun = self.sun.at(&node.sun, node_mu);
                    for c in 0..3 {
                        rayleigh[c] += sun[c] * node.rayleigh[c];
                        mie[c] += sun[c] * node.mie[c];
                    }
                }
                let (phase_r, phase_m) =
                    (rayleigh_phase(cos_light), mie_phase(cos_light, self.mie_g));
                caught_rayleigh += weight * phase_r;
                caught_mie += weight * phase_m;
                let mut radiance: [f32; 3] = each(|c| phase_r * rayleigh[c] + phase_m * mie[c]);
                if let Some(ground) = &ray.ground {
                    let ground_mu = (ground.a * cos_phi * sin_s + ground.b * mu_s).clamp(-1.0, 1.0);
                    if ground_mu > 0.0 {
                        let sun = self
                            .sun
                            .at(&self.sun.height(self.medium.planet_radius), ground_mu);
                        for c in 0..3 {
                            radiance[c] += self.ground_reflectance[c]
                                * ground_mu
                                * sun[c]
                                * ground.transmittance[c];
                        }
                    }
                }
                moments.add(radiance, weight, ray.cos, w_sun);
            }
        }
        // Toward the light itself the transmittance back to the texel times
        // the light's at each node is the light's at the texel, so that ray
        // has a closed form from its optical lengths.
        let radius = column.radius;
        if f64::from(mu_s) >= self.medium.horizon(radius) {
            let lengths = self
                .medium
                .lengths_to_top(&self.length_rule, radius, f64::from(mu_s));
            let sun = self.sun.at(&self.sun.height(radius), mu_s);
            // A quadrature that catches more than the whole phase
            // function has missed nothing.
            let missed_r = (1.0 - caught_rayleigh).max(0.0);
            let missed_m = (1.0 - caught_mie).max(0.0);
            let radiance = each(|c| {
                sun[c]
                    * (missed_r * self.rayleigh[c] * lengths[0] as f32
                        + missed_m * self.mie[c] * lengths[1] as f32)
            });
            moments.add_upper(radiance, 1.0, mu_s, sin_s, mu_s > 0.0);
        }
        moments.texel()
    }

    /// The cosine and sine of the light's zenith angle at a row.
    fn light_cos_sin(&self, row: usize) -> (f32, f32) {
        let mu_s = self.row_cos(row) as f32;
        (mu_s, (1.0 - mu_s * mu_s).max(0.0).sqrt())
    }

    /// Where the light falls at the nodes of a texel's rays of the later
    /// orders.
    fn light(&self, cell: usize) -> Light {
        let (column_index, row) = self.cell(cell);
        let column = &self.columns[column_index];
        let (mu_s, sin_s) = self.light_cos_sin(row);
        let mut light = Light {
            nodes: Vec::new(),
            ground_rows: Vec::new(),
        };
        for ray in &column.rays {
            for &(cos_phi, _) in &column.azimuths {
                let cos_light = ray.sin * cos_phi * sin_s + ray.cos * mu_s;
                for node in &ray.nodes {
                    let node_mu = (node.a * cos_phi * sin_s + node.b * mu_s).clamp(-1.0, 1.0);
                    light.nodes.push(LitNode {
                        row: self.row(node_mu),
                        back_sun: back_sun(-cos_light, node_mu, node.back_up),
                    });
                }
                if let Some(ground) = &ray.ground {
                    let ground_mu = (ground.a * cos_phi * sin_s + ground.b * mu_s).clamp(-1.0, 1.0);
                    light.ground_rows.push(self.row(ground_mu));
                }
            }
        }
        light
    }

    /// The next order at one texel from the previous order's table, whose
    /// mean and dipole are `fields`.
    fn next_order(
        &self,
        cell: usize,
        light: &Light,
        fields: &[Field],
        previous: &[Texel],
    ) -> Texel {
        let (column_index, _) = self.cell(cell);
        let column = &self.columns[column_index];
        let mut moments = Moments::default();
        let (mut nodes, mut ground_rows) = (0, 0);
        let k1 = self.k1;
        for ray in &column.rays {
            for &(cos_phi, weight) in &column.azimuths {
                let mut radiance = Vec3A::ZERO;
                let lights = &light.nodes[nodes..nodes + ray.nodes.len()];
                nodes += ray.nodes.len();
                for (node, lit) in ray.nodes.iter().zip(lights) {
                    let [mean, up, sun] = self.sample(fields, node.column, node.fx, lit.row);
                    let dipole = node.back_up * up + lit.back_sun * sun;
                    let (rayleigh, mie) = (Vec3A::from(node.rayleigh), Vec3A::from(node.mie));
                    radiance += rayleigh * mean + mie * (mean - k1 * dipole);
                }
                let mut radiance = radiance.to_array();
                if let Some(ground) = &ray.ground {
                    let texel = self.sample(previous, 0, 0.0, light.ground_rows[ground_rows]);
                    ground_rows += 1;
                    for c in 0..3 {
                        radiance[c] +=
                            self.ground_reflectance[c] * texel[9 + c] * ground.transmittance[c];
                    }
                }
                moments.add(radiance, weight * ray.weight, ray.cos, ray.sin * cos_phi);
            }
        }
        moments.texel()
    }

    fn row(&self, mu: f32) -> Row {
        let y = row_coord(Lanes([mu])).0[0] * (self.height - 1) as f32;
        let row = y.floor().clamp(0.0, (self.height - 2) as f32);
        Row {
            row: row as u32,
            fy: y - row,
        }
    }

    /// A table of texels of `C` values each, bilinearly between column
    /// `column` and the next, at fraction `fx`, and the rows of `row`.
    #[inline(always)]
    fn sample<T, const C: usize>(&self, table: &[[T; C]], column: u32, fx: f32, row: Row) -> [T; C]
    where
        T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f32, Output = T>,
    {
        let at = row.row as usize * self.width + column as usize;
        let corners = &table[at..at + self.width + 2];
        let [a, b, d, e] = [0, 1, self.width, self.width + 1].map(|i| &corners[i]);
        let fy = row.fy;
        std::array::from_fn(|i| {
            let left = a[i] + (d[i] - a[i]) * fy;
            let right = b[i] + (e[i] - b[i]) * fy;
            left + (right - left) * fx
        })
    }
}

/// Cosine and weight (radians) of each of `count` azimuth nodes, the
/// weights doubled for the mirror half.
fn azimuths(count: usize) -> Vec<(f32, f32)> {
    (0..count)
        .map(|i| {
            let phi = (i as f64 + 0.5) * PI / count as f64;
            (phi.cos() as f32, (2.0 * PI / count as f64) as f32)
        })
        .collect()
}

/// The component along the horizontal toward the light at a node of a
/// direction whose component along the light is `along_light` and along the
/// node's vertical `up`, with `mu` the light's cosine there.
fn back_sun(along_light: f32, mu: f32, up: f32) -> f32 {
    let horizontal = (1.0 - mu * mu).max(0.0).sqrt();
    if horizontal < 1e-4 {
        0.0
    } else {
        (along_light - mu * up) / horizontal
    }
}

/// The sums over directions that make a texel.
#[derive(Default)]
struct Moments {
    /// integral of L, of L w_up, of L w_sun, and of L w_up over the upper
    /// hemisphere; RGB
    sums: [[f32; 3]; 4],
}

impl Moments {
    /// Radiance from a direction with weight (steradians) `weight` and
    /// components `up` and `sun` along the vertical and the light's
    /// horizontal.
    fn add(&mut self, radiance: [f32; 3], weight: f32, up: f32, sun: f32) {
        self.add_upper(radiance, weight, up, sun, up > 0.0);
    }

    fn add_upper(&mut self, radiance: [f32; 3], weight: f32, up: f32, sun: f32, upper: bool) {
        let factors = [1.0, up, sun, if upper { up } else { 0.0 }];
        for (sum, factor) in self.sums.iter_mut().zip(factors) {
            for c in 0..3 {
                sum[c] += radiance[c] * weight * factor;
            }
        }
    }

    fn texel(&self) -> Texel {
        let scale = [1.0 / (4.0 * PI), 3.0 / (4.0 * PI), 3.0 / (4.0 * PI), 1.0];
        each(|i| self.sums[i / 3][i % 3] * scale[i / 3] as f32)
    }
}

/// A texel's mean, up and sun components, each RGB in a vector register:
/// what a step to the next order reads at every node.
type Field = [Vec3A; 3];

fn fields(x: &[Texel]) -> Vec<Field> {
    x.iter()
        .map(|t| std::array::from_fn(|i| Vec3A::from_slice(&t[3 * i..3 * i + 3])))
        .collect()
}

/// A texel in f64, for the solver's vectors.
type Wide = [f64; CHANNELS];

fn widen(x: &[Texel]) -> Vec<Wide> {
    x.iter().map(|t| t.map(f64::from)).collect()
}

fn narrow(x: &[Wide]) -> Vec<Texel> {
    x.iter().map(|t| t.map(|v| v as f32)).collect()
}

/// The part of `I - K` that stays within one row of the table (one light
/// angle), per colour, factored. Deep in thick haze light travels a few
/// mean free paths between scatterings, far too little for the light's
/// angle to change by a row, so the slow diffusion of light down through
/// the haze lives almost wholly within the rows: with these blocks
/// inverted, what is left for GMRES is the coupling across rows and the
/// fast modes.
///
/// Only the ground's irradiance feeds the next order, so the irradiance
/// above the ground is no unknown of the block: it follows from the
/// solved mean, dipole and ground irradiance, which are factored alone.
struct RowBlocks {
    width: usize,
    /// per row and colour (`row * 3 + colour`)
    blocks: Vec<Block>,
}

/// One row's block for one colour.
struct Block {
    /// LU factors, row-major, and pivots of the unknowns that feed the next
    /// order (see [`fed`])
    factors: Vec<f64>,
    pivots: Vec<usize>,
    /// the rows of `K` for the irradiance above the ground, on those
    /// unknowns: `[(column - 1) * unknowns + unknown]`
    irradiance: Vec<f64>,
}

/// The unknowns of one row's block that feed the next order: mean, up and
/// sun per column, then the ground's irradiance; what each is in a
/// texel's (column, channel).
fn fed(width: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..width)
        .flat_map(|column| (0..3).map(move |channel| (column, channel)))
        .chain([(0, 3)])
}

impl RowBlocks {
    fn new(build: &Build, lights: &[Light]) -> Self {
        let (width, height) = (build.width, build.height);
        let (size, n) = (4 * width, 3 * width + 1);
        let coefficients: Vec<Vec<f64>> = lights
            .par_iter()
            .enumerate()
            .map(|(cell, light)| build.row_coefficients(cell, light))
            .collect();
        let blocks = (0..height * 3)
            .into_par_iter()
            .map(|block| {
                let (row, c) = (block / 3, block % 3);
                // Row `out` of `K` on the fed unknowns, for the texel's
                // (column, output channel).
                let k_row = |(column, o): (usize, usize)| {
                    let k = &coefficients[row * width + column];
                    let from = (c * 4 + o) * size;
                    fed(width).map(move |(input_column, input)| k[from + input_column * 4 + input])
                };
                let mut a = vec![0.0; n * n];
                for (i, (out, a)) in fed(width).zip(a.chunks_exact_mut(n)).enumerate() {
                    for (a, k) in a.iter_mut().zip(k_row(out)) {
                        *a = -k;
                    }
                    a[i] += 1.0;
                }
                let irradiance = (1..width).flat_map(|column| k_row((column, 3))).collect();
                let pivots = lu_factor(&mut a, n);
                Block {
                    factors: a,
                    pivots,
                    irradiance,
                }
            })
            .collect();
        Self { width, blocks }
    }

    /// `x` with every row's block solved, per colour.
    fn solve(&self, x: &[Wide]) -> Vec<Wide> {
        let width = self.width;
        let solved: Vec<(Vec<f64>, Vec<f64>)> = self
            .blocks
            .par_iter()
            .enumerate()
            .map(|(index, block)| {
                let (row, c) = (index / 3, index % 3);
                let mut v: Vec<f64> = fed(width)
                    .map(|(column, channel)| x[row * width + column][channel * 3 + c])
                    .collect();
                lu_solve(&block.factors, &block.pivots, &mut v);
                let above = block
                    .irradiance
                    .chunks_exact(v.len())
                    .map(|k| inner(k, &v))
                    .collect();
                (v, above)
            })
            .collect();
        let mut out = x.to_vec();
        for (block, (v, above)) in solved.iter().enumerate() {
            let (row, c) = (block / 3, block % 3);
            for ((column, channel), v) in fed(width).zip(v) {
                out[row * width + column][channel * 3 + c] = *v;
            }
            // The irradiance above the ground is `x`'s plus `K` of the rest.
            for (column, v) in (1..width).zip(above) {
                out[row * width + column][9 + c] += v;
            }
        }
        out
    }
}

/// LU factors of the `n` by `n` row-major matrix `a` in place, with
/// partial pivoting; the row swapped with each row in turn.
fn lu_factor(a: &mut [f64], n: usize) -> Vec<usize> {
    let mut pivots = Vec::with_capacity(n);
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        pivots.push(p);
        let (upper, lower) = a.split_at_mut((k + 1) * n);
        let pivot_row = &upper[k * n + k..];
        let pivot = pivot_row[0];
        if pivot == 0.0 {
            continue;
        }
        for row in lower.chunks_exact_mut(n) {
            let f = row[k] / pivot;
            row[k] = f;
            if f != 0.0 {
                for (a, p) in row[k + 1..].iter_mut().zip(&pivot_row[1..]) {
                    *a -= f * p;
                }
            }
        }
    }
    pivots
}

/// Solves `A x = b` in place from [`lu_factor`]'s output.
fn lu_solve(a: &[f64], pivots: &[usize], x: &mut [f64]) {
    let n = pivots.len();
    for (k, &p) in pivots.iter().enumerate() {
        x.swap(k, p);
    }
    for i in 0..n {
        x[i] -= inner(&a[i * n..i * n + i], &x[..i]);
    }
    for i in (0..n).rev() {
        let sum = inner(&a[i * n + i + 1..(i + 1) * n], &x[i + 1..]);
        let pivot = a[i * n + i];
        x[i] = if pivot != 0.0 {
            (x[i] - sum) / pivot
        } else {
            0.0
        };
    }
}

/// The inner product of two vectors.
fn inner(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// Per colour, the inner product of two tables over the channels of that
/// colour.
fn dot(a: &[Wide], b: &[Wide]) -> [f64; 3] {
    let mut sums = [0.0f64; 3];
    for (a, b) in a.iter().zip(b) {
        for (i, (a, b)) in a.iter().zip(b).enumerate() {
            sums[i % 3] += a * b;
        }
    }
    sums
}

/// `y += a x`, with `a` per colour.
fn add_scaled(y: &mut [Wide], a: [f64; 3], x: &[Wide]) {
    for (y, x) in y.iter_mut().zip(x) {
        for (i, (y, x)) in y.iter_mut().zip(x).enumerate() {
            *y += a[i % 3] * x;
        }
    }
}

/// Solves `(I - K) x = b` per colour by GMRES restarted every
/// [`KRYLOV_DIMENSION`] steps, right-preconditioned by `precondition`
/// (an approximate inverse of `I - K`), with `step` applying `K`; at most
/// `max_steps` applications of `K` in all. The basis is orthogonalised
/// twice, as one pass loses orthogonality when `I - K` is nearly singular.
///
/// Progress is the larger of the steps taken of `max_steps` and the
/// residual's fall, on a log scale, from the first to the tolerance, which
/// GMRES makes at a roughly steady rate. A cancelled solve stops where it
/// is.
fn solve(
    b: &[Wide],
    step: impl Fn(&[Wide]) -> Vec<Wide>,
    precondition: impl Fn(&[Wide]) -> Vec<Wide>,
    max_steps: usize,
    progress: &Progress,
) -> Vec<Wide> {
    let norm = |v: &[Wide]| dot(v, v).map(f64::sqrt);
    let target = norm(b).map(|n| n * SOLVE_TOLERANCE);
    let converged = |residual: [f64; 3]| (0..3).all(|c| residual[c] <= target[c]);
    let mut first_residual = None;
    let report = |steps: usize, residual: [f64; 3], first: [f64; 3]| {
        let fallen = (0..3)
            .map(|c| {
                let whole = (first[c] / target[c]).ln();
                if whole > 0.0 {
                    (first[c] / residual[c]).ln() / whole
                } else {
                    1.0
                }
            })
            .fold(1.0, f64::min);
        progress.advance_to(fallen.max(steps as f64 / max_steps.max(1) as f64));
    };
    let mut x = precondition(b);
    let mut steps = 0;
    while steps < max_steps && !progress.is_cancelled() {
        // r = b - (x - K x)
        let mut r = step(&x);
        steps += 1;
        for ((r, b), x) in r.iter_mut().zip(b).zip(&x) {
            for ((r, b), x) in r.iter_mut().zip(b).zip(x) {
                *r += b - x;
            }
        }
        let beta = norm(&r);
        let first = *first_residual.get_or_insert(beta);
        report(steps, beta, first);
        if converged(beta) {
            break;
        }
        let inverse = |n: f64| if n > 0.0 { 1.0 / n } else { 0.0 };
        let mut basis = vec![vec![[0.0; CHANNELS]; b.len()]];
        add_scaled(&mut basis[0], beta.map(inverse), &r);
        // Per colour: the Hessenberg columns, the Givens rotations that
        // make them triangular, and the rotated right-hand side.
        let mut h: Vec<[Vec<f64>; 3]> = Vec::new();
        let mut rotations: Vec<[(f64, f64); 3]> = Vec::new();
        let mut g: Vec<[f64; 3]> = vec![beta];
        while basis.len() <= KRYLOV_DIMENSION && steps < max_steps && !progress.is_cancelled() {
            let j = basis.len() - 1;
            let mut w = precondition(&basis[j]);
            let kw = step(&w);
            steps += 1;
            add_scaled(&mut w, [-1.0; 3], &kw);
            let mut column: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; basis.len()]);
            for _ in 0..2 {
                for (i, v) in basis.iter().enumerate() {
                    let projection = dot(&w, v);
                    add_scaled(&mut w, projection.map(|p| -p), v);
                    for c in 0..3 {
                        column[c][i] += projection[c];
                    }
                }
            }
            let w_norm = norm(&w);
            let mut rotation = [(1.0, 0.0); 3];
            let mut next_g = [0.0; 3];
            for c in 0..3 {
                column[c].push(w_norm[c]);
                for (i, previous) in rotations.iter().enumerate() {
                    let (cos, sin) = previous[c];
                    let (a, b) = (column[c][i], column[c][i + 1]);
                    column[c][i] = cos * a + sin * b;
                    column[c][i + 1] = -sin * a + cos * b;
                }
                let (a, b) = (column[c][j], column[c][j + 1]);
                let radius = a.hypot(b);
                let (cos, sin) = if radius > 0.0 {
                    (a / radius, b / radius)
                } else {
                    (1.0, 0.0)
                };
                rotation[c] = (cos, sin);
                column[c][j] = radius;
                column[c][j + 1] = 0.0;
                next_g[c] = -sin * g[j][c];
                g[j][c] *= cos;
            }
            rotations.push(rotation);
            h.push(column);
            g.push(next_g);
            let mut v = vec![[0.0; CHANNELS]; b.len()];
            add_scaled(&mut v, w_norm.map(inverse), &w);
            basis.push(v);
            report(steps, next_g.map(f64::abs), first);
            if converged(next_g.map(f64::abs)) {
                break;
            }
        }
        // Back-substitution of the triangular system, then x += M^-1 V y.
        let n = h.len();
        let mut y = vec![[0.0f64; 3]; n];
        for c in 0..3 {
            for i in (0..n).rev() {
                let mut sum = g[i][c];
                for k in i + 1..n {
                    sum -= h[k][c][i] * y[k][c];
                }
                y[i][c] = if h[i][c][i] != 0.0 {
                    sum / h[i][c][i]
                } else {
                    0.0
                };
            }
        }
        let mut update = vec![[0.0; CHANNELS]; b.len()];
        for (y, v) in y.iter().zip(&basis) {
            add_scaled(&mut update, *y, v);
        }
        add_scaled(&mut x, [1.0; 3], &precondition(&update));
        if converged(g[n].map(f64::abs)) {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_moment_matches_the_phase_function() {
        for g in [0.0f32, 0.3, 0.65, 0.8, 0.99] {
            let steps = 400_000;
            let moment: f64 = (0..steps)
                .map(|i| {
                    let mu = -1.0 + 2.0 * (i as f64 + 0.5) / steps as f64;
                    mu * f64::from(mie_phase(mu as f32, g)) * 2.0 / steps as f64
                })
                .sum::<f64>()
                * 2.0
                * PI;
            let k1 = f64::from(mie_first_moment(g));
            assert!((moment - k1).abs() < 2e-3, "g = {g}: {moment} against {k1}");
        }
    }

    #[test]
    fn rows_map_back_to_their_cosines() {
        for i in 0..=20 {
            let mu = -1.0 + i as f32 / 10.0;
            let v = row_coord(Lanes([mu])).0[0];
            assert!((row_mu(f64::from(v)) as f32 - mu).abs() < 1e-6, "{mu}");
        }
    }
}
