//! The per-body optical-depth lookup table of O'Neil (2004), made robust for
//! thin atmospheres.
//!
//! Columns run over the height of a point, rows over the angle of a ray from
//! vertical (0 to 180 degrees). Each texel holds four f32 channels:
//!
//! | channel | meaning |
//! | --- | --- |
//! | 0 | Rayleigh density at that height (dimensionless, 1 at the ground), 0 where the ray hits the planet |
//! | 1 | Rayleigh optical length to the top of the atmosphere, metres (`integral rho_R ds`) |
//! | 2 | Mie density, with the same zero rule |
//! | 3 | Mie optical length, metres |
//!
//! Optical lengths are densities integrated over distance, so that one table
//! serves every wavelength: the optical depth is `rayleigh_scattering *
//! channel 1 + mie_extinction * channel 3 + ozone_absorption * ozone`, where
//! an atmosphere with an ozone layer gets a fifth channel beside the four,
//! the ozone's optical length, in a plane of its own ([`OpticalDepthTable::ozone`])
//! so that the four stay one aligned load.
//!
//! For a ray that hits the planet, channels 1 and 3 "pretend the ray didn't
//! hit" (O'Neil): the ray runs on through the planet, where the density is
//! the ground's, and out to the top on the far side. The value is finite and
//! joins the grazing ray's continuously, and differences of two lookups along
//! one line stay exact, which is all the camera term needs.

use std::f64::consts::PI;

use rayon::prelude::*;

use super::instructions::{Batches, InstructionSet, Instructions, Portable};
use super::lanes::{Lanes, each};
use super::parameters::{Atmosphere, AtmosphereError};
use super::quadrature::gauss_legendre;
use crate::progress::Progress;

/// How texel rows map to ray angles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum TableLayout {
    /// O'Neil's layout: heights and angles evenly spaced. It breaks near the
    /// horizon of thin atmospheres, where the optical length jumps by orders
    /// of magnitude between neighbouring rows.
    Uniform,
    /// Heights spaced as `sqrt(h / thickness)`, and at every height the
    /// angle rows split at that height's horizon: the upper half of the rows
    /// covers the rays that miss the planet, the lower half those that hit
    /// it, each crowded quadratically toward the horizon where the optical
    /// length changes fastest.
    #[default]
    Horizon,
}

/// A body's optical-depth lookup table. See the module documentation for the
/// channels.
#[derive(Clone, Debug, PartialEq, bevy_ecs::component::Component)]
pub struct OpticalDepthTable {
    width: usize,
    height: usize,
    layout: TableLayout,
    /// Row-major RGBA: `texels[(row * width + column) * 4 + channel]`.
    texels: Vec<f32>,
    /// Row-major ozone optical lengths to the top, metres, one per texel;
    /// empty without an ozone layer.
    ozone: Vec<f32>,
    /// metres
    planet_radius: f32,
    /// metres
    thickness: f32,
}

/// Gauss-Legendre order used per monotonic stretch of ray when building.
/// After the exponential substitution in [`Shell::build_texels`] the
/// integrand is nearly flat; 12 nodes keep every texel within 1e-4 of a
/// 10,000-step integral (8 do not).
const BUILD_NODES: usize = 12;

impl OpticalDepthTable {
    /// Default size: 256 heights by 256 angles.
    pub const DEFAULT_WIDTH: usize = 256;
    pub const DEFAULT_HEIGHT: usize = 256;
    /// Largest accepted side, texels.
    pub const MAX_SIDE: usize = 4096;

    /// Builds the default 256x256 horizon-aware table.
    pub fn new(atmosphere: &Atmosphere) -> Result<Self, AtmosphereError> {
        Self::with_size(
            atmosphere,
            Self::DEFAULT_WIDTH,
            Self::DEFAULT_HEIGHT,
            TableLayout::default(),
        )
    }

    /// Builds a table of `width` heights by `height` angles, both at least 2
    /// (and even for the horizon layout, so that no row lies on the horizon).
    pub fn with_size(
        atmosphere: &Atmosphere,
        width: usize,
        height: usize,
        layout: TableLayout,
    ) -> Result<Self, AtmosphereError> {
        Self::with_size_and_progress(atmosphere, width, height, layout, &Progress::new())
    }

