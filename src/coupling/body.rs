//! Fixed solids inside the mesh (`[[coupling.fixed]]`): a fibre, a post — bodies that do
//! not move and are not DEM particles, but that the flow sees as the resolved particles'
//! surfaces are seen.
//!
//! A fixed body is a shape with a signed distance $d(\mathbf x)$ ($< 0$ inside); only the
//! infinite cylinder of axis $\mathbf a$ through $\mathbf p$ and radius $b$ for now,
//! $d = |(\mathbf x - \mathbf p) - ((\mathbf x - \mathbf p)\cdot\hat{\mathbf a})\hat{\mathbf a}| - b$
//! (a vertical fibre through the pool, the check of the contact angle on an immersed
//! solid, `meniscus_plate_fibre.csv`). Built once, as the flow sees it:
//! - its **solid fraction** per cell, the exact integral of the piecewise-linear
//!   distance over the cell's tetrahedra as for a sphere ([`super::void_fraction`]),
//!   added to the particles' after every update of theirs (so $\epsilon_f$ counts both);
//! - its **forcing**: the cells whose centre lies inside are held at rest by the same
//!   stiff implicit source as a particle's solid cells ([`super::forcing`]), the
//!   velocity correction (Eqs. 42–45) imposes rest there too. The cells outside the
//!   surface are not reconstructed (no interface-cell stencil): the no-slip surface is a
//!   stair step of the cells inside, which is what a static meniscus needs (a flow past
//!   a fixed body at the accuracy of a particle's would need the stencil);
//! - its **wetting**: the immersed free surface (Eqs. 19–33) continues $\alpha$ into it with
//!   its material's contact angle, the inward normal $\mathbf n_s = -\nabla d$ exact.
//!   No capillary force is kept (the body does not move), and `ghost_heights` does not
//!   see it.

use crate::case::FixedSection;
use crate::mesh::{Mesh, Vec3};

use super::void_fraction::{cell_fraction, CellIndex};

/// A fixed body's shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// An infinite cylinder: a point on its axis, the axis (unit) and the radius [m].
    Cylinder {
        /// A point of the axis [m].
        point: Vec3,
        /// The axis, unit.
        axis: Vec3,
        /// The radius [m].
        radius: f64,
    },
}

impl Shape {
    /// The signed distance to the surface [m], negative inside.
    pub fn distance(&self, x: &Vec3) -> f64 {
        match *self {
            Shape::Cylinder {
                point,
                axis,
                radius,
            } => {
                let d = x - point;
                (d - d.dot(&axis) * axis).norm() - radius
            }
        }
    }

    /// The unit normal into the body at `x` ($-\nabla d$), `None` on the axis.
    pub fn inward_normal(&self, x: &Vec3) -> Option<Vec3> {
        match *self {
            Shape::Cylinder { point, axis, .. } => {
                let d = x - point;
                let radial = d - d.dot(&axis) * axis;
                (-radial).try_normalize(1e-12 * (1.0 + d.norm()))
            }
        }
    }

    /// A length the shape's features are measured in (the radius) [m].
    pub fn size(&self) -> f64 {
        match *self {
            Shape::Cylinder { radius, .. } => radius,
        }
    }
}

/// A fixed body: its shape and its material's contact angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedBody {
    /// The shape.
    pub shape: Shape,
    /// $(\cos\theta, \sin\theta)$ of its material's contact angle (measured in the liquid).
    pub angle: (f64, f64),
}

impl FixedBody {
    /// The case's fixed body: its material's contact angle (default 90°); the case
    /// parser checked the shape and the material.
    pub fn from_section(s: &FixedSection, contact_angle: Option<f64>) -> FixedBody {
        let axis = Vec3::from(s.axis).normalize();
        let t = contact_angle.unwrap_or(90.0).to_radians();
        FixedBody {
            shape: Shape::Cylinder {
                point: Vec3::from(s.point),
                axis,
                radius: s.radius,
            },
            angle: (t.cos(), t.sin()),
        }
    }
}

