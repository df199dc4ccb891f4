//! Evaporation as an effect of the time step (paper Eqs. 1, 3, 4, 30, 42), in two modes:
//! the constant-flux mode, where every part of the interface loses liquid at a prescribed
//! mass flux $\dot m''$ per unit area (the paper's first demonstration, Sec. 4.2.1, after
//! Xia & Kamlah 2024) with no vapour field, and the vapour mode ([`vapour`]), where the
//! vapour mass fraction is transported in the gas and its diffusion off the saturated
//! interface sets the flux of each interface face. What follows is common to both.
//!
//! **Mass source (constant flux).** The paper's Eq. 4 writes the volumetric rate as $\dot m'' |\nabla\alpha|$.
//! Here the interface area of a cell comes from its faces: a face between cells with
//! liquid fractions $\alpha_P \ne \alpha_N$ holds the area $|\alpha_P - \alpha_N|\,
//! |\hat{\mathbf n}_f\cdot\mathbf S_f|$, $\hat{\mathbf n}_f$ the interpolated unit gradient of
//! $\alpha$; summed along any line of cells the differences telescope, so a planar
//! interface has its exact area however many cells it is smeared over (the discrete
//! $\int|\nabla\alpha|\,dV$ in its total-variation form). The area goes to the cell of the
//! face whose $\alpha$ is nearer $\tfrac12$ (the interface cell; the liquid one of a
//! full/empty pair). The rate of cell $c$ is $\dot m_c = \epsilon_f\dot m'' A_c/V_c$
//! [kg/(m³ s)], $\epsilon_f$ the void fraction of resolved particles (Eq. 1 carries it;
//! Eq. 30 does not, which would evaporate liquid inside the particles: here both use it).
//!
//! **The liquid loses exactly the evaporated volume** (Eq. 30): after the transport,
//! $\alpha_c \leftarrow \alpha_c - \dot m_c\Delta t/(\epsilon_f\rho_l)$, never below zero: a cell
//! that cannot give its share passes the rest to its fullest face neighbour (once), and
//! what is still missing is not evaporated (reported as `evaporation_shortfall`). The
//! rate then is what was removed, so liquid lost and vapour produced agree to round-off
//! (checked every step at 1e-10 of the evaporated volume, or of a millionth of its
//! cells' liquid when that is larger: the fractions' own round-off).
//!
//! **Divergence source** (Eqs. 1 and 42): $\nabla\cdot\mathbf u = s = \dot m_c(1/\rho_g -
//! 1/\rho_l)$, handed to the flow's pressure equation and the particles' correction.
//!
//! **The interface moves with the liquid** (a choice; the paper is silent): the
//! one-fluid velocity carries the gas's expansion through the interface cells, and
//! transporting $\alpha$ with it would push the interface outward at nearly the gas speed
//! (a film at density ratio 10 would grow instead of shrink). The transport uses the
//! liquid's divergence-free extension $\phi_l = \phi + \nabla\psi\cdot\mathbf S$,
//! $\nabla^2\psi = -s$ ($\psi = 0$ where the pressure is fixed, zero gradient where the
//! flux is; Scapin et al. 2020's approach), solved only when something evaporates (PETSc
//! prefix `psi_`). The mixture's mass flux $\rho_g\phi + (\rho_l-\rho_g)F_l$ with $F_l$ the
//! liquid flux of that transport keeps $\partial_t\rho + \nabla\cdot(\rho\mathbf u) = 0$.
//!
//! In the vapour mode each interface face's mass goes to its liquid cell and is removed
//! there the same way.
//!
//! **Step limits** `evaporation`: the interface recedes at most $C$ of a cell per step,
//! $\Delta t \le C\,\Delta x_{min}\rho_l/\dot m''$ (`max_interface_courant`, default 0.2;
//! in the vapour mode with the largest face flux of the last step), and `vapour diffusion`
//! ([`vapour`]).
//!
//! A case needs an open boundary: the gas the liquid becomes must leave the domain.

pub mod vapour;

use crate::case::{Case, ExactSection, ExactShape};
use crate::diagnosis::{Location, Violation};
use crate::discretisation::fv_matrix::{Assembler, SolverSet};
use crate::discretisation::{fvc, fvm, FvMatrix};
use crate::effect::{DtLimit, Effect, Metrics, OutputFields, StepInfo};
use crate::fields::{flatten_mut, ScalarField};
use crate::flow::Flow;
use crate::interface::free_surface::FreeSurface;
use crate::linalg::{Ksp, LinalgError, PVec};
use crate::mesh::{Mesh, Vec3};
use vapour::Vapour;

/// Largest relative difference per step between the liquid volume lost and the volume
/// evaporated.
pub const BALANCE_TOLERANCE: f64 = 1e-10;