    /// [`Self::with_size`], saying on `progress` how many rows are done.
    pub fn with_size_and_progress(
        atmosphere: &Atmosphere,
        width: usize,
        height: usize,
        layout: TableLayout,
        progress: &Progress,
    ) -> Result<Self, AtmosphereError> {
        atmosphere.validate()?;
        let size_error = |field, value: usize, allowed: &str| AtmosphereError {
            field,
            allowed: allowed.to_owned(),
            value: value.to_string(),
        };
        if !(2..=Self::MAX_SIDE).contains(&width) {
            return Err(size_error(
                "table width",
                width,
                "between 2 and 4096 texels",
            ));
        }
        let even_rows = layout == TableLayout::Horizon;
        if !(2..=Self::MAX_SIDE).contains(&height) || (even_rows && height % 2 == 1) {
            return Err(size_error(
                "table height",
                height,
                "between 2 and 4096 texels, and even for the horizon layout",
            ));
        }
        let mut table = Self {
            width,
            height,
            layout,
            texels: vec![0.0; width * height * 4],
            ozone: Vec::new(),
            planet_radius: atmosphere.planet_radius,
            thickness: atmosphere.thickness(),
        };
        let shell = Shell::new(atmosphere);
        let (columns, rows) = (table.width, table.height);
        let geometry = table.clone_geometry();
        let instructions = InstructionSet::current();
        // The ozone's rows cost little beside the optical depths'.
        let rows_done = progress.steps(rows);
        table
            .texels
            .par_chunks_mut(columns * 4)
            .enumerate()
            .for_each(|(row, texels)| {
                let v = row as f64 / (rows - 1) as f64;
                shell.build_row(instructions, &geometry, v, texels);
                rows_done.tick();
            });
        if atmosphere.has_ozone() {
            let layer = OzoneLayer::new(atmosphere);
            table.ozone = vec![0.0; columns * rows];
            table
                .ozone
                .par_chunks_mut(columns)
                .enumerate()
                .for_each(|(row, lengths)| {
                    let v = row as f64 / (rows - 1) as f64;
                    for (column, length) in lengths.iter_mut().enumerate() {
                        let u = column as f64 / (columns - 1) as f64;
                        let (radius, cos_angle) = geometry.texel_ray(u, v);
                        *length = layer.length_to_top(radius, cos_angle) as f32;
                    }
                });
        }
        Ok(table)
    }

    /// Number of columns (heights).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows (angles).
    pub fn height(&self) -> usize {
        self.height
    }

    pub fn layout(&self) -> TableLayout {
        self.layout
    }

    /// The whole table, tightly packed RGBA f32, row-major, `width * height * 4`
    /// values: ready for a `Rgba32Float` texture or for display.
    pub fn texels(&self) -> &[f32] {
        &self.texels
    }

    /// The ozone's optical length to the top at every texel, metres,
    /// row-major like [`Self::texels`]; empty without an ozone layer.
    pub fn ozone(&self) -> &[f32] {
        &self.ozone
    }

    /// The four channels stored at one texel.
    pub fn texel(&self, column: usize, row: usize) -> [f32; 4] {
        let i = (row * self.width + column) * 4;
        [
            self.texels[i],
            self.texels[i + 1],
            self.texels[i + 2],
            self.texels[i + 3],
        ]
    }

    /// The ray a texel centre stands for: radius from the body's centre in
    /// metres, and cosine of the angle from vertical.
    pub fn texel_ray(&self, column: usize, row: usize) -> (f64, f64) {
        self.clone_geometry().texel_ray(
            column as f64 / (self.width - 1) as f64,
            row as f64 / (self.height - 1) as f64,
        )
    }

    /// Bilinearly interpolated channels for a point at `radius` metres from
    /// the centre and a ray whose direction has cosine `cos_angle` with the
    /// local vertical. Radii outside the shell are clamped to it.
    pub fn lookup(&self, radius: f32, cos_angle: f32) -> [f32; 4] {
        let height = self.height_lanes(Lanes([radius]));
        let [a, b, c, d] =
            self.lookup_lanes::<1, 4, Portable>(&height, Lanes([cos_angle]), [0, 1, 2, 3]);
        [a.0[0], b.0[0], c.0[0], d.0[0]]
    }

    /// The ozone's optical length (metres) of the same ray as [`Self::lookup`],
    /// bilinearly interpolated; 0 without an ozone layer.
    pub fn lookup_ozone(&self, radius: f32, cos_angle: f32) -> f32 {
        let height = self.height_lanes(Lanes([radius]));
        self.lookup_lengths::<1, Portable>(&height, Lanes([cos_angle]))[2].0[0]
    }

