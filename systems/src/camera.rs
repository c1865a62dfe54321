//! The camera: where it is, how the user moves it, and what it can see.

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Vec2};

use crate::body::{Orientation, Radius, Spin, WorldPosition};
use crate::clock::Clock;
use crate::system::SolarSystem;
use crate::timings::Timings;

/// The closest the camera may come to a surface, metres.
pub const MIN_ALTITUDE_M: f64 = 2.0;

/// The camera as the renderer sees it.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// World position, metres.
    pub position: DVec3,
    /// Camera space (x right, y up, looking down -z) to world axes.
    pub orientation: DQuat,
    /// Vertical field of view, radians.
    pub fov_y_rad: f64,
    /// The body the camera is attached to, if any.
    pub focus: Option<Entity>,
    /// Exposure `k`: the tone map shows radiance `L` as PBR Neutral of `k L`.
    pub exposure: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            position: DVec3::new(0.0, 0.0, 1e7),
            orientation: DQuat::IDENTITY,
            fov_y_rad: 50f64.to_radians(),
            focus: None,
            exposure: 2.0,
        }
    }
}

impl Camera {
    /// Unit view direction, world axes.
    pub fn forward(&self) -> DVec3 {
        self.orientation * DVec3::NEG_Z
    }
}

/// Where the camera should be; `update_camera` turns this into [`Camera`]
/// every frame, after the orbits have moved the bodies.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub enum CameraRig {
    /// Relative to a body, so the camera moves with it.
    Body(BodyView),
    /// A place in world space, moved by free flight.
    Absolute {
        position_m: DVec3,
        orientation: DQuat,
    },
    /// On the way to a body view.
    Flight(Flight),
}

impl Default for CameraRig {
    fn default() -> Self {
        CameraRig::Absolute {
            position_m: DVec3::new(0.0, 0.0, 1e7),
            orientation: DQuat::IDENTITY,
        }
    }
}

/// A camera place relative to a body's centre, in the body's tilted frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyView {
    pub body: Entity,
    /// Height above the surface, metres (at least [`MIN_ALTITUDE_M`]).
    pub altitude_m: f64,
    /// Latitude, radians, positive toward the body's north pole.
    pub latitude_rad: f64,
    /// Longitude, radians, eastward.
    pub longitude_rad: f64,
    /// View direction from local north toward east, radians.
    pub heading_rad: f64,
    /// View direction above the local horizontal, radians; -pi/2 looks at
    /// the body's centre.
    pub pitch_rad: f64,
    /// Whether latitude and longitude turn with the body's spin (standing on
    /// the ground) or stay fixed against the stars (in orbit).
    pub rotates_with_body: bool,
}

impl BodyView {
    /// Looking straight down at `body` from `altitude_m`.
    pub fn orbit(body: Entity, altitude_m: f64) -> Self {
        Self {
            body,
            altitude_m,
            latitude_rad: 0.0,
            longitude_rad: 0.0,
            heading_rad: 0.0,
            pitch_rad: -std::f64::consts::FRAC_PI_2,
            rotates_with_body: false,
        }
    }

    /// World position (metres) and orientation for a body at `centre` with
    /// radius `radius_m` and frame `frame` (body frame to world axes).
    pub fn place(&self, centre: DVec3, radius_m: f64, frame: DQuat) -> (DVec3, DQuat) {
        let (up, east) = local_axes(self.latitude_rad, self.longitude_rad);
        let (up, east) = (frame * up, frame * east);
        let north = up.cross(east);
        let (sin_head, cos_head) = self.heading_rad.sin_cos();
        let (sin_pitch, cos_pitch) = self.pitch_rad.sin_cos();
        let horizontal = north * cos_head + east * sin_head;
        let forward = horizontal * cos_pitch + up * sin_pitch;
        // The camera's up is the local up tilted with the pitch, which stays
        // well defined even looking straight down.
        let camera_up = up * cos_pitch - horizontal * sin_pitch;
        let position = centre + up * (radius_m + self.altitude_m.max(MIN_ALTITUDE_M));
        (position, look_rotation(forward, camera_up))
    }
}

