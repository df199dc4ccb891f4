//! The DEM engine: particle set, forces and velocity-Verlet integration (paper Eqs. 5–6).
//!
//! One step of length $\Delta t$ (velocity Verlet, second order, symplectic without
//! damping; the same splitting as LIGGGHTS' `nve/sphere`):
//! $$ \mathbf v^{n+1/2} = \mathbf v^n + \tfrac{\Delta t}{2m}\mathbf F^n,\quad
//!    \mathbf x^{n+1} = \mathbf x^n + \Delta t\,\mathbf v^{n+1/2},\quad
//!    \mathbf F^{n+1} = \mathbf F(\mathbf x^{n+1}, \mathbf v^{n+1/2}),\quad
//!    \mathbf v^{n+1} = \mathbf v^{n+1/2} + \tfrac{\Delta t}{2m}\mathbf F^{n+1}, $$
//! and the same for $\boldsymbol\omega$ with $I = \tfrac25 mR^2$ (spheres: no gyroscopic
//! term). Velocity-dependent forces (damping, tangential springs) see, by default, the
//! predicted velocity $\mathbf v^{n+1/2} + \tfrac{\Delta t}{2m}\mathbf F^n$ (Groot &
//! Warren 1997's modified velocity Verlet with λ = 1/2) instead of $\mathbf v^{n+1/2}$
//! (LIGGGHTS' `nve/sphere`): at 100 steps per contact it halves the restitution error of
//! a strongly damped impact (e = 0.1: 0.8 % instead of 1.7 %; `meniscus validate
//! restitution`). Without dissipation both are the same symplectic scheme.
//!
//! Forces per particle: contacts with particles and walls ([`super::contact`]), van der
//! Waals if the case has it, gravity, buoyancy $-\rho_f V\mathbf g$ from a given fluid
//! density (until the coupling replaces it), and an external force and torque
//! ([`ParticleSet::f_ext`], [`ParticleSet::t_ext`]) that the CFD coupling and the
//! capillary model set and that stay fixed over the DEM sub-steps of one CFD step
//! (Eq. 50).
//!
//! Neighbours: linked cells of edge ≥ $2R_{max}$ + interaction range + skin, a half
//! Verlet list rebuilt when a particle has moved more than half the skin; at each
//! rebuild the particles are sorted by cell (memory locality) and positions are wrapped
//! into periodic directions, so the periodic image of each pair is fixed between
//! rebuilds. Cost per step O(N).
//!
//! **Parallelism.** The particle set is replicated: every MPI rank holds and advances all
//! particles with the same arithmetic in the same order, so 1 and 2 ranks give bitwise
//! identical particles, and only rank 0 writes them. The DEM therefore does not speed up
//! with ranks and holds all particles on each rank (about 0.5 kB per particle with its
//! lists); resolved CFD–DEM, where each particle spans many cells, is limited by the
//! flow long before that (10⁵ particles per rank remain cheap). A distributed DEM
//! (domain decomposition with ghost particles) is future work.

use super::contact::hertz_mindlin::hertz_mindlin;
use super::contact::lubrication::Lubrication;
use super::contact::van_der_waals::VanDerWaals;
use super::contact::ContactGeometry;
use super::material::{Material, PairLaw, PairProps};
use super::mesh_wall::WallPoint;
use super::walls::Wall;
use super::Vec3;

/// Why the DEM cannot go on. Names the particle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemError {
    /// A position or velocity became NaN or infinite.
    #[error("DEM step {step} (t = {time:.6e} s): particle {id} has a non-finite {what} (position {position:?})")]
    NonFinite {
        /// Step.
        step: u64,
        /// Time.
        time: f64,
        /// Particle id.
        id: u64,
        /// `position`, `velocity`, `angular velocity`.
        what: &'static str,
        /// Last position.
        position: [f64; 3],
    },
    /// A particle left the domain through a non-periodic side.
    #[error("DEM step {step} (t = {time:.6e} s): particle {id} left the domain at {position:?} (box {lo:?} to {hi:?}); a wall is missing or the step is too large")]
    Escaped {
        /// Step.
        step: u64,
        /// Time.
        time: f64,
        /// Particle id.
        id: u64,
        /// Its position.
        position: [f64; 3],
        /// Box.
        lo: [f64; 3],
        /// Box.
        hi: [f64; 3],
    },
    /// Overlap beyond the allowed fraction of the radius: the step is too large for the
    /// stiffness and speeds.
    #[error("DEM step {step} (t = {time:.6e} s): overlap {overlap:.3e} m = {ratio:.3} R between particle {id} and {other} exceeds max_overlap = {limit} R; reduce dt (Rayleigh dt = {rayleigh_dt:.3e} s)")]
    Overlap {
        /// Step.
        step: u64,
        /// Time.
        time: f64,
        /// Particle id.
        id: u64,
        /// Other particle id or wall name.
        other: String,
        /// Overlap [m].
        overlap: f64,
        /// Overlap / smaller radius.
        ratio: f64,
        /// Limit.
        limit: f64,
        /// Rayleigh time step.
        rayleigh_dt: f64,
    },
}

/// The particles, as arrays (structure of arrays), in storage order. Storage order
/// changes at neighbour-list rebuilds; `id` is the particle's permanent number.
#[derive(Debug, Clone, Default)]
pub struct ParticleSet {
    /// Permanent id.
    pub id: Vec<u64>,
    /// Material index.
    pub material: Vec<u32>,
    /// Radius [m].
    pub radius: Vec<f64>,
    /// Mass [kg].
    pub mass: Vec<f64>,
    /// Moment of inertia $\tfrac25mR^2$ [kg m²].
    pub inertia: Vec<f64>,
    /// Position [m].
    pub x: Vec<Vec3>,
    /// Velocity [m/s].
    pub v: Vec<Vec3>,
    /// Angular velocity [1/s].
    pub w: Vec<Vec3>,
    /// Total force of the last evaluation [N].
    pub f: Vec<Vec3>,
    /// Total torque of the last evaluation [N m].
    pub t: Vec<Vec3>,
    /// External force (coupling, capillary), held over sub-steps [N].
    pub f_ext: Vec<Vec3>,
    /// External torque [N m].
    pub t_ext: Vec<Vec3>,
    /// Prescribed motion: the velocities are kept, forces only recorded.
    pub prescribed: Vec<bool>,
    /// Virtual mass $m_v$ [kg] of the coupled run's added-mass stabilisation (see
    /// [`Dem::set_virtual_mass`]); zero otherwise.
    pub virtual_mass: Vec<f64>,
    /// Virtual moment of inertia $I_v$ [kg m²]; zero otherwise.
    pub virtual_inertia: Vec<f64>,
    /// Mean acceleration over the last coupling step, contacts included [m/s²] (the
    /// explicit side of the virtual-mass term).
    pub accel: Vec<Vec3>,
    /// Mean angular acceleration over the last coupling step [1/s²].
    pub alpha: Vec<Vec3>,
}

