//! The immersed free surface: the liquid fraction continued inside the particles so that
//! the interface meets each particle at its material's contact angle, and the capillary
//! force and torque that virtual interface carries (paper section 2.4, Eqs. 19–41).
//!
//! **The extension.** Inside the particles ($\epsilon_f < 0.5$, the paper's "true particle
//! domain") $\alpha$ is the steady state of a pseudo-time transport
//! $\partial_\tau\alpha + \mathbf w\cdot\nabla\alpha = 0$ whose steady state is
//! $\mathbf n_s\cdot\hat{\mathbf n}_\alpha = \cos\theta$ ($\hat{\mathbf n}_\alpha = \nabla\alpha/|\nabla\alpha|$ points
//! into the liquid, $\mathbf n_s$ is the inward normal of the solid, $\theta$ measured in the
//! liquid), with the fluid's cells ($\epsilon_f \ge 0.5$) as fixed data:
//! - Model B (Fujita et al. 2015, Eq. 24):
//!   $\partial_\tau\alpha + \epsilon_s\mathbf n_s\cdot\nabla\alpha = \epsilon_s|\nabla\alpha|\cos\theta$, i.e.
//!   $\mathbf w = \epsilon_s(\mathbf n_s - \cos\theta\,\hat{\mathbf n}_\alpha)$;
//! - Model A (Nguyen et al. 2021, Eqs. 19–23): $\mathbf w = \mathbf t_e$ with
//!   $\mathbf t_s = (\nabla\alpha - (\mathbf n_s\cdot\nabla\alpha)\mathbf n_s)/|\cdot|$,
//!   $\mathbf n_e = \mathbf n_s\cos\theta + \mathbf t_s\sin\theta$,
//!   $\mathbf t_e = (\mathbf n_s - (\mathbf n_e\cdot\mathbf n_s)\mathbf n_e)/|\cdot|$. The paper's Eqs. 20
//!   and 23 normalise each term separately, which gives vectors that are neither unit nor
//!   tangent ($\mathbf t_e\cdot\mathbf n_e = \cos\theta - 1$); the projections are normalised
//!   as a whole here.
//!
//! Both velocities point into the solid ($\mathbf w\cdot\mathbf n_s \ge 0$), so the fluid's
//! interface is carried inwards along them. Choices:
//! - the pseudo-time equation is solved over every cell the particle touches
//!   ($\epsilon_f < 1$, its surface cells included) with the pure fluid cells as data, and
//!   its result kept only in the true particle domain $\epsilon_f < 0.5$; the surface cells
//!   keep their fluid. Solved in $\epsilon_f < 0.5$ alone, the first-order transport
//!   continues the fluid's interface straight for about a cell before it turns to the
//!   angle, so the virtual interface leaves the contact line at the fluid's own angle: a
//!   free sphere at vanishing Bond number then stops anywhere within 0.04–0.08 R of its
//!   equilibrium at 4–6 cells per radius (a dead band, measured with 90° started at
//!   equilibrium); solved over the surface cells, the angle is in place at the particle's
//!   surface;
//! - $\mathbf n_s$ is the exact inward normal of the sphere, $(\mathbf X - \mathbf x)/|\mathbf X - \mathbf x|$:
//!   Eq. 22's $\nabla\epsilon_s/|\nabla\epsilon_s|$ has no direction where $\epsilon_s = 1$, which is
//!   all of the particle but its surface cells;
//! - $\mathbf w\cdot\nabla\alpha$ is upwinded cell by cell,
//!   $(\mathbf w\cdot\nabla\alpha)_c = \frac1{V_c}\sum_{f:\,\mathbf w\cdot\mathbf S_f < 0}(\mathbf w\cdot\mathbf S_f)(\alpha_{nb} - \alpha_c)$
//!   ($\mathbf S_f$ outward), with a local pseudo-time step $\Delta\tau_c = C V_c/\sum_{in}|\mathbf w\cdot\mathbf S_f|$,
//!   $C = 0.9$: each pseudo-step is a convex combination, so $\alpha$ stays in [0, 1] and
//!   the bound (Eq. 27) never acts; $\hat{\mathbf n}_\alpha$ from the Gauss gradient. Only the
//!   steady state matters, so the local step changes nothing but the iteration count;
//! - the face-area average of the advective term (Eqs. 25–26) is optional
//!   (`filter_passes`, default 0): it replaces Nguyen's diffusion step in the paper, and
//!   it is not needed for stability with the upwind term. It is not validated: with 2
//!   passes a sphere held across the interface loses its symmetry (capillary torque
//!   0.11 × 2πσR², the vertical force of the wrong sign), a defect still open;
//! - **convergence** (the paper gives no pseudo-time step, count or criterion): the
//!   pseudo-steps stop when no cell's $\alpha$ changes by more than `tolerance` in one, or
//!   at `max_iterations` (counted in `wetting_unconverged_steps`). Each pseudo-step is
//!   Jacobi (all cells from the previous iterate), so the result does not depend on the
//!   partition. Information crosses a cell per pseudo-step: a particle of $n$ cells per
//!   radius needs about $n$ steps from a flat start; from the last step's field, fewer.
//!
//! **What is extended (`extension`).** The paper extends $\alpha$ itself (`fraction`,
//! the default). The first-order upwind transport smears a step: a flat interface
//! meeting a fibre of 4 cells per radius at 60° leaves columns inside with 10 cut cells
//! (15 at 8 cells per radius), so the height functions' columns through the solid are
//! not whole and the fluid's cells beside it fall back to a flat curvature: the fibre's
//! meniscus rose to 9 % of its height. With `distance` the level set of $\alpha$
//! ([`crate::interface::level_set`], a distance within a couple of cells of the
//! interface) is extended by the same equation, which keeps a linear field exactly (for
//! it the upwind sum is $h^3\,\mathbf w\cdot\nabla\psi$), and each cell of the true
//! particle domain is then cut by the plane of the extended distance
//! ($\psi_c + \nabla\psi_c\cdot(\mathbf x - \mathbf x_c) > 0$, exactly, from the cell's
//! tetrahedra): at most 2 cut cells per column, and the fibre's meniscus rose to 67 %
//! of its height, with the ghost heights below to within 1 % of it. The virtual
//! interface's slope is that of the first-order transport either way (24 % low at 4
//! cells per radius, 10 % at 8, for the fibre's cone at 60°). Not yet the default: the
//! spheres' validation rows were measured with the fraction.
//!
//! **Fixed bodies** ([`super::body`]) are extended as the particles are, with their
//! exact inward normal and their material's angle, and seen by the ghost heights as
//! cylinders; they take no capillary load.
//!
//! **Volume (Eqs. 28–33).** The extension changes the fluid's liquid volume
//! $V = \sum\epsilon_f\alpha V_c$ (Eq. 28–29) through the cells with $0 < \epsilon_f < 0.5$; the change is
//! taken back from the fluid's interface cells by [`super::immersion::give_back`], exactly
//! (to round-off), without a clamp. $V_{before}$ is taken right before the extension,
//! after the step's evaporation, so the evaporated volume (Eq. 30) does not enter Eq. 31
//! (the paper's Eqs. 31–32 also carry opposite signs: with them a spurious gain would be
//! doubled).
//!
//! **Capillary force (Eqs. 36–41).** With `force = "csf"` the capillary force and torque
//! on particle $i$ are those of the surface-tension force over its cells,
//! $\mathbf F_{cp} = \sum_{c:\,\epsilon_f<0.5}\mathbf F_{st,c}V_c$,
//! $\mathbf M_{cp} = \sum(\mathbf x_c - \mathbf X_i)\times\mathbf F_{st,c}V_c$ (Eqs. 36–39), with $\mathbf F_{st,c}$
//! the cell reconstruction of the balanced face force the flow itself uses (so no
//! spurious cell force enters that the flow does not see: this is the sense in which the
//! paper's Eq. 38 filters it). With `force = "ccf"` the contact-line force of Washino et
//! al. 2013 (Eqs. 40–41) in its place:
//! $\mathbf F_{ccf} = -\sigma\,\mathbf t_c\,(\nabla\alpha\cdot\mathbf t_s)(\nabla\epsilon_s\cdot\mathbf n_s)$
//! per unit volume with $\mathbf t_c = (\mathbf n_s - (\mathbf n_c\cdot\mathbf n_s)\mathbf n_c)/|\cdot|$:
//! $\mathbf t_c$ lies in the interface and points into the solid, so the pull on the solid
//! is $-\sigma\mathbf t_c$ per unit length of contact line (a wetted Wilhelmy plate is pulled
//! down by $\sigma\cos\theta$); the product of the two gradients is the line delta. The
//! paper's Eq. 41 lost its minus sign and leaves $\mathbf n_c$ undefined: here it is the
//! interface's normal at the contact angle, Eq. 21's
//! $\mathbf n_e = \mathbf n_s\cos\theta + \mathbf t_s\sin\theta$, so that the line's position alone
//! (through $\mathbf t_s$ and the line) sets the force. With the discrete
//! $\hat{\mathbf n}_\alpha$ in its place, the gradient across the line's cells, where the
//! interface turns from the fluid's slope to the angle, tilts $\mathbf t_c$: the vertical
//! force on a held sphere at 60° came out 0.082 against 0.187 × 2πσR, with $\mathbf n_e$
//! 0.181. The line delta itself is replaced by the line: $-\sigma\mathbf t_c$ is integrated
//! along the traced isoline $\alpha = \tfrac12$ on the sphere ([`super::contact_line`]),
//! because the volume sum of the delta falls short of the line's length (77–83 % at
//! 4 cells per radius away from the equator) and the force with it. The traced line
//! is where the fluid's meniscus meets the sphere, so the force is as right as that
//! meniscus: where the meniscus misses the angle (next paragraph), so does the force.
//!
//! **The angle in the curvature (`ghost_heights`, off by default, not validated).** The
//! extension alone puts the angle where the particle's forcing holds the fluid: the
//! cells next to the contact line see the kink of a wrong angle only in the curvature of
//! the surface cells, so the fluid's interface does not turn to the angle (a sphere held
//! at 90° meets it some 13° off at 4 cells per radius, its meniscus 20 % weak). With the
//! option the height functions' lateral columns across a particle are ghosts at its
//! contact angle ([`crate::interface::embedded::Solid`]), as at a wall; the force those
//! ghosts add to the fluid (the force with them less the force without) is the wall's
//! push, so the particle takes its reaction (momentum kept: without it the raised liquid
//! stands on the box's floor, not on the particle); and a face of the particle's surface
//! cells gives the particle the share $\min(1, 2(1-\epsilon_f))$ of its force (the lower
//! $\epsilon_f$ of its two cells), Eq. 38's whole force at $\epsilon_f < 0.5$, none at a
//! pure fluid cell. The capillary load then counts every cell with a force, each to the
//! particle whose surface is nearest. With `force = "ccf"` the traced line's force is
//! the particle's side of the ghosts' pull on the fluid (the integral of the surface
//! force over an interface is the pull at its ends): the fluid keeps its force outside
//! the particle and no reaction is taken. Fixed bodies take the reaction beside them.
//!
//! **Time step.** The explicit capillary load pulls a particle back to the interface
//! like a spring of stiffness up to $2\pi\sigma$ (the flat interface's,
//! `float_bo0_limits.csv`); with ten steps per period of that spring,
//! $\Delta t \le 0.1 \cdot 2\pi\sqrt{m_{min}/(2\pi\sigma)}$ over the particles' masses
//! (the fluid's added mass left out: the bound is the safer for it), stated and logged
//! at the first load. For a resolved
//! particle it is looser than the capillary-wave limit of Eq. 47 (the cell is smaller
//! than the particle), so it binds only for a particle much denser than the fluid's
//! resolution would suggest.
//!
//! **Off where nothing wets**: a step at which no particle's cells hold or border a
//! mixed liquid fraction makes no extension and no capillary load (one reduction).
//!
//! Periodic images of a particle are not extended (as in [`super::void_fraction`]).

