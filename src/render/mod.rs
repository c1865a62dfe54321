//! The render system: turns a [`FrameData`] into draw calls, and reads
//! nothing else.
//!
//! One frame is two passes. The scene pass draws HDR radiance
//! ([`HDR_FORMAT`], renderer units where the Sun at 1 AU gives an irradiance
//! of 20) in this order:
//! 1. the starfield, over the whole view;
//! 2. the stars, added over it;
//! 3. every ground sphere's depth, painting its disc black over both;
//! 4. each ground once per light, added where the depth is equal;
//! 5. the sky shells from the farthest body to the nearest, each multiplying
//!    what is behind it by its transmittance, then adding each light's
//!    in-scattering.
//!
//! A compute pass then meters the HDR target for auto exposure, when the
//! view is asked to ([`exposure`]), and the tone-map pass writes Khronos
//! PBR Neutral of `exposure L` to the output ([`tonemap`]).
//!
//! Depth is reversed-Z (1 at the near plane, 0 at infinity) with an infinite
//! far plane, so f32 depth is relative precision at every distance.

mod cache;
pub mod exposure;
mod ground;
#[cfg(test)]
mod layout;
pub mod shader;
mod sky;
mod star;
mod starfield;
pub mod surface;
pub mod tonemap;

use std::fmt;

use bevy_ecs::entity::Entity;
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec4};
use orrery_systems::frame::{BodyDraw, CameraData, FrameData};
use wgpu::util::DeviceExt;

use cache::BodyCache;
pub use exposure::Histogram;

/// The scene pass's colour format: linear radiance.
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// The scene pass's depth format; reversed-Z needs float depth.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The near plane's farthest and nearest, metres. Reversed-Z with float
/// depth keeps relative precision at every distance, but wgpu's GL backend
/// loses it past about 10^7 near planes, so the near plane stays at its
/// farthest unless the ground comes closer.
const MAX_NEAR_PLANE_M: f32 = 0.5;
const MIN_NEAR_PLANE_M: f32 = 1e-5;

/// The near plane for `camera` in a view of `aspect`, metres: half the
/// depth that the nearest ground can have, `altitude_m` away in the view's
/// corner, within [`MIN_NEAR_PLANE_M`, `MAX_NEAR_PLANE_M`].
fn near_plane_m(camera: &CameraData, aspect: f32) -> f32 {
    let tan_y = (camera.fov_y_radians / 2.0).tan();
    let corner_cos = (1.0 + tan_y * tan_y * (1.0 + aspect * aspect))
        .sqrt()
        .recip();
    (0.5 * camera.altitude_m * corner_cos).clamp(MIN_NEAR_PLANE_M, MAX_NEAR_PLANE_M)
}

/// Frame constants. Mirrored in shaders/globals.wgsl as `Globals`.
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
            near_plane_m(camera, aspect),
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
    /// The camera's field of view, exposure or orientation is out of range.
    Camera(CameraError),
    /// A body's mesh or colour buffers do not fit together.
    Frame(FrameError),
    /// A view was made for an output format its pipelines have no tone
    /// map for.
    Format {
        format: wgpu::TextureFormat,
        built: Vec<wgpu::TextureFormat>,
    },
    /// wgpu reported an error (validation or out of memory).
    Gpu(wgpu::Error),
    /// The exposure meter's histogram could not be read back.
    Meter(String),
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Camera(error) => write!(f, "invalid camera: {error}"),
            Self::Frame(error) => write!(f, "invalid frame data: {error}"),
            Self::Format { format, built } => write!(
                f,
                "no pipelines for the output format {format:?}; they were built for {built:?}"
            ),
            Self::Gpu(error) => write!(f, "GPU error: {error}"),
            Self::Meter(message) => write!(f, "cannot read the exposure meter: {message}"),
        }
    }
}

impl std::error::Error for RenderError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Gpu(error) => Some(error),
            Self::Camera(_) | Self::Frame(_) | Self::Format { .. } | Self::Meter(_) => None,
        }
    }
}

