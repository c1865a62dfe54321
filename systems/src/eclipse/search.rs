//! Searching time for eclipses: every body placed at any moment from its
//! orbit, and a scan forward from a moment for the times when another
//! body's penumbra reaches a focus body.
//!
//! Each star and occluder is scanned on its own by conservative
//! advancement: the focus's distance from the occluder's penumbral cone,
//! divided by a bound on how fast that distance can change, is a step that
//! cannot pass over any part of an eclipse. Contacts are then refined by
//! bisection, and greatest eclipse by a golden-section search for the moment
//! the shadow axis passes closest to the focus's centre.

use std::fmt;

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3};

use super::angle_between;
use crate::body::{Orientation, Radius, Spin};
use crate::camera::local_axes;
use crate::orbit::{Orbit, OrbitChain};
use crate::progress::Progress;
use crate::system::SolarSystem;

/// The shortest step a scan takes, seconds: an eclipse whose contacts are
/// closer together than this may be missed, which only a penumbra that
/// grazes the focus allows.
const MIN_STEP_S: f64 = 1.0;

/// Contacts and greatest eclipse are refined to this, seconds.
const TIME_TOLERANCE_S: f64 = 1e-3;

/// How far all scans advance together before the search checks whether it
/// has found enough, seconds.
const CHUNK_S: f64 = 30.0 * 86_400.0;

/// How far ahead the app's searches look, seconds: a Saturn year (29.4
/// years) and a little more, so that Titan's eclipse seasons, which come
/// only at Saturn's equinoxes, are always in reach.
pub const SEARCH_SPAN_S: f64 = 30.0 * 365.25 * 86_400.0;

/// How long a scan waits while an occluder overlaps its star, which casts
/// no shadow to bound, seconds.
const OVERLAP_STEP_S: f64 = 3_600.0;

/// Every body's place and frame at any time, read once from the world's
/// orbits and spins.
#[derive(Clone, Debug, Default)]
pub struct Ephemeris {
    chain: OrbitChain,
    /// Radius of each body in the chain's order, metres.
    radii: Vec<f64>,
    is_star: Vec<bool>,
    /// Each body's frame: its spin, or the orientation it keeps without one.
    frames: Vec<BodyFrame>,
    /// Each body's greatest speed relative to its parent, metres per second.
    speeds: Vec<f64>,
}

#[derive(Clone, Copy, Debug)]
enum BodyFrame {
    Spinning(Spin),
    Fixed(DQuat),
}

impl Ephemeris {
    /// The bodies of the world's [`SolarSystem`] as they are now: a later
    /// change to an orbit or a spin needs a new ephemeris.
    pub fn from_world(world: &World) -> Self {
        let Some(system) = world.get_resource::<SolarSystem>() else {
            return Self::default();
        };
        let chain = OrbitChain::new(&system.orbit_order, |body| {
            world.get::<Orbit>(body).copied()
        });
        let bodies = &chain.bodies;
        let radii = bodies
            .iter()
            .map(|&b| world.get::<Radius>(b).map_or(0.0, |r| r.0))
            .collect();
        let is_star = bodies.iter().map(|b| system.stars.contains(b)).collect();
        let frames = bodies
            .iter()
            .map(|&b| match world.get::<Spin>(b) {
                Some(&spin) => BodyFrame::Spinning(spin),
                None => {
                    BodyFrame::Fixed(world.get::<Orientation>(b).copied().unwrap_or_default().0)
                }
            })
            .collect();
        let speeds = (0..bodies.len())
            .map(|i| {
                chain
                    .link(i)
                    .map_or(0.0, |(_, orbit)| orbit.max_speed_m_per_s())
            })
            .collect();
        Self {
            chain,
            radii,
            is_star,
            frames,
            speeds,
        }
    }

    /// The bodies, parents before their children.
    pub fn bodies(&self) -> &[Entity] {
        &self.chain.bodies
    }

    /// Every body's centre at `time_s` seconds since the epoch, world
    /// metres, in the order of [`Ephemeris::bodies`].
    pub fn positions_at(&self, time_s: f64, positions: &mut Vec<DVec3>) {
        self.chain.positions_at(time_s, positions);
    }