    /// Where N points at `radius` metres from the centre fall on the
    /// table's columns, for any number of lookups from those points.
    #[inline(always)]
    pub(crate) fn height_lanes<const N: usize>(&self, radius: Lanes<N>) -> Height<N> {
        let height = (radius - self.planet_radius).clamp(0.0, self.thickness);
        // The one division that every lookup from these points shares: it
        // turns dot products into cosines, and gives the horizon's. Above
        // the top the table is clamped to the top, and so is this.
        let top = self.planet_radius + self.thickness;
        let inverse_radius = Lanes::splat(1.0) / radius.clamp(f32::MIN_POSITIVE, top);
        let fraction = height * (1.0 / self.thickness);
        let (u, mu_horizon, inverse_spans) = match self.layout {
            TableLayout::Uniform => (fraction, Lanes::splat(0.0), [Lanes::splat(1.0); 2]),
            TableLayout::Horizon => {
                let radius = height + self.planet_radius;
                // cos of the horizon's angle, computed without 1 - (R/r)^2's cancellation.
                let mu_horizon =
                    -(height * (height + 2.0 * self.planet_radius)).sqrt() * inverse_radius;
                // 1 / (1 -+ mu) = (1 +- mu) / (1 - mu^2), and 1 - mu^2 = (R/r)^2
                // at the horizon: the spans' inverses without dividing.
                let stretch = radius * radius * (1.0 / (self.planet_radius * self.planet_radius));
                (
                    fraction.sqrt(),
                    mu_horizon,
                    [(mu_horizon + 1.0) * stretch, (-mu_horizon + 1.0) * stretch],
                )
            }
        };
        let x = u * (self.width - 1) as f32;
        // Clamped on both sides, which also maps NaN to 0 (`Lanes::max`).
        let column = x.floor().clamp(0.0, (self.width - 2) as f32);
        let [inverse_span_above, inverse_span_below] = inverse_spans;
        Height {
            inverse_radius,
            column,
            fx: x - column,
            mu_horizon,
            inverse_span_above,
            inverse_span_below,
        }
    }

    /// The chosen channels, bilinearly interpolated, for rays from N points
    /// whose directions have cosines `cos_angle` with the local vertical.
    #[inline(always)]
    pub(crate) fn lookup_lanes<const N: usize, const C: usize, S: Instructions>(
        &self,
        height: &Height<N>,
        cos_angle: Lanes<N>,
        channels: [usize; C],
    ) -> [Lanes<N>; C] {
        self.lookup_with_ozone::<N, C, S>(height, cos_angle, channels)
            .0
    }

    /// The Rayleigh, Mie and ozone optical lengths (metres) of the rays.
    #[inline(always)]
    pub(crate) fn lookup_lengths<const N: usize, S: Instructions>(
        &self,
        height: &Height<N>,
        cos_angle: Lanes<N>,
    ) -> Lengths<N> {
        let ([rayleigh, mie], ozone) = self.lookup_with_ozone::<N, 2, S>(height, cos_angle, [1, 3]);
        [rayleigh, mie, ozone]
    }

    /// [`Self::lookup_lanes`] and the ozone's optical length, zero without
    /// an ozone layer.
    #[inline(always)]
    pub(crate) fn lookup_with_ozone<const N: usize, const C: usize, S: Instructions>(
        &self,
        height: &Height<N>,
        cos_angle: Lanes<N>,
        channels: [usize; C],
    ) -> ([Lanes<N>; C], Lanes<N>) {
        let y = self.angle_coord(height, cos_angle) * (self.height - 1) as f32;
        let column = height.column;
        let row = y.floor().clamp(0.0, (self.height - 2) as f32);
        let fy = y - row;
        let base: [i32; N] = each(|i| {
            // SAFETY: column and row are whole numbers in [0, 4094] (above),
            // so they convert exactly; the unchecked conversion avoids the
            // saturating cast's per-lane branches.
            let (column, row): (i32, i32) =
                unsafe { (column.0[i].to_int_unchecked(), row.0[i].to_int_unchecked()) };
            (row * self.width as i32 + column) * 4
        });
        assert!(channels.iter().all(|&c| c < 4), "a texel has four channels");
        // SAFETY: column <= width - 2 and row <= height - 2 (above).
        let filtered = unsafe { self.filter::<N, C, S>(&base, height.fx, fy, channels) };
        let ozone = if self.ozone.is_empty() {
            Lanes::splat(0.0)
        } else {
            // SAFETY: as for the four channels; the plane has a quarter of their indices.
            unsafe { self.filter_ozone::<N, S>(&base, height.fx, fy) }
        };
        (filtered, ozone)
    }

    /// The ozone plane bilinearly filtered like [`Self::filter`] filters
    /// the four channels; `base` indexes the four-channel texels.
    ///
    /// # Safety
    /// As for [`Self::filter`].
    #[inline(always)]
    unsafe fn filter_ozone<const N: usize, S: Instructions>(
        &self,
        base: &[i32; N],
        fx: Lanes<N>,
        fy: Lanes<N>,
    ) -> Lanes<N> {
        let at = |index: usize| {
            // SAFETY: the caller's promise keeps every corner inside the plane.
            unsafe { *self.ozone.get_unchecked(index) }
        };
        Lanes(each(|lane| {
            let i = base[lane] as usize / 4;
            let [a, b, d, e] = [i, i + 1, i + self.width, i + self.width + 1].map(at);
            let left = S::mul_add(d - a, fy.0[lane], a);
            let right = S::mul_add(e - b, fy.0[lane], b);
            S::mul_add(right - left, fx.0[lane], left)
        }))
    }

