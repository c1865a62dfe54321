//! Per-vertex colours from the lookup table, after O'Neil (2004).
//!
//! For every vertex the view segment (camera, or where the view ray enters
//! the atmosphere, to the vertex) is sampled at a few nodes. At each node one
//! table lookup toward the light gives the density (0 in the planet's
//! shadow: the seed's shadow skip) and the optical length to the light; the
//! optical length to the camera is the difference of two lookups along the
//! view line, taken toward whichever end is higher so that the line runs on
//! to the top without meeting the planet.
//!
//! Two things make 4 nodes accurate on thin shells where the seed's evenly
//! spaced midpoints are not:
//! - the nodes go only on the lit part of the segment, found exactly by
//!   intersecting it with the planet's shadow cylinder, cut at the perigee
//!   so that the height is monotonic on every piece;
//! - on each piece they are Gauss-Legendre points of an exponential
//!   substitution that gives every node about the same optical length, so
//!   the integrand they sample is nearly flat; where the camera's optical
//!   depth across a piece is large (Venus, Titan), a second substitution
//!   tilts them toward the end the camera sees, evenly in `rho e^(-tau_cam)`,
//!   or, where the light is dimmer at the camera's end, by the whole
//!   path's depth, which may turn them toward the far end.
//!
//! Where the segment runs through the planet (the vertex is behind it) the
//! model carries on at the ground's density, as the table does, so that
//! colours stay continuous across the horizon. Where that chord is opaque
//! (see [`OPAQUE_DEPTH`]) the ground hides what is behind it: the segment
//! starts where it leaves the ground, so that its nodes all go where the
//! light can reach the camera, and the transmittance is 0. The reference
//! does the same.
//!
//! A batch of vertices goes through the steps in turn: [`super::segment`]
//! finds each view segment and its cuts (the crossings of the top and of
//! the ground, the opaque chord, the shadow cylinder and the perigee),
//! [`super::nodes`] makes the pieces and places their nodes, and this
//! module looks up the optical depths, sums the quadrature over the nodes
//! and stores the colours.

use glam::Vec3;
use rayon::prelude::*;

use super::instructions::{Batches, InstructionSet, Instructions};
use super::lanes::{Lanes, Lanes3, Mask, all, any, each, store_rows};
use super::multiple::{MultipleScatteringTable, mie_first_moment};
use super::nodes::{Nodes, Rules, pieces, placement_height, tilted};
use super::occlusion::{Occlusion, Shade};
use super::parameters::Atmosphere;
use super::phase::{mie_phase, rayleigh_phase};
use super::quadrature;
use super::segment::{Cuts, Line, Segment};
use super::table::{Lengths, OpticalDepthTable};

/// The seed's sample count along the view ray.
pub const DEFAULT_SAMPLES: u32 = 4;

/// Optical depth, in every RGB channel at the ground's density, of a chord
/// through the planet that hides everything behind it and its own inside:
/// light from beyond it is dimmed by e^-30, 1e-13. Near the horizon chords
/// are short and stay in the segment, as the table's rays do.
pub(crate) const OPAQUE_DEPTH: f32 = 30.0;

/// Sample counts outside this range are clamped into it.
pub const SAMPLE_RANGE: std::ops::RangeInclusive<u32> = 1..=quadrature::MAX_RULE as u32;

/// The light scattered toward the camera at one vertex, for a light of unit
/// intensity: single scattering before the phase functions, which the
/// renderer applies per pixel, and the higher orders after them.
///
/// The layout is `#[repr(C)]` and `Pod`, twelve f32 in this order, so that
/// a slice of it uploads to the GPU as a vertex buffer without copying.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Scattering {
    /// `rayleigh_scattering * integral(rho_R T ds)`, dimensionless, RGB.
    pub rayleigh: Vec3,
    /// `mie_scattering * integral(rho_M T ds)`, dimensionless, RGB.
    pub mie: Vec3,
    /// Transmittance from the vertex to the camera, RGB in [0, 1].
    pub transmittance: Vec3,
    /// Radiance toward the camera of the second and higher orders along the
    /// segment, for unit irradiance, the phase already applied, 1/sr, RGB;
    /// zero from [`scatter`] and [`scatter_many`], which scatter once.
    pub multiple: Vec3,
}

impl Scattering {
    /// No atmosphere between the camera and the vertex.
    pub const NONE: Self = Self {
        rayleigh: Vec3::ZERO,
        mie: Vec3::ZERO,
        transmittance: Vec3::ONE,
        multiple: Vec3::ZERO,
    };

    pub fn is_finite(&self) -> bool {
        [self.rayleigh, self.mie, self.transmittance, self.multiple]
            .iter()
            .all(|v| v.is_finite())
    }