use super::body::{FixedBody, Shape};
use super::contact_line::{self, Icosphere};
use super::immersion::{fluid_liquid_volume, give_back};
use super::void_fraction::{CellIndex, VoidFraction};
use crate::case::{CapillaryForce, CapillarySection, Case, Extension, WettingModel};
use crate::discretisation::fvc::LeastSquares;
use crate::fields::ScalarField;
use crate::flow::Flow;
use crate::interface::embedded::Solid;
use crate::interface::init::cell_tetrahedra;
use crate::interface::level_set::LevelSet;
use crate::interface::plic::cut_volume;
use crate::mesh::{Mesh, Vec3};
use crate::particles::dem::{Dem, ParticleSet};

/// A cell of the extension: the cell, its solid's inward normal (`None`: left as it is)
/// and the solid's $(\cos\theta, \sin\theta)$.
type Wetted = (usize, Option<Vec3>, (f64, f64));

/// The share of the largest monotone pseudo-time step taken.
const COURANT: f64 = 0.9;

/// Where the particles lie on the mesh: their void fraction, the cell index and the
/// particles' cell size.
#[derive(Clone, Copy)]
pub struct Covered<'a> {
    /// The particles' void fraction, ghosts exchanged.
    pub vf: &'a VoidFraction,
    /// The owned cells' boxes.
    pub index: &'a CellIndex,
    /// The cells' size around the particles [m].
    pub h_p: f64,
    /// The fixed bodies (they take the ghosts' reaction beside them).
    pub bodies: &'a [FixedBody],
}

