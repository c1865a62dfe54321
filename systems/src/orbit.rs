//! Keplerian orbits, solved hierarchically so that moons follow planets.

use std::f64::consts::TAU;

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3};

use crate::body::{Orientation, Spin, WorldPosition};
use crate::clock::Clock;
use crate::system::SolarSystem;
use crate::timings::Timings;

/// An elliptical orbit around a parent body.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub parent: Entity,
    /// Semi-major axis, metres (already compressed where the scene says so).
    pub semi_major_axis_m: f64,
    /// Eccentricity, in [0, 1).
    pub eccentricity: f64,
    /// Inclination to the ecliptic, radians.
    pub inclination_rad: f64,
    /// Longitude of the ascending node, radians.
    pub ascending_node_rad: f64,
    /// Argument of periapsis, radians.
    pub periapsis_rad: f64,
    /// Orbital period, seconds.
    pub period_s: f64,
    /// Mean anomaly at time zero, radians.
    pub phase_rad: f64,
}

impl Orbit {
    /// Position relative to the parent at `time_s` seconds, metres.
    pub fn offset_at(&self, time_s: f64) -> DVec3 {
        let e = self.eccentricity;
        // The remainder is exact, where `time_s / period_s` would round away
        // millimetres of a moon's place centuries out.
        let turns = time_s.rem_euclid(self.period_s) / self.period_s;
        let mean_anomaly = TAU * turns + self.phase_rad;
        let eccentric = eccentric_anomaly(mean_anomaly, e);
        let a = self.semi_major_axis_m;
        // Perifocal coordinates: periapsis along +x, motion toward -z so that
        // the orbit turns counter-clockwise seen from +y.
        let along = a * (eccentric.cos() - e);
        let across = a * (1.0 - e * e).sqrt() * eccentric.sin();
        let plane = DQuat::from_rotation_y(self.ascending_node_rad)
            * DQuat::from_rotation_x(self.inclination_rad)
            * DQuat::from_rotation_y(self.periapsis_rad);
        plane * DVec3::new(along, 0.0, -across)
    }

    /// The greatest speed along the orbit relative to the parent, at
    /// periapsis: `2 pi a / P * sqrt((1 + e) / (1 - e))`, metres per second.
    pub fn max_speed_m_per_s(&self) -> f64 {
        let e = self.eccentricity;
        TAU * self.semi_major_axis_m / self.period_s * ((1.0 + e) / (1.0 - e)).sqrt()
    }
}

/// Solves Kepler's equation `M = E - e sin E` for the eccentric anomaly E
/// (radians), by Newton's method from a start that converges for every
/// e < 1.
pub fn eccentric_anomaly(mean_anomaly_rad: f64, eccentricity: f64) -> f64 {
    let m = mean_anomaly_rad.rem_euclid(TAU);
    let e = eccentricity;
    // Starting at pi for high eccentricity avoids Newton's overshoot near
    // periapsis (Danby 1988).
    let mut x = if e > 0.8 { std::f64::consts::PI } else { m };
    for _ in 0..50 {
        let step = (x - e * x.sin() - m) / (1.0 - e * x.cos());
        x -= step;
        if step.abs() < 1e-14 {
            break;
        }
    }
    x
}

/// Every body's orbit in an order with parents before their children: what
/// places every body at any time, for the frame's orbits and for searches
/// through time alike.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OrbitChain {
    /// The bodies, parents before their children.
    pub bodies: Vec<Entity>,
    /// Each body's orbit with its parent's index in `bodies`; `None` for a
    /// body fixed at the origin. A parent that is not an earlier body is
    /// taken to sit at the origin.
    links: Vec<Option<(Option<usize>, Orbit)>>,
}

impl OrbitChain {
    /// The chain of `order` (parents first), with each body's orbit as
    /// `orbit_of` gives it.
    pub fn new(order: &[Entity], orbit_of: impl Fn(Entity) -> Option<Orbit>) -> Self {
        let links = order
            .iter()
            .enumerate()
            .map(|(i, &body)| {
                orbit_of(body).map(|orbit| {
                    let parent = order[..i].iter().position(|&p| p == orbit.parent);
                    (parent, orbit)
                })
            })
            .collect();
        Self {
            bodies: order.to_vec(),
            links,
        }
    }

    /// Every body's centre at `time_s` seconds, world metres, in the order
    /// of [`OrbitChain::bodies`], written over `positions`.
    pub fn positions_at(&self, time_s: f64, positions: &mut Vec<DVec3>) {
        positions.clear();
        for link in &self.links {
            let centre = match link {
                Some((parent, orbit)) => {
                    let origin = parent.map_or(DVec3::ZERO, |p| positions[p]);
                    origin + orbit.offset_at(time_s)
                }
                None => DVec3::ZERO,
            };
            positions.push(centre);
        }
    }

    /// The index in [`OrbitChain::bodies`] of the parent of the body at
    /// `index`, and the orbit around it.
    pub fn link(&self, index: usize) -> Option<(Option<usize>, Orbit)> {
        self.links.get(index).copied().flatten()
    }
}

/// Moves every body along its orbit and turns it on its axis, parents before
/// their children.
pub fn update_orbits(
    clock: Res<Clock>,
    system: Res<SolarSystem>,
    mut bodies: Query<(
        &mut WorldPosition,
        &mut Orientation,
        Option<&Orbit>,
        Option<&Spin>,
    )>,
    mut timings: ResMut<Timings>,
    mut positions: Local<Vec<DVec3>>,
) {
    let start = std::time::Instant::now();
    let chain = OrbitChain::new(&system.orbit_order, |body| {
        bodies
            .get(body)
            .ok()
            .and_then(|(_, _, orbit, _)| orbit.copied())
    });
    chain.positions_at(clock.time_s, &mut positions);
    for (&entity, &centre) in chain.bodies.iter().zip(positions.iter()) {
        let Ok((mut position, mut orientation, _, spin)) = bodies.get_mut(entity) else {
            continue;
        };
        // Assigning only on change keeps change detection meaningful for a
        // paused clock.
        position.set_if_neq(WorldPosition(centre));
        if let Some(spin) = spin.copied() {
            orientation.set_if_neq(Orientation(spin.orientation_at(clock.time_s)));
        }
    }
    timings.record("update_orbits", start);
}