    /// In-scattered radiance toward the camera, in the light's units, for a
    /// light of `intensity` (RGB). `view_dir` points from the camera toward
    /// the vertex and `to_light` toward the light, both unit vectors.
    pub fn radiance(&self, view_dir: Vec3, to_light: Vec3, mie_g: f32, intensity: Vec3) -> Vec3 {
        let mu = view_dir.dot(to_light);
        intensity
            * (self.rayleigh * rayleigh_phase(mu) + self.mie * mie_phase(mu, mie_g) + self.multiple)
    }
}

/// Scattering at `vertex` seen from `camera`, both in metres relative to the
/// body's centre, with `to_light` a unit vector toward the light and
/// `samples` nodes along the view segment (clamped to [`SAMPLE_RANGE`]).
/// Behind an opaque chord of the planet (see the module documentation) a
/// vertex has no transmittance, and the in-scatter of the segment from
/// where it leaves the ground.
pub fn scatter(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    camera: Vec3,
    vertex: Vec3,
    to_light: Vec3,
    samples: u32,
) -> Scattering {
    // One vertex of a batch, so that it gets the same arithmetic as in
    // `scatter_many`, to the bit.
    let mut out = [Scattering::NONE];
    scatter_many(
        atmosphere,
        table,
        camera,
        to_light,
        samples,
        &[vertex],
        &mut out,
    );
    out[0]
}

/// [`scatter`] for every vertex, on all cores and in SIMD batches of
/// [`BATCH_LANES`](super::BATCH_LANES) vertices (see [`InstructionSet`]);
/// `out[i]` receives the result for `vertices[i]`.
///
/// # Panics
/// If `out` and `vertices` differ in length.
pub fn scatter_many(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    camera: Vec3,
    to_light: Vec3,
    samples: u32,
    vertices: &[Vec3],
    out: &mut [Scattering],
) {
    assert_eq!(
        vertices.len(),
        out.len(),
        "scatter_many needs one output per vertex"
    );
    let view = View::new(atmosphere, camera, to_light, samples, Shade::default());
    colour_on_all_cores(&view, table, None, vertices, out);
}

/// Every order of scattering at `vertex` seen from `camera`: [`scatter`],
/// with [`Scattering::multiple`] from the body's multiple-scattering table
/// `ms`, integrated over the whole view segment, the planet's shadow
/// included, where the sky's light still reaches.
pub fn scatter_all_orders(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    ms: &MultipleScatteringTable,
    camera: Vec3,
    vertex: Vec3,
    to_light: Vec3,
    samples: u32,
) -> Scattering {
    let mut out = [Scattering::NONE];
    scatter_all_orders_many(
        atmosphere,
        table,
        ms,
        camera,
        to_light,
        samples,
        &[vertex],
        &mut out,
    );
    out[0]
}

/// [`scatter_all_orders`] for every vertex, as [`scatter_many`] runs.
///
/// # Panics
/// If `out` and `vertices` differ in length.
#[allow(clippy::too_many_arguments)]
pub fn scatter_all_orders_many(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    ms: &MultipleScatteringTable,
    camera: Vec3,
    to_light: Vec3,
    samples: u32,
    vertices: &[Vec3],
    out: &mut [Scattering],
) {
    assert_eq!(
        vertices.len(),
        out.len(),
        "scatter_all_orders_many needs one output per vertex"
    );
    let view = View::new(atmosphere, camera, to_light, samples, Shade::default());
    colour_on_all_cores(&view, table, Some(ms), vertices, out);
}

/// [`scatter_many`], or with `ms` [`scatter_all_orders_many`], in an
/// eclipse: at every node the light is dimmed by the share of the star that
/// `occlusion` leaves visible there, the higher orders with it (the sky's
/// light there is taken to come from air as eclipsed as the node itself).
/// With no occluders it is those functions to the bit.
///
/// # Panics
/// If `out` and `vertices` differ in length.
#[allow(clippy::too_many_arguments)]
pub fn scatter_eclipsed_many(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    ms: Option<&MultipleScatteringTable>,
    camera: Vec3,
    to_light: Vec3,
    samples: u32,
    occlusion: &Occlusion,
    vertices: &[Vec3],
    out: &mut [Scattering],
) {
    assert_eq!(
        vertices.len(),
        out.len(),
        "scatter_eclipsed_many needs one output per vertex"
    );
    let view = View::new(atmosphere, camera, to_light, samples, Shade::new(occlusion));
    colour_on_all_cores(&view, table, ms, vertices, out);
}

/// The share of the star that `occlusion` leaves visible from each of
/// `points` (metres, body frame), in [0, 1], on all cores and in SIMD
/// batches as the vertex colours compute it at their nodes: what dims the
/// sunlight on the ground and the sky's light there.
///
/// # Panics
/// If `out` and `points` differ in length.
pub fn visible_fraction_many(occlusion: &Occlusion, points: &[Vec3], out: &mut [f32]) {
    assert_eq!(
        points.len(),
        out.len(),
        "visible_fraction_many needs one output per point"
    );
    if occlusion.is_empty() {
        return out.fill(1.0);
    }
    let shade = Shade::new(occlusion);
    on_all_cores(points, out, |instructions, points, out| {
        instructions.run(VisibleChunk {
            shade: &shade,
            points,
            out,
        })
    });
}