    /// `body`'s centre at `time_s`, world metres, if it is one of the bodies.
    pub fn position_at(&self, body: Entity, time_s: f64) -> Option<DVec3> {
        let index = self.index(body)?;
        let mut positions = Vec::with_capacity(self.radii.len());
        self.positions_at(time_s, &mut positions);
        Some(positions[index])
    }

    fn index(&self, body: Entity) -> Option<usize> {
        self.chain.bodies.iter().position(|&b| b == body)
    }

    /// Body frame to world axes of the body at `index` at `time_s`.
    fn frame_at(&self, index: usize, time_s: f64) -> DQuat {
        match self.frames[index] {
            BodyFrame::Spinning(spin) => spin.orientation_at(time_s),
            BodyFrame::Fixed(orientation) => orientation,
        }
    }

    /// A bound on the speed of the body at `a` relative to the body at `b`,
    /// metres per second: the greatest orbital speeds along the chains of
    /// parents from each up to the first they share.
    fn relative_speed_bound(&self, a: usize, b: usize) -> f64 {
        let (up_a, up_b) = (self.ancestry(a), self.ancestry(b));
        let own = |chain: &[usize], other: &[usize]| -> f64 {
            chain
                .iter()
                .filter(|i| !other.contains(i))
                .map(|&i| self.speeds[i])
                .sum()
        };
        own(&up_a, &up_b) + own(&up_b, &up_a)
    }

    /// The body at `index` and its parents, nearest first.
    fn ancestry(&self, index: usize) -> Vec<usize> {
        let mut chain = vec![index];
        let mut current = index;
        while let Some((Some(parent), _)) = self.chain.link(current) {
            chain.push(parent);
            current = parent;
        }
        chain
    }
}

/// How much of the star the occluder covers where the eclipse is best seen
/// from the focus's surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EclipseKind {
    /// The occluder covers part of the star.
    Partial,
    /// The occluder's disc lies wholly inside the star's (the antumbra
    /// reaches the surface); a transit of a small body reads as one.
    Annular,
    /// The occluder hides the whole star (the umbra reaches the surface).
    Total,
}

impl EclipseKind {
    pub fn name(self) -> &'static str {
        match self {
            EclipseKind::Partial => "partial",
            EclipseKind::Annular => "annular",
            EclipseKind::Total => "total",
        }
    }
}

impl fmt::Display for EclipseKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where on the focus to stand at greatest eclipse: inside the occluder's
/// shadow of the kind the eclipse is (umbra, antumbra or penumbra), halfway
/// in from its edge toward the shadow axis, or under the star where that
/// shadow covers the point under it, or at the edge of the disc the body
/// turns to the star (the star on the horizon) where halfway lies beyond. On a central eclipse with a small
/// shadow this is near where the axis meets the ground; where a shadow
/// wider than the body covers it, the star stands overhead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundPoint {
    /// Latitude and longitude in the body's own turning frame at greatest
    /// eclipse, radians, as a landed `BodyView` takes them.
    pub latitude_rad: f64,
    pub longitude_rad: f64,
    /// The star's direction seen from there, radians: from local north
    /// toward east, and above the horizon; the heading and pitch of a view
    /// that faces it.
    pub star_heading_rad: f64,
    pub star_elevation_rad: f64,
    /// Whether the shadow axis meets the ground (a central eclipse), or
    /// passes beside the body.
    pub central: bool,
}

/// One eclipse of a star by another body, seen from the focus.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EclipseEvent {
    pub star: Entity,
    pub occluder: Entity,
    /// As seen at greatest eclipse from the ground nearest the shadow axis,
    /// the ground that sees the most of the occluder: where the axis meets
    /// the ground, or the edge of the disc the body turns to the star.
    pub kind: EclipseKind,
    /// When the occluder's penumbra first touches the focus's sphere and
    /// last leaves it, seconds since the epoch (as `Clock::time_s`). One
    /// still under way at the end of the search window ends there.
    pub start_s: f64,
    pub end_s: f64,
    /// When the shadow axis, the line from the star's centre through the
    /// occluder's, passes closest to the focus's centre.
    pub greatest_s: f64,
    /// The eclipse magnitude at greatest eclipse, seen from the same ground
    /// as the kind, in NASA's convention: for a partial eclipse the fraction of
    /// the star's diameter covered (along the line through both discs'
    /// centres), in [0, 1); for an annular or total one the ratio of the
    /// occluder's apparent diameter to the star's.
    pub magnitude: f64,
    pub ground: GroundPoint,
    /// Unit vector from the focus's centre toward the star at greatest
    /// eclipse, world axes.
    pub star_direction: DVec3,
}

