//! The window: a winit event loop that feeds input to the simulation, draws
//! its frames with the renderer, and puts an egui UI on top.
//!
//! Each redraw runs input, one simulation update, the UI, the scene and
//! the UI's drawing, in that order, so the UI always shows the frame it is
//! drawn over. In compare mode the update and the scene are those of the
//! comparison's viewports, split across the window, and the main view
//! waits.

use std::fmt;
use std::io::{self, Write};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use orrery_systems::camera::{Camera, CameraInput, CameraRig, Viewport};
use orrery_systems::compare::Comparison;
use orrery_systems::frame::FrameData;
use orrery_systems::simulation::Simulation;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{KeyEvent, StartCause, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::PhysicalKey;
use winit::window::{Window, WindowId};

use crate::compare_panel::CompareState;
use crate::gpu::{Gpu, GpuError};
use crate::headless::{Image, Readback};
use crate::input::{InputState, KeyAction};
use crate::render::{PixelRect, RenderError, Renderer};
use crate::split_view::{self, SplitRenderer};

/// The scene the window opens without `--scene`, and the name its errors
/// carry.
pub const DEFAULT_SCENE: (&str, &str) = (
    include_str!("../assets/solar_system.ron"),
    "assets/solar_system.ron",
);

/// The view the window opens without `--view`: the Earth from orbit with
/// its sun in view.
pub const DEFAULT_VIEW: (&str, &str) = (
    include_str!("../assets/views/earth_orbit.ron"),
    "assets/views/earth_orbit.ron",
);

/// What to run instead where no window can open.
pub const HEADLESS_COMMAND: &str = "orrery render --scene assets/solar_system.ron \
     --view assets/views/earth_orbit.ron --size 1280x720 --out frame.png";

/// How the window runs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// Close after drawing this many frames (for tests and timing).
    pub frames: Option<u64>,
    /// Where to save the last of those frames as a PNG, as the window
    /// showed it, UI and all.
    pub screenshot: Option<PathBuf>,
}

/// The window's state that a UI reads and edits, kept in the world.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct WindowStatus {
    /// The adapter's name, backend and kind ([`Gpu::describe`]).
    pub adapter: String,
    /// Frames per second over about the last half second.
    pub frames_per_second: f64,
}

/// Why the window could not run.
#[derive(Debug)]
pub enum AppError {
    /// No window system could be reached, or it refused a window.
    NoDisplay(String),
    /// The window system failed while running.
    EventLoop(String),
    Gpu(GpuError),
    /// The window cannot be drawn into.
    Surface(String),
    Render(RenderError),
    /// wgpu reported an error outside the renderer's error scopes.
    Wgpu(String),
    /// The GPU device stopped working (driver reset, GPU removed).
    DeviceLost(String),
    /// The last frame could not be saved.
    Screenshot(String),
}

impl fmt::Display for AppError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoDisplay(detail) => write!(
                f,
                "cannot open a window ({detail}); without a display, render offscreen \
                 instead: `{HEADLESS_COMMAND}`"
            ),
            Self::EventLoop(detail) => write!(f, "the window system failed: {detail}"),
            Self::Gpu(error) => error.fmt(f),
            Self::Surface(detail) => write!(f, "cannot draw into the window: {detail}"),
            Self::Render(error) => error.fmt(f),
            Self::Wgpu(detail) => write!(f, "GPU error: {detail}"),
            Self::DeviceLost(detail) => write!(
                f,
                "the GPU device was lost ({detail}); restart Orrery, and if this \
                 repeats, check the graphics driver"
            ),
            Self::Screenshot(detail) => write!(f, "cannot save the screenshot: {detail}"),
        }
    }
}

impl std::error::Error for AppError {}

/// Opens the window on `sim` and runs until it is closed, Esc is pressed or
/// `options.frames` frames are drawn. `ui` builds the egui UI every frame
/// from the world, which holds a [`WindowStatus`];
/// [`crate::overlay::show`] is the basic one.
pub fn run(
    mut sim: Simulation,
    options: Options,
    ui: impl FnMut(&egui::Context, &mut World),
) -> Result<(), AppError> {
    let event_loop = EventLoop::new().map_err(|e| no_display(&e))?;
    sim.world.init_resource::<WindowStatus>();
    let mut app = App {
        sim,
        options,
        ui,
        graphics: None,
        input: InputState::default(),
        frame_rate: FrameRate::default(),
        last_frame: None,
        first_frame: None,
        frames_drawn: 0,
        result: Ok(()),
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| AppError::EventLoop(e.to_string()))?;
    app.result?;
    if let (Some(frames), Some(start)) = (app.options.frames, app.first_frame) {
        let seconds = start.elapsed().as_secs_f64();
        // A report for whoever asked for a fixed number of frames; a closed
        // standard output loses nothing else.
        let _ = writeln!(
            io::stdout(),
            "drew {frames} frames in {seconds:.2} s ({:.1} frames/s)",
            app.frames_drawn as f64 / seconds.max(1e-9)
        );
    }
    Ok(())
}

