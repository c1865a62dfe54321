//! The frame data handed to the renderer.
//!
//! `extract_frame` writes this resource at the end of every schedule run.
//! The renderer draws from it alone and never reads the ECS world, so the
//! two sides meet only here. Everything is relative to the camera and in
//! f32: the f64 world positions are subtracted on the CPU first, which keeps
//! a body 10^11 m from the origin as steady as one at the origin, and the
//! camera's place in each body's frame comes in two f32 parts, which keeps
//! the ground a millimetre below the camera steady on a body of any size.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use bytemuck::{Pod, Zeroable};
use glam::{DVec3, Mat4, Quat, Vec3, Vec4};

use crate::albedo_map::AlbedoMap;
use crate::atmosphere::{Atmosphere, Scattering};
use crate::body::{Light, Orientation, Radius, Surface, WorldPosition};
use crate::camera::{Camera, Viewport, sphere_visible};
use crate::colours::{MIN_VISIBLE_PX, VertexColours, eclipse_candidates, occluders};
use crate::eclipse::{Occluder, visible_fraction};
use crate::light::{CustomLight, LightSelection, incident_lights};
use crate::mesh::{Shell, Shells};
use crate::surface::{BASE_FREQUENCY, RELIEF_OCTAVES, SurfaceGenerator};
use crate::system::SolarSystem;
use crate::timings::Timings;

/// The renderer names the meshes it is handed along with the rest of the
/// frame data.
pub use crate::mesh::ShellMesh;

/// Everything the renderer needs for one frame.
#[derive(Resource, Default, Clone)]
pub struct FrameData {
    pub camera: CameraData,
    /// Bodies to draw, with the ones the camera culled left out.
    pub bodies: Vec<BodyDraw>,
    /// Stars, drawn as emissive discs with a glow.
    pub stars: Vec<StarDraw>,
}

impl FrameData {
    /// Where the first NaN or infinite number in the frame is, if there is
    /// one: the renderer would draw it as garbage, so long runs and edge
    /// cases check every frame with this. The camera's altitude may be
    /// infinite (no bodies), but not NaN.
    pub fn first_non_finite(&self) -> Option<String> {
        let camera = &self.camera;
        if !all_finite(&camera.orientation.to_array())
            || !all_finite(&[camera.fov_y_radians, camera.exposure])
            || camera.altitude_m.is_nan()
        {
            return Some(format!("the camera: {camera:?}"));
        }
        for (index, body) in self.bodies.iter().enumerate() {
            let at = |what: String| Some(format!("body {index} ({:?}): {what}", body.body));
            if !all_finite(bytemuck::cast_slice(bytemuck::bytes_of(&body.uniform))) {
                return at(format!("its uniform {:?}", body.uniform));
            }
            let surface = &body.surface;
            if !all_finite(&surface.params)
                || !all_finite(&surface.colour)
                || !all_finite(&surface.nadir)
                || !all_finite(bytemuck::cast_slice(&surface.anchor_fraction))
            {
                return at(format!("its surface {:?}", body.surface));
            }
            for (name, mesh) in [("ground", Some(&body.ground)), ("sky", body.sky.as_ref())] {
                if let Some(mesh) = mesh
                    && !all_finite(bytemuck::cast_slice(&mesh.positions))
                {
                    return at(format!("a {name} vertex"));
                }
            }
            for (l, light) in body.lights.iter().enumerate() {
                if !all_finite(bytemuck::cast_slice(bytemuck::bytes_of(&light.uniform))) {
                    return at(format!("light {l}'s uniform {:?}", light.uniform));
                }
                for (name, colours) in [("ground", &light.ground), ("sky", &light.sky)] {
                    if let Some(i) = colours.iter().position(|c| !c.is_finite()) {
                        return at(format!("light {l}, {name} colour {i}: {:?}", colours[i]));
                    }
                }
                for (name, light_on_ground) in [
                    ("sunlight", &light.ground_sunlight),
                    ("skylight", &light.ground_skylight),
                ] {
                    if !all_finite(bytemuck::cast_slice(light_on_ground)) {
                        return at(format!("light {l}, the ground's {name}"));
                    }
                }
            }
        }
        let star = self
            .stars
            .iter()
            .position(|s| !all_finite(bytemuck::cast_slice(bytemuck::bytes_of(s))))?;
        Some(format!("star {star}: {:?}", self.stars[star]))
    }
}