/// The first `count` eclipses seen from `focus` that begin after `from_s`
/// and no later than `span_s` seconds after it, in the order they begin:
/// for each star and each other body that is not a star, the times when
/// that body's penumbra touches the focus's sphere. An eclipse under way at
/// `from_s` is not among them. A focus that is not one of the ephemeris's
/// bodies sees none.
pub fn find_eclipses(
    ephemeris: &Ephemeris,
    focus: Entity,
    from_s: f64,
    span_s: f64,
    count: usize,
) -> Vec<EclipseEvent> {
    find_eclipses_with_progress(ephemeris, focus, from_s, span_s, count, &Progress::new())
        .unwrap_or_default()
}

/// [`find_eclipses`], saying on `progress` how much of the span it has
/// searched (it may stop early, once it has found `count`); `None` if
/// cancelled on `progress` before it finished.
pub fn find_eclipses_with_progress(
    ephemeris: &Ephemeris,
    focus: Entity,
    from_s: f64,
    span_s: f64,
    count: usize,
    progress: &Progress,
) -> Option<Vec<EclipseEvent>> {
    let found = scan_for_eclipses(ephemeris, focus, from_s, span_s, count, progress);
    progress.finish();
    (!progress.is_cancelled()).then_some(found)
}

fn scan_for_eclipses(
    ephemeris: &Ephemeris,
    focus: Entity,
    from_s: f64,
    span_s: f64,
    count: usize,
    progress: &Progress,
) -> Vec<EclipseEvent> {
    let Some(focus) = ephemeris.index(focus) else {
        return Vec::new();
    };
    if count == 0 || !from_s.is_finite() || !(span_s > 0.0 && span_s.is_finite()) {
        return Vec::new();
    }
    let limit_s = from_s + span_s;
    let bodies = 0..ephemeris.radii.len();
    let stars = bodies
        .clone()
        .filter(|&s| ephemeris.is_star[s] && s != focus);
    let mut scans: Vec<Scan> = stars
        .flat_map(|star| {
            bodies
                .clone()
                .filter(|&o| !ephemeris.is_star[o] && o != focus)
                .map(move |occluder| (star, occluder))
        })
        .map(|(star, occluder)| Scan::new(ephemeris, star, occluder, focus, from_s, limit_s))
        .collect();
    let mut events = Vec::new();
    let mut reached_s = from_s;
    while reached_s < limit_s {
        let chunk_from_s = reached_s;
        reached_s = (reached_s + CHUNK_S).min(limit_s);
        let chunk = progress.part(
            (chunk_from_s - from_s) / span_s,
            (reached_s - from_s) / span_s,
        );
        let scans_done = chunk.steps(scans.len());
        for scan in &mut scans {
            if progress.is_cancelled() {
                return events;
            }
            scan.run_until(reached_s, &mut events);
            scans_done.tick();
        }
        // Every eclipse that begins before `reached_s` is known now.
        if events.iter().filter(|e| e.start_s < reached_s).count() >= count {
            break;
        }
    }
    events.retain(|e| e.start_s <= limit_s);
    events.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    events.truncate(count);
    events
}

/// The star, occluder and focus spheres at one moment, world metres.
#[derive(Clone, Copy, Debug)]
struct Shadow {
    star: DVec3,
    star_radius: f64,
    occluder: DVec3,
    occluder_radius: f64,
    focus: DVec3,
    focus_radius: f64,
}

/// How far the focus is from an occluder's penumbra, and what bounds how
/// fast that can change.
#[derive(Clone, Copy, Debug)]
struct Gap {
    /// Metres from the focus's sphere to the penumbra beyond the occluder,
    /// negative inside it; infinite while the occluder overlaps its star.
    distance_m: f64,
    /// From the penumbral cone's apex to the focus's centre, metres.
    apex_distance_m: f64,
    /// From the star's centre to the occluder's, metres.
    separation_m: f64,
}

