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
//!   tilts them toward the end the camera sees, evenly in `rho e^(-tau_cam)`.
//!
//! Where the segment runs through the planet (the vertex is behind it) the
//! model carries on at the ground's density, as the table does, so that
//! colours stay continuous across the horizon. Where that chord is opaque
//! (see [`OPAQUE_DEPTH`]) the ground hides what is behind it: the segment
//! starts where it leaves the ground, so that its nodes all go where the
//! light can reach the camera, and the transmittance is 0. The reference
//! does the same.

use glam::Vec3;
use rayon::prelude::*;

use super::instructions::{Batches, InstructionSet};
use super::lanes::{Arithmetic, Lanes, Lanes3, Mask, all, any, each, store_rows};
use super::parameters::Atmosphere;
use super::phase::{mie_phase, rayleigh_phase};
use super::quadrature;
use super::table::{Height, OpticalDepthTable};

/// The seed's sample count along the view ray.
pub const DEFAULT_SAMPLES: u32 = 4;

/// Optical depth, in every RGB channel at the ground's density, of a chord
/// through the planet that hides everything behind it and its own inside:
/// light from beyond it is dimmed by e^-30, 1e-13. Near the horizon chords
/// are short and stay in the segment, as the table's rays do.
pub(crate) const OPAQUE_DEPTH: f32 = 30.0;

/// Sample counts outside this range are clamped into it.
pub const SAMPLE_RANGE: std::ops::RangeInclusive<u32> = 1..=quadrature::MAX_RULE as u32;

/// Single scattering toward the camera at one vertex, for a light of unit
/// intensity and before the phase functions, which the renderer applies per
/// pixel.
///
/// The layout is `#[repr(C)]` and `Pod`, nine f32 in this order, so that a
/// slice of it uploads to the GPU as a vertex buffer without copying.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Scattering {
    /// `rayleigh_scattering * integral(rho_R T ds)`, dimensionless, RGB.
    pub rayleigh: Vec3,
    /// `mie_scattering * integral(rho_M T ds)`, dimensionless, RGB.
    pub mie: Vec3,
    /// Transmittance from the vertex to the camera, RGB in [0, 1].
    pub transmittance: Vec3,
}

impl Scattering {
    /// No atmosphere between the camera and the vertex.
    pub const NONE: Self = Self {
        rayleigh: Vec3::ZERO,
        mie: Vec3::ZERO,
        transmittance: Vec3::ONE,
    };

