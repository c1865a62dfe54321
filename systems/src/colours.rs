//! Camera-relative vertex colours: the scattering core run over every
//! visible shell vertex of every body with an atmosphere, every frame.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Mat3, Vec3};
use rayon::prelude::*;

use crate::atmosphere::{
    Atmosphere, MultipleScatteringTable, Occlusion, OpticalDepthTable, Scattering,
    scatter_all_orders_many, scatter_eclipsed_many, scatter_many, sky_irradiance_many,
    transmittance_many, visible_fraction_many,
};
use crate::body::{Light, Orientation, Radius, WorldPosition};
use crate::camera::{Camera, Viewport, sphere_visible};
use crate::eclipse::{Occluder, shadow_candidates};
use crate::light::{CustomLight, IncidentLight, LightSelection, LightSource, incident_lights};
use crate::mesh::{Shell, ShellKind};
use crate::system::SolarSystem;
use crate::tables::{Orders, ScatterSettings};
use crate::timings::Timings;

/// Bodies smaller than this on screen, in pixels across, get no colours and
/// are not drawn.
pub const MIN_VISIBLE_PX: f64 = 1.0;

/// The scattering of every vertex of a shell, one entry per selected light.
#[derive(Component, Clone, Debug, Default)]
pub struct VertexColours {
    pub lights: Vec<LightColours>,
}

/// One light's colours on one shell.
#[derive(Clone, Debug)]
pub struct LightColours {
    pub source: LightSource,
    /// Unit vector toward the light in the body frame.
    pub to_light: Vec3,
    /// Irradiance at the body, renderer units, RGB.
    pub irradiance: Vec3,
    /// Per-vertex scattering toward the camera for unit irradiance.
    pub scattering: Arc<Vec<Scattering>>,
    /// Per-vertex transmittance toward the light, zero in the planet's
    /// shadow; only ground shells fill it.
    pub sunlight: Arc<Vec<Vec3>>,
    /// Per-vertex irradiance from the sky on the ground, every order, for
    /// unit irradiance; only ground shells fill it, and only with every
    /// order on.
    pub skylight: Arc<Vec<Vec3>>,
    /// Changes whenever the colours change; unique across all shells.
    pub revision: u64,
    /// The inputs the colours were computed from, to skip unchanged work.
    inputs: Option<ColourInputs>,
    /// The vertices `scattering`, `sunlight` and `skylight` hold colours
    /// for; the rest have none, full sunlight and no skylight.
    written: Vec<u32>,
    /// The arrays written before `scattering`, `sunlight` and `skylight`,
    /// and the vertices they hold colours for: see [`LightColours::write`].
    spare_scattering: Arc<Vec<Scattering>>,
    spare_sunlight: Arc<Vec<Vec3>>,
    spare_skylight: Arc<Vec<Vec3>>,
    spare_written: Vec<u32>,
}

#[derive(Clone, Debug, PartialEq)]
struct ColourInputs {
    sight: Sight,
    to_light: Vec3,
    samples: u32,
    orders: Orders,
    occlusion: Occlusion,
}

/// The camera as one body sees it: which of its vertices can be on screen.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sight {
    /// Camera position in the body frame, metres.
    camera: Vec3,
    /// Rotation from the body frame to camera space (looking down -z): a
    /// matrix, which turns the many vertices it is applied to in fewer
    /// operations than a quaternion.
    to_camera: Mat3,
    /// Inward unit normals of the frustum's four side planes, camera space.
    planes: [Vec3; 4],
}

impl Sight {
    fn new(camera: &Camera, viewport: &Viewport, centre: DVec3, body_orientation: DQuat) -> Self {
        let to_body = body_orientation.inverse();
        let tan_y = (camera.fov_y_rad * 0.5).tan() as f32;
        let tan_x = tan_y * viewport.aspect() as f32;
        Self {
            camera: (to_body * (camera.position - centre)).as_vec3(),
            to_camera: Mat3::from_quat((camera.orientation.inverse() * body_orientation).as_quat()),
            planes: [
                Vec3::new(-1.0, 0.0, -tan_x).normalize(),
                Vec3::new(1.0, 0.0, -tan_x).normalize(),
                Vec3::new(0.0, -1.0, -tan_y).normalize(),
                Vec3::new(0.0, 1.0, -tan_y).normalize(),
            ],
        }
    }

    /// Whether a sphere of `radius_m` round body-frame point `p` reaches
    /// into the view (the side planes and the plane through the camera).
    fn sees(&self, p: Vec3, radius_m: f32) -> bool {
        let local = self.to_camera * (p - self.camera);
        local.z <= radius_m && self.planes.iter().all(|n| n.dot(local) >= -radius_m)
    }
}

