//! The render system: turns a [`FrameData`] into draw calls, and reads
//! nothing else.
//!
//! One frame is two passes. The scene pass draws HDR radiance
//! ([`HDR_FORMAT`], renderer units where the Sun at 1 AU gives an irradiance
//! of 20) in this order:
//! 1. the starfield, over the whole view;
//! 2. every ground sphere's depth, painting its disc black;
//! 3. each ground once per light, added where the depth is equal;
//! 4. the stars, added where nothing nearer covers them;
//! 5. the sky shells from the farthest body to the nearest, each multiplying
//!    what is behind it by its transmittance, then adding each light's
//!    in-scattering.
//!
//! The tone-map pass then writes `1 - exp(-exposure L)` to the output.
//!
//! Depth is reversed-Z (1 at the near plane, 0 at infinity) with an infinite
//! far plane, so f32 depth is relative precision at every distance.

mod cache;
mod ground;
pub mod shader;
mod sky;
mod star;
mod starfield;
mod tonemap;

use std::fmt;

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec4};
use orrery_systems::frame::{CameraData, FrameData};
use wgpu::util::DeviceExt;

use cache::BodyCache;

/// The scene pass's colour format: linear radiance.
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// The scene pass's depth format; reversed-Z needs float depth.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Near plane, metres. Reversed-Z with float depth keeps relative precision
/// at every distance, so a small near plane costs nothing far away.
pub const NEAR_PLANE_M: f32 = 0.5;

/// Frame constants; keep in sync with `Globals` in `shaders/globals.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
struct Globals {
    clip_from_world: [[f32; 4]; 4],
    world_from_clip: [[f32; 4]; 4],
    /// x: the angle one pixel spans vertically, radians.
    pixel: [f32; 4],
}

impl Globals {
    fn new(camera: &CameraData, (width, height): (u32, u32)) -> Self {
        let aspect = width as f32 / height as f32;
        // wgpu's clip space is DirectX's: y up, depth from 0 to 1.
        let projection_from_camera = glam::camera::rh::proj::directx::perspective_infinite_reverse(
            camera.fov_y_radians,
            aspect,
            NEAR_PLANE_M,
        );
        let camera_from_world = Mat4::from_quat(camera.orientation.normalize().inverse());
        let clip_from_world = projection_from_camera * camera_from_world;
        Self {
            clip_from_world: clip_from_world.to_cols_array_2d(),
            world_from_clip: clip_from_world.inverse().to_cols_array_2d(),
            pixel: Vec4::new(camera.fov_y_radians / height as f32, 0.0, 0.0, 0.0).to_array(),
        }
    }
}

/// A rectangle of an output texture, pixels from its top-left corner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelRect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl PixelRect {
    /// The whole of a texture of `(width, height)` pixels.
    pub fn whole((width, height): (u32, u32)) -> Self {
        Self {
            x: 0,
            y: 0,
            width,
            height,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.width == 0 || self.height == 0
    }

    /// Whether the pixel at column `x`, row `y` lies inside.
    pub fn contains(&self, x: u32, y: u32) -> bool {
        (self.x..self.x + self.width).contains(&x) && (self.y..self.y + self.height).contains(&y)
    }
}

/// Why a frame could not be drawn.
#[derive(Debug)]
pub enum RenderError {
    /// The camera's field of view or exposure is out of range.
    Camera(String),
    /// A body's mesh or colour buffers do not fit together.
    Frame(String),
    /// wgpu reported an error (validation or out of memory).
    Gpu(String),
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Camera(message) => write!(f, "invalid camera: {message}"),
            Self::Frame(message) => write!(f, "invalid frame data: {message}"),
            Self::Gpu(message) => write!(f, "GPU error: {message}"),
        }
    }
}

impl std::error::Error for RenderError {}

/// Runs `work` inside wgpu error scopes, so that a validation error or an
/// allocation failure comes back as a [`RenderError`] instead of wgpu's
/// default handler, which panics.
fn scoped<T>(device: &wgpu::Device, work: impl FnOnce() -> T) -> Result<T, RenderError> {
    let memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let value = work();
    let errors = [
        pollster::block_on(validation.pop()),
        pollster::block_on(memory.pop()),
    ];
    match errors.into_iter().flatten().next() {
        Some(error) => Err(RenderError::Gpu(error.to_string())),
        None => Ok(value),
    }
}

