//! GPU copies of the frame data, kept per body between frames: meshes are
//! uploaded once per mesh, colours again only when a light's revision
//! changes, and uniforms only when their values change.

use std::collections::HashMap;
use std::mem::size_of;
use std::sync::Arc;

use bevy_ecs::entity::Entity;
use glam::Vec3;
use orrery_systems::atmosphere::Scattering;
use orrery_systems::frame::{BodyDraw, BodyLight, BodyUniform, LightUniform, ShellMesh};
use wgpu::util::DeviceExt;

use super::surface::{Baker, SurfaceGpu};
use super::{ColourKind, FrameError, FrameProblem, Layouts, Uniform};

/// Vertex buffer 0 of the ground and the sky: body-frame position, metres.
pub(crate) const POSITION_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: size_of::<Vec3>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![0 => Float32x3],
};

/// Vertex buffer 1 of the ground and the sky: `Scattering`'s rayleigh, mie,
/// transmittance and multiple, at locations 1, 2, 3 and 5.
pub(crate) const SCATTERING_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: size_of::<Scattering>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![
        1 => Float32x3,
        2 => Float32x3,
        3 => Float32x3,
        5 => Float32x3,
    ],
};

// The layout above reads four tightly packed RGB triples.
const _: () = assert!(size_of::<Scattering>() == 12 * size_of::<f32>());

/// A sphere mesh on the GPU, with the `Arc` it came from so that a new mesh
/// is told from the same one by pointer.
pub(crate) struct Mesh {
    source: Arc<ShellMesh>,
    pub positions: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
}

impl Mesh {
    fn new(device: &wgpu::Device, body: Entity, mesh: &Arc<ShellMesh>) -> Result<Self, FrameError> {
        let error = |problem| FrameError { body, problem };
        let (vertices, indices) = (mesh.positions.len(), mesh.indices.len());
        if vertices == 0 || indices == 0 || !indices.is_multiple_of(3) {
            return Err(error(FrameProblem::NotTriangles { vertices, indices }));
        }
        // wgpu does not check indexed draws against the vertex buffer.
        if let Some(&index) = mesh.indices.iter().find(|&&i| i as usize >= vertices) {
            return Err(error(FrameProblem::IndexOutOfRange { index, vertices }));
        }
        let index_count =
            u32::try_from(indices).map_err(|_| error(FrameProblem::TooManyIndices { indices }))?;
        Ok(Self {
            source: Arc::clone(mesh),
            positions: vertex_buffer(device, "positions", bytemuck::cast_slice(&mesh.positions)),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("indices"),
                contents: bytemuck::cast_slice(&mesh.indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            index_count,
        })
    }

    fn vertex_count(&self) -> usize {
        self.source.positions.len()
    }
}

/// One light's uniform and colours for one body.
pub(crate) struct LightGpu {
    pub uniform: Uniform<LightUniform>,
    revision: u64,
    /// Per ground vertex `Scattering` (`Scattering::NONE` when airless).
    pub ground: wgpu::Buffer,
    /// Per ground vertex sunlight, RGB (one when airless).
    pub sunlight: wgpu::Buffer,
    /// Per ground vertex skylight for unit irradiance, RGB (zero when
    /// airless or scattering once).
    pub skylight: wgpu::Buffer,
    /// Per sky vertex `Scattering`; `None` without a sky.
    pub sky: Option<wgpu::Buffer>,
}

pub(crate) struct BodyGpu {
    pub uniform: Uniform<BodyUniform>,
    pub surface: SurfaceGpu,
    pub ground: Mesh,
    pub sky: Option<Mesh>,
    pub lights: Vec<LightGpu>,
    /// The frame that last drew this body, to drop bodies no longer drawn.
    frame: u64,
}

#[derive(Default)]
pub(crate) struct BodyCache {
    bodies: HashMap<Entity, BodyGpu>,
    frame: u64,
}

impl BodyCache {
    pub fn get(&self, body: Entity) -> Option<&BodyGpu> {
        self.bodies.get(&body)
    }

    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layouts: &Layouts,
        baker: &Baker,
        draws: &[BodyDraw],
    ) -> Result<(), FrameError> {
        self.frame += 1;
        for draw in draws {
            let stale = self.bodies.get(&draw.body).is_some_and(|gpu| {
                !Arc::ptr_eq(&gpu.ground.source, &draw.ground)
                    || gpu.sky.as_ref().map(|sky| &sky.source).map(Arc::as_ptr)
                        != draw.sky.as_ref().map(Arc::as_ptr)
            });
            if stale {
                self.bodies.remove(&draw.body);
            }
            let gpu = match self.bodies.entry(draw.body) {
                std::collections::hash_map::Entry::Occupied(entry) => entry.into_mut(),
                std::collections::hash_map::Entry::Vacant(entry) => entry.insert(BodyGpu {
                    uniform: Uniform::new(device, &layouts.body, "body", draw.uniform),
                    surface: SurfaceGpu::new(
                        device,
                        queue,
                        layouts,
                        baker,
                        &draw.surface,
                        draw.albedo_map.as_ref(),
                    ),
                    ground: Mesh::new(device, draw.body, &draw.ground)?,
                    sky: match &draw.sky {
                        Some(sky) => Some(Mesh::new(device, draw.body, sky)?),
                        None => None,
                    },
                    lights: Vec::new(),
                    frame: 0,
                }),
            };
            gpu.frame = self.frame;
            gpu.uniform.set(queue, draw.uniform);
            gpu.surface.update(
                device,
                queue,
                layouts,
                baker,
                &draw.surface,
                draw.albedo_map.as_ref(),
            );
            gpu.lights.truncate(draw.lights.len());
            for (index, light) in draw.lights.iter().enumerate() {
                match gpu.lights.get_mut(index) {
                    Some(cached) => {
                        cached.uniform.set(queue, light.uniform);
                        if cached.revision != light.revision {
                            let colours =
                                Colours::new(draw.body, &gpu.ground, gpu.sky.as_ref(), light)?;
                            colours.upload(queue, cached);
                            cached.revision = light.revision;
                        }
                    }
                    None => {
                        let colours =
                            Colours::new(draw.body, &gpu.ground, gpu.sky.as_ref(), light)?;
                        gpu.lights.push(colours.create(device, layouts, light));
                    }
                }
            }
        }
        let frame = self.frame;
        self.bodies.retain(|_, gpu| gpu.frame == frame);
        Ok(())
    }
}

