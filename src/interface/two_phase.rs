//! A free-surface flow (paper section 2, Eqs. 1–2 with $\rho$ and $\mu$ from the liquid
//! fraction): the liquid volume fraction $\alpha$ transported by the flow's face flux
//! ([`super::vof`]), the mixture
//! $$ \rho = \alpha\rho_l + (1-\alpha)\rho_g,\qquad \mu = \alpha\mu_l + (1-\alpha)\mu_g $$
//! (with $\alpha$ limited to $[0, 1]$ for the properties, as interFoam does), and the mass
//! flux of the step from the same liquid flux that moved $\alpha$,
//! $(\rho\phi)_f = \rho_g\phi_f + (\rho_l-\rho_g)F_f$, so that mass and momentum are
//! convected consistently ([`crate::flow::Mixture`]). The stage order of a step is in
//! [`crate::step::advance_free_surface`]: interface with $\phi^n$, then the flow with the
//! new density.
//!
//! The run reports what the issue asks of every free-surface case: bounds of $\alpha$,
//! liquid volume change per step (against what left through the boundary), and the
//! front position against a published curve when the case gives one
//! (`[free_surface.front]`).

use std::collections::BTreeMap;
use std::time::Instant;

use mpi::topology::{Communicator, SimpleCommunicator};

use super::curvature::Curvature;
use super::vof::{liquid_volume, AdvectionReport, VofAdvection};
use crate::case::{Case, FrontSection};
use crate::fields::ScalarField;
use crate::flow::Flow;
use crate::io::xdmf::XdmfWriter;
use crate::io::Summary;
use crate::mesh::{Mesh, Vec3};
use crate::simulation::{RunOptions, SimError};
use crate::step::CapillaryLimit;

/// The two phases' properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phases {
    /// Liquid density [kg/m³].
    pub rho_l: f64,
    /// Gas density [kg/m³].
    pub rho_g: f64,
    /// Liquid viscosity [Pa s].
    pub mu_l: f64,
    /// Gas viscosity [Pa s].
    pub mu_g: f64,
}

/// Surface tension: $\sigma$ and the curvature estimator.
pub struct SurfaceTension {
    /// $\sigma$ [N/m].
    pub sigma: f64,
    /// The curvature.
    pub curvature: Curvature,
    /// Boundary faces open to the outside (outlets), where the force acts.
    open_face: Vec<bool>,
    /// The last curvature (local cells; NaN away from the interface) [1/m].
    pub kappa: Vec<f64>,
    /// A curvature imposed instead of the estimate (verification).
    prescribed: Option<f64>,
}

/// The interface of a free-surface flow: $\alpha$ and its transport.
pub struct FreeSurface {
    /// Liquid volume fraction (local cells, boundary values).
    pub alpha: ScalarField,
    /// Its transport.
    pub scheme: VofAdvection,
    /// Phase properties.
    pub phases: Phases,
    /// Surface tension, if the case has it (`None`: no curvature computed).
    pub tension: Option<SurfaceTension>,
}

/// $\cot\theta$ of every patch's static contact angle (0 where none is given: 90°).
fn contact_slopes(mesh: &Mesh, case: &Case) -> Result<Vec<f64>, SimError> {
    mesh.patches
        .iter()
        .map(|p| {
            let bc = crate::simulation::boundary_section(mesh, case, &p.name)?;
            Ok(bc
                .contact_angle
                .map_or(0.0, |theta| 1.0 / theta.to_radians().tan()))
        })
        .collect()
}

/// Steps between two sessile-drop measurements (`sessile.csv`).
const SESSILE_EVERY: usize = 20;

fn limited(a: f64) -> f64 {
    a.clamp(0.0, 1.0)
}

impl FreeSurface {
    /// $\alpha$ from the case's level set; walls zero-gradient, outlets (open boundaries)
    /// let only gas in (OpenFOAM's `inletOutlet` with 0).
    pub fn new(mesh: &Mesh, case: &Case, flow: &Flow) -> Result<FreeSurface, SimError> {
        let fs = case
            .free_surface
            .as_ref()
            .ok_or_else(|| SimError::Input("no [free_surface] section".into()))?;
        let (rho_g, mu_g) = fs
            .gas
            .ok_or_else(|| SimError::Input("no [free_surface.gas] section".into()))?;
        let settings = &flow.settings;
        let mut alpha = ScalarField::new("alpha", mesh, flow.bcs.scalar_conditions());
        alpha.values = super::init::volume_fraction(mesh, &fs.initial, fs.initial_depth);
        alpha.update_boundary(mesh);
        let scheme =
            VofAdvection::new(mesh, fs.compression, fs.time_scheme).map_err(SimError::Input)?;
        let tension = match fs.surface_tension {
            None => None,
            Some(sigma) => Some(SurfaceTension {
                sigma,
                curvature: Curvature::new(
                    mesh,
                    fs.curvature,
                    fs.curvature_filter,
                    &contact_slopes(mesh, case)?,
                )
                .map_err(SimError::Input)?,
                open_face: flow.bcs.open_faces(mesh),
                kappa: Vec::new(),
                prescribed: fs.prescribed_curvature,
            }),
        };
        Ok(FreeSurface {
            alpha,
            scheme,
            tension,
            phases: Phases {
                rho_l: settings.density,
                rho_g,
                mu_l: settings.viscosity,
                mu_g,
            },
        })
    }

