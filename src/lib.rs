//! Orrery's drawing: the window, the egui panels, compare mode, device
//! acquisition, the render system and offscreen rendering. The simulation
//! lives in `orrery-systems`; the renderer reads only its frame data, and
//! the UI only reads and edits the world.

pub mod assets;
pub mod compare;
pub mod exposure;
pub mod gpu;
pub mod offscreen;
pub mod render;
pub mod settings;
pub mod ui;
pub mod window;