/// The balance is relative to the evaporated volume, or to this fraction of the liquid
/// of the cells it came from when that is larger (the round-off of their fractions).
const BALANCE_FLOOR: f64 = 1e-6;

/// Passes of the transverse average of the normal ([`Evaporation::normals`]).
const NORMAL_PASSES: usize = 2;

/// A liquid fraction below this is no liquid (it gives no area to its faces).
const TRACE: f64 = 1e-12;

/// Why evaporation cannot start or go on.
#[derive(Debug, thiserror::Error)]
pub enum EvaporationError {
    /// The case and the mesh do not fit.
    #[error("{0}")]
    Input(String),
    /// A linear solve or PETSc call failed.
    #[error("{stage}: {source}")]
    Solver {
        /// Where it failed.
        stage: String,
        /// PETSc's error.
        source: LinalgError,
    },
}

/// The liquid's velocity potential $\psi$ and its solver.
struct Potential {
    /// Holds the matrix for the solver's lifetime.
    _asm: Assembler,
    ksp: Ksp,
    b: PVec,
    x: PVec,
    matrix: FvMatrix,
    psi: ScalarField,
}

/// What the last step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EvaporationReport {
    /// Mass evaporated [kg] (all ranks).
    pub mass: f64,
    /// Interface area [m²] (all ranks).
    pub area: f64,
    /// $|\Delta V_{liquid} - \sum_c\dot m_cV_c\Delta t/\rho_l|$ relative to the evaporated
    /// volume (or to a millionth of the liquid of its cells, when larger).
    pub balance_error: f64,
}

/// Figures of the run so far.
#[derive(Debug, Clone, Copy, Default)]
struct Stats {
    mass: f64,
    demanded: f64,
    max_balance_error: f64,
    psi_iterations: i64,
    gas_velocity_error: f64,
    gas_cell_velocity_error: f64,
    gas_flux_error: f64,
    /// The gas flux out of the band and its exact value [m³/s].
    gas_flux: (f64, f64),
    /// The vapour mode's planar check: the last step's mass flux and its exact mean
    /// [kg/(m² s)], the recession and its exact value [m], the largest profile error.
    planar: Option<PlanarStats>,
    /// The vapour mode's sphere check.
    sphere: Option<SphereStats>,
}

/// The vapour mode's sphere figures.
#[derive(Debug, Clone, Copy, Default)]
struct SphereStats {
    /// The last radius from the volume and its exact value [m].
    radius: (f64, f64),
    /// The largest $|R^2 - R^2_{exact}|/R_0^2$ so far.
    max_error: f64,
    /// The time of the last step compared [s].
    compared_to: f64,
}

/// The vapour mode's planar figures at the last step.
#[derive(Debug, Clone, Copy, Default)]
struct PlanarStats {
    flux: (f64, f64),
    /// The largest relative flux error of the steps compared.
    max_flux_error: f64,
    recession: (f64, f64),
    profile_error: f64,
}

/// The constant-flux laws of a case's `[evaporation.exact]`.
#[derive(Debug, Clone, Copy)]
struct Exact {
    shape: ExactShape,
    size: f64,
    origin: Vec3,
    axis: Vec3,
    band: [f64; 2],
    volume_tolerance: Option<f64>,
    velocity_tolerance: Option<f64>,
}

impl Exact {
    /// $k$ of $V \propto s^k$.
    fn power(&self) -> i32 {
        match self.shape {
            ExactShape::Film => 1,
            ExactShape::Cylinder => 2,
            ExactShape::Sphere => 3,
        }
    }
}

/// What sets the mass flux.
pub enum Mode {
    /// A prescribed $\dot m''$ [kg/(m² s)].
    Flux(f64),
    /// The vapour's diffusion.
    Vapour(Box<Vapour>),
}

/// Evaporation at the free surface.
pub struct Evaporation {
    /// What sets the mass flux.
    pub mode: Mode,
    rho_l: f64,
    rho_g: f64,
    courant: f64,
    /// The smallest cell size $\min V^{1/3}$ (all ranks) [m].
    dx_min: f64,
    lsq: fvc::LeastSquares,
    potential: Potential,
    /// The evaporation rate $\dot m_c$ of the last step per owned cell [kg/(m³ s)].
    pub rate: Vec<f64>,
    /// The interface area of the last step per owned cell [m²].
    pub area: Vec<f64>,
    /// The liquid volume at the start [m³].
    initial_volume: f64,
    /// The fluid's liquid volume after the last step's evaporation [m³].
    volume: f64,
    exact: Option<Exact>,
    stats: Stats,
    /// The last step's figures.
    pub last: Option<EvaporationReport>,
    /// The last step's length [s].
    last_dt: f64,
}