/// One particle to add.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewParticle {
    /// Position [m].
    pub x: Vec3,
    /// Velocity [m/s].
    pub v: Vec3,
    /// Angular velocity [1/s].
    pub w: Vec3,
    /// Radius [m].
    pub radius: f64,
    /// Material index.
    pub material: u32,
    /// Move with the given velocity regardless of forces.
    pub prescribed: bool,
}

impl ParticleSet {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// No particles.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    fn push(&mut self, id: u64, p: &NewParticle, density: f64) {
        let m = density * 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3);
        self.id.push(id);
        self.material.push(p.material);
        self.radius.push(p.radius);
        self.mass.push(m);
        self.inertia.push(0.4 * m * p.radius * p.radius);
        self.x.push(p.x);
        self.v.push(p.v);
        self.w.push(p.w);
        self.f.push(Vec3::zeros());
        self.t.push(Vec3::zeros());
        self.f_ext.push(Vec3::zeros());
        self.t_ext.push(Vec3::zeros());
        self.prescribed.push(p.prescribed);
        self.virtual_mass.push(0.0);
        self.virtual_inertia.push(0.0);
        self.accel.push(Vec3::zeros());
        self.alpha.push(Vec3::zeros());
    }

    fn permute(&mut self, order: &[u32]) {
        fn take<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            let new: Vec<T> = order.iter().map(|&k| v[k as usize]).collect();
            *v = new;
        }
        take(&mut self.id, order);
        take(&mut self.material, order);
        take(&mut self.radius, order);
        take(&mut self.mass, order);
        take(&mut self.inertia, order);
        take(&mut self.x, order);
        take(&mut self.v, order);
        take(&mut self.w, order);
        take(&mut self.f, order);
        take(&mut self.t, order);
        take(&mut self.f_ext, order);
        take(&mut self.t_ext, order);
        take(&mut self.prescribed, order);
        take(&mut self.virtual_mass, order);
        take(&mut self.virtual_inertia, order);
        take(&mut self.accel, order);
        take(&mut self.alpha, order);
    }
}

/// The simulation box: periodic directions and the bounds of the cell grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    /// Lower corner [m].
    pub lo: Vec3,
    /// Upper corner [m].
    pub hi: Vec3,
    /// Periodic axes (period `hi - lo`).
    pub periodic: [bool; 3],
}

/// Which translations and rotations are free (quasi-2D runs, paper section 4.2.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraint {
    /// Free translation axes.
    pub translate: [bool; 3],
    /// Free rotation axes.
    pub rotate: [bool; 3],
}

impl Constraint {
    /// No constraint.
    pub const FREE: Constraint = Constraint {
        translate: [true; 3],
        rotate: [true; 3],
    };

    /// Motion along the given axes only; rotation about the axes perpendicular to all
    /// of them' plane (two axes: the third; one axis: none; three: all).
    pub fn axes(free: [bool; 3]) -> Constraint {
        let n = free.iter().filter(|&&f| f).count();
        let rotate = match n {
            3 => [true; 3],
            2 => [!free[0], !free[1], !free[2]],
            _ => [false; 3],
        };
        Constraint {
            translate: free,
            rotate,
        }
    }

    fn is_free(&self) -> bool {
        *self == Constraint::FREE
    }

    #[inline]
    fn apply(mask: &[bool; 3], v: &mut Vec3) {
        for k in 0..3 {
            if !mask[k] {
                v[k] = 0.0;
            }
        }
    }
}

/// Everything that sets up a [`Dem`].
#[derive(Debug)]
pub struct DemSetup {
    /// Materials (particles and walls).
    pub materials: Vec<Material>,
    /// Pair laws, `laws[a * n + b]` for materials `a`, `b` (symmetric).
    pub laws: Vec<PairLaw>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Box and periodicity.
    pub domain: Domain,
    /// Gravity [m/s²].
    pub gravity: Vec3,
    /// Fluid density for buoyancy [kg/m³] (0: none).
    pub fluid_density: f64,
    /// Van der Waals attraction, if the case has it.
    pub van_der_waals: Option<VanDerWaals>,
    /// Free axes.
    pub constraint: Constraint,
    /// Time step [s].
    pub dt: f64,
    /// Verlet skin [m] (default: 0.1 of the largest radius if ≤ 0).
    pub skin: f64,
    /// Largest overlap tolerated, as a fraction of the smaller radius.
    pub max_overlap: f64,
    /// Evaluate velocity-dependent forces (damping, tangential springs) with the
    /// predicted end-of-step velocity (see the module doc).
    pub predict_velocity: bool,
}

#[derive(Debug, Clone, Copy, Default)]
struct WallSlot {
    normal: Vec3,
    xi: Vec3,
    active: bool,
}

const WALL_SLOTS: usize = 4;

/// The other side of a contact.
#[derive(Debug, Clone, Copy)]
enum Contact {
    Particle(u64),
    Wall(u32),
}

#[derive(Debug, Clone, Copy)]
struct WallPair {
    particle: u32,
    wall: u32,
    slots: [WallSlot; WALL_SLOTS],
}

/// Counters of the last force evaluation and the run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DemStats {
    /// Particle–particle contacts (overlap > 0).
    pub contacts: usize,
    /// Particle–wall contacts.
    pub wall_contacts: usize,
    /// Largest overlap / radius.
    pub max_overlap_ratio: f64,
    /// Neighbour-list rebuilds so far.
    pub rebuilds: u64,
    /// Pairs in the Verlet list.
    pub pairs: usize,
    /// Elastic energy stored in contacts [J].
    pub elastic_energy: f64,
}

/// The DEM engine.
#[derive(Debug)]
pub struct Dem {
    /// The particles.
    pub particles: ParticleSet,
    /// Materials.
    pub materials: Vec<Material>,
    props: Vec<PairProps>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Box.
    pub domain: Domain,
    /// Gravity [m/s²].
    pub gravity: Vec3,
    /// Fluid density for buoyancy [kg/m³].
    pub fluid_density: f64,
    /// Van der Waals model.
    pub van_der_waals: Option<VanDerWaals>,
    /// Lubrication correction (set by a coupled run; `None` otherwise).
    pub lubrication: Option<Lubrication>,
    /// Free axes.
    pub constraint: Constraint,
    /// Time step [s].
    pub dt: f64,
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Largest tolerated overlap / radius.
    pub max_overlap: f64,
    skin: f64,
    next_id: u64,
    // Verlet list (half): pairs (i < j) grouped by i.
    pair_i: Vec<u32>,
    pair_j: Vec<u32>,
    pair_shift: Vec<Vec3>,
    pair_xi: Vec<Vec3>,
    row_start: Vec<u32>,
    wall_pairs: Vec<WallPair>,
    x_build: Vec<Vec3>,
    need_rebuild: bool,
    scratch_points: Vec<WallPoint>,
    forces_valid: bool,
    /// Evaluate velocity-dependent forces with the predicted end-of-step velocity.
    pub predict_velocity: bool,
    v_save: Vec<Vec3>,
    w_save: Vec<Vec3>,
    /// Counters.
    pub stats: DemStats,
}