struct App<U> {
    sim: Simulation,
    options: Options,
    ui: U,
    /// Made when the event loop first resumes, as winit requires.
    graphics: Option<Graphics>,
    input: InputState,
    frame_rate: FrameRate,
    last_frame: Option<Instant>,
    first_frame: Option<Instant>,
    frames_drawn: u64,
    result: Result<(), AppError>,
}

/// The window and everything drawn into it.
struct Graphics {
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    window: Arc<Window>,
    gpu: Gpu,
    renderer: Renderer,
    /// Compare mode's viewports' renderers.
    split: SplitRenderer,
    /// Whether the surface's textures can be copied from, for a
    /// screenshot; if not, its frame is drawn again into one that can.
    surface_copies: bool,
    egui: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    /// Set from wgpu's callbacks, which may run on any thread: a lost
    /// device or an error that escaped every error scope.
    alarm: Arc<Mutex<Option<AppError>>>,
}

impl Graphics {
    /// Opens the window; `screenshot` says whether a frame will be read
    /// back from it.
    fn new(event_loop: &ActiveEventLoop, screenshot: bool) -> Result<Self, AppError> {
        let attributes = Window::default_attributes()
            .with_title("Orrery")
            .with_inner_size(PhysicalSize::new(1280, 720));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| no_display(&e))?,
        );
        // The display handle lets backends that need one for presenting
        // (GL on Wayland) use this window's display.
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(event_loop.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| AppError::Surface(e.to_string()))?;
        let gpu = Gpu::new(instance, Some(&surface)).map_err(AppError::Gpu)?;
        let capabilities = surface.get_capabilities(&gpu.adapter);
        let format = choose_format(&capabilities.formats).ok_or_else(|| {
            AppError::Surface(format!("{} offers no surface format", gpu.describe()))
        })?;
        let size = window.inner_size();
        // Copying from the surface can cost a driver its framebuffer
        // compression, so it is asked for only for a screenshot; where it
        // is not offered, the screenshot's frame is drawn twice.
        let surface_copies =
            screenshot && capabilities.usages.contains(wgpu::TextureUsages::COPY_SRC);
        let usage = if surface_copies {
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC
        } else {
            wgpu::TextureUsages::RENDER_ATTACHMENT
        };
        let config = wgpu::SurfaceConfiguration {
            usage,
            format,
            width: size.width,
            height: size.height,
            // Every adapter supports FIFO, and it spares the CPU from
            // drawing frames the screen never shows.
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: capabilities
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: Vec::new(),
            // Plain sRGB: the tone map writes display values, not HDR.
            color_space: wgpu::SurfaceColorSpace::Auto,
        };

        let alarm = Arc::new(Mutex::new(None));
        let lost = alarm.clone();
        gpu.device.set_device_lost_callback(move |reason, message| {
            // Dropping the device on exit reports `Destroyed`; only a loss
            // while running is an error.
            if reason != wgpu::DeviceLostReason::Destroyed {
                raise(
                    &lost,
                    AppError::DeviceLost(format!("{reason:?}: {message}")),
                );
            }
        });
        let uncaptured = alarm.clone();
        gpu.device.on_uncaptured_error(Arc::new(move |error| {
            raise(&uncaptured, AppError::Wgpu(error.to_string()));
        }));

        let renderer = Renderer::new(&gpu.device, format).map_err(AppError::Render)?;
        let egui_ctx = egui::Context::default();
        egui_ctx.set_fonts(fonts());
        let max_texture_side = gpu.device.limits().max_texture_dimension_2d as usize;
        let egui = egui_winit::State::new(
            egui_ctx,
            egui::ViewportId::ROOT,
            event_loop,
            Some(window.scale_factor() as f32),
            window.theme(),
            Some(max_texture_side),
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let graphics = Self {
            surface,
            config,
            window,
            gpu,
            renderer,
            split: SplitRenderer::new(format),
            surface_copies,
            egui,
            egui_renderer,
            alarm,
        };
        graphics.configure();
        Ok(graphics)
    }

    /// Applies the configuration, unless the window is minimised: a
    /// surface cannot have a zero side.
    fn configure(&self) {
        if self.config.width > 0 && self.config.height > 0 {
            self.surface.configure(&self.gpu.device, &self.config);
        }
    }

    fn resize(&mut self, size: PhysicalSize<u32>) {
        // A window larger than the adapter's textures shows the frame
        // stretched rather than failing.
        let limit = self.gpu.device.limits().max_texture_dimension_2d;
        self.config.width = size.width.min(limit);
        self.config.height = size.height.min(limit);
        self.configure();
    }

    /// Draws `picture` and the UI's `primitives` into the window and
    /// presents them, reading the frame back when `capture` is set.
    fn draw(
        &mut self,
        picture: Picture<'_>,
        primitives: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
        capture: bool,
    ) -> Result<Drawn, AppError> {
        let texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(texture) => texture,
            wgpu::CurrentSurfaceTexture::Suboptimal(texture) => {
                // Still drawable; the new configuration applies from the
                // next frame.
                self.configure();
                texture
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(Drawn::Skipped);
            }
            wgpu::CurrentSurfaceTexture::Outdated => {
                self.configure();
                return Ok(Drawn::Skipped);
            }
            wgpu::CurrentSurfaceTexture::Lost => {
                self.surface = self
                    .gpu
                    .instance
                    .create_surface(self.window.clone())
                    .map_err(|e| AppError::Surface(e.to_string()))?;
                self.configure();
                return Ok(Drawn::Skipped);
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(AppError::Surface("the window's surface was refused".into()));
            }
        };
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        let view = texture.texture.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("window frame"),
        });
        let callbacks =
            self.egui_renderer
                .update_buffers(device, queue, &mut encoder, primitives, screen);
        self.encode(&mut encoder, picture, &view, primitives, screen)?;
        let readback = if capture {
            Some(self.record_readback(
                &mut encoder,
                &texture.texture,
                picture,
                primitives,
                screen,
            )?)
        } else {
            None
        };
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        queue.submit(callbacks.into_iter().chain([encoder.finish()]));
        self.window.pre_present_notify();
        queue.present(texture);
        let image = readback
            .map(|readback| readback.finish(device))
            .transpose()
            .map_err(|e| AppError::Screenshot(e.to_string()))?;
        Ok(Drawn::Presented(image))
    }

    /// Records `picture` and then the UI over it into `view`, a view of a
    /// texture the size and format of the surface's.
    fn encode(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        picture: Picture<'_>,
        view: &wgpu::TextureView,
        primitives: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) -> Result<(), AppError> {
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        let size = (self.config.width, self.config.height);
        match picture {
            Picture::Main(frame) => {
                self.renderer
                    .encode(device, queue, encoder, frame, view, PixelRect::whole(size))
            }
            Picture::Split(comparison) => self
                .split
                .encode(device, queue, encoder, comparison, view, size),
        }
        .map_err(AppError::Render)?;
        let mut pass = encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        // Over the scene just drawn.
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            })
            .forget_lifetime();
        self.egui_renderer.render(&mut pass, primitives, screen);
        Ok(())
    }

    /// Records the copy of the frame in `surface` to the CPU; where the
    /// surface cannot be copied from, the frame is drawn a second time,
    /// identically, into a texture that can.
    fn record_readback(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        surface: &wgpu::Texture,
        picture: Picture<'_>,
        primitives: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) -> Result<Readback, AppError> {
        let device = &self.gpu.device;
        let screenshot_error =
            |e: crate::headless::HeadlessError| AppError::Screenshot(e.to_string());
        if self.surface_copies {
            return Readback::record(device, encoder, surface).map_err(screenshot_error);
        }
        let copy = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("screenshot"),
            size: surface.size(),
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.config.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = copy.create_view(&Default::default());
        self.encode(encoder, picture, &view, primitives, screen)?;
        Readback::record(&self.gpu.device, encoder, &copy).map_err(screenshot_error)
    }

    /// The first error a wgpu callback raised, if any.
    fn take_alarm(&self) -> Option<AppError> {
        self.alarm.lock().ok()?.take()
    }
}