fn check_camera(camera: &CameraData) -> Result<(), RenderError> {
    let fov = camera.fov_y_radians;
    if !(fov > 0.0 && fov < std::f32::consts::PI) {
        return Err(RenderError::Camera(format!(
            "field of view {fov} rad is not in (0, pi)"
        )));
    }
    if !(camera.exposure.is_finite() && camera.exposure >= 0.0) {
        return Err(RenderError::Camera(format!(
            "exposure {} is not a finite non-negative number",
            camera.exposure
        )));
    }
    if !camera.orientation.is_finite() || camera.orientation.length_squared() < 1e-12 {
        return Err(RenderError::Camera(format!(
            "orientation {} is not a rotation",
            camera.orientation
        )));
    }
    Ok(())
}

/// The bind group layouts the primitives share: each holds one uniform
/// buffer at binding 0.
pub(crate) struct Layouts {
    /// Group 0, [`Globals`].
    pub globals: wgpu::BindGroupLayout,
    /// Group 1, `BodyUniform`.
    pub body: wgpu::BindGroupLayout,
    /// Group 2, `LightUniform`.
    pub light: wgpu::BindGroupLayout,
}

impl Layouts {
    fn new(device: &wgpu::Device) -> Self {
        let uniform = |label| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &[wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                }],
            })
        };
        Self {
            globals: uniform("globals"),
            body: uniform("body"),
            light: uniform("light"),
        }
    }
}

/// A uniform buffer that remembers its value, so that it is rewritten only
/// when the value changes.
pub(crate) struct UniformBuffer<T> {
    pub buffer: wgpu::Buffer,
    value: T,
}

impl<T: Pod + PartialEq> UniformBuffer<T> {
    pub fn new(device: &wgpu::Device, label: &str, value: T) -> Self {
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::bytes_of(&value),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        Self { buffer, value }
    }

    pub fn value(&self) -> T {
        self.value
    }

    pub fn set(&mut self, queue: &wgpu::Queue, value: T) {
        if value != self.value {
            queue.write_buffer(&self.buffer, 0, bytemuck::bytes_of(&value));
            self.value = value;
        }
    }
}

/// A [`UniformBuffer`] bound alone at binding 0 of a group.
pub(crate) struct Uniform<T> {
    buffer: UniformBuffer<T>,
    pub bind_group: wgpu::BindGroup,
}

impl<T: Pod + PartialEq> Uniform<T> {
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        label: &str,
        value: T,
    ) -> Self {
        let buffer = UniformBuffer::new(device, label, value);
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.buffer.as_entire_binding(),
            }],
        });
        Self { buffer, bind_group }
    }

    pub fn set(&mut self, queue: &wgpu::Queue, value: T) {
        self.buffer.set(queue, value);
    }
}

/// What differs between the renderer's pipelines.
pub(crate) struct PipelineSpec<'a> {
    pub label: &'a str,
    pub module: &'a wgpu::ShaderModule,
    pub layouts: &'a [&'a wgpu::BindGroupLayout],
    pub vertex: &'a str,
    pub fragment: &'a str,
    pub buffers: &'a [wgpu::VertexBufferLayout<'a>],
    pub cull: Option<wgpu::Face>,
    /// Depth test and whether to write depth; `None` for no depth
    /// attachment.
    pub depth: Option<(wgpu::CompareFunction, bool)>,
    pub blend: Option<wgpu::BlendState>,
    pub format: wgpu::TextureFormat,
}

pub(crate) fn pipeline(device: &wgpu::Device, spec: &PipelineSpec<'_>) -> wgpu::RenderPipeline {
    let layouts: Vec<_> = spec.layouts.iter().map(|layout| Some(*layout)).collect();
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(spec.label),
        bind_group_layouts: &layouts,
        immediate_size: 0,
    });
    let buffers: Vec<_> = spec.buffers.iter().cloned().map(Some).collect();
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: spec.module,
            entry_point: Some(spec.vertex),
            compilation_options: Default::default(),
            buffers: &buffers,
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: spec.cull,
            ..Default::default()
        },
        depth_stencil: spec.depth.map(|(compare, write)| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(compare),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: spec.module,
            entry_point: Some(spec.fragment),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: spec.format,
                blend: spec.blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Adds the source to what is already there.
pub(crate) const ADDITIVE: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    },
};

/// The HDR colour and depth targets, remade when the size changes.
struct Targets {
    size: (u32, u32),
    hdr: wgpu::TextureView,
    depth: wgpu::TextureView,
    tonemap: wgpu::BindGroup,
}

