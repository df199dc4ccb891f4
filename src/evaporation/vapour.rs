//! The vapour mode of evaporation: the vapour mass fraction $Y$ in the gas (paper Eq. 3)
//! and the mass flux its diffusion carries off the interface (Eq. 4).
//!
//! **Where $Y$ lives.** Only in gas cells ($\alpha < \tfrac12$ and $\epsilon_f \ge \tfrac12$,
//! except a cell holding at least 1 % liquid and more than each face neighbour: the core
//! of a drop smaller than a cell, which counts as liquid):
//! the paper's Eq. 3 is written on the whole domain and says nothing of the liquid or the
//! particles (see `../shared/notes/evaporation-capillary.md`); vapour neither enters the
//! liquid nor the particles here. A liquid cell holds $Y^\Gamma$ (what a cell that turns
//! gas starts with), a particle's cell its last value; a face to a particle's cell
//! carries no vapour.
//!
//! **The equation** in a gas cell $P$, implicit Euler in advective form (a constant $Y$
//! stays constant where the interface cells' expansion makes $\nabla\cdot\mathbf u \ne 0$):
//! $V_P(Y_P - Y_P^n)/\Delta t + \sum_f F_f(Y_f - Y_P) = \sum_f D_v a_f(Y_N - Y_P)$, $F_f$ the
//! one-fluid face flux of the last flow step (the gas's own velocity, the Stefan flow
//! included), $a_f = |\mathbf S_f|^2/(\mathbf d\cdot\mathbf S_f)$, $Y_f$ central where the face
//! Péclet number allows (hybrid: upwind above 2), so the matrix is an M-matrix and $Y$
//! stays in $[0, 1]$.
//!
//! **The interface condition** (the paper gives none): $Y = Y^\Gamma$ on the interface,
//! imposed on each face between a gas cell $g$ and a liquid cell $l$ at the interface's
//! distance from $g$'s centre along the face line, $\xi_g = \theta\,|\mathbf d|$ with
//! $\theta = \tfrac32 - \alpha_l - \alpha_g$ (exact for a plane parallel to the face with
//! the liquid beyond $l$ and the gas beyond $g$; $\theta \in (0, 1]$, continuous when $l$
//! turns gas), so the face's diffusive flux is $D_v a_f(Y^\Gamma - Y_g)/\theta$ (the gas
//! side's gradient, Eq. 4's $\nabla^\Gamma Y$). Summed over a staircase of faces these
//! fluxes make the interface's area for a plane (each face's projection). The same flux
//! enters the gas's equation and the evaporated mass. It is first order at the interface
//! (a curved profile): a step's flux ripples by about a cell's share as the interface
//! crosses cells, while $Y$ and the evaporated mass converge at second order.
//!
//! **The mass source** (Eq. 4 read as the notes do, $n$ into the liquid): the face
//! evaporates $\dot m_f = \rho_g D_v a_f(Y^\Gamma - Y_g)/(\theta(1 - Y^\Gamma))$ [kg/s],
//! the factor $1/(1 - Y^\Gamma)$ being the Stefan flow's (no net flux of the gas itself
//! through the interface; `stefan_flow = false` drops it), never below zero (no
//! condensation), taken from the liquid left in $g$ first, then from $l$ ([`Vapour::demands`]);
//! the caller removes it and makes the divergence source of it. The convective part of the
//! vapour's flux through the interface enters $g$ at $Y^\Gamma$: the gas flux from $l$
//! across the face, and, while $g$ still holds liquid, the gas made in $g$ itself (its
//! face fluxes' divergence; without it the flux is biased while the interface crosses
//! such a cell and the evaporated mass does not converge).
//!
//! **Saturation:** $Y^\Gamma$ given, or Clausius–Clapeyron with constant latent heat at
//! a given interface temperature ([`saturation_mass_fraction`]; the paper has no energy
//! equation, so the temperature is an input).
//!
//! **Step limit** `vapour diffusion`: $D_v\Delta t/\Delta x_{min}^2 \le$
//! `max_diffusion_number` (the implicit solve is stable at any step: this bounds its
//! first-order time error, which then falls as $\Delta x^2$ with the mesh).

use crate::case::{ClausiusClapeyron, VapourExact, VapourProblem, VapourSection};
use crate::discretisation::fv_matrix::{Assembler, SolverSet};
use crate::discretisation::{FaceGeometry, FvMatrix};
use crate::fields::{BoundaryCondition, ScalarField};
use crate::linalg::{Ksp, LinalgError, PVec};
use crate::mesh::{Mesh, Vec3};

