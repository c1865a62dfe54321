//! Orrery's simulation: atmosphere physics, the components and resources of
//! a solar system, and the ECS systems that advance it and colour its
//! atmospheres. Nothing here needs a GPU or a window.

pub mod albedo_map;
pub mod atmosphere;
pub mod body;
pub mod camera;
pub mod clock;
pub mod colours;
pub mod compare;
pub mod eclipse;
pub mod frame;
pub mod light;
pub mod mesh;
pub mod orbit;
pub mod progress;
pub mod scene;
pub mod simulation;
pub mod surface;
pub mod system;
pub mod tables;
pub mod timings;
pub mod view;