/// Local up and east at a latitude and longitude (radians) of a body frame
/// whose pole is +y, with longitude 0 at +z and east toward +x.
pub fn local_axes(latitude_rad: f64, longitude_rad: f64) -> (DVec3, DVec3) {
    let (sin_lat, cos_lat) = latitude_rad.sin_cos();
    let (sin_lon, cos_lon) = longitude_rad.sin_cos();
    (
        DVec3::new(cos_lat * sin_lon, sin_lat, cos_lat * cos_lon),
        DVec3::new(cos_lon, 0.0, -sin_lon),
    )
}

/// Rotation taking camera space (looking down -z, y up) to one looking
/// along `forward` with `up` as near to its y axis as possible.
pub fn look_rotation(forward: DVec3, up: DVec3) -> DQuat {
    let back = -forward.normalize();
    let right = up
        .cross(back)
        .try_normalize()
        .unwrap_or_else(|| back.any_orthonormal_vector());
    let true_up = back.cross(right);
    DQuat::from_mat3(&glam::DMat3::from_cols(right, true_up, back)).normalize()
}

/// The size of the view in pixels, which decides what counts as too small
/// to see and what is off screen.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Viewport {
    pub width_px: u32,
    pub height_px: u32,
}

impl Default for Viewport {
    fn default() -> Self {
        Self {
            width_px: 1280,
            height_px: 720,
        }
    }
}

impl Viewport {
    pub fn aspect(&self) -> f64 {
        self.width_px.max(1) as f64 / self.height_px.max(1) as f64
    }
}

/// What the user did to the camera since the previous frame; the app fills
/// it from window events and `apply_camera_input` consumes it.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraInput {
    /// Mouse drag, pixels (x right, y down).
    pub drag_px: Vec2,
    /// Scroll, in wheel steps; positive zooms in.
    pub zoom_steps: f32,
    /// A number key: fly to the body at this index of
    /// [`SolarSystem::bodies`].
    pub focus_index: Option<usize>,
    /// Free-flight keys held, each in [-1, 1]: x right, y up, z forward.
    pub fly: DVec3,
}

/// Radians of orbit or of looking round per pixel of drag.
pub const DRAG_RAD_PER_PX: f64 = 0.005;
/// Fraction of the altitude one wheel step moves.
pub const ZOOM_PER_STEP: f64 = 0.15;
/// Free-flight speed in altitudes per second: the ground approaches in about
/// a second whatever the height.
const FLY_ALTITUDES_PER_S: f64 = 1.0;