/// Consecutive points, the share of the star seen from them a batch at a
/// time.
struct VisibleChunk<'a> {
    shade: &'a Shade,
    points: &'a [Vec3],
    out: &'a mut [f32],
}

impl Batches for VisibleChunk<'_> {
    #[inline(always)]
    fn run<const N: usize, S: Instructions>(self) {
        for (out, points) in self.out.chunks_mut(N).zip(self.points.chunks(N)) {
            let point = Lanes3::from_vec3s(&each(|i| points[i.min(points.len() - 1)]));
            let visible = self.shade.visible::<N, S>(&point);
            out.copy_from_slice(&visible.0[..out.len()]);
        }
    }
}

/// Diffuse irradiance from the sky (every order, the direct light excluded)
/// on a horizontal surface at `point` (metres from the body's centre), for
/// unit irradiance from the unit vector `to_light`; W/m² per W/m², RGB.
pub fn sky_irradiance(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    ms: &MultipleScatteringTable,
    point: Vec3,
    to_light: Vec3,
) -> Vec3 {
    let mut out = [Vec3::ZERO];
    sky_irradiance_many(atmosphere, table, ms, to_light, &[point], &mut out);
    out[0]
}

/// [`sky_irradiance`] at every point, beside [`transmittance_many`] for the
/// ground's vertices; `out[i]` receives the result for `points[i]`.
///
/// The table is not read: the sky's light comes from `ms` alone. It is
/// taken so that the ground's two lights are asked for alike.
///
/// # Panics
/// If `out` and `points` differ in length.
pub fn sky_irradiance_many(
    atmosphere: &Atmosphere,
    _table: &OpticalDepthTable,
    ms: &MultipleScatteringTable,
    to_light: Vec3,
    points: &[Vec3],
    out: &mut [Vec3],
) {
    assert_eq!(
        points.len(),
        out.len(),
        "sky_irradiance_many needs one output per point"
    );
    let to_light = to_light.normalize_or_zero();
    let lit = to_light != Vec3::ZERO;
    for (point, out) in points.iter().zip(out.iter_mut()) {
        let radius = point.length();
        // Above the top no sky is overhead.
        let under_sky = radius > 0.0 && radius <= atmosphere.top_radius;
        *out = if lit && under_sky {
            ms.at(radius, point.dot(to_light) / radius).irradiance
        } else {
            Vec3::ZERO
        };
    }
}

/// Colours `vertices` into `out` for `view`, with every order where `ms` is
/// given, on all cores.
fn colour_on_all_cores(
    view: &View,
    table: &OpticalDepthTable,
    ms: Option<&MultipleScatteringTable>,
    vertices: &[Vec3],
    out: &mut [Scattering],
) {
    on_all_cores(vertices, out, |instructions, vertices, out| {
        instructions.run(ScatterChunk {
            view,
            table,
            ms,
            vertices,
            out,
        })
    });
}

/// The transmittance (RGB in [0, 1]) from each of `points` (metres from
/// the body's centre) toward the light along the unit vector `to_light`,
/// zero where the planet is in the way: for a ground point, the share of
/// the light that reaches it. On all cores and in SIMD batches, as
/// [`scatter_many`]; `out[i]` receives the result for `points[i]`.
///
/// # Panics
/// If `out` and `points` differ in length.
pub fn transmittance_many(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    to_light: Vec3,
    points: &[Vec3],
    out: &mut [Vec3],
) {
    assert_eq!(
        points.len(),
        out.len(),
        "transmittance_many needs one output per point"
    );
    let to_light = to_light.normalize_or_zero();
    let coefficients = extinction_coefficients(atmosphere);
    on_all_cores(points, out, |instructions, points, out| {
        instructions.run(TransmittanceChunk {
            coefficients,
            table,
            to_light,
            points,
            out,
        })
    });
}

/// Runs `work` over matching chunks of `inputs` and `out` on all cores,
/// with the instruction set of the calling thread.
fn on_all_cores<I: Sync, O: Send>(
    inputs: &[I],
    out: &mut [O],
    work: impl Fn(InstructionSet, &[I], &mut [O]) + Sync,
) {
    // Large enough to amortise rayon's scheduling, small enough to balance.
    const CHUNK: usize = 1024;
    // Read here: rayon's threads do not share this thread's limit.
    let instructions = InstructionSet::current();
    if inputs.len() <= CHUNK {
        // Nothing to share out, so no hop to another thread.
        return work(instructions, inputs, out);
    }
    out.par_chunks_mut(CHUNK)
        .zip(inputs.par_chunks(CHUNK))
        .for_each(|(out, inputs)| work(instructions, inputs, out));
}

