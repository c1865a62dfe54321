//! The world and its schedule, run once per frame.

use std::fmt;

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::ScheduleLabel;

use crate::atmosphere::Atmosphere;
use crate::body::Radius;
use crate::camera::{
    BodyView, Camera, CameraInput, CameraRig, Viewport, apply_camera_input, update_camera,
};
use crate::clock::{Clock, advance_clock};
use crate::colours::update_vertex_colours;
use crate::frame::{FrameData, extract_frame};
use crate::light::{CustomLight, LightSelection};
use crate::mesh::DEFAULT_SUBDIVISIONS;
use crate::orbit::update_orbits;
use crate::scene::{Scene, spawn_scene};
use crate::system::SolarSystem;
use crate::tables::{ScatterSettings, TableBuilds, rebuild_lookup_tables};
use crate::timings::Timings;

/// A body name the scene does not have, with the names it does, so that
/// the message can offer them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownBody {
    pub name: String,
    pub known: Vec<String>,
}

impl fmt::Display for UnknownBody {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the scene has no body named \"{}\"; it has {}",
            self.name,
            self.known.join(", ")
        )
    }
}

impl std::error::Error for UnknownBody {}

/// The stages of a frame, run in this order.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    Input,
    Time,
    Orbits,
    Tables,
    Camera,
    VertexColours,
    Extract,
}

/// The label of the per-frame schedule.
#[derive(ScheduleLabel, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Frame;

/// Orrery's simulation: the ECS world of a scene and the schedule that
/// advances it by one frame.
pub struct Simulation {
    pub world: World,
    schedule: Schedule,
}

impl Simulation {
    /// Spawns `scene` with meshes of `subdivisions` and the camera in orbit
    /// of its first body with an atmosphere (else its first body).
    pub fn new(scene: &Scene, subdivisions: u32) -> Self {
        let mut world = World::new();
        world.init_resource::<Clock>();
        world.init_resource::<Camera>();
        world.init_resource::<CameraInput>();
        world.init_resource::<Viewport>();
        world.init_resource::<ScatterSettings>();
        world.init_resource::<TableBuilds>();
        world.init_resource::<LightSelection>();
        world.init_resource::<CustomLight>();
        world.init_resource::<Timings>();
        world.init_resource::<FrameData>();
        let system = spawn_scene(&mut world, scene, subdivisions);
        let mut with_atmosphere = world.query_filtered::<Entity, With<Atmosphere>>();
        let first_with_air = system
            .bodies
            .iter()
            .copied()
            .find(|&e| with_atmosphere.get(&world, e).is_ok());
        if let Some(body) = first_with_air.or(system.bodies.first().copied()) {
            let radius = world.get::<Radius>(body).map_or(1.0, |r| r.0);
            world.insert_resource(CameraRig::Body(BodyView::orbit(body, 2.0 * radius)));
        } else {
            world.init_resource::<CameraRig>();
        }
        if let Some(&star) = system.stars.first() {
            world.insert_resource(LightSelection::Star(star));
        }
        Self {
            world,
            schedule: frame_schedule(),
        }
    }

    /// The default scene's meshes.
    pub fn with_default_meshes(scene: &Scene) -> Self {
        Self::new(scene, DEFAULT_SUBDIVISIONS)
    }

    /// Runs one frame after `real_delta_s` real seconds.
    pub fn update(&mut self, real_delta_s: f64) {
        self.world.resource_mut::<Clock>().real_delta_s = real_delta_s;
        self.schedule.run(&mut self.world);
    }

    /// What the renderer draws, as of the latest [`Simulation::update`].
    pub fn frame(&self) -> &FrameData {
        self.world.resource::<FrameData>()
    }

    /// The body called `name`, or an error listing the names there are.
    pub fn body_named(&mut self, name: &str) -> Result<Entity, UnknownBody> {
        body_named(&mut self.world, name)
    }

    /// The loaded bodies.
    pub fn system(&self) -> &SolarSystem {
        self.world.resource::<SolarSystem>()
    }
}

/// The body of `world` called `name`, or an error listing the names there
/// are.
pub fn body_named(world: &mut World, name: &str) -> Result<Entity, UnknownBody> {
    let mut names = world.query::<(Entity, &Name)>();
    let found = names.iter(world).find(|(_, n)| n.as_str() == name);
    found.map(|(e, _)| e).ok_or_else(|| UnknownBody {
        name: name.to_string(),
        known: names
            .iter(world)
            .map(|(_, n)| n.as_str().to_string())
            .collect(),
    })
}

/// The per-frame schedule: input, time, orbits, tables, camera, vertex
/// colours, extract, each stage after the one before.
pub fn frame_schedule() -> Schedule {
    let mut schedule = Schedule::new(Frame);
    schedule.configure_sets(
        (
            Stage::Input,
            Stage::Time,
            Stage::Orbits,
            Stage::Tables,
            Stage::Camera,
            Stage::VertexColours,
            Stage::Extract,
        )
            .chain(),
    );
    schedule.add_systems((
        apply_camera_input.in_set(Stage::Input),
        advance_clock.in_set(Stage::Time),
        update_orbits.in_set(Stage::Orbits),
        rebuild_lookup_tables.in_set(Stage::Tables),
        update_camera.in_set(Stage::Camera),
        update_vertex_colours.in_set(Stage::VertexColours),
        extract_frame.in_set(Stage::Extract),
    ));
    schedule
}