/// Turns the frame's input into changes of the camera rig. In orbit, drag
/// orbits the focus body; on the ground and in free flight it looks round.
/// The wheel zooms in proportion to the altitude, number keys fly to
/// bodies, and the free-flight keys move an absolute camera at a speed
/// proportional to its altitude above the nearest body.
pub fn apply_camera_input(
    mut input: ResMut<CameraInput>,
    mut rig: ResMut<CameraRig>,
    camera: Res<Camera>,
    clock: Res<Clock>,
    system: Res<SolarSystem>,
    bodies: Query<(Entity, &WorldPosition, &Radius, &Orientation, Option<&Spin>)>,
    mut timings: ResMut<Timings>,
) {
    let start = std::time::Instant::now();
    let taken = std::mem::take(&mut *input);
    let drag = taken.drag_px.as_dvec2() * DRAG_RAD_PER_PX;
    if let Some(&body) = taken.focus_index.and_then(|i| system.bodies.get(i))
        && let Ok((_, centre, radius, orientation, spin)) = bodies.get(body)
    {
        let to = BodyView::orbit(body, 2.0 * radius.0);
        let (end, _) = to.place(centre.0, radius.0, view_frame(&to, orientation, spin));
        let obstacles: Vec<Obstacle> = bodies
            .iter()
            .map(|(body, centre, radius, ..)| Obstacle {
                body,
                centre: centre.0,
                radius_m: radius.0,
            })
            .collect();
        if let Some(flight) = Flight::new(&camera, to, end, &obstacles) {
            *rig = CameraRig::Flight(flight);
        }
    }
    match &mut *rig {
        CameraRig::Body(view) => {
            if view.rotates_with_body {
                view.heading_rad += drag.x;
                view.pitch_rad = (view.pitch_rad + drag.y).clamp(-1.55, 1.55);
            } else {
                view.longitude_rad -= drag.x;
                view.latitude_rad = (view.latitude_rad + drag.y).clamp(-1.55, 1.55);
            }
            if taken.zoom_steps != 0.0 {
                let factor = (1.0 - ZOOM_PER_STEP).powf(taken.zoom_steps as f64);
                let radius = bodies.get(view.body).map_or(1.0, |(_, _, r, ..)| r.0);
                view.altitude_m = (view.altitude_m * factor).clamp(MIN_ALTITUDE_M, 1e4 * radius);
            }
        }
        CameraRig::Absolute {
            position_m,
            orientation,
        } => {
            let yaw = DQuat::from_axis_angle(*orientation * DVec3::Y, -drag.x);
            let pitch = DQuat::from_axis_angle(*orientation * DVec3::X, -drag.y);
            *orientation = (yaw * pitch * *orientation).normalize();
            let altitude = bodies
                .iter()
                .map(|(_, centre, radius, ..)| (centre.0 - *position_m).length() - radius.0)
                .fold(f64::INFINITY, f64::min)
                .max(MIN_ALTITUDE_M);
            let step = altitude * FLY_ALTITUDES_PER_S * clock.real_delta_s.max(0.0);
            let local = DVec3::new(taken.fly.x, taken.fly.y, -taken.fly.z).clamp_length_max(1.0);
            *position_m += *orientation * local * step;
        }
        CameraRig::Flight(_) => {}
    }
    timings.record("apply_camera_input", start);
}

/// Places the camera from its rig, following the focus body, and moves
/// flights along by the frame's real time.
pub fn update_camera(
    mut rig: ResMut<CameraRig>,
    mut camera: ResMut<Camera>,
    clock: Res<Clock>,
    bodies: Query<(&WorldPosition, &Radius, &Orientation, Option<&Spin>)>,
    mut timings: ResMut<Timings>,
) {
    let start = std::time::Instant::now();
    let place = |view: &BodyView| {
        let (centre, radius, orientation, spin) = bodies.get(view.body).ok()?;
        let (p, q) = view.place(centre.0, radius.0, view_frame(view, orientation, spin));
        Some((p, q, centre.0))
    };
    let mut arrived = None;
    let (position, orientation, focus) = match &mut *rig {
        CameraRig::Absolute {
            position_m,
            orientation,
        } => (*position_m, *orientation, camera.focus),
        CameraRig::Body(view) => match place(view) {
            Some((p, q, _)) => (p, q, Some(view.body)),
            None => (camera.position, camera.orientation, None),
        },
        CameraRig::Flight(flight) => match place(&flight.to) {
            Some((end, end_orientation, centre)) => {
                flight.elapsed_s += clock.real_delta_s.max(0.0);
                // A body left that is gone leaves nothing to fly from.
                let from_centre = bodies.get(flight.from_body).map(|(c, ..)| c.0);
                if flight.elapsed_s >= flight.duration_s || from_centre.is_err() {
                    arrived = Some(flight.to);
                }
                let (p, q) = match from_centre {
                    Ok(from_centre) => flight.at(from_centre, centre, end, end_orientation),
                    Err(_) => (end, end_orientation),
                };
                (p, q, Some(flight.to.body))
            }
            None => (camera.position, camera.orientation, None),
        },
    };
    if let Some(view) = arrived {
        *rig = CameraRig::Body(view);
    }
    let next = Camera {
        position,
        orientation,
        focus,
        ..*camera
    };
    camera.set_if_neq(next);
    timings.record("update_camera", start);
}

/// The frame a body view's latitude and longitude are measured in.
fn view_frame(view: &BodyView, orientation: &Orientation, spin: Option<&Spin>) -> DQuat {
    if view.rotates_with_body {
        orientation.0
    } else {
        // Tilted with the body but not spinning.
        DQuat::from_rotation_x(spin.map_or(0.0, |s| s.axial_tilt_rad))
    }
}