fn all_finite(values: &[f32]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// The camera, which sits at the origin of the camera-relative frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraData {
    /// Rotation from camera space (x right, y up, looking down -z) to the
    /// world axes.
    pub orientation: Quat,
    /// Vertical field of view, radians.
    pub fov_y_radians: f32,
    /// Exposure `k`, dimensionless: the tone map shows radiance `L` as PBR
    /// Neutral of `k L`.
    pub exposure: f32,
    /// Height above the nearest body's sphere, metres: negative inside one,
    /// infinite with no bodies. No ground is nearer than this, so the
    /// renderer keeps its near plane closer, and ground a millimetre below
    /// is drawn.
    pub altitude_m: f32,
}

impl Default for CameraData {
    fn default() -> Self {
        Self {
            orientation: Quat::IDENTITY,
            fov_y_radians: 50f32.to_radians(),
            exposure: 1.0,
            altitude_m: f32::INFINITY,
        }
    }
}

/// One body: its meshes, per-body uniform and the colours for each light.
#[derive(Clone)]
pub struct BodyDraw {
    /// Stable identity, for caching GPU buffers between frames.
    pub body: Entity,
    pub uniform: BodyUniform,
    /// How the ground is painted, and where the camera is over it.
    pub surface: SurfaceUniform,
    /// The picture that paints the albedo, if the scene gives one.
    pub albedo_map: Option<AlbedoMap>,
    /// The ground sphere, vertex positions in the body frame, metres.
    pub ground: Arc<ShellMesh>,
    /// The sky shell at the top radius; `None` for airless bodies.
    pub sky: Option<Arc<ShellMesh>>,
    /// One entry per light in the selection; their contributions add.
    pub lights: Vec<BodyLight>,
}

/// One light as it reaches one body.
#[derive(Clone)]
pub struct BodyLight {
    pub uniform: LightUniform,
    /// Per-vertex scattering of the ground mesh, for unit intensity; empty
    /// for airless bodies.
    pub ground: Arc<Vec<Scattering>>,
    /// Per-vertex scattering of the sky mesh, for unit intensity; empty for
    /// airless bodies.
    pub sky: Arc<Vec<Scattering>>,
    /// Transmittance from each ground vertex toward the light, RGB, zero in
    /// the planet's shadow: the sunlight that reaches the surface. Empty for
    /// airless bodies, whose surface gets the full irradiance.
    pub ground_sunlight: Arc<Vec<Vec3>>,
    /// Irradiance from the sky on each ground vertex for unit irradiance,
    /// RGB, every order scattered; empty for airless bodies and with a
    /// single order, which leave the ground lit by the light alone.
    pub ground_skylight: Arc<Vec<Vec3>>,
    /// Changes whenever `ground` or `sky` changes, so unchanged colours are
    /// not uploaded again.
    pub revision: u64,
}

/// Per-body shader constants. Mirrored in shaders/body.wgsl as `Body`.
///
/// The camera is subtracted from the vertices in the body frame, before
/// the rotation, and in two parts: a vertex near the camera then keeps its
/// millimetres however far both are from the body's centre, where a
/// translation by `body - camera` in f32 would round them to the float
/// spacing of the body's radius.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct BodyUniform {
    /// Body frame to world axes: the body's rotation alone.
    pub world_from_body: [[f32; 4]; 4],
    /// The camera in the body frame, metres: the nearest f32 (xyz) and
    /// what is left of it (xyz of `camera_low`); w unused.
    pub camera_high: [f32; 4],
    pub camera_low: [f32; 4],
    /// Surface albedo, linear RGB; w unused.
    pub albedo: [f32; 4],
    /// Planet radius (m), top radius (m, equal to the planet radius when
    /// airless), Mie asymmetry g, and 1.0 if there is an atmosphere else 0.0.
    pub shape: [f32; 4],
}

