//! The window: a winit event loop that feeds input to the simulation, draws
//! its frames with the renderer, and puts an egui UI on top.
//!
//! Each redraw runs input, one simulation update, the UI, the scene and
//! the UI's drawing, in that order, so the UI always shows the frame it is
//! drawn over. In compare mode the update and the scene are those of the
//! comparison's viewports, split across the window, and the main view
//! waits.

mod error;
mod graphics;
pub mod hooks;
pub mod input;
pub mod screenshot;

use std::io::{self, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use orrery_systems::camera::{Camera, CameraInput, CameraRig, Viewport};
use orrery_systems::compare::Comparison;
use orrery_systems::simulation::Simulation;
use orrery_systems::tables::TableBuilds;
use winit::application::ApplicationHandler;
use winit::event::{KeyEvent, StartCause, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::PhysicalKey;
use winit::window::WindowId;

use error::no_display;
pub use error::{AppError, HEADLESS_COMMAND};
use graphics::{Capture, Drawn, GpuReport, Graphics, Picture};
use hooks::{Hook, Hooks};
use input::{InputState, KeyAction};

use crate::compare::CompareState;
use crate::compare::split;
use crate::offscreen::Image;
use crate::ui::{AppInfo, UiState};
use orrery_systems::view::ViewSpec;

/// How the window runs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// Close after drawing this many frames (for tests and timing).
    pub frames: Option<u64>,
    /// Where to save the last of those frames as a PNG, as the window
    /// showed it, UI and all.
    pub screenshot: Option<PathBuf>,
    /// The window's inner size, pixels; 1280x720 if `None`.
    pub size: Option<(u32, u32)>,
    /// Where to write the last frame's panel and label rectangles.
    pub layout_report: Option<PathBuf>,
    /// Where to write, each frame, the GPU objects alive.
    pub gpu_report: Option<PathBuf>,
    /// Faults and actions a test asked for, at chosen frames.
    pub hooks: Hooks,
}

/// Rebuilds in a row, with no frame drawn between, before a lost device or
/// surface ends the run.
const MAX_RECOVERIES: u32 = 3;

/// The window's size unless told otherwise, pixels.
pub const DEFAULT_SIZE: (u32, u32) = (1280, 720);

/// Opens the window on `sim` and runs until it is closed, Esc is pressed or
/// `options.frames` frames are drawn. `ui` builds the egui UI every frame
/// from the world, which holds the window's [`AppInfo`];
/// [`crate::ui::overlay::show`] is the basic one.
pub fn run(
    mut sim: Simulation,
    options: Options,
    ui: impl FnMut(&egui::Context, &mut World),
) -> Result<(), AppError> {
    let event_loop = EventLoop::new().map_err(|e| no_display(&e))?;
    sim.world.init_resource::<AppInfo>();
    // An edit's tables build off the frame, so that dragging a slider
    // never stalls the window.
    sim.world.insert_resource(TableBuilds::in_background());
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
        recoveries: 0,
        gpu_report: None,
        title: String::new(),
        result: Ok(()),
    };
    event_loop.run_app(&mut app).map_err(AppError::EventLoop)?;
    keep_settings(&mut app.sim.world);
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
    /// Rebuilds after a lost device or surface since the last frame drawn;
    /// a few in a row mean the GPU cannot draw at all.
    recoveries: u32,
    gpu_report: Option<GpuReport>,
    /// The window's title as last set.
    title: String,
    result: Result<(), AppError>,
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
    image.make_opaque();
    image.write_png(path).map_err(AppError::Screenshot)
}

/// Writes the UI's settings, if it has any, to the world's settings file,
/// if it has one; a failure is told on standard error, since the window is
/// gone.
fn keep_settings(world: &mut World) {
    let Some(mut state) = world.remove_resource::<UiState>() else {
        return;
    };
    if let Err(error) = crate::ui::save_settings(&mut state, world) {
        let _ = writeln!(io::stderr(), "orrery: {error}");
    }
}