/// One light's colours, checked against the meshes and with the airless
/// defaults filled in.
struct Colours<'a> {
    ground: std::borrow::Cow<'a, [Scattering]>,
    sunlight: std::borrow::Cow<'a, [Vec3]>,
    skylight: std::borrow::Cow<'a, [Vec3]>,
    sky: Option<&'a [Scattering]>,
}

impl<'a> Colours<'a> {
    fn new(
        body: Entity,
        ground: &Mesh,
        sky: Option<&Mesh>,
        light: &'a BodyLight,
    ) -> Result<Self, FrameError> {
        let vertices = ground.vertex_count();
        let count = |colours, found: usize, expected: usize| {
            if found == expected {
                Ok(())
            } else {
                Err(FrameError {
                    body,
                    problem: FrameProblem::ColourCount {
                        colours,
                        found,
                        expected,
                    },
                })
            }
        };
        // Airless bodies send no colours: no scattering, full sunlight.
        let ground_colours = if light.ground.is_empty() {
            vec![Scattering::NONE; vertices].into()
        } else {
            count(ColourKind::Ground, light.ground.len(), vertices)?;
            light.ground.as_slice().into()
        };
        let sunlight = if light.ground_sunlight.is_empty() {
            vec![Vec3::ONE; vertices].into()
        } else {
            count(ColourKind::Sunlight, light.ground_sunlight.len(), vertices)?;
            light.ground_sunlight.as_slice().into()
        };
        // No skylight with one order, nor without air.
        let skylight = if light.ground_skylight.is_empty() {
            vec![Vec3::ZERO; vertices].into()
        } else {
            count(ColourKind::Skylight, light.ground_skylight.len(), vertices)?;
            light.ground_skylight.as_slice().into()
        };
        let sky = match sky {
            Some(sky) => {
                count(ColourKind::Sky, light.sky.len(), sky.vertex_count())?;
                Some(light.sky.as_slice())
            }
            None => None,
        };
        Ok(Self {
            ground: ground_colours,
            sunlight,
            skylight,
            sky,
        })
    }

    fn create(&self, device: &wgpu::Device, layouts: &Layouts, light: &BodyLight) -> LightGpu {
        LightGpu {
            uniform: Uniform::new(device, &layouts.light, "light", light.uniform),
            revision: light.revision,
            ground: vertex_buffer(device, "ground colours", bytemuck::cast_slice(&self.ground)),
            sunlight: vertex_buffer(device, "sunlight", bytemuck::cast_slice(&self.sunlight)),
            skylight: vertex_buffer(device, "skylight", bytemuck::cast_slice(&self.skylight)),
            sky: self
                .sky
                .map(|sky| vertex_buffer(device, "sky colours", bytemuck::cast_slice(sky))),
        }
    }

    /// Rewrites the buffers in place: the meshes, and so the sizes and
    /// whether there is a sky, are unchanged, since a new mesh drops the
    /// body's whole cache entry.
    fn upload(&self, queue: &wgpu::Queue, gpu: &LightGpu) {
        queue.write_buffer(&gpu.ground, 0, bytemuck::cast_slice(&self.ground));
        queue.write_buffer(&gpu.sunlight, 0, bytemuck::cast_slice(&self.sunlight));
        queue.write_buffer(&gpu.skylight, 0, bytemuck::cast_slice(&self.skylight));
        if let (Some(buffer), Some(sky)) = (&gpu.sky, self.sky) {
            queue.write_buffer(buffer, 0, bytemuck::cast_slice(sky));
        }
    }
}

fn vertex_buffer(device: &wgpu::Device, label: &str, contents: &[u8]) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
    })
}