impl Evaporation {
    /// The case's evaporation, if it has one; the caller has set the `psi_` options.
    /// Collective.
    pub fn from_case(
        mesh: &Mesh,
        case: &Case,
        flow: &Flow,
        fs: &FreeSurface,
    ) -> Result<Option<Evaporation>, EvaporationError> {
        let Some(ev) = case.file.evaporation.as_ref() else {
            return Ok(None);
        };
        let Some(ph) = fs.phases else {
            return Err(EvaporationError::Input(format!(
                "{}: evaporation needs [free_surface.gas]",
                case.path.display()
            )));
        };
        if !flow.bcs.pressure_fixed {
            return Err(EvaporationError::Input(format!(
                "{}: evaporation: the gas the liquid becomes must leave the domain, and every \
                 patch of {} is closed: give one the type \"outlet\" (fixed pressure)",
                case.path.display(),
                mesh.source.display()
            )));
        }
        let psi = ScalarField::new("psi", mesh, flow.bcs.scalar_conditions());
        let ones = vec![1.0; mesh.n_faces()];
        let matrix = fvm::laplacian(mesh, &flow.geom, &ones, &psi);
        let solver = |e| EvaporationError::Solver {
            stage: "evaporation: liquid velocity potential setup".into(),
            source: e,
        };
        let SolverSet { asm, ksp, b, x } =
            SolverSet::new(mesh, &matrix, "psi_", false).map_err(solver)?;
        let lsq = fvc::LeastSquares::new(mesh).map_err(EvaporationError::Input)?;
        let local_min = mesh.cell_volume[..mesh.n_owned]
            .iter()
            .fold(f64::INFINITY, |m, &v| m.min(v.cbrt()));
        let dx_min = -mesh.max(-local_min);
        let exact = ev.exact.as_ref().map(|e: &ExactSection| {
            let a = Vec3::from(e.axis);
            Exact {
                shape: e.shape,
                size: *e.size.get_ref(),
                origin: Vec3::from(e.origin),
                axis: a / a.norm(),
                band: e.gas_band,
                volume_tolerance: e.volume_tolerance,
                velocity_tolerance: e.gas_velocity_tolerance,
            }
        });
        let mode = match (&ev.mass_flux, &ev.vapour) {
            (Some(m), _) => Mode::Flux(*m.get_ref()),
            (None, Some(v)) => Mode::Vapour(Box::new(
                Vapour::new(
                    mesh, v, &case.path, &flow.geom, &fs.alpha, None, ph.rho_g, ph.rho_l,
                )
                .map_err(EvaporationError::Input)?,
            )),
            (None, None) => unreachable!("checked with the case"),
        };
        Ok(Some(Evaporation {
            mode,
            rho_l: ph.rho_l,
            rho_g: ph.rho_g,
            courant: ev.max_interface_courant,
            dx_min,
            lsq,
            potential: Potential {
                _asm: asm,
                ksp,
                b,
                x,
                matrix,
                psi,
            },
            rate: vec![0.0; mesh.n_owned],
            area: vec![0.0; mesh.n_owned],
            initial_volume: fs.liquid_volume(mesh),
            volume: fs.liquid_volume(mesh),
            exact,
            stats: Stats::default(),
            last: None,
            last_dt: 0.0,
        }))
    }

    /// The face flux the liquid moves with: `phi` less the expansion (the flow's
    /// divergence source, that of the step that made `phi`), $\phi_l = \phi + \nabla\psi\cdot\mathbf S$
    /// with $\nabla^2\psi = -s$; `None` (use `phi`) when nothing evaporated. Collective.
    pub fn liquid_flux(
        &mut self,
        mesh: &Mesh,
        flow: &Flow,
        phi: &[f64],
        step: usize,
    ) -> Result<Option<Vec<f64>>, EvaporationError> {
        let source = &flow.divergence_source;
        let any = source[..mesh.n_owned]
            .iter()
            .fold(0.0_f64, |m, s| m.max(s.abs()));
        if mesh.max(any) == 0.0 {
            return Ok(None);
        }
        let pot = &mut self.potential;
        let fail = |e| EvaporationError::Solver {
            stage: format!("step {step}: evaporation: liquid velocity potential (psi)"),
            source: e,
        };
        // A psi = -s V in the matrix's SPD form; the correction flux -a_f (psi_N - psi_P)
        // then sums to -s V in every cell.
        let rhs: Vec<f64> = (0..mesh.n_owned)
            .map(|c| pot.matrix.source[c] - source[c] * mesh.cell_volume[c])
            .collect();
        pot.b.copy_from_local(&rhs).map_err(fail)?;
        pot.x
            .copy_from_local(&pot.psi.values[..mesh.n_owned])
            .map_err(fail)?;
        let (stats, failed) = pot
            .ksp
            .solve_or_switch_pc(&pot.b, &mut pot.x, "gamg")
            .map_err(fail)?;
        if let Some(failed) = failed {
            crate::log0!(
                mesh.rank(),
                "meniscus: step {step}: evaporation (psi): {failed}; switched to gamg for the \
                 rest of the run (choose with -psi_pc_type)"
            );
        }
        pot.x
            .copy_to_local(&mut pot.psi.values[..mesh.n_owned])
            .map_err(fail)?;
        pot.psi.exchange(mesh);
        pot.psi.update_boundary(mesh);
        self.stats.psi_iterations += stats.iterations as i64;
        // The matrix's own coefficients: the corrected flux is divergence free to the
        // solver's tolerance.
        let a_f = &flow.geom.delta_coeff_area;
        let r = &pot.psi.values;
        let mut out = phi.to_vec();
        for f in 0..mesh.n_internal {
            out[f] -= a_f[f] * (r[mesh.neighbour[f]] - r[mesh.owner[f]]);
        }
        for (i, patch) in mesh.patches.iter().enumerate() {
            if flow.bcs.flux_fixed(i) {
                continue;
            }
            for f in patch.faces() {
                out[f] -= a_f[f] * (pot.psi.boundary[f - mesh.n_internal] - r[mesh.owner[f]]);
            }
        }
        Ok(Some(out))
    }