/// A body as a flight sees it when it starts: where it is and how big.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    pub body: Entity,
    /// World metres.
    pub centre: DVec3,
    pub radius_m: f64,
}

/// A flight from wherever the camera is to a body view, as Celestia's
/// go-to flies: away from the body it leaves with a speed proportional to
/// the distance from it, and into the target likewise. It has two legs
/// that meet halfway between the bodies, each a spiral about its body whose
/// distance from it changes geometrically, so neither leg comes nearer its
/// body than its end does. Progress is eased in and out along the legs'
/// length in log-polar terms, in nepers: a factor of e in distance or a
/// radian round the body. A camera that starts nearer the target than
/// halfway flies the second leg alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flight {
    pub to: BodyView,
    /// The body the flight leaves: the one whose surface was nearest the
    /// camera when it began, or the target for a single leg.
    pub from_body: Entity,
    /// Camera minus `from_body`'s centre when the flight began, world
    /// metres; the flight leaves the body as it moves.
    from_offset: DVec3,
    /// Where the legs meet, from the midpoint between the two bodies'
    /// centres, world metres: zero unless a third body lies in the way.
    detour: DVec3,
    from_orientation: DQuat,
    /// Real seconds flown so far.
    pub elapsed_s: f64,
    /// Real seconds the whole flight takes.
    pub duration_s: f64,
}

/// Real seconds of the shortest flight, and of each factor of ten in the
/// legs' length beyond it.
const MIN_FLIGHT_S: f64 = 1.5;
const FLIGHT_S_PER_DECADE: f64 = 0.25;
/// Real seconds of the longest flight.
pub const MAX_FLIGHT_S: f64 = 6.0;

/// Points along a new flight checked against the bodies' spheres.
const ROUTE_SAMPLES: usize = 256;
/// Tries at moving the legs' meeting point round bodies in the way.
const DETOUR_TRIES: usize = 8;

impl Flight {
    /// A flight from `camera` to `to`, whose final camera position is `end`
    /// (world metres), round `bodies` as they are now. `None` when `to`'s
    /// body is not among them.
    pub fn new(camera: &Camera, to: BodyView, end: DVec3, bodies: &[Obstacle]) -> Option<Self> {
        let target = bodies.iter().find(|b| b.body == to.body)?;
        let nearest = bodies
            .iter()
            .min_by(|a, b| {
                let altitude = |o: &Obstacle| (camera.position - o.centre).length() - o.radius_m;
                altitude(a).total_cmp(&altitude(b))
            })
            .unwrap_or(target);
        // A camera past halfway is already in the target's leg.
        let halfway = 0.5 * (target.centre - nearest.centre).length();
        let from = if (camera.position - nearest.centre).length() < halfway {
            nearest
        } else {
            target
        };
        let mut flight = Self {
            to,
            from_body: from.body,
            from_offset: camera.position - from.centre,
            detour: DVec3::ZERO,
            from_orientation: camera.orientation,
            elapsed_s: 0.0,
            duration_s: 0.0,
        };
        // A single leg has no meeting point to move.
        let tries = if from.body == to.body {
            0
        } else {
            DETOUR_TRIES
        };
        for _ in 0..tries {
            let legs = flight.legs(from.centre, target.centre, end);
            let others = bodies
                .iter()
                .filter(|b| b.body != from.body && b.body != to.body);
            let Some((blocker, point)) = first_blocked(&legs, others) else {
                break;
            };
            flight.detour += detour_round(blocker, point, from.centre, target.centre);
        }
        let legs = flight.legs(from.centre, target.centre, end);
        let decades = (legs[0].length() + legs[1].length()) / std::f64::consts::LN_10;
        flight.duration_s = (MIN_FLIGHT_S + FLIGHT_S_PER_DECADE * decades).min(MAX_FLIGHT_S);
        Some(flight)
    }

