//! The liquid fraction carried by a prescribed velocity: the classic advection tests of
//! a VoF scheme (Zalesak's slotted disk, Rider & Kothe's single vortex) on the polyhedral
//! mesh, with the flow solver left out.
//!
//! The velocity is given by a vector potential, $\mathbf u = \nabla\times\mathbf A$, and
//! each face flux is its circulation $\phi_f = \oint_{\partial f}\mathbf A\cdot d\mathbf l$
//! (Stokes; three-point Gauss on every edge, at the middle of the step): every edge enters
//! the two faces of a cell that share it with opposite signs, so the fluxes of every cell
//! sum to zero to round-off on any mesh, as a converged pressure solve makes them in a
//! flow run.
//!
//! Reported (`summary.json`): `volume_change_per_step` (largest $|V^{n+1} - V^n +
//! \text{outflow}|/V^0$), `volume_drift` ($|V^{end} - V^0|/V^0$), `alpha_min`/`alpha_max`
//! over the run, `shape_error` ($\sum_P V_P|\alpha_P - \alpha^0_P| / \sum_P V_P\alpha^0_P$,
//! the L1 error of a flow that returns the liquid to where it started), `max_courant`,
//! steps and `cell_steps_per_s`.

use std::collections::BTreeMap;
use std::time::Instant;

use mpi::topology::{Communicator, SimpleCommunicator};

use super::vof::{liquid_volume, VofAdvection};
use crate::case::Case;
use crate::expr::Expr;
use crate::fields::{BoundaryCondition, ScalarField};
use crate::io::xdmf::XdmfWriter;
use crate::io::Summary;
use crate::mesh::{Mesh, Vec3};
use crate::simulation::{RunOptions, SimError};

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

