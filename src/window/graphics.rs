//! The window's surface and everything drawn into it: the device, the
//! renderers, and egui's input state and renderer.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use bevy_ecs::world::World;
use orrery_systems::compare::Comparison;
use orrery_systems::frame::FrameData;
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use super::error::{AppError, no_display};
use crate::compare::CompareState;
use crate::compare::method::MethodViews;
use crate::compare::split::{self, SplitViews};
use crate::exposure::{self, ExposureControl, ExposureMode};
use crate::gpu::{Gpu, GpuObjects};
use crate::offscreen::{self, Image, Readback};
use crate::render::{Pipelines, PixelRect, View, texture_2d};

/// The window and everything drawn into it.
pub(super) struct Graphics {
    surface: wgpu::Surface<'static>,
    pub(super) config: wgpu::SurfaceConfiguration,
    pub(super) window: Arc<Window>,
    pub(super) gpu: Gpu,
    /// Built once for the surface's format and for offscreen pictures,
    /// and shared by every view below.
    pipelines: Pipelines,
    /// The main 3D view.
    main: View,
    /// Compare mode's viewports.
    split: SplitViews,
    /// The method comparison's pictures, drawn offscreen for the compare
    /// window.
    method: MethodViews,
    /// Whether a frame will be read back, as asked when the window opened.
    screenshot: bool,
    /// Set by a test hook: the next frame finds the surface lost.
    surface_lost: bool,
    /// Whether the surface's textures can be copied from, for a
    /// screenshot; if not, its frame is drawn again into one that can.
    surface_copies: bool,
    pub(super) egui: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    /// Set from wgpu's callbacks, which may run on any thread: a lost
    /// device or an error that escaped every error scope.
    alarm: Arc<Mutex<Option<AppError>>>,
}