impl Shadow {
    /// The kind and magnitude of the eclipse seen from `point`.
    fn seen_from(&self, point: DVec3) -> (EclipseKind, f64) {
        let (to_star, to_occluder) = (self.star - point, self.occluder - point);
        let angular_radius = |r: f64, d: DVec3| (r / d.length()).clamp(0.0, 1.0).asin();
        let star_angle = angular_radius(self.star_radius, to_star);
        let occluder_angle = angular_radius(self.occluder_radius, to_occluder);
        let apart = angle_between(to_star, to_occluder);
        if apart <= occluder_angle - star_angle {
            (EclipseKind::Total, occluder_angle / star_angle)
        } else if apart <= star_angle - occluder_angle {
            (EclipseKind::Annular, occluder_angle / star_angle)
        } else {
            let covered = (star_angle + occluder_angle - apart) / (2.0 * star_angle);
            (EclipseKind::Partial, covered.clamp(0.0, 1.0))
        }
    }

    /// The penumbra is the cone tangent to both spheres with its apex
    /// between them; the focus is in it when its sphere reaches inside that
    /// cone without lying wholly on the star's side of the occluder.
    fn gap(&self) -> Gap {
        let axis = self.occluder - self.star;
        let separation_m = axis.length();
        let combined = self.star_radius + self.occluder_radius;
        if !separation_m.is_finite() || separation_m <= combined {
            return Gap {
                distance_m: f64::INFINITY,
                apex_distance_m: 0.0,
                separation_m,
            };
        }
        let axis = axis / separation_m;
        let sin_half = combined / separation_m;
        let cos_half = (1.0 - sin_half * sin_half).sqrt();
        let apex = self.occluder - axis * (separation_m * self.occluder_radius / combined);
        let from_apex = self.focus - apex;
        let along = from_apex.dot(axis);
        let across = (from_apex - along * axis).length();
        let outside_cone = across * cos_half - along * sin_half - self.focus_radius;
        let before_occluder =
            -(self.focus - self.occluder).dot(axis) - self.focus_radius - self.occluder_radius;
        Gap {
            distance_m: outside_cone.max(before_occluder),
            apex_distance_m: from_apex.length(),
            separation_m,
        }
    }

    /// Unit vector along the shadow axis, from the star away through the
    /// occluder.
    fn axis(&self) -> DVec3 {
        (self.occluder - self.star).normalize_or(DVec3::X)
    }

    /// From the focus's centre to the shadow axis on the occluder's far
    /// side, metres: what greatest eclipse makes least.
    fn axis_distance_m(&self) -> f64 {
        let axis = self.axis();
        let offset = self.focus - self.occluder;
        let along = offset.dot(axis).max(0.0);
        (offset - along * axis).length()
    }
}

/// One star and one occluder scanned forward for the focus.
struct Scan<'a> {
    ephemeris: &'a Ephemeris,
    star: usize,
    occluder: usize,
    focus: usize,
    /// Bounds on the focus's speed relative to the occluder and the
    /// occluder's relative to the star, metres per second.
    focus_speed: f64,
    axis_speed: f64,
    /// Scanned up to here, seconds; the focus is outside the penumbra then.
    time_s: f64,
    /// The end of the search window, seconds.
    limit_s: f64,
    positions: Vec<DVec3>,
}

impl<'a> Scan<'a> {
    /// A scan from `from_s`, past any eclipse already under way then.
    fn new(
        ephemeris: &'a Ephemeris,
        star: usize,
        occluder: usize,
        focus: usize,
        from_s: f64,
        limit_s: f64,
    ) -> Self {
        let mut scan = Self {
            ephemeris,
            star,
            occluder,
            focus,
            focus_speed: ephemeris.relative_speed_bound(focus, occluder),
            axis_speed: ephemeris.relative_speed_bound(occluder, star),
            time_s: from_s,
            limit_s,
            positions: Vec::with_capacity(ephemeris.radii.len()),
        };
        if scan.gap_at(from_s).distance_m <= 0.0 {
            scan.time_s = scan.leave(from_s).1;
        }
        scan
    }