/// Consecutive points, their transmittance toward the light a batch at a
/// time.
struct TransmittanceChunk<'a> {
    /// see [`extinction_coefficients`]
    coefficients: [Vec3; 3],
    table: &'a OpticalDepthTable,
    /// unit vector, or zero for no light
    to_light: Vec3,
    points: &'a [Vec3],
    out: &'a mut [Vec3],
}

impl Batches for TransmittanceChunk<'_> {
    #[inline(always)]
    fn run<const N: usize, S: Instructions>(self) {
        let lit = self.to_light != Vec3::ZERO;
        for (out, points) in self.out.chunks_mut(N).zip(self.points.chunks(N)) {
            // A short last batch repeats its final point; the copies are dropped.
            let point = Lanes3::from_vec3s(&each(|i| points[i.min(points.len() - 1)]));
            let radius = point.dot(point).sqrt();
            let height = self.table.height_lanes(radius);
            let cos = point.dot(Lanes3::splat(self.to_light)) * height.inverse_radius;
            let ([density, rayleigh, _, mie], ozone) =
                self.table
                    .lookup_with_ozone::<N, 4, S>(&height, cos, [0, 1, 2, 3]);
            let transmittance =
                optical_depth(self.coefficients, [rayleigh, mie, ozone]).exp_neg::<S>();
            for (l, out) in out.iter_mut().enumerate() {
                // Channel 0 is zero where the ray meets the planet.
                *out = if lit && density.0[l] > 0.0 {
                    transmittance.lane(l)
                } else {
                    Vec3::ZERO
                };
            }
        }
    }
}

/// The coefficients (1/m, RGB) that turn the table's Rayleigh, Mie and
/// ozone optical lengths into optical depth: Rayleigh scattering, Mie
/// extinction and ozone absorption at the ground (the ozone's at its peak).
pub(crate) fn extinction_coefficients(atmosphere: &Atmosphere) -> [Vec3; 3] {
    [
        atmosphere.rayleigh_scattering,
        atmosphere.mie_extinction,
        atmosphere.ozone_absorption,
    ]
}

/// Extinction at the ground, 1/m, RGB.
fn ground_extinction(atmosphere: &Atmosphere) -> Vec3 {
    atmosphere.rayleigh_scattering
        + atmosphere.mie_extinction
        + atmosphere.ozone_absorption * atmosphere.ozone_density(0.0)
}

/// Optical depth (dimensionless, RGB) of the given Rayleigh, Mie and ozone
/// optical lengths (metres), for the [`extinction_coefficients`] `[br, bm, bo]`.
#[inline(always)]
fn optical_depth<const N: usize>(
    [br, bm, bo]: [Vec3; 3],
    [rayleigh, mie, ozone]: Lengths<N>,
) -> Lanes3<N> {
    Lanes3 {
        x: rayleigh * br.x + mie * bm.x + ozone * bo.x,
        y: rayleigh * br.y + mie * bm.y + ozone * bo.y,
        z: rayleigh * br.z + mie * bm.z + ozone * bo.z,
    }
}

/// Consecutive vertices, coloured a batch at a time.
struct ScatterChunk<'a> {
    view: &'a View,
    table: &'a OpticalDepthTable,
    /// the higher orders' table, for every order; none for single scattering
    ms: Option<&'a MultipleScatteringTable>,
    vertices: &'a [Vec3],
    out: &'a mut [Scattering],
}

impl Batches for ScatterChunk<'_> {
    #[inline(always)]
    fn run<const N: usize, S: Instructions>(self) {
        for (out, vertices) in self.out.chunks_mut(N).zip(self.vertices.chunks(N)) {
            // A short last batch repeats its final vertex; the copies are dropped.
            let batch: [Vec3; N] = match vertices.try_into() {
                Ok(&full) => full,
                Err(_) => each(|i| vertices[i.min(vertices.len() - 1)]),
            };
            self.view
                .scatter_lanes::<N, S>(self.table, self.ms, &batch, out);
        }
    }
}

