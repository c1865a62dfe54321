//! The tone map, drawn by `shaders/tonemap.wgsl`: HDR radiance `L` times
//! the exposure `k`, through [`pbr_neutral`], sRGB encoded.
//!
//! Khronos PBR Neutral is the curve because it leaves colours alone where
//! they fit (linear up to 0.76, so an atmosphere's hue and saturation read
//! true) and compresses only the highlights, keeping their hue as it
//! desaturates them toward white, where `1 - exp(-k L)` per channel pinned
//! a bright sky's strongest channel at white; AgX and ACES reshape every
//! tone, and ACES also shifts hues. Its toe is left out: it takes a share
//! of a pixel's dimmest channel off all three, so light added to a dark,
//! coloured sky (a second order of scattering at dusk) could darken it.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::{PipelineSpec, PixelRect, RenderError, UniformBuffer, pipeline, shader};

/// One view's tone-map constants. Mirrored in shaders/tonemap.wgsl as
/// `Tonemap`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub(super) struct TonemapUniform {
    /// Exposure k, dimensionless: the tone curve's input is `k L`.
    pub exposure: f32,
    /// 1 when the output format is linear, so the shader encodes sRGB;
    /// 0 when the hardware does.
    pub encode_srgb: u32,
    /// Top-left corner of the output rectangle, pixels, where the HDR
    /// texture's first texel lands.
    pub origin_px: [u32; 2],
}

/// The tone map's bind group layout and a pipeline per output format.
pub(crate) struct Tonemap {
    layout: wgpu::BindGroupLayout,
    pipelines: Vec<(wgpu::TextureFormat, wgpu::RenderPipeline)>,
}

impl Tonemap {
    pub fn new(device: &wgpu::Device, output_formats: &[wgpu::TextureFormat]) -> Self {
        let stages = wgpu::ShaderStages::FRAGMENT;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tonemap"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: stages,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: stages,
                    ty: wgpu::BindingType::Texture {
                        // Read with textureLoad, one texel per pixel, so
                        // no filtering is needed.
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let module = shader::module(device, shader::TONEMAP);
        let mut pipelines = Vec::new();
        for &format in output_formats {
            if pipelines.iter().any(|(built, _)| *built == format) {
                continue;
            }
            let spec = PipelineSpec {
                label: "tonemap",
                module: &module,
                layouts: &[&layout],
                vertex: "vs_main",
                fragment: "fs_main",
                buffers: &[],
                cull: None,
                depth: None,
                blend: None,
                format,
            };
            pipelines.push((format, pipeline(device, &spec)));
        }
        Self { layout, pipelines }
    }

    /// The pipeline into `format`, if one was built.
    pub fn pipeline(
        &self,
        format: wgpu::TextureFormat,
    ) -> Result<&wgpu::RenderPipeline, RenderError> {
        self.pipelines
            .iter()
            .find(|(built, _)| *built == format)
            .map(|(_, pipeline)| pipeline)
            .ok_or_else(|| RenderError::Format {
                format,
                built: self.pipelines.iter().map(|(built, _)| *built).collect(),
            })
    }

    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        constants: &Constants,
        hdr: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: constants.uniform.buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(hdr),
                },
            ],
        })
    }

    /// Writes every pixel of `rect` of `target`, a texture of `format`, and
    /// leaves the rest as it was, so that several views can share one
    /// target.
    pub fn draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
        rect: PixelRect,
        bind_group: &wgpu::BindGroup,
    ) -> Result<(), RenderError> {
        let pipeline = self.pipeline(format)?;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("tonemap"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let PixelRect {
            x,
            y,
            width,
            height,
        } = rect;
        pass.set_viewport(x as f32, y as f32, width as f32, height as f32, 0.0, 1.0);
        pass.set_scissor_rect(x, y, width, height);
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
        Ok(())
    }
}

/// One view's tone-map constants.
pub(crate) struct Constants {
    uniform: UniformBuffer<TonemapUniform>,
}

impl Constants {
    pub fn new(device: &wgpu::Device, output_format: wgpu::TextureFormat) -> Self {
        let value = TonemapUniform {
            exposure: 1.0,
            encode_srgb: u32::from(!output_format.is_srgb()),
            origin_px: [0; 2],
        };
        Self {
            uniform: UniformBuffer::new(device, "tonemap", value),
        }
    }

    /// Sets the exposure and the output rectangle's corner, pixels.
    pub fn set(&mut self, queue: &wgpu::Queue, exposure: f32, origin_px: [u32; 2]) {
        let value = TonemapUniform {
            exposure,
            origin_px,
            ..self.uniform.value()
        };
        self.uniform.set(queue, value);
    }
}

/// Where PBR Neutral's highlight compression starts. Mirrored in
/// shaders/tonemap.wgsl.
pub const START_COMPRESSION: f32 = 0.76;
/// How fast PBR Neutral desaturates the compressed highlights. Mirrored in
/// shaders/tonemap.wgsl.
pub(super) const DESATURATION: f32 = 0.15;
/// The largest tone-curve input, which is white to the last bit already.
/// Mirrored in shaders/tonemap.wgsl.
pub(super) const MAX_INPUT: f32 = 65504.0;

/// Khronos PBR Neutral of `input`, linear RGB already times the exposure,
/// without its toe: the CPU twin of the shader's `pbr_neutral`, for tests
/// and for the UI. Every output channel is below 1 for a finite input.
pub fn pbr_neutral(input: Vec3) -> Vec3 {
    let colour = input.max(Vec3::ZERO).min(Vec3::splat(MAX_INPUT));
    let peak = colour.max_element();
    if peak < START_COMPRESSION {
        return colour;
    }
    let d = 1.0 - START_COMPRESSION;
    let new_peak = 1.0 - d * d / (peak + d - START_COMPRESSION);
    let colour = colour * (new_peak / peak);
    let g = 1.0 - 1.0 / (DESATURATION * (peak - new_peak) + 1.0);
    colour.lerp(Vec3::splat(new_peak), g)
}