    /// The vapour mode's exact check after the step that ended at `t` (collective;
    /// nothing without `[evaporation.vapour.exact]`).
    fn observe_vapour(&mut self, mesh: &Mesh, t: f64) {
        let Mode::Vapour(v) = &self.mode else { return };
        let (Some(exact), Some(last)) = (v.exact, self.last) else {
            return;
        };
        match exact {
            vapour::Exact::Planar(p) => {
                let section = self.initial_volume / p.s0;
                let dt = self.last_dt;
                let flux = (last.mass / (dt * section), p.mean_flux(t - dt, t));
                let before = self.stats.planar.map_or(0.0, |s| s.max_flux_error);
                let max_flux_error = if t - dt >= p.rate_from * (1.0 - 1e-12) {
                    before.max((flux.0 - flux.1).abs() / flux.1)
                } else {
                    before
                };
                self.stats.planar = Some(PlanarStats {
                    flux,
                    max_flux_error,
                    recession: (
                        (self.initial_volume - self.volume) / section,
                        p.s0 - p.position(t),
                    ),
                    profile_error: v.profile_error(mesh, &p, t),
                });
            }
            vapour::Exact::Sphere(s) => {
                let r = s.r0 * (self.volume.max(0.0) / self.initial_volume).cbrt();
                let exact = s.radius(t);
                let st = self.stats.sphere.get_or_insert_with(SphereStats::default);
                st.radius = (r, exact);
                if exact >= s.until * s.r0 {
                    st.max_error = st
                        .max_error
                        .max((r * r - exact * exact).abs() / (s.r0 * s.r0));
                    st.compared_to = t;
                }
            }
        }
    }

    /// The gradient of $\alpha$ for the interface normal (local cells): the least-squares
    /// gradient, then [`NORMAL_PASSES`] passes that average each component $k$ over the
    /// face neighbours across faces transverse to $k$ (weights 2 for the cell and
    /// $1 - \hat S_{f,k}^2$ for each face; a boundary face gives the cell's own value, a
    /// mirror). In 2D on a Cartesian mesh one pass is Youngs' normal ((1, 2, 1) across,
    /// central differences along). The area's error depends on the normal and does not
    /// vanish with the mesh: with the face-neighbour gradient alone a sphere's area is
    /// 1.3-1.6 % too large at 8-16 cells per radius; with two passes within 0.2 % from 8
    /// cells per radius on; a disc in a one-cell slab (whose mirrored faces weigh in)
    /// 1.5 % too long at 15 cells per radius.
    fn normals(&self, mesh: &Mesh, alpha: &ScalarField) -> Vec<Vec3> {
        let mut g = self.lsq.grad(mesh, alpha);
        g.resize(mesh.n_local(), Vec3::zeros());
        mesh.exchange(flatten_mut(&mut g), 3);
        for _ in 0..NORMAL_PASSES {
            g = transverse_pass(mesh, &g);
        }
        g
    }
}

impl Evaporation {
    /// The interface area of every owned cell from the faces of $\alpha$ (module doc).
    fn interface_area(&mut self, mesh: &Mesh, alpha: &ScalarField) {
        let g = self.normals(mesh, alpha);
        let a = &alpha.values;
        self.area.iter_mut().for_each(|x| *x = 0.0);
        for f in 0..mesh.n_internal {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            let (ap, aq) = (a[p].clamp(0.0, 1.0), a[q].clamp(0.0, 1.0));
            let jump = (ap - aq).abs();
            if jump <= TRACE {
                continue;
            }
            let s = mesh.face_area[f];
            let w = mesh.weight[f];
            let gf = w * g[p] + (1.0 - w) * g[q];
            let projected = if gf.norm() > 0.0 {
                (gf / gf.norm()).dot(&s).abs()
            } else {
                s.norm()
            };
            // The interface cell: alpha nearer 1/2; the liquid one of a tie.
            let (dp, dq) = ((ap - 0.5).abs(), (aq - 0.5).abs());
            let c = if dp < dq || (dp == dq && ap >= aq) {
                p
            } else {
                q
            };
            if c < mesh.n_owned {
                self.area[c] += jump * projected;
            }
        }
    }