    /// The chosen channels, bilinearly filtered between the texel at each
    /// lane's `base` index, the one right of it and the two below them, at
    /// fractions `fx` across and `fy` down.
    ///
    /// A texel's four channels are adjacent, so they are read a texel at a
    /// time and filtered together, then turned into lanes; gathering channel
    /// by channel would cost a scalar load per corner, channel and lane.
    /// Only the chosen channels are written out of the registers. With
    /// AVX2, eight lanes at a time (see [`filter8_avx2`]).
    ///
    /// # Safety
    /// Every `base[i]` is the first channel of a texel that is neither in
    /// the last row nor in the last column.
    #[inline(always)]
    unsafe fn filter<const N: usize, const C: usize, S: Instructions>(
        &self,
        base: &[i32; N],
        fx: Lanes<N>,
        fy: Lanes<N>,
        channels: [usize; C],
    ) -> [Lanes<N>; C] {
        let stride = self.width * 4;
        let mut out = [Lanes::splat(0.0); C];
        #[cfg(target_arch = "x86_64")]
        if S::AVX2 && N.is_multiple_of(8) {
            let groups = base
                .as_chunks::<8>()
                .0
                .iter()
                .zip(fx.0.as_chunks::<8>().0)
                .zip(fy.0.as_chunks::<8>().0);
            for (group, ((base, fx), fy)) in groups.enumerate() {
                // SAFETY: code for a set with AVX2 and FMA runs only where
                // the CPU has them (see `Instructions`), and the caller's
                // promise keeps every texel read inside the table.
                let eight = unsafe {
                    if S::FUSED {
                        filter8_avx2::<true>(&self.texels, stride, base, fx, fy)
                    } else {
                        filter8_avx2::<false>(&self.texels, stride, base, fx, fy)
                    }
                };
                for (out, &c) in out.iter_mut().zip(&channels) {
                    out.0[group * 8..group * 8 + 8].copy_from_slice(&eight[c]);
                }
            }
            return out;
        }
        let texel = |index: usize| {
            // SAFETY: the caller's promise keeps the four channels inside the table.
            unsafe { self.texels.as_ptr().add(index).cast::<[f32; 4]>().read() }
        };
        for (lane, &at) in base.iter().enumerate() {
            let at = at as usize;
            let [a, b, d, e] = [at, at + 4, at + stride, at + stride + 4].map(texel);
            for (out, &c) in out.iter_mut().zip(&channels) {
                let left = S::mul_add(d[c] - a[c], fy.0[lane], a[c]);
                let right = S::mul_add(e[c] - b[c], fy.0[lane], b[c]);
                out.0[lane] = S::mul_add(right - left, fx.0[lane], left);
            }
        }
        out
    }

    /// The texture coordinate in [0, 1] (0 and 1 at the first and last
    /// row's centres) of a ray's angle from a point.
    #[inline(always)]
    fn angle_coord<const N: usize>(&self, height: &Height<N>, cos_angle: Lanes<N>) -> Lanes<N> {
        let mu = cos_angle.clamp(-1.0, 1.0);
        match self.layout {
            TableLayout::Uniform => mu.map(|mu| mu.acos() * std::f32::consts::FRAC_1_PI),
            TableLayout::Horizon => {
                let mu_horizon = height.mu_horizon;
                let above = mu_horizon.le(mu);
                let inverse_span =
                    Lanes::select(above, height.inverse_span_above, height.inverse_span_below);
                let t = ((mu - mu_horizon).abs() * inverse_span)
                    .sqrt()
                    .min(Lanes::splat(1.0))
                    * 0.5;
                Lanes::select(above, -t + 0.5, t + 0.5)
            }
        }
    }

    fn clone_geometry(&self) -> Geometry {
        Geometry {
            layout: self.layout,
            planet_radius: self.planet_radius as f64,
            thickness: self.thickness as f64,
        }
    }
}

/// Rayleigh, Mie and ozone optical lengths of N rays, metres.
pub(crate) type Lengths<const N: usize> = [Lanes<N>; 3];

/// N points as the table sees them: what every lookup from a point needs
/// of its radius, worked out once (see [`OpticalDepthTable::height_lanes`]).
#[derive(Clone, Copy)]
pub(crate) struct Height<const N: usize> {
    /// 1 / the radius, 1/m: cosines from dot products divide by the radius
    pub inverse_radius: Lanes<N>,
    /// the column left of the point, a whole number of texels
    column: Lanes<N>,
    /// the point's fraction of the way to the next column
    fx: Lanes<N>,
    /// cos of the angle from vertical to the horizon (horizon layout)
    mu_horizon: Lanes<N>,
    /// 1 / the cosine range of the rays that miss the planet, and of those that hit it
    inverse_span_above: Lanes<N>,
    inverse_span_below: Lanes<N>,
}

