//! The procedural ground on the GPU: each body's generator baked by
//! `shaders/surface_bake.wgsl` into two cube textures (albedo and height;
//! slope and height), one prefiltered picture per mip level, which the
//! ground shader samples per pixel and refines with the octaves finer than
//! a texel.
//!
//! A bake is redone only when the generator changes or the body's size on
//! screen outgrows it (or shrinks to a quarter of it), so a flight toward a
//! world bakes it a few times and a frame that changes nothing bakes none.

use std::mem::size_of;

use std::sync::{Arc, OnceLock};

use bytemuck::{Pod, Zeroable};
use orrery_systems::albedo_map::{AlbedoMap, srgb_to_linear};
use orrery_systems::frame::{BAKE_LEVELS, MAX_BAKE_TEXELS, SurfaceUniform};
use wgpu::util::DeviceExt;

use super::shader;
use super::{Layouts, UniformBuffer, texture_2d};

/// What the bake stores per texel: linear albedo, and slope and height.
pub const BAKE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// One face and level of a bake, and where it lies in the atlas the bake
/// draws into, as `BakeTarget` in shaders/surface_bake.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub(crate) struct BakeTarget {
    pub face: u32,
    pub level: u32,
    pub texels: u32,
    /// The atlas row where the level starts; its six faces lie side by
    /// side from column 0.
    pub row: u32,
}

/// Paint pipelines, one for each value of `SurfaceUniform::kind[0] & 7`:
/// a picture alone (0), then `SurfaceGenerator::kind`.
const PAINTERS: usize = 5;

/// The bake's pipelines (a generator's, then the slopes from its heights)
/// and the layouts of their group 0.
pub struct Baker {
    /// Each specialised on its generator and made when a bake first needs
    /// it: llvmpipe's GL compiles one shader holding every generator far
    /// more slowly than one for each.
    paint: [OnceLock<wgpu::RenderPipeline>; PAINTERS],
    slope: wgpu::RenderPipeline,
    module: wgpu::ShaderModule,
    paint_layout: wgpu::PipelineLayout,
    paint_group: wgpu::BindGroupLayout,
    slope_group: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    /// Repeats across the date line.
    picture_sampler: wgpu::Sampler,
    /// The atlas of the largest bake, made with the first and kept: a
    /// texture of a few megabytes made and dropped at every bake grew the
    /// allocator's heap on llvmpipe's GL.
    atlas: OnceLock<wgpu::Texture>,
}

impl Baker {
    pub fn new(device: &wgpu::Device) -> Self {
        // The generator, then every face and level, which the vertex
        // shader reads.
        let uniform = |binding, visibility| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let (generator, targets) = (
            uniform(0, wgpu::ShaderStages::FRAGMENT),
            uniform(1, wgpu::ShaderStages::VERTEX),
        );
        let paint_group = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("surface bake"),
            entries: &[
                generator,
                targets,
                texture_entry(4, wgpu::TextureViewDimension::D2),
                sampler_entry(5),
            ],
        });
        let slope_group = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("surface slope"),
            entries: &[generator, targets, cube_entry(2), sampler_entry(3)],
        });
        let layout = |label, group: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(group)],
                immediate_size: 0,
            })
        };
        let module = shader::module(device, shader::SURFACE_BAKE);
        let slope = bake_pipeline(
            device,
            &module,
            &layout("surface slope", &slope_group),
            "fs_slope",
            &[],
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("surface"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let picture_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("albedo map"),
            address_mode_u: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        Self {
            paint: Default::default(),
            slope,
            paint_layout: layout("surface bake", &paint_group),
            module,
            paint_group,
            slope_group,
            sampler,
            picture_sampler,
            atlas: OnceLock::new(),
        }
    }

    /// A texture for an atlas `size` texels, the kept one where it fits.
    fn atlas_texture(&self, device: &wgpu::Device, size: (u32, u32)) -> wgpu::Texture {
        let largest = Atlas::size(MAX_BAKE_TEXELS, BAKE_LEVELS);
        if size.0 > largest.0 || size.1 > largest.1 {
            return atlas_texture(device, size);
        }
        self.atlas
            .get_or_init(|| atlas_texture(device, largest))
            .clone()
    }

    /// The paint pipeline of `generator`'s kind; a kind past the known
    /// ones paints as none does.
    fn painter(&self, device: &wgpu::Device, generator: &SurfaceUniform) -> &wgpu::RenderPipeline {
        let kind = Some((generator.kind[0] & 7) as usize)
            .filter(|&kind| kind < PAINTERS)
            .unwrap_or(0);
        self.paint[kind].get_or_init(|| {
            let constants = [("GENERATOR", kind as f64)];
            bake_pipeline(
                device,
                &self.module,
                &self.paint_layout,
                "fs_bake",
                &constants,
            )
        })
    }
}

