//! Eclipses: how much of a star's disc the spheres of other bodies hide from
//! a point, and which bodies could hide it at all.
//!
//! The star is a uniformly bright disc on the sky. One occluder's share of it
//! is the overlap of two spherical caps, exact in closed form: the caps'
//! sectors minus twice the spherical excess of the triangle of their centres
//! and a crossing point (Gauss-Bonnet), with every angle taken through
//! half-angle formulas so that discs a few microradians wide keep their
//! digits.

mod candidates;
mod search;

pub use candidates::{may_shadow, shadow_candidates};
pub use search::{
    EclipseEvent, EclipseKind, Ephemeris, GroundPoint, SEARCH_SPAN_S, find_eclipses,
    find_eclipses_with_progress,
};

use glam::DVec3;

/// A sphere that can hide a star: a planet or moon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Occluder {
    /// world metres
    pub centre: DVec3,
    /// metres
    pub radius: f64,
}

/// Strips across the star's disc where two occluders overlap on it; their
/// union is then measured strip by strip, to about 1e-4 of the disc.
const UNION_STRIPS: usize = 96;

/// Fraction in [0, 1] of a uniformly bright star (a sphere: centre, radius in world metres) that is seen from
/// `point` past the given spheres: the visible share of the solid angle of the star's disc.
///
/// Exact for occluders whose discs do not overlap each other on the star;
/// where two do, their union is measured across the disc to about 1e-4. A
/// point inside an occluder sees nothing, a point inside the star sees all
/// of it, and a star of no radius is a point, seen or not. Non-finite input
/// gives 1 (nothing known to be in the way), or ignores the occluder that
/// carries it.
pub fn visible_fraction(
    point: DVec3,
    star_centre: DVec3,
    star_radius: f64,
    occluders: &[Occluder],
) -> f64 {
    let to_star = star_centre - point;
    let star_distance = to_star.length();
    if !to_star.is_finite() || !star_radius.is_finite() || star_distance <= star_radius {
        return 1.0;
    }
    let star_angle = (star_radius.max(0.0) / star_distance).asin();
    let mut discs = Vec::with_capacity(occluders.len());
    for occluder in occluders {
        let to_occluder = occluder.centre - point;
        let distance = to_occluder.length();
        if !to_occluder.is_finite() || !occluder.radius.is_finite() || occluder.radius <= 0.0 {
            continue;
        }
        if distance <= occluder.radius {
            return 0.0;
        }
        // A sphere beyond the star is behind it.
        if distance >= star_distance {
            continue;
        }
        let disc = Disc {
            radius: (occluder.radius / distance).asin(),
            from_star: angle_between(to_occluder, to_star),
            direction: to_occluder / distance,
        };
        if disc.from_star < star_angle + disc.radius {
            discs.push(disc);
        }
    }
    if star_angle == 0.0 {
        // A point star is hidden by any disc it is inside.
        return if discs.iter().any(|d| d.from_star < d.radius) {
            0.0
        } else {
            1.0
        };
    }
    let overlapping = discs.iter().enumerate().any(|(i, a)| {
        discs[i + 1..]
            .iter()
            .any(|b| angle_between(a.direction, b.direction) < a.radius + b.radius)
    });
    let hidden = if overlapping {
        hidden_by_union(to_star / star_distance, star_angle, &discs)
    } else {
        discs
            .iter()
            .map(|d| hidden_share(star_angle, d.radius, d.from_star))
            .sum()
    };
    (1.0 - hidden).clamp(0.0, 1.0)
}

/// An occluder as a disc on the sky: angles in radians.
#[derive(Clone, Copy, Debug)]
struct Disc {
    /// angular radius
    radius: f64,
    /// angle from the star's centre to the disc's
    from_star: f64,
    /// unit vector toward the disc's centre
    direction: DVec3,
}