impl VertexColours {
    /// Radiance of the in-scattered light at `vertex` summed over the
    /// lights, in renderer units: what the sky shader computes per pixel.
    pub fn radiance(&self, vertex: usize, view_dir: Vec3, mie_g: f32) -> Vec3 {
        self.lights
            .iter()
            .map(|l| l.scattering[vertex].radiance(view_dir, l.to_light, mie_g, l.irradiance))
            .sum()
    }
}

static NEXT_REVISION: AtomicU64 = AtomicU64::new(1);

fn next_revision() -> u64 {
    NEXT_REVISION.fetch_add(1, Ordering::Relaxed)
}

/// One light on one shell that needs new colours this frame.
struct Job<'a> {
    atmosphere: &'a Atmosphere,
    table: &'a OpticalDepthTable,
    /// the higher orders' table, with every order on
    ms: Option<&'a MultipleScatteringTable>,
    shell: &'a Shell,
    sight: Sight,
    colours: &'a mut LightColours,
}

/// What the vertex colours read of a body with an atmosphere: its place,
/// its air and its tables (the multiple-scattering one once built).
type AtmosphereBody = (
    &'static WorldPosition,
    &'static Orientation,
    &'static Atmosphere,
    Ref<'static, OpticalDepthTable>,
    Option<Ref<'static, MultipleScatteringTable>>,
);

/// Recomputes the vertex colours of every visible shell of every body with
/// an atmosphere, for the camera and the selected lights in each body's own
/// frame, in the eclipses of the bodies that may hide each star from it
/// (see [`eclipse_candidates`]). Skips bodies off screen or under
/// [`MIN_VISIBLE_PX`], vertices hidden behind the planet, and shells whose
/// inputs have not changed.
#[allow(clippy::too_many_arguments)]
pub fn update_vertex_colours(
    camera: Res<Camera>,
    viewport: Res<Viewport>,
    selection: Res<LightSelection>,
    custom: Res<CustomLight>,
    settings: Res<ScatterSettings>,
    system: Res<SolarSystem>,
    bodies: Query<AtmosphereBody>,
    spheres: Query<(&WorldPosition, &Radius)>,
    stars: Query<(&WorldPosition, &Light)>,
    mut shells: Query<(&Shell, &mut VertexColours)>,
    mut timings: ResMut<Timings>,
) {
    let start = std::time::Instant::now();
    let occluders = occluders(&system, &spheres);
    let mut jobs = Vec::new();
    for (shell, colours) in shells.iter_mut() {
        let Ok((position, orientation, atmosphere, table, ms)) = bodies.get(shell.body) else {
            continue;
        };
        let reach_m = atmosphere.top_radius as f64;
        if !sphere_visible(&camera, &viewport, position.0, reach_m, MIN_VISIBLE_PX) {
            continue;
        }
        let to_body = orientation.0.inverse();
        let sight = Sight::new(&camera, &viewport, position.0, orientation.0);
        let lights = incident_lights(*selection, &custom, &system, &stars, position.0);
        let target = Occluder {
            centre: position.0,
            radius: reach_m,
        };
        let in_body_frame = |p: DVec3| to_body * (p - position.0);
        let occlusions: Vec<Occlusion> = lights
            .iter()
            .map(|light| {
                let Some((star, candidates)) =
                    eclipse_candidates(light, target, &occluders, &spheres)
                else {
                    return Occlusion::default();
                };
                Occlusion {
                    star_centre: in_body_frame(star.centre),
                    star_radius: star.radius,
                    occluders: candidates
                        .into_iter()
                        .map(|o| Occluder {
                            centre: in_body_frame(o.centre),
                            radius: o.radius,
                        })
                        .collect(),
                }
            })
            .collect();
        // Without its table (still building) a body scatters once.
        let ms = ms.filter(|_| settings.orders == Orders::All);
        let table_changed = table.is_changed() || ms.as_ref().is_some_and(|ms| ms.is_changed());
        let table = table.into_inner();
        let ms = ms.map(Ref::into_inner);
        let colours = colours.into_inner();
        colours
            .lights
            .retain(|c| lights.iter().any(|l| l.source == c.source));
        for light in &lights {
            if !colours.lights.iter().any(|c| c.source == light.source) {
                colours
                    .lights
                    .push(LightColours::new(light.source, shell.mesh.positions.len()));
            }
        }
        // Keep the selection's order, so that frames list lights alike.
        colours
            .lights
            .sort_by_key(|c| lights.iter().position(|l| l.source == c.source));
        for ((entry, light), occlusion) in colours.lights.iter_mut().zip(&lights).zip(occlusions) {
            entry.irradiance = light.irradiance;
            let to_light = (to_body * light.to_light).as_vec3().normalize_or(Vec3::Y);
            let inputs = ColourInputs {
                sight,
                to_light,
                samples: settings.samples,
                orders: settings.orders,
                occlusion,
            };
            if entry.inputs.as_ref() == Some(&inputs) && !table_changed {
                continue;
            }
            entry.inputs = Some(inputs);
            entry.to_light = to_light;
            jobs.push(Job {
                atmosphere,
                table,
                ms,
                shell,
                sight,
                colours: entry,
            });
        }
    }
    let samples = settings.samples;
    timings.vertex_colours = jobs.par_iter_mut().map(|job| job.run(samples)).sum();
    timings.record("update_vertex_colours", start);
}