    /// Moves $\alpha$ with the face flux `phi` over `dt`; returns the face liquid flux.
    pub fn advect(&mut self, mesh: &Mesh, phi: &[f64], dt: f64) -> (Vec<f64>, AdvectionReport) {
        self.scheme.advance(mesh, &mut self.alpha, phi, dt)
    }

    /// Hands the flow the mixture of the current $\alpha$: cell and boundary densities, the
    /// mass flux $\rho_g\phi + (\rho_l-\rho_g)F$ from the volume flux `phi` and the liquid flux
    /// `liquid_flux` of the step, and the face viscosities.
    pub fn update_mixture(
        &mut self,
        mesh: &Mesh,
        flow: &mut Flow,
        phi: &[f64],
        liquid_flux: &[f64],
    ) {
        let ph = self.phases;
        let a = &self.alpha;
        let rho: Vec<f64> = a
            .values
            .iter()
            .map(|&x| ph.rho_g + (ph.rho_l - ph.rho_g) * limited(x))
            .collect();
        let rho_b: Vec<f64> = a
            .boundary
            .iter()
            .map(|&x| ph.rho_g + (ph.rho_l - ph.rho_g) * limited(x))
            .collect();
        let mass: Vec<f64> = phi
            .iter()
            .zip(liquid_flux)
            .map(|(p, fl)| ph.rho_g * p + (ph.rho_l - ph.rho_g) * fl)
            .collect();
        let mu_f: Vec<f64> = (0..mesh.n_faces())
            .map(|f| {
                let af = if f < mesh.n_internal {
                    let w = mesh.weight[f];
                    w * a.values[mesh.owner[f]] + (1.0 - w) * a.values[mesh.neighbour[f]]
                } else {
                    a.boundary[f - mesh.n_internal]
                };
                ph.mu_g + (ph.mu_l - ph.mu_g) * limited(af)
            })
            .collect();
        flow.set_mixture(mesh, rho, rho_b, mass, mu_f);
        if let Some(st) = self.tension.as_mut() {
            st.kappa = st.curvature.curvature(mesh, &self.alpha);
            if let Some(k) = st.prescribed {
                for v in st.kappa.iter_mut().filter(|v| !v.is_nan()) {
                    *v = k;
                }
            }
            let force = super::curvature::face_force(
                mesh,
                &flow.geom,
                &self.alpha,
                &st.kappa,
                st.sigma,
                &st.open_face,
            );
            flow.set_surface_force(force);
        }
    }

    /// The capillary time-step limit (Eqs. 47–49) on this mesh, if the case has surface
    /// tension (collective).
    pub fn capillary_limit(&self, mesh: &Mesh, factor: f64) -> Option<CapillaryLimit> {
        let st = self.tension.as_ref()?;
        // The smallest cell size: the shortest normal distance between neighbouring
        // centres (a slab's thickness does not count).
        let local = (0..mesh.n_internal)
            .map(|f| mesh.delta[f].dot(&mesh.face_area[f]).abs() / mesh.face_area[f].norm())
            .fold(f64::INFINITY, f64::min);
        let dx = -mesh.max(-local);
        let ph = self.phases;
        Some(CapillaryLimit::new(
            0.5 * (ph.rho_l + ph.rho_g),
            0.5 * (ph.mu_l + ph.mu_g),
            st.sigma,
            dx,
            factor,
        ))
    }
}

/// The front $X = \max\{(\mathbf C_P-\mathbf x_0)\cdot\hat{\mathbf e} : \alpha_P\ge\frac12\}$ over all
/// ranks (`-inf` without liquid).
fn front_position(mesh: &Mesh, alpha: &[f64], front: &FrontSection) -> f64 {
    let e = Vec3::from(front.direction).normalize();
    let x0 = Vec3::from(front.origin);
    let local = (0..mesh.n_owned)
        .filter(|&c| alpha[c] >= 0.5)
        .map(|c| (mesh.cell_centre[c] - x0).dot(&e))
        .fold(f64::NEG_INFINITY, f64::max);
    mesh.max(local)
}

/// The front's deviation from a reference curve, in the reference's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrontDeviation {
    /// RMS of $Z - Z_{ref}$ at the reference times inside the run.
    pub rms: f64,
    /// Largest $|Z - Z_{ref}|$.
    pub max: f64,
    /// Reference points compared.
    pub points: usize,
}

/// $X$ of the recorded front `(t, X)` at time `t` (linear between steps), `None` outside.
fn front_at(history: &[(f64, f64)], t: f64) -> Option<f64> {
    let i = history
        .windows(2)
        .position(|w| w[0].0 <= t && t <= w[1].0)?;
    let ((t0, x0), (t1, x1)) = (history[i], history[i + 1]);
    Some(if t1 > t0 {
        x0 + (x1 - x0) * (t - t0) / (t1 - t0)
    } else {
        x1
    })
}

