//! The brute-force single-scattering integral, with no lookup table: the
//! yardstick for the table path; and with the higher orders of a
//! multiple-scattering table integrated just as finely, the yardstick for
//! the vertex path's quadrature of every order. Everything runs in f64, and the nodes of
//! both the outer (view) and inner (light) integrals crowd toward the lowest
//! point of each stretch of ray, where the density peaks.

use glam::{DVec3, Vec3};

use super::multiple::{MultipleScatteringTable, mie_first_moment};
use super::occlusion::Occlusion;
use super::parameters::Atmosphere;
use super::scatter::{OPAQUE_DEPTH, Scattering};
use super::table::OzoneLayer;

/// Outer intervals per monotonic, evenly lit stretch of the view segment; it
/// and the inner resolution derived from it converge the result to 1e-4.
pub const REFERENCE_RESOLUTION: usize = 256;

/// Single scattering at `vertex` seen from `camera` (metres, body frame),
/// for a unit light toward `to_light`, by direct numerical integration.
pub fn scatter_reference(
    atmosphere: &Atmosphere,
    camera: Vec3,
    vertex: Vec3,
    to_light: Vec3,
) -> Scattering {
    scatter_reference_at(atmosphere, camera, vertex, to_light, REFERENCE_RESOLUTION)
}

/// [`scatter_reference`] with `resolution` outer intervals per stretch
/// (rounded up to even, at least 8), for convergence studies.
pub fn scatter_reference_at(
    atmosphere: &Atmosphere,
    camera: Vec3,
    vertex: Vec3,
    to_light: Vec3,
    resolution: usize,
) -> Scattering {
    integrate(atmosphere, None, None, camera, vertex, to_light, resolution)
}

/// [`scatter_reference`] with [`Scattering::multiple`]: the higher orders
/// that `ms` gives at each node, scattered toward the camera, integrated on
/// the same fine nodes in f64 (the planet's shadow included, where the
/// sky's light still reaches). It checks the quadrature of
/// [`scatter_all_orders`](super::scatter_all_orders), not the table, which
/// the path tracer checks.
pub fn scatter_all_orders_reference(
    atmosphere: &Atmosphere,
    ms: &MultipleScatteringTable,
    camera: Vec3,
    vertex: Vec3,
    to_light: Vec3,
) -> Scattering {
    integrate(
        atmosphere,
        Some(ms),
        None,
        camera,
        vertex,
        to_light,
        REFERENCE_RESOLUTION,
    )
}

/// [`scatter_reference`], or with `ms` [`scatter_all_orders_reference`], in
/// an eclipse: the light at every point of the integral, and the higher
/// orders' there, dimmed by the share of the star that `occlusion` leaves
/// visible, exactly ([`Occlusion::visible_fraction`]). The yardstick for
/// [`scatter_eclipsed_many`](super::scatter_eclipsed_many).
pub fn scatter_eclipsed_reference(
    atmosphere: &Atmosphere,
    ms: Option<&MultipleScatteringTable>,
    camera: Vec3,
    vertex: Vec3,
    to_light: Vec3,
    occlusion: &Occlusion,
) -> Scattering {
    integrate(
        atmosphere,
        ms,
        Some(occlusion),
        camera,
        vertex,
        to_light,
        REFERENCE_RESOLUTION,
    )
}

