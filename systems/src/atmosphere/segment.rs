//! The view segments of a batch of vertices, and their cuts: where each
//! line crosses the top of the atmosphere and the ground, the opaque chord
//! that hides a vertex behind the planet, the planet's shadow cylinder and
//! the perigee. The cuts split the lit part of a segment into stretches
//! along which the height is monotonic, which [`super::nodes`] turns into
//! pieces with nodes.
//!
//! Everything here is `#[inline(always)]`, so that it is compiled inside
//! the batch code's target-feature functions.

use glam::Vec3;

use super::instructions::Instructions;
use super::lanes::{Lanes, Lanes3, Mask, each};
use super::table::{Height, Lengths, OpticalDepthTable};

/// The view lines of N vertices, parametrised by t metres from the vertex
/// toward the camera, and the direction in which they are looked up.
pub(super) struct Line<const N: usize> {
    /// squared radius at t = 0, m^2
    vertex2: Lanes<N>,
    /// the vertex's position along the unit direction to the camera, metres
    pub along: Lanes<N>,
    /// +1 where the lookups run toward the camera, -1 where toward the vertex
    pub sign: Lanes<N>,
    /// Rayleigh, Mie and ozone optical lengths from the camera end to the
    /// top in the lookup direction, metres
    pub camera_lengths: Lengths<N>,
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
    pub fn radius_at(&self, t: Lanes<N>) -> Lanes<N> {
        (self.vertex2 + t * (self.along * 2.0 + t))
            .max(Lanes::splat(0.0))
            .sqrt()
    }

    /// Rayleigh, Mie and ozone optical lengths (metres) from t, at
    /// `height`, to the top in the lookup direction.
    #[inline(always)]
    pub fn lengths<S: Instructions>(
        &self,
        table: &OpticalDepthTable,
        t: Lanes<N>,
        height: &Height<N>,
    ) -> Lengths<N> {
        let mu = self.sign * (self.along + t) * height.inverse_radius;
        table.lookup_lengths::<N, S>(height, mu)
    }

    /// [`Self::lengths`] from t, at radius `r` metres.
    #[inline(always)]
    pub fn lengths_at<S: Instructions>(
        &self,
        table: &OpticalDepthTable,
        t: Lanes<N>,
        r: Lanes<N>,
    ) -> Lengths<N> {
        self.lengths::<S>(table, t, &table.height_lanes(r))
    }
}

/// The view segments of N vertices: the part of each line between the
/// vertex and the camera that lies in the atmosphere.
pub(super) struct Segment<const N: usize> {
    pub line: Line<N>,
    /// unit vector from the vertex toward the camera
    pub direction: Lanes3<N>,
    /// metres from the vertex: the start of the segment, at the vertex or
    /// where the line enters the top sphere or leaves an opaque chord
    pub t_vertex: Lanes<N>,
    /// metres from the vertex: the end of the segment, at the camera or
    /// where the line leaves the top sphere
    pub t_camera: Lanes<N>,
    /// where the segment runs through an opaque chord of the planet: it
    /// starts where it leaves the ground, and the vertex is hidden
    pub hidden: Mask<N>,
    /// where the segment has any length in the atmosphere
    pub inside: Mask<N>,
}

/// Where a segment is cut, as t metres from the vertex, each clamped to the
/// segment: the perigee, and the shadow's gap in the lit part (both ends at
/// the camera end where there is no shadow).
#[derive(Clone, Copy)]
pub(super) struct Cuts<const N: usize> {
    pub perigee: Lanes<N>,
    pub gap_lo: Lanes<N>,
    pub gap_hi: Lanes<N>,
}

/// A lit stretch of a segment, `[from, to]` in t metres from the vertex
/// (empty where `to <= from`), along which the height is monotonic.
#[derive(Clone, Copy)]
pub(super) struct Stretch<const N: usize> {
    pub from: Lanes<N>,
    pub to: Lanes<N>,
    /// whether the low end is `to`
    pub low_at_to: bool,
    /// the camera's optical depths (the mean of RGB) at `from` and at `to`
    pub depths: [Lanes<N>; 2],
    /// the light's optical depths (the mean of RGB) at `from` and at `to`
    pub light: [Lanes<N>; 2],
}