/// RMS and largest $|Z(T - \Delta T) - Z_{ref}(T)|$ of the recorded front at the reference
/// times (those inside the run); `None` without any.
pub fn front_deviation(
    history: &[(f64, f64)],
    front: &FrontSection,
    shift: f64,
) -> Option<FrontDeviation> {
    let (ls, ts) = (
        front.length_scale.unwrap_or(1.0),
        front.time_scale.unwrap_or(1.0),
    );
    let (mut sum2, mut worst, mut n) = (0.0, 0.0f64, 0usize);
    for (&tr, &zr) in front.reference_time.iter().zip(&front.reference_position) {
        let Some(x) = front_at(history, (tr - shift) * ts) else {
            continue;
        };
        let d = x / ls - zr;
        sum2 += d * d;
        worst = worst.max(d.abs());
        n += 1;
    }
    (n > 0).then(|| FrontDeviation {
        rms: (sum2 / n as f64).sqrt(),
        max: worst,
        points: n,
    })
}

/// The shift $\Delta T\in[-1, 1]$ (steps of $10^{-3}$) that minimises the RMS deviation over
/// the reference points the unshifted curve covers, and the deviation with it.
pub fn best_time_shift(
    history: &[(f64, f64)],
    front: &FrontSection,
) -> Option<(f64, FrontDeviation)> {
    let all = front_deviation(history, front, 0.0)?.points;
    (-1000..=1000)
        .map(|k| f64::from(k) * 1e-3)
        .filter_map(|s| {
            front_deviation(history, front, s)
                .filter(|d| d.points == all)
                .map(|d| (s, d))
        })
        .min_by(|a, b| a.1.rms.total_cmp(&b.1.rms))
}

