//! Stars, drawn by `shaders/star.wgsl` as instanced camera-facing quads:
//! an emissive disc and a glow, drawn before the bodies, which paint over it.

use std::mem::size_of;

use orrery_systems::frame::StarDraw;

use super::{ADDITIVE, HDR_FORMAT, Layouts, PipelineSpec, pipeline, shader};

/// The instance buffer: `StarDraw`'s centre_radius and radiance.
const INSTANCE_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: size_of::<StarDraw>() as u64,
    step_mode: wgpu::VertexStepMode::Instance,
    attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4],
};

/// Two triangles per quad, from the vertex index alone.
const VERTICES_PER_STAR: u32 = 6;

pub(crate) struct Stars {
    pipeline: wgpu::RenderPipeline,
}

impl Stars {
    pub fn new(device: &wgpu::Device, layouts: &Layouts) -> Self {
        let module = shader::module(device, shader::STAR);
        Self {
            pipeline: pipeline(
                device,
                &PipelineSpec {
                    label: "stars",
                    module: &module,
                    layouts: &[&layouts.globals],
                    vertex: "vs_main",
                    fragment: "fs_main",
                    buffers: &[INSTANCE_LAYOUT],
                    cull: None,
                    // Drawn before the bodies, into a cleared depth buffer:
                    // equal as well as greater, so that a star rounded to
                    // depth 0 (on wgpu's GL backend) is still drawn.
                    depth: Some((wgpu::CompareFunction::GreaterEqual, false)),
                    blend: Some(ADDITIVE),
                    format: HDR_FORMAT,
                },
            ),
        }
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, instances: &Instances) {
        let Some((buffer, _)) = &instances.buffer else {
            return;
        };
        let Ok(count) = u32::try_from(instances.drawn.len()) else {
            return;
        };
        if count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_vertex_buffer(0, buffer.slice(..));
        pass.draw(0..VERTICES_PER_STAR, 0..count);
    }
}

/// One view's star instances, rewritten only when they change.
#[derive(Default)]
pub(crate) struct Instances {
    /// Holds `drawn` stars, with room for `capacity`.
    buffer: Option<(wgpu::Buffer, usize)>,
    drawn: Vec<StarDraw>,
}

impl Instances {
    pub fn prepare(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, stars: &[StarDraw]) {
        if stars == self.drawn.as_slice() {
            return;
        }
        match &self.buffer {
            Some((buffer, capacity)) if *capacity >= stars.len() => {
                queue.write_buffer(buffer, 0, bytemuck::cast_slice(stars));
            }
            _ if stars.is_empty() => self.buffer = None,
            _ => {
                // Room to grow, so that a few more stars need no new buffer.
                let capacity = stars.len().next_power_of_two();
                let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("stars"),
                    size: (capacity * size_of::<StarDraw>()) as u64,
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                queue.write_buffer(&buffer, 0, bytemuck::cast_slice(stars));
                self.buffer = Some((buffer, capacity));
            }
        }
        self.drawn = stars.to_vec();
    }
}