/// Every planet and moon as a sphere that may hide a star.
pub(crate) fn occluders(
    system: &SolarSystem,
    spheres: &Query<(&WorldPosition, &Radius)>,
) -> Vec<Occluder> {
    system
        .bodies
        .iter()
        .filter(|body| !system.stars.contains(body))
        .filter_map(|&body| {
            let (position, radius) = spheres.get(body).ok()?;
            Some(Occluder {
                centre: position.0,
                radius: radius.0,
            })
        })
        .collect()
}

/// The star of `light` as a sphere, and the spheres of `occluders` that may
/// hide part of it from the sphere `target` (a body to its air's top), all
/// in world metres: the broad phase of the eclipses, which the vertex
/// colours and the ground's shading share. None for the custom light,
/// which has no disc.
pub(crate) fn eclipse_candidates(
    light: &IncidentLight,
    target: Occluder,
    occluders: &[Occluder],
    spheres: &Query<(&WorldPosition, &Radius)>,
) -> Option<(Occluder, Vec<Occluder>)> {
    let LightSource::Star(star) = light.source else {
        return None;
    };
    let (position, radius) = spheres.get(star).ok()?;
    let star = Occluder {
        centre: position.0,
        radius: radius.0,
    };
    let others = occluders.iter().copied();
    Some((
        star,
        shadow_candidates(target, star.centre, star.radius, others),
    ))
}

impl Job<'_> {
    /// Colours the vertices the camera can see; returns how many.
    fn run(&mut self, samples: u32) -> u64 {
        let positions = &self.shell.mesh.positions;
        let visible = visible_vertices(
            positions,
            &self.sight,
            self.atmosphere.planet_radius,
            self.shell.edge_angle_rad,
        );
        let gathered: Vec<Vec3> = visible.iter().map(|&i| positions[i as usize]).collect();
        let mut out = vec![Scattering::NONE; gathered.len()];
        let to_light = self.colours.to_light;
        let (atmosphere, table, camera) = (self.atmosphere, self.table, self.sight.camera);
        let occlusion = &self
            .colours
            .inputs
            .as_ref()
            .expect("a job's inputs are set")
            .occlusion;
        match (self.ms, occlusion.is_empty()) {
            (Some(ms), true) => scatter_all_orders_many(
                atmosphere, table, ms, camera, to_light, samples, &gathered, &mut out,
            ),
            (None, true) => scatter_many(
                atmosphere, table, camera, to_light, samples, &gathered, &mut out,
            ),
            (ms, false) => scatter_eclipsed_many(
                atmosphere, table, ms, camera, to_light, samples, occlusion, &gathered, &mut out,
            ),
        }
        let ground = (self.shell.kind == ShellKind::Ground).then(|| {
            // The eclipse's share of the sunlight is the ground shader's, per
            // pixel: an umbra can be narrower than the mesh's triangles.
            let mut sunlight = vec![Vec3::ZERO; gathered.len()];
            transmittance_many(atmosphere, table, to_light, &gathered, &mut sunlight);
            let mut skylight = vec![Vec3::ZERO; gathered.len()];
            if let Some(ms) = self.ms {
                sky_irradiance_many(atmosphere, table, ms, to_light, &gathered, &mut skylight);
                if !occlusion.is_empty() {
                    // The sky over an eclipsed point is taken to be as
                    // eclipsed as the point, as at the nodes of the colours.
                    let mut seen = vec![1.0; gathered.len()];
                    visible_fraction_many(occlusion, &gathered, &mut seen);
                    for (sky, seen) in skylight.iter_mut().zip(seen) {
                        *sky *= seen;
                    }
                }
            }
            GroundLight { sunlight, skylight }
        });
        let coloured = visible.len() as u64;
        self.colours
            .write(visible, &out, ground.as_ref(), positions.len());
        coloured
    }
}