/// [`OpticalDepthTable::filter`] for eight lanes in AVX2 registers, with
/// the same arithmetic in the same order as its portable loop, each
/// multiply-add fused if `FUSED`: per lane, one
/// 32-byte load holds a texel and its right neighbour, and rows then
/// columns are interpolated four channels at a time; a transpose then makes
/// the lanes channels.
///
/// # Safety
/// The CPU has AVX2 and FMA, and every `base[i] + 8` and `base[i] + stride + 8`
/// is at most `texels.len()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn filter8_avx2<const FUSED: bool>(
    texels: &[f32],
    stride: usize,
    base: &[i32; 8],
    fx: &[f32; 8],
    fy: &[f32; 8],
) -> [[f32; 8]; 4] {
    use std::arch::x86_64::*;
    let mut texel = [_mm_setzero_ps(); 8];
    for (lane, texel) in texel.iter_mut().enumerate() {
        // SAFETY: the caller keeps both eight-value rows inside the table.
        let (top, bottom) = unsafe {
            let at = texels.as_ptr().add(base[lane] as usize);
            (_mm256_loadu_ps(at), _mm256_loadu_ps(at.add(stride)))
        };
        // [left | right]: a + (d - a) fy and b + (e - b) fy.
        let (rise, fy) = (_mm256_sub_ps(bottom, top), _mm256_set1_ps(fy[lane]));
        let sides = if FUSED {
            _mm256_fmadd_ps(rise, fy, top)
        } else {
            _mm256_add_ps(_mm256_mul_ps(rise, fy), top)
        };
        let left = _mm256_castps256_ps128(sides);
        let right = _mm256_extractf128_ps::<1>(sides);
        let (across, fx) = (_mm_sub_ps(right, left), _mm_set1_ps(fx[lane]));
        *texel = if FUSED {
            _mm_fmadd_ps(across, fx, left)
        } else {
            _mm_add_ps(_mm_mul_ps(across, fx), left)
        };
    }
    // Lanes i and i + 4 share a register, then a 4x4 transpose in each half.
    let pair = |i: usize| _mm256_set_m128(texel[i + 4], texel[i]);
    let (r0, r1, r2, r3) = (pair(0), pair(1), pair(2), pair(3));
    let low01 = _mm256_castps_pd(_mm256_unpacklo_ps(r0, r1));
    let high01 = _mm256_castps_pd(_mm256_unpackhi_ps(r0, r1));
    let low23 = _mm256_castps_pd(_mm256_unpacklo_ps(r2, r3));
    let high23 = _mm256_castps_pd(_mm256_unpackhi_ps(r2, r3));
    let channels = [
        _mm256_unpacklo_pd(low01, low23),
        _mm256_unpackhi_pd(low01, low23),
        _mm256_unpacklo_pd(high01, high23),
        _mm256_unpackhi_pd(high01, high23),
    ];
    let mut out = [[0.0f32; 8]; 4];
    for (out, channel) in out.iter_mut().zip(channels) {
        // SAFETY: `out` holds exactly eight f32.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), _mm256_castpd_ps(channel)) };
    }
    out
}

/// The inverse of `unit_coords`, in f64, for building.
#[derive(Clone, Copy)]
struct Geometry {
    layout: TableLayout,
    /// metres
    planet_radius: f64,
    /// metres
    thickness: f64,
}

impl Geometry {
    /// (radius in metres, cos of the angle from vertical) at texture
    /// coordinates (u, v) in [0, 1].
    fn texel_ray(&self, u: f64, v: f64) -> (f64, f64) {
        match self.layout {
            TableLayout::Uniform => (self.planet_radius + u * self.thickness, (v * PI).cos()),
            TableLayout::Horizon => {
                let height = u * u * self.thickness;
                let radius = self.planet_radius + height;
                let mu_horizon = -(height * (height + 2.0 * self.planet_radius)).sqrt() / radius;
                let mu = if v < 0.5 {
                    let t = 1.0 - 2.0 * v;
                    mu_horizon + (1.0 - mu_horizon) * t * t
                } else {
                    let t = 2.0 * v - 1.0;
                    mu_horizon - (1.0 + mu_horizon) * t * t
                };
                (radius, mu)
            }
        }
    }
}

/// One row of the table, built a batch of texels at a time.
struct BuildRow<'a> {
    shell: &'a Shell,
    geometry: &'a Geometry,
    /// the row's texture coordinate in [0, 1]
    v: f64,
    texels: &'a mut [f32],
}

