//! Ground spheres, drawn by `shaders/ground.wgsl`: a depth pass for every
//! body, then one additive pass per light where the depth is equal.

use std::mem::size_of;

use glam::Vec3;

use super::cache::{BodyGpu, POSITION_LAYOUT, SCATTERING_LAYOUT};
use super::{ADDITIVE, HDR_FORMAT, Layouts, PipelineSpec, pipeline, shader};

/// Vertex buffer 2 of the ground: the sunlight reaching each vertex, RGB.
const SUNLIGHT_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: size_of::<Vec3>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![4 => Float32x3],
};

/// Vertex buffer 3 of the ground: the sky's irradiance on each vertex, RGB.
const SKYLIGHT_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    attributes: &wgpu::vertex_attr_array![6 => Float32x3],
    ..SUNLIGHT_LAYOUT
};

pub(crate) struct Ground {
    depth: wgpu::RenderPipeline,
    lit: wgpu::RenderPipeline,
}

impl Ground {
    pub fn new(device: &wgpu::Device, layouts: &Layouts) -> Self {
        let module = shader::module(device, shader::GROUND);
        let cull = Some(wgpu::Face::Back);
        Self {
            depth: pipeline(
                device,
                &PipelineSpec {
                    label: "ground depth",
                    module: &module,
                    layouts: &[&layouts.globals, &layouts.body],
                    vertex: "vs_depth",
                    fragment: "fs_depth",
                    buffers: &[POSITION_LAYOUT],
                    cull,
                    // Equal as well as greater: past about 10^7 m wgpu's GL
                    // backend, which remaps depth to [-1, 1], rounds every
                    // depth to 0, and a far body must still be drawn there.
                    depth: Some((wgpu::CompareFunction::GreaterEqual, true)),
                    blend: None,
                    format: HDR_FORMAT,
                },
            ),
            lit: pipeline(
                device,
                &PipelineSpec {
                    label: "ground lit",
                    module: &module,
                    layouts: &[
                        &layouts.globals,
                        &layouts.body,
                        &layouts.light,
                        &layouts.surface,
                    ],
                    vertex: "vs_lit",
                    fragment: "fs_lit",
                    buffers: &[
                        POSITION_LAYOUT,
                        SCATTERING_LAYOUT,
                        SUNLIGHT_LAYOUT,
                        SKYLIGHT_LAYOUT,
                    ],
                    cull,
                    depth: Some((wgpu::CompareFunction::Equal, false)),
                    blend: Some(ADDITIVE),
                    format: HDR_FORMAT,
                },
            ),
        }
    }

    pub fn draw_depth(&self, pass: &mut wgpu::RenderPass<'_>, body: &BodyGpu) {
        pass.set_pipeline(&self.depth);
        pass.set_bind_group(1, &body.uniform.bind_group, &[]);
        pass.set_vertex_buffer(0, body.ground.positions.slice(..));
        pass.set_index_buffer(body.ground.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..body.ground.index_count, 0, 0..1);
    }

    pub fn draw_lit(&self, pass: &mut wgpu::RenderPass<'_>, body: &BodyGpu) {
        pass.set_pipeline(&self.lit);
        pass.set_bind_group(1, &body.uniform.bind_group, &[]);
        pass.set_bind_group(3, &body.surface.bind_group, &[]);
        pass.set_vertex_buffer(0, body.ground.positions.slice(..));
        pass.set_index_buffer(body.ground.indices.slice(..), wgpu::IndexFormat::Uint32);
        for light in &body.lights {
            pass.set_bind_group(2, &light.uniform.bind_group, &[]);
            pass.set_vertex_buffer(1, light.ground.slice(..));
            pass.set_vertex_buffer(2, light.sunlight.slice(..));
            pass.set_vertex_buffer(3, light.skylight.slice(..));
            pass.draw_indexed(0..body.ground.index_count, 0, 0..1);
        }
    }
}