impl<const N: usize> Segment<N> {
    /// The segments from `vertex` (metres, body frame) to `camera`, through
    /// a shell of `planet_radius` and `top_radius` metres, cut where the
    /// ground is longer than `opaque_chord` metres (see
    /// [`OPAQUE_DEPTH`](super::scatter::OPAQUE_DEPTH)). Not `valid` (a
    /// non-finite camera), no segment is inside. The line is looked up
    /// toward the camera until [`Self::look_toward_higher_end`].
    #[inline(always)]
    pub fn new(
        vertex: &Lanes3<N>,
        camera: Vec3,
        [planet_radius, top_radius]: [f32; 2],
        opaque_chord: f32,
        valid: bool,
    ) -> Self {
        let to_camera = Lanes3::splat(camera).sub(*vertex);
        let distance = to_camera.dot(to_camera).sqrt();
        let direction =
            to_camera.scale(Lanes::splat(1.0) / distance.max(Lanes::splat(f32::MIN_POSITIVE)));
        let line = Line {
            vertex2: vertex.dot(*vertex),
            along: vertex.dot(direction),
            sign: Lanes::splat(1.0),
            camera_lengths: [Lanes::splat(0.0); 3],
        };

        // Part of the segment inside the top sphere.
        let (disc, top_near, top_far) = line.crossings(top_radius);
        let t_camera = top_far.min(distance);
        let (ground_disc, t_in, t_out) = line.crossings(planet_radius);
        let chord = t_out.min(t_camera) - t_in.max(Lanes::splat(0.0));
        // Masks join with `&` and `|`: LLVM keeps the short circuits of `&&`
        // and `||` as a branch a lane.
        let hidden: Mask<N> =
            each(|i| valid & (ground_disc.0[i] > 0.0) & (chord.0[i] > opaque_chord));
        let t_vertex = Lanes::select(hidden, t_out.min(t_camera), top_near.max(Lanes::splat(0.0)));
        let inside: Mask<N> = each(|i| {
            valid & (distance.0[i] > 0.0) & (disc.0[i] > 0.0) & (t_camera.0[i] > t_vertex.0[i])
        });
        Self {
            line,
            direction,
            t_vertex,
            t_camera,
            hidden,
            inside,
        }
    }

    /// Turns the line's lookups toward the higher end of the segment, so
    /// that the line runs on to the top without meeting the planet (a
    /// camera in space counts as higher), and looks up the camera end.
    /// Returns the optical lengths from the vertex end.
    #[inline(always)]
    pub fn look_toward_higher_end<S: Instructions>(
        &mut self,
        table: &OpticalDepthTable,
        camera_in_space: bool,
    ) -> Lengths<N> {
        let line = &mut self.line;
        let r_camera_end = line.radius_at(self.t_camera);
        let r_vertex_end = line.radius_at(self.t_vertex);
        let toward_camera: Mask<N> =
            each(|i| camera_in_space | (r_camera_end.0[i] > r_vertex_end.0[i]));
        line.sign = Lanes::select(toward_camera, Lanes::splat(1.0), Lanes::splat(-1.0));
        // From where a camera in space enters, the line runs out of the
        // atmosphere at once: nothing to look up.
        if !camera_in_space {
            line.camera_lengths = line.lengths_at::<S>(table, self.t_camera, r_camera_end);
        }
        line.lengths_at::<S>(table, self.t_vertex, r_vertex_end)
    }