impl Graphics {
    /// Opens the window, `size` pixels inside; `screenshot` says whether a
    /// frame will be read back from it.
    pub(super) fn new(
        event_loop: &ActiveEventLoop,
        size: (u32, u32),
        screenshot: bool,
    ) -> Result<Self, AppError> {
        let attributes = Window::default_attributes()
            .with_title("Orrery")
            .with_inner_size(PhysicalSize::new(size.0, size.1));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| no_display(&e))?,
        );
        let egui_ctx = egui::Context::default();
        egui_ctx.set_fonts(crate::ui::fonts());
        let egui = egui_winit::State::new(
            egui_ctx,
            egui::ViewportId::ROOT,
            event_loop,
            Some(window.scale_factor() as f32),
            window.theme(),
            None,
        );
        Self::on_window(event_loop, window, egui, screenshot)
    }

    /// Everything on the GPU for `window`, made anew: a device and surface,
    /// the renderers, and egui's renderer.
    fn on_window(
        event_loop: &ActiveEventLoop,
        window: Arc<Window>,
        mut egui: egui_winit::State,
        screenshot: bool,
    ) -> Result<Self, AppError> {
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
        let limit = gpu.device.limits().max_texture_dimension_2d;
        let config = wgpu::SurfaceConfiguration {
            usage,
            format,
            width: size.width.min(limit),
            height: size.height.min(limit),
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
            raise(&uncaptured, AppError::Wgpu(error));
        }));

        let pipelines = Pipelines::new(&gpu.device, &gpu.queue, &[format, offscreen::FORMAT])
            .map_err(AppError::Render)?;
        let main = View::new(&pipelines, format).map_err(AppError::Render)?;
        egui.set_max_texture_side(limit as usize);
        let egui_renderer =
            egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let graphics = Self {
            surface,
            config,
            window,
            gpu,
            pipelines,
            main,
            split: SplitViews::new(format),
            method: MethodViews::default(),
            screenshot,
            surface_lost: false,
            surface_copies,
            egui,
            egui_renderer,
            alarm,
        };
        graphics.configure();
        Ok(graphics)
    }

    /// The same window drawn on everything made anew, after its device or
    /// surface was lost. What was on the old device goes first, since a
    /// window may have only one surface presenting to it.
    pub(super) fn rebuild(self, event_loop: &ActiveEventLoop) -> Result<Self, AppError> {
        let Self {
            window,
            egui,
            screenshot,
            surface,
            ..
        } = self;
        drop(surface);
        let mut graphics = Self::on_window(event_loop, window, egui, screenshot)?;
        // egui sends each texture once, so the new renderer gets the font
        // atlas as it stands; the UI's own textures are made again.
        let ctx = graphics.egui.egui_ctx().clone();
        let font_options = ctx
            .tex_manager()
            .read()
            .meta(egui::TextureId::default())
            .map(|meta| meta.options);
        if let Some(options) = font_options {
            let atlas = egui::epaint::ImageDelta::full(ctx.fonts(|f| f.image()), options);
            graphics.egui_renderer.update_texture(
                &graphics.gpu.device,
                &graphics.gpu.queue,
                egui::TextureId::default(),
                &atlas,
            );
        }
        Ok(graphics)
    }

    /// Makes the next frame find the surface lost, for a test.
    pub(super) fn lose_surface(&mut self) {
        self.surface_lost = true;
    }

    /// Destroys the device and reports it lost, as a driver reset would,
    /// for a test.
    pub(super) fn lose_device(&self) {
        self.gpu.device.destroy();
        raise(
            &self.alarm,
            AppError::DeviceLost(format!("destroyed by {}", super::hooks::VARIABLE)),
        );
    }

    /// Applies the configuration, unless the window is minimised: a
    /// surface cannot have a zero side.
    fn configure(&self) {
        if self.config.width > 0 && self.config.height > 0 {
            self.surface.configure(&self.gpu.device, &self.config);
        }
    }

    pub(super) fn resize(&mut self, size: PhysicalSize<u32>) {
        // A window larger than the adapter's textures shows the frame
        // stretched rather than failing.
        let limit = self.gpu.device.limits().max_texture_dimension_2d;
        self.config.width = size.width.min(limit);
        self.config.height = size.height.min(limit);
        self.configure();
    }

    /// The surface's size in pixels; a side is 0 while minimised.
    pub(super) fn size(&self) -> (u32, u32) {
        (self.config.width, self.config.height)
    }

    /// Redraws compare mode's method comparison pictures, if it has one,
    /// on the window's device.
    pub(super) fn draw_method_comparison(&mut self, world: &mut World) {
        if let Some(mut state) = world.get_resource_mut::<CompareState>() {
            state.draw_method(&self.pipelines, &mut self.method);
        }
    }

    /// Moves auto exposure `delta_s` seconds on, in `world` or in compare
    /// mode's viewports, whichever the window shows, from the histograms
    /// that have come back; under manual exposure, or on a device that
    /// cannot meter, the exposure is left as the camera has it.
    pub(super) fn expose(&mut self, world: &mut World, delta_s: f64) -> Result<(), AppError> {
        let control = *world.get_resource_or_insert_with(ExposureControl::default);
        let auto = control.mode == ExposureMode::Auto && self.pipelines.can_meter();
        let compensation = control.compensation_ev;
        let state = world
            .get_resource_mut::<CompareState>()
            .map(|state| state.into_inner());
        if let Some(state) = state.filter(|state| state.open)
            && let Some(comparison) = &mut state.comparison
        {
            let histograms = self
                .split
                .take_histograms(&self.pipelines)
                .map_err(AppError::Render)?;
            self.split.set_metered(auto);
            if auto {
                let how = state.viewport_exposure;
                split::expose_viewports(comparison, &histograms, how, compensation, delta_s);
            } else {
                for viewport in &mut comparison.viewports {
                    exposure::stop_auto(&mut viewport.sim.world);
                }
            }
            return Ok(());
        }
        let histogram = self
            .main
            .take_histogram(&self.pipelines)
            .map_err(AppError::Render)?;
        self.main.set_metered(auto);
        if auto {
            exposure::expose(world, histogram.as_ref(), compensation, delta_s);
        } else {
            exposure::stop_auto(world);
        }
        Ok(())
    }

    /// Runs the UI's pass over `world` and uploads the textures it made.
    pub(super) fn run_ui(
        &mut self,
        ui: &mut impl FnMut(&egui::Context, &mut World),
        world: &mut World,
    ) -> UiFrame {
        let raw_input = self.egui.take_egui_input(&self.window);
        let output = self
            .egui
            .egui_ctx()
            .run_pass(raw_input, |ctx| ui(ctx, world));
        self.egui
            .handle_platform_output(&self.window, output.platform_output);
        let primitives = self
            .egui
            .egui_ctx()
            .tessellate(output.shapes, output.pixels_per_point);
        let mut textures = output.textures_delta;
        // Texture updates go in even if the frame is then skipped: egui
        // sends each only once.
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                self.egui_renderer
                    .update_texture(&self.gpu.device, &self.gpu.queue, id, delta);
            }
        }
        UiFrame {
            primitives,
            screen: egui_wgpu::ScreenDescriptor {
                size_in_pixels: [self.config.width, self.config.height],
                pixels_per_point: output.pixels_per_point,
            },
            freed: textures.free.drain().collect(),
        }
    }

    /// Lets go of the textures the UI no longer uses, once its frame is
    /// drawn.
    pub(super) fn free_textures(&mut self, ui: UiFrame) {
        for id in &ui.freed {
            self.egui_renderer.free_texture(id);
        }
    }

    /// Draws `picture` and the UI over it into the window and presents
    /// them, reading the frame back as `capture` says.
    pub(super) fn draw(
        &mut self,
        picture: Picture<'_>,
        ui: &UiFrame,
        capture: Capture,
    ) -> Result<Drawn, AppError> {
        let (primitives, screen) = (ui.primitives.as_slice(), &ui.screen);
        if std::mem::take(&mut self.surface_lost) {
            return Ok(Drawn::Lost);
        }
        let (texture, suboptimal) = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(texture) => (texture, false),
            // Still drawable; the surface is configured again once this
            // texture is presented, since wgpu refuses it while one is out.
            wgpu::CurrentSurfaceTexture::Suboptimal(texture) => (texture, true),
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(Drawn::Skipped);
            }
            wgpu::CurrentSurfaceTexture::Outdated => {
                self.configure();
                return Ok(Drawn::Skipped);
            }
            wgpu::CurrentSurfaceTexture::Lost => return Ok(Drawn::Lost),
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
        let readback = match capture {
            Capture::None => None,
            Capture::WithUi => Some(self.record_readback(
                &mut encoder,
                &texture.texture,
                picture,
                Some(primitives),
                screen,
            )?),
            Capture::SceneOnly => {
                Some(self.record_readback(&mut encoder, &texture.texture, picture, None, screen)?)
            }
        };
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        queue.submit(callbacks.into_iter().chain([encoder.finish()]));
        self.main.submitted();
        self.split.submitted();
        self.window.pre_present_notify();
        queue.present(texture);
        if suboptimal {
            self.configure();
        }
        let image = readback
            .map(|readback| readback.finish(device))
            .transpose()
            .map_err(AppError::Screenshot)?;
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
        let size = (self.config.width, self.config.height);
        match picture {
            Picture::Main(frame) => self.main.encode(
                &self.pipelines,
                encoder,
                frame,
                view,
                PixelRect::whole(size),
            ),
            Picture::Split(comparison) => {
                self.split
                    .encode(&self.pipelines, encoder, comparison, view, size)
            }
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
        primitives: Option<&[egui::ClippedPrimitive]>,
        screen: &egui_wgpu::ScreenDescriptor,
    ) -> Result<Readback, AppError> {
        let device = &self.gpu.device;
        if self.surface_copies && primitives.is_some() {
            return Readback::record(device, encoder, surface).map_err(AppError::Screenshot);
        }
        let copy = texture_2d(
            device,
            "screenshot",
            (surface.width(), surface.height()),
            self.config.format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let view = copy.create_view(&Default::default());
        self.encode(
            encoder,
            picture,
            &view,
            primitives.unwrap_or_default(),
            screen,
        )?;
        Readback::record(&self.gpu.device, encoder, &copy).map_err(AppError::Screenshot)
    }

    /// The first error a wgpu callback raised, if any.
    pub(super) fn take_alarm(&self) -> Option<AppError> {
        self.alarm.lock().ok()?.take()
    }
}