    /// Evaporates the liquid of the interface over `dt` after the transport: the area,
    /// (in the vapour mode) the vapour advanced with the last flow step's flux `phi`, the
    /// rates, the liquid removed (and its balance), and the flow's divergence source for
    /// this step's pressure equation. `eps` is the void fraction of resolved particles
    /// (`None`: 1). Collective.
    #[allow(clippy::too_many_arguments)]
    pub fn evaporate(
        &mut self,
        mesh: &Mesh,
        fs: &mut FreeSurface,
        flow: &mut Flow,
        phi: &[f64],
        eps: Option<&[f64]>,
        dt: f64,
        step: usize,
    ) -> Result<(), EvaporationError> {
        self.interface_area(mesh, &fs.alpha);
        if let Mode::Vapour(v) = &mut self.mode {
            v.advance(mesh, &flow.geom, &fs.alpha, eps, phi, dt)
                .map_err(|source| EvaporationError::Solver {
                    stage: format!("step {step}: evaporation: vapour mass fraction (Y)"),
                    source,
                })?;
        }
        self.last_dt = dt;
        let n = mesh.n_owned;
        let eps_of = |c: usize| eps.map_or(1.0, |e| e[c]);
        let a = &fs.alpha.values;
        // Demanded volume per cell, and what the cell's fluid holds.
        let mut take = vec![0.0; mesh.n_local()];
        let mut unmet = vec![0.0; mesh.n_local()];
        let mut demanded = 0.0;
        let wants: Vec<f64> = match &self.mode {
            Mode::Vapour(v) => v.demands(mesh, &fs.alpha, eps, dt, self.rho_l),
            Mode::Flux(m) => (0..n)
                .map(|c| eps_of(c) * m * self.area[c] * dt / self.rho_l)
                .collect(),
        };
        for (c, &want) in wants.iter().enumerate() {
            demanded += want;
            let has = eps_of(c) * a[c].max(0.0) * mesh.cell_volume[c];
            take[c] = want.min(has);
            unmet[c] = want - take[c];
        }
        // The rest of a cell that ran dry, from its fullest face neighbour (the owner of
        // the neighbour takes it: the unmet volumes and the donors travel to the ghosts).
        if mesh.max(unmet[..n].iter().fold(0.0_f64, |m, &u| m.max(u))) > 0.0 {
            let mut donor = vec![-1.0; mesh.n_local()];
            for c in 0..n {
                if unmet[c] > 0.0 {
                    let best = mesh
                        .faces_of(c)
                        .iter()
                        .filter(|&&f| f < mesh.n_internal)
                        .map(|&f| {
                            if mesh.owner[f] == c {
                                mesh.neighbour[f]
                            } else {
                                mesh.owner[f]
                            }
                        })
                        .max_by(|&i, &j| a[i].total_cmp(&a[j]));
                    if let Some(q) = best {
                        donor[c] = mesh.global_id(q) as f64;
                    }
                }
            }
            mesh.exchange(&mut unmet, 1);
            mesh.exchange(&mut donor, 1);
            let mut extra = vec![0.0; n];
            for f in 0..mesh.n_internal {
                let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
                for (giver, asker) in [(p, q), (q, p)] {
                    if giver < n
                        && unmet[asker] > 0.0
                        && donor[asker] == mesh.global_id(giver) as f64
                    {
                        extra[giver] += unmet[asker];
                    }
                }
            }
            for c in 0..n {
                let has = eps_of(c) * a[c].max(0.0) * mesh.cell_volume[c] - take[c];
                take[c] += extra[c].min(has.max(0.0));
            }
        }
        // Remove it, and measure what the fluid's liquid lost: cell by cell, from the
        // fractions before and after (a difference of the totals would measure their
        // round-off, not the removal).
        let changed: Vec<(usize, f64)> = (0..n)
            .filter(|&c| take[c] > 0.0)
            .map(|c| (c, fs.alpha.values[c]))
            .collect();
        let removed_total = fs.take_liquid(mesh, &take[..n], eps);
        let lost = mesh.sum(
            changed
                .iter()
                .map(|&(c, a0)| eps_of(c) * (a0 - fs.alpha.values[c]) * mesh.cell_volume[c])
                .sum(),
        );
        // The fractions carry 16 digits: a removal smaller than a millionth of its cells'
        // liquid is measured against that millionth (below, the difference of fractions
        // is round-off, not removal).
        let floor = BALANCE_FLOOR
            * mesh.sum(
                changed
                    .iter()
                    .map(|&(c, a0)| eps_of(c) * a0.abs() * mesh.cell_volume[c])
                    .sum(),
            );
        let ds = 1.0 / self.rho_g - 1.0 / self.rho_l;
        let mut area = 0.0;
        for c in 0..n {
            self.rate[c] = self.rho_l * take[c] / (mesh.cell_volume[c] * dt);
            flow.divergence_source[c] = self.rate[c] * ds;
            area += self.area[c];
        }
        let demanded = mesh.sum(demanded);
        let mass = self.rho_l * removed_total;
        let balance_error = (lost - removed_total).abs() / removed_total.max(floor).max(1e-300);
        let report = EvaporationReport {
            mass,
            area: mesh.sum(area),
            balance_error: if removed_total > 0.0 {
                balance_error
            } else {
                0.0
            },
        };
        self.volume = mesh.sum(
            (0..n)
                .map(|c| eps_of(c) * fs.alpha.values[c] * mesh.cell_volume[c])
                .sum(),
        );
        let st = &mut self.stats;
        st.mass += mass;
        st.demanded += self.rho_l * demanded;
        st.max_balance_error = st.max_balance_error.max(report.balance_error);
        self.last = Some(report);
        Ok(())
    }