impl Dem {
    /// An engine without particles.
    pub fn new(setup: DemSetup) -> Dem {
        let n = setup.materials.len();
        let mut props = Vec::with_capacity(n * n);
        for a in 0..n {
            for b in 0..n {
                props.push(PairProps::new(
                    &setup.materials[a],
                    &setup.materials[b],
                    &setup.laws[a * n + b],
                ));
            }
        }
        Dem {
            particles: ParticleSet::default(),
            materials: setup.materials,
            props,
            walls: setup.walls,
            domain: setup.domain,
            gravity: setup.gravity,
            fluid_density: setup.fluid_density,
            van_der_waals: setup.van_der_waals,
            lubrication: None,
            constraint: setup.constraint,
            dt: setup.dt,
            time: 0.0,
            step: 0,
            max_overlap: setup.max_overlap,
            skin: setup.skin,
            next_id: 0,
            pair_i: Vec::new(),
            pair_j: Vec::new(),
            pair_shift: Vec::new(),
            pair_xi: Vec::new(),
            row_start: Vec::new(),
            wall_pairs: Vec::new(),
            x_build: Vec::new(),
            need_rebuild: true,
            scratch_points: Vec::new(),
            forces_valid: false,
            predict_velocity: setup.predict_velocity,
            v_save: Vec::new(),
            w_save: Vec::new(),
            stats: DemStats::default(),
        }
    }

    /// Pair properties of materials `a`, `b`.
    pub fn pair(&self, a: u32, b: u32) -> &PairProps {
        &self.props[a as usize * self.materials.len() + b as usize]
    }

    /// Adds particles (ids continue from the last one); returns the first new id.
    pub fn add(&mut self, new: &[NewParticle]) -> u64 {
        let first = self.next_id;
        for p in new {
            let rho = self.materials[p.material as usize].density;
            let mut q = *p;
            Constraint::apply(&self.constraint.translate, &mut q.v);
            Constraint::apply(&self.constraint.rotate, &mut q.w);
            self.particles.push(self.next_id, &q, rho);
            self.next_id += 1;
        }
        self.need_rebuild = true;
        self.forces_valid = false;
        first
    }

    /// Smallest Rayleigh time step over the particles (Eq. 46 without the safety
    /// factor) [s]; infinite without particles.
    pub fn rayleigh_time(&self) -> f64 {
        let mut t = f64::INFINITY;
        for k in 0..self.particles.len() {
            let m = &self.materials[self.particles.material[k] as usize];
            t = t.min(m.rayleigh_time(self.particles.radius[k]));
        }
        t
    }

    fn skin(&self) -> f64 {
        if self.skin > 0.0 {
            self.skin
        } else {
            0.1 * self.particles.radius.iter().cloned().fold(0.0, f64::max)
        }
    }

    /// Largest surface gap with a non-contact force.
    fn range(&self) -> f64 {
        let vdw = self.van_der_waals.map(|v| v.range).unwrap_or(0.0);
        vdw.max(self.lubrication.map(|l| l.cutoff).unwrap_or(0.0))
    }

    fn check_escaped(&self) -> Result<(), DemError> {
        let d = &self.domain;
        for k in 0..self.particles.len() {
            let x = self.particles.x[k];
            let r = self.particles.radius[k];
            for a in 0..3 {
                if !d.periodic[a] && (x[a] < d.lo[a] - r || x[a] > d.hi[a] + r) {
                    return Err(DemError::Escaped {
                        step: self.step,
                        time: self.time,
                        id: self.particles.id[k],
                        position: x.into(),
                        lo: d.lo.into(),
                        hi: d.hi.into(),
                    });
                }
            }
        }
        Ok(())
    }

