//! A body's shells, the ground and the top of its atmosphere: the entities
//! that carry them and their sphere meshes.

use std::collections::HashMap;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use glam::Vec3;

/// Which sphere of a body a shell is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShellKind {
    /// The surface, at the planet radius.
    Ground,
    /// The top of the atmosphere.
    Sky,
}

/// A mesh entity belonging to a body.
#[derive(Component, Clone, Debug)]
pub struct Shell {
    pub body: Entity,
    pub kind: ShellKind,
    /// Vertex positions in the body frame, metres.
    pub mesh: Arc<ShellMesh>,
    /// Angle between neighbouring vertices, radians, which sets how far past
    /// the horizon vertices must still be coloured for the triangles that
    /// straddle it.
    pub edge_angle_rad: f32,
}

impl Shell {
    pub fn new(body: Entity, kind: ShellKind, mesh: Arc<ShellMesh>, subdivisions: u32) -> Self {
        Self {
            body,
            kind,
            mesh,
            edge_angle_rad: edge_angle_rad(subdivisions),
        }
    }
}

/// The shell entities of a body.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Shells {
    pub ground: Entity,
    /// Present only for bodies with an atmosphere.
    pub sky: Option<Entity>,
}

/// A triangle mesh of a sphere.
#[derive(Clone, Debug, PartialEq)]
pub struct ShellMesh {
    /// Vertex positions in the body frame, metres.
    pub positions: Vec<Vec3>,
    /// Counter-clockwise triangles seen from outside.
    pub indices: Vec<u32>,
}

/// Subdivisions of the icosahedron by default: 6 gives 40 962 vertices per
/// shell, about one vertex every 1.1 degrees.
pub const DEFAULT_SUBDIVISIONS: u32 = 6;

/// The most subdivisions accepted: 9 gives 2.6 million vertices per shell.
pub const MAX_SUBDIVISIONS: u32 = 9;

/// Unit vectors and triangles of an icosahedron subdivided `subdivisions`
/// times (clamped to [`MAX_SUBDIVISIONS`]): `10 * 4^n + 2` vertices, spread
/// evenly enough that no part of a sphere gets less colour resolution.
pub fn icosphere(subdivisions: u32) -> ShellMesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions.min(MAX_SUBDIVISIONS) {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<Vec3>| {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                positions.push((positions[a as usize] + positions[b as usize]).normalize());
                positions.len() as u32 - 1
            })
        };
        triangles = triangles
            .iter()
            .flat_map(|&[a, b, c]| {
                let ab = midpoint(a, b, &mut positions);
                let bc = midpoint(b, c, &mut positions);
                let ca = midpoint(c, a, &mut positions);
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    ShellMesh {
        positions,
        indices: triangles.into_iter().flatten().collect(),
    }
}

/// The unit sphere `unit` scaled to `radius_m` metres, every vertex on the
/// sphere or just inside it: f32 holds a vertex of a sphere of 10^9 m only
/// to 64 m, and one rounded outward would stand above a camera a millimetre
/// over the ground.
pub fn scaled(unit: &ShellMesh, radius_m: f64) -> ShellMesh {
    let toward_centre = |x: f32| {
        if x > 0.0 {
            x.next_down()
        } else if x < 0.0 {
            x.next_up()
        } else {
            x
        }
    };
    let vertex = |p: &Vec3| {
        let mut vertex = (p.as_dvec3().normalize() * radius_m).as_vec3();
        while vertex.as_dvec3().length() > radius_m {
            vertex = Vec3::from_array(vertex.to_array().map(toward_centre));
        }
        vertex
    };
    ShellMesh {
        positions: unit.positions.iter().map(vertex).collect(),
        indices: unit.indices.clone(),
    }
}

/// Angle between neighbouring vertices of an icosphere with `subdivisions`,
/// radians: the icosahedron's edge angle halved at each subdivision.
pub fn edge_angle_rad(subdivisions: u32) -> f32 {
    let icosahedron_edge = (1.0f32 / 5f32.sqrt()).acos();
    icosahedron_edge / (1u32 << subdivisions.min(MAX_SUBDIVISIONS)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f32 holds a vertex of a sphere of 10^9 m to 64 m: rounded outward, it
    /// would stand above a camera a millimetre over the sphere. Every vertex
    /// lies on or just inside the sphere, at every size.
    #[test]
    fn scaled_vertices_never_stand_outside_the_sphere() {
        let unit = icosphere(DEFAULT_SUBDIVISIONS);
        for radius_m in [1.0, 6.36e6, 6.957e8, 1e9, 1.2345678e9] {
            let mesh = scaled(&unit, radius_m);
            let spacing = f64::from(f32::EPSILON) * radius_m;
            for p in &mesh.positions {
                let length = p.as_dvec3().length();
                assert!(
                    length <= radius_m && length > radius_m - 2.0 * spacing,
                    "a vertex {} m from the centre of a sphere of {radius_m} m",
                    length
                );
            }
        }
    }
}