/// A pipeline of `fragment` in shaders/surface_bake.wgsl into a bake's
/// atlas.
fn bake_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    fragment: &str,
    constants: &[(&str, f64)],
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(fragment),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_bake"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fragment),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                ..Default::default()
            },
            targets: &[Some(wgpu::ColorTargetState {
                format: BAKE_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn cube_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    texture_entry(binding, wgpu::TextureViewDimension::Cube)
}

fn texture_entry(
    binding: u32,
    view_dimension: wgpu::TextureViewDimension,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension,
            multisampled: false,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

/// A bake's two cube textures, `texels` a side with `levels` mip levels.
pub struct Bake {
    pub albedo: wgpu::Texture,
    pub relief: wgpu::Texture,
    pub texels: u32,
    pub levels: u32,
}

impl Bake {
    /// Textures for a bake; call [`Bake::record`] to fill them.
    pub fn new(device: &wgpu::Device, texels: u32, levels: u32) -> Self {
        let texture = |label| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: texels,
                    height: texels,
                    depth_or_array_layers: 6,
                },
                mip_level_count: levels,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: BAKE_FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_DST
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        };
        Self {
            albedo: texture("surface albedo"),
            relief: texture("surface relief"),
            texels,
            levels,
        }
    }

    /// Records the passes that paint every face and level with
    /// `generator` (whose own texel count and levels are ignored): the
    /// albedo and height of every level first, then the slopes, which read
    /// across the faces' edges. Each pass draws every face and level into
    /// one atlas, copied into the cube after it: a software adapter spends
    /// more on a pass than on the texels of a small one.
    pub fn record(
        &self,
        device: &wgpu::Device,
        baker: &Baker,
        encoder: &mut wgpu::CommandEncoder,
        generator: &SurfaceUniform,
        albedo_map: &wgpu::TextureView,
    ) {
        let generator_buffer = UniformBuffer::new(device, "surface generator", *generator);
        let atlas = Atlas::new(device, baker, self.texels, self.levels);
        let bind_group = |layout, (binding, texture, sampler)| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("surface bake"),
                layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: generator_buffer.buffer.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: atlas.targets_buffer.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding,
                        resource: wgpu::BindingResource::TextureView(texture),
                    },
                    wgpu::BindGroupEntry {
                        binding: binding + 1,
                        resource: wgpu::BindingResource::Sampler(sampler),
                    },
                ],
            })
        };
        let picture = (4, albedo_map, &baker.picture_sampler);
        let paint = bind_group(&baker.paint_group, picture);
        atlas.draw(encoder, baker.painter(device, generator), &paint);
        atlas.copy_into(encoder, &self.albedo);
        let painted = self.albedo.create_view(&wgpu::TextureViewDescriptor {
            label: Some("surface bake"),
            dimension: Some(wgpu::TextureViewDimension::Cube),
            ..Default::default()
        });
        let slope = bind_group(&baker.slope_group, (2, &painted, &baker.sampler));
        atlas.draw(encoder, &baker.slope, &slope);
        atlas.copy_into(encoder, &self.relief);
    }
}

/// A texture to draw a bake's atlas into.
fn atlas_texture(device: &wgpu::Device, size: (u32, u32)) -> wgpu::Texture {
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
    texture_2d(device, "surface bake atlas", size, BAKE_FORMAT, usage)
}

/// Targets in the bake shader's uniform: six faces for each of the most
/// levels a bake has.
pub(crate) const BAKE_TARGETS: usize = 6 * BAKE_LEVELS as usize;

/// Where a bake draws: a texture holding every face of every level, the
/// levels one under the other from the top and each level's six faces side
/// by side, and the [`BakeTarget`] of each, instance i drawing the i-th.
struct Atlas {
    texture: wgpu::Texture,
    targets: Vec<BakeTarget>,
    targets_buffer: wgpu::Buffer,
}

