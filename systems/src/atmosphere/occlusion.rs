//! Eclipses at the nodes of the vertex colours: the share of the star that
//! other bodies leave visible, in f32 lanes.
//!
//! Seen from a node, the star and each occluder are caps on the sky. In the
//! stereographic projection round the star's direction both are exact
//! circles, so their overlap is the lens of two flat discs; the projection
//! stretches area by at most (1 + tan^2(a/2))^2 across a star of angular
//! radius a, under 1e-4 for any star seen from a planet. Where the
//! occluders overlap each other on the star, their shares add, capped at the
//! whole disc. [`crate::eclipse::visible_fraction`] is the exact f64 truth it
//! is tested against.

use glam::{DVec3, Vec3};

use super::instructions::Instructions;
use super::lanes::{Lanes, Lanes3, Mask, any, each};
use crate::eclipse::{Occluder, visible_fraction};

/// A star and the spheres that may hide part of it, in the frame of the
/// body being coloured: metres from its centre.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Occlusion {
    pub star_centre: DVec3,
    /// metres
    pub star_radius: f64,
    pub occluders: Vec<Occluder>,
}

impl Occlusion {
    /// The share of the star seen from `point` (metres, body frame), exactly.
    pub fn visible_fraction(&self, point: DVec3) -> f64 {
        visible_fraction(point, self.star_centre, self.star_radius, &self.occluders)
    }

    /// Whether anything can hide the star.
    pub fn is_empty(&self) -> bool {
        self.occluders.is_empty()
    }
}

/// [`Occlusion`] in f32, as the lanes read it.
#[derive(Clone, Debug, Default)]
pub(crate) struct Shade {
    star: Vec3,
    star_radius: f32,
    /// centres (metres) and radii (metres) squared
    occluders: Vec<(Vec3, f32, f32)>,
    /// the first occluder's umbra, where it has one
    umbra: Option<Umbra>,
}

/// The cone behind an occluder from which none of the star is seen, in the
/// body's frame: the view segments' nodes leave it out, as they leave out
/// the planet's own shadow, so that they go where the light is.
#[derive(Clone, Copy, Debug)]
struct Umbra {
    /// metres
    apex: Vec3,
    /// unit vector from the star through the occluder toward the apex
    axis: Vec3,
    /// cos^2 of the cone's half-angle
    cos_sq: f32,
    /// metres from the occluder's centre to the apex
    length: f32,
}

impl Umbra {
    /// The umbra of the sphere `occluder` under the star, or none where the
    /// star is no larger than it.
    fn new(star_centre: DVec3, star_radius: f64, occluder: &Occluder) -> Option<Self> {
        let from_star = occluder.centre - star_centre;
        let distance = from_star.length();
        let shrink = star_radius - occluder.radius;
        if !(shrink > 0.0 && distance > star_radius + occluder.radius) {
            return None;
        }
        let axis = from_star / distance;
        let length = distance * occluder.radius / shrink;
        let sin = shrink / distance;
        Some(Self {
            apex: (occluder.centre + axis * length).as_vec3(),
            axis: axis.as_vec3(),
            cos_sq: (1.0 - sin * sin) as f32,
            length: length as f32,
        })
    }

    /// Where each lane's line `from + t direction` runs inside the cone
    /// between the occluder and the apex: `[lo, hi]`, empty when lo >= hi.
    #[inline(always)]
    fn crossing<const N: usize>(
        &self,
        from: &Lanes3<N>,
        direction: &Lanes3<N>,
    ) -> (Lanes<N>, Lanes<N>) {
        let axis = Lanes3::splat(self.axis);
        let q = from.sub(Lanes3::splat(self.apex));
        let (qu, wu) = (q.dot(axis), direction.dot(axis));
        // Inside the double cone where a t^2 + 2 b t + c <= 0.
        let a = -(wu * wu) + self.cos_sq;
        let b = q.dot(*direction) * self.cos_sq - qu * wu;
        let c = q.dot(q) * self.cos_sq - qu * qu;
        let disc = b * b - a * c;
        let root = disc.max(Lanes::splat(0.0)).sqrt();
        let tiny = |x: Lanes<N>, floor: f32| {
            Lanes::select(x.abs().lt(Lanes::splat(floor)), Lanes::splat(floor), x)
        };
        let safe_a = tiny(a, 1e-12);
        let (r1, r2) = ((-b - root) / safe_a, (-b + root) / safe_a);
        let (t_minus, t_plus) = (r1.min(r2), r1.max(r2));
        // On the umbra's nappe: -length < (q + t w) . axis < 0.
        let inverse_wu = Lanes::splat(1.0) / tiny(wu, 1e-20);
        let (s1, s2) = (-qu * inverse_wu, (-qu - self.length) * inverse_wu);
        let (s_lo, s_hi) = (s1.min(s2), s1.max(s2));
        each_pair(|i| {
            if disc.0[i] <= 0.0 || a.0[i].abs() < 1e-12 {
                return (0.0, 0.0);
            }
            if a.0[i] > 0.0 {
                (t_minus.0[i].max(s_lo.0[i]), t_plus.0[i].min(s_hi.0[i]))
            } else {
                // Outside the roots, where the nappe's bounds keep one side.
                let before = (s_lo.0[i], t_minus.0[i].min(s_hi.0[i]));
                let after = (t_plus.0[i].max(s_lo.0[i]), s_hi.0[i]);
                if before.1 - before.0 >= after.1 - after.0 {
                    before
                } else {
                    after
                }
            }
        })
    }
}