    /// Rebuilds the neighbour lists: wraps periodic positions, sorts by cell, finds the
    /// pairs within reach + skin, carries the tangential springs over.
    fn rebuild(&mut self) -> Result<(), DemError> {
        self.check_escaped()?;
        let d = self.domain;
        let len = d.hi - d.lo;
        let n = self.particles.len();
        for x in self.particles.x.iter_mut() {
            for a in 0..3 {
                if d.periodic[a] {
                    x[a] = d.lo[a] + (x[a] - d.lo[a]).rem_euclid(len[a]);
                }
            }
        }
        let skin = self.skin();
        let range = self.range();
        let r_max = self.particles.radius.iter().cloned().fold(0.0, f64::max);
        let cutoff = 2.0 * r_max + range + skin;
        let mut dims = [1usize; 3];
        for a in 0..3 {
            dims[a] = ((len[a] / cutoff).floor() as usize).clamp(1, 1 << 10);
        }
        // Cap the grid at ~4 cells per particle (sparse sets in large boxes).
        while dims[0] * dims[1] * dims[2] > 4 * n.max(1) + 64 {
            for dm in dims.iter_mut() {
                *dm = (*dm).div_ceil(2).max(1);
            }
        }
        let csize = Vec3::new(
            len[0] / dims[0] as f64,
            len[1] / dims[1] as f64,
            len[2] / dims[2] as f64,
        );
        let cell_coord = |x: &Vec3| -> [usize; 3] {
            let mut c = [0usize; 3];
            for a in 0..3 {
                let f = ((x[a] - d.lo[a]) / csize[a]).floor();
                c[a] = (f.max(0.0) as usize).min(dims[a] - 1);
            }
            c
        };
        let ncells = dims[0] * dims[1] * dims[2];
        let lin = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        // Counting sort by cell: storage order follows the grid.
        let cells: Vec<usize> = self
            .particles
            .x
            .iter()
            .map(|x| lin(cell_coord(x)))
            .collect();
        let mut start = vec![0u32; ncells + 1];
        for &c in &cells {
            start[c + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; n];
        for (k, &c) in cells.iter().enumerate() {
            order[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        // Old springs by particle id, to carry over.
        let old: Vec<(u64, u64, Vec3)> = (0..self.pair_i.len())
            .filter(|&k| self.pair_xi[k] != Vec3::zeros())
            .map(|k| {
                let (i, j) = (self.pair_i[k] as usize, self.pair_j[k] as usize);
                (self.particles.id[i], self.particles.id[j], self.pair_xi[k])
            })
            .collect();
        let mut old_walls: Vec<(u64, u32, [WallSlot; WALL_SLOTS])> = self
            .wall_pairs
            .iter()
            .filter(|w| w.slots.iter().any(|s| s.active))
            .map(|w| (self.particles.id[w.particle as usize], w.wall, w.slots))
            .collect();
        old_walls.sort_unstable_by_key(|&(id, wall, _)| (id, wall));
        if order.iter().enumerate().any(|(k, &o)| o as usize != k) {
            self.particles.permute(&order);
        }
        let mut sorted_cells = vec![0usize; n];
        for c in 0..ncells {
            for k in start[c]..start[c + 1] {
                sorted_cells[k as usize] = c;
            }
        }
        // Neighbour cells of each cell (27 offsets, periodic wrap, duplicates removed).
        let offsets = |c: usize, out: &mut Vec<usize>| {
            out.clear();
            let cx = [
                c % dims[0],
                (c / dims[0]) % dims[1],
                c / (dims[0] * dims[1]),
            ];
            for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let mut q = [0usize; 3];
                        let mut ok = true;
                        for (a, o) in [dx, dy, dz].into_iter().enumerate() {
                            let v = cx[a] as i64 + o;
                            let m = dims[a] as i64;
                            if v < 0 || v >= m {
                                if d.periodic[a] {
                                    q[a] = v.rem_euclid(m) as usize;
                                } else {
                                    ok = false;
                                }
                            } else {
                                q[a] = v as usize;
                            }
                        }
                        if ok {
                            let l = lin(q);
                            if !out.contains(&l) {
                                out.push(l);
                            }
                        }
                    }
                }
            }
        };
        self.pair_i.clear();
        self.pair_j.clear();
        self.pair_shift.clear();
        self.row_start.clear();
        self.row_start.reserve(n + 1);
        let x = &self.particles.x;
        let r = &self.particles.radius;
        let mut nb = Vec::with_capacity(27);
        let mut last_cell = usize::MAX;
        for i in 0..n {
            self.row_start.push(self.pair_i.len() as u32);
            let ci = sorted_cells[i];
            if ci != last_cell {
                offsets(ci, &mut nb);
                last_cell = ci;
            }
            for &cj in &nb {
                for j in start[cj]..start[cj + 1] {
                    let j = j as usize;
                    if j <= i {
                        continue;
                    }
                    let mut dx = x[i] - x[j];
                    for a in 0..3 {
                        if d.periodic[a] {
                            dx[a] -= len[a] * (dx[a] / len[a]).round();
                        }
                    }
                    let reach = r[i] + r[j] + range + skin;
                    if dx.norm_squared() < reach * reach {
                        self.pair_i.push(i as u32);
                        self.pair_j.push(j as u32);
                        self.pair_shift.push(dx - (x[i] - x[j]));
                    }
                }
            }
        }
        self.row_start.push(self.pair_i.len() as u32);
        self.pair_xi.clear();
        self.pair_xi.resize(self.pair_i.len(), Vec3::zeros());
        // Carry the springs over (pair stored under the smaller new index).
        if !old.is_empty() {
            let max_id = self.particles.id.iter().cloned().max().unwrap_or(0) as usize;
            let mut index_of = vec![u32::MAX; max_id + 1];
            for (k, &id) in self.particles.id.iter().enumerate() {
                index_of[id as usize] = k as u32;
            }
            for (a, b, xi) in old {
                let (ia, ib) = (index_of[a as usize], index_of[b as usize]);
                let (i, j) = (ia.min(ib), ia.max(ib));
                let sign = if ia == i { 1.0 } else { -1.0 };
                let row =
                    self.row_start[i as usize] as usize..self.row_start[i as usize + 1] as usize;
                if let Some(k) = row.clone().find(|&k| self.pair_j[k] == j) {
                    self.pair_xi[k] = sign * xi;
                }
            }
        }
        // Wall candidates.
        let mut pts = std::mem::take(&mut self.scratch_points);
        self.wall_pairs.clear();
        for i in 0..n {
            for (w, wall) in self.walls.iter().enumerate() {
                pts.clear();
                wall.touching(&x[i], r[i] + range + skin, &mut pts);
                if !pts.is_empty() {
                    self.wall_pairs.push(WallPair {
                        particle: i as u32,
                        wall: w as u32,
                        slots: [WallSlot::default(); WALL_SLOTS],
                    });
                }
            }
        }
        self.scratch_points = pts;
        if !old_walls.is_empty() {
            for wp in self.wall_pairs.iter_mut() {
                let id = self.particles.id[wp.particle as usize];
                if let Ok(k) = old_walls.binary_search_by_key(&(id, wp.wall), |&(i, w, _)| (i, w)) {
                    wp.slots = old_walls[k].2;
                }
            }
        }
        self.x_build.clear();
        self.x_build.extend_from_slice(&self.particles.x);
        self.need_rebuild = false;
        self.stats.rebuilds += 1;
        self.stats.pairs = self.pair_i.len();
        Ok(())
    }

    fn moved_beyond_skin(&self) -> bool {
        let half = 0.5 * self.skin();
        let h2 = half * half;
        self.particles
            .x
            .iter()
            .zip(&self.x_build)
            .any(|(x, x0)| (x - x0).norm_squared() > h2)
    }

    /// Evaluates every force and torque at the current state.
    pub fn compute_forces(&mut self) -> Result<(), DemError> {
        self.rebuild_if_needed()?;
        self.forces()
    }

    fn rebuild_if_needed(&mut self) -> Result<(), DemError> {
        if self.need_rebuild
            || self.x_build.len() != self.particles.len()
            || self.moved_beyond_skin()
        {
            self.rebuild()?;
        }
        Ok(())
    }