    /// The prescribed flux of the constant-flux mode (the only one with exact laws
    /// here).
    fn prescribed(&self) -> f64 {
        match &self.mode {
            Mode::Flux(m) => *m,
            Mode::Vapour(_) => 0.0,
        }
    }

    /// The exact interface position $h(t)$ or $R(t)$ and the volume $V(t)$ of a
    /// verification case at time `t`.
    fn exact_state(&self, ex: &Exact, t: f64) -> (f64, f64) {
        let s = ex.size - self.prescribed() * t / self.rho_l;
        (
            s,
            self.initial_volume * (s.max(0.0) / ex.size).powi(ex.power()),
        )
    }

    /// The exact gas velocity at `x` and the distance of `x` from the exact interface at
    /// time `t`, with the exact speed at the interface.
    fn exact_gas(&self, ex: &Exact, x: &Vec3, t: f64) -> (Vec3, f64) {
        let (s, _) = self.exact_state(ex, t);
        let u0 = self.prescribed() * (1.0 / self.rho_g - 1.0 / self.rho_l);
        let d = x - ex.origin;
        match ex.shape {
            ExactShape::Film => (u0 * ex.axis, d.dot(&ex.axis) - s),
            ExactShape::Cylinder => {
                let radial = d - d.dot(&ex.axis) * ex.axis;
                let r = radial.norm().max(1e-300);
                (u0 * s / r * radial / r, r - s)
            }
            ExactShape::Sphere => {
                let r = d.norm().max(1e-300);
                (u0 * (s / r).powi(2) * d / r, r - s)
            }
        }
    }

    /// Compares the gas velocity with the exact law at time `t` (after the flow step), in
    /// the band of gas `gas_band` cells off the exact interface, relative to the
    /// exact speed at the interface: the face flux ($\phi_f$ against
    /// $\mathbf u\cdot\mathbf S_f$ on faces within 60° of the flow) and the cell velocity.
    /// Collective; nothing without `[evaporation.exact]`.
    pub fn observe(&mut self, mesh: &Mesh, flow: &Flow, fs: &FreeSurface, t: f64) {
        self.observe_vapour(mesh, t);
        let Some(ex) = self.exact else { return };
        let u0 = self.prescribed() * (1.0 / self.rho_g - 1.0 / self.rho_l);
        let band = (ex.band[0] * self.dx_min, ex.band[1] * self.dx_min);
        let gas = |c: usize| fs.alpha.values[c] <= 1e-6;
        let (mut face, mut cell): (f64, f64) = (0.0, 0.0);
        for f in 0..mesh.n_internal {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            if p >= mesh.n_owned || !gas(p) || !gas(q) {
                continue;
            }
            let (u, dist) = self.exact_gas(&ex, &mesh.face_centre[f], t);
            let sf = mesh.face_area[f];
            if dist < band.0 || dist > band.1 || u.dot(&sf).abs() < 0.5 * u.norm() * sf.norm() {
                continue;
            }
            face = face.max((flow.phi[f] - u.dot(&sf)).abs() / (u0 * sf.norm()));
        }
        for c in 0..mesh.n_owned {
            let (u, dist) = self.exact_gas(&ex, &mesh.cell_centre[c], t);
            if gas(c) && dist >= band.0 && dist <= band.1 {
                cell = cell.max((flow.u.values[c] - u).norm() / u0);
            }
        }
        // The gas flux out of the cells whose centres lie within the middle of the band
        // (each face once: on the rank of its inner cell), against the exact law's
        // u_0 A(t), A(t) = k V_0 s^(k-1)/s_0^k of the shape's V_0 (s/s_0)^k.
        let mid = 0.5 * (band.0 + band.1);
        let inside = |c: usize| self.exact_gas(&ex, &mesh.cell_centre[c], t).1 < mid;
        let mut flux = 0.0;
        for f in 0..mesh.n_internal {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            match (inside(p), inside(q)) {
                (true, false) if p < mesh.n_owned => flux += flow.phi[f],
                (false, true) if q < mesh.n_owned => flux -= flow.phi[f],
                _ => {}
            }
        }
        let (s, _) = self.exact_state(&ex, t);
        let k = ex.power() as f64;
        let area = k * self.initial_volume * s.max(0.0).powf(k - 1.0) / ex.size.powf(k);
        let exact = u0 * area;
        self.stats.gas_flux = (mesh.sum(flux), exact);
        self.stats.gas_flux_error = (mesh.sum(flux) - exact).abs() / exact.max(1e-300);
        self.stats.gas_velocity_error = mesh.max(face);
        self.stats.gas_cell_velocity_error = mesh.max(cell);
    }
}