/// Runs a free-surface flow case.
pub fn run(case: &Case, comm: &SimpleCommunicator, opts: &RunOptions) -> Result<Summary, SimError> {
    let rank = comm.rank();
    let settings = case
        .flow
        .clone()
        .ok_or_else(|| SimError::Input("no [flow] section".into()))?;
    let fs_settings = case
        .free_surface
        .as_ref()
        .ok_or_else(|| SimError::Input("no [free_surface] section".into()))?;
    let (mesh, quality, mut timers, started) = crate::simulation::start_run(case, comm)?;
    crate::simulation::configure_flow_solvers(case)?;
    let (mut flow, mut fs) = {
        let _t = timers.scope("setup");
        let flow = Flow::new(&mesh, case)?;
        let fs = FreeSurface::new(&mesh, case, &flow)?;
        (flow, fs)
    };
    let v0 = liquid_volume(&mesh, &fs.alpha.values);
    if v0 <= 0.0 {
        return Err(SimError::Input(format!(
            "{}: free_surface.initial puts no liquid in the mesh",
            case.path.display()
        )));
    }
    {
        // The first step's old density and the pressure's hydrostatic part (the mass
        // flux is replaced by the first step's).
        let phi = flow.phi.clone();
        let liquid: Vec<f64> = (0..mesh.n_faces()).map(|_| 0.0).collect();
        fs.update_mixture(&mesh, &mut flow, &phi, &liquid);
    }
    crate::log0!(
        rank,
        "meniscus: free-surface flow on {} cells, {} rank(s); liquid volume {v0:.6e} m3, density ratio {}",
        mesh.n_global,
        mesh.size(),
        fs.phases.rho_l / fs.phases.rho_g
    );

    let (out, mut writer) = crate::simulation::open_output(case, opts, &mesh, comm)?;
    let write = |w: &mut Option<XdmfWriter>,
                 flow: &Flow,
                 fs: &FreeSurface,
                 t: f64|
     -> Result<(), SimError> {
        if let Some(w) = w.as_mut() {
            let u = flow.u.values[..mesh.n_owned].to_vec();
            let p = flow.pressure(&mesh);
            let mut scalars: Vec<(&str, &[f64])> = vec![
                ("alpha", fs.alpha.owned(&mesh)),
                ("p", &p),
                ("p_rgh", flow.p.owned(&mesh)),
            ];
            // Curvature where defined, 0 elsewhere (ParaView has no use for NaN).
            let kappa: Vec<f64> = fs.tension.as_ref().map_or(Vec::new(), |st| {
                (0..mesh.n_owned)
                    .map(|c| {
                        st.kappa
                            .get(c)
                            .copied()
                            .filter(|k| k.is_finite())
                            .unwrap_or(0.0)
                    })
                    .collect()
            });
            if fs.tension.is_some() {
                scalars.push(("kappa", &kappa));
            }
            w.write(t, &scalars, &[("U", &u)])?;
        }
        Ok(())
    };
    write(&mut writer, &flow, &fs, 0.0)?;
    let mut last_written = 0.0;

    let interval = settings.write_interval.unwrap_or(settings.end_time);
    let mut next_write = interval.min(settings.end_time);
    let (mut t, mut dt) = (0.0f64, settings.dt);
    let (mut max_co, mut max_cont, mut max_change) = (0.0f64, 0.0f64, 0.0f64);
    let (mut amin, mut amax) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut p_its, mut p_solves) = (0i64, 0usize);
    let capillary = fs.capillary_limit(&mesh, fs_settings.capillary_dt_factor);
    if let Some(cap) = &capillary {
        flow.set_velocity_floor(cap.dx / cap.dt_sigma);
        crate::log0!(
            rank,
            "meniscus: capillary time step {:.3e} s = C_dt {} x min(Eq. 47 {:.3e}, Eq. 48 {:.3e})",
            cap.dt(),
            cap.factor,
            cap.dt_sigma,
            cap.dt_c
        );
        if settings.max_courant.is_none() && settings.dt > cap.dt() {
            crate::log0!(
                rank,
                "meniscus: warning: time.dt = {:.3e} s exceeds the capillary limit {:.3e} s \
                 (Eq. 49: C_dt = {} x min(Eq. 47 dt_sigma = {:.3e} s, Eq. 48 dt_c = {:.3e} s)); \
                 capillary waves may grow",
                settings.dt,
                cap.dt(),
                cap.factor,
                cap.dt_sigma,
                cap.dt_c
            );
        }
    }
    let mut capillary_history: Vec<(f64, f64)> = Vec::new();
    let mut energy_history: Vec<(f64, f64)> = vec![(0.0, flow.kinetic_energy(&mesh))];
    let sessile = fs_settings.sessile.clone();
    let mut sessile_history: Vec<[f64; 3]> = Vec::new();
    let mut measure_sessile = |t: f64, fs: &FreeSurface| {
        if let (Some(se), Some(st)) = (&sessile, &fs.tension) {
            let shape = se.measure(&mesh, &fs.alpha, &st.curvature);
            sessile_history.push([t, shape.height, shape.radius]);
            Some(shape)
        } else {
            None
        }
    };
    measure_sessile(0.0, &fs);
    let bubble = fs_settings
        .bubble
        .as_ref()
        .map(|_| super::bubble::BubbleProbe::new(&mesh, Vec3::from(settings.gravity)));
    let mut bubble_history: Vec<(f64, super::bubble::BubbleSample)> = Vec::new();
    if let Some(b) = &bubble {
        bubble_history.push((0.0, b.measure(&mesh, &fs.alpha, &flow.u.values)));
    }
    let front = fs_settings.front.clone();
    let mut history: Vec<(f64, f64)> = Vec::new();
    if let Some(fr) = &front {
        history.push((0.0, front_position(&mesh, &fs.alpha.values, fr)));
    }
    let mut last_good = (
        flow.u.values.clone(),
        flow.p.values.clone(),
        fs.alpha.values.clone(),
    );
    let loop_start = Instant::now();
    let mut last_log = Instant::now();
    while t < settings.end_time * (1.0 - 1e-12) {
        let step = crate::step::choose_dt_capillary(
            &flow,
            &mesh,
            &settings,
            dt,
            next_write - t,
            capillary.as_ref(),
        );
        let result =
            crate::step::advance_free_surface(&mut flow, &mut fs, &mesh, step.dt, &mut timers)
                .and_then(|(r, a)| {
                    if r.continuity > settings.max_continuity_error {
                        let (cell, element_tag, centre) = flow.worst_divergence(&mesh);
                        return Err(SimError::Constraint {
                            step: flow.steps(),
                            time: t + step.dt,
                            constraint: "continuity error".into(),
                            value: r.continuity,
                            limit: settings.max_continuity_error,
                            cell,
                            element_tag,
                            centre,
                        });
                    }
                    check_alpha(&mesh, &fs.alpha, &a, flow.steps())?;
                    Ok((r, a))
                });
        let (report, adv) = match result {
            Ok(r) => r,
            Err(e) => {
                flow.u.values = last_good.0;
                flow.p.values = last_good.1;
                fs.alpha.values = last_good.2;
                if t > last_written {
                    let _ = write(&mut writer, &flow, &fs, t);
                }
                crate::log0!(
                    rank,
                    "meniscus: run stopped; the last good fields (t = {t:.6e}) are in {}",
                    out.display()
                );
                return Err(e);
            }
        };
        t += step.dt;
        if settings.max_courant.is_some() {
            dt = step.target;
        }
        max_co = max_co.max(report.courant.max(adv.courant));
        max_cont = max_cont.max(report.continuity);
        amin = amin.min(adv.min);
        amax = amax.max(adv.max);
        let change = (adv.volume_after - adv.volume_before + adv.boundary_outflow).abs() / v0;
        max_change = max_change.max(change);
        p_its += report.p_iterations as i64;
        p_solves += report.p_solves;
        if let Some(fr) = &front {
            history.push((t, front_position(&mesh, &fs.alpha.values, fr)));
        }
        if let Some(st) = &fs.tension {
            capillary_history.push((t, fs.phases.mu_l * max_speed(&mesh, &flow) / st.sigma));
        }
        if fs_settings.oscillation.is_some() {
            energy_history.push((t, flow.kinetic_energy(&mesh)));
        }
        if flow.steps() % SESSILE_EVERY == 0 {
            measure_sessile(t, &fs);
        }
        if let Some(b) = &bubble {
            bubble_history.push((t, b.measure(&mesh, &fs.alpha, &flow.u.values)));
        }
        if opts.progress
            && (last_log.elapsed().as_secs_f64() > 2.0 || t >= settings.end_time * (1.0 - 1e-12))
        {
            crate::log0!(
                rank,
                "step {:>6}  t = {t:.5e}  dt = {:.3e} ({})  Co = {:.3}  continuity = {:.2e}  alpha in [{:.2e}, 1 + {:.2e}]  volume change {:.1e}  its p {}",
                flow.steps(),
                step.dt,
                step.why.name(),
                report.courant,
                report.continuity,
                adv.min,
                adv.max - 1.0,
                change,
                report.p_iterations
            );
            last_log = Instant::now();
        }
        if t >= next_write * (1.0 - 1e-12) {
            let _t = timers.scope("output");
            write(&mut writer, &flow, &fs, t)?;
            last_written = t;
            next_write = (next_write + interval).min(settings.end_time);
        }
        last_good.0.clone_from(&flow.u.values);
        last_good.1.clone_from(&flow.p.values);
        last_good.2.clone_from(&fs.alpha.values);
    }
    let loop_s = loop_start.elapsed().as_secs_f64();
    let steps = flow.steps();

    let mut metrics = crate::simulation::time_loop_metrics(&mesh, steps, t, loop_s, max_co);
    metrics.insert("max_continuity_error".to_string(), max_cont);
    metrics.insert("liquid_volume".to_string(), v0);
    metrics.insert("volume_change_per_step".to_string(), max_change);
    metrics.insert("alpha_min".to_string(), amin);
    metrics.insert("alpha_max".to_string(), amax);
    metrics.insert("kinetic_energy".to_string(), flow.kinetic_energy(&mesh));
    metrics.insert(
        "p_iterations_per_solve".to_string(),
        p_its as f64 / p_solves.max(1) as f64,
    );
    metrics.insert(
        "h".to_string(),
        (quality.volume / mesh.n_global as f64).cbrt(),
    );
    metrics.insert("dt".to_string(), settings.dt);
    metrics.insert("max_velocity".to_string(), max_speed(&mesh, &flow));
    if let (Some(st), Some(cap)) = (&fs.tension, &capillary) {
        metrics.insert("capillary_dt".to_string(), cap.dt());
        let ca_end = capillary_history.last().map_or(0.0, |h| h.1);
        let ca_max = capillary_history.iter().map(|h| h.1).fold(0.0, f64::max);
        metrics.insert("capillary_number".to_string(), ca_end);
        metrics.insert("capillary_number_max".to_string(), ca_max);
        let (jump, k_mean, k_err) = laplace_check(
            &mesh,
            &flow,
            &fs.alpha,
            &st.kappa,
            fs_settings.exact_curvature,
        );
        metrics.insert("pressure_jump".to_string(), jump);
        metrics.insert("mean_curvature".to_string(), k_mean);
        if let Some(k) = fs_settings.exact_curvature {
            // A static interface: any velocity is an error; its largest over the run, as
            // a capillary number, joins the study's error table.
            metrics.insert("spurious_capillary_error".to_string(), ca_max);
            metrics.insert("curvature_error".to_string(), k_err);
            metrics.insert(
                "pressure_jump_error".to_string(),
                (jump - st.sigma * k).abs() / (st.sigma * k).abs(),
            );
        }
        if rank == 0 {
            write_series(
                &out.join("capillary.csv"),
                "# spurious currents: Ca = mu_l max|u| / sigma\nt,Ca",
                &capillary_history,
            )?;
        }
    }
    if let Some(shape) = measure_sessile(t, &fs) {
        let se = fs_settings.sessile.as_ref().expect("measured");
        if rank == 0 {
            write_csv(
                &out.join("sessile.csv"),
                "# sessile drop: cap height H and contact radius r (half-width in a slab) [m]\nt,H,r",
                &sessile_history,
            )?;
        }
        let eh = (shape.height - shape.height_exact).abs() / shape.height_exact;
        let er = (shape.radius - shape.radius_exact).abs() / shape.radius_exact;
        metrics.insert("sessile_height".to_string(), shape.height);
        metrics.insert("sessile_radius".to_string(), shape.radius);
        metrics.insert("sessile_height_exact".to_string(), shape.height_exact);
        metrics.insert("sessile_radius_exact".to_string(), shape.radius_exact);
        metrics.insert("sessile_height_error".to_string(), eh);
        metrics.insert("sessile_radius_error".to_string(), er);
        metrics.insert(
            "sessile_pass".to_string(),
            f64::from(u8::from(eh <= se.tolerance && er <= se.tolerance)),
        );
    }
    if let Some(reference) = &fs_settings.bubble {
        bubble_metrics(&mut metrics, &bubble_history, reference);
        if rank == 0 {
            let rows: Vec<[f64; 4]> = bubble_history
                .iter()
                .map(|(t, s)| [*t, s.centroid, s.velocity, s.circularity])
                .collect();
            write_csv(
                &out.join("bubble.csv"),
                "# rising bubble (Hysing et al. 2009): centroid y_c [m] and mean velocity U_c [m/s] along -g, circularity\nt,y_c,U_c,circularity",
                &rows,
            )?;
        }
    }
    if let Some(osc) = &fs_settings.oscillation {
        if rank == 0 {
            write_series(
                &out.join("energy.csv"),
                "# kinetic energy of the oscillation [J]\nt,KE",
                &energy_history,
            )?;
        }
        if let Some((omega, minima, growth)) = oscillation_frequency(&energy_history) {
            let err = (omega - osc.frequency).abs() / osc.frequency;
            metrics.insert("oscillation_frequency".to_string(), omega);
            metrics.insert("oscillation_frequency_error".to_string(), err);
            metrics.insert("oscillation_minima".to_string(), minima as f64);
            metrics.insert("oscillation_energy_ratio".to_string(), growth);
            if let Some(tol) = osc.tolerance {
                metrics.insert(
                    "oscillation_pass".to_string(),
                    f64::from(u8::from(err <= tol && growth <= 1.0)),
                );
            }
        }
    }
    if let Some(fr) = &front {
        let last = history.last().map_or(f64::NAN, |h| h.1);
        metrics.insert(
            "front_position".to_string(),
            last / fr.length_scale.unwrap_or(1.0),
        );
        if let Some(d) = front_deviation(&history, fr, 0.0) {
            metrics.insert("front_rms_error".to_string(), d.rms);
            metrics.insert("front_max_error".to_string(), d.max);
            metrics.insert("front_points".to_string(), d.points as f64);
            let mut judged = d.rms;
            if fr.fit_time_shift {
                if let Some((shift, ds)) = best_time_shift(&history, fr) {
                    metrics.insert("front_time_shift".to_string(), shift);
                    metrics.insert("front_shifted_rms_error".to_string(), ds.rms);
                    metrics.insert("front_shifted_max_error".to_string(), ds.max);
                    judged = ds.rms;
                }
            }
            if let Some(tol) = fr.tolerance {
                metrics.insert("front_pass".to_string(), f64::from(u8::from(judged <= tol)));
            }
        }
        if rank == 0 {
            write_front(&out, &history, fr)?;
        }
    }
    let solvers = BTreeMap::from([
        ("U".to_string(), crate::simulation::solver_name("U_")),
        ("p".to_string(), crate::simulation::solver_name("p_")),
    ]);
    let summary =
        crate::simulation::summarise(case, &mesh, started, metrics, &timers, solvers, &quality);
    drop(writer);
    crate::simulation::write_summary(&summary, &out, rank)?;
    Ok(summary)
}