/// Runs a `[free_surface.kinematic]` case.
pub fn run(case: &Case, comm: &SimpleCommunicator, opts: &RunOptions) -> Result<Summary, SimError> {
    let rank = comm.rank();
    let fs = case
        .free_surface
        .as_ref()
        .ok_or_else(|| SimError::Input("no [free_surface] section".into()))?;
    let (potential, time) = fs
        .kinematic
        .as_ref()
        .ok_or_else(|| SimError::Input("no [free_surface.kinematic] section".into()))?;
    let (mesh, quality, mut timers, started) = crate::simulation::start_run(case, comm)?;
    let (scheme, mut alpha, alpha0) = {
        let _t = timers.scope("setup");
        let scheme =
            VofAdvection::new(&mesh, fs.compression, fs.time_scheme).map_err(SimError::Input)?;
        let mut alpha = ScalarField::new(
            "alpha",
            &mesh,
            vec![BoundaryCondition::ZeroGradient; mesh.patches.len()],
        );
        alpha.values = super::init::volume_fraction(&mesh, &fs.initial, fs.initial_depth);
        alpha.update_boundary(&mesh);
        let alpha0 = alpha.values.clone();
        (scheme, alpha, alpha0)
    };
    let v0 = liquid_volume(&mesh, &alpha.values);
    if v0 <= 0.0 {
        return Err(SimError::Input(format!(
            "{}: free_surface.initial puts no liquid in the mesh",
            case.path.display()
        )));
    }
    crate::log0!(
        rank,
        "meniscus: free surface (kinematic) on {} cells, {} rank(s); liquid volume {v0:.6e} m3",
        mesh.n_global,
        mesh.size()
    );

    let (out, mut writer) = crate::simulation::open_output(case, opts, &mesh, comm)?;
    let write = |w: &mut Option<XdmfWriter>, a: &ScalarField, t: f64| -> Result<(), SimError> {
        if let Some(w) = w.as_mut() {
            w.write(t, &[("alpha", a.owned(&mesh))], &[])?;
        }
        Ok(())
    };
    write(&mut writer, &alpha, 0.0)?;

    let interval = time.write_interval.unwrap_or(time.end_time);
    let mut next_write = interval.min(time.end_time);
    let (mut t, mut dt, mut steps) = (0.0f64, time.limits.dt, 0usize);
    let (mut max_co, mut max_change, mut max_defect) = (0.0f64, 0.0f64, 0.0f64);
    let (mut amin, mut amax) = (f64::INFINITY, f64::NEG_INFINITY);
    let edges = EdgeFluxes::new(&mesh);
    let mut last_phi = {
        let _t = timers.scope("fluxes");
        edges.fluxes(&mesh, potential, 0.0)
    };
    let loop_start = Instant::now();
    let mut last_log = Instant::now();
    while t < time.end_time * (1.0 - 1e-12) {
        let step = crate::step::choose_dt_with(
            &time.limits,
            || VofAdvection::courant(&mesh, &last_phi, dt),
            dt,
            next_write - t,
        );
        let phi = {
            let _t = timers.scope("fluxes");
            edges.fluxes(&mesh, potential, t + 0.5 * step.dt)
        };
        let report = {
            let _t = timers.scope("advection");
            scheme.advance(&mesh, &mut alpha, &phi, step.dt).1
        };
        max_defect = max_defect.max(divergence_defect(&mesh, &phi, step.dt));
        steps += 1;
        t += step.dt;
        if time.limits.max_courant.is_some() {
            dt = step.target;
        }
        if !(report.min.is_finite() && report.max.is_finite()) {
            let bad = (0..mesh.n_owned)
                .find(|&c| !alpha.values[c].is_finite())
                .unwrap_or(0);
            return Err(SimError::NonFinite {
                stage: format!("free-surface advection, step {steps}"),
                field: "alpha".into(),
                cell: mesh.global_id(bad),
                element_tag: mesh.element_tag.get(bad).copied().unwrap_or(0),
                centre: mesh.cell_centre[bad],
            });
        }
        max_co = max_co.max(report.courant);
        amin = amin.min(report.min);
        amax = amax.max(report.max);
        max_change = max_change
            .max((report.volume_after - report.volume_before + report.boundary_outflow).abs() / v0);
        last_phi = phi;
        if opts.progress
            && (last_log.elapsed().as_secs_f64() > 2.0 || t >= time.end_time * (1.0 - 1e-12))
        {
            crate::log0!(
                rank,
                "step {steps:>6}  t = {t:.5e}  dt = {:.3e} ({})  Co = {:.3}  alpha in [{:.3e}, 1 + {:.3e}]  volume change {:.2e}",
                step.dt,
                step.why.name(),
                report.courant,
                report.min,
                report.max - 1.0,
                (report.volume_after - report.volume_before + report.boundary_outflow).abs() / v0
            );
            last_log = Instant::now();
        }
        if t >= next_write * (1.0 - 1e-12) {
            let _t = timers.scope("output");
            write(&mut writer, &alpha, t)?;
            next_write = (next_write + interval).min(time.end_time);
        }
    }
    let loop_s = loop_start.elapsed().as_secs_f64();
    let v_end = liquid_volume(&mesh, &alpha.values);
    let shape = mesh.sum(
        (0..mesh.n_owned)
            .map(|c| (alpha.values[c] - alpha0[c]).abs() * mesh.cell_volume[c])
            .sum::<f64>(),
    ) / v0;

    let mut metrics = crate::simulation::time_loop_metrics(&mesh, steps, t, loop_s, max_co);
    metrics.insert("liquid_volume".to_string(), v0);
    metrics.insert("volume_change_per_step".to_string(), max_change);
    metrics.insert("volume_drift".to_string(), (v_end - v0).abs() / v0);
    metrics.insert("alpha_min".to_string(), amin);
    metrics.insert("alpha_max".to_string(), amax);
    metrics.insert("flux_divergence_defect".to_string(), max_defect);
    metrics.insert("shape_error".to_string(), shape);
    metrics.insert(
        "h".to_string(),
        (quality.volume / mesh.n_global as f64).cbrt(),
    );
    metrics.insert("dt".to_string(), time.limits.dt);
    let summary = crate::simulation::summarise(
        case,
        &mesh,
        started,
        metrics,
        &timers,
        BTreeMap::new(),
        &quality,
    );
    drop(writer);
    crate::simulation::write_summary(&summary, &out, rank)?;
    Ok(summary)
}