/// Cube faces of a surface's bake, texels a side: about the body's radius
/// on screen, so that a texel is about a pixel at the disc's centre, a power
/// of two between these.
pub const MIN_BAKE_TEXELS: u32 = 16;
pub const MAX_BAKE_TEXELS: u32 = 256;
/// Mip levels of every bake, whatever its size; the bake shader's targets
/// (`BAKE_TARGETS` in shaders/surface_bake.wgsl) are six faces for each.
pub const BAKE_LEVELS: u32 = 4;

/// The bit of `SurfaceUniform::kind[0]` that says the albedo comes from
/// the body's `AlbedoMap`.
pub const ALBEDO_MAP_KIND: u32 = 8;

/// A body's procedural ground as `Surface` in shaders/surface.wgsl reads
/// it: the generator for the bake, and the camera's place over the ground
/// for the detail finer than the bake, which the ground shader adds per
/// pixel. Kind 0 paints the flat `BodyUniform::albedo`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SurfaceUniform {
    /// The generator (0 none, then `SurfaceGenerator::kind`, plus
    /// [`ALBEDO_MAP_KIND`] where a picture paints the albedo), its seed,
    /// the bake's cube faces in texels a side, and the bake's mip levels.
    pub kind: [u32; 4],
    /// `SurfaceGenerator::threshold` and `ice_sine`, the share of cells
    /// with craters (Cratered) or the contrast (Hazy), and the hills' slope.
    pub params: [f32; 4],
    /// Hazy's mean albedo, linear RGB; the body's radius, metres, in w.
    pub colour: [f32; 4],
    /// The camera's nadir, a unit vector in the body frame, and its
    /// distance from the body's centre, metres, in w.
    pub nadir: [f32; 4],
    /// For each octave of the hills, the lattice cell that holds the nadir
    /// (wrapping u32 as the CPU reference's `cell_of`; w unused) and where
    /// in the cell it lies, in [0, 1]^3: worked out in f64 here, so that the
    /// shader's f32 needs only the small offset from the nadir.
    pub anchor_cell: [[u32; 4]; RELIEF_OCTAVES],
    pub anchor_fraction: [[f32; 4]; RELIEF_OCTAVES],
}

impl SurfaceUniform {
    /// The ground of a body of `radius_m` shaped by `generator` and
    /// painted by it or, with `albedo_map`, by the body's picture (with
    /// neither, its flat albedo), baked `bake_texels` a side, with the
    /// camera at `camera_in_body` (body frame, metres).
    pub fn new(
        generator: Option<&SurfaceGenerator>,
        albedo_map: bool,
        radius_m: f32,
        camera_in_body: DVec3,
        bake_texels: u32,
    ) -> Self {
        let map_flag = if albedo_map { ALBEDO_MAP_KIND } else { 0 };
        let Some(generator) = generator else {
            if !albedo_map {
                return Self::zeroed();
            }
            // A picture on a smooth sphere.
            let mut uniform = Self::new(None, false, radius_m, camera_in_body, bake_texels);
            uniform.kind = [map_flag, 0, bake_texels, BAKE_LEVELS];
            uniform.colour[3] = radius_m;
            return uniform;
        };
        let third = match generator.spec {
            crate::surface::SurfaceSpec::Cratered { craters, .. } => craters,
            crate::surface::SurfaceSpec::Hazy { contrast, .. } => contrast,
            _ => 0.0,
        };
        let colour = match generator.spec {
            crate::surface::SurfaceSpec::Hazy { colour, .. } => Vec3::from(colour),
            _ => Vec3::ZERO,
        };
        let distance = camera_in_body.length();
        let nadir = if distance > 0.0 && distance.is_finite() {
            camera_in_body / distance
        } else {
            DVec3::Y
        };
        let mut anchor_cell = [[0; 4]; RELIEF_OCTAVES];
        let mut anchor_fraction = [[0.0; 4]; RELIEF_OCTAVES];
        for octave in 0..RELIEF_OCTAVES {
            let q = nadir * f64::from(BASE_FREQUENCY) * 2f64.powi(octave as i32);
            let floor = q.floor();
            anchor_cell[octave] = [
                floor.x as i32 as u32,
                floor.y as i32 as u32,
                floor.z as i32 as u32,
                0,
            ];
            // Rounding to f32 can reach 1, which the noise takes as the
            // next cell's 0: the same value.
            anchor_fraction[octave] = (q - floor).as_vec3().extend(0.0).to_array();
        }
        Self {
            kind: [
                generator.kind() | map_flag,
                generator.seed(),
                bake_texels,
                BAKE_LEVELS,
            ],
            params: [
                generator.threshold,
                generator.ice_sine,
                third,
                generator.slope(),
            ],
            colour: colour.extend(radius_m).to_array(),
            nadir: nadir.as_vec3().extend(distance as f32).to_array(),
            anchor_cell,
            anchor_fraction,
        }
    }