/// The extension and the capillary force of `[coupling.capillary]`.
#[derive(Debug)]
pub struct Wetting {
    /// The case's settings.
    pub settings: CapillarySection,
    /// $(\cos\theta, \sin\theta)$ of each material, by material index.
    angle: Vec<(f64, f64)>,
    /// $\sigma$ [N/m].
    sigma: f64,
    next: Vec<f64>,
    steps: Vec<f64>,
    term: Vec<f64>,
    jump: Vec<f64>,
    /// Some particle touched the interface at the last extension (collective).
    active: bool,
    /// Figures over the run.
    pub stats: WettingStats,
    /// Capillary force and torque of the last step on each particle (id, F, M).
    pub force: Vec<(u64, Vec3, Vec3)>,
    /// The capillary spring's step limit (module doc) [s], once a load was taken.
    pub dt_limit: Option<f64>,
    /// With `force = "ccf"`: each particle's contact-line length at the last step, that
    /// of its traced line ([`contact_line`]) [m].
    pub line_length: Vec<f64>,
    /// The tessellations the contact lines are traced on, one per level used.
    spheres: Vec<Icosphere>,
    /// With `extension = "distance"`: the level set of the liquid fraction and its
    /// gradient, built at the first extension.
    level_set: Option<(LevelSet, LeastSquares)>,
}

/// Figures of the extension over a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct WettingStats {
    /// Extensions made.
    pub steps: u64,
    /// Steps without an extension: no particle near the interface.
    pub skipped: u64,
    /// Pseudo-time steps over all extensions.
    pub iterations: u64,
    /// Most pseudo-time steps of one extension.
    pub max_iterations: u32,
    /// Extensions that stopped at `max_iterations`.
    pub unconverged: u64,
    /// The largest change of a cell in the last pseudo-time step of an extension that
    /// stopped at `max_iterations` (0 if none did).
    pub unconverged_change: f64,
    /// Largest change of the fluid's liquid volume an extension left, relative to it.
    pub max_volume_error: f64,
}

/// What one extension did.
#[derive(Debug, Clone, Copy, Default)]
pub struct WettingReport {
    /// Pseudo-time steps taken.
    pub iterations: u32,
    /// The largest change of a cell in the last of them.
    pub change: f64,
    /// The fluid's liquid volume the extension changed before the correction [m³].
    pub extension: f64,
    /// The fluid's liquid volume after the correction less before, relative.
    pub volume_error: f64,
}

/// The pseudo-time velocity $\mathbf w$ (module doc) of a cell with inward solid normal
/// `n_s`, liquid-fraction gradient `grad`, solid fraction `eps_s` and contact angle
/// `(cos, sin)`.
pub fn velocity(model: WettingModel, n_s: Vec3, grad: Vec3, eps_s: f64, angle: (f64, f64)) -> Vec3 {
    let (cos, sin) = angle;
    let g = grad.norm();
    match model {
        WettingModel::B => {
            if g > 0.0 {
                eps_s * (n_s - cos * grad / g)
            } else {
                eps_s * n_s
            }
        }
        WettingModel::A => {
            let tangent = grad - n_s.dot(&grad) * n_s;
            let Some(t_s) = tangent.try_normalize(1e-12 * g.max(f64::MIN_POSITIVE)) else {
                return n_s;
            };
            let n_e = n_s * cos + t_s * sin;
            (n_s - n_e.dot(&n_s) * n_e)
                .try_normalize(0.0)
                .unwrap_or(n_s)
        }
    }
}

/// The liquid fraction of owned cell `c` below the plane of the distance `psi`
/// (positive in the liquid) through it: $\psi_c + \nabla\psi_c\cdot(\mathbf x - \mathbf x_c) > 0$,
/// cut exactly from the cell's tetrahedra; by the sign of $\psi_c$ where the gradient
/// vanishes.
fn plane_fraction(mesh: &Mesh, psi: &ScalarField, c: usize) -> f64 {
    let g = gradient(mesh, psi, c);
    let p = psi.values[c];
    let Some(n) = (-g).try_normalize(1e-12) else {
        return if p > 0.0 { 1.0 } else { 0.0 };
    };
    let x = mesh.cell_centre[c];
    let offset = n.dot(&x) + p / g.norm();
    let tets = cell_tetrahedra(mesh, c);
    (cut_volume(&tets, &n, offset) / mesh.cell_volume[c]).clamp(0.0, 1.0)
}