    fn shadow_at(&mut self, time_s: f64) -> Shadow {
        self.ephemeris.positions_at(time_s, &mut self.positions);
        let radii = &self.ephemeris.radii;
        Shadow {
            star: self.positions[self.star],
            star_radius: radii[self.star],
            occluder: self.positions[self.occluder],
            occluder_radius: radii[self.occluder],
            focus: self.positions[self.focus],
            focus_radius: radii[self.focus],
        }
    }

    fn gap_at(&mut self, time_s: f64) -> Gap {
        self.shadow_at(time_s).gap()
    }

    /// Scans on to `until_s`, adding every eclipse that begins before it.
    fn run_until(&mut self, until_s: f64, events: &mut Vec<EclipseEvent>) {
        while self.time_s < until_s {
            let gap = self.gap_at(self.time_s);
            let next_s = (self.time_s + self.safe_step(&gap)).min(until_s);
            if self.gap_at(next_s).distance_m > 0.0 {
                self.time_s = next_s;
                continue;
            }
            let start_s = self.contact(self.time_s, next_s).0;
            let (end_s, outside_s) = self.leave(next_s);
            events.push(self.describe(start_s, end_s));
            self.time_s = outside_s;
        }
    }

    /// From a moment inside the penumbra, the contact that ends it and the
    /// first moment found outside (both the window's end if it lasts that
    /// long), seconds.
    fn leave(&mut self, inside_s: f64) -> (f64, f64) {
        let mut time_s = inside_s;
        while time_s < self.limit_s {
            let gap = self.gap_at(time_s);
            let next_s = (time_s + self.safe_step(&gap)).min(self.limit_s);
            if self.gap_at(next_s).distance_m > 0.0 {
                let (outside_s, inside_s) = self.contact(next_s, time_s);
                return (0.5 * (outside_s + inside_s), outside_s);
            }
            time_s = next_s;
        }
        (self.limit_s, self.limit_s)
    }

    /// Bisects between a moment `outside_s` the penumbra and one `inside_s`
    /// it, in either order, down to [`TIME_TOLERANCE_S`]: the contact's
    /// middle, and the bracket's outside end.
    fn contact(&mut self, mut outside_s: f64, mut inside_s: f64) -> (f64, f64) {
        for _ in 0..64 {
            if (inside_s - outside_s).abs() <= TIME_TOLERANCE_S {
                break;
            }
            let middle_s = 0.5 * (outside_s + inside_s);
            if self.gap_at(middle_s).distance_m > 0.0 {
                outside_s = middle_s;
            } else {
                inside_s = middle_s;
            }
        }
        (0.5 * (outside_s + inside_s), outside_s)
    }

    /// Seconds the scan may step from a moment with `gap` without the
    /// focus crossing the penumbra's edge: the gap over a bound on how fast
    /// it can change. The bound adds the focus's speed past the cone's apex
    /// to the cone's turning, widening and sliding as the occluder moves
    /// against the star, each taken at the worst the step allows.
    fn safe_step(&self, gap: &Gap) -> f64 {
        let combined = self.ephemeris.radii[self.star] + self.ephemeris.radii[self.occluder];
        let slack = gap.separation_m - combined;
        if !gap.distance_m.is_finite() || slack.is_nan() || slack <= 0.0 {
            return OVERLAP_STEP_S;
        }
        let (focus_speed, axis_speed) = (self.focus_speed, self.axis_speed);
        // Within the step the star and occluder close by at most half the
        // room they have, so that the cone stays a cone.
        let longest_s = if axis_speed > 0.0 {
            0.5 * slack / axis_speed
        } else {
            f64::INFINITY
        };
        let apex_share = self.ephemeris.radii[self.occluder] / combined;
        let rate = |step_s: f64| {
            let separation = gap.separation_m - axis_speed * step_s;
            let sin_half = combined / separation;
            let tan_half = sin_half / (1.0 - sin_half * sin_half).sqrt();
            let reach = gap.apex_distance_m + (focus_speed + axis_speed) * step_s;
            focus_speed
                + axis_speed * apex_share
                + axis_speed * reach / separation * (1.0 + tan_half)
        };
        // The rate grows with the step, so a step from the rate at a longer
        // one is safe.
        let distance = gap.distance_m.abs();
        let first_s = (distance / rate(0.0)).min(longest_s);
        (distance / rate(first_s)).min(longest_s).max(MIN_STEP_S)
    }