/// The rising bubble's benchmark quantities and, where the case gives references, their
/// errors: relative for the extreme velocity and circularity and the final centroid,
/// absolute for the extremes' times, RMS over the reference curves' points (absolute,
/// in their units).
fn bubble_metrics(
    metrics: &mut BTreeMap<String, f64>,
    history: &[(f64, super::bubble::BubbleSample)],
    reference: &super::bubble::BubbleReference,
) {
    use super::bubble::{curve_rms, summarise};
    let s = summarise(history);
    let mut put = |k: &str, v: f64| {
        metrics.insert(format!("bubble_{k}"), v);
    };
    put("velocity_max", s.max_velocity.0);
    put("velocity_max_time", s.max_velocity.1);
    put("centroid_final", s.final_centroid);
    if s.min_circularity.0.is_finite() {
        put("circularity_min", s.min_circularity.0);
        put("circularity_min_time", s.min_circularity.1);
    }
    let relative = |ours: f64, theirs: f64| (ours - theirs).abs() / theirs.abs();
    if let Some((v, tv)) = reference.max_velocity {
        let err = relative(s.max_velocity.0, v);
        put("velocity_max_error", err);
        put("pass", f64::from(u8::from(err <= reference.tolerance)));
        if let Some(tv) = tv {
            put("velocity_max_time_error", (s.max_velocity.1 - tv).abs());
        }
    }
    if let (Some((c, tc)), true) = (reference.min_circularity, s.min_circularity.0.is_finite()) {
        put("circularity_min_error", relative(s.min_circularity.0, c));
        if let Some(tc) = tc {
            put(
                "circularity_min_time_error",
                (s.min_circularity.1 - tc).abs(),
            );
        }
    }
    if let Some(y) = reference.final_centroid {
        put("centroid_final_error", relative(s.final_centroid, y));
    }
    if let Some(e) = curve_rms(history, |b| b.velocity, &reference.velocity_curve) {
        put("velocity_curve_error", e);
    }
    if let Some(e) = curve_rms(history, |b| b.centroid, &reference.centroid_curve) {
        put("centroid_curve_error", e);
    }
}

