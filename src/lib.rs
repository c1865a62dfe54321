//! Orrery's drawing: device acquisition, the render system, offscreen
//! rendering, the window and the egui panels. The simulation lives in `orrery-systems`;
//! the renderer reads only its frame data, and the UI only reads and edits
//! the world.

pub mod app;
pub mod compare_panel;
pub mod compare_view;
pub mod gpu;
pub mod headless;
pub mod input;
pub mod overlay;
pub mod render;
pub mod screenshot;
pub mod split_view;
pub mod table_image;
pub mod ui;