/// Which of the camera's values is out of range, and its value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraError {
    /// The vertical field of view, radians, is not in (0, pi).
    FieldOfView(f32),
    /// The exposure is not a finite non-negative number.
    Exposure(f32),
    /// The orientation is not a finite, non-zero quaternion.
    Orientation(glam::Quat),
    /// The altitude is not a number.
    Altitude(f32),
}

impl fmt::Display for CameraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::FieldOfView(fov) => write!(f, "field of view {fov} rad is not in (0, pi)"),
            Self::Exposure(exposure) => {
                write!(f, "exposure {exposure} is not a finite non-negative number")
            }
            Self::Orientation(orientation) => {
                write!(f, "orientation {orientation} is not a rotation")
            }
            Self::Altitude(altitude) => write!(f, "altitude {altitude} m is not a number"),
        }
    }
}

/// A body whose meshes or colours cannot be drawn, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameError {
    pub body: Entity,
    pub problem: FrameProblem,
}

/// What is wrong with a body's frame data.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameProblem {
    /// A mesh without vertices, or with a triangle left incomplete.
    NotTriangles { vertices: usize, indices: usize },
    /// An index at or past the mesh's vertex count.
    IndexOutOfRange { index: u32, vertices: usize },
    /// More indices than a draw call can count.
    TooManyIndices { indices: usize },
    /// A light's colours are not one per vertex of their mesh.
    ColourCount {
        colours: ColourKind,
        found: usize,
        expected: usize,
    },
}

/// One of a light's per-vertex colour buffers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColourKind {
    Ground,
    Sunlight,
    Skylight,
    Sky,
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let body = self.body;
        match &self.problem {
            FrameProblem::NotTriangles { vertices, indices } => write!(
                f,
                "body {body}: a mesh needs vertices and whole triangles, not {vertices} vertices and {indices} indices"
            ),
            FrameProblem::IndexOutOfRange { index, vertices } => write!(
                f,
                "body {body}: index {index} is past the mesh's {vertices} vertices"
            ),
            FrameProblem::TooManyIndices { .. } => write!(f, "body {body}: too many indices"),
            FrameProblem::ColourCount {
                colours,
                found,
                expected,
            } => {
                let what = match colours {
                    ColourKind::Ground => "ground",
                    ColourKind::Sunlight => "sunlight",
                    ColourKind::Skylight => "skylight",
                    ColourKind::Sky => "sky",
                };
                write!(
                    f,
                    "body {body}: {found} {what} colours for {expected} vertices"
                )
            }
        }
    }
}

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
        Some(error) => Err(RenderError::Gpu(error)),
        None => Ok(value),
    }
}

fn check_camera(camera: &CameraData) -> Result<(), CameraError> {
    let fov = camera.fov_y_radians;
    if !(fov > 0.0 && fov < std::f32::consts::PI) {
        return Err(CameraError::FieldOfView(fov));
    }
    if !(camera.exposure.is_finite() && camera.exposure >= 0.0) {
        return Err(CameraError::Exposure(camera.exposure));
    }
    if !camera.orientation.is_finite() || camera.orientation.length_squared() < 1e-12 {
        return Err(CameraError::Orientation(camera.orientation));
    }
    if camera.altitude_m.is_nan() {
        return Err(CameraError::Altitude(camera.altitude_m));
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
    /// Group 3 of the ground, `SurfaceUniform` and its bake.
    pub surface: wgpu::BindGroupLayout,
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
            surface: surface::layout(device),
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

/// The pipelines, layouts and shader modules of one device, built once and
/// shared by every [`View`] drawn on it. They keep the device and queue
/// they were built on, so that a view is always encoded on its pipelines'
/// device.
pub struct Pipelines {
    device: wgpu::Device,
    queue: wgpu::Queue,
    layouts: Layouts,
    ground: ground::Ground,
    sky: sky::Sky,
    stars: star::Stars,
    starfield: starfield::Starfield,
    tonemap: tonemap::Tonemap,
    baker: surface::Baker,
    /// `None` where the device has no compute shaders.
    meter: Option<exposure::Meter>,
}

impl Pipelines {
    /// Builds the pipelines on `device`, with a tone map into each of
    /// `output_formats` (sRGB or not; a linear format gets the sRGB
    /// encoding in the shader).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        output_formats: &[wgpu::TextureFormat],
    ) -> Result<Self, RenderError> {
        scoped(device, || {
            let layouts = Layouts::new(device);
            Self {
                device: device.clone(),
                queue: queue.clone(),
                ground: ground::Ground::new(device, &layouts),
                sky: sky::Sky::new(device, &layouts),
                stars: star::Stars::new(device, &layouts),
                starfield: starfield::Starfield::new(device, &layouts),
                tonemap: tonemap::Tonemap::new(device, output_formats),
                baker: surface::Baker::new(device),
                meter: exposure::Meter::new(device),
                layouts,
            }
        })
    }

    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// Whether views can meter their frames for auto exposure: the device
    /// has compute shaders.
    pub fn can_meter(&self) -> bool {
        self.meter.is_some()
    }
}

/// A 2D texture of `(width, height)` pixels with one mip level and one
/// sample.
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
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
        usage,
        view_formats: &[],
    })
}