/// The angular frequency $\omega = \pi/\overline{\Delta t}$ of an oscillation from the
/// minima of its kinetic energy `(t, E)`, their count, and the last maximum over the
/// first. Extrema are taken with hysteresis, so that noise on the energy does not count:
/// a maximum once $E$ has fallen below a quarter of the largest value since the last
/// minimum, a minimum once it has risen above four times the smallest since the last
/// maximum; each minimum is refined by the parabola through the sample and its
/// neighbours. The spacing is from $t = 0$ when there is only one. `None` without one.
pub fn oscillation_frequency(energy: &[(f64, f64)]) -> Option<(f64, usize, f64)> {
    let vertex = |i: usize| -> f64 {
        if i == 0 || i + 1 >= energy.len() {
            return energy[i].0;
        }
        let ((t0, e0), (t1, e1), (t2, e2)) = (energy[i - 1], energy[i], energy[i + 1]);
        let (d0, d2) = (t0 - t1, t2 - t1);
        let denom = d0 * d2 * (d0 - d2);
        if denom == 0.0 {
            return t1;
        }
        let a = ((e0 - e1) * d2 - (e2 - e1) * d0) / denom;
        let b = ((e2 - e1) * d0 * d0 - (e0 - e1) * d2 * d2) / denom;
        if a > 0.0 {
            (t1 - b / (2.0 * a)).clamp(t0, t2)
        } else {
            t1
        }
    };
    let (mut minima, mut maxima) = (Vec::new(), Vec::new());
    // Rising from the initial rest: look for a maximum first.
    let mut rising = true;
    let mut extreme = 0usize;
    for (i, &(_, e)) in energy.iter().enumerate() {
        if rising {
            if e > energy[extreme].1 {
                extreme = i;
            } else if e < 0.25 * energy[extreme].1 {
                maxima.push(energy[extreme].1);
                rising = false;
                extreme = i;
            }
        } else if e < energy[extreme].1 {
            extreme = i;
        } else if e > 4.0 * energy[extreme].1 {
            minima.push(vertex(extreme));
            rising = true;
            extreme = i;
        }
    }
    // A last minimum the run ends shortly after.
    if !rising && extreme + 1 < energy.len() && energy[extreme + 1].1 > energy[extreme].1 {
        minima.push(vertex(extreme));
    }
    let first = *minima.first()?;
    let spacing = if minima.len() > 1 {
        (minima[minima.len() - 1] - first) / (minima.len() - 1) as f64
    } else {
        first
    };
    let growth = match (maxima.first(), maxima.last()) {
        (Some(a), Some(b)) if *a > 0.0 => b / a,
        _ => f64::NAN,
    };
    Some((std::f64::consts::PI / spacing, minima.len(), growth))
}