    /// Forces with the current neighbour lists (storage order does not change).
    fn forces(&mut self) -> Result<(), DemError> {
        let dt = self.dt;
        let nm = self.materials.len();
        let range = self.range();
        let p = &mut self.particles;
        let n = p.len();
        let g = self.gravity;
        for k in 0..n {
            let buoy = self.fluid_density * 4.0 / 3.0 * std::f64::consts::PI * p.radius[k].powi(3);
            p.f[k] = (p.mass[k] - buoy) * g + p.f_ext[k] + p.virtual_mass[k] * p.accel[k];
            p.t[k] = p.t_ext[k] + p.virtual_inertia[k] * p.alpha[k];
        }
        let mut stats = DemStats {
            rebuilds: self.stats.rebuilds,
            pairs: self.pair_i.len(),
            ..DemStats::default()
        };
        // (particle, other particle or wall, overlap, ratio); named only if it fails.
        let mut worst: Option<(usize, Contact, f64, f64)> = None;
        let vdw = self.van_der_waals;
        let lub = self.lubrication;
        for k in 0..self.pair_i.len() {
            let (i, j) = (self.pair_i[k] as usize, self.pair_j[k] as usize);
            let dx = p.x[i] - p.x[j] + self.pair_shift[k];
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let reach = ri + rj + range;
            let d2 = dx.norm_squared();
            if d2 >= reach * reach {
                self.pair_xi[k] = Vec3::zeros();
                continue;
            }
            let dist = d2.sqrt();
            let nrm = dx / dist;
            let overlap = ri + rj - dist;
            let mut fi = Vec3::zeros();
            let mut ti = Vec3::zeros();
            let mut tj = Vec3::zeros();
            if overlap > 0.0 {
                let (ai, aj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
                let (mi, mj) = (p.mass[i], p.mass[j]);
                let geom = ContactGeometry {
                    normal: nrm,
                    overlap,
                    r_eff: ri * rj / (ri + rj),
                    m_eff: mi * mj / (mi + mj),
                    v_rel: p.v[i] - p.v[j] - (ai * p.w[i] + aj * p.w[j]).cross(&nrm),
                    omega_rel: p.w[i] - p.w[j],
                };
                let props = &self.props[p.material[i] as usize * nm + p.material[j] as usize];
                if let Some(c) = hertz_mindlin(&geom, props, &mut self.pair_xi[k], dt) {
                    fi = c.normal * nrm + c.tangential;
                    let arm = nrm.cross(&c.tangential);
                    ti = -ai * arm + c.rolling_torque;
                    tj = -aj * arm - c.rolling_torque;
                    stats.contacts += 1;
                    stats.elastic_energy += c.elastic_energy;
                }
                let ratio = overlap / ri.min(rj);
                if ratio > stats.max_overlap_ratio {
                    stats.max_overlap_ratio = ratio;
                    worst = Some((i, Contact::Particle(p.id[j]), overlap, ratio));
                }
            } else {
                self.pair_xi[k] = Vec3::zeros();
            }
            if let Some(v) = &vdw {
                if let Some(fa) = v.particle_particle(-overlap, ri, rj) {
                    fi -= fa * nrm;
                }
            }
            if let Some(l) = &lub {
                let (mi, mj) = (p.mass[i] + p.virtual_mass[i], p.mass[j] + p.virtual_mass[j]);
                let v_n = (p.v[i] - p.v[j]).dot(&nrm);
                if let Some(fl) =
                    l.force(-overlap, ri * rj / (ri + rj), v_n, mi * mj / (mi + mj), dt)
                {
                    fi += fl * nrm;
                }
            }
            p.f[i] += fi;
            p.f[j] -= fi;
            p.t[i] += ti;
            p.t[j] += tj;
        }
        // Walls.
        let mut pts = std::mem::take(&mut self.scratch_points);
        for wp in self.wall_pairs.iter_mut() {
            let i = wp.particle as usize;
            let wall = &self.walls[wp.wall as usize];
            let ri = p.radius[i];
            pts.clear();
            wall.touching(&p.x[i], ri + range, &mut pts);
            let mut used = [false; WALL_SLOTS];
            for pt in pts.iter().take(WALL_SLOTS) {
                let nrm = pt.normal;
                let overlap = ri - pt.distance;
                // Match the spring by normal direction (contacts on curved or faceted walls).
                let mut slot = None;
                for s in 0..WALL_SLOTS {
                    if !used[s] && wp.slots[s].active && wp.slots[s].normal.dot(&nrm) > 0.9 {
                        slot = Some(s);
                        break;
                    }
                }
                let s = match slot {
                    Some(s) => s,
                    None => match (0..WALL_SLOTS).find(|&s| !used[s] && !wp.slots[s].active) {
                        Some(s) => s,
                        None => continue,
                    },
                };
                used[s] = true;
                let mut fi = Vec3::zeros();
                if overlap > 0.0 {
                    let a = pt.distance;
                    let geom = ContactGeometry {
                        normal: nrm,
                        overlap,
                        r_eff: ri,
                        m_eff: p.mass[i],
                        v_rel: p.v[i] - (a * p.w[i]).cross(&nrm),
                        omega_rel: p.w[i],
                    };
                    let props = &self.props[p.material[i] as usize * nm + wall.material as usize];
                    let slot = &mut wp.slots[s];
                    if let Some(c) = hertz_mindlin(&geom, props, &mut slot.xi, dt) {
                        fi = c.normal * nrm + c.tangential;
                        p.t[i] += -a * nrm.cross(&c.tangential) + c.rolling_torque;
                        stats.wall_contacts += 1;
                        stats.elastic_energy += c.elastic_energy;
                    }
                    slot.active = true;
                    slot.normal = nrm;
                    let ratio = overlap / ri;
                    if ratio > stats.max_overlap_ratio {
                        stats.max_overlap_ratio = ratio;
                        worst = Some((i, Contact::Wall(wp.wall), overlap, ratio));
                    }
                } else {
                    wp.slots[s].active = false;
                    wp.slots[s].xi = Vec3::zeros();
                }
                if let Some(v) = &vdw {
                    if let Some(fa) = v.particle_wall(pt.distance - ri, ri) {
                        fi -= fa * nrm;
                    }
                }
                if let Some(l) = &lub {
                    let m = p.mass[i] + p.virtual_mass[i];
                    if let Some(fl) = l.force(pt.distance - ri, ri, p.v[i].dot(&nrm), m, dt) {
                        fi += fl * nrm;
                    }
                }
                p.f[i] += fi;
            }
            for s in 0..WALL_SLOTS {
                if !used[s] {
                    wp.slots[s] = WallSlot::default();
                }
            }
        }
        self.scratch_points = pts;
        self.stats = stats;
        self.forces_valid = true;
        if let Some((i, other, overlap, ratio)) = worst {
            if ratio > self.max_overlap {
                return Err(DemError::Overlap {
                    step: self.step,
                    time: self.time,
                    id: self.particles.id[i],
                    other: match other {
                        Contact::Particle(id) => format!("particle {id}"),
                        Contact::Wall(w) => format!("wall `{}`", self.walls[w as usize].name),
                    },
                    overlap,
                    ratio,
                    limit: self.max_overlap,
                    rayleigh_dt: self.rayleigh_time(),
                });
            }
        }
        Ok(())
    }

    fn kick(&mut self, half: f64) {
        let p = &mut self.particles;
        let free = self.constraint.is_free();
        for k in 0..p.len() {
            if p.prescribed[k] {
                continue;
            }
            let mut a = p.f[k] / (p.mass[k] + p.virtual_mass[k]);
            let mut alpha = p.t[k] / (p.inertia[k] + p.virtual_inertia[k]);
            if !free {
                Constraint::apply(&self.constraint.translate, &mut a);
                Constraint::apply(&self.constraint.rotate, &mut alpha);
            }
            p.v[k] += half * a;
            p.w[k] += half * alpha;
        }
    }

    /// One velocity-Verlet step of [`Dem::dt`].
    pub fn advance(&mut self) -> Result<(), DemError> {
        if !self.forces_valid {
            self.compute_forces()?;
        }
        let dt = self.dt;
        self.kick(0.5 * dt);
        for k in 0..self.particles.len() {
            let v = self.particles.v[k];
            self.particles.x[k] += dt * v;
        }
        self.step += 1;
        self.time += dt;
        if self.predict_velocity {
            // Dissipative forces see v^{n+1} ≈ v^{n+1/2} + dt/2 F^n/m, not v^{n+1/2}.
            // (Rebuild first: it reorders the particles.)
            self.rebuild_if_needed()?;
            let mut vs = std::mem::take(&mut self.v_save);
            let mut ws = std::mem::take(&mut self.w_save);
            vs.clear();
            ws.clear();
            vs.extend_from_slice(&self.particles.v);
            ws.extend_from_slice(&self.particles.w);
            self.kick(0.5 * dt);
            let r = self.forces();
            self.particles.v.copy_from_slice(&vs);
            self.particles.w.copy_from_slice(&ws);
            self.v_save = vs;
            self.w_save = ws;
            r?;
        } else {
            self.compute_forces()?;
        }
        self.kick(0.5 * dt);
        if self.step % 64 == 0 {
            self.check_finite()?;
        }
        Ok(())
    }

    /// Advances one CFD step of length `dt_cfd` in $i_c$ DEM sub-steps (Eq. 50):
    /// $i_c = \lceil \Delta t^{CFD} / \Delta t^{DEM}_{max} \rceil$, the DEM step made
    /// $\Delta t^{CFD}/i_c$ (never larger than `dt_max`) so the two clocks stay together.
    /// The external forces and torques ([`ParticleSet::f_ext`], [`ParticleSet::t_ext`])
    /// set by the coupling before the call stay fixed over the sub-steps. Returns $i_c$.
    pub fn advance_coupled(&mut self, dt_cfd: f64, dt_max: f64) -> Result<u64, DemError> {
        let ic = ((dt_cfd / dt_max) * (1.0 - 1e-12)).ceil().max(1.0) as u64;
        self.advance_sub_steps(dt_cfd, ic)?;
        Ok(ic)
    }

    /// Advances one CFD step of length `dt_cfd` in exactly `ic` DEM sub-steps (a case's
    /// `[coupling] interval`), then records each particle's mean acceleration over the
    /// step for the virtual-mass term
    /// ([`Dem::set_virtual_mass`]).
    pub fn advance_sub_steps(&mut self, dt_cfd: f64, ic: u64) -> Result<(), DemError> {
        self.dt = dt_cfd / ic.max(1) as f64;
        // a* is the particle's actual mean acceleration over the step, contacts included:
        // the explicit fluid force answers every velocity change one step late, the one a
        // contact made as well (-M dv / dt), and only m_v a* with the same dv cancels it.
        // With contacts left out (the estimate (F_ext + W + m_v a*_old) / (m + m_v)), a
        // 2 mm sphere of 1500 kg/m3 landing on the wall in water at 6 cells per diameter
        // bounced on it for good, +-4 mm/s every step, the delayed reaction to each rebound
        // throwing it back at the wall.
        let p = &self.particles;
        let (ids, v0, w0) = (p.id.clone(), p.v.clone(), p.w.clone());
        for _ in 0..ic.max(1) {
            self.advance()?;
        }
        // A neighbour-list rebuild may have reordered the storage.
        let at: Vec<usize> = if self.particles.id == ids {
            (0..ids.len()).collect()
        } else {
            let slot: std::collections::HashMap<u64, usize> =
                ids.iter().enumerate().map(|(k, &i)| (i, k)).collect();
            self.particles.id.iter().map(|i| slot[i]).collect()
        };
        let p = &mut self.particles;
        for (k, &j) in at.iter().enumerate() {
            if p.virtual_mass[k] != 0.0 {
                p.accel[k] = (p.v[k] - v0[j]) / dt_cfd;
                p.alpha[k] = (p.w[k] - w0[j]) / dt_cfd;
            }
        }
        // The virtual-mass term uses the new accelerations.
        self.forces_valid = false;
        Ok(())
    }

    /// Added-mass stabilisation of the explicit fluid force (Schwarz, Kempe & Fröhlich,
    /// J. Comput. Phys. 281, 2015): a virtual mass $m_v$ (and moment of inertia
    /// $I_v = \tfrac25 m_v R^2$) is added to both sides of the particle's equations of
    /// motion,
    ///
    /// $$(m_p + m_v)\,\frac{dU}{dt} = F_{fluid} + F_{contact} + W + m_v\,a^{*},$$
    ///
    /// the right-hand side with $a^*$, the particle's mean acceleration over the previous
    /// coupling step (contacts included: the fluid answers their velocity changes one
    /// step late as well). The two sides cancel as the acceleration settles, so steady motion is
    /// unchanged, while the fluid's reaction to a velocity change, which the explicit force
    /// hands over one CFD step late, is damped: for a delayed reaction $-M\,\Delta U/\Delta t$
    /// the step's amplification is $(m_v - M)/(m_p + m_v)$, stable once
    /// $m_v > (M - m_p)/2$ and free of oscillation once $m_v \ge M$, whatever the density
    /// ratio. `mass[k]` is $m_v$ of the particle in storage position `k`.
    pub fn set_virtual_mass(&mut self, mass: &[f64]) {
        let p = &mut self.particles;
        for (k, &m) in mass.iter().enumerate().take(p.len()) {
            let r = p.radius[k];
            p.virtual_mass[k] = m;
            p.virtual_inertia[k] = 0.4 * m * r * r;
        }
        self.forces_valid = false;
    }

    /// Runs `steps` steps.
    pub fn run(&mut self, steps: u64) -> Result<(), DemError> {
        for _ in 0..steps {
            self.advance()?;
        }
        self.check_finite()
    }

    /// Fails on the first particle with a non-finite state.
    pub fn check_finite(&self) -> Result<(), DemError> {
        let p = &self.particles;
        for k in 0..p.len() {
            let what = if !p.x[k].iter().all(|c| c.is_finite()) {
                "position"
            } else if !p.v[k].iter().all(|c| c.is_finite()) {
                "velocity"
            } else if !p.w[k].iter().all(|c| c.is_finite()) {
                "angular velocity"
            } else {
                continue;
            };
            return Err(DemError::NonFinite {
                step: self.step,
                time: self.time,
                id: p.id[k],
                what,
                position: p.x[k].into(),
            });
        }
        Ok(())
    }

    /// Kinetic energy (translation + rotation) [J].
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|k| {
                0.5 * p.mass[k] * p.v[k].norm_squared() + 0.5 * p.inertia[k] * p.w[k].norm_squared()
            })
            .sum()
    }

    /// Total mechanical energy: kinetic, gravitational (with buoyancy) and the elastic
    /// energy in the contacts of the last force evaluation [J].
    pub fn total_energy(&self) -> f64 {
        let p = &self.particles;
        let pot: f64 = (0..p.len())
            .map(|k| {
                let buoy =
                    self.fluid_density * 4.0 / 3.0 * std::f64::consts::PI * p.radius[k].powi(3);
                -(p.mass[k] - buoy) * self.gravity.dot(&p.x[k])
            })
            .sum();
        self.kinetic_energy() + pot + self.stats.elastic_energy
    }

    /// Storage index of the particle with this id.
    pub fn index_of(&self, id: u64) -> Option<usize> {
        self.particles.id.iter().position(|&i| i == id)
    }

    /// Marks the forces stale (after changing positions or velocities from outside).
    pub fn invalidate(&mut self) {
        self.forces_valid = false;
    }

    /// Copies what a step changes — the particles, the contact history (tangential
    /// springs of particle and wall pairs), the neighbour-list schedule, the clock —
    /// into `into` (its buffers reused).
    pub fn save_state(&self, into: &mut DemState) {
        let s = into;
        s.particles.clone_from(&self.particles);
        s.pair_i.clone_from(&self.pair_i);
        s.pair_j.clone_from(&self.pair_j);
        s.pair_shift.clone_from(&self.pair_shift);
        s.pair_xi.clone_from(&self.pair_xi);
        s.row_start.clone_from(&self.row_start);
        s.wall_pairs.clone_from(&self.wall_pairs);
        s.x_build.clone_from(&self.x_build);
        s.need_rebuild = self.need_rebuild;
        s.forces_valid = self.forces_valid;
        s.dt = self.dt;
        s.time = self.time;
        s.step = self.step;
        s.next_id = self.next_id;
        s.stats = self.stats;
    }

    /// Puts back a state saved by [`Dem::save_state`].
    pub fn restore_state(&mut self, s: &DemState) {
        self.particles.clone_from(&s.particles);
        self.pair_i.clone_from(&s.pair_i);
        self.pair_j.clone_from(&s.pair_j);
        self.pair_shift.clone_from(&s.pair_shift);
        self.pair_xi.clone_from(&s.pair_xi);
        self.row_start.clone_from(&s.row_start);
        self.wall_pairs.clone_from(&s.wall_pairs);
        self.x_build.clone_from(&s.x_build);
        self.need_rebuild = s.need_rebuild;
        self.forces_valid = s.forces_valid;
        self.dt = s.dt;
        self.time = s.time;
        self.step = s.step;
        self.next_id = s.next_id;
        self.stats = s.stats;
    }
}