    /// In-scattered radiance toward the camera, in the light's units, for a
    /// light of `intensity` (RGB). `view_dir` points from the camera toward
    /// the vertex and `to_light` toward the light, both unit vectors.
    pub fn radiance(&self, view_dir: Vec3, to_light: Vec3, mie_g: f32, intensity: Vec3) -> Vec3 {
        let mu = view_dir.dot(to_light);
        intensity * (self.rayleigh * rayleigh_phase(mu) + self.mie * mie_phase(mu, mie_g))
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
    let view = View::new(atmosphere, camera, to_light, samples);
    on_all_cores(vertices, out, |instructions, vertices, out| {
        instructions.run(ScatterChunk {
            view: &view,
            table,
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
    let coefficients = [atmosphere.rayleigh_scattering, atmosphere.mie_extinction];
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
    /// Rayleigh scattering and Mie extinction at the ground, 1/m, RGB
    coefficients: [Vec3; 2],
    table: &'a OpticalDepthTable,
    /// unit vector, or zero for no light
    to_light: Vec3,
    points: &'a [Vec3],
    out: &'a mut [Vec3],
}

impl Batches for TransmittanceChunk<'_> {
    #[inline(always)]
    fn run<const N: usize, A: Arithmetic>(self) {
        let lit = self.to_light != Vec3::ZERO;
        for (out, points) in self.out.chunks_mut(N).zip(self.points.chunks(N)) {
            // A short last batch repeats its final point; the copies are dropped.
            let point = Lanes3::from_vec3s(&each(|i| points[i.min(points.len() - 1)]));
            let radius = point.dot(point).sqrt();
            let height = self.table.height_lanes(radius);
            let cos = point.dot(Lanes3::splat(self.to_light)) * height.inverse_radius;
            let [density, rayleigh, _, mie] =
                self.table
                    .lookup_lanes::<N, 4, A>(&height, cos, [0, 1, 2, 3]);
            let transmittance = optical_depth(self.coefficients, rayleigh, mie).exp_neg::<A>();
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

/// Optical depth (dimensionless, RGB) of the given Rayleigh and Mie optical
/// lengths (metres), for scattering and extinction coefficients `br` and
/// `bm` (1/m, RGB).
#[inline(always)]
fn optical_depth<const N: usize>(
    [br, bm]: [Vec3; 2],
    rayleigh: Lanes<N>,
    mie: Lanes<N>,
) -> Lanes3<N> {
    Lanes3 {
        x: rayleigh * br.x + mie * bm.x,
        y: rayleigh * br.y + mie * bm.y,
        z: rayleigh * br.z + mie * bm.z,
    }
}

/// Consecutive vertices, coloured a batch at a time.
struct ScatterChunk<'a> {
    view: &'a View,
    table: &'a OpticalDepthTable,
    vertices: &'a [Vec3],
    out: &'a mut [Scattering],
}

impl Batches for ScatterChunk<'_> {
    #[inline(always)]
    fn run<const N: usize, A: Arithmetic>(self) {
        for (out, vertices) in self.out.chunks_mut(N).zip(self.vertices.chunks(N)) {
            // A short last batch repeats its final vertex; the copies are dropped.
            let batch: [Vec3; N] = match vertices.try_into() {
                Ok(&full) => full,
                Err(_) => each(|i| vertices[i.min(vertices.len() - 1)]),
            };
            self.view.scatter_lanes::<N, A>(self.table, &batch, out);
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
    /// [`placement_height`]
    placement_height: f32,
    /// 1/m
    rayleigh_scattering: Vec3,
    /// 1/m
    mie_scattering: Vec3,
    /// 1/m
    mie_extinction: Vec3,
    /// false for a non-finite camera: every vertex gets [`Scattering::NONE`]
    valid: bool,
    /// the nodes and the weights of the rules up to [`PICKED_RULES`]
    /// points, the first entries of [`quadrature::rules`]
    picked_rules: [[f32; 16]; 2],
}

/// The largest rule whose entries fit the 16 that [`Lanes::pick`] reads.
const PICKED_RULES: usize = 5;

impl View {
    fn new(atmosphere: &Atmosphere, camera: Vec3, to_light: Vec3, samples: u32) -> Self {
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
            opaque_chord: OPAQUE_DEPTH
                / (atmosphere.rayleigh_scattering + atmosphere.mie_extinction).min_element(),
            top_radius: atmosphere.top_radius,
            placement_height: placement_height(atmosphere),
            rayleigh_scattering: atmosphere.rayleigh_scattering,
            mie_scattering: atmosphere.mie_scattering,
            mie_extinction: atmosphere.mie_extinction,
            valid: camera.is_finite(),
            picked_rules: {
                let rules = quadrature::rules();
                [each(|i| rules[i].0), each(|i| rules[i].1)]
            },
        }
    }

    /// Optical depth (dimensionless, RGB) of the given Rayleigh and Mie
    /// optical lengths (metres).
    #[inline(always)]
    fn optical_depth<const N: usize>(&self, rayleigh: Lanes<N>, mie: Lanes<N>) -> Lanes3<N> {
        optical_depth(
            [self.rayleigh_scattering, self.mie_extinction],
            rayleigh,
            mie,
        )
    }

    /// Optical depth (dimensionless, RGB) from the camera end of the line to
    /// the point whose optical lengths along it are `lengths`: a difference
    /// of lookups, never negative.
    #[inline(always)]
    fn depth_from_camera<const N: usize>(
        &self,
        line: &Line<N>,
        lengths: [Lanes<N>; 2],
    ) -> Lanes3<N> {
        let zero = Lanes::splat(0.0);
        let [camera_r, camera_m] = line.camera_lengths;
        self.optical_depth(
            ((lengths[0] - camera_r) * line.sign).max(zero),
            ((lengths[1] - camera_m) * line.sign).max(zero),
        )
    }

    /// Colours `vertices` into `out`, which holds at most N: a short last
    /// batch keeps only its first `out.len()` lanes.
    #[inline(always)]
    fn scatter_lanes<const N: usize, A: Arithmetic>(
        &self,
        table: &OpticalDepthTable,
        vertices: &[Vec3; N],
        out: &mut [Scattering],
    ) {
        let vertex = Lanes3::from_vec3s(vertices);
        let camera = Lanes3::splat(self.camera);
        let light = Lanes3::splat(self.to_light);

        // The view line, parametrised by t metres from the vertex toward the camera.
        let to_camera = camera.sub(vertex);
        let distance = to_camera.dot(to_camera).sqrt();
        let w = to_camera.scale(Lanes::splat(1.0) / distance.max(Lanes::splat(f32::MIN_POSITIVE)));
        let vertex2 = vertex.dot(vertex);
        let along = vertex.dot(w);
        let mut line = Line {
            vertex2,
            along,
            sign: Lanes::splat(1.0),
            camera_lengths: [Lanes::splat(0.0); 2],
        };

        // Part of the segment inside the top sphere.
        let (disc, top_near, top_far) = line.crossings(self.top_radius);
        let t_camera = top_far.min(distance);
        // Where the segment runs through an opaque chord of the planet, it
        // starts where it leaves the ground, and the vertex is hidden.
        let (ground_disc, t_in, t_out) = line.crossings(self.planet_radius);
        let chord = t_out.min(t_camera) - t_in.max(Lanes::splat(0.0));
        // Masks join with `&` and `|`: LLVM keeps the short circuits of `&&`
        // and `||` as a branch a lane.
        let hidden: Mask<N> =
            each(|i| self.valid & (ground_disc.0[i] > 0.0) & (chord.0[i] > self.opaque_chord));
        let t_vertex = Lanes::select(hidden, t_out.min(t_camera), top_near.max(Lanes::splat(0.0)));
        let inside: [bool; N] = each(|i| {
            self.valid & (distance.0[i] > 0.0) & (disc.0[i] > 0.0) & (t_camera.0[i] > t_vertex.0[i])
        });

        // Look up toward the higher end, so the line runs on to the top
        // without meeting the planet; a camera in space counts as higher.
        let r_camera_end = line.radius_at(t_camera);
        let r_vertex_end = line.radius_at(t_vertex);
        let toward_camera: [bool; N] =
            each(|i| self.camera_in_space | (r_camera_end.0[i] > r_vertex_end.0[i]));
        line.sign = Lanes::select(toward_camera, Lanes::splat(1.0), Lanes::splat(-1.0));
        // From where a camera in space enters, the line runs out of the
        // atmosphere at once: nothing to look up.
        if !self.camera_in_space {
            line.camera_lengths = line.lengths_at::<A>(table, t_camera, r_camera_end);
        }
        let vertex_depth =
            self.depth_from_camera(&line, line.lengths_at::<A>(table, t_vertex, r_vertex_end));
        let transmittance = vertex_depth.exp_neg::<A>();

        // The shadow: points of the line inside the planet's shadow cylinder
        // on the side away from the light.
        let p = vertex.dot(light);
        let q = w.dot(light);
        let a = -(q * q) + 1.0;
        let b = along - p * q;
        let c = vertex2 - p * p - self.planet_radius * self.planet_radius;
        let shadow_disc = b * b - a * c;
        let parallel = a.lt(Lanes::splat(1e-6));
        let shadow_root = shadow_disc.max(Lanes::splat(0.0)).sqrt();
        let inv_a = Lanes::splat(1.0) / a.max(Lanes::splat(1e-6));
        let infinity = Lanes::splat(f32::INFINITY);
        let none_lo = infinity;
        let none_hi = -infinity;
        let in_cylinder_always = c.lt(Lanes::splat(0.0));
        let cyl_lo = Lanes::select(
            parallel,
            Lanes::select(in_cylinder_always, -infinity, none_lo),
            Lanes::select(
                shadow_disc.le(Lanes::splat(0.0)),
                none_lo,
                (-b - shadow_root) * inv_a,
            ),
        );
        let cyl_hi = Lanes::select(
            parallel,
            Lanes::select(in_cylinder_always, infinity, none_hi),
            Lanes::select(
                shadow_disc.le(Lanes::splat(0.0)),
                none_hi,
                (-b + shadow_root) * inv_a,
            ),
        );
        // Half-space p + t q < 0.
        let crossing = -p / Lanes::select(q.abs().lt(Lanes::splat(1e-30)), Lanes::splat(1.0), q);
        let q_pos = Lanes::splat(0.0).lt(q);
        let q_neg = q.lt(Lanes::splat(0.0));
        let behind = p.lt(Lanes::splat(0.0));
        let half_lo = Lanes::select(
            q_neg,
            crossing,
            Lanes::select(q_pos, -infinity, Lanes::select(behind, -infinity, none_lo)),
        );
        let half_hi = Lanes::select(
            q_pos,
            crossing,
            Lanes::select(q_neg, infinity, Lanes::select(behind, infinity, none_hi)),
        );
        let shadow_lo = cyl_lo.max(half_lo).max(t_vertex);
        let shadow_hi = cyl_hi.min(half_hi).min(t_camera);
        let has_shadow = shadow_lo.lt(shadow_hi);
        // Lit stretches: [t_vertex, gap_lo] and [gap_hi, t_camera], each cut
        // at the perigee, so that the height is monotonic along every piece.
        let gap_lo = Lanes::select(has_shadow, shadow_lo, t_camera);
        let gap_hi = Lanes::select(has_shadow, shadow_hi, t_camera);
        let perigee = (-along).max(t_vertex).min(t_camera);
        let ends = [
            // Toward the perigee from the vertex side: the low end is the far end.
            (t_vertex, gap_lo.min(perigee), true),
            (gap_hi.max(t_vertex), perigee, true),
            (perigee, gap_lo, false),
            (gap_hi.max(perigee), t_camera, false),
        ];
        // The camera's optical depth at every piece's ends tilts its nodes
        // toward the end nearer the camera. At the vertex it is the
        // transmittance's, at the camera end zero. (The light's depth is
        // left out: near the shadow's edge and along slant light paths it is
        // far from linear along a piece, and tilting by it costs more on
        // thin shells than it gains on thick ones.)
        let mean = |d: Lanes3<N>| (d.x + d.y + d.z) * (1.0 / 3.0);
        let at_vertex = mean(vertex_depth);
        let at_camera = Lanes::splat(0.0);
        let mut at = [Lanes::splat(0.0); 3];
        for (depth, &t) in at.iter_mut().zip(&[perigee, gap_lo, gap_hi]) {
            // A point clamped to an end of the segment has that end's depth,
            // exactly what a lookup there gives; a batch whose points all
            // are (no perigee inside, no shadow) saves the lookup.
            let known = Lanes::select(t.le(t_vertex), at_vertex, at_camera);
            let between: Mask<N> = each(|i| (t_vertex.0[i] < t.0[i]) & (t.0[i] < t_camera.0[i]));
            *depth = if any(&between) {
                let r = line.radius_at(t);
                let looked_up =
                    mean(self.depth_from_camera(&line, line.lengths_at::<A>(table, t, r)));
                Lanes::select(between, looked_up, known)
            } else {
                known
            };
        }
        let [at_perigee, at_gap_lo, at_gap_hi] = at;
        let depths = [
            (
                at_vertex,
                Lanes::select(gap_lo.lt(perigee), at_gap_lo, at_perigee),
            ),
            (
                Lanes::select(t_vertex.lt(gap_hi), at_gap_hi, at_vertex),
                at_perigee,
            ),
            (at_perigee, at_gap_lo),
            (
                Lanes::select(perigee.lt(gap_hi), at_gap_hi, at_perigee),
                at_camera,
            ),
        ];
        // The least depth on any non-empty piece, so that the pieces' weights
        // are relative to it and cannot all underflow.
        let mut least = Lanes::splat(f32::MAX);
        for (&(from, to, _), &(d_from, d_to)) in ends.iter().zip(&depths) {
            let empty = to.le(from);
            least = least.min(Lanes::select(
                empty,
                Lanes::splat(f32::MAX),
                d_from.min(d_to),
            ));
        }
        // Empty pieces (all but one or two, without a shadow) stay default:
        // with no span they get no nodes, as they would built.
        let mut pieces = [Piece::default(); 4];
        for ((piece, &(from, to, low_at_to)), &(d_from, d_to)) in
            pieces.iter_mut().zip(&ends).zip(&depths)
        {
            if all(&to.le(from)) {
                continue;
            }
            let (low, high) = if low_at_to {
                (d_to, d_from)
            } else {
                (d_from, d_to)
            };
            *piece = Piece::new::<A>(
                [from, to],
                low_at_to,
                &line,
                self.planet_radius,
                self.placement_height,
                Seen { low, high, least },
            );
        }
        let counts = allocate_nodes(&pieces, self.nodes);
        let mut tilted = false;
        for piece in &pieces {
            tilted |= any(&Lanes::splat(0.0).lt(piece.inverse_tilt));
        }
        let rules = quadrature::rules();

        let zero = Lanes::splat(0.0);
        let mut column_r = Lanes3::splat(Vec3::ZERO);
        let mut column_m = column_r;
        for node in 0..self.nodes {
            // Which piece this node falls in, and its place in that piece's rule.
            let node = node as f32;
            let mut piece = pieces[0];
            let mut count = counts[0];
            let mut start = zero;
            let mut next = counts[0];
            for p in 1..4 {
                let later = next.le(Lanes::splat(node));
                piece = piece.select(later, &pieces[p]);
                start = Lanes::select(later, next, start);
                count = Lanes::select(later, counts[p], count);
                next = next + counts[p];
            }
            let index = rule_index(count, Lanes::splat(node) - start);
            let (u, weight) = if self.nodes <= PICKED_RULES {
                let [u, weight] = &self.picked_rules;
                (Lanes::pick(u, index), Lanes::pick(weight, index))
            } else {
                let rule = |l: usize| {
                    // SAFETY: `rule_index` returns a whole number in
                    // [0, rules.len() - 1], which converts exactly.
                    unsafe { *rules.get_unchecked(index.0[l].to_int_unchecked::<i32>() as usize) }
                };
                (Lanes(each(|l| rule(l).0)), Lanes(each(|l| rule(l).1)))
            };
            let (t, jacobian) = piece.at::<A>(u, tilted);
            let weight = weight * jacobian;

            let r = line.radius_at(t);
            let point = vertex.add(w.scale(t));
            // Both lookups from the point share its column.
            let height = table.height_lanes(r);
            let mu_light = point.dot(light) * height.inverse_radius;
            let [density_r, light_r, density_m, light_m] =
                table.lookup_lanes::<N, 4, A>(&height, mu_light, [0, 1, 2, 3]);
            let tau = self
                .optical_depth(light_r, light_m)
                .add(self.depth_from_camera(&line, line.lengths::<A>(table, t, &height)));
            let attenuation = tau.exp_neg::<A>();
            // The seed's shadow skip is implicit: channels 0 and 2 are zero there.
            column_r = column_r.add(attenuation.scale(density_r * weight));
            column_m = column_m.add(attenuation.scale(density_m * weight));
        }

        // Without a light there is no in-scatter.
        let scattered: Mask<N> = each(|i| inside[i] & self.lit);
        let none = Lanes3::splat(Vec3::ZERO);
        let rayleigh = Lanes3::select(scattered, column_r.times(self.rayleigh_scattering), none);
        let mie = Lanes3::select(scattered, column_m.times(self.mie_scattering), none);
        let transmittance = Lanes3::select(
            hidden,
            none,
            Lanes3::select(inside, transmittance, Lanes3::splat(Vec3::ONE)),
        );
        // `Scattering` is these nine f32 in this order (`repr(C)`).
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
        ];
        store_rows(&channels, bytemuck::cast_slice_mut::<_, [f32; 9]>(out));
    }
}

/// The view lines of N vertices, parametrised by t metres from the vertex
/// toward the camera, and the direction in which they are looked up.
struct Line<const N: usize> {
    /// squared radius at t = 0, m^2
    vertex2: Lanes<N>,
    /// the vertex's position along the unit direction to the camera, metres
    along: Lanes<N>,
    /// +1 where the lookups run toward the camera, -1 where toward the vertex
    sign: Lanes<N>,
    /// Rayleigh and Mie optical lengths from the camera end to the top in the
    /// lookup direction, metres
    camera_lengths: [Lanes<N>; 2],
}

impl<const N: usize> Line<N> {
    /// Where the line meets the sphere of `radius` metres: the
    /// discriminant (m^2, positive where it does) and the nearer and
    /// farther t, metres.
    #[inline(always)]
    fn crossings(&self, radius: f32) -> (Lanes<N>, Lanes<N>, Lanes<N>) {
        let disc = self.along * self.along - self.vertex2 + radius * radius;
        let root = disc.max(Lanes::splat(0.0)).sqrt();
        (disc, -self.along - root, -self.along + root)
    }

    /// Radius at t, metres.
    #[inline(always)]
    fn radius_at(&self, t: Lanes<N>) -> Lanes<N> {
        (self.vertex2 + t * (self.along * 2.0 + t))
            .max(Lanes::splat(0.0))
            .sqrt()
    }

    /// Rayleigh and Mie optical lengths (metres) from t, at `height`, to the
    /// top in the lookup direction.
    #[inline(always)]
    fn lengths<A: Arithmetic>(
        &self,
        table: &OpticalDepthTable,
        t: Lanes<N>,
        height: &Height<N>,
    ) -> [Lanes<N>; 2] {
        let mu = self.sign * (self.along + t) * height.inverse_radius;
        table.lookup_lanes::<N, 2, A>(height, mu, [1, 3])
    }

    /// [`Self::lengths`] from t, at radius `r` metres.
    #[inline(always)]
    fn lengths_at<A: Arithmetic>(
        &self,
        table: &OpticalDepthTable,
        t: Lanes<N>,
        r: Lanes<N>,
    ) -> [Lanes<N>; 2] {
        self.lengths::<A>(table, t, &table.height_lanes(r))
    }
}

/// A stretch of the view segment along which the height is monotonic and
/// the light is not cut off, with the node spacing that follows its density.
#[derive(Clone, Copy)]
struct Piece<const N: usize> {
    /// metres from the vertex, at the low end
    low: Lanes<N>,
    /// +1 or -1: the direction of t from the low end to the high end
    sign: Lanes<N>,
    /// metres: the distance over which the nodes' density falls by e
    scale: Lanes<N>,
    /// `1 - e^(-length / scale)`, zero for an empty piece
    span: Lanes<N>,
    /// `e^(-length / scale)`, the density at the high end over that at the low
    rest: Lanes<N>,
    /// an estimate of the piece's share of the in-scatter, in optical
    /// length (metres) times a transmittance relative to the whole segment's
    weight: Lanes<N>,
    /// 1 / how much deeper (optical depth) the far end of the piece is
    /// than the bright end; 0 below [`MIN_TILT`], where the nodes are not
    /// tilted
    inverse_tilt: Lanes<N>,
    /// `1 - e^(-tilt)`
    tilt_span: Lanes<N>,
    /// 1 where the low end is the bright one, else 0
    bright_low: Lanes<N>,
}

/// Optical depth (the mean of RGB) across a piece below which its nodes are
/// not tilted. Measured: tilting thinner pieces gains little on Venus and
/// Titan but costs Earth's grazing views at 4 samples (99th percentile 12 %
/// untilted, 21 % tilted from 0.01).
const MIN_TILT: f32 = 3.0;

/// Optical depth across a piece above which the nodes' exponential is fitted
/// to the densities at both ends instead of the slope at the low end.
/// Measured: from a perigee deep in Venus's haze up to a camera above it,
/// the low end's slope makes the density at the bright high end 140 times
/// too large, so the tilted nodes crowd into a sliver beside the camera and
/// miss most of the light (99th percentile 85 % at 4 samples, 18 % at 64;
/// fitted, 34 % and 5 %). Below 10 the fit costs Mars's grazing views more
/// than it gains.
const MIN_FITTED_TILT: f32 = 10.0;

/// The camera's optical depths (the mean of RGB) at a piece's low and high
/// ends, and the least on the whole segment.
#[derive(Clone, Copy)]
struct Seen<const N: usize> {
    low: Lanes<N>,
    high: Lanes<N>,
    least: Lanes<N>,
}

impl<const N: usize> Default for Piece<N> {
    /// An empty piece: its nodes, if a lane with nothing lit gives it any,
    /// weigh nothing, and sit at finite points.
    fn default() -> Self {
        let zero = Lanes::splat(0.0);
        let one = Lanes::splat(1.0);
        Self {
            low: zero,
            sign: one,
            scale: one,
            span: zero,
            rest: one,
            weight: zero,
            inverse_tilt: zero,
            tilt_span: zero,
            bright_low: one,
        }
    }
}

impl<const N: usize> Piece<N> {
    /// The piece `[from, to]` (t metres from the vertex) of `line`; the low
    /// end is `to` if `low_at_to`. Its nodes are tilted toward its bright
    /// end by the camera's optical depths at its ends.
    ///
    /// Along a piece of one exponential density the camera's optical depth
    /// is linear in the optical length from the low end, so the camera's
    /// transmittance is `e^(-tilt u')` in the fraction u' of optical length
    /// from the bright end, and nodes evenly spaced in its integral, `(1 -
    /// e^(-tilt u')) / tilt`, each carry about the same in-scatter: the
    /// measure `rho e^(-tau_cam)`. Thin, this is the density placement;
    /// thick, the nodes go where the camera can see.
    #[inline(always)]
    fn new<A: Arithmetic>(
        [from, to]: [Lanes<N>; 2],
        low_at_to: bool,
        line: &Line<N>,
        planet_radius: f32,
        scale_height: f32,
        seen: Seen<N>,
    ) -> Self {
        let length = (to - from).max(Lanes::splat(0.0));
        let (low, sign) = if low_at_to {
            (to, Lanes::splat(-1.0))
        } else {
            (from, Lanes::splat(1.0))
        };
        let r_low = line.radius_at(low);
        let bright_low = seen.low.lt(seen.high);
        let tilt = (seen.high - seen.low).abs().min(Lanes::splat(1e4));
        let flat = tilt.lt(Lanes::splat(MIN_TILT));

        // Distance from the perigee, where t = -along.
        let x0 = (low + line.along).abs();
        // Solves (x0 / r) k / H + k^2 / (2 r H) = 1: the e-folding distance
        // from both the slope and the curvature of the height.
        // Inside the planet (hidden vertices) the shape of the ground's
        // density is as good as any, and keeps the scale finite.
        let two_rh = r_low.max(Lanes::splat(planet_radius)) * (2.0 * scale_height);
        let local = two_rh / ((x0 * x0 + two_rh).sqrt() + x0);
        // The e-folding distance that gives both ends their densities; never
        // longer than the local one, which the height's curvature only
        // shortens further along. A piece that barely rises (or is empty)
        // keeps the local one, and so does a batch with no piece deep
        // enough to fit, which skips the work.
        let thin = tilt.lt(Lanes::splat(MIN_FITTED_TILT));
        let scale = if !all(&thin) {
            let rise = (line.radius_at(low + sign * length) - r_low).max(Lanes::splat(0.0));
            let fitted =
                (length * scale_height / rise.max(Lanes::splat(f32::MIN_POSITIVE))).min(local);
            let level = rise.lt(Lanes::splat(scale_height * 1e-3));
            Lanes::select(thin, local, Lanes::select(level, local, fitted))
        } else {
            local
        };
        let rest = (-length / scale).exp::<A>();
        let span = -rest + 1.0;
        let density =
            (-(r_low - planet_radius).max(Lanes::splat(0.0)) * (1.0 / scale_height)).exp::<A>();

        // Untilted lanes never read `tilt_span`, so a batch with none skips it.
        let (tilt_span, inverse_tilt, mean_attenuation) = if all(&flat) {
            (Lanes::splat(0.0), Lanes::splat(0.0), Lanes::splat(1.0))
        } else {
            let tilt_span = -(-tilt).exp::<A>() + 1.0;
            let inverse_tilt = Lanes::select(flat, Lanes::splat(0.0), Lanes::splat(1.0) / tilt);
            (
                tilt_span,
                inverse_tilt,
                Lanes::select(flat, Lanes::splat(1.0), tilt_span * inverse_tilt),
            )
        };
        let bright = seen.low.min(seen.high);
        let visible = (-(bright - seen.least).max(Lanes::splat(0.0))).exp::<A>();
        Self {
            low,
            sign,
            scale,
            span,
            rest,
            weight: density * scale * span * visible * mean_attenuation,
            inverse_tilt,
            tilt_span,
            bright_low: Lanes::select(bright_low, Lanes::splat(1.0), Lanes::splat(0.0)),
        }
    }

    /// The point at v in (0, 1), as t, and dt/dv. Nodes spread so that each
    /// holds about the same in-scatter (see [`Self::new`]). `tilted` is
    /// false when no piece of the batch is tilted, which skips the work.
    #[inline(always)]
    fn at<A: Arithmetic>(&self, v: Lanes<N>, tilted: bool) -> (Lanes<N>, Lanes<N>) {
        // u', the fraction of optical length from the bright end, and du'/dv.
        let (u, du) = if tilted {
            let flat = self.inverse_tilt.le(Lanes::splat(0.0));
            let dim = -(v * self.tilt_span) + 1.0;
            (
                Lanes::select(flat, v, -dim.ln::<A>() * self.inverse_tilt),
                Lanes::select(
                    flat,
                    Lanes::splat(1.0),
                    self.tilt_span * self.inverse_tilt / dim,
                ),
            )
        } else {
            (v, Lanes::splat(1.0))
        };
        // q, the density over the low end's, from whichever end keeps its
        // precision: `1 - u' span` from the low end, `rest + u' span` from
        // the high end.
        let from_low = self.bright_low;
        let q = self.rest + self.span * (from_low + u * (-(from_low * 2.0) + 1.0));
        let t = self.low - self.sign * self.scale * q.ln::<A>();
        (t, self.scale * self.span / q * du)
    }

    #[inline(always)]
    fn select(self, mask: [bool; N], other: &Self) -> Self {
        Self {
            low: Lanes::select(mask, other.low, self.low),
            sign: Lanes::select(mask, other.sign, self.sign),
            scale: Lanes::select(mask, other.scale, self.scale),
            span: Lanes::select(mask, other.span, self.span),
            rest: Lanes::select(mask, other.rest, self.rest),
            weight: Lanes::select(mask, other.weight, self.weight),
            inverse_tilt: Lanes::select(mask, other.inverse_tilt, self.inverse_tilt),
            tilt_span: Lanes::select(mask, other.tilt_span, self.tilt_span),
            bright_low: Lanes::select(mask, other.bright_low, self.bright_low),
        }
    }
}

/// The scale height (metres) of the exponential that places the nodes by
/// density: the local scale height of the extinction (the mean of RGB) at
/// the height where the vertical optical depth from the top reaches 1. That
/// is where the in-scatter comes from in a thick atmosphere, and it is the
/// larger scale height of the two species where that one dominates there
/// (Venus's and Titan's Mie). In a thin atmosphere, the scale height of the
/// species with the larger column.
fn placement_height(atmosphere: &Atmosphere) -> f32 {
    let species = [
        (
            atmosphere.rayleigh_scattering.element_sum() / 3.0,
            atmosphere.rayleigh_scale_height,
        ),
        (
            atmosphere.mie_extinction.element_sum() / 3.0,
            atmosphere.mie_scale_height,
        ),
    ];
    // Column optical depth above height h (metres), ignoring the top, and
    // its derivative d/dh.
    let column = |h: f32| {
        species.iter().fold((0.0, 0.0), |(c, d), &(beta, height)| {
            let above = beta * height * (-h / height).exp();
            (c + above, d - above / height)
        })
    };
    let (ground, _) = column(0.0);
    if ground <= 1.0 {
        // Thin: the density of the species with the larger column.
        let [(r, rayleigh), (m, mie)] = species.map(|(beta, height)| (beta * height, height));
        return if m > r { mie } else { rayleigh };
    }
    // Newton's method on ln(column) = 0, convex and decreasing, so from the
    // ground it climbs monotonically to the root.
    let mut h = 0.0f32;
    for _ in 0..8 {
        let (c, d) = column(h);
        if c <= 1.0 {
            break;
        }
        h -= c.ln() * c / d;
    }
    let (c, d) = column(h.max(0.0));
    let local = -c / d;
    if local.is_finite() && local > 0.0 {
        local
    } else {
        atmosphere.rayleigh_scale_height
    }
}

/// Nodes per piece (as f32, summing to `nodes`): one for each non-empty
/// piece, the rest in proportion to the pieces' estimated optical lengths,
/// and what rounding leaves to the heaviest. With fewer nodes than pieces,
/// the heaviest piece gets them all.
#[inline(always)]
fn allocate_nodes<const N: usize>(pieces: &[Piece<N>; 4], nodes: usize) -> [Lanes<N>; 4] {
    // A lane at a time, in one loop that LLVM vectorises across the lanes.
    // Written as whole-lane operations over the four pieces, the SLP
    // vectoriser packs the pieces instead, and goes a lane at a time.
    let mut counts = [Lanes::splat(0.0); 4];
    for l in 0..N {
        let mut spans = [Lanes([0.0]); 4];
        let mut weights = spans;
        for ((span, weight), piece) in spans.iter_mut().zip(&mut weights).zip(pieces) {
            *span = Lanes([piece.span.0[l]]);
            *weight = Lanes([piece.weight.0[l]]);
        }
        let lane = allocate_lane(spans, weights, nodes);
        for (count, lane) in counts.iter_mut().zip(lane) {
            count.0[l] = lane.0[0];
        }
    }
    counts
}

/// [`allocate_nodes`] for one lane, from its pieces' spans and weights.
#[inline(always)]
fn allocate_lane(spans: [Lanes<1>; 4], weights: [Lanes<1>; 4], nodes: usize) -> [Lanes<1>; 4] {
    let k = nodes as f32;
    let zero = Lanes::splat(0.0);
    let mut occupied = zero;
    let mut total = zero;
    let mut weights = weights;
    for (w, span) in weights.iter_mut().zip(spans) {
        *w = Lanes::select(span.le(zero), zero, w.clamp(f32::MIN_POSITIVE, f32::MAX));
        occupied = occupied + Lanes::select(zero.lt(*w), Lanes::splat(1.0), zero);
        total = total + *w;
    }
    let total = total.max(Lanes::splat(f32::MIN_POSITIVE));
    let inverse_total = Lanes::splat(1.0) / total;
    let spare = (-occupied + k).max(Lanes::splat(0.0));
    let enough = occupied.le(Lanes::splat(k));
    let mut heaviest = Lanes::splat(0.0);
    let mut heaviest_weight = weights[0];
    for (p, w) in weights.iter().enumerate().skip(1) {
        let heavier = heaviest_weight.lt(*w);
        heaviest = Lanes::select(heavier, Lanes::splat(p as f32), heaviest);
        heaviest_weight = heaviest_weight.max(*w);
    }
    let mut counts = [zero; 4];
    let mut given = zero;
    for (count, &w) in counts.iter_mut().zip(&weights) {
        let share = (spare * w * inverse_total).floor() + 1.0;
        *count = Lanes::select(zero.lt(w), share, zero);
        given = given + *count;
    }
    for (p, count) in counts.iter_mut().enumerate() {
        let is_heaviest = heaviest.map(|h| if h == p as f32 { 1.0 } else { 0.0 });
        let fair = *count + is_heaviest * (-given + k);
        *count = Lanes::select(enough, fair, is_heaviest * k);
    }
    counts
}

/// Index in [`quadrature::rules`] of node `j` of the `n`-point rule.
/// Computed in f32, exact for these small whole numbers, because a
/// float-to-integer `as` cast saturates lane by lane and does not vectorise.
#[inline(always)]
fn rule_index<const N: usize>(n: Lanes<N>, j: Lanes<N>) -> Lanes<N> {
    let n = n.clamp(1.0, quadrature::MAX_RULE as f32);
    // Lanes::clamp maps NaN to the lower bound, so the index stays in range.
    n * (n - 1.0) * 0.5 + j.max(Lanes::splat(0.0)).min(n - 1.0)
}