impl Effect for Evaporation {
    fn name(&self) -> &'static str {
        "evaporation"
    }

    /// The interface recedes at most `max_interface_courant` of the smallest cell; in
    /// the vapour mode also the diffusion number (the smaller of the two).
    fn dt_limit(&self, _mesh: Option<&Mesh>, _last_dt: f64) -> Option<DtLimit> {
        let flux = match &self.mode {
            Mode::Flux(m) => *m,
            Mode::Vapour(v) => v.max_flux,
        };
        let interface = DtLimit {
            dt: if flux > 0.0 {
                self.courant * self.dx_min * self.rho_l / flux
            } else {
                f64::INFINITY
            },
            name: "evaporation",
        };
        match &self.mode {
            Mode::Vapour(v) => {
                let diffusion = v.diffusion_number * self.dx_min * self.dx_min / v.diffusivity;
                Some(if diffusion < interface.dt {
                    DtLimit {
                        dt: diffusion,
                        name: "vapour diffusion",
                    }
                } else {
                    interface
                })
            }
            Mode::Flux(_) => Some(interface),
        }
    }

    /// Liquid lost equals vapour produced (to [`BALANCE_TOLERANCE`]), the rate finite.
    fn check(&mut self, mesh: Option<&Mesh>, at: &StepInfo) -> Result<(), Violation> {
        if let (Mode::Vapour(v), Some(mesh)) = (&self.mode, mesh) {
            if let Some((c, y)) = v.worst_out_of_range(mesh) {
                return Err(Violation {
                    step: at.step,
                    time: at.time,
                    stage: "evaporation",
                    constraint: "vapour mass fraction Y outside [0, 1]: Y",
                    value: y,
                    limit: if y < 0.0 { 0.0 } else { 1.0 },
                    location: Location::Cell(crate::diagnosis::CellRef::of(mesh, c)),
                });
            }
        }
        let Some(r) = self.last else { return Ok(()) };
        if r.mass.is_finite() && r.balance_error <= BALANCE_TOLERANCE {
            return Ok(());
        }
        Err(Violation {
            step: at.step,
            time: at.time,
            stage: "evaporation",
            constraint: if r.mass.is_finite() {
                "liquid volume lost differs from the volume evaporated by (relative)"
            } else {
                "non-finite evaporated mass"
            },
            value: if r.mass.is_finite() {
                r.balance_error
            } else {
                f64::INFINITY
            },
            limit: BALANCE_TOLERANCE,
            location: Location::Global,
        })
    }

    fn metrics(&self, _mesh: Option<&Mesh>, t: f64, m: &mut Metrics) {
        let st = &self.stats;
        m.insert("evaporated_mass".into(), st.mass);
        m.insert(
            "evaporation_mass_balance_error".into(),
            st.max_balance_error,
        );
        m.insert(
            "evaporation_shortfall".into(),
            if st.demanded > 0.0 {
                1.0 - st.mass / st.demanded
            } else {
                0.0
            },
        );
        m.insert("psi_iterations".into(), st.psi_iterations as f64);
        m.insert("final_liquid_volume".into(), self.volume);
        if let Some(r) = self.last {
            m.insert("interface_area".into(), r.area);
            if self.last_dt > 0.0 {
                // The last step's total rate [kg/s].
                m.insert("evaporation_rate".into(), r.mass / self.last_dt);
            }
        }
        if let Mode::Vapour(v) = &self.mode {
            m.insert("vapour_iterations".into(), v.iterations as f64);
            m.insert("interface_mass_fraction".into(), v.y_gamma);
            match (v.exact, st.planar, st.sphere) {
                (Some(vapour::Exact::Planar(p)), Some(ps), _) => {
                    let rate_error = ps.max_flux_error;
                    let recession_error = (ps.recession.0 - ps.recession.1).abs() / ps.recession.1;
                    m.insert("vapour_mass_flux".into(), ps.flux.0);
                    m.insert("vapour_mass_flux_exact".into(), ps.flux.1);
                    m.insert("vapour_mass_flux_error".into(), rate_error);
                    m.insert("interface_recession".into(), ps.recession.0);
                    m.insert("interface_recession_exact".into(), ps.recession.1);
                    m.insert("interface_recession_error".into(), recession_error);
                    m.insert("vapour_profile_error".into(), ps.profile_error);
                    let [rate, position, profile] = p.tolerances;
                    if rate.is_some() || position.is_some() || profile.is_some() {
                        let pass = rate.is_none_or(|t| rate_error <= t)
                            && position.is_none_or(|t| recession_error <= t)
                            && profile.is_none_or(|t| ps.profile_error <= t);
                        m.insert("vapour_pass".into(), f64::from(u8::from(pass)));
                    }
                }
                (Some(vapour::Exact::Sphere(s)), _, Some(ss)) => {
                    m.insert("drop_radius".into(), ss.radius.0);
                    m.insert("drop_radius_exact".into(), ss.radius.1);
                    m.insert("radius_squared_error".into(), ss.max_error);
                    m.insert("radius_compared_to".into(), ss.compared_to);
                    if let Some(tol) = s.tolerance {
                        let pass = ss.max_error <= tol;
                        m.insert("vapour_pass".into(), f64::from(u8::from(pass)));
                    }
                }
                _ => {}
            }
        }
        let Some(ex) = self.exact else { return };
        // The volume the liquid fraction lost, against the exact law.
        let (s, v_exact) = self.exact_state(&ex, t);
        let lost_exact = self.initial_volume - v_exact;
        let lost = self.initial_volume - self.volume;
        let volume_error = (lost - lost_exact).abs() / lost_exact.max(1e-300);
        m.insert("exact_interface_position".into(), s);
        m.insert("evaporated_volume".into(), lost);
        m.insert("evaporated_volume_exact".into(), lost_exact);
        m.insert("gas_flux".into(), st.gas_flux.0);
        m.insert("gas_flux_exact".into(), st.gas_flux.1);
        m.insert("evaporated_volume_error".into(), volume_error);
        m.insert("gas_velocity_error".into(), st.gas_velocity_error);
        m.insert("gas_cell_velocity_error".into(), st.gas_cell_velocity_error);
        m.insert("gas_flux_error".into(), st.gas_flux_error);
        let judged = match ex.shape {
            ExactShape::Film => st.gas_velocity_error,
            _ => st.gas_flux_error,
        };
        if ex.volume_tolerance.is_some() || ex.velocity_tolerance.is_some() {
            let pass = ex.volume_tolerance.is_none_or(|tol| volume_error <= tol)
                && ex.velocity_tolerance.is_none_or(|tol| judged <= tol);
            m.insert("evaporation_pass".into(), f64::from(u8::from(pass)));
        }
    }

    fn output(&self, mesh: &Mesh, fields: &mut OutputFields) {
        fields.scalar("evaporation_rate", self.rate.clone());
        if let Mode::Vapour(v) = &self.mode {
            fields.scalar("Y", v.y.values[..mesh.n_owned].to_vec());
        }
        fields.scalar(
            "interface_area_density",
            (0..mesh.n_owned)
                .map(|c| self.area[c] / mesh.cell_volume[c])
                .collect(),
        );
    }
}