/// What a DEM step changes ([`Dem::save_state`]): the last good state of a run.
#[derive(Debug, Clone, Default)]
pub struct DemState {
    particles: ParticleSet,
    pair_i: Vec<u32>,
    pair_j: Vec<u32>,
    pair_shift: Vec<Vec3>,
    pair_xi: Vec<Vec3>,
    row_start: Vec<u32>,
    wall_pairs: Vec<WallPair>,
    x_build: Vec<Vec3>,
    need_rebuild: bool,
    forces_valid: bool,
    dt: f64,
    time: f64,
    step: u64,
    next_id: u64,
    stats: DemStats,
}

impl DemState {
    /// The saved particles.
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::walls::WallShape;

    pub(crate) fn setup(e: f64, mu: f64, walls: Vec<Wall>, periodic: [bool; 3]) -> DemSetup {
        DemSetup {
            materials: vec![Material {
                name: "glass".into(),
                density: 2500.0,
                youngs_modulus: 1e8,
                poisson_ratio: 0.3,
            }],
            laws: vec![PairLaw {
                restitution: e,
                friction: mu,
                rolling_friction: 0.0,
            }],
            walls,
            domain: Domain {
                lo: Vec3::zeros(),
                hi: Vec3::new(0.02, 0.02, 0.02),
                periodic,
            },
            gravity: Vec3::zeros(),
            fluid_density: 0.0,
            van_der_waals: None,
            constraint: Constraint::FREE,
            dt: 1e-7,
            skin: 0.0,
            max_overlap: 0.1,
            predict_velocity: true,
        }
    }