impl Atlas {
    /// The atlas of a bake `texels` a side with `levels` levels, at most
    /// [`BAKE_LEVELS`].
    fn new(device: &wgpu::Device, baker: &Baker, texels: u32, levels: u32) -> Self {
        let mut targets = Vec::new();
        let mut row = 0;
        for level in 0..levels {
            let texels = (texels >> level).max(1);
            targets.extend((0..6).map(|face| BakeTarget {
                face,
                level,
                texels,
                row,
            }));
            row += texels;
        }
        let texture = baker.atlas_texture(device, Self::size(texels, levels));
        let mut uniform = [BakeTarget::zeroed(); BAKE_TARGETS];
        uniform[..targets.len()].copy_from_slice(&targets);
        let targets_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("surface bake targets"),
            contents: bytemuck::cast_slice(&uniform),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        Self {
            texture,
            targets,
            targets_buffer,
        }
    }

    /// Texels across and down the atlas of a bake `texels` a side with
    /// `levels` levels: six faces side by side, the levels one under the
    /// other.
    fn size(texels: u32, levels: u32) -> (u32, u32) {
        let rows = (0..levels).map(|level| (texels >> level).max(1)).sum();
        (6 * texels, rows)
    }

    /// One pass of `pipeline` over the whole atlas, a triangle per target
    /// clipped to its square.
    fn draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::RenderPipeline,
        bind_group: &wgpu::BindGroup,
    ) {
        let view = self.texture.create_view(&Default::default());
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("surface bake"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        for (i, target) in (0..).zip(&self.targets) {
            let (x, size) = (target.face * target.texels, target.texels);
            pass.set_viewport(
                x as f32,
                target.row as f32,
                size as f32,
                size as f32,
                0.0,
                1.0,
            );
            pass.set_scissor_rect(x, target.row, size, size);
            pass.draw(0..3, i..i + 1);
        }
    }

    /// Copies every target's square into its face and level of `cube`.
    fn copy_into(&self, encoder: &mut wgpu::CommandEncoder, cube: &wgpu::Texture) {
        for target in &self.targets {
            encoder.copy_texture_to_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &self.texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: target.face * target.texels,
                        y: target.row,
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyTextureInfo {
                    texture: cube,
                    mip_level: target.level,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: 0,
                        z: target.face,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width: target.texels,
                    height: target.texels,
                    depth_or_array_layers: 1,
                },
            );
        }
    }
}

/// A body's ground on the GPU: the uniform and bake the ground shader's
/// group 3 binds, and the picture the bake painted from.
pub(crate) struct SurfaceGpu {
    uniform: UniformBuffer<SurfaceUniform>,
    bake: Bake,
    picture: Picture,
    pub bind_group: wgpu::BindGroup,
}

impl SurfaceGpu {
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layouts: &Layouts,
        baker: &Baker,
        surface: &SurfaceUniform,
        albedo_map: Option<&AlbedoMap>,
    ) -> Self {
        let picture = Picture::new(device, queue, albedo_map);
        let bake = Self::bake(device, queue, baker, surface, &picture);
        let uniform = UniformBuffer::new(device, "surface", baked(surface, &bake));
        let bind_group = bind_group(device, layouts, baker, &uniform, &bake);
        Self {
            uniform,
            bake,
            picture,
            bind_group,
        }
    }

    /// Takes this frame's uniform, baking again when the generator or the
    /// picture changed or the requested size moved far enough from the
    /// baked one.
    pub fn update(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layouts: &Layouts,
        baker: &Baker,
        surface: &SurfaceUniform,
        albedo_map: Option<&AlbedoMap>,
    ) {
        let requested = if surface.kind[0] == 0 {
            1
        } else {
            surface.kind[2]
        };
        let outgrown = requested > self.bake.texels || requested * 4 <= self.bake.texels;
        let repainted = !self.picture.shows(albedo_map);
        if repainted {
            self.picture = Picture::new(device, queue, albedo_map);
        }
        if outgrown || repainted || !baked(surface, &self.bake).bakes_like(&self.uniform.value()) {
            self.bake = Self::bake(device, queue, baker, surface, &self.picture);
            self.uniform = UniformBuffer::new(device, "surface", baked(surface, &self.bake));
            self.bind_group = bind_group(device, layouts, baker, &self.uniform, &self.bake);
        } else {
            self.uniform.set(queue, baked(surface, &self.bake));
        }
    }

    /// Bakes `surface` now, in a submission of its own; a flat ground gets
    /// a texel a face, unpainted, which the shader never reads.
    fn bake(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        baker: &Baker,
        surface: &SurfaceUniform,
        picture: &Picture,
    ) -> Bake {
        if surface.kind[0] == 0 {
            return Bake::new(device, 1, 1);
        }
        let bake = Bake::new(device, surface.kind[2].max(1), surface.kind[3].max(1));
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("surface bake"),
        });
        bake.record(device, baker, &mut encoder, surface, &picture.view);
        queue.submit([encoder.finish()]);
        bake
    }
}