    /// The eclipse between its contacts: greatest eclipse, and what is
    /// seen then from the ground point.
    fn describe(&mut self, start_s: f64, end_s: f64) -> EclipseEvent {
        let greatest_s = self.greatest(start_s, end_s);
        let shadow = self.shadow_at(greatest_s);
        let axis = shadow.axis();
        let offset = shadow.focus - shadow.occluder;
        let along = offset.dot(axis);
        let beside = offset - along * axis;
        let miss = beside.length();
        let radius = shadow.focus_radius;
        // The ground nearest the axis sees the most of the occluder: where
        // the axis enters the focus's sphere, or the sphere's point nearest
        // it.
        let central = miss < radius && along > 0.0;
        let toward_axis = -beside / miss.max(f64::MIN_POSITIVE);
        let deepest = if central {
            shadow.occluder + axis * (along - (radius * radius - miss * miss).sqrt())
        } else {
            shadow.focus + toward_axis * radius
        };
        let (kind, magnitude) = shadow.seen_from(deepest);
        // The shadow of that kind reaches `reach` from the axis at the
        // focus's distance behind the occluder (in small angles); the
        // ground point stands halfway into it, or under the star where the
        // shadow covers that.
        let separation = (shadow.occluder - shadow.star).length();
        let umbra = shadow.occluder_radius
            - along * (shadow.star_radius - shadow.occluder_radius) / separation;
        let reach = match kind {
            EclipseKind::Total => umbra,
            EclipseKind::Annular => -umbra,
            EclipseKind::Partial => {
                shadow.occluder_radius
                    + along * (shadow.star_radius + shadow.occluder_radius) / separation
            }
        };
        let off_centre = (miss - 0.5 * reach.max(0.0)).clamp(0.0, radius);
        let ground = shadow.focus + toward_axis * off_centre
            - axis * (radius * radius - off_centre * off_centre).sqrt();
        let to_star = shadow.star - ground;
        let body_from_world = self.ephemeris.frame_at(self.focus, greatest_s).inverse();
        let up = (body_from_world * (ground - shadow.focus)).normalize_or(DVec3::Y);
        let latitude_rad = up.y.clamp(-1.0, 1.0).asin();
        let longitude_rad = up.x.atan2(up.z);
        let (up, east) = local_axes(latitude_rad, longitude_rad);
        let north = up.cross(east);
        let star_local = (body_from_world * to_star).normalize_or(up);
        EclipseEvent {
            star: self.ephemeris.chain.bodies[self.star],
            occluder: self.ephemeris.chain.bodies[self.occluder],
            kind,
            start_s,
            greatest_s,
            end_s,
            magnitude,
            ground: GroundPoint {
                latitude_rad,
                longitude_rad,
                star_heading_rad: star_local.dot(east).atan2(star_local.dot(north)),
                star_elevation_rad: star_local.dot(up).clamp(-1.0, 1.0).asin(),
                central,
            },
            star_direction: (shadow.star - shadow.focus).normalize_or(DVec3::Y),
        }
    }

    /// The moment between `start_s` and `end_s` when the shadow axis passes
    /// closest to the focus's centre, by golden-section search.
    fn greatest(&mut self, start_s: f64, end_s: f64) -> f64 {
        let shrink = 0.5 * (5f64.sqrt() - 1.0);
        let (mut low, mut high) = (start_s, end_s);
        let mut left = high - shrink * (high - low);
        let mut right = low + shrink * (high - low);
        let mut at_left = self.shadow_at(left).axis_distance_m();
        let mut at_right = self.shadow_at(right).axis_distance_m();
        for _ in 0..128 {
            if high - low <= TIME_TOLERANCE_S {
                break;
            }
            if at_left <= at_right {
                high = right;
                (right, at_right) = (left, at_left);
                left = high - shrink * (high - low);
                at_left = self.shadow_at(left).axis_distance_m();
            } else {
                low = left;
                (left, at_left) = (right, at_right);
                right = low + shrink * (high - low);
                at_right = self.shadow_at(right).axis_distance_m();
            }
        }
        0.5 * (low + high)
    }
}