    /// Whether two uniforms bake the same textures: the same generator and
    /// size, wherever the camera is.
    pub fn bakes_like(&self, other: &SurfaceUniform) -> bool {
        self.kind == other.kind && self.params == other.params && self.colour == other.colour
    }
}

/// The bake's face size for a body that spans `radius_px` pixels on
/// screen.
pub fn bake_texels(radius_px: f64) -> u32 {
    // NaN and negative sizes read as nothing, an infinite one (from inside
    // the sphere) as the largest.
    let texels = if radius_px > 0.0 {
        (radius_px.min(f64::from(MAX_BAKE_TEXELS)) as u32).next_power_of_two()
    } else {
        MIN_BAKE_TEXELS
    };
    texels.clamp(MIN_BAKE_TEXELS, MAX_BAKE_TEXELS)
}

/// The angular radius of a sphere of `radius_m` at `distance_m` from the
/// camera, in pixels; infinite from inside it.
fn radius_px(camera: &Camera, viewport: &Viewport, distance_m: f64, radius_m: f64) -> f64 {
    if distance_m <= radius_m {
        return f64::INFINITY;
    }
    let pixel_rad = camera.fov_y_rad / f64::from(viewport.height_px.max(1));
    (radius_m / distance_m).asin() / pixel_rad
}

impl BodyUniform {
    /// The constants of a body turned by `world_from_body`, with the camera
    /// at `camera_in_body` (body frame, metres).
    pub fn new(
        world_from_body: Quat,
        camera_in_body: DVec3,
        albedo: Vec3,
        shape: [f32; 4],
    ) -> Self {
        let high = camera_in_body.as_vec3();
        let low = (camera_in_body - high.as_dvec3()).as_vec3();
        Self {
            world_from_body: Mat4::from_quat(world_from_body).to_cols_array_2d(),
            camera_high: high.extend(0.0).to_array(),
            camera_low: low.extend(0.0).to_array(),
            albedo: albedo.extend(0.0).to_array(),
            shape,
        }
    }

    /// Camera-relative world position (metres) of a body-frame vertex, as
    /// `world_position` in shaders/body.wgsl computes it.
    pub fn world_position(&self, vertex: Vec3) -> Vec3 {
        let high = Vec4::from(self.camera_high).truncate();
        let low = Vec4::from(self.camera_low).truncate();
        let rotation = Mat4::from_cols_array_2d(&self.world_from_body);
        rotation.transform_vector3((vertex - high) - low)
    }

    /// Distance from the camera to the body's centre, metres.
    pub fn camera_distance_m(&self) -> f32 {
        Vec4::from(self.camera_high).truncate().length()
    }
}