/// One pass of the transverse average of [`Evaporation::normals`].
fn transverse_pass(mesh: &Mesh, g: &[Vec3]) -> Vec<Vec3> {
    let mut num = vec![Vec3::zeros(); mesh.n_local()];
    let mut den = vec![Vec3::zeros(); mesh.n_local()];
    for f in 0..mesh.n_faces() {
        let s = mesh.face_area[f] / mesh.face_area[f].norm();
        let w = Vec3::new(1.0 - s.x * s.x, 1.0 - s.y * s.y, 1.0 - s.z * s.z);
        let p = mesh.owner[f];
        let q = if f < mesh.n_internal {
            mesh.neighbour[f]
        } else {
            p
        };
        if p < mesh.n_owned {
            num[p] += w.component_mul(&g[q]);
            den[p] += w;
        }
        if f < mesh.n_internal && q < mesh.n_owned {
            num[q] += w.component_mul(&g[p]);
            den[q] += w;
        }
    }
    let mut out = vec![Vec3::zeros(); mesh.n_local()];
    for c in 0..mesh.n_owned {
        for k in 0..3 {
            out[c][k] = (2.0 * g[c][k] + num[c][k]) / (2.0 + den[c][k]);
        }
    }
    mesh.exchange(flatten_mut(&mut out), 3);
    out
}