/// The owned cells the fixed bodies cover: (cell, solid fraction, body), computed once
/// (every owned cell is classified by the distance of its box: O(cells), at the start).
pub fn cover(mesh: &Mesh, index: &CellIndex, bodies: &[FixedBody]) -> Vec<(usize, f64, u32)> {
    let mut out = Vec::new();
    for (j, b) in bodies.iter().enumerate() {
        for c in 0..mesh.n_owned {
            let (lo, hi) = index.cell_box(c);
            let centre = 0.5 * (lo + hi);
            let half = 0.5 * (hi - lo).norm();
            let d = b.shape.distance(&centre);
            let fraction = if d >= half {
                continue;
            } else if d < -half {
                1.0
            } else {
                cell_fraction(mesh, c, &|x: &Vec3| b.shape.distance(x))
            };
            if fraction > 0.0 {
                out.push((c, fraction, j as u32));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cylinder's distance and normal: exact off the axis, along any axis.
    #[test]
    fn cylinder_distance_and_normal() {
        let axis = Vec3::new(1.0, 1.0, 0.0).normalize();
        let s = Shape::Cylinder {
            point: Vec3::new(0.0, 0.0, 1.0),
            axis,
            radius: 0.5,
        };
        let off = Vec3::new(0.0, 0.0, 1.0);
        for t in [-3.0, 0.0, 2.5] {
            let x = Vec3::new(0.0, 0.0, 1.0) + t * axis + 2.0 * off;
            assert!((s.distance(&x) - 1.5).abs() < 1e-12);
            let n = s.inward_normal(&x).unwrap();
            assert!((n + off).norm() < 1e-12, "{n:?}");
        }
        assert!(s.inward_normal(&Vec3::new(0.0, 0.0, 1.0)).is_none());
        assert!((s.distance(&Vec3::new(0.0, 0.0, 1.0)) + 0.5).abs() < 1e-12);
    }

    /// The cover of a vertical cylinder through the unit box: its solid volume is
    /// $\pi b^2$ to second order in the cell size (the piecewise-linear distance, as for
    /// a sphere), cells wholly inside get 1, and the cover is the same on 2 ranks.
    #[test]
    fn a_cylinder_covers_its_volume() {
        use crate::coupling::void_fraction::tests::gmsh_mesh;
        let s = crate::linalg::test_session();
        let body = FixedBody {
            shape: Shape::Cylinder {
                point: Vec3::new(0.503, 0.497, 0.0),
                axis: Vec3::z(),
                radius: 0.25,
            },
            angle: (0.0, 1.0),
        };
        let exact = std::f64::consts::PI * 0.25 * 0.25;
        let mut errors = Vec::new();
        for n in [8, 16, 32] {
            let Some(m) = gmsh_mesh("hex_box.geo", n, s.world()) else {
                return;
            };
            let index = CellIndex::new(&m);
            let cells = cover(&m, &index, &[body]);
            let mut volume = 0.0;
            for &(c, f, j) in &cells {
                assert_eq!(j, 0);
                volume += f * m.cell_volume[c];
                let (lo, hi) = index.cell_box(c);
                let corners_inside = (0..8).all(|k| {
                    let x = Vec3::new(
                        if k & 1 == 0 { lo.x } else { hi.x },
                        if k & 2 == 0 { lo.y } else { hi.y },
                        lo.z,
                    );
                    body.shape.distance(&x) < 0.0
                });
                if corners_inside {
                    assert_eq!(f, 1.0, "cell {c}");
                }
            }
            let volume = m.sum(volume);
            errors.push((volume - exact).abs() / exact);
        }
        eprintln!("cylinder cover: relative volume errors {errors:?}");
        for k in 1..errors.len() {
            let order = (errors[k - 1] / errors[k]).log2();
            assert!(order > 1.7, "order {order} ({errors:?})");
        }
        assert!(errors[2] < 2e-3, "{errors:?}");
    }
}
