//! The nodes on a batch's view segments: the pieces of the lit stretches
//! (see [`super::segment`]), the number of nodes each piece gets, and where
//! on its piece each node goes, with its quadrature weight.
//!
//! On each piece the nodes are Gauss-Legendre points of an exponential
//! substitution that gives every node about the same optical length, so the
//! integrand they sample is nearly flat; where the camera's optical depth
//! across a piece is large, a second substitution tilts them toward the end
//! the camera sees, or by the light's and the camera's depth together where
//! the light is dimmer at the camera's end (see [`Piece::new`], [`pieces`]).
//!
//! Everything that a batch runs is `#[inline(always)]`, so that it is
//! compiled inside the batch code's target-feature functions.

use super::instructions::Instructions;
use super::lanes::{Lanes, all, any, each};
use super::parameters::Atmosphere;
use super::quadrature;
use super::segment::{Line, Stretch};

/// A stretch of the view segment along which the height is monotonic and
/// the light is not cut off, with the node spacing that follows its density.
#[derive(Clone, Copy)]
pub(super) struct Piece<const N: usize> {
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

/// The optical depths (the mean of RGB) that tilt a piece's nodes, at its
/// low and high ends; the camera's at its end nearer the camera, and the
/// least on the whole segment.
#[derive(Clone, Copy)]
struct Seen<const N: usize> {
    low: Lanes<N>,
    high: Lanes<N>,
    nearest: Lanes<N>,
    least: Lanes<N>,
}

/// Where a segment whose camera's optical depth (the mean of RGB) is
/// `depth` at its far end can have a tilted piece.
#[inline(always)]
pub(super) fn tilted<const N: usize>(depth: Lanes<N>) -> [bool; N] {
    Lanes::splat(MIN_TILT).le(depth)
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
    fn new<S: Instructions>(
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
        let rest = (-length / scale).exp::<S>();
        let span = -rest + 1.0;
        let density =
            (-(r_low - planet_radius).max(Lanes::splat(0.0)) * (1.0 / scale_height)).exp::<S>();

        // Untilted lanes never read `tilt_span`, so a batch with none skips it.
        let (tilt_span, inverse_tilt, mean_attenuation) = if all(&flat) {
            (Lanes::splat(0.0), Lanes::splat(0.0), Lanes::splat(1.0))
        } else {
            let tilt_span = -(-tilt).exp::<S>() + 1.0;
            let inverse_tilt = Lanes::select(flat, Lanes::splat(0.0), Lanes::splat(1.0) / tilt);
            (
                tilt_span,
                inverse_tilt,
                Lanes::select(flat, Lanes::splat(1.0), tilt_span * inverse_tilt),
            )
        };
        let visible = (-(seen.nearest - seen.least).max(Lanes::splat(0.0))).exp::<S>();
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
    fn at<S: Instructions>(&self, v: Lanes<N>, tilted: bool) -> (Lanes<N>, Lanes<N>) {
        // u', the fraction of optical length from the bright end, and du'/dv.
        let (u, du) = if tilted {
            let flat = self.inverse_tilt.le(Lanes::splat(0.0));
            let dim = -(v * self.tilt_span) + 1.0;
            (
                Lanes::select(flat, v, -dim.ln::<S>() * self.inverse_tilt),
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
        let t = self.low - self.sign * self.scale * q.ln::<S>();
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

/// The pieces of `stretches` on `line`: their nodes placed by a density of
/// scale height `scale_height` metres above a planet of `planet_radius`
/// metres, and tilted by the camera's optical depths at their ends.
#[inline(always)]
pub(super) fn pieces<const N: usize, S: Instructions>(
    stretches: &[Stretch<N>; 4],
    line: &Line<N>,
    planet_radius: f32,
    scale_height: f32,
) -> [Piece<N>; 4] {
    // The least depth on any non-empty piece, so that the pieces' weights
    // are relative to it and cannot all underflow.
    let mut least = Lanes::splat(f32::MAX);
    for stretch in stretches {
        let [d_from, d_to] = stretch.depths;
        let empty = stretch.to.le(stretch.from);
        least = least.min(Lanes::select(
            empty,
            Lanes::splat(f32::MAX),
            d_from.min(d_to),
        ));
    }
    // Empty pieces (all but one or two, without a shadow) stay default:
    // with no span they get no nodes, as they would built.
    let mut pieces = [Piece::default(); 4];
    for (piece, stretch) in pieces.iter_mut().zip(stretches) {
        let Stretch {
            from,
            to,
            low_at_to,
            depths: [d_from, d_to],
            light: [l_from, l_to],
        } = *stretch;
        if all(&to.le(from)) {
            continue;
        }
        // The nodes follow the camera's transmittance, unless the light's
        // falls toward the camera's end: then that of the whole path, which
        // may lean less, not at all, or toward the far end.
        let opposed: [bool; N] =
            each(|i| (d_to.0[i] - d_from.0[i]) * (l_to.0[i] - l_from.0[i]) < 0.0);
        let [d_from, d_to] =
            [(d_from, l_from), (d_to, l_to)].map(|(d, l)| Lanes::select(opposed, d + l, d));
        let (low, high) = if low_at_to {
            (d_to, d_from)
        } else {
            (d_from, d_to)
        };
        *piece = Piece::new::<S>(
            [from, to],
            low_at_to,
            line,
            planet_radius,
            scale_height,
            Seen {
                low,
                high,
                nearest: stretch.depths[0].min(stretch.depths[1]),
                least,
            },
        );
    }
    pieces
}

/// The largest rule whose entries fit the 16 that [`Lanes::pick`] reads.
const PICKED_RULES: usize = 5;

/// The Gauss-Legendre rules that the nodes follow on their pieces.
pub(super) struct Rules {
    /// every rule, see [`quadrature::rules`]
    all: &'static [(f32, f32)],
    /// the nodes and the weights of the rules up to [`PICKED_RULES`]
    /// points, the first entries of `all`
    picked: [[f32; 16]; 2],
}

impl Default for Rules {
    fn default() -> Self {
        let all = quadrature::rules();
        Self {
            all,
            picked: [each(|i| all[i].0), each(|i| all[i].1)],
        }
    }
}

/// The nodes of N segments: their pieces, and how many of the nodes each
/// piece holds.
pub(super) struct Nodes<'a, const N: usize> {
    pieces: [Piece<N>; 4],
    /// nodes per piece, whole numbers summing to `total`
    counts: [Lanes<N>; 4],
    total: usize,
    /// whether any piece is tilted
    tilted: bool,
    rules: &'a Rules,
}

impl<'a, const N: usize> Nodes<'a, N> {
    /// `total` nodes shared out among `pieces`.
    #[inline(always)]
    pub fn new(pieces: [Piece<N>; 4], total: usize, rules: &'a Rules) -> Self {
        let counts = allocate_nodes(&pieces, total);
        let mut tilted = false;
        for piece in &pieces {
            tilted |= any(&Lanes::splat(0.0).lt(piece.inverse_tilt));
        }
        Self {
            pieces,
            counts,
            total,
            tilted,
            rules,
        }
    }

    /// Node `node` (of `total`) of each segment: where it sits, as t metres
    /// from the vertex, and its quadrature weight, metres.
    #[inline(always)]
    pub fn place<S: Instructions>(&self, node: usize) -> (Lanes<N>, Lanes<N>) {
        let (pieces, counts) = (&self.pieces, &self.counts);
        // Which piece this node falls in, and its place in that piece's rule.
        let node = node as f32;
        let mut piece = pieces[0];
        let mut count = counts[0];
        let mut start = Lanes::splat(0.0);
        let mut next = counts[0];
        for p in 1..4 {
            let later = next.le(Lanes::splat(node));
            piece = piece.select(later, &pieces[p]);
            start = Lanes::select(later, next, start);
            count = Lanes::select(later, counts[p], count);
            next = next + counts[p];
        }
        let index = rule_index(count, Lanes::splat(node) - start);
        let (u, weight) = if self.total <= PICKED_RULES {
            let [u, weight] = &self.rules.picked;
            (Lanes::pick::<S>(u, index), Lanes::pick::<S>(weight, index))
        } else {
            let rule = |l: usize| {
                // SAFETY: `rule_index` returns a whole number in
                // [0, rules.len() - 1], which converts exactly.
                unsafe {
                    *self
                        .rules
                        .all
                        .get_unchecked(index.0[l].to_int_unchecked::<i32>() as usize)
                }
            };
            (Lanes(each(|l| rule(l).0)), Lanes(each(|l| rule(l).1)))
        };
        let (t, jacobian) = piece.at::<S>(u, self.tilted);
        (t, weight * jacobian)
    }
}

/// The scale height (metres) of the exponential that places the nodes by
/// density: the local scale height of the extinction (the mean of RGB) at
/// the height where the vertical optical depth from the top reaches 1. That
/// is where the in-scatter comes from in a thick atmosphere, and it is the
/// larger scale height of the two species where that one dominates there
/// (Venus's and Titan's Mie). In a thin atmosphere, the scale height of the
/// species with the larger column.
pub(super) fn placement_height(atmosphere: &Atmosphere) -> f32 {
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
