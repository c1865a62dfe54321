//! A view of a scene rendered offscreen: what `orrery render` writes and
//! what the snapshot tests compare.

use std::fmt;

use orrery_systems::camera::Viewport;
use orrery_systems::mesh::DEFAULT_SUBDIVISIONS;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::tables::{Orders, ScatterSettings};
use orrery_systems::view::{ViewError, ViewSpec};

use super::{Headless, HeadlessError, Image};

/// Renders `view` of `scene` at `width` × `height` pixels with meshes of
/// `subdivisions` (the window's default is [`DEFAULT_SUBDIVISIONS`]),
/// drawing `orders` of scattering.
pub fn render_view(
    headless: &mut Headless,
    scene: &Scene,
    view: &ViewSpec,
    (width, height): (u32, u32),
    subdivisions: u32,
    orders: Orders,
) -> Result<Image, ScreenshotError> {
    let mut sim = Simulation::new(scene, subdivisions);
    sim.world.resource_mut::<ScatterSettings>().orders = orders;
    // The viewport first: culling depends on the aspect ratio.
    sim.world.insert_resource(Viewport {
        width_px: width,
        height_px: height,
    });
    view.apply(&mut sim).map_err(ScreenshotError::View)?;
    headless
        .render(sim.frame(), width, height)
        .map_err(ScreenshotError::Render)
}

/// Why a view could not be rendered.
#[derive(Debug)]
pub enum ScreenshotError {
    /// The view does not fit the scene (a body it names is missing, or a
    /// value is out of range).
    View(ViewError),
    /// The frame could not be drawn or read back.
    Render(HeadlessError),
}

impl fmt::Display for ScreenshotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::View(error) => error.fmt(f),
            Self::Render(error) => error.fmt(f),
        }
    }
}

impl std::error::Error for ScreenshotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::View(error) => Some(error),
            Self::Render(error) => error.source(),
        }
    }
}

/// The mesh resolution screenshots use unless told otherwise.
pub const SUBDIVISIONS: u32 = DEFAULT_SUBDIVISIONS;
