//! A view of a scene rendered offscreen: what `orrery render` writes and
//! what the snapshot tests compare.

use orrery_systems::camera::Viewport;
use orrery_systems::mesh::DEFAULT_SUBDIVISIONS;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::view::ViewSpec;

use super::{Headless, Image};

/// Renders `view` of `scene` at `width` × `height` pixels with meshes of
/// `subdivisions` (the window's default is [`DEFAULT_SUBDIVISIONS`]).
pub fn render_view(
    headless: &mut Headless,
    scene: &Scene,
    view: &ViewSpec,
    (width, height): (u32, u32),
    subdivisions: u32,
) -> Result<Image, String> {
    let mut sim = Simulation::new(scene, subdivisions);
    // The viewport first: culling depends on the aspect ratio.
    sim.world.insert_resource(Viewport {
        width_px: width,
        height_px: height,
    });
    view.apply(&mut sim)?;
    headless
        .render(sim.frame(), width, height)
        .map_err(|e| e.to_string())
}

/// The mesh resolution screenshots use unless told otherwise.
pub const SUBDIVISIONS: u32 = DEFAULT_SUBDIVISIONS;