    fn ball(x: Vec3, v: Vec3) -> NewParticle {
        NewParticle {
            x,
            v,
            w: Vec3::zeros(),
            radius: 1e-3,
            material: 0,
            prescribed: false,
        }
    }

    #[test]
    fn head_on_pair_restitutes_and_keeps_momentum() {
        let mut dem = Dem::new(setup(0.5, 0.3, vec![], [false; 3]));
        dem.add(&[
            ball(Vec3::new(0.008, 0.01, 0.01), Vec3::new(0.5, 0.0, 0.0)),
            ball(Vec3::new(0.0102, 0.01, 0.01), Vec3::new(-0.5, 0.0, 0.0)),
        ]);
        // About 100 steps per contact (Hertz duration 8.1e-5 s at 1 m/s).
        dem.dt = 8e-7;
        let p0: Vec3 = dem
            .particles
            .v
            .iter()
            .zip(&dem.particles.mass)
            .map(|(v, m)| v * *m)
            .sum();
        dem.run(14000).unwrap();
        let a = dem.index_of(0).unwrap();
        let b = dem.index_of(1).unwrap();
        let vrel = dem.particles.v[b].x - dem.particles.v[a].x;
        assert!((vrel - 0.5).abs() < 0.002, "e = {vrel}");
        let p1: Vec3 = dem
            .particles
            .v
            .iter()
            .zip(&dem.particles.mass)
            .map(|(v, m)| v * *m)
            .sum();
        assert!((p1 - p0).norm() < 1e-15, "{p0} -> {p1}");
    }

    #[test]
    fn periodic_pair_interacts_across_the_boundary() {
        let mut dem = Dem::new(setup(1.0, 0.0, vec![], [true, false, false]));
        dem.add(&[
            ball(Vec3::new(0.0015, 0.01, 0.01), Vec3::new(-0.5, 0.0, 0.0)),
            ball(Vec3::new(0.0185, 0.01, 0.01), Vec3::new(0.5, 0.0, 0.0)),
        ]);
        dem.dt = 8e-7;
        dem.run(14000).unwrap();
        let a = dem.index_of(0).unwrap();
        assert!(
            (dem.particles.v[a].x - 0.5).abs() < 1e-4,
            "{}",
            dem.particles.v[a].x
        );
    }

    #[test]
    fn external_force_is_held_over_the_sub_steps() {
        let mut dem = Dem::new(setup(1.0, 0.0, vec![], [false; 3]));
        dem.add(&[ball(Vec3::new(0.01, 0.01, 0.01), Vec3::zeros())]);
        let m = dem.particles.mass[0];
        dem.particles.f_ext[0] = Vec3::new(2e-5, 0.0, 0.0);
        dem.particles.t_ext[0] = Vec3::new(0.0, 0.0, 1e-9);
        dem.invalidate();
        let ic = dem.advance_coupled(1e-3, 3e-4).unwrap();
        assert_eq!(ic, 4);
        assert!((dem.dt - 2.5e-4).abs() < 1e-18 && (dem.time - 1e-3).abs() < 1e-15);
        // Constant force: velocity Verlet is exact.
        let a = 2e-5 / m;
        assert!((dem.particles.v[0].x - a * 1e-3).abs() < 1e-12 * a);
        assert!((dem.particles.x[0].x - 0.01 - 0.5 * a * 1e-6).abs() < 1e-12);
        let alpha = 1e-9 / dem.particles.inertia[0];
        assert!((dem.particles.w[0].z - alpha * 1e-3).abs() < 1e-12 * alpha);
    }