/// Gauss gradient of `alpha` (linear interpolation, boundary values on boundary faces) in
/// cell `c`.
fn gradient(mesh: &Mesh, alpha: &ScalarField, c: usize) -> Vec3 {
    gauss(
        mesh,
        &alpha.values,
        |f| alpha.boundary[f - mesh.n_internal],
        c,
    )
}

/// Gauss gradient in cell `c` of the cell values `v` with `boundary(f)` on boundary face
/// `f`.
fn gauss(mesh: &Mesh, v: &[f64], boundary: impl Fn(usize) -> f64, c: usize) -> Vec3 {
    let mut g = Vec3::zeros();
    for &f in mesh.faces_of(c) {
        let s = mesh.face_area[f];
        if f < mesh.n_internal {
            let (o, n, w) = (mesh.owner[f], mesh.neighbour[f], mesh.weight[f]);
            let a = w * v[o] + (1.0 - w) * v[n];
            g += if o == c { s * a } else { -s * a };
        } else {
            g += s * boundary(f);
        }
    }
    g / mesh.cell_volume[c]
}

impl Wetting {
    /// The case's wetting, if `[coupling.capillary]` is given: each material's contact
    /// angle (default 90°), logged.
    pub fn from_case(case: &Case, rank: usize) -> Option<Wetting> {
        let settings = case.file.coupling.as_ref()?.capillary?;
        let sigma = case.file.free_surface.as_ref()?.surface_tension?;
        let materials = &case.file.particles.as_ref()?.material;
        let angle = materials
            .iter()
            .map(|m| {
                let t = m.get_ref().contact_angle.unwrap_or(90.0).to_radians();
                (t.cos(), t.sin())
            })
            .collect();
        for m in materials {
            let m = m.get_ref();
            crate::log0!(
                rank,
                "meniscus: capillary: material `{}` contact angle {}° (model {:?}, force {:?}, {} filter passes, pseudo-time to a change below {:.1e} or {} steps)",
                m.name,
                m.contact_angle.unwrap_or(90.0),
                settings.model,
                settings.force,
                settings.filter_passes,
                settings.tolerance,
                settings.max_iterations
            );
        }
        Some(Wetting::new(settings, angle, sigma))
    }

    /// The wetting of `settings` with the materials' $(\cos\theta, \sin\theta)$ and the
    /// surface tension `sigma` [N/m], before its first extension.
    fn new(settings: CapillarySection, angle: Vec<(f64, f64)>, sigma: f64) -> Wetting {
        Wetting {
            settings,
            angle,
            sigma,
            next: Vec::new(),
            steps: Vec::new(),
            term: Vec::new(),
            jump: Vec::new(),
            active: false,
            stats: WettingStats::default(),
            force: Vec::new(),
            dt_limit: None,
            line_length: Vec::new(),
            spheres: Vec::new(),
            level_set: None,
        }
    }

    /// The particles and fixed bodies the interface meets at their contact angle, for
    /// the curvature's height functions ([`crate::interface::embedded::Solid`]): all of
    /// them, when some touched the interface at the last extension; none otherwise.
    pub fn solids(&self, dem: &Dem, bodies: &[FixedBody]) -> Vec<Solid> {
        if !self.active || !self.settings.ghost_heights {
            return Vec::new();
        }
        let p = &dem.particles;
        let particles = (0..p.x.len()).map(|i| Solid {
            centre: p.x[i],
            radius: p.radius[i],
            cos_theta: self.angle[p.material[i] as usize].0,
            axis: None,
        });
        let fixed = bodies.iter().map(|b| match b.shape {
            Shape::Cylinder {
                point,
                axis,
                radius,
            } => Solid {
                centre: point,
                radius,
                cos_theta: b.angle.0,
                axis: Some(axis),
            },
        });
        particles.chain(fixed).collect()
    }