/// Everything about one call that is the same for every vertex.
struct View {
    /// metres, body frame, clamped to the ground
    camera: Vec3,
    camera_in_space: bool,
    /// unit vector, body frame
    to_light: Vec3,
    /// false when `to_light` could not be normalised: no in-scatter
    lit: bool,
    nodes: usize,
    /// metres
    planet_radius: f32,
    /// metres: the length of a chord through the planet, at the ground's
    /// density, that is opaque (see [`OPAQUE_DEPTH`]); infinite without
    /// extinction
    opaque_chord: f32,
    /// metres
    top_radius: f32,
    /// metres: the scale height of the nodes' density placement, see
    /// [`placement_height`](super::nodes::placement_height)
    placement_height: f32,
    /// 1/m
    rayleigh_scattering: Vec3,
    /// 1/m
    mie_scattering: Vec3,
    /// see [`extinction_coefficients`]
    extinction: [Vec3; 3],
    /// -1 / the Rayleigh and Mie scale heights, 1/m
    inverse_scale_heights: [f32; 2],
    /// Mie's dipole factor on the field (see [`mie_first_moment`])
    mie_dipole: f32,
    /// false for a non-finite camera: every vertex gets [`Scattering::NONE`]
    valid: bool,
    rules: Rules,
    /// what else hides the star; empty outside eclipses
    shade: Shade,
}

impl View {
    fn new(
        atmosphere: &Atmosphere,
        camera: Vec3,
        to_light: Vec3,
        samples: u32,
        shade: Shade,
    ) -> Self {
        let ground = atmosphere.planet_radius;
        let camera = if camera.length() < ground {
            camera.normalize_or(Vec3::Z) * ground
        } else {
            camera
        };
        let light = to_light.normalize_or_zero();
        Self {
            camera,
            camera_in_space: camera.length() > atmosphere.top_radius,
            to_light: light,
            lit: light != Vec3::ZERO,
            nodes: samples.clamp(*SAMPLE_RANGE.start(), *SAMPLE_RANGE.end()) as usize,
            planet_radius: ground,
            opaque_chord: OPAQUE_DEPTH / ground_extinction(atmosphere).min_element(),
            top_radius: atmosphere.top_radius,
            placement_height: placement_height(atmosphere),
            rayleigh_scattering: atmosphere.rayleigh_scattering,
            mie_scattering: atmosphere.mie_scattering,
            extinction: extinction_coefficients(atmosphere),
            inverse_scale_heights: [
                -1.0 / atmosphere.rayleigh_scale_height,
                -1.0 / atmosphere.mie_scale_height,
            ],
            mie_dipole: mie_first_moment(atmosphere.mie_g),
            valid: camera.is_finite(),
            rules: Rules::default(),
            shade,
        }
    }

    /// Optical depth (dimensionless, RGB) of the given optical lengths
    /// (metres).
    #[inline(always)]
    fn optical_depth<const N: usize>(&self, lengths: Lengths<N>) -> Lanes3<N> {
        optical_depth(self.extinction, lengths)
    }

    /// Optical depth (dimensionless, RGB) from the camera end of the line to
    /// the point whose optical lengths along it are `lengths`: a difference
    /// of lookups, never negative.
    #[inline(always)]
    fn depth_from_camera<const N: usize>(&self, line: &Line<N>, lengths: Lengths<N>) -> Lanes3<N> {
        let zero = Lanes::splat(0.0);
        self.optical_depth(each(|k| {
            ((lengths[k] - line.camera_lengths[k]) * line.sign).max(zero)
        }))
    }

