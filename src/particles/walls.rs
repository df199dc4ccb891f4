//! Walls the particles collide with: planes and triangulated gmsh patches
//! ([`super::mesh_wall`]). Walls are static and carry a material; the contact law is the
//! particles' (Hertz–Mindlin with the wall as a body of infinite radius and mass).

use super::dem::Domain;
use super::mesh_wall::{MeshWall, WallPoint};
use super::Vec3;

/// Geometry of a wall.
#[derive(Debug)]
pub enum WallShape {
    /// Infinite plane through `point` with unit `normal` pointing into the domain
    /// (one-sided: a particle behind it is outside the domain).
    Plane {
        /// A point on the plane [m].
        point: Vec3,
        /// Unit normal towards the particles.
        normal: Vec3,
    },
    /// Boundary patches of a gmsh mesh.
    Mesh(Box<MeshWall>),
}

/// A static wall.
#[derive(Debug)]
pub struct Wall {
    /// Name (case file key, messages).
    pub name: String,
    /// Material index.
    pub material: u32,
    /// Geometry.
    pub shape: WallShape,
}

impl Wall {
    /// Points of this wall within `reach` of `centre`, appended to `out`.
    #[inline]
    pub fn touching(&self, centre: &Vec3, reach: f64, out: &mut Vec<WallPoint>) {
        match &self.shape {
            WallShape::Plane { point, normal } => {
                let d = (centre - point).dot(normal);
                // Behind the plane by more than a radius: outside the domain, not a contact.
                if d <= reach && d > -reach {
                    out.push(WallPoint {
                        point: centre - d * normal,
                        normal: *normal,
                        distance: d,
                        element_tag: 0,
                    });
                }
            }
            WallShape::Mesh(m) => m.touching(centre, reach, out),
        }
    }
}

/// Plane walls of material `material` on every non-periodic face of the box, named
/// `xmin`, `xmax`, `ymin`, …, normals pointing inwards.
pub fn box_planes(domain: &Domain, material: u32) -> Vec<Wall> {
    let mut walls = Vec::new();
    for a in 0..3 {
        if domain.periodic[a] {
            continue;
        }
        let ax = ["x", "y", "z"][a];
        let mut n = Vec3::zeros();
        n[a] = 1.0;
        walls.push(Wall {
            name: format!("{ax}min"),
            material,
            shape: WallShape::Plane {
                point: domain.lo,
                normal: n,
            },
        });
        walls.push(Wall {
            name: format!("{ax}max"),
            material,
            shape: WallShape::Plane {
                point: domain.hi,
                normal: -n,
            },
        });
    }
    walls
}