/// What the window shows.
#[derive(Clone, Copy)]
enum Picture<'a> {
    /// The main 3D view.
    Main(&'a FrameData),
    /// Compare mode's viewports, side by side.
    Split(&'a Comparison),
}

/// What [`Graphics::draw`] did.
enum Drawn {
    /// The surface gave no texture this time; the frame should be tried
    /// again.
    Skipped,
    /// The frame is on screen, and read back if that was asked for.
    Presented(Option<Image>),
}

/// A window-system error as a user should read it. winit starts its OS
/// errors with the place in its own source that raised them, which says
/// nothing to a user, so that part is cut.
fn no_display(error: &dyn fmt::Display) -> AppError {
    let message = error.to_string();
    let reason = message
        .strip_prefix("os error at ")
        .and_then(|rest| rest.split_once(": "))
        .map_or(message.as_str(), |(_, reason)| reason);
    AppError::NoDisplay(reason.trim_end_matches('.').to_owned())
}

/// egui's usual fonts: Ubuntu Light for text, Hack for code.
pub fn fonts() -> egui::FontDefinitions {
    let mut fonts = egui::FontDefinitions::empty();
    for (name, bytes) in [
        ("Ubuntu-Light", epaint_default_fonts::UBUNTU_LIGHT),
        ("Hack", epaint_default_fonts::HACK_REGULAR),
    ] {
        fonts.font_data.insert(
            name.to_owned(),
            Arc::new(egui::FontData::from_static(bytes)),
        );
    }
    let family = |names: &[&str]| names.iter().map(|&name| name.to_owned()).collect();
    fonts.families.insert(
        egui::FontFamily::Proportional,
        family(&["Ubuntu-Light", "Hack"]),
    );
    fonts.families.insert(
        egui::FontFamily::Monospace,
        family(&["Hack", "Ubuntu-Light"]),
    );
    fonts
}

/// Keeps the first error raised; later ones are usually its consequences.
fn raise(alarm: &Mutex<Option<AppError>>, error: AppError) {
    if let Ok(mut slot) = alarm.lock() {
        slot.get_or_insert(error);
    }
}

/// An sRGB format if the surface offers one, else its first: the renderer
/// encodes sRGB itself for linear formats, but a hardware encoding is free.
fn choose_format(formats: &[wgpu::TextureFormat]) -> Option<wgpu::TextureFormat> {
    formats
        .iter()
        .copied()
        .find(wgpu::TextureFormat::is_srgb)
        .or_else(|| formats.first().copied())
}

/// Frames per second, counted over spans of about half a second so that
/// the figure is steady enough to read.
#[derive(Clone, Copy, Debug, Default)]
struct FrameRate {
    frames: u32,
    elapsed_s: f64,
}

impl FrameRate {
    const SPAN_S: f64 = 0.5;

    /// Counts a frame that took `delta_s`; at the end of each span, the
    /// rate over it.
    fn tick(&mut self, delta_s: f64) -> Option<f64> {
        self.frames += 1;
        self.elapsed_s += delta_s.max(0.0);
        if self.elapsed_s < Self::SPAN_S {
            return None;
        }
        let rate = f64::from(self.frames) / self.elapsed_s;
        *self = Self::default();
        Some(rate)
    }
}

/// How long a window whose frame could not be shown (occluded, or its
/// surface timed out) waits before drawing again.
const SKIPPED_RETRY: Duration = Duration::from_millis(100);

/// Compare mode's comparison, while the window shows it split.
fn shown_comparison(world: &World) -> Option<&Comparison> {
    world.get_resource::<CompareState>()?.shown()
}

fn shown_comparison_mut(world: &mut World) -> Option<&mut Comparison> {
    world
        .get_resource_mut::<CompareState>()?
        .into_inner()
        .active()
}

/// Writes the window's frame to `path`. The window is opaque, whatever
/// alpha the UI left in the surface.
fn save_screenshot(mut image: Image, path: &std::path::Path) -> Result<(), AppError> {
    for pixel in image.rgba.chunks_exact_mut(4) {
        pixel[3] = u8::MAX;
    }
    image
        .write_png(path)
        .map_err(|e| AppError::Screenshot(e.to_string()))
}

/// Takes the camera off its body, where it is, so that the flight keys
/// move it.
fn detach_camera(world: &mut World) {
    let camera = *world.resource::<Camera>();
    world.insert_resource(CameraRig::Absolute {
        position_m: camera.position,
        orientation: camera.orientation,
    });
}

impl<U: FnMut(&egui::Context, &mut World)> App<U> {
    /// Stops the event loop with `error`, or with the error a wgpu callback
    /// raised first, which is the cause of whatever failed after it.
    fn fail(&mut self, event_loop: &ActiveEventLoop, error: AppError) {
        let alarm = self.graphics.as_ref().and_then(Graphics::take_alarm);
        self.result = Err(alarm.unwrap_or(error));
        event_loop.exit();
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, event: &KeyEvent, consumed: bool) {
        // Releases always reach the camera, so that a key egui took the
        // focus from is not held for ever.
        let PhysicalKey::Code(code) = event.physical_key else {
            return;
        };
        if consumed && event.state.is_pressed() {
            return;
        }
        match self.input.key(code, event.state, event.repeat) {
            Some(KeyAction::Quit) => event_loop.exit(),
            Some(KeyAction::FreeFlight) => detach_camera(&mut self.sim.world),
            None => {}
        }
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        let Some(graphics) = &mut self.graphics else {
            return;
        };
        if let Some(error) = graphics.take_alarm() {
            self.result = Err(error);
            event_loop.exit();
            return;
        }
        let (width, height) = (graphics.config.width, graphics.config.height);
        if width == 0 || height == 0 {
            // Minimised: nothing to draw, and the `Resized` that restores
            // the window asks for the next frame. The clock stops meanwhile
            // rather than leaping forward on restore.
            self.last_frame = None;
            return;
        }
        let now = Instant::now();
        let delta_s = self
            .last_frame
            .map_or(0.0, |last| (now - last).as_secs_f64());
        self.last_frame = Some(now);
        self.first_frame.get_or_insert(now);

        let mut input = self.input.take();
        let world = &mut self.sim.world;
        if let Some(rate) = self.frame_rate.tick(delta_s) {
            world.resource_mut::<WindowStatus>().frames_per_second = rate;
        }
        if let Some(comparison) = shown_comparison_mut(world) {
            // A drag in any viewport turns them all and the wheel moves them
            // all up or down; the main view, hidden, stands still meanwhile.
            comparison.turn(std::mem::take(&mut input.drag_px));
            comparison.zoom(std::mem::take(&mut input.zoom_steps));
            let sizes = split_view::viewport_sizes(comparison, (width, height));
            comparison.update(delta_s, &sizes);
        } else {
            *world.resource_mut::<CameraInput>() = input;
            world.insert_resource(Viewport {
                width_px: width,
                height_px: height,
            });
            self.sim.update(delta_s);
        }

        let raw_input = graphics.egui.take_egui_input(&graphics.window);
        let ui = &mut self.ui;
        let world = &mut self.sim.world;
        let output = graphics
            .egui
            .egui_ctx()
            .run_pass(raw_input, |ctx| ui(ctx, world));
        graphics
            .egui
            .handle_platform_output(&graphics.window, output.platform_output);
        let primitives = graphics
            .egui
            .egui_ctx()
            .tessellate(output.shapes, output.pixels_per_point);
        let mut textures = output.textures_delta;
        // Texture updates go in even if the frame is skipped below: egui
        // sends each only once.
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                graphics.egui_renderer.update_texture(
                    &graphics.gpu.device,
                    &graphics.gpu.queue,
                    id,
                    delta,
                );
            }
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [width, height],
            pixels_per_point: output.pixels_per_point,
        };
        let picture = match shown_comparison(&self.sim.world) {
            Some(comparison) => Picture::Split(comparison),
            None => Picture::Main(self.sim.frame()),
        };
        let last = self
            .options
            .frames
            .is_some_and(|n| self.frames_drawn + 1 >= n);
        let capture = last && self.options.screenshot.is_some();
        let drawn = graphics.draw(picture, &primitives, &screen, capture);
        for id in textures.free.drain() {
            graphics.egui_renderer.free_texture(&id);
        }
        match drawn {
            Ok(Drawn::Presented(image)) => {
                if let (Some(image), Some(path)) = (image, &self.options.screenshot)
                    && let Err(error) = save_screenshot(image, path)
                {
                    return self.fail(event_loop, error);
                }
            }
            Ok(Drawn::Skipped) => {
                // Off screen (occluded) or not ready: try again shortly
                // rather than at once, which would spin a core on frames
                // nobody sees.
                event_loop.set_control_flow(ControlFlow::WaitUntil(Instant::now() + SKIPPED_RETRY));
                return;
            }
            Err(error) => return self.fail(event_loop, error),
        }
        self.frames_drawn += 1;
        if self.options.frames.is_some_and(|n| self.frames_drawn >= n) {
            event_loop.exit();
        } else {
            graphics.window.request_redraw();
        }
    }
}