    /// A model of the explicit coupling: the fluid answers the particle's velocity change
    /// of the last step with $-M\,\Delta U/\Delta t$ on top of a steady force $F$, handed
    /// over one step late. Without virtual mass it diverges once $M > m_p$ (amplification
    /// $-M/m_p$); with $m_v = M$ it reaches the terminal velocity without oscillating.
    /// (The position is put back every step: only the velocity matters here.)
    fn delayed_reaction(m_ratio: f64, virtual_ratio: f64, steps: usize) -> Vec<f64> {
        let mut dem = Dem::new(setup(1.0, 0.0, vec![], [false; 3]));
        dem.add(&[ball(Vec3::new(0.01, 0.01, 0.01), Vec3::zeros())]);
        let m = dem.particles.mass[0];
        let big_m = m_ratio * m;
        dem.set_virtual_mass(&[virtual_ratio * big_m]);
        let (dt, drag) = (1e-3, m / 0.005); // linear drag, response time 5 ms
        let (mut v_old, mut v) = (0.0, 0.0);
        let mut out = Vec::new();
        for _ in 0..steps {
            let f = 1e-7 - drag * v - big_m * (v - v_old) / dt;
            dem.particles.f_ext[0] = Vec3::new(f, 0.0, 0.0);
            dem.particles.x[0] = Vec3::new(0.01, 0.01, 0.01);
            dem.invalidate();
            dem.advance_sub_steps(dt, 3).unwrap();
            v_old = v;
            v = dem.particles.v[0].x;
            out.push(v);
            if v.abs() > 1.0 {
                break; // diverged
            }
        }
        out
    }

    #[test]
    fn virtual_mass_stabilises_a_delayed_reaction_and_keeps_the_steady_state() {
        let m = {
            let mut dem = Dem::new(setup(1.0, 0.0, vec![], [false; 3]));
            dem.add(&[ball(Vec3::zeros(), Vec3::zeros())]);
            dem.particles.mass[0]
        };
        let terminal = 1e-7 * 0.005 / m;
        // M = 3 m_p: diverges without virtual mass.
        let bare = delayed_reaction(3.0, 0.0, 40);
        assert!(bare.last().unwrap().abs() > 100.0 * terminal, "{bare:?}");
        // With m_v = M: monotone approach to the same terminal velocity.
        let v = delayed_reaction(3.0, 1.0, 400);
        assert!(
            v.windows(2).all(|w| w[1] >= w[0] - 1e-12 * terminal),
            "{v:?}"
        );
        assert!(
            (v.last().unwrap() - terminal).abs() < 1e-6 * terminal,
            "{} vs {terminal}: {:?}",
            v.last().unwrap(),
            &v[..10]
        );
        // Stable but oscillating once m_v > (M - m_p)/2 only: 1.2 m_p here.
        let v = delayed_reaction(3.0, 0.4, 400);
        assert!((v.last().unwrap() - terminal).abs() < 1e-6 * terminal);
        // A constant force: the virtual mass term cancels exactly after the first step.
        let mut dem = Dem::new(setup(1.0, 0.0, vec![], [false; 3]));
        dem.add(&[ball(Vec3::new(0.01, 0.01, 0.01), Vec3::zeros())]);
        dem.set_virtual_mass(&[5.0 * m]);
        dem.particles.f_ext[0] = Vec3::new(1e-5, 0.0, 0.0);
        for _ in 0..2 {
            dem.invalidate();
            dem.advance_sub_steps(1e-3, 2).unwrap();
        }
        let a1 = dem.particles.accel[0].x;
        for _ in 0..200 {
            dem.particles.x[0] = Vec3::new(0.01, 0.01, 0.01);
            dem.invalidate();
            dem.advance_sub_steps(1e-3, 2).unwrap();
        }
        assert!(a1 < 1e-5 / m && a1 > 0.0);
        let a = dem.particles.accel[0].x;
        assert!(
            (a - 1e-5 / m).abs() < 1e-3 * 1e-5 / m,
            "{a} vs {}",
            1e-5 / m
        );
    }

    /// The delayed-reaction model of the explicit coupling (see [`delayed_reaction`]) with
    /// a ball landing on a wall: weight, a weak linear drag and the fluid's answer
    /// $-M\,\Delta U/\Delta t$ to the last step's velocity change, contact rebounds
    /// included. Returns the speed after every step.
    fn landing(virtual_ratio: f64, steps: usize) -> Vec<f64> {
        let floor = Wall {
            name: "floor".into(),
            material: 0,
            shape: WallShape::Plane {
                point: Vec3::zeros(),
                normal: Vec3::z(),
            },
        };
        let mut dem = Dem::new(setup(0.5, 0.0, vec![floor], [false; 3]));
        dem.add(&[ball(
            Vec3::new(0.01, 0.01, 1.05e-3),
            Vec3::new(0.0, 0.0, -0.06),
        )]);
        let m = dem.particles.mass[0];
        let big_m = 1.5 * m;
        dem.set_virtual_mass(&[virtual_ratio * big_m]);
        let (dt, drag, weight) = (1e-3, m / 0.05, 0.6 * m * 9.81);
        let (mut v_old, mut v) = (-0.06, -0.06);
        let mut out = Vec::new();
        for _ in 0..steps {
            let f = -weight - drag * v - big_m * (v - v_old) / dt;
            dem.particles.f_ext[0] = Vec3::new(0.0, 0.0, f);
            dem.invalidate();
            dem.advance_coupled(dt, 2e-6).unwrap();
            v_old = v;
            v = dem.particles.v[0].z;
            out.push(dem.particles.v[0].norm());
        }
        out
    }

    /// Goal (issue 5, a sphere resting on the bottom wall): with $m_v = M$ a ball landing
    /// on a wall in the model of the explicit coupling comes to rest — the virtual-mass
    /// term takes the particle's whole acceleration, contacts included, so the fluid's
    /// late answer to a rebound is cancelled like any other. With the acceleration of
    /// the non-contact forces only, that answer threw the ball back at the wall every
    /// step: a lasting two-step bounce (a 2 mm sphere in water: +-4 mm/s).
    #[test]
    fn a_landing_ball_comes_to_rest_under_the_delayed_reaction() {
        let v = landing(1.0, 400);
        let tail = v[300..].iter().cloned().fold(0.0, f64::max);
        assert!(tail < 1e-3 * 0.06, "speed {tail} m/s in the last 100 steps");
    }

    #[test]
    fn escaping_particle_is_named() {
        let wall = Wall {
            name: "floor".into(),
            material: 0,
            shape: WallShape::Plane {
                point: Vec3::zeros(),
                normal: Vec3::z(),
            },
        };
        let mut dem = Dem::new(setup(1.0, 0.0, vec![wall], [false; 3]));
        dem.add(&[ball(Vec3::new(0.01, 0.01, 0.019), Vec3::new(0.0, 0.0, 5.0))]);
        dem.dt = 1e-5;
        let err = dem.run(100).unwrap_err().to_string();
        assert!(err.contains("particle 0 left the domain"), "{err}");
    }
}