/// The universal gas constant [J/(mol K)].
pub const GAS_CONSTANT: f64 = 8.314_462_618;

/// The interface is never placed nearer a gas cell's centre than this fraction of the
/// face line (the face's coefficient stays finite).
const MIN_GAP: f64 = 1e-3;

/// A cell with less liquid than 1/2 is still the liquid's (its core) when it holds at
/// least this and more than each of its face neighbours: a drop smaller than a cell keeps
/// evaporating to its end.
const CORE: f64 = 0.01;

/// A cell's phase for the vapour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Gas ($\alpha < \tfrac12$, outside the particles): $Y$ is solved.
    Gas,
    /// Liquid ($\alpha \ge \tfrac12$): holds $Y^\Gamma$.
    Liquid,
    /// Inside a particle ($\epsilon_f < \tfrac12$): no vapour.
    Solid,
}

/// $Y^\Gamma$ of Clausius–Clapeyron with constant latent heat (module doc of
/// [`crate::case::ClausiusClapeyron`]).
pub fn saturation_mass_fraction(cc: &ClausiusClapeyron) -> f64 {
    let x = (-(cc.latent_heat * cc.vapour_molar_mass / GAS_CONSTANT)
        * (1.0 / cc.temperature - 1.0 / cc.boiling_temperature))
        .exp();
    x * cc.vapour_molar_mass / (x * cc.vapour_molar_mass + (1.0 - x) * cc.gas_molar_mass)
}

/// The exact planar solution with Stefan flow (`evap_arnold_1d_planar.csv`).
#[derive(Debug, Clone, Copy)]
pub struct Planar {
    /// $\varphi$ of $B_M$.
    pub phi: f64,
    /// The exact solution's time at the run's start [s].
    pub t0: f64,
    /// The interface's distance from the wall at the run's start [m].
    pub s0: f64,
    /// A point of the wall [m].
    pub origin: Vec3,
    /// The unit normal of the wall, into the liquid.
    pub axis: Vec3,
    /// $Y^\Gamma$, $Y_\infty$.
    pub y_s: f64,
    /// $Y_\infty$.
    pub y_inf: f64,
    /// $D_v$ [m²/s].
    pub d: f64,
    /// $\rho_g$, $\rho_l$ [kg/m³].
    pub rho_g: f64,
    /// $\rho_l$ [kg/m³].
    pub rho_l: f64,
    /// Tolerances of the case.
    pub tolerances: [Option<f64>; 3],
    /// The run time from which every step's flux is compared [s].
    pub rate_from: f64,
}