    /// Extends `alpha` into the particles `p` and the fixed `bodies` (module doc) and puts
    /// back the fluid's liquid volume; `vf` is the void fraction of the current positions
    /// and the bodies. Collective.
    pub fn extend(
        &mut self,
        mesh: &Mesh,
        alpha: &mut ScalarField,
        vf: &VoidFraction,
        p: &ParticleSet,
        bodies: &[FixedBody],
    ) -> WettingReport {
        let eps = &vf.eps;
        // The owned cells of the extension (every cell a particle or a fixed body
        // touches), each with its solid's inward normal (none at a sphere's centre or on
        // a cylinder's axis: left as it is) and contact angle; a particle's before a
        // body's.
        let cells: Vec<Wetted> = vf
            .touched()
            .iter()
            .filter(|&&c| c < mesh.n_owned && eps[c] < 1.0)
            .filter_map(|&c| {
                let x = mesh.cell_centre[c];
                let (i, j) = (vf.owner_particle[c], vf.owner_body[c]);
                if i != u32::MAX {
                    let i = i as usize;
                    let n_s = (p.x[i] - x).try_normalize(1e-9 * p.radius[i]);
                    Some((c, n_s, self.angle[p.material[i] as usize]))
                } else if j != u32::MAX {
                    let b = &bodies[j as usize];
                    Some((c, b.shape.inward_normal(&x), b.angle))
                } else {
                    None
                }
            })
            .collect();
        mesh.exchange(&mut alpha.values, 1);
        // No particle near the interface: nothing to extend, no capillary load.
        let near = cells.iter().any(|&(c, _, _)| {
            let a = alpha.values[c];
            (a > 0.0 && a < 1.0)
                || mesh.faces_of(c).iter().any(|&f| {
                    f < mesh.n_internal
                        && (alpha.values[mesh.owner[f]] != a
                            || alpha.values[mesh.neighbour[f]] != a)
                })
        });
        self.active = mesh.max(if near { 1.0 } else { 0.0 }) > 0.0;
        if !self.active {
            self.stats.skipped += 1;
            return WettingReport::default();
        }
        let before = fluid_liquid_volume(mesh, alpha, eps);
        let kept: Vec<(usize, f64)> = cells
            .iter()
            .filter(|&&(c, _, _)| eps[c] >= 0.5)
            .map(|&(c, _, _)| (c, alpha.values[c]))
            .collect();
        self.next.resize(cells.len(), 0.0);
        self.term.resize(mesh.n_local(), 0.0);
        let mut report = WettingReport::default();
        let tol = self.settings.tolerance;
        match self.settings.extension {
            Extension::Fraction => {
                (report.iterations, report.change) =
                    self.march(mesh, alpha, &cells, eps, tol, true);
            }
            Extension::Distance => {
                let (ls, lsq) = self.level_set.get_or_insert_with(|| {
                    (
                        LevelSet::new(mesh),
                        LeastSquares::new(mesh).expect("the mesh's least-squares gradient"),
                    )
                });
                let mut psi = ls.build(mesh, lsq, &alpha.values);
                (report.iterations, report.change) =
                    self.march(mesh, &mut psi, &cells, eps, tol, false);
                for &(c, _, _) in &cells {
                    if eps[c] < 0.5 {
                        alpha.values[c] = plane_fraction(mesh, &psi, c);
                    }
                }
            }
        }
        for &(c, a) in &kept {
            alpha.values[c] = a;
        }
        mesh.exchange(&mut alpha.values, 1);
        // Eqs. 28-33: the fluid's liquid volume put back.
        let after = fluid_liquid_volume(mesh, alpha, eps);
        report.extension = after - before;
        give_back(mesh, alpha, eps, after - before, &mut self.jump);
        mesh.exchange(&mut alpha.values, 1);
        alpha.update_boundary(mesh);
        let now = fluid_liquid_volume(mesh, alpha, eps);
        report.volume_error = if before > 0.0 {
            (now - before).abs() / before
        } else {
            0.0
        };
        let s = &mut self.stats;
        s.steps += 1;
        s.iterations += report.iterations as u64;
        s.max_iterations = s.max_iterations.max(report.iterations);
        if report.change > self.settings.tolerance {
            s.unconverged += 1;
            s.unconverged_change = s.unconverged_change.max(report.change);
        }
        s.max_volume_error = s.max_volume_error.max(report.volume_error);
        report
    }

    /// Pseudo-time steps of the extension of `field` over `cells` until no cell changes
    /// by more than `tolerance`: (steps, the last largest change). Collective.
    #[allow(clippy::too_many_arguments)]
    fn march(
        &mut self,
        mesh: &Mesh,
        field: &mut ScalarField,
        cells: &[Wetted],
        eps: &[f64],
        tolerance: f64,
        bounded: bool,
    ) -> (u32, f64) {
        use mpi::collective::SystemOperation;
        use mpi::traits::CommunicatorCollectives;
        let inside = |c: usize| eps[c] < 1.0;
        let mut done = (0, 0.0);
        for it in 1..=self.settings.max_iterations {
            // The upwind advective term and the local pseudo-time step.
            let mut steps = std::mem::take(&mut self.steps);
            steps.clear();
            for &(c, n_s, angle) in cells {
                let Some(n_s) = n_s else {
                    steps.push(0.0);
                    self.term[c] = 0.0;
                    continue;
                };
                let grad = gradient(mesh, field, c);
                let w = velocity(self.settings.model, n_s, grad, 1.0 - eps[c], angle);
                let (mut inflow, mut sum) = (0.0, 0.0);
                let a_c = field.values[c];
                for &f in mesh.faces_of(c) {
                    let (s, nb) = if f < mesh.n_internal {
                        let o = mesh.owner[f];
                        if o == c {
                            (mesh.face_area[f], field.values[mesh.neighbour[f]])
                        } else {
                            (-mesh.face_area[f], field.values[o])
                        }
                    } else {
                        (mesh.face_area[f], field.boundary[f - mesh.n_internal])
                    };
                    let q = w.dot(&s);
                    if q < 0.0 {
                        inflow -= q;
                        sum -= q * (nb - a_c);
                    }
                }
                let v = mesh.cell_volume[c];
                // w . grad(alpha) = -sum / V; the step dtau = C V / inflow.
                self.term[c] = -sum / v;
                steps.push(if inflow > 0.0 {
                    COURANT * v / inflow
                } else {
                    0.0
                });
            }
            // Eqs. 25-26: the face-area average of the advective term.
            for _ in 0..self.settings.filter_passes {
                mesh.exchange(&mut self.term, 1);
                let filtered: Vec<f64> = cells
                    .iter()
                    .map(|&(c, _, _)| {
                        let (mut num, mut den) = (0.0, 0.0);
                        for &f in mesh.faces_of(c) {
                            let s = mesh.face_area[f].norm();
                            let other = if f >= mesh.n_internal {
                                None
                            } else if mesh.owner[f] == c {
                                Some(mesh.neighbour[f])
                            } else {
                                Some(mesh.owner[f])
                            };
                            let t = match other {
                                Some(o) if inside(o) => 0.5 * (self.term[c] + self.term[o]),
                                _ => self.term[c],
                            };
                            num += t * s;
                            den += s;
                        }
                        num / den
                    })
                    .collect();
                for (&(c, _, _), t) in cells.iter().zip(filtered) {
                    self.term[c] = t;
                }
            }
            let mut change = 0.0f64;
            for (k, &(c, _, _)) in cells.iter().enumerate() {
                // Eq. 27: the bound (a no-op without the filter); a distance is
                // unbounded and its change measured in cell sizes.
                let a = field.values[c] - steps[k] * self.term[c];
                let (a, scale) = if bounded {
                    (a.clamp(0.0, 1.0), 1.0)
                } else {
                    (a, mesh.cell_volume[c].cbrt())
                };
                change = change.max((a - field.values[c]).abs() / scale);
                self.next[k] = a;
            }
            self.steps = steps;
            for (k, &(c, _, _)) in cells.iter().enumerate() {
                field.values[c] = self.next[k];
            }
            mesh.exchange(&mut field.values, 1);
            let mut global = 0.0;
            mesh.comm
                .all_reduce_into(&change, &mut global, SystemOperation::max());
            done = (it, global);
            if global <= tolerance {
                break;
            }
        }
        done
    }