impl Batches for BuildRow<'_> {
    /// Rounded as [`Portable`] rounds on every set, whatever `S`, so that
    /// every CPU builds the same table.
    #[inline(always)]
    fn run<const N: usize, S: Instructions>(self) {
        let Self {
            shell,
            geometry,
            v,
            texels,
        } = self;
        let columns = texels.len() / 4;
        for (batch, texels) in texels.chunks_mut(N * 4).enumerate() {
            // A short last batch repeats its final texel; the copies are dropped.
            let rays: [Ray; N] = each(|i| {
                let column = (batch * N + i).min(columns - 1);
                let (radius, cos_angle) =
                    geometry.texel_ray(column as f64 / (columns - 1) as f64, v);
                shell.ray(radius, cos_angle)
            });
            let lengths = shell.build_texels(&rays);
            for (i, texel) in texels.chunks_exact_mut(4).enumerate() {
                let [rayleigh, mie] = rays[i].densities;
                texel.copy_from_slice(&[rayleigh, lengths[0].0[i], mie, lengths[1].0[i]]);
            }
        }
    }
}

/// The atmosphere's shell, for integrating optical lengths.
struct Shell {
    /// metres
    planet_radius: f64,
    /// metres
    top_radius: f64,
    /// metres, Rayleigh then Mie
    scale_heights: [f64; 2],
    /// The [`BUILD_NODES`]-point rule on [0, 1], nodes then weights.
    quadrature: [(f32, f32); BUILD_NODES],
}

/// One field of N rays, as lanes.
#[inline(always)]
fn field<const N: usize>(rays: &[Ray; N], f: impl Fn(&Ray) -> f32) -> Lanes<N> {
    Lanes(each(|i| f(&rays[i])))
}

/// The stretches of one texel's ray, prepared in f64 for the f32 node loop.
/// Distances along the ray's line are measured from its perigee, and the two
/// climbing stretches `[from, from + length]` between them cover the ray.
#[derive(Clone, Copy, Default)]
struct Ray {
    /// radius of the perigee, metres
    perigee_radius: f32,
    /// height of the perigee above the ground, metres (negative when the line
    /// passes through the planet); in f64 first, as it cancels near the horizon
    perigee_height: f32,
    /// start of each climbing stretch, metres from the perigee
    from: [f32; 2],
    /// `(k, 1 - e^(-length / k))` per stretch and species: see
    /// [`Shell::build_texels`]; `k` in metres
    substitution: [[(f32, f32); 2]; 2],
    /// distance through the planet at ground density, metres (0 for a miss)
    through_planet: f32,
    /// Rayleigh and Mie densities at the ray's start, 0 where it hits
    densities: [f32; 2],
}

impl Shell {
    fn new(atmosphere: &Atmosphere) -> Self {
        let rule = gauss_legendre(BUILD_NODES);
        Self {
            planet_radius: atmosphere.planet_radius as f64,
            top_radius: atmosphere.top_radius as f64,
            scale_heights: [
                atmosphere.rayleigh_scale_height as f64,
                atmosphere.mie_scale_height as f64,
            ],
            quadrature: std::array::from_fn(|i| (rule[i].0 as f32, rule[i].1 as f32)),
        }
    }

    /// The four channels of every texel in the row at texture coordinate
    /// `v`, a batch of texels at a time.
    fn build_row(
        &self,
        instructions: InstructionSet,
        geometry: &Geometry,
        v: f64,
        texels: &mut [f32],
    ) {
        instructions.run(BuildRow {
            shell: self,
            geometry,
            v,
            texels,
        });
    }

    /// The stretches of the ray from radius `r` (metres) whose direction has
    /// cosine `mu` with the vertical.
    fn ray(&self, r: f64, mu: f64) -> Ray {
        let ground = self.planet_radius;
        // Squared distance of the ray's line from the centre (its perigee).
        let perigee2 = (r * r - (r * mu) * (r * mu)).max(0.0);
        // The ray starts at `start` (negative when it first descends).
        let start = r * mu;
        let top = (self.top_radius * self.top_radius - perigee2)
            .max(0.0)
            .sqrt();
        let hits = mu < 0.0 && perigee2 < ground * ground;
        let ground_x = (ground * ground - perigee2).max(0.0).sqrt();
        // Down to the ground, through the planet at ground density, and up
        // from the far side; or down to the perigee and up; or just up.
        let (stretches, through_planet) = if hits {
            ([(ground_x, -start), (ground_x, top)], 2.0 * ground_x)
        } else if start < 0.0 {
            ([(0.0, -start), (0.0, top)], 0.0)
        } else {
            ([(start, top), (top, top)], 0.0)
        };
        let height = (r - ground).max(0.0);
        let mut ray = Ray {
            perigee_radius: perigee2.sqrt() as f32,
            perigee_height: (perigee2.sqrt() - ground) as f32,
            through_planet: through_planet as f32,
            densities: self.scale_heights.map(|h| {
                if hits {
                    0.0
                } else {
                    (-height / h).exp() as f32
                }
            }),
            ..Ray::default()
        };
        for (s, &(from, to)) in stretches.iter().enumerate() {
            ray.from[s] = from as f32;
            let length = (to - from).max(0.0);
            let r_from = (perigee2 + from * from).sqrt();
            for (species, &scale_height) in self.scale_heights.iter().enumerate() {
                // Solves (from / r) k / H + k^2 / (2 r H) = 1: slope and
                // curvature of the height.
                let k = 2.0 * r_from * scale_height
                    / ((from * from + 2.0 * r_from * scale_height).sqrt() + from);
                let span = -(-length / k).exp_m1();
                ray.substitution[s][species] = (k as f32, span as f32);
            }
        }
        ray
    }