impl Planar {
    /// The root of $\sqrt\pi\,\varphi e^{\varphi^2}(1 + \mathrm{erf}\,\varphi) = B$ ($B \ge 0$; bisection,
    /// the left side increasing).
    pub fn phi_of(b: f64) -> f64 {
        let f = |p: f64| std::f64::consts::PI.sqrt() * p * (p * p).exp() * (1.0 + libm::erf(p)) - b;
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        while f(hi) < 0.0 {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    fn new(ex: &VapourExact, y_s: f64, d: f64, rho_g: f64, rho_l: f64) -> Planar {
        let b = (y_s - ex.far_field) / (1.0 - y_s);
        let a = Vec3::from(ex.axis);
        Planar {
            phi: Self::phi_of(b.max(0.0)),
            t0: ex.start_time.unwrap_or(0.0),
            s0: ex.size,
            origin: Vec3::from(ex.origin),
            axis: a / a.norm(),
            y_s,
            y_inf: ex.far_field,
            d,
            rho_g,
            rho_l,
            tolerances: [
                ex.rate_tolerance,
                ex.position_tolerance,
                ex.profile_tolerance,
            ],
            rate_from: ex.rate_from,
        }
    }

    /// The interface's distance from the wall at run time `t`.
    pub fn position(&self, t: f64) -> f64 {
        self.s0
            - 2.0
                * (self.rho_g / self.rho_l)
                * self.phi
                * self.d.sqrt()
                * ((self.t0 + t).sqrt() - self.t0.sqrt())
    }

    /// The mean mass flux over run times `[t1, t2]` [kg/(m² s)]:
    /// $2\rho_g\varphi\sqrt D(\sqrt{t_2} - \sqrt{t_1})/(t_2 - t_1)$.
    pub fn mean_flux(&self, t1: f64, t2: f64) -> f64 {
        2.0 * self.rho_g
            * self.phi
            * self.d.sqrt()
            * ((self.t0 + t2).sqrt() - (self.t0 + t1).sqrt())
            / (t2 - t1)
    }

    /// $Y$ at `x` and run time `t`; `None` on the liquid's side of the exact interface.
    pub fn mass_fraction(&self, x: &Vec3, t: f64) -> Option<f64> {
        let z = (x - self.origin).dot(&self.axis) - self.position(t);
        (z >= 0.0).then(|| {
            let eta = z / (2.0 * (self.d * (self.t0 + t)).sqrt());
            self.y_inf
                + (self.y_s - self.y_inf) * libm::erfc(eta - self.phi) / libm::erfc(-self.phi)
        })
    }
}

/// The quasi-steady sphere (`evap_quasisteady_sphere.csv`).
#[derive(Debug, Clone, Copy)]
pub struct Sphere {
    /// $R_0$ [m].
    pub r0: f64,
    /// $1/R_\infty$ (0: unbounded) [1/m].
    pub inv_outer: f64,
    /// The centre [m].
    pub centre: Vec3,
    /// $K$ of $F(R) = F(R_0) - Kt$ [m²/s].
    pub k: f64,
    /// $\ln(1 + B_M)$, or 0 without the Stefan factor.
    pub log_b: f64,
    /// $Y^\Gamma$, $Y_\infty$.
    pub y_s: f64,
    /// $Y_\infty$.
    pub y_inf: f64,
    /// Compare while $R/R_0 \ge$ this.
    pub until: f64,
    /// `radius_tolerance`.
    pub tolerance: Option<f64>,
}

impl Sphere {
    fn new(ex: &VapourExact, y_s: f64, d: f64, stefan: bool, rho_g: f64, rho_l: f64) -> Sphere {
        let b = (y_s - ex.far_field) / (1.0 - y_s);
        let (log_b, drive) = if stefan {
            ((1.0 + b).ln(), rho_g * (1.0 + b).ln())
        } else {
            (0.0, rho_g * (y_s - ex.far_field))
        };
        Sphere {
            r0: ex.size,
            inv_outer: ex.outer_radius.map_or(0.0, |r| 1.0 / r),
            centre: Vec3::from(ex.origin),
            k: 2.0 * d * drive / rho_l,
            log_b,
            y_s,
            y_inf: ex.far_field,
            until: ex.until,
            tolerance: ex.radius_tolerance,
        }
    }

    /// The exact radius at run time `t` ([`d2_law_radius`]).
    pub fn radius(&self, t: f64) -> f64 {
        d2_law_radius(self.r0, self.inv_outer, self.k, t)
    }

    /// The steady profile around a drop of radius `r0` at `x` (`None` inside it).
    pub fn mass_fraction(&self, x: &Vec3) -> Option<f64> {
        let r = (x - self.centre).norm();
        (r >= self.r0).then(|| {
            // Beyond R_inf (a box's corners) the far field.
            let shape = ((1.0 / self.r0 - 1.0 / r) / (1.0 / self.r0 - self.inv_outer)).min(1.0);
            if self.log_b > 0.0 {
                1.0 - (1.0 - self.y_s) * (self.log_b * shape).exp()
            } else {
                self.y_s + (self.y_inf - self.y_s) * shape
            }
        })
    }
}

/// The radius at time `t` of a drop of radius `r0` evaporating by the (confined) d² law
/// $F(R) = R^2 - 2R^3/(3R_\infty) = F(R_0) - Kt$, `inv_outer` $= 1/R_\infty$ (0:
/// unbounded); 0 once gone (bisection: $F$ increases below $R_\infty$).
pub fn d2_law_radius(r0: f64, inv_outer: f64, k: f64, t: f64) -> f64 {
    let f = |r: f64| r * r - 2.0 * r * r * r * inv_outer / 3.0;
    let target = f(r0) - k * t;
    if target <= 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, r0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The exact solution a verification case compares with.
#[derive(Debug, Clone, Copy)]
pub enum Exact {
    /// The planar layer.
    Planar(Planar),
    /// The quasi-steady sphere.
    Sphere(Sphere),
}

/// The vapour mass fraction, its solver, and the interface's mass fluxes.
pub struct Vapour {
    /// $Y$ (owned and ghost cells, boundary faces).
    pub y: ScalarField,
    /// $D_v$ [m²/s].
    pub diffusivity: f64,
    /// $Y^\Gamma$.
    pub y_gamma: f64,
    stefan: bool,
    rho_g: f64,
    /// Largest diffusion number.
    pub diffusion_number: f64,
    /// Fixed $Y$ per patch (`None`: zero gradient).
    fixed: Vec<Option<f64>>,
    asm: Assembler,
    ksp: Ksp,
    b: PVec,
    x: PVec,
    /// The phase of every local cell at the last solve.
    pub phase: Vec<Phase>,
    /// The local interface faces (face, liquid cell, gas cell) and their mass rates
    /// $\dot m_f$ [kg/s].
    face_rate: Vec<(usize, usize, usize, f64)>,
    /// The largest mass flux per face area at the last evaluation [kg/(m² s)] (all ranks).
    pub max_flux: f64,
    /// Krylov iterations so far.
    pub iterations: i64,
    /// The exact solution of a verification case.
    pub exact: Option<Exact>,
}

impl Vapour {
    /// $Y$ of the case at the start (the `initial` expression, or the exact profile),
    /// its solver (prefix `Y_`, set by the caller) and the interface fluxes of that state.
    /// Collective.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mesh: &Mesh,
        v: &VapourSection,
        case_path: &std::path::Path,
        geom: &FaceGeometry,
        alpha: &ScalarField,
        eps: Option<&[f64]>,
        rho_g: f64,
        rho_l: f64,
    ) -> Result<Vapour, String> {
        let y_gamma = match (&v.clausius_clapeyron, v.interface_mass_fraction) {
            (Some(cc), _) => saturation_mass_fraction(cc),
            (None, Some(y)) => y,
            (None, None) => unreachable!("checked with the case"),
        };
        let d = *v.diffusivity.get_ref();
        for name in v.boundary.keys() {
            if !mesh.patches.iter().any(|p| &p.name == name) {
                return Err(format!(
                    "{}: evaporation.vapour.boundary.{name}: no patch of that name in {} \
                     (patches: {})",
                    case_path.display(),
                    mesh.source.display(),
                    mesh.patches
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
        }
        let fixed: Vec<Option<f64>> = mesh
            .patches
            .iter()
            .map(|p| v.boundary.get(&p.name).copied())
            .collect();
        let bcs = fixed
            .iter()
            .map(|f| match f {
                Some(_) => BoundaryCondition::FixedValue,
                None => BoundaryCondition::ZeroGradient,
            })
            .collect();
        let mut y = ScalarField::new("Y", mesh, bcs);
        for (patch, f) in mesh.patches.iter().zip(&fixed) {
            if let Some(val) = f {
                for face in patch.faces() {
                    y.boundary[face - mesh.n_internal] = *val;
                }
            }
        }
        let exact = v.exact.as_ref().map(|ex| match ex.problem {
            VapourProblem::Planar => Exact::Planar(Planar::new(ex, y_gamma, d, rho_g, rho_l)),
            VapourProblem::Sphere => {
                Exact::Sphere(Sphere::new(ex, y_gamma, d, v.stefan_flow, rho_g, rho_l))
            }
        });
        let initial = match &v.initial {
            Some(text) => Some(crate::expr::Expr::parse(text).map_err(|e| {
                format!("{}: evaporation.vapour.initial: {e}", case_path.display())
            })?),
            None => None,
        };
        for c in 0..mesh.n_owned {
            let x = &mesh.cell_centre[c];
            if alpha.values[c] >= 0.5 {
                // A liquid cell (the classification below sets it to Y^Gamma).
                y.values[c] = y_gamma;
                continue;
            }
            y.values[c] = match (&exact, &initial) {
                (Some(Exact::Planar(p)), _) => p.mass_fraction(x, 0.0).unwrap_or(y_gamma),
                (Some(Exact::Sphere(s)), _) => s.mass_fraction(x).unwrap_or(y_gamma),
                (None, Some(e)) => e.eval(x, 0.0),
                (None, None) => 0.0,
            };
            if !(0.0..=1.0).contains(&y.values[c]) {
                return Err(format!(
                    "{}: evaporation.vapour.initial: Y = {} at cell {} (centre {:?}) is not a \
                     mass fraction in [0, 1]",
                    case_path.display(),
                    y.values[c],
                    mesh.global_id(c),
                    [x.x, x.y, x.z]
                ));
            }
        }
        let solver = |e: LinalgError| format!("evaporation: vapour solver setup: {e}");
        let mut ident = FvMatrix::new(mesh);
        ident.diag.iter_mut().for_each(|d| *d = 1.0);
        // The matrix changes every step: its preconditioner is rebuilt with it.
        let SolverSet { asm, mut ksp, b, x } =
            SolverSet::new(mesh, &ident, "Y_", false).map_err(solver)?;
        ksp.set_reuse_preconditioner(false).map_err(solver)?;
        let mut vapour = Vapour {
            y,
            diffusivity: d,
            y_gamma,
            stefan: v.stefan_flow,
            rho_g,
            diffusion_number: v.max_diffusion_number,
            fixed,
            asm,
            ksp,
            b,
            x,
            phase: Vec::new(),
            face_rate: Vec::new(),
            max_flux: 0.0,
            iterations: 0,
            exact,
        };
        vapour.classify(mesh, alpha, eps);
        for c in 0..mesh.n_owned {
            if vapour.phase[c] == Phase::Liquid {
                vapour.y.values[c] = y_gamma;
            }
        }
        vapour.y.exchange(mesh);
        vapour.y.update_boundary(mesh);
        vapour.interface_fluxes(mesh, &geom.delta_coeff_area, alpha);
        Ok(vapour)
    }

    /// The phase of every local cell.
    fn classify(&mut self, mesh: &Mesh, alpha: &ScalarField, eps: Option<&[f64]>) {
        let mut e = vec![1.0; mesh.n_local()];
        if let Some(eps) = eps {
            e[..mesh.n_owned].copy_from_slice(&eps[..mesh.n_owned]);
            mesh.exchange(&mut e, 1);
        }
        // A drop smaller than a cell has no cell at 1/2: its fullest cell stands for it.
        let a = &alpha.values;
        let mut core = vec![0.0; mesh.n_local()];
        for c in 0..mesh.n_owned {
            let peak = a[c] >= CORE
                && mesh.faces_of(c).iter().all(|&f| {
                    f >= mesh.n_internal || {
                        let o = mesh.owner[f] + mesh.neighbour[f] - c;
                        a[o] < a[c] || (a[o] == a[c] && mesh.global_id(o) < mesh.global_id(c))
                    }
                });
            core[c] = f64::from(u8::from(peak));
        }
        mesh.exchange(&mut core, 1);
        self.phase = (0..mesh.n_local())
            .map(|c| {
                if e[c] < 0.5 {
                    Phase::Solid
                } else if a[c] >= 0.5 || core[c] > 0.0 {
                    Phase::Liquid
                } else {
                    Phase::Gas
                }
            })
            .collect();
    }

    /// $\theta$ of the interface face between liquid cell `l` and gas cell `g`.
    fn gap(alpha: &ScalarField, l: usize, g: usize) -> f64 {
        let (al, ag) = (
            alpha.values[l].clamp(0.0, 1.0),
            alpha.values[g].clamp(0.0, 1.0),
        );
        (1.5 - al - ag).clamp(MIN_GAP, 1.0)
    }

    /// The Stefan-flow factor $1/(1 - Y^\Gamma)$, or 1.
    fn stefan_factor(&self) -> f64 {
        if self.stefan {
            1.0 / (1.0 - self.y_gamma)
        } else {
            1.0
        }
    }

    /// The interface faces (internal, one gas and one liquid cell) as (face, liquid,
    /// gas).
    fn interface_faces<'a>(
        &'a self,
        mesh: &'a Mesh,
    ) -> impl Iterator<Item = (usize, usize, usize)> + 'a {
        (0..mesh.n_internal).filter_map(move |f| {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            match (self.phase[p], self.phase[q]) {
                (Phase::Liquid, Phase::Gas) => Some((f, p, q)),
                (Phase::Gas, Phase::Liquid) => Some((f, q, p)),
                _ => None,
            }
        })
    }

    /// The mass rate of every local interface face from the current $Y$ (the
    /// two-point flux the matrix holds, so that the vapour the gas receives is the
    /// evaporated mass), and the largest flux per area (all ranks). Collective.
    fn interface_fluxes(&mut self, mesh: &Mesh, dca: &[f64], alpha: &ScalarField) {
        let k = self.rho_g * self.diffusivity * self.stefan_factor();
        let faces: Vec<(usize, usize, usize)> = self.interface_faces(mesh).collect();
        self.face_rate.clear();
        let mut max_flux = 0.0_f64;
        for (f, l, g) in faces {
            let m =
                (k * dca[f] / Self::gap(alpha, l, g) * (self.y_gamma - self.y.values[g])).max(0.0);
            self.face_rate.push((f, l, g, m));
            if l < mesh.n_owned || g < mesh.n_owned {
                max_flux = max_flux.max(m / mesh.face_area[f].norm());
            }
        }
        self.max_flux = mesh.max(max_flux);
    }

    /// The liquid volume each owned cell gives over `dt` [m³]: each interface face's
    /// $\dot m_f\Delta t/\rho_l$ from the liquid left in its gas cell first (the top of the
    /// liquid: the interface recedes through $g$ before $l$), the rest from its liquid
    /// cell. `eps` as the caller's. Collective.
    pub fn demands(
        &self,
        mesh: &Mesh,
        alpha: &ScalarField,
        eps: Option<&[f64]>,
        dt: f64,
        rho_l: f64,
    ) -> Vec<f64> {
        let n = mesh.n_owned;
        let mut on_gas = vec![0.0; n];
        for &(_, _, g, m) in &self.face_rate {
            if g < n {
                on_gas[g] += m * dt / rho_l;
            }
        }
        let mut want = vec![0.0; n];
        let mut left = vec![1.0; mesh.n_local()];
        for g in 0..n {
            if on_gas[g] > 0.0 {
                let e = eps.map_or(1.0, |e| e[g]);
                let has = e * alpha.values[g].max(0.0) * mesh.cell_volume[g];
                want[g] = on_gas[g].min(has);
                left[g] = 1.0 - want[g] / on_gas[g];
            }
        }
        mesh.exchange(&mut left, 1);
        for &(_, l, g, m) in &self.face_rate {
            if l < n {
                want[l] += m * dt / rho_l * left[g];
            }
        }
        want
    }

    /// Advances $Y$ over `dt` in the gas of `alpha` with the face flux `phi` (the flow's
    /// face geometry `geom`), then the interface's mass fluxes from it. Collective.
    pub fn advance(
        &mut self,
        mesh: &Mesh,
        geom: &FaceGeometry,
        alpha: &ScalarField,
        eps: Option<&[f64]>,
        phi: &[f64],
        dt: f64,
    ) -> Result<(), LinalgError> {
        let dca = &geom.delta_coeff_area;
        self.classify(mesh, alpha, eps);
        let m = self.matrix(mesh, dca, alpha, phi, dt);
        self.asm.assemble(mesh, &m)?;
        self.b.copy_from_local(&m.source)?;
        self.x.copy_from_local(&self.y.values[..mesh.n_owned])?;
        let stats = self.ksp.solve(&self.b, &mut self.x)?;
        self.iterations += stats.iterations as i64;
        self.x.copy_to_local(&mut self.y.values[..mesh.n_owned])?;
        self.y.exchange(mesh);
        self.y.update_boundary(mesh);
        self.interface_fluxes(mesh, dca, alpha);
        Ok(())
    }

    /// The system of the module doc: gas rows solve Eq. 3, others keep their value
    /// ($Y^\Gamma$ in the liquid).
    fn matrix(
        &mut self,
        mesh: &Mesh,
        dca: &[f64],
        alpha: &ScalarField,
        phi: &[f64],
        dt: f64,
    ) -> FvMatrix {
        let n = mesh.n_owned;
        let d = self.diffusivity;
        let mut m = FvMatrix::new(mesh);
        for c in 0..n {
            match self.phase[c] {
                Phase::Gas => {
                    let a = mesh.cell_volume[c] / dt;
                    m.diag[c] = a;
                    m.source[c] = a * self.y.values[c];
                }
                Phase::Liquid => {
                    self.y.values[c] = self.y_gamma;
                    m.diag[c] = 1.0;
                    m.source[c] = self.y_gamma;
                }
                Phase::Solid => {
                    m.diag[c] = 1.0;
                    m.source[c] = self.y.values[c];
                }
            }
        }
        for f in 0..mesh.n_internal {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            let a = d * dca[f];
            let central = phi[f].abs() * mesh.weight[f].max(1.0 - mesh.weight[f]) <= a;
            for (row, other, out, w_row) in [
                (p, q, phi[f], mesh.weight[f]),
                (q, p, -phi[f], 1.0 - mesh.weight[f]),
            ] {
                if row >= n || self.phase[row] != Phase::Gas {
                    continue;
                }
                match self.phase[other] {
                    Phase::Gas => {
                        // Advective form: F (Y_f - Y_row).
                        let c = if central {
                            out * (1.0 - w_row)
                        } else {
                            out.min(0.0)
                        };
                        m.diag[row] += a - c;
                        let off = -a + c;
                        if row == p {
                            m.upper[f] = off;
                        } else {
                            m.lower[f] = off;
                        }
                    }
                    Phase::Liquid => {
                        let ai = a / Self::gap(alpha, other, row);
                        let inflow = (-out).max(0.0);
                        m.diag[row] += ai + inflow;
                        m.source[row] += (ai + inflow) * self.y_gamma;
                    }
                    Phase::Solid => {}
                }
            }
        }
        // The gas made inside a gas cell that still holds liquid (its flux's divergence,
        // the source of that liquid's evaporation) enters it at Y^Gamma, as the gas made
        // in a liquid cell does through their face. Only in the cells that gave liquid
        // last step (the faces of the last fluxes): elsewhere the divergence is the
        // solver's tolerance.
        let mut gave = vec![false; n];
        for &(_, l, g, m) in &self.face_rate {
            for c in [l, g] {
                if c < n && m > 0.0 {
                    gave[c] = true;
                }
            }
        }
        let mut made = vec![0.0; n];
        for f in 0..mesh.n_faces() {
            let p = mesh.owner[f];
            if p < n {
                made[p] += phi[f];
            }
            if f < mesh.n_internal && mesh.neighbour[f] < n {
                made[mesh.neighbour[f]] -= phi[f];
            }
        }
        for c in 0..n {
            if self.phase[c] == Phase::Gas && gave[c] && made[c] > 0.0 {
                m.diag[c] += made[c];
                m.source[c] += made[c] * self.y_gamma;
            }
        }
        for (patch, fixed) in mesh.patches.iter().zip(&self.fixed) {
            for f in patch.faces() {
                let c = mesh.owner[f];
                if self.phase[c] != Phase::Gas {
                    continue;
                }
                if let Some(yb) = fixed {
                    let a = d * dca[f];
                    let inflow = (-phi[f]).max(0.0);
                    m.diag[c] += a + inflow;
                    m.source[c] += (a + inflow) * yb;
                }
            }
        }
        m
    }

    /// The owned gas cell whose $Y$ is furthest outside $[0, 1]$, and its value.
    pub fn worst_out_of_range(&self, mesh: &Mesh) -> Option<(usize, f64)> {
        (0..mesh.n_owned)
            .filter(|&c| self.phase[c] == Phase::Gas)
            .map(|c| (c, self.y.values[c]))
            .map(|(c, y)| (c, y, (-y).max(y - 1.0)))
            .filter(|&(_, _, excess)| excess > 1e-10 || !excess.is_finite())
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .map(|(c, y, _)| (c, y))
    }

    /// The largest $|Y - Y_{exact}|$ over the gas cells at run time `t` (all ranks).
    /// Collective.
    pub fn profile_error(&self, mesh: &Mesh, p: &Planar, t: f64) -> f64 {
        let local = (0..mesh.n_owned)
            .filter(|&c| self.phase[c] == Phase::Gas)
            .filter_map(|c| {
                p.mass_fraction(&mesh.cell_centre[c], t)
                    .map(|ye| (self.y.values[c] - ye).abs())
            })
            .fold(0.0_f64, f64::max);
        mesh.max(local)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// $\varphi(B_M)$ against the table of `evap_arnold_1d_planar.csv` (10 digits).
    #[test]
    fn phi_matches_the_arnold_table() {
        for (b, phi) in [
            (0.001, 0.000_563_830_686_8),
            (0.1, 0.053_083_565_16),
            (1.0, 0.357_834_546_7),
            (10.0, 1.036_780_763),
        ] {
            let got = Planar::phi_of(b);
            assert!(
                (got - phi).abs() < 1e-9 * phi.max(1.0),
                "B {b}: {got} vs {phi}"
            );
        }
    }
}