/// The most occluders one light's eclipse of one body passes to the
/// ground shader; the broad phase rarely finds more than one.
pub const MAX_OCCLUDERS: usize = 4;

/// Per-light shader constants. Mirrored in shaders/body.wgsl as `Light`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LightUniform {
    /// Unit vector from the body toward the light, world axes; w unused.
    pub to_light: [f32; 4],
    /// Irradiance at the body, linear RGB, in the renderer's units
    /// (W/m² scaled so that the Sun at 1 AU is 20); w unused.
    pub irradiance: [f32; 4],
    /// The star, its centre relative to the camera (world axes, metres)
    /// and its radius (metres) in w; w is 0 for a light with no disc.
    pub star: [f32; 4],
    /// The spheres that may hide part of the star from the body, as
    /// `star`; w is 0 past the last. The ground shades their eclipse per
    /// pixel.
    pub occluders: [[f32; 4]; MAX_OCCLUDERS],
}

/// A star as an emissive disc, drawn as one instance. Mirrored in
/// shaders/star.wgsl as `StarIn`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct StarDraw {
    /// Centre relative to the camera, world axes, metres; w is the radius in
    /// metres.
    pub centre_radius: [f32; 4],
    /// Radiance of the disc, linear RGB, in the renderer's units; w is the
    /// share of the disc the camera sees past the bodies in front of it,
    /// which dims the glow (the bodies drawn over the disc hide the rest).
    pub radiance: [f32; 4],
}

/// What `extract_frame` reads of a planet or moon.
type DrawnBody<'a> = (
    &'a WorldPosition,
    &'a Orientation,
    &'a Radius,
    &'a Surface,
    &'a Shells,
    Option<&'a Atmosphere>,
    Option<&'a SurfaceGenerator>,
    Option<&'a AlbedoMap>,
);

