//! Why the window could not run, in words a user can act on.

use std::fmt;

use crate::gpu::GpuError;
use crate::offscreen::HeadlessError;
use crate::render::RenderError;

/// What to run instead where no window can open.
pub const HEADLESS_COMMAND: &str = "orrery render --scene assets/solar_system.ron \
     --view assets/views/earth_orbit.ron --size 1280x720 --out frame.png";

/// Why the window could not run.
#[derive(Debug)]
pub enum AppError {
    /// No window system could be reached, or it refused a window.
    NoDisplay(String),
    /// The window system failed while running.
    EventLoop(winit::error::EventLoopError),
    Gpu(GpuError),
    /// The window cannot be drawn into.
    Surface(String),
    Render(RenderError),
    /// wgpu reported an error outside the renderer's error scopes.
    Wgpu(wgpu::Error),
    /// The GPU device stopped working (driver reset, GPU removed).
    DeviceLost(String),
    /// The last frame could not be read back or saved.
    Screenshot(HeadlessError),
    /// A report the command line asked for could not be written: where,
    /// and why.
    Report(std::path::PathBuf, std::io::Error),
}

impl fmt::Display for AppError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoDisplay(detail) => write!(
                f,
                "cannot open a window ({detail}); without a display, render offscreen \
                 instead: `{HEADLESS_COMMAND}`"
            ),
            Self::EventLoop(error) => write!(f, "the window system failed: {error}"),
            Self::Gpu(error) => error.fmt(f),
            Self::Surface(detail) => write!(f, "cannot draw into the window: {detail}"),
            Self::Render(error) => error.fmt(f),
            Self::Wgpu(error) => write!(f, "GPU error: {error}"),
            Self::DeviceLost(detail) => write!(
                f,
                "the GPU device was lost ({detail}); restart Orrery, and if this \
                 repeats, check the graphics driver"
            ),
            Self::Screenshot(error) => write!(f, "cannot save the screenshot: {error}"),
            Self::Report(path, error) => {
                write!(f, "cannot write the report {}: {error}", path.display())
            }
        }
    }
}

impl std::error::Error for AppError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::EventLoop(error) => Some(error),
            Self::Gpu(error) => Some(error),
            Self::Render(error) => Some(error),
            Self::Wgpu(error) => Some(error),
            Self::Screenshot(error) => Some(error),
            Self::Report(_, error) => Some(error),
            Self::NoDisplay(_) | Self::Surface(_) | Self::DeviceLost(_) => None,
        }
    }
}

/// A window-system error as a user should read it. winit starts its OS
/// errors with the place in its own source that raised them, which says
/// nothing to a user, so that part is cut.
pub(super) fn no_display(error: &dyn fmt::Display) -> AppError {
    let message = error.to_string();
    let reason = message
        .strip_prefix("os error at ")
        .and_then(|rest| rest.split_once(": "))
        .map_or(message.as_str(), |(_, reason)| reason);
    AppError::NoDisplay(reason.trim_end_matches('.').to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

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