    /// Colours `vertices` into `out`, which holds at most N: a short last
    /// batch keeps only its first `out.len()` lanes.
    ///
    /// Each step is a function of its own, and every one is
    /// `#[inline(always)]`: an out-of-line call would be compiled without
    /// the target features of the batch code that calls it.
    #[inline(always)]
    fn scatter_lanes<const N: usize, S: Instructions>(
        &self,
        table: &OpticalDepthTable,
        ms: Option<&MultipleScatteringTable>,
        vertices: &[Vec3; N],
        out: &mut [Scattering],
    ) {
        let vertex = Lanes3::from_vec3s(vertices);
        let light = Lanes3::splat(self.to_light);
        let mut segment = Segment::new(
            &vertex,
            self.camera,
            [self.planet_radius, self.top_radius],
            self.opaque_chord,
            self.valid,
        );
        let vertex_lengths = segment.look_toward_higher_end::<S>(table, self.camera_in_space);
        let vertex_depth = self.depth_from_camera(&segment.line, vertex_lengths);
        let transmittance = vertex_depth.exp_neg::<S>();

        let mut cuts = segment.cuts(&vertex, light, self.planet_radius);
        if let Some((lo, hi)) = self.shade.umbra_crossing(&vertex, &segment.direction) {
            // The umbra is dark as the planet's shadow is: where a lane has
            // no shadow's gap, its stretch in the umbra becomes the gap.
            let (lo, hi) = (lo.max(segment.t_vertex), hi.min(segment.t_camera));
            let take: Mask<N> =
                each(|i| cuts.gap_lo.0[i] >= segment.t_camera.0[i] && lo.0[i] < hi.0[i]);
            cuts.gap_lo = Lanes::select(take, lo, cuts.gap_lo);
            cuts.gap_hi = Lanes::select(take, hi, cuts.gap_hi);
        }
        let at_vertex = mean(vertex_depth);
        let at_cuts = self.depths_at_cuts::<N, S>(table, &segment, &cuts, at_vertex);
        let light_depths =
            self.light_depths::<N, S>(table, &segment, &vertex, light, &cuts, at_vertex);
        let stretches = segment.stretches(&cuts, at_vertex, at_cuts, light_depths);
        let lit_pieces = pieces::<N, S>(
            &stretches,
            &segment.line,
            self.planet_radius,
            self.placement_height,
        );
        let nodes = Nodes::new(lit_pieces, self.nodes, &self.rules);
        // Without a shadow's gap in any lane, and with no lane deep enough
        // for the light's depth to tilt the nodes, the lit nodes are those
        // the higher orders would take, so they share them and their lookups.
        let no_gap = all(&segment.t_camera.le(cuts.gap_lo)) && !any(&tilted(at_vertex));
        let fused = ms.filter(|_| no_gap);
        let (columns, fused_multiple) =
            self.columns::<N, S>(table, fused, &segment, &vertex, light, &nodes);
        let multiple = match ms {
            Some(ms) if !no_gap => {
                // The sky's light reaches into the planet's shadow too, so
                // the higher orders take the whole segment, cut only at the
                // perigee.
                let whole = Cuts {
                    gap_lo: segment.t_camera,
                    gap_hi: segment.t_camera,
                    perigee: cuts.perigee,
                };
                // The light of the higher orders is the table's field, which
                // reaches into the shadow and deep below where the direct
                // light is used up, so the direct light's depth does not
                // turn their tilt: with it, Venus's higher orders were off
                // by 100 % at the 99th percentile, and negative in places.
                let zero = Lanes::splat(0.0);
                let stretches =
                    segment.stretches(&whole, at_vertex, [at_cuts[0], zero, zero], [zero; 5]);
                let whole_pieces = pieces::<N, S>(
                    &stretches,
                    &segment.line,
                    self.planet_radius,
                    self.placement_height,
                );
                let nodes = Nodes::new(whole_pieces, self.nodes, &self.rules);
                self.higher_orders::<N, S>(table, ms, &segment, &vertex, light, &nodes)
            }
            _ => fused_multiple,
        };
        self.store::<N, S>(&segment, columns, multiple, transmittance, out);
    }

    /// The quadrature of the second and higher orders over `nodes`: at each
    /// node, the light of every scattered order arriving there (from `ms`, its
    /// mean and dipole) scattered once more toward the camera, times the
    /// camera's transmittance; radiance per unit irradiance, RGB.
    #[inline(always)]
    fn higher_orders<const N: usize, S: Instructions>(
        &self,
        table: &OpticalDepthTable,
        ms: &MultipleScatteringTable,
        segment: &Segment<N>,
        vertex: &Lanes3<N>,
        light: Lanes3<N>,
        nodes: &Nodes<N>,
    ) -> Lanes3<N> {
        let line = &segment.line;
        let mut sum = Lanes3::splat(Vec3::ZERO);
        for node in 0..self.nodes {
            let (t, weight) = nodes.place::<S>(node);
            let r = line.radius_at(t);
            let point = vertex.add(segment.direction.scale(t));
            let height = table.height_lanes(r);
            let mu_light = point.dot(light) * height.inverse_radius;
            let camera = self
                .depth_from_camera(line, line.lengths::<S>(table, t, &height))
                .exp_neg::<S>();
            let source = self.higher_order_source::<N, S>(
                ms,
                segment,
                light,
                (r, &point, height.inverse_radius, mu_light),
            );
            let weight = self.eclipsed::<N, S>(&point, weight);
            sum = sum.add(source.times_lanes(camera).scale(weight));
        }
        non_negative(sum)
    }

    /// The light of the higher orders that leaves a point toward the camera
    /// per metre of path (1/(m sr), RGB, for unit irradiance): the field `ms`
    /// gives there scattered once more, Rayleigh by its mean, Mie by its
    /// mean and dipole. The point is its radius (metres), its position, the
    /// inverse of its radius and the light's zenith cosine there.
    #[inline(always)]
    fn higher_order_source<const N: usize, S: Instructions>(
        &self,
        ms: &MultipleScatteringTable,
        segment: &Segment<N>,
        light: Lanes3<N>,
        (r, point, inverse_radius, mu_light): (Lanes<N>, &Lanes3<N>, Lanes<N>, Lanes<N>),
    ) -> Lanes3<N> {
        // toward the camera, as the scattered light leaves the point
        let toward_camera = segment.direction;
        let view_up = point.dot(toward_camera) * inverse_radius;
        // The view's component along the horizontal toward the light.
        let sin_light = (-(mu_light * mu_light) + 1.0)
            .max(Lanes::splat(1e-12))
            .sqrt();
        let view_sun = (toward_camera.dot(light) - mu_light * view_up) / sin_light;
        let field = ms.lookup_lanes::<N, S>(r, mu_light);
        let above = (r - self.planet_radius).max(Lanes::splat(0.0));
        let density_r = (above * self.inverse_scale_heights[0]).exp::<S>();
        let density_m = (above * self.inverse_scale_heights[1]).exp::<S>();
        // Rayleigh sees only the mean; the phase's dipole turns Mie's.
        let dipole = field.up.scale(view_up).add(field.sun.scale(view_sun));
        let mie_field = field.mean.sub(dipole.scale(Lanes::splat(self.mie_dipole)));
        field
            .mean
            .times(self.rayleigh_scattering)
            .scale(density_r)
            .add(mie_field.times(self.mie_scattering).scale(density_m))
    }