    /// Rayleigh and Mie optical lengths (metres) of N rays to the top.
    ///
    /// On a stretch starting `from` metres past the perigee, the substitution
    /// `x = from - k ln(1 - t span)`, `span = 1 - e^(-length / k)`, spreads
    /// the nodes as the density falls, with `k` the distance over which it
    /// falls by e at `from`: the integrand becomes nearly constant in t.
    #[inline(always)]
    fn build_texels<const N: usize>(&self, rays: &[Ray; N]) -> [Lanes<N>; 2] {
        let perigee_radius = field(rays, |ray| ray.perigee_radius);
        let perigee_height = field(rays, |ray| ray.perigee_height);
        let perigee2 = perigee_radius * perigee_radius;
        let through_planet = field(rays, |ray| ray.through_planet);
        let mut lengths = [through_planet; 2];
        for s in 0..2 {
            let from = field(rays, |ray| ray.from[s]);
            for (species, length) in lengths.iter_mut().enumerate() {
                let k = field(rays, |ray| ray.substitution[s][species].0);
                let span = field(rays, |ray| ray.substitution[s][species].1);
                let per_metre = -1.0 / self.scale_heights[species] as f32;
                let mut sum = Lanes::splat(0.0);
                for &(t, w) in &self.quadrature {
                    let d = span * t;
                    let q = -d + 1.0;
                    let inv_q = Lanes::splat(1.0) / q;
                    // ln(1 - d) with q's rounding error (exact, by Fast2Sum)
                    // corrected to first order: it would otherwise swamp
                    // ln q when d is small.
                    let q_error = -d - (q - 1.0);
                    let x = from - k * (q.ln::<Portable>() + q_error * inv_q);
                    // r - R as (p - R) + x^2 / (r + p), free of the
                    // cancellation of r - R in f32.
                    let x2 = x * x;
                    let r = (perigee2 + x2).sqrt();
                    let height =
                        (perigee_height + x2 / (r + perigee_radius)).max(Lanes::splat(0.0));
                    let density = (height * per_metre).exp::<Portable>();
                    sum = sum + density * inv_q * w;
                }
                *length = *length + sum * k * span;
            }
        }
        lengths
    }
}

/// The ozone layer's tent, for integrating its optical lengths exactly
/// (the table and the reference both do).
pub(crate) struct OzoneLayer {
    /// metres
    planet_radius: f64,
    /// metres
    top_radius: f64,
    /// metres above the ground: where the tent starts, peaks and ends
    kinks: [f64; 3],
    /// the tent's shape (see [`Atmosphere::ozone_density`])
    atmosphere: Atmosphere,
    /// The Gauss-Legendre rule on [0, 1], nodes then weights.
    quadrature: Vec<(f64, f64)>,
}

impl OzoneLayer {
    /// Nodes per smooth piece of the ray: between kinks the density is
    /// linear in the height, a smooth function of the distance, so a few
    /// nodes are exact to f32.
    const NODES: usize = 6;

    pub(crate) fn new(atmosphere: &Atmosphere) -> Self {
        let center = f64::from(atmosphere.ozone_center_height);
        let half = 0.5 * f64::from(atmosphere.ozone_width);
        Self {
            planet_radius: f64::from(atmosphere.planet_radius),
            top_radius: f64::from(atmosphere.top_radius),
            kinks: [center - half, center, center + half],
            atmosphere: *atmosphere,
            quadrature: gauss_legendre(Self::NODES),
        }
    }