/// A body's picture on the GPU, sRGB with its mip levels, or a white texel
/// where it has none.
pub struct Picture {
    source: Option<Arc<Vec<u8>>>,
    pub view: wgpu::TextureView,
}

impl Picture {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, map: Option<&AlbedoMap>) -> Picture {
        let white = [255u8; 4];
        let (width, height, texels) = match map {
            Some(map) => (map.width, map.height, map.rgba.as_slice()),
            None => (1, 1, white.as_slice()),
        };
        let levels = mip_levels(width, height, texels);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("albedo map"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (level, (size, data)) in levels.iter().enumerate() {
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: level as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                data,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(size.0 * 4),
                    rows_per_image: Some(size.1),
                },
                wgpu::Extent3d {
                    width: size.0,
                    height: size.1,
                    depth_or_array_layers: 1,
                },
            );
        }
        Picture {
            source: map.map(|m| Arc::clone(&m.rgba)),
            view: texture.create_view(&Default::default()),
        }
    }

    /// Whether this is the picture of `map` (or of none).
    fn shows(&self, map: Option<&AlbedoMap>) -> bool {
        match (&self.source, map) {
            (None, None) => true,
            (Some(source), Some(map)) => Arc::ptr_eq(source, &map.rgba),
            _ => false,
        }
    }
}

/// Every mip level of an sRGB picture, its own first: each the mean of
/// four texels of the one before, averaged as light (in linear values).
fn mip_levels(width: u32, height: u32, texels: &[u8]) -> Vec<((u32, u32), Vec<u8>)> {
    let mut levels = vec![((width, height), texels.to_vec())];
    while let Some(((w, h), previous)) = levels.last().filter(|((w, h), _)| *w > 1 || *h > 1) {
        let (w, h) = (*w, *h);
        let (next_w, next_h) = ((w / 2).max(1), (h / 2).max(1));
        let mut next = Vec::with_capacity((next_w * next_h * 4) as usize);
        for y in 0..next_h {
            for x in 0..next_w {
                for channel in 0..4 {
                    let mut sum = 0.0;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (sx, sy) = ((2 * x + dx).min(w - 1), (2 * y + dy).min(h - 1));
                        let value = previous[((sy * w + sx) * 4 + channel) as usize];
                        sum += if channel == 3 {
                            f32::from(value) / 255.0
                        } else {
                            srgb_to_linear(value)
                        };
                    }
                    let mean = sum / 4.0;
                    let encoded = if channel == 3 {
                        mean
                    } else {
                        linear_to_srgb(mean)
                    };
                    next.push((encoded * 255.0).round().clamp(0.0, 255.0) as u8);
                }
            }
        }
        levels.push(((next_w, next_h), next));
    }
    levels
}

/// The sRGB transfer function, linear [0, 1] to encoded [0, 1].
fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// `surface` with the size of the bake that stands for it.
fn baked(surface: &SurfaceUniform, bake: &Bake) -> SurfaceUniform {
    let mut surface = *surface;
    surface.kind[2] = bake.texels;
    surface.kind[3] = bake.levels;
    surface
}

fn bind_group(
    device: &wgpu::Device,
    layouts: &Layouts,
    baker: &Baker,
    uniform: &UniformBuffer<SurfaceUniform>,
    bake: &Bake,
) -> wgpu::BindGroup {
    let cube = |texture: &wgpu::Texture| {
        texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("surface"),
            dimension: Some(wgpu::TextureViewDimension::Cube),
            ..Default::default()
        })
    };
    let (albedo, relief) = (cube(&bake.albedo), cube(&bake.relief));
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("surface"),
        layout: &layouts.surface,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&albedo),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(&relief),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: wgpu::BindingResource::Sampler(&baker.sampler),
            },
        ],
    })
}

/// The layout of the ground shader's group 3.
pub(crate) fn layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("surface"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(size_of::<SurfaceUniform>() as u64),
                },
                count: None,
            },
            cube_entry(1),
            cube_entry(2),
            sampler_entry(3),
        ],
    })
}