/// Two lanes from one per-lane function.
#[inline(always)]
fn each_pair<const N: usize>(f: impl Fn(usize) -> (f32, f32)) -> (Lanes<N>, Lanes<N>) {
    let (mut a, mut b) = ([0.0; N], [0.0; N]);
    for i in 0..N {
        (a[i], b[i]) = f(i);
    }
    (Lanes(a), Lanes(b))
}

impl Shade {
    pub fn new(occlusion: &Occlusion) -> Self {
        let finite = occlusion.star_centre.is_finite() && occlusion.star_radius.is_finite();
        let umbra = occlusion
            .occluders
            .first()
            .filter(|o| finite && o.centre.is_finite() && o.radius.is_finite())
            .and_then(|o| Umbra::new(occlusion.star_centre, occlusion.star_radius, o));
        Self {
            umbra,
            star: occlusion.star_centre.as_vec3(),
            star_radius: occlusion.star_radius.max(0.0) as f32,
            occluders: occlusion
                .occluders
                .iter()
                .filter(|o| {
                    finite && o.centre.is_finite() && o.radius.is_finite() && o.radius > 0.0
                })
                .map(|o| {
                    (
                        o.centre.as_vec3(),
                        o.radius as f32,
                        (o.radius * o.radius) as f32,
                    )
                })
                .collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.occluders.is_empty()
    }

    /// Where each lane's line `from + t direction` runs through the first
    /// occluder's umbra, `[lo, hi]`; none without an umbra.
    #[inline(always)]
    pub fn umbra_crossing<const N: usize>(
        &self,
        from: &Lanes3<N>,
        direction: &Lanes3<N>,
    ) -> Option<(Lanes<N>, Lanes<N>)> {
        self.umbra.map(|u| u.crossing(from, direction))
    }

    /// The share of the star seen from each lane's `point` (metres, body
    /// frame), in [0, 1].
    #[inline(always)]
    pub fn visible<const N: usize, S: Instructions>(&self, point: &Lanes3<N>) -> Lanes<N> {
        let one = Lanes::splat(1.0);
        let to_star = Lanes3::splat(self.star).sub(*point);
        let star_distance_sq = to_star.dot(to_star);
        let inverse_star = one / star_distance_sq.sqrt();
        let star_direction = to_star.scale(inverse_star);
        let sin_star = (inverse_star * self.star_radius).min(one);
        let cos_star = (-(sin_star * sin_star) + 1.0).sqrt();
        // the star's radius in the plane, 2 tan(a / 2)
        let star = sin_star * 2.0 / (cos_star + 1.0);
        let mut hidden = Lanes::splat(0.0);
        for &(centre, radius, radius_sq) in &self.occluders {
            let to_occluder = Lanes3::splat(centre).sub(*point);
            let distance_sq = to_occluder.dot(to_occluder);
            let inside = distance_sq.le(Lanes::splat(radius_sq));
            let inverse = one / distance_sq.sqrt();
            let sin_b = (inverse * radius).min(one);
            let cos_b = (-(sin_b * sin_b) + 1.0).max(Lanes::splat(0.0)).sqrt();
            // the angle between the occluder and the star, by its sine and
            // cosine, which keep their digits where it is small; of unit
            // vectors, as the products of metres overflow f32 at Saturn
            let toward = to_occluder.scale(inverse);
            let cos_c = toward.dot(star_direction);
            let sin_c = length(cross(toward, star_direction));
            // the disc's near and far edges along its azimuth, in the plane
            let near =
                half_angle_tangent(sin_c * cos_b - cos_c * sin_b, cos_c * cos_b + sin_c * sin_b);
            let far =
                half_angle_tangent(sin_c * cos_b + cos_c * sin_b, cos_c * cos_b - sin_c * sin_b);
            // In front of the star, and reaching onto its disc.
            let touches: Mask<N> = each(|i| {
                distance_sq.0[i] < star_distance_sq.0[i]
                    && cos_c.0[i] > 0.0
                    && near.0[i] < star.0[i]
            });
            if any(&touches) {
                let share = disc_share(star, near, far);
                hidden = hidden + Lanes::select(touches, share, Lanes::splat(0.0));
            }
            hidden = Lanes::select(inside, one, hidden);
        }
        (-hidden + 1.0).max(Lanes::splat(0.0))
    }
}

/// 2 tan(x / 2) from sin x and cos x: the stereographic radius of a point x
/// from the centre; large but finite toward the antipode.
#[inline(always)]
fn half_angle_tangent<const N: usize>(sin: Lanes<N>, cos: Lanes<N>) -> Lanes<N> {
    sin * 2.0 / (cos + 1.0).max(Lanes::splat(1e-30))
}

/// The share of a disc of radius `star` at the origin that a disc reaching
/// from `near` to `far` along one axis covers (`far >= |near|`).
#[inline(always)]
fn disc_share<const N: usize>(star: Lanes<N>, near: Lanes<N>, far: Lanes<N>) -> Lanes<N> {
    let zero = Lanes::splat(0.0);
    let star_sq = star * star;
    let sum = near + far;
    let distance = sum * 0.5;
    let radius = (far - near) * 0.5;
    // The chord through the two crossings, at `to_chord` from the star's
    // centre and `distance - to_chord` from the occluder's: (d^2 - rho^2 +
    // R^2) / 2d, with d^2 - rho^2 = near far.
    let to_chord = (near * far + star_sq) / sum.max(Lanes::splat(1e-30));
    let half_chord = (star_sq - to_chord * to_chord).max(zero).sqrt();
    let to_chord_of_occluder = distance - to_chord;
    let star_side = segment_share(
        atan2_upper(half_chord, to_chord),
        half_chord * to_chord / star_sq.max(Lanes::splat(1e-37)),
    );
    let occluder_side = segment_share(
        atan2_upper(half_chord, to_chord_of_occluder),
        half_chord * to_chord_of_occluder / (radius * radius).max(Lanes::splat(1e-37)),
    );
    let ratio = radius / star;
    let lens = (star_side + ratio * ratio * occluder_side) * std::f32::consts::FRAC_1_PI;
    // Whole: inside the occluder; an annulus: the occluder inside the star.
    let whole = near.le(-star);
    let annulus = each(|i| far.0[i] <= star.0[i]);
    let share = Lanes::select(annulus, ratio * ratio, lens);
    Lanes::select(whole, Lanes::splat(1.0), share).clamp(0.0, 1.0)
}

/// The area of a circle's segment cut off by a chord that subtends 2 theta
/// at the centre, over the radius squared: theta - sin theta cos theta,
/// by its series where the difference would cancel; `sin_cos` is
/// sin theta cos theta.
#[inline(always)]
fn segment_share<const N: usize>(theta: Lanes<N>, sin_cos: Lanes<N>) -> Lanes<N> {
    let t2 = theta * theta;
    // (2/3) t^3 - (2/15) t^5 + (4/315) t^7 - (2/2835) t^9
    let series =
        theta * t2 * (((t2 * (-2.0 / 2835.0) + 4.0 / 315.0) * t2 - 2.0 / 15.0) * t2 + 2.0 / 3.0);
    let direct = theta - sin_cos;
    let small: Mask<N> = each(|i| theta.0[i] < 0.4);
    Lanes::select(small, series, direct)
}

/// atan2(y, x) for y >= 0, in [0, pi], to 2e-8 relative: Abramowitz and
/// Stegun's 4.4.49 on [0, 1], folded out by the octant.
#[inline(always)]
fn atan2_upper<const N: usize>(y: Lanes<N>, x: Lanes<N>) -> Lanes<N> {
    let ax = x.abs();
    let steep = each(|i| y.0[i] > ax.0[i]);
    let num = Lanes::select(steep, ax, y);
    let den = Lanes::select(steep, y, ax).max(Lanes::splat(1e-30));
    let z = num / den;
    let z2 = z * z;
    let poly = ((((((z2 * -0.004_054_058 + 0.021_861_23) * z2 - 0.055_909_886) * z2
        + 0.096_420_04)
        * z2
        - 0.139_085_34)
        * z2
        + 0.199_465_36)
        * z2
        - 0.333_298_56)
        * z2
        + 0.999_999_33;
    let base = z * poly;
    let octant = Lanes::select(steep, -base + std::f32::consts::FRAC_PI_2, base);
    let behind = each(|i| x.0[i] < 0.0);
    Lanes::select(behind, -octant + std::f32::consts::PI, octant)
}

#[inline(always)]
fn cross<const N: usize>(a: Lanes3<N>, b: Lanes3<N>) -> Lanes3<N> {
    Lanes3 {
        x: a.y * b.z - a.z * b.y,
        y: a.z * b.x - a.x * b.z,
        z: a.x * b.y - a.y * b.x,
    }
}

#[inline(always)]
fn length<const N: usize>(v: Lanes3<N>) -> Lanes<N> {
    v.dot(v).sqrt()
}