/// Saves the scene of a frame, as F12 asked, and beside it the view that
/// redraws it, in the screenshot folder; says where on the status line.
fn save_view_screenshot(image: Image, view: Option<&ViewSpec>, world: &mut World) {
    let news = match screenshot::save(image, view) {
        Ok(saved) => saved.to_string(),
        Err(error) => format!("cannot save the screenshot: {error}"),
    };
    if let Some(mut info) = world.get_resource_mut::<AppInfo>() {
        info.status = Some(news);
    }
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
        let error = alarm.unwrap_or(error);
        if let AppError::DeviceLost(_) = error
            && self.recoveries < MAX_RECOVERIES
        {
            return self.recover(event_loop, &error);
        }
        self.result = Err(error);
        event_loop.exit();
    }

    /// Draws on everything made anew after `cause`, a lost device or
    /// surface, and says so on the status line; exits if that fails too.
    fn recover(&mut self, event_loop: &ActiveEventLoop, cause: &dyn std::fmt::Display) {
        let Some(graphics) = self.graphics.take() else {
            return;
        };
        self.recoveries += 1;
        match graphics.rebuild(event_loop) {
            Ok(graphics) => {
                crate::ui::forget_textures(&mut self.sim.world);
                let news = format!("{cause}; drawing again on {}", graphics.gpu.describe());
                let _ = writeln!(io::stdout(), "orrery: {news}");
                if let Some(mut info) = self.sim.world.get_resource_mut::<AppInfo>() {
                    info.status = Some(news);
                }
                graphics.window.request_redraw();
                self.graphics = Some(graphics);
            }
            Err(error) => {
                self.result = Err(error);
                event_loop.exit();
            }
        }
    }

    /// Does what the test hooks ask for before this frame.
    fn run_hooks(&mut self, event_loop: &ActiveEventLoop) {
        for hook in self.options.hooks.due(self.frames_drawn) {
            let Some(graphics) = &mut self.graphics else {
                return;
            };
            match hook {
                Hook::LoseSurface => graphics.lose_surface(),
                Hook::LoseDevice => graphics.lose_device(),
                Hook::RebuildTables => hooks::rebuild_tables(&mut self.sim.world),
                Hook::StartReference => {
                    if let Err(why) = hooks::start_reference(&mut self.sim.world) {
                        let _ = writeln!(io::stderr(), "orrery: cannot start the reference: {why}");
                    }
                }
                Hook::Close => event_loop.exit(),
            }
        }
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
        self.run_hooks(event_loop);
        if event_loop.exiting() {
            return;
        }
        let Some(graphics) = &mut self.graphics else {
            return;
        };
        if let Some(error) = graphics.take_alarm() {
            return self.fail(event_loop, error);
        }
        let size = graphics.size();
        if size.0 == 0 || size.1 == 0 {
            // Minimised: nothing to draw, and the `Resized` that restores
            // the window asks for the next frame. The clock stops meanwhile
            // rather than leaping forward on restore.
            self.last_frame = None;
            return;
        }
        let delta_s = self.tick();
        self.step_world(delta_s, size);
        let exposed = self.graphics.as_mut().map_or(Ok(()), |graphics| {
            graphics.expose(&mut self.sim.world, delta_s)
        });
        if let Err(error) = exposed {
            return self.fail(event_loop, error);
        }
        let Some(graphics) = &mut self.graphics else {
            return;
        };
        // Before the UI, so that the compare window shows this frame's
        // pictures.
        graphics.draw_method_comparison(&mut self.sim.world);
        let ui = graphics.run_ui(&mut self.ui, &mut self.sim.world);
        let title = crate::ui::overlay::title(&self.sim.world);
        if title != self.title {
            graphics.window.set_title(&title);
            self.title = title;
        }
        let last = self
            .options
            .frames
            .is_some_and(|n| self.frames_drawn + 1 >= n);
        if last && let Some(path) = &self.options.layout_report {
            let report = crate::ui::layout_report(graphics.egui.egui_ctx(), &self.sim.world);
            if let Err(error) = report.write(path) {
                return self.fail(event_loop, AppError::Report(path.clone(), error));
            }
        }
        // What F12 asked for is the view as it is now, before the frame
        // moves anything.
        let requested = self
            .sim
            .world
            .get_resource_mut::<AppInfo>()
            .is_some_and(|mut info| std::mem::take(&mut info.screenshot_requested));
        let view = requested
            .then(|| ViewSpec::capture(&self.sim.world).ok())
            .flatten();
        let capture = if requested {
            Capture::SceneOnly
        } else if last && self.options.screenshot.is_some() {
            Capture::WithUi
        } else {
            Capture::None
        };
        let picture = match shown_comparison(&self.sim.world) {
            Some(comparison) => Picture::Split(comparison),
            None => Picture::Main(self.sim.frame()),
        };
        let drawn = graphics.draw(picture, &ui, capture);
        graphics.free_textures(ui);
        if requested {
            match drawn {
                Ok(Drawn::Presented(Some(image))) => {
                    save_view_screenshot(image, view.as_ref(), &mut self.sim.world);
                    return self.finish_frame(event_loop, Ok(Drawn::Presented(None)));
                }
                // Not shown, so not read back: the next frame tries again.
                Ok(Drawn::Skipped | Drawn::Lost) => {
                    if let Some(mut info) = self.sim.world.get_resource_mut::<AppInfo>() {
                        info.screenshot_requested = true;
                    }
                }
                _ => {}
            }
        }
        self.finish_frame(event_loop, drawn);
    }

    /// The time since the last frame, seconds, and the frame rate's count.
    fn tick(&mut self) -> f64 {
        let now = Instant::now();
        let delta_s = self
            .last_frame
            .map_or(0.0, |last| (now - last).as_secs_f64());
        self.last_frame = Some(now);
        self.first_frame.get_or_insert(now);
        if let Some(rate) = self.frame_rate.tick(delta_s) {
            self.sim.world.resource_mut::<AppInfo>().fps = rate;
        }
        delta_s
    }

    /// Hands this frame's input to what the window shows, the comparison's
    /// viewports or the main view, and advances it by `delta_s`.
    fn step_world(&mut self, delta_s: f64, (width, height): (u32, u32)) {
        let mut input = self.input.take();
        let world = &mut self.sim.world;
        if let Some(comparison) = shown_comparison_mut(world) {
            // A drag in any viewport turns them all and the wheel moves them
            // all up or down; the main view, hidden, stands still meanwhile.
            comparison.turn(std::mem::take(&mut input.drag_px));
            comparison.zoom(std::mem::take(&mut input.zoom_steps));
            let sizes = split::viewport_sizes(comparison, (width, height));
            comparison.update(delta_s, &sizes);
        } else {
            *world.resource_mut::<CameraInput>() = input;
            world.insert_resource(Viewport {
                width_px: width,
                height_px: height,
            });
            self.sim.update(delta_s);
        }
    }

    /// Saves the screenshot a presented frame carries, retries a skipped
    /// one shortly, and asks for the next frame or stops after the last.
    fn finish_frame(&mut self, event_loop: &ActiveEventLoop, drawn: Result<Drawn, AppError>) {
        match drawn {
            Ok(Drawn::Presented(image)) => {
                self.recoveries = 0;
                if let (Some(image), Some(path)) = (image, &self.options.screenshot)
                    && let Err(error) = save_screenshot(image, path)
                {
                    return self.fail(event_loop, error);
                }
                let recorded = match (&mut self.gpu_report, &self.graphics) {
                    (Some(report), Some(graphics)) => {
                        report.record(self.frames_drawn, graphics.size(), graphics.gpu.objects())
                    }
                    _ => Ok(()),
                };
                if let Err(error) = recorded {
                    return self.fail(event_loop, error);
                }
            }
            Ok(Drawn::Lost) if self.recoveries < MAX_RECOVERIES => {
                return self.recover(event_loop, &"the window's surface was lost");
            }
            Ok(Drawn::Lost) => {
                return self.fail(
                    event_loop,
                    AppError::Surface("the surface is lost again after rebuilding".into()),
                );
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
        } else if let Some(graphics) = &self.graphics {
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
        let size = self.options.size.unwrap_or(DEFAULT_SIZE);
        match Graphics::new(event_loop, size, self.options.screenshot.is_some()) {
            Ok(graphics) => {
                let adapter = graphics.gpu.describe();
                // A status line for the terminal; a closed standard output
                // must not stop the window.
                let _ = writeln!(
                    io::stdout(),
                    "orrery: drawing with {adapter}, surface {:?}",
                    graphics.config.format
                );
                self.sim.world.resource_mut::<AppInfo>().adapter = adapter;
                graphics.window.request_redraw();
                self.graphics = Some(graphics);
                let report = self.options.gpu_report.as_deref().map(GpuReport::create);
                match report.transpose() {
                    Ok(report) => self.gpu_report = report,
                    Err(error) => self.fail(event_loop, error),
                }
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
}