/// The angle between two vectors, radians, accurate at every size (atan2 of
/// the cross and dot products, where acos of the dot loses small angles).
fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// The share of a star's cap of angular radius `a` that a cap of angular
/// radius `b` hides when their centres are `c` apart (radians, each radius
/// under a quarter turn).
pub(crate) fn hidden_share(a: f64, b: f64, c: f64) -> f64 {
    if c >= a + b {
        return 0.0;
    }
    if c <= b - a {
        return 1.0;
    }
    let cap = |radius: f64| (0.5 * radius).sin().powi(2);
    if c <= a - b {
        // an annulus: the occluder's whole disc is on the star
        return cap(b) / cap(a);
    }
    // The triangle of the two centres and a crossing point has sides a, b, c.
    let s = 0.5 * (a + b + c);
    let (sa, sb, sc) = ((s - a).max(0.0), (s - b).max(0.0), (s - c).max(0.0));
    // L'Huilier's theorem for the spherical excess, and the half-angle
    // formulas for the angles at the star's centre (opposite b) and the
    // occluder's (opposite a).
    let half_tan = |x: f64| (0.5 * x).tan();
    let excess = 4.0
        * (half_tan(s) * half_tan(sa) * half_tan(sb) * half_tan(sc))
            .sqrt()
            .atan();
    let angle_at = |opposite: f64, other: f64| {
        2.0 * (sc.sin() * other.sin())
            .sqrt()
            .atan2((s.sin() * opposite.sin()).sqrt())
    };
    let at_star = angle_at(sb, sa);
    let at_occluder = angle_at(sa, sb);
    // Gauss-Bonnet: each arc's turning, 2 alpha (1 - cos r), less the
    // corners' share, twice the excess; over the star's 4 pi sin^2(a/2).
    let lens = 4.0 * (at_star * cap(a) + at_occluder * cap(b)) - 2.0 * excess;
    (lens / (4.0 * std::f64::consts::PI * cap(a))).clamp(0.0, 1.0)
}

/// The share of the star (unit vector `axis`, angular radius `star_angle`)
/// that the union of `discs` hides: across the disc in strips, each strip's
/// covered length the union of the discs' chords, in the stereographic
/// plane round the star, where every cap is a circle.
fn hidden_by_union(axis: DVec3, star_angle: f64, discs: &[Disc]) -> f64 {
    let (across, up) = axis.any_orthonormal_pair();
    let project = |direction: DVec3, angle: f64| {
        // stereographic radius 2 tan(theta / 2), along the direction's azimuth
        let azimuth = DVec3::new(direction.dot(across), direction.dot(up), 0.0);
        let azimuth = azimuth.normalize_or(DVec3::X);
        2.0 * (0.5 * angle).tan() * azimuth
    };
    let circles: Vec<(DVec3, f64)> = discs
        .iter()
        .map(|d| {
            let near = project(d.direction, d.from_star - d.radius);
            let far = project(d.direction, d.from_star + d.radius);
            let centre = 0.5 * (near + far);
            let along = (far - near).length();
            (centre, 0.5 * along)
        })
        .collect();
    let star = 2.0 * (0.5 * star_angle).tan();
    // y = R sin t spreads the strips where the chords' ends move fastest.
    let step = std::f64::consts::PI / UNION_STRIPS as f64;
    let mut covered = 0.0;
    let mut intervals = Vec::with_capacity(circles.len());
    for k in 0..UNION_STRIPS {
        let t = -0.5 * std::f64::consts::PI + (k as f64 + 0.5) * step;
        let y = star * t.sin();
        let half = star * t.cos();
        intervals.clear();
        for &(centre, radius) in &circles {
            let dy = y - centre.y;
            if dy.abs() < radius {
                let w = (radius * radius - dy * dy).sqrt();
                let (lo, hi) = ((centre.x - w).max(-half), (centre.x + w).min(half));
                if lo < hi {
                    intervals.push((lo, hi));
                }
            }
        }
        covered += union_length(&mut intervals) * star * t.cos() * step;
    }
    covered / (std::f64::consts::PI * star * star)
}

/// The total length of the union of intervals `(lo, hi)`.
fn union_length(intervals: &mut [(f64, f64)]) -> f64 {
    intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut total = 0.0;
    let mut reach = f64::NEG_INFINITY;
    for &(lo, hi) in intervals.iter() {
        let start = lo.max(reach);
        if hi > start {
            total += hi - start;
        }
        reach = reach.max(hi);
    }
    total
}