/// Indices of the vertices that can be on screen: inside the view frustum
/// and with a segment from the camera that clears the planet. Both tests
/// keep a margin of mesh edges, so that every triangle that reaches into
/// the view is coloured at all three corners. Positions are body-frame
/// metres.
fn visible_vertices(
    positions: &[Vec3],
    sight: &Sight,
    planet_radius_m: f32,
    edge_angle_rad: f32,
) -> Vec<u32> {
    let camera = sight.camera;
    let clearance = planet_radius_m * (2.0 * edge_angle_rad).min(1.5).cos();
    // Below the surface the core clamps the camera to the ground, and every
    // vertex in view may matter.
    let clearance_sq = if camera.length() <= clearance {
        0.0
    } else {
        clearance * clearance
    };
    let camera_sq = camera.length_squared();
    // The vertices of a shell lie on its sphere, so they share one margin.
    let margin = 2.0 * edge_angle_rad * positions.first().map_or(0.0, |p| p.length());
    positions
        .iter()
        .enumerate()
        .filter(|&(_, &p)| {
            let d = p - camera;
            let length_sq = d.length_squared();
            // Closest approach of the segment to the centre: the nearest
            // point of its line lies `along / |d|^2` of the way from the
            // camera, and the comparison is multiplied through by |d|^2, so
            // that no vertex pays for a division.
            let along = -camera.dot(d);
            let clears = if along <= 0.0 {
                camera_sq >= clearance_sq
            } else if along >= length_sq {
                p.length_squared() >= clearance_sq
            } else {
                camera_sq * length_sq - along * along >= clearance_sq * length_sq
            };
            clears && sight.sees(p, margin)
        })
        .map(|(i, _)| i as u32)
        .collect()
}

/// Indices of the vertices of `shell` that the camera can see, as
/// [`update_vertex_colours`] colours them: what a comparison against the
/// reference needs to recompute.
pub fn visible_vertex_indices(
    shell: &Shell,
    atmosphere: &Atmosphere,
    camera: &Camera,
    viewport: &Viewport,
    centre: DVec3,
    body_orientation: DQuat,
) -> Vec<u32> {
    let sight = Sight::new(camera, viewport, centre, body_orientation);
    visible_vertices(
        &shell.mesh.positions,
        &sight,
        atmosphere.planet_radius,
        shell.edge_angle_rad,
    )
}

impl LightColours {
    fn new(source: LightSource, vertices: usize) -> Self {
        Self {
            source,
            to_light: Vec3::Y,
            irradiance: Vec3::ZERO,
            scattering: Arc::new(vec![Scattering::NONE; vertices]),
            sunlight: Arc::new(Vec::new()),
            skylight: Arc::new(Vec::new()),
            revision: next_revision(),
            inputs: None,
            written: Vec::new(),
            spare_scattering: Arc::default(),
            spare_sunlight: Arc::default(),
            spare_skylight: Arc::default(),
            spare_written: Vec::new(),
        }
    }

    /// Makes `scattering`, and `sunlight` and `skylight` where given
    /// (ground shells), hold the values at the vertices `indices` of
    /// `vertices`, and no colours, full sunlight and no skylight elsewhere.
    ///
    /// The last frame handed to the renderer holds the arrays of the last
    /// write, so this one goes into those of the write before, which nothing
    /// holds by now: only the vertices written then and now are touched,
    /// where copying the held arrays would touch every one. An array that
    /// is still held is copied first.
    fn write(
        &mut self,
        indices: Vec<u32>,
        scattering: &[Scattering],
        ground: Option<&GroundLight>,
        vertices: usize,
    ) {
        std::mem::swap(&mut self.scattering, &mut self.spare_scattering);
        std::mem::swap(&mut self.sunlight, &mut self.spare_sunlight);
        std::mem::swap(&mut self.skylight, &mut self.spare_skylight);
        let stale = std::mem::replace(
            &mut self.spare_written,
            std::mem::replace(&mut self.written, indices),
        );
        fill(
            Arc::make_mut(&mut self.scattering),
            vertices,
            Scattering::NONE,
            &stale,
            &self.written,
            scattering,
        );
        if let Some(ground) = ground {
            let (written, sunlight) = (&self.written, &ground.sunlight);
            let target = Arc::make_mut(&mut self.sunlight);
            fill(target, vertices, Vec3::ONE, &stale, written, sunlight);
            let target = Arc::make_mut(&mut self.skylight);
            fill(
                target,
                vertices,
                Vec3::ZERO,
                &stale,
                written,
                &ground.skylight,
            );
        }
        self.revision = next_revision();
    }
}

/// The light that reaches the visible ground vertices, in their order.
struct GroundLight {
    /// transmittance toward the light
    sunlight: Vec<Vec3>,
    /// the sky's irradiance for unit irradiance, zero scattering once
    skylight: Vec<Vec3>,
}

/// Sizes `target` to `vertices` entries, resets those at `stale` to `none`
/// and sets those at `indices` to `values`.
fn fill<T: Copy>(
    target: &mut Vec<T>,
    vertices: usize,
    none: T,
    stale: &[u32],
    indices: &[u32],
    values: &[T],
) {
    target.resize(vertices, none);
    for &i in stale {
        target[i as usize] = none;
    }
    for (&i, &value) in indices.iter().zip(values) {
        target[i as usize] = value;
    }
}