    /// The ozone's optical length (metres) from radius `r` metres along a ray
    /// whose direction has cosine `mu` with the vertical, to the top. A ray
    /// that meets the planet carries on through it at the ground's density,
    /// as the table's other lengths do.
    pub(crate) fn length_to_top(&self, r: f64, mu: f64) -> f64 {
        // Distances x along the line from its perigee, where the height is
        // sqrt(p^2 + x^2) - R.
        let perigee2 = (r * r - (r * mu) * (r * mu)).max(0.0);
        let start = r * mu;
        let end = (self.top_radius * self.top_radius - perigee2)
            .max(0.0)
            .sqrt();
        if end <= start {
            return 0.0;
        }
        // The density is smooth between the perigee and where the line
        // crosses the ground or a kink of the tent.
        let mut cuts = vec![start, end, 0.0];
        let crossing = |height: f64| {
            let radius = self.planet_radius + height.max(0.0);
            (radius * radius - perigee2).max(0.0).sqrt()
        };
        for height in std::iter::once(0.0).chain(self.kinks) {
            let x = crossing(height);
            cuts.extend([x, -x]);
        }
        cuts.retain(|x| (start..=end).contains(x));
        cuts.sort_by(f64::total_cmp);
        let density = |x: f64| {
            let height = (perigee2 + x * x).sqrt() - self.planet_radius;
            self.atmosphere.ozone_density_f64(height.max(0.0))
        };
        cuts.windows(2)
            .map(|piece| {
                let (from, length) = (piece[0], piece[1] - piece[0]);
                self.quadrature
                    .iter()
                    .map(|&(t, w)| w * density(from + t * length))
                    .sum::<f64>()
                    * length
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::super::instructions::BATCH_LANES;
    use super::*;

    /// [`OpticalDepthTable::filter`] of every channel at each lookup's
    /// texel and fractions, a batch at a time.
    struct FilterAll<'a> {
        table: &'a OpticalDepthTable,
        base: &'a [i32],
        /// fx and fy
        fractions: &'a [[f32; 2]],
        out: &'a mut [[f32; 4]],
    }

    impl Batches for FilterAll<'_> {
        #[inline(always)]
        fn run<const N: usize, S: Instructions>(self) {
            let batches = self
                .out
                .chunks_exact_mut(N)
                .zip(self.base.chunks_exact(N))
                .zip(self.fractions.chunks_exact(N));
            for ((out, base), fractions) in batches {
                let base: [i32; N] = each(|i| base[i]);
                let [fx, fy] = [0, 1].map(|f| Lanes(each(|i| fractions[i][f])));
                // SAFETY: the test's texels are in neither the last row nor
                // the last column.
                let channels = unsafe { self.table.filter::<N, 4, S>(&base, fx, fy, [0, 1, 2, 3]) };
                for (l, out) in out.iter_mut().enumerate() {
                    *out = each(|c| channels[c].0[l]);
                }
            }
        }
    }

    /// On every set the CPU has, the portable loop and the AVX2 kernel
    /// alike: each within a few roundings of the largest of the four
    /// texels of the exact bilinear value, and the two sets that fuse
    /// their multiply-adds (AVX2 and AVX-512) equal to the bit.
    #[test]
    fn the_filter_agrees_on_every_instruction_set() {
        let (width, height) = (64, 64);
        let table =
            OpticalDepthTable::with_size(&Atmosphere::earth(), width, height, TableLayout::Horizon)
                .unwrap();
        let lookups = 8 * BATCH_LANES;
        // Texels all over the table, and fractions all over [0, 1).
        let texel = |i: usize| ((i * 37) % (width - 1), (i * 11) % (height - 1));
        let base: Vec<i32> = (0..lookups)
            .map(|i| {
                let (column, row) = texel(i);
                ((row * width + column) * 4) as i32
            })
            .collect();
        let fractions: Vec<[f32; 2]> = (0..lookups)
            .map(|i| {
                [
                    (i * 619 % 1000) as f32 / 1000.0,
                    (i * 263 % 997) as f32 / 997.0,
                ]
            })
            .collect();
        let mut fused: Option<Vec<[f32; 4]>> = None;
        for set in InstructionSet::supported() {
            let mut out = vec![[-1.0; 4]; lookups];
            set.run(FilterAll {
                table: &table,
                base: &base,
                fractions: &fractions,
                out: &mut out,
            });
            for (i, got) in out.iter().enumerate() {
                let (column, row) = texel(i);
                let [fx, fy] = fractions[i].map(f64::from);
                let [a, b, d, e] = [(0, 0), (1, 0), (0, 1), (1, 1)]
                    .map(|(right, down)| table.texel(column + right, row + down));
                for c in 0..4 {
                    let [a, b, d, e] = [a[c], b[c], d[c], e[c]].map(f64::from);
                    let exact = (a + (d - a) * fy) * (1.0 - fx) + (b + (e - b) * fy) * fx;
                    let largest = a.abs().max(b.abs()).max(d.abs()).max(e.abs());
                    assert!(
                        (got[c] as f64 - exact).abs() <= 8.0 * f32::EPSILON as f64 * largest,
                        "{set:?}, lookup {i}, channel {c}: {} against {exact}",
                        got[c]
                    );
                }
            }
            if set != InstructionSet::Portable {
                assert_eq!(*fused.get_or_insert_with(|| out.clone()), out, "{set:?}");
            }
        }
    }
}