    /// Takes the virtual interface's surface tension out of the flow and makes it the
    /// particles' capillary load (module doc): the face force on every face of a cell
    /// inside a particle ($\epsilon_f < 0.5$) is removed from `flow`; with `force = "csf"`
    /// the removed face forces, reconstructed to their cells and summed with each cell's
    /// volume, are the force and torque (Eqs. 36–39), with `"ccf"` the contact-line
    /// force (Eqs. 40–41). Kept in `force`. Collective.
    pub fn take_virtual_force(
        &mut self,
        mesh: &Mesh,
        flow: &mut Flow,
        alpha: &ScalarField,
        solids: Covered,
        dem: &Dem,
        reaction: &[f64],
    ) {
        let Covered {
            vf,
            index,
            h_p,
            bodies,
        } = solids;
        use mpi::collective::SystemOperation;
        use mpi::traits::CommunicatorCollectives;
        if !self.active {
            self.force.clear();
            let p = &dem.particles;
            self.force
                .extend(p.id.iter().map(|&id| (id, Vec3::zeros(), Vec3::zeros())));
            return;
        }
        if self.dt_limit.is_none() {
            self.state_dt_limit(mesh.rank(), dem);
        }
        let Some(st) = flow.surface_force_mut() else {
            return;
        };
        let eps = &vf.eps;
        let mut removed = vec![0.0; mesh.n_faces()];
        // The particle's share of a face's force: all of it at a face of its domain
        // (Eq. 38); with ghost heights also a share of the surface cells' (the solid
        // fraction's, doubled: continuous at eps_f = 0.5, none at a pure fluid cell).
        // (With the contact-line force the line is the particle's side of the ghosts'
        // pull: the fluid keeps all of its force outside the particle, no reaction.)
        let ghosts = self.settings.ghost_heights && self.settings.force == CapillaryForce::Csf;
        for f in 0..mesh.n_faces() {
            let low = if f < mesh.n_internal {
                eps[mesh.owner[f]].min(eps[mesh.neighbour[f]])
            } else {
                eps[mesh.owner[f]]
            };
            let w = if ghosts {
                (2.0 * (1.0 - low)).min(1.0)
            } else if low < 0.5 {
                1.0
            } else {
                0.0
            };
            if w > 0.0 && st[f] != 0.0 {
                removed[f] = w * st[f];
                st[f] -= removed[f];
            }
        }
        // The ghosts' reaction: what the angle imposed in the curvature adds to the
        // fluid's force outside the particles, the particles take back.
        if ghosts {
            for (f, r) in reaction.iter().enumerate() {
                removed[f] += r;
            }
        }
        let cells = flow.reconstruct(mesh, &removed);
        let p = &dem.particles;
        let np = p.len();
        // Per particle: force, torque.
        let mut acc = vec![0.0; 6 * np];
        let mut add = |i: usize, r: Vec3, f: Vec3| {
            let m = r.cross(&f);
            for k in 0..3 {
                acc[6 * i + k] += f[k];
                acc[6 * i + 3 + k] += m[k];
            }
        };
        match self.settings.force {
            CapillaryForce::Csf if ghosts => {
                // Every cell with a force (the ghosts' reaction reaches the pure fluid
                // cells), to the particle whose surface is nearest (none where a fixed
                // body's is nearer: the body takes it).
                for c in 0..mesh.n_owned {
                    if cells[c] == Vec3::zeros() {
                        continue;
                    }
                    let x = mesh.cell_centre[c];
                    let gap = |i: usize| (x - p.x[i]).norm() - p.radius[i];
                    let body_gap = bodies
                        .iter()
                        .map(|b| b.shape.distance(&x))
                        .fold(f64::INFINITY, f64::min);
                    if let Some(i) = (0..np).min_by(|&a, &b| gap(a).total_cmp(&gap(b))) {
                        if gap(i) <= body_gap {
                            add(i, x - p.x[i], cells[c] * mesh.cell_volume[c]);
                        }
                    }
                }
            }
            CapillaryForce::Csf => {
                for &c in vf.touched() {
                    let i = vf.owner_particle[c];
                    if c < mesh.n_owned && i != u32::MAX && cells[c] != Vec3::zeros() {
                        let i = i as usize;
                        add(
                            i,
                            mesh.cell_centre[c] - p.x[i],
                            cells[c] * mesh.cell_volume[c],
                        );
                    }
                }
            }
            // The line's force is added below, after the reduction: every rank traces
            // the same line.
            CapillaryForce::Ccf => {}
        }
        let mut total = vec![0.0; 6 * np];
        mesh.comm
            .all_reduce_into(&acc[..], &mut total[..], SystemOperation::sum());
        self.line_length.clear();
        if self.settings.force == CapillaryForce::Ccf {
            for i in 0..np {
                let (f, m, length) = self.line_force(mesh, index, h_p, alpha, dem, i);
                for k in 0..3 {
                    total[6 * i + k] += f[k];
                    total[6 * i + 3 + k] += m[k];
                }
                self.line_length.push(length);
            }
        }
        let at = |k: usize| Vec3::new(total[k], total[k + 1], total[k + 2]);
        self.force.clear();
        self.force
            .extend((0..np).map(|i| (p.id[i], at(6 * i), at(6 * i + 3))));
    }