/// Writes [`FrameData`] from the world: every visible body relative to the
/// camera in f32, with its meshes, colours and lights, and every star.
#[allow(clippy::too_many_arguments)]
pub fn extract_frame(
    camera: Res<Camera>,
    viewport: Res<Viewport>,
    selection: Res<LightSelection>,
    custom: Res<CustomLight>,
    system: Res<SolarSystem>,
    bodies: Query<DrawnBody>,
    stars: Query<(&WorldPosition, &Light)>,
    spheres: Query<(&WorldPosition, &Radius)>,
    shells: Query<(&Shell, Option<&VertexColours>)>,
    mut frame: ResMut<FrameData>,
    mut timings: ResMut<Timings>,
) {
    let start = std::time::Instant::now();
    let frame = &mut *frame;
    frame.camera = CameraData {
        orientation: camera.orientation.as_quat(),
        fov_y_radians: camera.fov_y_rad as f32,
        exposure: camera.exposure,
        altitude_m: system
            .bodies
            .iter()
            .filter_map(|&body| spheres.get(body).ok())
            .map(|(centre, radius)| (camera.position - centre.0).length() - radius.0)
            .fold(f64::INFINITY, f64::min) as f32,
    };
    frame.bodies.clear();
    let empty: Arc<Vec<Scattering>> = Arc::default();
    let no_sunlight: Arc<Vec<Vec3>> = Arc::default();
    let occluders = occluders(&system, &spheres);
    for &body in &system.bodies {
        let Ok((
            position,
            orientation,
            radius,
            surface,
            body_shells,
            atmosphere,
            generator,
            albedo_map,
        )) = bodies.get(body)
        else {
            continue;
        };
        let top_radius = atmosphere.map_or(radius.0, |a| a.top_radius as f64);
        if !sphere_visible(&camera, &viewport, position.0, top_radius, MIN_VISIBLE_PX) {
            continue;
        }
        let Ok((ground, ground_colours)) = shells.get(body_shells.ground) else {
            continue;
        };
        let sky = body_shells.sky.and_then(|sky| shells.get(sky).ok());
        let lights = incident_lights(*selection, &custom, &system, &stars, position.0);
        let lights = lights
            .iter()
            .map(|light| {
                let target = Occluder {
                    centre: position.0,
                    radius: top_radius,
                };
                let relative = |o: Occluder| {
                    (o.centre - camera.position)
                        .as_vec3()
                        .extend(o.radius as f32)
                        .to_array()
                };
                let eclipse = eclipse_candidates(light, target, &occluders, &spheres);
                let mut uniform = LightUniform {
                    to_light: light.to_light.as_vec3().extend(0.0).to_array(),
                    irradiance: light.irradiance.extend(0.0).to_array(),
                    star: [0.0; 4],
                    occluders: [[0.0; 4]; MAX_OCCLUDERS],
                };
                if let Some((star, candidates)) = eclipse {
                    uniform.star = relative(star);
                    for (slot, occluder) in uniform.occluders.iter_mut().zip(candidates) {
                        *slot = relative(occluder);
                    }
                }
                let find = |colours: Option<&VertexColours>| {
                    colours
                        .and_then(|c| c.lights.iter().find(|l| l.source == light.source).cloned())
                };
                let ground_light = find(ground_colours);
                let sky_light = sky.and_then(|(_, colours)| find(colours));
                BodyLight {
                    uniform,
                    ground: ground_light
                        .as_ref()
                        .map_or(empty.clone(), |l| l.scattering.clone()),
                    sky: sky_light
                        .as_ref()
                        .map_or(empty.clone(), |l| l.scattering.clone()),
                    ground_sunlight: ground_light
                        .as_ref()
                        .map_or(no_sunlight.clone(), |l| l.sunlight.clone()),
                    ground_skylight: ground_light
                        .as_ref()
                        .map_or(no_sunlight.clone(), |l| l.skylight.clone()),
                    // Revisions only grow, so the larger one changes
                    // whenever either shell's colours do.
                    revision: ground_light
                        .map_or(0, |l| l.revision)
                        .max(sky_light.map_or(0, |l| l.revision)),
                }
            })
            .collect();
        let camera_in_body = orientation.0.inverse() * (camera.position - position.0);
        let shape = match atmosphere {
            Some(a) => [a.planet_radius, a.top_radius, a.mie_g, 1.0],
            None => [radius.0 as f32, radius.0 as f32, 0.0, 0.0],
        };
        frame.bodies.push(BodyDraw {
            body,
            uniform: BodyUniform::new(
                orientation.0.as_quat(),
                camera_in_body,
                surface.albedo,
                shape,
            ),
            surface: SurfaceUniform::new(
                generator,
                albedo_map.is_some(),
                radius.0 as f32,
                camera_in_body,
                bake_texels(radius_px(
                    &camera,
                    &viewport,
                    camera_in_body.length(),
                    radius.0,
                )),
            ),
            albedo_map: albedo_map.cloned(),
            ground: ground.mesh.clone(),
            sky: sky.map(|(shell, _)| shell.mesh.clone()),
            lights,
        });
    }
    frame.stars.clear();
    for &star in &system.stars {
        let (Ok((position, light)), Ok((_, radius))) = (stars.get(star), spheres.get(star)) else {
            continue;
        };
        let centre = (position.0 - camera.position).as_vec3();
        let seen = visible_fraction(camera.position, position.0, radius.0, &occluders);
        frame.stars.push(StarDraw {
            centre_radius: centre.extend(radius.0 as f32).to_array(),
            // Compressed orbits bring the star closer than its light says,
            // so its disc looks wider than it would; dimming the disc by the
            // square of the compression keeps the light it sends the camera
            // equal to the irradiance the bodies receive.
            radiance: (light.disc_radiance(radius.0) * (system.distance_scale.powi(2) as f32))
                .extend(seen as f32)
                .to_array(),
        });
    }
    timings.record("extract_frame", start);
}