/// The HDR colour and depth targets, remade when the size changes.
struct Targets {
    size: (u32, u32),
    hdr: wgpu::TextureView,
    depth: wgpu::TextureView,
    tonemap: wgpu::BindGroup,
    /// The meter's, over `hdr`; `None` without a meter.
    meter: Option<wgpu::BindGroup>,
}

impl Targets {
    fn new(
        pipelines: &Pipelines,
        constants: &tonemap::Constants,
        readings: &exposure::Readings,
        size: (u32, u32),
    ) -> Self {
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        let texture = |label, format| {
            texture_2d(&pipelines.device, label, size, format, usage)
                .create_view(&Default::default())
        };
        let hdr = texture("hdr", HDR_FORMAT);
        Self {
            size,
            tonemap: pipelines
                .tonemap
                .bind_group(&pipelines.device, constants, &hdr),
            depth: texture("depth", DEPTH_FORMAT),
            meter: pipelines
                .meter
                .as_ref()
                .map(|meter| meter.bind_group(&pipelines.device, &hdr, readings)),
            hdr,
        }
    }
}

/// One view's GPU state, kept between its frames: the copies of one
/// world's frame data (cached by entity, so a view serves one world), its
/// uniforms, and its targets at its size. Drawn with the [`Pipelines`] it
/// was made with.
pub struct View {
    output_format: wgpu::TextureFormat,
    globals: Uniform<Globals>,
    tonemap: tonemap::Constants,
    targets: Option<Targets>,
    bodies: BodyCache,
    stars: star::Instances,
    /// Whether each frame is metered for auto exposure.
    metered: bool,
    readings: exposure::Readings,
}

impl View {
    /// A view drawn into textures of `output_format`, which `pipelines`
    /// must have been built for.
    pub fn new(
        pipelines: &Pipelines,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        pipelines.tonemap.pipeline(output_format)?;
        let device = &pipelines.device;
        scoped(device, || Self {
            output_format,
            globals: Uniform::new(
                device,
                &pipelines.layouts.globals,
                "globals",
                Globals::zeroed(),
            ),
            tonemap: tonemap::Constants::new(device, output_format),
            targets: None,
            bodies: BodyCache::default(),
            stars: star::Instances::default(),
            metered: false,
            readings: exposure::Readings::new(device),
        })
    }

    /// The format of the textures this view draws into.
    pub fn output_format(&self) -> wgpu::TextureFormat {
        self.output_format
    }

    /// Records `frame` into `encoder`, drawn into `rect` of `target` (a
    /// texture of the output format) alone, so that a caller can draw more
    /// (other viewports, a UI) after it before submitting. Every pixel of
    /// `rect` is written and none outside it. Buffer uploads go through
    /// the pipelines' queue and take effect at the next submission.
    pub fn encode(
        &mut self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        frame: &FrameData,
        target: &wgpu::TextureView,
        rect: PixelRect,
    ) -> Result<(), RenderError> {
        check_camera(&frame.camera).map_err(RenderError::Camera)?;
        if rect.is_empty() {
            return Ok(());
        }
        scoped(&pipelines.device, || {
            self.prepare(pipelines, frame, rect)?;
            let size = (rect.width, rect.height);
            let targets = match self.targets.take() {
                Some(targets) if targets.size == size => targets,
                _ => Targets::new(pipelines, &self.tonemap, &self.readings, size),
            };
            self.draw_scene(pipelines, encoder, frame, &targets);
            if self.metered {
                self.record_meter(pipelines, encoder, &targets);
            }
            let drawn =
                pipelines
                    .tonemap
                    .draw(encoder, target, self.output_format, rect, &targets.tonemap);
            self.targets = Some(targets);
            drawn
        })?
    }