    /// The camera's optical depth (the mean of RGB) at the perigee and at
    /// both ends of the shadow's gap, which tilts the nodes of the pieces
    /// they end toward the end nearer the camera; `at_vertex` is the depth
    /// at the vertex end. (The light's depth turns a tilt only where it
    /// opposes the camera's, see [`Self::light_depths`]: near the shadow's
    /// edge and along slant light paths it is far from linear along a
    /// piece, and tilting by it everywhere costs more on thin shells than
    /// it gains on thick ones.)
    #[inline(always)]
    fn depths_at_cuts<const N: usize, S: Instructions>(
        &self,
        table: &OpticalDepthTable,
        segment: &Segment<N>,
        cuts: &Cuts<N>,
        at_vertex: Lanes<N>,
    ) -> [Lanes<N>; 3] {
        let (t_vertex, t_camera) = (segment.t_vertex, segment.t_camera);
        let at_camera = Lanes::splat(0.0);
        let mut at = [Lanes::splat(0.0); 3];
        for (depth, &t) in at.iter_mut().zip(&[cuts.perigee, cuts.gap_lo, cuts.gap_hi]) {
            // A point clamped to an end of the segment has that end's depth,
            // exactly what a lookup there gives; a batch whose points all
            // are (no perigee inside, no shadow) saves the lookup.
            let known = Lanes::select(t.le(t_vertex), at_vertex, at_camera);
            let between: Mask<N> = each(|i| (t_vertex.0[i] < t.0[i]) & (t.0[i] < t_camera.0[i]));
            *depth = if any(&between) {
                let line = &segment.line;
                let r = line.radius_at(t);
                let looked_up =
                    mean(self.depth_from_camera(line, line.lengths_at::<S>(table, t, r)));
                Lanes::select(between, looked_up, known)
            } else {
                known
            };
        }
        at
    }

    /// The light's optical depth (the mean of RGB) at the vertex end, the
    /// perigee, both ends of the shadow's gap and the camera end, which
    /// turns the tilt of a piece toward its far end where the light is
    /// dimmer at the camera's end by more than the camera's own depth
    /// across it (a camera low in thick air under a low light, whose view
    /// is lit only high up). Only a batch with a segment deep enough to be
    /// tilted at all (see [`super::nodes`]) looks them up; the rest get
    /// zero, which changes nothing.
    #[inline(always)]
    fn light_depths<const N: usize, S: Instructions>(
        &self,
        table: &OpticalDepthTable,
        segment: &Segment<N>,
        vertex: &Lanes3<N>,
        light: Lanes3<N>,
        cuts: &Cuts<N>,
        at_vertex: Lanes<N>,
    ) -> [Lanes<N>; 5] {
        let mut at = [Lanes::splat(0.0); 5];
        let deep = tilted(at_vertex);
        if !any(&deep) {
            return at;
        }
        let points = [
            segment.t_vertex,
            cuts.perigee,
            cuts.gap_lo,
            cuts.gap_hi,
            segment.t_camera,
        ];
        for (depth, &t) in at.iter_mut().zip(&points) {
            let height = table.height_lanes(segment.line.radius_at(t));
            let point = vertex.add(segment.direction.scale(t));
            let mu_light = point.dot(light) * height.inverse_radius;
            let looked_up =
                mean(self.optical_depth(table.lookup_lengths::<N, S>(&height, mu_light)));
            // A lane too shallow to be tilted keeps zero, as it would in a
            // batch of its own, so that its colour is its neighbours' to none.
            *depth = Lanes::select(deep, looked_up, Lanes::splat(0.0));
        }
        at
    }