    /// Where the segment is in the planet's shadow, for the unit vector
    /// `light` toward the light: the points of the line inside the shadow
    /// cylinder of `planet_radius` metres on the side away from the light,
    /// `[lo, hi]` in t metres, clamped to the segment and empty where `lo >=
    /// hi`.
    #[inline(always)]
    fn shadow(
        &self,
        vertex: &Lanes3<N>,
        light: Lanes3<N>,
        planet_radius: f32,
    ) -> (Lanes<N>, Lanes<N>) {
        let Line { vertex2, along, .. } = self.line;
        let p = vertex.dot(light);
        let q = self.direction.dot(light);
        let a = -(q * q) + 1.0;
        let b = along - p * q;
        let c = vertex2 - p * p - planet_radius * planet_radius;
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
        (
            cyl_lo.max(half_lo).max(self.t_vertex),
            cyl_hi.min(half_hi).min(self.t_camera),
        )
    }

    /// The segment's cuts (see [`Cuts`]), for the unit vector `light`
    /// toward the light and a planet of `planet_radius` metres.
    #[inline(always)]
    pub fn cuts(&self, vertex: &Lanes3<N>, light: Lanes3<N>, planet_radius: f32) -> Cuts<N> {
        let (shadow_lo, shadow_hi) = self.shadow(vertex, light, planet_radius);
        let has_shadow = shadow_lo.lt(shadow_hi);
        Cuts {
            gap_lo: Lanes::select(has_shadow, shadow_lo, self.t_camera),
            gap_hi: Lanes::select(has_shadow, shadow_hi, self.t_camera),
            perigee: (-self.line.along).max(self.t_vertex).min(self.t_camera),
        }
    }

    /// The lit stretches `[t_vertex, gap_lo]` and `[gap_hi, t_camera]`,
    /// each cut at the perigee, so that the height is monotonic along
    /// every one, with the camera's optical depths at their ends: `at_vertex`
    /// at the vertex end, `at_cuts` at the perigee, `gap_lo` and `gap_hi`,
    /// and zero at the camera end; and the light's, `light` at the vertex
    /// end, the three cuts and the camera end.
    #[inline(always)]
    pub fn stretches(
        &self,
        cuts: &Cuts<N>,
        at_vertex: Lanes<N>,
        [at_perigee, at_gap_lo, at_gap_hi]: [Lanes<N>; 3],
        light: [Lanes<N>; 5],
    ) -> [Stretch<N>; 4] {
        let Cuts {
            perigee,
            gap_lo,
            gap_hi,
        } = *cuts;
        let (t_vertex, t_camera) = (self.t_vertex, self.t_camera);
        let at_camera = Lanes::splat(0.0);
        let [
            light_vertex,
            light_perigee,
            light_gap_lo,
            light_gap_hi,
            light_camera,
        ] = light;
        [
            // Toward the perigee from the vertex side: the low end is the far end.
            Stretch {
                from: t_vertex,
                to: gap_lo.min(perigee),
                low_at_to: true,
                depths: [
                    at_vertex,
                    Lanes::select(gap_lo.lt(perigee), at_gap_lo, at_perigee),
                ],
                light: [
                    light_vertex,
                    Lanes::select(gap_lo.lt(perigee), light_gap_lo, light_perigee),
                ],
            },
            Stretch {
                from: gap_hi.max(t_vertex),
                to: perigee,
                low_at_to: true,
                depths: [
                    Lanes::select(t_vertex.lt(gap_hi), at_gap_hi, at_vertex),
                    at_perigee,
                ],
                light: [
                    Lanes::select(t_vertex.lt(gap_hi), light_gap_hi, light_vertex),
                    light_perigee,
                ],
            },
            Stretch {
                from: perigee,
                to: gap_lo,
                low_at_to: false,
                depths: [at_perigee, at_gap_lo],
                light: [light_perigee, light_gap_lo],
            },
            Stretch {
                from: gap_hi.max(perigee),
                to: t_camera,
                low_at_to: false,
                depths: [
                    Lanes::select(perigee.lt(gap_hi), at_gap_hi, at_perigee),
                    at_camera,
                ],
                light: [
                    Lanes::select(perigee.lt(gap_hi), light_gap_hi, light_perigee),
                    light_camera,
                ],
            },
        ]
    }
}