    /// Position and orientation along the way, for the body left at
    /// `from_centre`, the target at `centre` and a final pose `end`,
    /// `end_orientation` (world metres).
    pub fn at(
        &self,
        from_centre: DVec3,
        centre: DVec3,
        end: DVec3,
        end_orientation: DQuat,
    ) -> (DVec3, DQuat) {
        let t = (self.elapsed_s / self.duration_s.max(1e-9)).clamp(0.0, 1.0);
        let eased = smoothstep(t);
        let orientation = self
            .from_orientation
            .slerp(end_orientation, eased)
            .normalize();
        let legs = self.legs(from_centre, centre, end);
        let (first, second) = (legs[0].length(), legs[1].length());
        let along = eased * (first + second);
        let position = if along < first {
            legs[0].at(along / first)
        } else if second > 0.0 {
            legs[1].at((along - first) / second)
        } else {
            end
        };
        (position, orientation)
    }

    /// The flight's legs for the bodies where they are now: from the start
    /// to the meeting point about the body left, then on to `end` about the
    /// target. A single-leg flight's first leg has no length.
    fn legs(&self, from_centre: DVec3, centre: DVec3, end: DVec3) -> [Leg; 2] {
        let start = from_centre + self.from_offset;
        if self.from_body == self.to.body {
            let still = Leg {
                centre,
                from: start,
                to: start,
            };
            return [still, Leg::new(centre, start, end)];
        }
        let meeting = 0.5 * (from_centre + centre) + self.detour;
        [
            Leg::new(from_centre, start, meeting),
            Leg::new(centre, meeting, end),
        ]
    }
}

/// One leg of a flight: about `centre`, from one point to another (world
/// metres), its distance from the centre changing geometrically.
#[derive(Clone, Copy, Debug)]
struct Leg {
    centre: DVec3,
    from: DVec3,
    to: DVec3,
}

impl Leg {
    fn new(centre: DVec3, from: DVec3, to: DVec3) -> Self {
        Self { centre, from, to }
    }

    /// Distances from the centre at the ends, metres, at least a metre.
    fn radii(&self) -> (f64, f64) {
        (
            (self.from - self.centre).length().max(1.0),
            (self.to - self.centre).length().max(1.0),
        )
    }

    /// Length in nepers: the log of the ratio of the distances and the
    /// angle turned round the centre, in quadrature.
    fn length(&self) -> f64 {
        let (r0, r1) = self.radii();
        let angle = (self.from - self.centre).angle_between(self.to - self.centre);
        (r1 / r0)
            .ln()
            .hypot(if angle.is_finite() { angle } else { 0.0 })
    }

    /// The point a fraction `s` in [0, 1] of the way; the turn round the
    /// centre eases in and out, so that legs meet without a kink.
    fn at(&self, s: f64) -> DVec3 {
        let (r0, r1) = self.radii();
        let radius = r0 * (r1 / r0).powf(s);
        let direction = slerp_direction(
            (self.from - self.centre) / r0,
            (self.to - self.centre) / r1,
            smoothstep(s),
        );
        self.centre + direction * radius
    }
}

fn smoothstep(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

/// The first of `others` that the legs pass through, by straight steps
/// between points along them, with the point of the step nearest its
/// centre. The legs' own bodies are not among them: each leg keeps
/// outside its body by construction.
fn first_blocked<'a>(
    legs: &[Leg; 2],
    others: impl Iterator<Item = &'a Obstacle> + Clone,
) -> Option<(&'a Obstacle, DVec3)> {
    let (first, second) = (legs[0].length(), legs[1].length());
    let point = |i: usize| {
        let along = i as f64 / ROUTE_SAMPLES as f64 * (first + second);
        if along < first {
            legs[0].at(along / first)
        } else {
            legs[1].at(((along - first) / second.max(1e-12)).min(1.0))
        }
    };
    (0..ROUTE_SAMPLES).find_map(|i| {
        let (a, b) = (point(i), point(i + 1));
        others.clone().find_map(|body| {
            let nearest = nearest_on_segment(body.centre, a, b);
            ((nearest - body.centre).length() < body.radius_m).then_some((body, nearest))
        })
    })
}

/// The point of the segment from `a` to `b` nearest `p`.
fn nearest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    let step = b - a;
    let t = ((p - a).dot(step) / step.length_squared()).clamp(0.0, 1.0);
    if t.is_finite() { a + step * t } else { a }
}