/// Largest $|\mathbf u_P|$ over all ranks [m/s].
fn max_speed(mesh: &Mesh, flow: &Flow) -> f64 {
    mesh.max(
        flow.u.values[..mesh.n_owned]
            .iter()
            .map(|u| u.norm())
            .fold(0.0, f64::max),
    )
}

/// The static-interface figures: the pressure jump (volume means of $p$ over the cells
/// with $\alpha > 0.99$ and with $\alpha < 0.01$), the mean curvature of the cut cells
/// (volume-weighted), and its RMS deviation from `exact` relative to it (NaN without).
fn laplace_check(
    mesh: &Mesh,
    flow: &Flow,
    alpha: &ScalarField,
    kappa: &[f64],
    exact: Option<f64>,
) -> (f64, f64, f64) {
    let p = flow.pressure(mesh);
    let (mut pin, mut vin, mut pout, mut vout) = (0.0, 0.0, 0.0, 0.0);
    let (mut ks, mut kv, mut e2) = (0.0, 0.0, 0.0);
    for c in 0..mesh.n_owned {
        let (a, v) = (alpha.values[c], mesh.cell_volume[c]);
        if a > 0.99 {
            pin += p[c] * v;
            vin += v;
        } else if a < 0.01 {
            pout += p[c] * v;
            vout += v;
        }
        let cut = a > super::curvature::CUT_EPSILON && a < 1.0 - super::curvature::CUT_EPSILON;
        if cut && kappa.get(c).is_some_and(|k| k.is_finite()) {
            ks += kappa[c] * v;
            kv += v;
            if let Some(k) = exact {
                e2 += (kappa[c] - k).powi(2) * v;
            }
        }
    }
    let jump = mesh.sum(pin) / mesh.sum(vin) - mesh.sum(pout) / mesh.sum(vout);
    let kv = mesh.sum(kv);
    let mean = mesh.sum(ks) / kv;
    let err = exact.map_or(f64::NAN, |k| (mesh.sum(e2) / kv).sqrt() / k.abs());
    (jump, mean, err)
}

