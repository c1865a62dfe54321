//! The broad phase: which spheres could hide part of a star from any point
//! of a body, by a cone test in f64 world space.

use glam::DVec3;

use super::Occluder;

/// Whether `occluder` can hide part of the star (centre, radius: world
/// metres) from some point of the sphere `target`: whether the target
/// reaches into the occluder's penumbral cone, the cone tangent to both
/// spheres with its apex between them. Conservative: a sphere that touches
/// the cone only on the star's side of the occluder passes too.
pub fn may_shadow(
    target: Occluder,
    occluder: Occluder,
    star_centre: DVec3,
    star_radius: f64,
) -> bool {
    let axis = occluder.centre - star_centre;
    let separation = axis.length();
    let combined = occluder.radius + star_radius.max(0.0);
    if separation.is_nan()
        || separation <= combined
        || !target.centre.is_finite()
        || !target.radius.is_finite()
    {
        // Overlapping spheres, or input that says nothing: let the exact
        // test decide.
        return separation.is_finite();
    }
    let axis = axis / separation;
    let from_occluder = target.centre - occluder.centre;
    // Wholly on the star's side of the occluder: the occluder is behind it.
    if from_occluder.dot(axis) < -(target.radius + occluder.radius) {
        return false;
    }
    let sin_half = combined / separation;
    let cos_half = (1.0 - sin_half * sin_half).sqrt();
    let apex = occluder.centre - axis * (separation * occluder.radius / combined);
    let from_apex = target.centre - apex;
    let along = from_apex.dot(axis);
    let across = (from_apex - along * axis).length();
    // Signed distance from the cone's surface, negative inside.
    across * cos_half - along * sin_half < target.radius
}

/// The spheres of `others` that may hide part of the star from the sphere
/// `target`, in their order: what the vertex colours of the target need
/// to test at every node. Spheres that are the target itself (the same
/// centre) are left out.
pub fn shadow_candidates(
    target: Occluder,
    star_centre: DVec3,
    star_radius: f64,
    others: impl IntoIterator<Item = Occluder>,
) -> Vec<Occluder> {
    others
        .into_iter()
        .filter(|o| o.centre != target.centre)
        .filter(|&o| may_shadow(target, o, star_centre, star_radius))
        .collect()
}