    /// Sets whether [`View::encode`] meters each frame's HDR target for
    /// auto exposure; read the histograms with [`View::take_histogram`].
    pub fn set_metered(&mut self, metered: bool) {
        self.metered = metered;
    }

    fn record_meter(
        &mut self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        targets: &Targets,
    ) {
        if let (Some(meter), Some(bind_group)) = (&pipelines.meter, &targets.meter) {
            self.readings
                .record(meter, encoder, bind_group, targets.size);
        }
    }

    /// To be called once what [`View::encode`] recorded has been submitted:
    /// starts the metered histograms on their way back.
    pub fn submitted(&mut self) {
        self.readings.submitted();
    }

    /// The newest metered histogram that has come back since the last
    /// call, without waiting: a frame or two late.
    pub fn take_histogram(
        &mut self,
        pipelines: &Pipelines,
    ) -> Result<Option<Histogram>, RenderError> {
        self.readings.take(&pipelines.device)
    }

    /// Meters the frame this view last drew and waits for the histogram:
    /// for offscreen pictures, which meter once and then draw. `None`
    /// before the first frame or without a meter.
    pub fn meter_now(&mut self, pipelines: &Pipelines) -> Result<Option<Histogram>, RenderError> {
        let Some(targets) = self.targets.take() else {
            return Ok(None);
        };
        let mut encoder =
            pipelines
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("exposure meter"),
                });
        // Whatever is still on its way back is older than this.
        let _ = self.readings.wait(&pipelines.device)?;
        let recorded = scoped(&pipelines.device, || {
            self.record_meter(pipelines, &mut encoder, &targets);
            pipelines.queue.submit([encoder.finish()]);
        });
        self.targets = Some(targets);
        recorded?;
        self.readings.submitted();
        self.readings.wait(&pipelines.device)
    }

    /// Uploads what changed since the last frame.
    fn prepare(
        &mut self,
        pipelines: &Pipelines,
        frame: &FrameData,
        rect: PixelRect,
    ) -> Result<(), RenderError> {
        let (device, queue) = (&pipelines.device, &pipelines.queue);
        let size = (rect.width, rect.height);
        self.globals.set(queue, Globals::new(&frame.camera, size));
        self.tonemap
            .set(queue, frame.camera.exposure, [rect.x, rect.y]);
        self.bodies
            .prepare(
                device,
                queue,
                &pipelines.layouts,
                &pipelines.baker,
                &frame.bodies,
            )
            .map_err(RenderError::Frame)?;
        self.stars.prepare(device, queue, &frame.stars);
        Ok(())
    }

    fn draw_scene(
        &self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        frame: &FrameData,
        targets: &Targets,
    ) {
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
        pipelines.starfield.draw(&mut pass);
        // Stars before the bodies, whose discs paint over them: on wgpu's GL
        // backend every depth past about 1e7 m rounds to the same value, and
        // the Moon must still hide the Sun.
        pipelines.stars.draw(&mut pass, &self.stars);
        let bodies: Vec<_> = frame
            .bodies
            .iter()
            .filter_map(|draw| Some((draw, self.bodies.get(draw.body)?)))
            .collect();
        for (_, body) in &bodies {
            pipelines.ground.draw_depth(&mut pass, body);
        }
        for (_, body) in &bodies {
            pipelines.ground.draw_lit(&mut pass, body);
        }
        // Each sky attenuates what is behind it, so the farthest goes first.
        let mut skies = bodies;
        skies.sort_by(|(a, _), (b, _)| {
            let distance_m = |draw: &BodyDraw| draw.uniform.camera_distance_m();
            distance_m(b).total_cmp(&distance_m(a))
        });
        for (_, body) in &skies {
            pipelines.sky.draw(&mut pass, body);
        }
    }
}