impl<U: FnMut(&egui::Context, &mut World)> ApplicationHandler for App<U> {
    fn new_events(&mut self, event_loop: &ActiveEventLoop, cause: StartCause) {
        // The wait after a skipped frame is over.
        if let StartCause::ResumeTimeReached { .. } = cause {
            event_loop.set_control_flow(ControlFlow::Wait);
            if let Some(graphics) = &self.graphics {
                graphics.window.request_redraw();
            }
        }
    }

    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.graphics.is_some() {
            return;
        }
        match Graphics::new(event_loop, self.options.screenshot.is_some()) {
            Ok(graphics) => {
                let adapter = graphics.gpu.describe();
                // A status line for the terminal; a closed standard output
                // must not stop the window.
                let _ = writeln!(
                    io::stdout(),
                    "orrery: drawing with {adapter}, surface {:?}",
                    graphics.config.format
                );
                self.sim.world.resource_mut::<WindowStatus>().adapter = adapter;
                graphics.window.request_redraw();
                self.graphics = Some(graphics);
            }
            Err(error) => self.fail(event_loop, error),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(graphics) = &mut self.graphics else {
            return;
        };
        let consumed = graphics
            .egui
            .on_window_event(&graphics.window, &event)
            .consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                graphics.resize(size);
                graphics.window.request_redraw();
            }
            WindowEvent::Focused(false) => self.input.release_all(),
            WindowEvent::Occluded(false) => graphics.window.request_redraw(),
            WindowEvent::KeyboardInput { event, .. } => self.key(event_loop, &event, consumed),
            // As with keys, a release always gets through.
            WindowEvent::MouseInput { state, button, .. } if !consumed || !state.is_pressed() => {
                self.input.mouse_button(button, state);
            }
            // Followed even over the UI, so that the next drag starts from
            // where the cursor really is.
            WindowEvent::CursorMoved { position, .. } => self.input.cursor_moved(position),
            WindowEvent::CursorLeft { .. } => self.input.cursor_left(),
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                self.input.wheel(delta, graphics.window.scale_factor());
            }
            WindowEvent::RedrawRequested => self.redraw(event_loop),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wgpu::TextureFormat::{Bgra8Unorm, Bgra8UnormSrgb, Rgba16Float};

    #[test]
    fn srgb_surface_formats_come_first() {
        assert_eq!(
            choose_format(&[Bgra8Unorm, Rgba16Float, Bgra8UnormSrgb]),
            Some(Bgra8UnormSrgb)
        );
        assert_eq!(choose_format(&[Rgba16Float, Bgra8Unorm]), Some(Rgba16Float));
        assert_eq!(choose_format(&[]), None);
    }

    #[test]
    fn frame_rate_over_half_seconds() {
        let mut rate = FrameRate::default();
        // 1/64 s adds up to half a second exactly.
        for _ in 0..31 {
            assert_eq!(rate.tick(1.0 / 64.0), None);
        }
        assert_eq!(rate.tick(1.0 / 64.0), Some(64.0));
        // A long stall is reported at once, and negative time is ignored.
        assert_eq!(rate.tick(-1.0), None);
        assert_eq!(rate.tick(2.0), Some(1.0));
    }

    #[test]
    fn detaching_keeps_the_camera_where_it_is() {
        let mut world = World::new();
        let camera = Camera {
            position: glam::DVec3::new(1.0, 2.0, 3.0),
            ..Camera::default()
        };
        world.insert_resource(camera);
        world.insert_resource(CameraRig::default());
        detach_camera(&mut world);
        assert_eq!(
            *world.resource::<CameraRig>(),
            CameraRig::Absolute {
                position_m: camera.position,
                orientation: camera.orientation,
            }
        );
    }

    #[test]
    fn window_system_errors_lose_winit_source_locations() {
        let message =
            "os error at /src/linux/mod.rs:765: neither DISPLAY nor WAYLAND_DISPLAY is set.";
        let AppError::NoDisplay(reason) = no_display(&message) else {
            panic!("not a display error");
        };
        assert_eq!(reason, "neither DISPLAY nor WAYLAND_DISPLAY is set");
        let AppError::NoDisplay(reason) = no_display(&"refused") else {
            panic!("not a display error");
        };
        assert_eq!(reason, "refused");
    }

    #[test]
    fn no_display_names_the_headless_command() {
        let message = AppError::NoDisplay("no DISPLAY".into()).to_string();
        assert!(message.contains("no DISPLAY"), "{message}");
        assert!(message.contains(HEADLESS_COMMAND), "{message}");
        assert_eq!(message.lines().count(), 1);
    }
}