/// How far to move the legs' meeting point, sideways to the line between
/// the two bodies at `from` and `to`, for the way to clear `blocker` where
/// it passed through it at `point`. Each leg runs nearly straight from its
/// body to the meeting point, so a shift there moves the way at the blocker
/// by the blocker's share of the way from the nearer body.
fn detour_round(blocker: &Obstacle, point: DVec3, from: DVec3, to: DVec3) -> DVec3 {
    let axis = (to - from).normalize_or(DVec3::X);
    let half = 0.5 * (to - from).length();
    let away = point - blocker.centre;
    let sideways = (away - axis * away.dot(axis))
        .try_normalize()
        .unwrap_or_else(|| axis.any_orthonormal_vector());
    let near = (blocker.centre - from)
        .length()
        .min((blocker.centre - to).length())
        .max(blocker.radius_m);
    sideways * 2.0 * blocker.radius_m * (half / near).max(1.0)
}

/// Spherical interpolation between unit vectors.
fn slerp_direction(a: DVec3, b: DVec3, s: f64) -> DVec3 {
    let rotation = DQuat::from_rotation_arc(a.normalize_or(DVec3::Z), b.normalize_or(DVec3::Z));
    (DQuat::IDENTITY.slerp(rotation, s) * a).normalize_or(b)
}

/// Every body as a flight sees it now.
fn obstacles(world: &mut World) -> Vec<Obstacle> {
    world
        .query::<(Entity, &WorldPosition, &Radius)>()
        .iter(world)
        .map(|(body, centre, radius)| Obstacle {
            body,
            centre: centre.0,
            radius_m: radius.0,
        })
        .collect()
}

/// Starts a flight of the camera to `to`; does nothing if its body is gone.
pub fn fly_to(world: &mut World, to: BodyView) {
    if let Some(flight) = plan_flight(world, to) {
        world.insert_resource(CameraRig::Flight(flight));
    }
}

/// The flight [`fly_to`] would start now, without starting it, so that a
/// caller can learn how long it takes; `None` if `to`'s body is gone.
pub fn plan_flight(world: &mut World, to: BodyView) -> Option<Flight> {
    let centre = world.get::<WorldPosition>(to.body)?.0;
    let radius = world.get::<Radius>(to.body).map_or(1.0, |r| r.0);
    let orientation = world
        .get::<Orientation>(to.body)
        .copied()
        .unwrap_or_default();
    let spin = world.get::<Spin>(to.body).copied();
    let (end, _) = to.place(centre, radius, view_frame(&to, &orientation, spin.as_ref()));
    let camera = *world.resource::<Camera>();
    let bodies = obstacles(world);
    Flight::new(&camera, to, end, &bodies)
}

/// Whether a sphere of `radius_m` at `centre` (world metres) can be seen:
/// inside the view frustum and at least `min_pixels` across.
pub fn sphere_visible(
    camera: &Camera,
    viewport: &Viewport,
    centre: DVec3,
    radius_m: f64,
    min_pixels: f64,
) -> bool {
    let offset = centre - camera.position;
    let distance = offset.length();
    if distance <= radius_m {
        return true;
    }
    let local = camera.orientation.inverse() * offset;
    let tan_y = (camera.fov_y_rad * 0.5).tan();
    let tan_x = tan_y * viewport.aspect();
    let depth = -local.z;
    // Distance from the sphere's centre to each side plane of the frustum,
    // positive inside; the sphere is off screen when it is wholly outside
    // one of them.
    let planes = [
        DVec3::new(-1.0, 0.0, -tan_x),
        DVec3::new(1.0, 0.0, -tan_x),
        DVec3::new(0.0, -1.0, -tan_y),
        DVec3::new(0.0, 1.0, -tan_y),
    ];
    let inside = planes
        .iter()
        .all(|n| local.dot(*n) / n.length() > -radius_m)
        && depth > -radius_m;
    if !inside {
        return false;
    }
    let angular_diameter = 2.0 * (radius_m / distance).asin();
    let pixels = angular_diameter / camera.fov_y_rad * viewport.height_px as f64;
    pixels >= min_pixels
}