    /// The contact-line force (Eqs. 40–41) on particle `i`: $-\sigma\mathbf t_c$ per unit
    /// length of its traced contact line ([`contact_line`]), on a tessellation of edges at
    /// most half the particles' cell size `h_p`. Its force, torque about the centre and the
    /// line's length. Collective.
    fn line_force(
        &mut self,
        mesh: &Mesh,
        index: &CellIndex,
        h_p: f64,
        alpha: &ScalarField,
        dem: &Dem,
        i: usize,
    ) -> (Vec3, Vec3, f64) {
        let p = &dem.particles;
        let (x, radius) = (p.x[i], p.radius[i]);
        let level = Icosphere::level_for(radius, 0.5 * h_p);
        if !self.spheres.iter().any(|s| s.level == level) {
            self.spheres.push(Icosphere::new(level));
        }
        let sphere = self.spheres.iter().find(|s| s.level == level).unwrap();
        let values = contact_line::sample(
            mesh,
            index,
            alpha,
            |c| gradient(mesh, alpha, c),
            sphere,
            x,
            radius,
            h_p,
        );
        let (cos, sin) = self.angle[p.material[i] as usize];
        let (mut f, mut m, mut length) = (Vec3::zeros(), Vec3::zeros(), 0.0);
        for g in contact_line::trace(sphere, &values, x, radius) {
            let r = g.x - x;
            let n_s = -r / radius;
            // n_c: the interface's normal at the contact angle (Eq. 21's n_e).
            let n_c = n_s * cos + g.t_s * sin;
            let Some(t_c) = (n_s - n_c.dot(&n_s) * n_c).try_normalize(1e-12) else {
                continue;
            };
            let df = -self.sigma * g.length * t_c;
            f += df;
            m += r.cross(&df);
            length += g.length;
        }
        (f, m, length)
    }

    /// The capillary spring's step limit (module doc), logged.
    fn state_dt_limit(&mut self, rank: usize, dem: &Dem) {
        let p = &dem.particles;
        let mass = p.mass.iter().copied().fold(f64::INFINITY, f64::min);
        if !mass.is_finite() {
            return;
        }
        let k = 2.0 * std::f64::consts::PI * self.sigma;
        let dt = 0.1 * 2.0 * std::f64::consts::PI * (mass / k).sqrt();
        crate::log0!(
            rank,
            "meniscus: capillary: dt <= {dt:.3e} s = 0.1 x the period of the capillary spring 2 pi sigma on the lightest particle ({mass:.3e} kg)"
        );
        self.dt_limit = Some(dt);
    }