    /// The quadrature over the nodes: the Rayleigh and Mie columns,
    /// `integral(rho T ds)` (metres, RGB), with T the transmittance along
    /// the light's path and the camera's; and with `ms`, on nodes that cover
    /// the whole segment, the higher orders as [`Self::higher_orders`] sums
    /// them (zero without).
    #[inline(always)]
    fn columns<const N: usize, S: Instructions>(
        &self,
        table: &OpticalDepthTable,
        ms: Option<&MultipleScatteringTable>,
        segment: &Segment<N>,
        vertex: &Lanes3<N>,
        light: Lanes3<N>,
        nodes: &Nodes<N>,
    ) -> ([Lanes3<N>; 2], Lanes3<N>) {
        let line = &segment.line;
        let mut column_r = Lanes3::splat(Vec3::ZERO);
        let mut column_m = column_r;
        let mut multiple = column_r;
        for node in 0..self.nodes {
            let (t, weight) = nodes.place::<S>(node);
            let r = line.radius_at(t);
            let point = vertex.add(segment.direction.scale(t));
            // Both lookups from the point share its column.
            let height = table.height_lanes(r);
            let mu_light = point.dot(light) * height.inverse_radius;
            let ([density_r, light_r, density_m, light_m], light_o) =
                table.lookup_with_ozone::<N, 4, S>(&height, mu_light, [0, 1, 2, 3]);
            let to_light = self.optical_depth([light_r, light_m, light_o]);
            let to_camera = self.depth_from_camera(line, line.lengths::<S>(table, t, &height));
            // One exponential of the sum, as without `ms`, so that the
            // single scattering is the same to the bit either way.
            let attenuation = to_light.add(to_camera).exp_neg::<S>();
            let weight = self.eclipsed::<N, S>(&point, weight);
            if let Some(ms) = ms {
                let camera = to_camera.exp_neg::<S>();
                let source = self.higher_order_source::<N, S>(
                    ms,
                    segment,
                    light,
                    (r, &point, height.inverse_radius, mu_light),
                );
                multiple = multiple.add(source.times_lanes(camera).scale(weight));
            }
            // The seed's shadow skip is implicit: channels 0 and 2 are zero there.
            column_r = column_r.add(attenuation.scale(density_r * weight));
            column_m = column_m.add(attenuation.scale(density_m * weight));
        }
        ([column_r, column_m], non_negative(multiple))
    }

    /// A node's quadrature `weight` times the share of the star seen from
    /// `point`; the weight itself, to the bit, outside eclipses.
    #[inline(always)]
    fn eclipsed<const N: usize, S: Instructions>(
        &self,
        point: &Lanes3<N>,
        weight: Lanes<N>,
    ) -> Lanes<N> {
        if self.shade.is_empty() {
            weight
        } else {
            weight * self.shade.visible::<N, S>(point)
        }
    }

    /// Writes the colours of the segments into `out`, at most N: the
    /// in-scatter of the `columns` and the `transmittance` from the vertex
    /// to the camera, or none outside the atmosphere, zero transmittance
    /// where the vertex is hidden, and no in-scatter without a light.
    #[inline(always)]
    fn store<const N: usize, S: Instructions>(
        &self,
        segment: &Segment<N>,
        [column_r, column_m]: [Lanes3<N>; 2],
        multiple: Lanes3<N>,
        transmittance: Lanes3<N>,
        out: &mut [Scattering],
    ) {
        let (inside, hidden) = (segment.inside, segment.hidden);
        let scattered: Mask<N> = each(|i| inside[i] & self.lit);
        let none = Lanes3::splat(Vec3::ZERO);
        let rayleigh = Lanes3::select(scattered, column_r.times(self.rayleigh_scattering), none);
        let mie = Lanes3::select(scattered, column_m.times(self.mie_scattering), none);
        let multiple = Lanes3::select(scattered, multiple, none);
        let transmittance = Lanes3::select(
            hidden,
            none,
            Lanes3::select(inside, transmittance, Lanes3::splat(Vec3::ONE)),
        );
        // `Scattering` is these twelve f32 in this order (`repr(C)`).
        let channels = [
            rayleigh.x,
            rayleigh.y,
            rayleigh.z,
            mie.x,
            mie.y,
            mie.z,
            transmittance.x,
            transmittance.y,
            transmittance.z,
            multiple.x,
            multiple.y,
            multiple.z,
        ];
        store_rows::<S, N, 12>(&channels, bytemuck::cast_slice_mut::<_, [f32; 12]>(out));
    }
}

/// `sum` cut at zero: the two-term expansion of a strongly peaked field
/// (dust seen away from the sun) can dip below zero at a node, so the sum
/// is cut rather than each node, which would put a kink in the integrand
/// that few nodes cannot follow.
#[inline(always)]
fn non_negative<const N: usize>(sum: Lanes3<N>) -> Lanes3<N> {
    let zero = Lanes::splat(0.0);
    Lanes3 {
        x: sum.x.max(zero),
        y: sum.y.max(zero),
        z: sum.z.max(zero),
    }
}

/// The mean of RGB.
#[inline(always)]
fn mean<const N: usize>(d: Lanes3<N>) -> Lanes<N> {
    (d.x + d.y + d.z) * (1.0 / 3.0)
}