/// `front.csv`: t [s], X [m], and the scaled T, Z.
fn write_front(
    out: &std::path::Path,
    history: &[(f64, f64)],
    fr: &FrontSection,
) -> Result<(), SimError> {
    let (ls, ts) = (fr.length_scale.unwrap_or(1.0), fr.time_scale.unwrap_or(1.0));
    let rows: Vec<[f64; 4]> = history
        .iter()
        .map(|&(t, x)| [t, x, t / ts, x / ls])
        .collect();
    write_csv(
        &out.join("front.csv"),
        "# liquid front (cell centres with alpha >= 0.5)\nt,X,T,Z",
        &rows,
    )
}

/// A two-column time series as CSV under `header` (comment and column lines).
fn write_series(path: &std::path::Path, header: &str, rows: &[(f64, f64)]) -> Result<(), SimError> {
    let rows: Vec<[f64; 2]> = rows.iter().map(|&(a, b)| [a, b]).collect();
    write_csv(path, header, &rows)
}

/// Rows of numbers as CSV (`%.6e`) under `header`.
fn write_csv<const N: usize>(
    path: &std::path::Path,
    header: &str,
    rows: &[[f64; N]],
) -> Result<(), SimError> {
    let mut text = format!("{header}\n");
    for row in rows {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.6e}")).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    std::fs::write(path, text).map_err(|source| SimError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// A non-finite $\alpha$ stops the run naming the cell.
fn check_alpha(
    mesh: &Mesh,
    alpha: &ScalarField,
    a: &AdvectionReport,
    step: usize,
) -> Result<(), SimError> {
    if a.min.is_finite() && a.max.is_finite() {
        return Ok(());
    }
    let bad = (0..mesh.n_owned)
        .find(|&c| !alpha.values[c].is_finite())
        .unwrap_or(0);
    Err(SimError::NonFinite {
        stage: format!("free-surface advection, step {step}"),
        field: "alpha".into(),
        cell: mesh.global_id(bad),
        element_tag: mesh.element_tag.get(bad).copied().unwrap_or(0),
        centre: mesh.cell_centre[bad],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(t: Vec<f64>, z: Vec<f64>) -> FrontSection {
        FrontSection {
            direction: [1.0, 0.0, 0.0],
            origin: [0.0; 3],
            length_scale: Some(2.0),
            time_scale: Some(0.5),
            reference_time: t,
            reference_position: z,
            fit_time_shift: true,
            tolerance: None,
        }
    }

    /// E = 1 - cos(2 w t) sampled unevenly: w recovered to 1e-4, three minima, energy
    /// ratio 1; a decaying E(t) e^{-t} gives a ratio below 1.
    #[test]
    fn oscillation_frequency_from_energy_minima() {
        let w = 77.42;
        let samples = |decay: f64| -> Vec<(f64, f64)> {
            (0..=1000)
                .map(|k| {
                    let t = 0.13 * (f64::from(k) / 1000.0).powf(1.1);
                    (t, (1.0 - (2.0 * w * t).cos()) * (-decay * t).exp())
                })
                .collect()
        };
        let (omega, n, ratio) = oscillation_frequency(&samples(0.0)).unwrap();
        assert!((omega / w - 1.0).abs() < 1e-4, "{omega}");
        assert_eq!(n, 3);
        assert!((ratio - 1.0).abs() < 1e-3, "{ratio}");
        let (_, _, ratio) = oscillation_frequency(&samples(10.0)).unwrap();
        assert!(ratio < 0.5, "{ratio}");
        assert!(oscillation_frequency(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]).is_none());
    }

    /// A front X = 2 (1 + T) (scales 2 m, 0.5 s) against a reference that lags it by
    /// 0.2 in T: raw RMS 0.2, the fitted shift 0.2 and nothing left after it; points
    /// outside the run are left out.
    #[test]
    fn the_fitted_time_shift_recovers_a_lag() {
        let history: Vec<(f64, f64)> = (0..=300)
            .map(|k| {
                let t = f64::from(k) * 0.01 * 0.5;
                (t, 2.0 * (1.0 + t / 0.5))
            })
            .collect();
        let t = vec![0.5, 1.0, 1.5, 2.0, 2.5, 9.0];
        let z: Vec<f64> = t.iter().map(|&x: &f64| 1.0 + (x - 0.2)).collect();
        let fr = section(t, z);
        let raw = front_deviation(&history, &fr, 0.0).unwrap();
        assert_eq!(raw.points, 5);
        assert!((raw.rms - 0.2).abs() < 1e-12 && (raw.max - 0.2).abs() < 1e-12);
        let (shift, after) = best_time_shift(&history, &fr).unwrap();
        assert!((shift - 0.2).abs() < 1e-9, "shift {shift}");
        assert!(after.rms < 1e-9, "{after:?}");
        // No reference point inside the run: nothing to report.
        assert!(front_deviation(&history, &section(vec![9.0], vec![1.0]), 0.0).is_none());
    }
}
