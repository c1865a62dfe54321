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
}

impl Shade {
    pub fn new(occlusion: &Occlusion) -> Self {
        let finite = occlusion.star_centre.is_finite() && occlusion.star_radius.is_finite();
        Self {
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
