//! A prescribed velocity in place of the flow stage: the classic advection tests of a VoF
//! scheme (Zalesak's slotted disk, Rider & Kothe's single vortex) on the polyhedral mesh,
//! with the flow solver left out.
//!
//! The velocity is given by a vector potential, $\mathbf u = \nabla\times\mathbf A$, and
//! each face flux is its circulation $\phi_f = \oint_{\partial f}\mathbf A\cdot d\mathbf l$
//! (Stokes; three-point Gauss on every edge, at the middle of the step): every edge enters
//! the two faces of a cell that share it with opposite signs, so the fluxes of every cell
//! sum to zero to round-off on any mesh, as a converged pressure solve makes them in a
//! flow run.
//!
//! The effect states the Courant limit of an adaptive step from the last flux and
//! reports `flux_divergence_defect`, the largest $\Delta t|\nabla\cdot\phi|$ (the
//! transport's boundedness defect per step; round-off here).

use super::vof::VofAdvection;
use crate::effect::{DtLimit, Effect, Metrics};
use crate::expr::Expr;
use crate::mesh::{Mesh, Vec3};

/// Gauss–Legendre points and weights on [0, 1].
const GAUSS: [(f64, f64); 3] = [
    (0.112_701_665_379_258_31, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.887_298_334_620_741_7, 5.0 / 18.0),
];

/// $\int_p^q \mathbf A\cdot d\mathbf l$ at time `t`.
fn edge_circulation(a: &[Expr; 3], p: &Vec3, q: &Vec3, t: f64) -> f64 {
    let d = q - p;
    GAUSS
        .iter()
        .map(|&(s, w)| {
            let x = p + s * d;
            // (a component along which the edge does not run is not evaluated: the
            // axis-aligned edges of hexahedral meshes need one expression, not three)
            let c = |k: usize| {
                if d[k] == 0.0 {
                    0.0
                } else {
                    a[k].eval(&x, t) * d[k]
                }
            };
            w * (c(0) + c(1) + c(2))
        })
        .sum()
}

/// The face fluxes $\oint\mathbf A\cdot d\mathbf l$ of every local face, from the
/// circulations of the mesh's edges (each evaluated once per step, shared by the faces
/// around it with their orientation: a cell's fluxes cancel exactly edge by edge).
pub struct EdgeFluxes {
    /// The distinct edges (local point ids, smaller first).
    edges: Vec<(usize, usize)>,
    /// CSR offsets into `face_edges`, per face.
    offsets: Vec<usize>,
    /// (edge, +1 or -1) of each face's edges, in the face's vertex order.
    face_edges: Vec<(usize, f64)>,
}

impl EdgeFluxes {
    /// The edges of `mesh`.
    pub fn new(mesh: &Mesh) -> EdgeFluxes {
        let mut index = std::collections::HashMap::new();
        let mut edges = Vec::new();
        let mut offsets = vec![0];
        let mut face_edges = Vec::new();
        for f in 0..mesh.n_faces() {
            let nodes = mesh.face(f);
            for k in 0..nodes.len() {
                let (i, j) = (nodes[k], nodes[(k + 1) % nodes.len()]);
                let key = (i.min(j), i.max(j));
                let e = *index.entry(key).or_insert_with(|| {
                    edges.push(key);
                    edges.len() - 1
                });
                face_edges.push((e, if i < j { 1.0 } else { -1.0 }));
            }
            offsets.push(face_edges.len());
        }
        EdgeFluxes {
            edges,
            offsets,
            face_edges,
        }
    }

    /// Face fluxes out of the owner (the face's vertices run right-handed about its
    /// owner-outward normal) at time `t` [m³/s].
    pub fn fluxes(&self, mesh: &Mesh, a: &[Expr; 3], t: f64) -> Vec<f64> {
        let circulation: Vec<f64> = self
            .edges
            .iter()
            .map(|&(i, j)| edge_circulation(a, &mesh.points[i], &mesh.points[j], t))
            .collect();
        self.offsets
            .windows(2)
            .map(|w| {
                self.face_edges[w[0]..w[1]]
                    .iter()
                    .map(|&(e, sign)| sign * circulation[e])
                    .sum()
            })
            .collect()
    }
}

/// Largest $\Delta t\,|\sum_f\phi_f|/V$ over the owned cells (all ranks): the transport's
/// boundedness defect per step.
fn divergence_defect(mesh: &Mesh, phi: &[f64], dt: f64) -> f64 {
    let d = crate::discretisation::fvc::div(mesh, phi);
    mesh.max(d.iter().map(|x| x.abs() * dt).fold(0.0, f64::max))
}

/// A prescribed divergence-free velocity $\nabla\times\mathbf A$ as face fluxes.
pub struct PrescribedFlow {
    potential: [Expr; 3],
    edges: EdgeFluxes,
    max_courant: Option<f64>,
    /// The face flux of the last step (at its middle) [m³/s].
    pub phi: Vec<f64>,
    max_defect: f64,
}

impl PrescribedFlow {
    /// The case's prescribed velocity, if it has one (`[free_surface.kinematic]`), with
    /// the fluxes at $t = 0$ (the first step's Courant number).
    pub fn from_case(mesh: &Mesh, case: &crate::case::Case) -> Option<PrescribedFlow> {
        let (potential, time) = case.free_surface.as_ref()?.kinematic.as_ref()?;
        let edges = EdgeFluxes::new(mesh);
        let phi = edges.fluxes(mesh, potential, 0.0);
        Some(PrescribedFlow {
            potential: potential.clone(),
            edges,
            max_courant: time.limits.max_courant,
            phi,
            max_defect: 0.0,
        })
    }

    /// The face fluxes at the middle of the step from `t` to `t + dt`, kept as the
    /// step's flux.
    pub fn advance(&mut self, mesh: &Mesh, t: f64, dt: f64) -> &[f64] {
        self.phi = self.edges.fluxes(mesh, &self.potential, t + 0.5 * dt);
        self.max_defect = self.max_defect.max(divergence_defect(mesh, &self.phi, dt));
        &self.phi
    }
}

impl Effect for PrescribedFlow {
    fn name(&self) -> &'static str {
        "prescribed velocity"
    }

    /// The Courant limit of an adaptive step, from the last step's flux.
    fn dt_limit(&self, mesh: Option<&Mesh>, last_dt: f64) -> Option<DtLimit> {
        let co_max = self.max_courant?;
        let co = VofAdvection::courant(mesh?, &self.phi, last_dt);
        Some(DtLimit {
            dt: if co > 0.0 {
                last_dt * co_max / co
            } else {
                f64::INFINITY
            },
            name: "courant",
        })
    }

    fn metrics(&self, _mesh: Option<&Mesh>, _t: f64, m: &mut Metrics) {
        m.insert("flux_divergence_defect".into(), self.max_defect);
    }
}
