//! Spawning a checked scene into the world: one entity per body, with its
//! orbit, spin and light or surface, and its ground and sky shells.

use std::collections::HashMap;
use std::sync::Arc;

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};

use super::schema::{BodySpec, Scene};
use crate::body::{
    Light, Orientation, Radius, SOLAR_LUMINOSITY_W, Spin, Surface, WorldPosition, blackbody_colour,
};
use crate::colours::VertexColours;
use crate::mesh::{Shell, ShellKind, Shells, icosphere, scaled};
use crate::orbit::Orbit;
use crate::surface::SurfaceGenerator;
use crate::system::SolarSystem;

const SECONDS_PER_DAY: f64 = 86_400.0;
const SECONDS_PER_HOUR: f64 = 3_600.0;

/// Spawns the scene's bodies and their shells into `world` and inserts the
/// [`SolarSystem`] resource. `subdivisions` sets the mesh resolution.
pub fn spawn_scene(world: &mut World, scene: &Scene, subdivisions: u32) -> SolarSystem {
    let unit = icosphere(subdivisions);
    let mut entities: HashMap<&str, Entity> = HashMap::new();
    let mut system = SolarSystem {
        distance_scale: scene.distance_scale,
        ..Default::default()
    };
    for body in &scene.bodies {
        let entity = world
            .spawn((
                Name::new(body.name.clone()),
                Radius(body.radius_m),
                WorldPosition(DVec3::ZERO),
                Orientation::default(),
            ))
            .id();
        entities.insert(body.name.as_str(), entity);
        system.bodies.push(entity);
    }
    for body in &scene.bodies {
        let entity = entities[body.name.as_str()];
        let mut commands = world.entity_mut(entity);
        if let Some(star) = &body.star {
            commands.insert(Light {
                colour: blackbody_colour(star.temperature_k),
                luminosity_w: star.luminosity_suns * SOLAR_LUMINOSITY_W,
            });
            system.stars.push(entity);
        } else {
            commands.insert(Surface {
                albedo: Vec3::from(body.albedo),
            });
            if let Some(spec) = body.surface {
                commands.insert(SurfaceGenerator::new(spec));
            }
            if let Some(map) = scene.albedo_maps.get(&body.name) {
                commands.insert(map.clone());
            }
        }
        if let (Some(parent), Some(orbit)) = (&body.parent, &body.orbit) {
            let parent_spec = scene.bodies.iter().find(|b| &b.name == parent);
            let around_star = parent_spec.is_some_and(|p| p.star.is_some());
            let scale = if around_star {
                scene.distance_scale
            } else {
                1.0
            };
            commands.insert(Orbit {
                parent: entities[parent.as_str()],
                semi_major_axis_m: orbit.semi_major_axis_m * scale,
                eccentricity: orbit.eccentricity,
                inclination_rad: orbit.inclination_deg.to_radians(),
                ascending_node_rad: orbit.ascending_node_deg.to_radians(),
                periapsis_rad: orbit.periapsis_deg.to_radians(),
                period_s: orbit.period_days * SECONDS_PER_DAY,
                phase_rad: orbit.phase_deg.to_radians(),
            });
        }
        if let Some(spin) = &body.spin {
            commands.insert(Spin {
                period_s: spin.period_hours * SECONDS_PER_HOUR,
                axial_tilt_rad: spin.axial_tilt_deg.to_radians(),
                phase_rad: spin.phase_deg.to_radians(),
            });
        }
        if body.star.is_some() {
            continue;
        }
        let atmosphere = body
            .atmosphere
            .map(|spec| spec.atmosphere(body.radius_m as f32));
        let ground_mesh = Arc::new(scaled(&unit, body.radius_m));
        let ground = world
            .spawn((
                Shell::new(entity, ShellKind::Ground, ground_mesh, subdivisions),
                VertexColours::default(),
            ))
            .id();
        let sky = atmosphere.map(|a| {
            let sky_mesh = Arc::new(scaled(&unit, f64::from(a.top_radius)));
            world
                .spawn((
                    Shell::new(entity, ShellKind::Sky, sky_mesh, subdivisions),
                    VertexColours::default(),
                ))
                .id()
        });
        let mut commands = world.entity_mut(entity);
        commands.insert(Shells { ground, sky });
        if let Some(atmosphere) = atmosphere {
            commands.insert(atmosphere);
        }
    }
    system.orbit_order = orbit_order(scene, &entities);
    world.insert_resource(system.clone());
    system
}

/// Bodies with every parent before its children (the scene has been
/// checked for cycles).
fn orbit_order(scene: &Scene, entities: &HashMap<&str, Entity>) -> Vec<Entity> {
    let depth = |body: &BodySpec| {
        let mut depth = 0;
        let mut current = body;
        while let Some(parent) = &current.parent {
            depth += 1;
            match scene.bodies.iter().find(|b| &b.name == parent) {
                Some(next) if depth <= scene.bodies.len() => current = next,
                _ => break,
            }
        }
        depth
    };
    let mut ordered: Vec<&BodySpec> = scene.bodies.iter().collect();
    ordered.sort_by_key(|b| depth(b));
    ordered.iter().map(|b| entities[b.name.as_str()]).collect()
}