    /// The capillary force and torque of the last step on particle `id`.
    pub fn load(&self, id: u64) -> Option<(Vec3, Vec3)> {
        self.force
            .iter()
            .find(|l| l.0 == id)
            .map(|&(_, f, t)| (f, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both models' velocities point into the solid, and their steady state is the
    /// contact angle: w . grad(alpha) = 0 exactly when n_s . n_alpha = cos(theta).
    #[test]
    fn steady_state_is_the_contact_angle() {
        let n_s = Vec3::new(0.0, 0.0, -1.0);
        for deg in [30.0f64, 60.0, 90.0, 120.0, 150.0] {
            let t = deg.to_radians();
            let angle = (t.cos(), t.sin());
            // The liquid normal at the angle (tilted towards +x).
            let n = Vec3::new(t.sin(), 0.0, -t.cos());
            assert!((n.dot(&n_s) - t.cos()).abs() < 1e-15);
            for model in [WettingModel::A, WettingModel::B] {
                let w = velocity(model, n_s, 3.0 * n, 0.8, angle);
                assert!(w.dot(&(3.0 * n)).abs() < 1e-12, "{model:?} {deg}: {w}");
                assert!(w.dot(&n_s) > 0.0, "{model:?} {deg}: inward");
                // Off the angle the transport is not at rest.
                let off = Vec3::new((t + 0.2).sin(), 0.0, -(t + 0.2).cos());
                assert!(velocity(model, n_s, off, 0.8, angle).dot(&off).abs() > 1e-3);
            }
        }
    }

    /// A flat interface meeting a vertical fibre (a fixed cylinder) at 60 degrees: the
    /// virtual interface inside is a cone of slope cot(60 deg) (Model B's steady state).
    /// Extended as a distance it is sharp: no column inside the fibre has more than two
    /// cut cells (the height functions' columns through the fibre are whole), where the
    /// fraction's upwind transport smears it over more. The cone's slope is that of the
    /// first-order transport with both: 24 % low at 4 cells per radius, 10 % at 8 (the
    /// cone starts where the pure fluid cells end, about half a cell beyond the surface).
    /// The fluid's liquid volume is kept to round-off by both.
    #[test]
    fn a_fibre_extends_the_interface_at_its_angle() {
        use crate::coupling::body::{cover, FixedBody, Shape};
        use crate::coupling::void_fraction::tests::gmsh_mesh;
        use crate::fields::BoundaryCondition;
        let s = crate::linalg::test_session();
        let (axis_at, b) = (Vec3::new(0.5, 0.5, 0.0), 0.25);
        let theta = 60f64.to_radians();
        let slope = 1.0 / theta.tan();
        let body = FixedBody {
            shape: Shape::Cylinder {
                point: axis_at,
                axis: Vec3::z(),
                radius: b,
            },
            angle: (theta.cos(), theta.sin()),
        };
        // (cells per radius, extension, most cut cells in a column, slope's error).
        let mut results = Vec::new();
        for n in [16, 32] {
            let Some(m) = gmsh_mesh("hex_box.geo", n, s.world()) else {
                return;
            };
            let h = 1.0 / n as f64;
            let index = CellIndex::new(&m);
            let mut vf = VoidFraction::new(&m);
            crate::coupling::void_fraction::void_fraction(&m, &index, &[], &[], &mut vf).unwrap();
            vf.add_bodies(&cover(&m, &index, &[body]));
            vf.exchange_ghosts(&m);
            let level = 0.4 + 0.3 * h;
            for extension in [Extension::Distance, Extension::Fraction] {
                let bcs = vec![BoundaryCondition::ZeroGradient; m.patches.len()];
                let mut alpha = ScalarField::new("alpha", &m, bcs);
                for (c, a) in alpha.values.iter_mut().enumerate() {
                    *a = ((level - m.cell_centre[c].z) / h + 0.5).clamp(0.0, 1.0);
                }
                alpha.update_boundary(&m);
                let settings = CapillarySection {
                    model: WettingModel::B,
                    force: CapillaryForce::Csf,
                    filter_passes: 0,
                    tolerance: 1e-8,
                    max_iterations: 2000,
                    ghost_heights: false,
                    extension,
                };
                let mut w = Wetting::new(settings, Vec::new(), 1.0);
                let report = w.extend(&m, &mut alpha, &vf, &ParticleSet::default(), &[body]);
                assert!(report.volume_error < 1e-12, "{extension:?}: {report:?}");
                assert!(report.change <= 1e-8, "{extension:?}: {report:?}");
                // The columns inside the fibre (owned cells with eps_f < 0.5), by their
                // footprint: their liquid height and their cut cells.
                let mut columns: std::collections::BTreeMap<(i64, i64), (f64, f64, usize)> =
                    Default::default();
                for c in 0..m.n_owned {
                    if vf.eps[c] < 0.5 {
                        let x = m.cell_centre[c];
                        let key = ((x.x / h).floor() as i64, (x.y / h).floor() as i64);
                        let a = alpha.values[c];
                        let e = columns.entry(key).or_insert((f64::INFINITY, 0.0, 0));
                        e.0 = e.0.min(x.z - 0.5 * h);
                        e.1 += h * a;
                        e.2 += usize::from(a > 1e-3 && a < 1.0 - 1e-3);
                    }
                }
                let mut fit = [0.0f64; 5];
                let mut cut = 0usize;
                for (key, &(z0, liquid, n_cut)) in &columns {
                    cut = cut.max(n_cut);
                    let centre = Vec3::new((key.0 as f64 + 0.5) * h, (key.1 as f64 + 0.5) * h, 0.0);
                    let r = (centre - axis_at).norm();
                    if r < b - h {
                        let height = z0 + liquid;
                        for (k, v) in [1.0, r, r * r, height, r * height].into_iter().enumerate() {
                            fit[k] += v;
                        }
                    }
                }
                let cut = m.max(cut as f64) as usize;
                let f: Vec<f64> = fit.iter().map(|&v| m.sum(v)).collect();
                // Least squares height = a + k r: the slope -k.
                let k = (f[0] * f[4] - f[1] * f[3]) / (f[0] * f[2] - f[1] * f[1]);
                let error = (-k - slope) / slope;
                eprintln!(
                    "{} cells per radius, {extension:?}: at most {cut} cut cells per column, slope {:.4} against {slope:.4}",
                    n / 4,
                    -k
                );
                results.push((n / 4, extension, cut, error));
            }
        }
        let (d4, f4, d8) = (results[0], results[1], results[2]);
        assert!(d4.2 <= 2 && d8.2 <= 2, "distance: sharp ({results:?})");
        assert!(f4.2 > 2, "fraction: smeared ({results:?})");
        assert!(
            d4.3.abs() < 0.3 && d8.3.abs() < 0.6 * d4.3.abs(),
            "{results:?}"
        );
    }

    /// The traced contact line has the line's length: a sphere of 4 cells per radius
    /// cut by a flat interface (the liquid fraction a one-cell ramp, as a VoF field is)
    /// at heights from 0.8 R below the equator to 0.5 R above it, within 3 % (the
    /// blended samples put a sharp interface within 0.05 cells of its place, which at
    /// 0.8 R below is 2 % of the line's length).
    #[test]
    fn the_traced_contact_line_has_the_line_length() {
        use crate::coupling::void_fraction::tests::gmsh_mesh;
        use crate::fields::BoundaryCondition;
        let s = crate::linalg::test_session();
        let Some(m) = gmsh_mesh("hex_box.geo", 16, s.world()) else {
            return;
        };
        let index = CellIndex::new(&m);
        let (x, r) = (Vec3::new(0.507, 0.494, 0.503), 0.25);
        let bcs = vec![BoundaryCondition::ZeroGradient; m.patches.len()];
        let mut alpha = ScalarField::new("alpha", &m, bcs);
        let h = 1.0 / 16.0;
        let sphere = Icosphere::new(Icosphere::level_for(r, 0.5 * h));
        for below in [0.0, 0.3, 0.6, 0.8, -0.5] {
            let level = x.z - below * r;
            for (c, a) in alpha.values.iter_mut().enumerate() {
                *a = ((level - m.cell_centre[c].z) / h + 0.5).clamp(0.0, 1.0);
            }
            alpha.update_boundary(&m);
            let values = contact_line::sample(
                &m,
                &index,
                &alpha,
                |c| gradient(&m, &alpha, c),
                &sphere,
                x,
                r,
                h,
            );
            assert!(values.iter().all(Option::is_some), "every vertex is held");
            let line = contact_line::trace(&sphere, &values, x, r);
            let length: f64 = line.iter().map(|g| g.length).sum();
            let exact = 2.0 * std::f64::consts::PI * r * (1.0 - below * below).sqrt();
            eprintln!("{below} R below the equator: traced {length:.4}, exact {exact:.4}");
            assert!(
                (length / exact - 1.0).abs() < 0.03,
                "{below} R below: {length} against {exact}"
            );
        }
    }
}