fn integrate(
    atmosphere: &Atmosphere,
    ms: Option<&MultipleScatteringTable>,
    occlusion: Option<&Occlusion>,
    camera: Vec3,
    vertex: Vec3,
    to_light: Vec3,
    resolution: usize,
) -> Scattering {
    let mie_dipole = f64::from(mie_first_moment(atmosphere.mie_g));
    let model = Model::new(atmosphere);
    let ground = model.planet_radius;
    let camera = camera.as_dvec3();
    let camera = if camera.length() < ground {
        camera.normalize_or(DVec3::Z) * ground
    } else {
        camera
    };
    let vertex = vertex.as_dvec3();
    let light = to_light.as_dvec3().normalize_or_zero();
    if !camera.is_finite() || !vertex.is_finite() {
        return Scattering::NONE;
    }

    let distance = (camera - vertex).length();
    if distance == 0.0 {
        return Scattering::NONE;
    }
    let w = (camera - vertex) / distance;
    let Some((t_vertex, t_camera)) = model.inside_top(vertex, w, distance) else {
        return Scattering::NONE;
    };
    // Behind an opaque chord of the planet the segment starts where it
    // leaves the ground, and the vertex is hidden (see `OPAQUE_DEPTH`).
    let out_of_ground = model.opaque_chord_end(vertex, w, t_camera);
    let hidden = out_of_ground.is_some();
    let t_vertex = out_of_ground.map_or(t_vertex, |t| t.max(t_vertex));
    if t_vertex >= t_camera {
        // Only a hidden vertex gets here: the chord reaches the camera's end.
        return Scattering {
            transmittance: Vec3::ZERO,
            ..Scattering::NONE
        };
    }

    // Stretches: split where the height turns (the perigee) and where the
    // light is cut off (the shadow's boundary).
    let mut cuts = vec![t_vertex, t_camera, -vertex.dot(w)];
    if light != DVec3::ZERO {
        cuts.extend(shadow_boundaries(vertex, w, light, ground));
    }
    cuts.retain(|t| (t_vertex..=t_camera).contains(t));
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();

    let n = resolution.max(8).next_multiple_of(2);
    // From the camera end toward the vertex, so the optical depth to the
    // camera accumulates along the way.
    // Rayleigh, Mie and ozone optical lengths, metres.
    let mut depth = DVec3::ZERO;
    let mut rayleigh = DVec3::ZERO;
    let mut mie = DVec3::ZERO;
    let mut multiple = DVec3::ZERO;
    for stretch in cuts.windows(2).rev() {
        let (near, far) = (stretch[0], stretch[1]);
        let low_at_far = (vertex + w * far).length() < (vertex + w * near).length();
        // t(u) for u in [0, 1], crowded toward the low end.
        let (low, high) = if low_at_far { (far, near) } else { (near, far) };
        let t_of = |u: f64| low + (high - low) * u * u * u;
        // Walk u so that t goes from `far` to `near`.
        let u_at = |i: usize| {
            if low_at_far {
                i as f64 / n as f64
            } else {
                1.0 - i as f64 / n as f64
            }
        };
        // The stretches end where the shadow does, so one test at the middle
        // holds for the whole stretch; testing at the end nodes would flip
        // with rounding and cost a first-order error.
        let dark =
            light == DVec3::ZERO || in_shadow(vertex + w * (0.5 * (near + far)), light, ground);
        let mut previous_t = far;
        let (mut stretch_r, mut stretch_m, mut stretch_ms) =
            (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        for i in 0..=n {
            let u = u_at(i);
            let t = t_of(u);
            if i > 0 {
                depth += model.lengths_between(vertex, w, t, previous_t);
            }
            previous_t = t;
            let point = vertex + w * t;
            let densities = model.densities(point.length());
            let seen = occlusion.map_or(1.0, |o| o.visible_fraction(point));
            let attenuation = if dark {
                DVec3::ZERO
            } else {
                let to_light = model.lengths_to_top(point, light, n / 4);
                (-model.depth(depth + to_light)).exp()
            };
            // Simpson weights in u, times dt/du.
            let simpson = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let jacobian = (high - low).abs() * 3.0 * u * u;
            let weight = simpson * jacobian / (3.0 * n as f64) * seen;
            stretch_r += attenuation * densities.x * weight;
            stretch_m += attenuation * densities.y * weight;
            if let Some(ms) = ms {
                let source = model.higher_orders(ms, point, w, light, densities, mie_dipole);
                stretch_ms += (-model.depth(depth)).exp() * source * weight;
            }
        }
        rayleigh += stretch_r;
        mie += stretch_m;
        multiple += stretch_ms;
    }
    // Out to the part of the segment outside the atmosphere, nothing changes.
    Scattering {
        rayleigh: (model.rayleigh * rayleigh).as_vec3(),
        mie: (model.mie * mie).as_vec3(),
        transmittance: if hidden {
            Vec3::ZERO
        } else {
            (-model.depth(depth)).exp().as_vec3()
        },
        multiple: if light == DVec3::ZERO {
            Vec3::ZERO
        } else {
            // Cut at zero as the vertex path cuts it.
            multiple.max(DVec3::ZERO).as_vec3()
        },
    }
}

/// The two ends of the stretch of the line `vertex + t w` in the planet's
/// shadow cylinder on the night side, if it has one.
fn shadow_boundaries(vertex: DVec3, w: DVec3, light: DVec3, ground: f64) -> Vec<f64> {
    let (p, q) = (vertex.dot(light), w.dot(light));
    let a = 1.0 - q * q;
    let b = vertex.dot(w) - p * q;
    let c = vertex.length_squared() - p * p - ground * ground;
    let disc = b * b - a * c;
    let mut cuts = Vec::new();
    if a > 1e-12 && disc > 0.0 {
        cuts.push((-b - disc.sqrt()) / a);
        cuts.push((-b + disc.sqrt()) / a);
    }
    if q != 0.0 {
        cuts.push(-p / q);
    }
    cuts
}

fn in_shadow(point: DVec3, light: DVec3, ground: f64) -> bool {
    let along = point.dot(light);
    along < 0.0 && point.length_squared() - along * along < ground * ground
}

/// The atmosphere in f64.
struct Model {
    /// metres
    planet_radius: f64,
    /// metres
    top_radius: f64,
    /// metres
    rayleigh_height: f64,
    /// metres
    mie_height: f64,
    /// 1/m
    rayleigh: DVec3,
    /// 1/m
    mie: DVec3,
    /// 1/m
    mie_extinction: DVec3,
    /// 1/m, at the layer's peak
    ozone: DVec3,
    /// for the ozone layer's shape
    atmosphere: Atmosphere,
    /// the ozone's optical lengths toward the light, exact at the tent's kinks
    ozone_layer: OzoneLayer,
}

impl Model {
    fn new(atmosphere: &Atmosphere) -> Self {
        Self {
            planet_radius: atmosphere.planet_radius as f64,
            top_radius: atmosphere.top_radius as f64,
            rayleigh_height: atmosphere.rayleigh_scale_height as f64,
            mie_height: atmosphere.mie_scale_height as f64,
            rayleigh: atmosphere.rayleigh_scattering.as_dvec3(),
            mie: atmosphere.mie_scattering.as_dvec3(),
            mie_extinction: atmosphere.mie_extinction.as_dvec3(),
            ozone: atmosphere.ozone_absorption.as_dvec3(),
            atmosphere: *atmosphere,
            ozone_layer: OzoneLayer::new(atmosphere),
        }
    }

    /// Rayleigh, Mie and ozone densities at `radius` metres, the ground's
    /// below it.
    fn densities(&self, radius: f64) -> DVec3 {
        let h = (radius - self.planet_radius).max(0.0);
        DVec3::new(
            (-h / self.rayleigh_height).exp(),
            (-h / self.mie_height).exp(),
            self.atmosphere.ozone_density_f64(h),
        )
    }

    /// The light of the higher orders that leaves `point` toward the unit
    /// vector `toward_camera`, per metre of path (1/(m sr), RGB): the field
    /// `ms` gives there scattered once more, Rayleigh by its mean, Mie by
    /// its mean and dipole.
    fn higher_orders(
        &self,
        ms: &MultipleScatteringTable,
        point: DVec3,
        toward_camera: DVec3,
        light: DVec3,
        densities: DVec3,
        mie_dipole: f64,
    ) -> DVec3 {
        let up = point.normalize();
        let mu_light = up.dot(light);
        let field = ms.at(point.length() as f32, mu_light as f32);
        let view_up = up.dot(toward_camera);
        let sin_light = (1.0 - mu_light * mu_light).max(1e-12).sqrt();
        let view_sun = (toward_camera.dot(light) - mu_light * view_up) / sin_light;
        let mean = field.mean.as_dvec3();
        let dipole = field.up.as_dvec3() * view_up + field.sun.as_dvec3() * view_sun;
        self.rayleigh * mean * densities.x + self.mie * (mean - dipole * mie_dipole) * densities.y
    }

    /// Optical depth (RGB) of Rayleigh, Mie and ozone optical lengths (metres).
    fn depth(&self, lengths: DVec3) -> DVec3 {
        self.rayleigh * lengths.x + self.mie_extinction * lengths.y + self.ozone * lengths.z
    }

    /// The stretch `[t_vertex, t_camera]` of `vertex + t w`, t in
    /// `[0, distance]`, inside the top sphere.
    fn inside_top(&self, vertex: DVec3, w: DVec3, distance: f64) -> Option<(f64, f64)> {
        let along = vertex.dot(w);
        let disc = along * along - vertex.length_squared() + self.top_radius * self.top_radius;
        if disc <= 0.0 {
            return None;
        }
        let t_vertex = (-along - disc.sqrt()).max(0.0);
        let t_camera = (-along + disc.sqrt()).min(distance);
        (t_camera > t_vertex).then_some((t_vertex, t_camera))
    }

    /// Where `vertex + t w` leaves the ground toward the camera, if it runs
    /// through a chord of the planet, between the vertex and `t_camera`,
    /// whose optical depth at the ground's density reaches `OPAQUE_DEPTH`
    /// in every channel.
    fn opaque_chord_end(&self, vertex: DVec3, w: DVec3, t_camera: f64) -> Option<f64> {
        let along = vertex.dot(w);
        let disc = along * along - vertex.length_squared() + self.planet_radius.powi(2);
        let root = disc.max(0.0).sqrt();
        let (t_in, t_out) = (-along - root, -along + root);
        let chord = t_out.min(t_camera) - t_in.max(0.0);
        let least = self.depth(self.densities(self.planet_radius)).min_element();
        (disc > 0.0 && chord * least > f64::from(OPAQUE_DEPTH)).then_some(t_out.min(t_camera))
    }

    /// Rayleigh, Mie and ozone optical lengths (metres) between `t0` and
    /// `t1` on `origin + t dir`, a stretch short enough for 3-point
    /// Gauss-Legendre.
    fn lengths_between(&self, origin: DVec3, dir: DVec3, t0: f64, t1: f64) -> DVec3 {
        const NODES: [(f64, f64); 3] = [
            (0.112_701_665_379_258_3, 5.0 / 18.0),
            (0.5, 8.0 / 18.0),
            (0.887_298_334_620_741_7, 5.0 / 18.0),
        ];
        let span = t1 - t0;
        NODES.iter().fold(DVec3::ZERO, |lengths, (x, weight)| {
            lengths
                + self.densities((origin + dir * (t0 + span * x)).length()) * weight * span.abs()
        })
    }

    /// Rayleigh, Mie and ozone optical lengths (metres) from `point` along
    /// `dir` to the top of the atmosphere, in `panels` stretches per
    /// monotonic part.
    fn lengths_to_top(&self, point: DVec3, dir: DVec3, panels: usize) -> DVec3 {
        let along = point.dot(dir);
        let disc = along * along - point.length_squared() + self.top_radius * self.top_radius;
        let exit = (-along + disc.max(0.0).sqrt()).max(0.0);
        let perigee = (-along).clamp(0.0, exit);
        let mut total = DVec3::ZERO;
        for (low, high) in [(perigee, 0.0), (perigee, exit)] {
            let t_of = |u: f64| low + (high - low) * u * u * u;
            for i in 0..panels {
                let (t0, t1) = (
                    t_of(i as f64 / panels as f64),
                    t_of((i + 1) as f64 / panels as f64),
                );
                total += self.lengths_between(point, dir, t0, t1);
            }
        }
        // The panels grow far from the perigee, too coarse for the tent's kinks.
        let radius = point.length();
        total.z = self.ozone_layer.length_to_top(radius, along / radius);
        total
    }
}