/// Pipelines, built once, and the GPU copies of the frame data, kept
/// between frames.
pub struct Renderer {
    output_format: wgpu::TextureFormat,
    layouts: Layouts,
    globals: Uniform<Globals>,
    ground: ground::Ground,
    sky: sky::Sky,
    stars: star::Stars,
    starfield: starfield::Starfield,
    tonemap: tonemap::Tonemap,
    targets: Option<Targets>,
    bodies: BodyCache,
}

impl Renderer {
    /// Builds the pipelines for drawing into views of `output_format` (sRGB
    /// or not; a linear format gets the sRGB encoding in the shader).
    pub fn new(
        device: &wgpu::Device,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        scoped(device, || {
            let layouts = Layouts::new(device);
            let globals = Uniform::new(device, &layouts.globals, "globals", Globals::zeroed());
            Self {
                output_format,
                ground: ground::Ground::new(device, &layouts),
                sky: sky::Sky::new(device, &layouts),
                stars: star::Stars::new(device, &layouts),
                starfield: starfield::Starfield::new(device, &layouts),
                tonemap: tonemap::Tonemap::new(device, output_format),
                globals,
                layouts,
                targets: None,
                bodies: BodyCache::default(),
            }
        })
    }

    /// The format of the views this renderer draws into.
    pub fn output_format(&self) -> wgpu::TextureFormat {
        self.output_format
    }

    /// Records `frame` into `encoder`, drawn into `rect` of `target` (a view
    /// of the output format) alone, so that a caller can draw more (other
    /// viewports, a UI) after it before submitting. Every pixel of
    /// `rect` is written and none outside it. Buffer uploads go through
    /// `queue` and take effect at the next submission.
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &FrameData,
        target: &wgpu::TextureView,
        rect: PixelRect,
    ) -> Result<(), RenderError> {
        check_camera(&frame.camera)?;
        if rect.is_empty() {
            return Ok(());
        }
        scoped(device, || self.prepare(device, queue, frame, rect))??;
        let targets = match &self.targets {
            Some(targets) => targets,
            None => return Err(RenderError::Gpu("no render targets".into())),
        };
        scoped(device, || {
            self.draw_scene(encoder, frame, targets);
            self.tonemap.draw(encoder, target, rect, &targets.tonemap);
        })
    }

    /// Uploads what changed since the last frame.
    fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &FrameData,
        rect: PixelRect,
    ) -> Result<(), RenderError> {
        let size = (rect.width, rect.height);
        if self.targets.as_ref().map(|targets| targets.size) != Some(size) {
            self.targets = Some(self.create_targets(device, size));
        }
        self.globals.set(queue, Globals::new(&frame.camera, size));
        self.tonemap
            .set(queue, frame.camera.exposure, [rect.x, rect.y]);
        self.bodies
            .prepare(device, queue, &self.layouts, &frame.bodies)?;
        self.stars.prepare(device, queue, &frame.stars);
        Ok(())
    }

    fn create_targets(&self, device: &wgpu::Device, (width, height): (u32, u32)) -> Targets {
        let texture = |label, format| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width,
                        height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                        | wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let hdr = texture("hdr", HDR_FORMAT);
        Targets {
            size: (width, height),
            tonemap: self.tonemap.bind_group(device, &hdr),
            depth: texture("depth", DEPTH_FORMAT),
            hdr,
        }
    }

    fn draw_scene(&self, encoder: &mut wgpu::CommandEncoder, frame: &FrameData, targets: &Targets) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.hdr,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                // Reversed-Z: 0 is infinitely far.
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.globals.bind_group, &[]);
        self.starfield.draw(&mut pass);
        let bodies: Vec<_> = frame
            .bodies
            .iter()
            .filter_map(|draw| Some((draw, self.bodies.get(draw.body)?)))
            .collect();
        for (_, body) in &bodies {
            self.ground.draw_depth(&mut pass, body);
        }
        for (_, body) in &bodies {
            self.ground.draw_lit(&mut pass, body);
        }
        self.stars.draw(&mut pass);
        // Each sky attenuates what is behind it, so the farthest goes first.
        let mut skies = bodies;
        skies.sort_by(|(a, _), (b, _)| distance_m(b).total_cmp(&distance_m(a)));
        for (_, body) in &skies {
            self.sky.draw(&mut pass, body);
        }
    }
}

/// Distance from the camera to a body's centre, metres.
fn distance_m(draw: &orrery_systems::frame::BodyDraw) -> f32 {
    let [x, y, z, _] = draw.uniform.model[3];
    (x * x + y * y + z * z).sqrt()
}