/// `--gpu-report`: a line a frame of the frame count, the surface's size
/// and the GPU objects alive, written as it goes so that a test can read
/// it while the window runs.
pub(super) struct GpuReport {
    path: PathBuf,
    file: BufWriter<File>,
}

impl GpuReport {
    pub(super) fn create(path: &Path) -> Result<Self, AppError> {
        let fail = |error| AppError::Report(path.to_owned(), error);
        let mut file = BufWriter::new(File::create(path).map_err(fail)?);
        writeln!(
            file,
            "frame width height buffers texture_views bind_groups buffer_bytes texture_bytes"
        )
        .map_err(fail)?;
        Ok(Self {
            path: path.to_owned(),
            file,
        })
    }

    pub(super) fn record(
        &mut self,
        frame: u64,
        (width, height): (u32, u32),
        objects: GpuObjects,
    ) -> Result<(), AppError> {
        let GpuObjects {
            buffers,
            texture_views,
            bind_groups,
            buffer_bytes,
            texture_bytes,
        } = objects;
        writeln!(
            self.file,
            "{frame} {width} {height} {buffers} {texture_views} {bind_groups} \
             {buffer_bytes} {texture_bytes}"
        )
        .and_then(|()| self.file.flush())
        .map_err(|error| AppError::Report(self.path.clone(), error))
    }
}

/// Which of a frame, if any, is read back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Capture {
    None,
    /// The frame as the window shows it, panels and all.
    WithUi,
    /// The scene alone, as `orrery render` draws it.
    SceneOnly,
}

/// What the UI drew this frame, ready to draw over the picture.
pub(super) struct UiFrame {
    primitives: Vec<egui::ClippedPrimitive>,
    screen: egui_wgpu::ScreenDescriptor,
    /// Textures to free once the frame is drawn.
    freed: Vec<egui::TextureId>,
}

/// What the window shows.
#[derive(Clone, Copy)]
pub(super) enum Picture<'a> {
    /// The main 3D view.
    Main(&'a FrameData),
    /// Compare mode's viewports, side by side.
    Split(&'a Comparison),
}

/// What [`Graphics::draw`] did.
pub(super) enum Drawn {
    /// The surface gave no texture this time; the frame should be tried
    /// again.
    Skipped,
    /// The surface is gone; the window must be rebuilt to draw again.
    Lost,
    /// The frame is on screen, and read back if that was asked for.
    Presented(Option<Image>),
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
}
