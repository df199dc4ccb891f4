//! Interface curvature and the surface-tension force (paper Eq. 2's $\mathbf F_{st}$,
//! Brackbill et al.'s continuum surface force in its balanced-force face form, with the
//! curvature filtered as Xia & Kamlah 2024's i-CLSVoF does to suppress spurious
//! currents).
//!
//! **Curvature.** Where the mesh is locally a stack of axis-aligned hexahedra or prisms
//! (gmsh's transfinite blocks), height functions ([`super::heights`]): second order
//! pointwise (RMS error over the cut cells 1.30 / 0.313 / 0.0765 % at 13 / 26 / 51 cells
//! per diameter on the 2D drop, 5.0 / 0.67 / 0.24 % at 8 / 16 / 32 on the sphere). A cut
//! cell whose columns are incomplete (a nearly empty corner cell) takes the mean of its
//! face neighbours' height curvatures (Popinet 2009's order of fallbacks). A box cell of
//! the columns with neither (a splash, a sheet a few cells thick: the interface is
//! under-resolved there) takes $\kappa = -\nabla\cdot(\nabla\alpha/|\nabla\alpha|)$, interFoam's
//! estimate (the paraboloid fit below cost 18 % of the damBreak loop for ≈ 50 such cells
//! a step; with the divergence the loop is 2.0 s instead of 2.4). Where the mesh has no
//! columns (tetrahedra, general polyhedra) the interface is reconstructed in every cut
//! cell ($\epsilon < \alpha < 1-\epsilon$) as its PLIC plane ([`super::plic`], normal
//! $\hat{\mathbf n} = -\nabla\alpha/|\nabla\alpha|$ out of the liquid, exact volume), and a
//! paraboloid $h(u, v) = a_0 + a_1u + a_2v + a_3u^2 + a_4uv + a_5v^2$ is fitted by weighted
//! least squares (weights: polygon areas) to the polygon centroids of the cut cells within
//! two face-neighbour layers, in the cell's frame ($h$ along $\hat{\mathbf n}$, $u, v$ in its
//! plane); its mean curvature at the origin is
//! $$ \kappa = -\frac{2a_3(1+a_2^2) + 2a_5(1+a_1^2) - 2a_4a_1a_2}{(1+a_1^2+a_2^2)^{3/2}}, $$
//! positive for a drop. When the centroids lie on a line (a 2D slab, one cell thick) the
//! fit is the parabola $h = a_0 + a_1s + a_3s^2$ and $\kappa = -2a_3/(1+a_1^2)^{3/2}$. Two
//! face-neighbour layers are reached with the one-layer halo by exchanging each cell's
//! list of cut face neighbours. The fit converges in the mean but not pointwise — a
//! centroid $O(h^2)$ off the surface moves a parabola fitted over a few cells by $O(1)$
//! in curvature (RMS 2.7 / 2.4 / 2.4 / 1.8 % at 13 / 26 / 51 / 102 cells per diameter;
//! mean 1.7 / 0.53 / 0.07 / 0.17 %) — so it needs the filter.
//!
//! **Level set** (`[free_surface] curvature = "level_set"`): instead of all of the
//! above, i-CLSVoF's $\kappa = -\nabla\cdot(\nabla\phi/|\nabla\phi|)$ of the level set
//! reinitialised from $\alpha$ ([`super::level_set`]) in every cut cell; it converges in
//! the mean, not pointwise, so it takes the filter (measured against the heights in the
//! README and `level_set_curvature_holds_the_drop_less_well_than_heights`).
//!
//! **Filter.** $\kappa$ is extended by one layer (the mean of the neighbours that have
//! one) and then averaged over faces (Lafaurie et al.'s Laplacian filter, paper Eq. 25's
//! area-weighted form), `filter` times (`[free_surface] curvature_filter`, default 0:
//! the heights need none in 2D — static drop Ca 1.9e-7 at t = 1 at 51 cells per diameter,
//! oscillating drop within 2 % of Lamb — while each pass multiplies a wave $k$ of the
//! curvature by $(1+\cos kh)/2$: 10 passes put the oscillating drop 11 % low). Nor does
//! the 3D water drop at density ratio 1000 (largest Ca after 1 ms 1.1e-5 unfiltered,
//! `cases/droplet/static3d.toml`; its currents grew while the columns' ends were held to
//! 1e-4, [`super::heights::END_TOLERANCE`]). The 3D contact line still takes 10 passes
//! (`cases/droplet/sessile3d.toml`: 0.06 / 0.25 % off the cap, 1.4 / 0.8 % unfiltered).
//!
//! **Force.** On every face $F_f = \sigma\kappa_f(\alpha_N-\alpha_P)\,a_f$ with the pressure's
//! coefficient $a_f = |\mathbf S_f|^2/(\mathbf d\cdot\mathbf S_f)$ ([`crate::flow::Mixture`] adds
//! it to the buoyancy face force, so pressure and surface tension meet the same discrete
//! gradient and a constant curvature is balanced exactly by a pressure jump).

use nalgebra::{DMatrix, DVector};

use super::embedded::Solid;
use super::heights::{Heights, REACH};
use super::init::cell_tetrahedra;
use super::level_set::LevelSet;
use super::plic;
use crate::discretisation::fvc::LeastSquares;
use crate::discretisation::FaceGeometry;
use crate::fields::ScalarField;
use crate::mesh::{Mesh, Vec3};

pub use crate::case::CurvatureMethod;

/// Cells with $\epsilon < \alpha < 1 - \epsilon$ carry an interface.
pub const CUT_EPSILON: f64 = 1e-6;

/// Only cells with $\epsilon_{fit} < \alpha < 1 - \epsilon_{fit}$ give a patch to the fits (and
/// a fitted curvature): the nearly empty or full cells that transport leaves beside the
/// interface put their centroids in a corner, off the surface by up to a cell, and the
/// others' fits with them (measured on the static drop: curvature spread 0.5–5.5 for an
/// exact 2.5 after 50 steps with 1e-6); they take the extended value.
pub const FIT_EPSILON: f64 = 1e-2;

/// Reconstruction-and-fit passes (the second with the first's normals).
pub const NORMAL_PASSES: usize = 2;

/// Face layers of patches a fit reads (its own cell's neighbours and theirs).
const FIT_LAYERS: usize = 2;

/// Values per cut-cell record: global id, centroid (3), normal (3), polygon area.
const RECORD: usize = 8;

/// The curvature estimator on one mesh.
pub struct Curvature {
    lsq: LeastSquares,
    heights: Heights,
    /// The level set, when the case asks for its curvature.
    level_set: Option<LevelSet>,
    /// Most interior faces of a cell over all ranks (slots of the neighbour lists).
    slots: usize,
    /// Filter passes.
    pub filter: usize,
}

/// One cut cell's interface patch.
#[derive(Debug, Clone, Copy)]
struct Patch {
    id: f64,
    centroid: Vec3,
    normal: Vec3,
    area: f64,
}

impl Patch {
    fn write(&self, out: &mut [f64]) {
        out[0] = self.id;
        out[1..4].copy_from_slice(self.centroid.as_slice());
        out[4..7].copy_from_slice(self.normal.as_slice());
        out[7] = self.area;
    }

    fn read(v: &[f64]) -> Patch {
        Patch {
            id: v[0],
            centroid: Vec3::new(v[1], v[2], v[3]),
            normal: Vec3::new(v[4], v[5], v[6]),
            area: v[7],
        }
    }
}

impl Curvature {
    /// The estimator with `filter` smoothing passes and the walls' contact angles as
    /// $\cot\theta$ per patch, `initial` the initial level set (where pinned lines stand;
    /// collective).
    pub fn new(
        mesh: &Mesh,
        method: CurvatureMethod,
        filter: usize,
        contact_slope: &[f64],
        initial: Option<&crate::expr::Expr>,
    ) -> Result<Curvature, String> {
        let mut count = vec![0usize; mesh.n_owned];
        for f in 0..mesh.n_internal {
            if mesh.owner[f] < mesh.n_owned {
                count[mesh.owner[f]] += 1;
            }
            if mesh.neighbour[f] < mesh.n_owned {
                count[mesh.neighbour[f]] += 1;
            }
        }
        let local = count.iter().copied().max().unwrap_or(0);
        Ok(Curvature {
            lsq: LeastSquares::new(mesh)?,
            heights: Heights::new(mesh, contact_slope, initial)?,
            level_set: (method == CurvatureMethod::LevelSet).then(|| LevelSet::new(mesh)),
            slots: mesh.max(local as f64) as usize,
            filter,
        })
    }

    /// The interface's farthest point along axis `d` ([`Heights::apex`]; collective).
    pub fn apex(&self, mesh: &Mesh, alpha: &ScalarField, d: usize, sign: f64) -> f64 {
        self.heights.apex(mesh, &alpha.values, d, sign)
    }

    /// Curvature of every local cell (ghosts exchanged) [1/m]; NaN away from the
    /// interface (more than one layer from a cut cell).
    ///
    /// `solids`: the solids inside the mesh the interface meets at their contact angle
    /// (resolved particles; the height functions' embedded ghosts).
    pub fn curvature(&self, mesh: &Mesh, alpha: &ScalarField, solids: &[Solid]) -> Vec<f64> {
        self.curvatures(mesh, alpha, solids, false).0
    }

    /// [`Self::curvature`] with the `solids` and, if `plain`, also without them (the
    /// difference is what their contact angles add), the columns built once: without
    /// solids a cell's height-function curvature differs only within
    /// [`super::heights::REACH`] cells of one. Collective.
    pub fn curvatures(
        &self,
        mesh: &Mesh,
        alpha: &ScalarField,
        solids: &[Solid],
        plain: bool,
    ) -> (Vec<f64>, Option<Vec<f64>>) {
        if let Some(ls) = &self.level_set {
            let all = ls.curvature(mesh, &self.lsq, &alpha.values);
            let kappa = (0..mesh.n_local())
                .map(|c| {
                    let a = alpha.values[c];
                    if c < mesh.n_owned && a > CUT_EPSILON && a < 1.0 - CUT_EPSILON {
                        all[c]
                    } else {
                        f64::NAN
                    }
                })
                .collect();
            let kappa = self.extend_and_filter(mesh, kappa);
            return (kappa.clone(), plain.then_some(kappa));
        }
        let grad = self.lsq.grad(mesh, alpha);
        let unit = |c: usize| outward(grad[c]);
        // 1. Height functions wherever the columns exist.
        let mut kappa = vec![f64::NAN; mesh.n_local()];
        let mut without = plain.then(|| vec![f64::NAN; mesh.n_local()]);
        if self.heights.any {
            let columns = self.heights.heights(mesh, &alpha.values);
            for c in 0..mesh.n_owned {
                let a = alpha.values[c];
                if !(a > CUT_EPSILON && a < 1.0 - CUT_EPSILON) {
                    continue;
                }
                let Some(n) = unit(c) else { continue };
                let at = mesh.cell_centre[c];
                let k = |solids: &[Solid]| {
                    self.heights
                        .curvature(c, &n, &columns, at, solids)
                        .unwrap_or(f64::NAN)
                };
                kappa[c] = k(solids);
                if let Some(w) = without.as_mut() {
                    // A hanging neighbour may be twice the cell's size.
                    let reach = 2.0 * REACH * mesh.cell_volume[c].cbrt();
                    let near = solids.iter().any(|s| s.distance(&at) < reach);
                    w[c] = if near { k(&[]) } else { kappa[c] };
                }
            }
            self.heights.recycle(columns);
        }
        let kappa = self.complete(mesh, alpha, &grad, kappa);
        (kappa, without.map(|w| self.complete(mesh, alpha, &grad, w)))
    }

    /// Steps 2–4 of the curvature from the height functions' `kappa` (NaN where they
    /// gave none).
    fn complete(
        &self,
        mesh: &Mesh,
        alpha: &ScalarField,
        grad: &[Vec3],
        mut kappa: Vec<f64>,
    ) -> Vec<f64> {
        let unit = |c: usize| outward(grad[c]);
        let missing = |c: usize, kappa: &[f64]| {
            let a = alpha.values[c];
            a > FIT_EPSILON && a < 1.0 - FIT_EPSILON && kappa[c].is_nan()
        };
        // 2. Where a cell's columns are incomplete (a nearly empty corner cell, whose
        // neighbour columns reach a cut cell), the mean of its face neighbours' height
        // curvatures (Popinet 2009's order of fallbacks).
        if self.heights.any {
            mesh.exchange(&mut kappa, 1);
            kappa = neighbour_mean(mesh, &kappa, |c| missing(c, &kappa));
        }
        // 3. In a box cell of the columns whose own and neighbours' columns are all
        // incomplete the interface is under-resolved (a splash, a sheet a few cells
        // thick): the divergence of the gradient's normal, as interFoam does everywhere.
        // The paraboloid fit where the mesh has no columns (tetrahedra, polyhedra).
        if self.heights.any {
            let boxed: Vec<usize> = (0..mesh.n_owned)
                .filter(|&c| missing(c, &kappa) && self.heights.is_box(c))
                .collect();
            if mesh.sum_usize(boxed.len()) > 0 {
                let div = normal_divergence(mesh, grad);
                for c in boxed {
                    kappa[c] = div[c];
                }
            }
        }
        let n_missing = (0..mesh.n_owned).filter(|&c| missing(c, &kappa)).count();
        if mesh.sum_usize(n_missing) > 0 {
            // Only the cells within four face layers of one that needs a fit take part: its
            // fit reads two layers of patches, whose second-pass normals came from fits
            // reading two more (the result is that of fitting everywhere).
            let mut near: Vec<f64> = (0..mesh.n_local())
                .map(|c| f64::from(u8::from(c < mesh.n_owned && missing(c, &kappa))))
                .collect();
            mesh.exchange(&mut near, 1);
            let near = dilate(mesh, near, 2 * FIT_LAYERS);
            let mut normals: Vec<Option<Vec3>> = (0..mesh.n_owned)
                .map(|c| {
                    let a = alpha.values[c];
                    (near[c] > 0.0 && a > FIT_EPSILON && a < 1.0 - FIT_EPSILON)
                        .then(|| unit(c))
                        .flatten()
                })
                .collect();
            // The fit's normal is second order where the gradient's is first: the planes
            // are rebuilt with it and fitted again.
            let mut fitted_kappa = Vec::new();
            for _ in 0..NORMAL_PASSES {
                let (k, fitted) = self.fit_pass(mesh, alpha, &normals);
                fitted_kappa = k;
                for (n, f) in normals.iter_mut().zip(fitted) {
                    if f.is_some() {
                        *n = f;
                    }
                }
            }
            for c in 0..mesh.n_owned {
                if missing(c, &kappa) {
                    kappa[c] = fitted_kappa[c];
                }
            }
        }
        self.extend_and_filter(mesh, kappa)
    }

    /// Step 4: one layer of extension of the cut cells' curvature, then the filter
    /// (ghosts exchanged).
    fn extend_and_filter(&self, mesh: &Mesh, mut kappa: Vec<f64>) -> Vec<f64> {
        mesh.exchange(&mut kappa, 1);
        let mut extended = neighbour_mean(mesh, &kappa, |c| kappa[c].is_nan());
        mesh.exchange(&mut extended, 1);
        // The band (faces with a curvature on either side) does not change while filtering.
        let band: Vec<usize> = (0..mesh.n_internal)
            .filter(|&f| {
                !(extended[mesh.owner[f]].is_nan() && extended[mesh.neighbour[f]].is_nan())
            })
            .collect();
        for _ in 0..self.filter {
            extended = filter_pass(mesh, &band, &extended);
        }
        extended
    }

    /// One reconstruction and fit: the PLIC patches of the owned cells with a normal,
    /// exchanged with the lists of cut face neighbours (two layers), and each cell's
    /// curvature and fitted normal.
    fn fit_pass(
        &self,
        mesh: &Mesh,
        alpha: &ScalarField,
        normals: &[Option<Vec3>],
    ) -> (Vec<f64>, Vec<Option<Vec3>>) {
        let n_local = mesh.n_local();
        // 1. PLIC patches of the owned cut cells, exchanged.
        let mut own = vec![f64::NAN; n_local * RECORD];
        for (c, n) in normals.iter().enumerate() {
            let Some(normal) = n else { continue };
            if let Some(plane) =
                plic::reconstruct(&cell_tetrahedra(mesh, c), normal, alpha.values[c])
            {
                Patch {
                    id: mesh.global_id(c) as f64,
                    centroid: plane.centroid,
                    normal: *normal,
                    area: plane.area,
                }
                .write(&mut own[c * RECORD..(c + 1) * RECORD]);
            }
        }
        mesh.exchange(&mut own, RECORD);
        let has = |c: usize| !own[c * RECORD].is_nan();

        // 2. Each owned cell's cut face neighbours, exchanged: two layers reachable.
        let width = self.slots * RECORD;
        let mut ring = vec![f64::NAN; n_local * width];
        let mut filled = vec![0usize; mesh.n_owned];
        let mut push = |c: usize, q: usize, ring: &mut [f64]| {
            if c < mesh.n_owned && has(q) && filled[c] < self.slots {
                let k = c * width + filled[c] * RECORD;
                ring[k..k + RECORD].copy_from_slice(&own[q * RECORD..(q + 1) * RECORD]);
                filled[c] += 1;
            }
        };
        for f in 0..mesh.n_internal {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            push(p, q, &mut ring);
            push(q, p, &mut ring);
        }
        if width > 0 {
            mesh.exchange(&mut ring, width);
        }

        // 3. The fit in every owned cut cell.
        let mut kappa = vec![f64::NAN; n_local];
        let mut fitted = vec![None; mesh.n_owned];
        let mut stencil: Vec<Patch> = Vec::new();
        for c in 0..mesh.n_owned {
            if !has(c) {
                continue;
            }
            stencil.clear();
            let add = |p: Patch, stencil: &mut Vec<Patch>| {
                if !p.id.is_nan() && !stencil.iter().any(|s| s.id == p.id) {
                    stencil.push(p);
                }
            };
            add(Patch::read(&own[c * RECORD..]), &mut stencil);
            let visit = |q: usize, stencil: &mut Vec<Patch>| {
                if has(q) {
                    add(Patch::read(&own[q * RECORD..]), stencil);
                }
                for s in 0..self.slots {
                    let k = q * width + s * RECORD;
                    add(Patch::read(&ring[k..k + RECORD]), stencil);
                }
            };
            for &f in mesh.faces_of(c) {
                if f < mesh.n_internal {
                    let q = if mesh.owner[f] == c {
                        mesh.neighbour[f]
                    } else {
                        mesh.owner[f]
                    };
                    visit(q, &mut stencil);
                }
            }
            if let Some((k, n)) = fit_curvature(&stencil) {
                kappa[c] = k;
                fitted[c] = Some(n);
            }
        }
        mesh.exchange(&mut kappa, 1);
        (kappa, fitted)
    }
}

/// The interface's unit normal out of the liquid from the liquid fraction's gradient
/// `g` (none where it vanishes).
fn outward(g: Vec3) -> Option<Vec3> {
    (g.norm() > 0.0).then(|| -g / g.norm())
}

/// `kappa` with every owned cell `take` accepts replaced by the face-area-weighted mean of
/// its face neighbours' defined values (where it has any).
fn neighbour_mean(mesh: &Mesh, kappa: &[f64], take: impl Fn(usize) -> bool) -> Vec<f64> {
    let mut sum = vec![(0.0, 0.0); mesh.n_owned];
    for f in 0..mesh.n_internal {
        let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
        let w = mesh.face_area[f].norm();
        for (c, o) in [(p, q), (q, p)] {
            if c < mesh.n_owned && !kappa[o].is_nan() && take(c) {
                sum[c].0 += w * kappa[o];
                sum[c].1 += w;
            }
        }
    }
    let mut out = kappa.to_vec();
    for (c, (s, w)) in sum.iter().enumerate() {
        if *w > 0.0 {
            out[c] = s / w;
        }
    }
    out
}

/// One pass of the area-weighted face average of the defined values (paper Eq. 25's form
/// of Lafaurie et al.'s Laplacian filter): a cell with a value takes
/// $\sum_f\kappa_f|\mathbf S_f| / \sum_f|\mathbf S_f|$ over its interior faces whose both
/// cells have one ($\kappa_f$ the linear interpolate), itself counted on the others;
/// `band` lists the interior faces with a value on either side.
fn filter_pass(mesh: &Mesh, band: &[usize], kappa: &[f64]) -> Vec<f64> {
    let mut sum = vec![(0.0, 0.0); mesh.n_owned];
    for &f in band {
        let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
        let w = mesh.face_area[f].norm();
        let (kp, kq) = (kappa[p], kappa[q]);
        let kf = match (kp.is_nan(), kq.is_nan()) {
            (false, false) => mesh.weight[f] * kp + (1.0 - mesh.weight[f]) * kq,
            (false, true) => kp,
            (true, false) => kq,
            (true, true) => continue,
        };
        for c in [p, q] {
            if c < mesh.n_owned && !kappa[c].is_nan() {
                sum[c].0 += w * kf;
                sum[c].1 += w;
            }
        }
    }
    let mut out = kappa.to_vec();
    for (c, (s, w)) in sum.iter().enumerate() {
        if *w > 0.0 {
            out[c] = s / w;
        }
    }
    mesh.exchange(&mut out, 1);
    out
}

/// Mean curvature at the first patch's centroid of the paraboloid (or, for collinear
/// centroids, the parabola) fitted to the patches facing the same way, and the surface's
/// unit normal there; `None` when too few.
fn fit_curvature(stencil: &[Patch]) -> Option<(f64, Vec3)> {
    let origin = stencil[0].centroid;
    let n = stencil[0].normal;
    let helper = if n.x.abs() < 0.6 {
        Vec3::x()
    } else if n.y.abs() < 0.6 {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let t1 = (helper - helper.dot(&n) * n).normalize();
    let t2 = n.cross(&t1);
    let pts: Vec<(f64, f64, f64, f64)> = stencil
        .iter()
        .filter(|p| p.normal.dot(&n) > 0.0 && p.area > 0.0)
        .map(|p| {
            let d = p.centroid - origin;
            (d.dot(&t1), d.dot(&t2), d.dot(&n), p.area * p.normal.dot(&n))
        })
        .collect();
    if pts.len() < 3 {
        return None;
    }
    // Spread of the points in the tangent plane: collinear (a slab) or a surface.
    let (mut suu, mut suv, mut svv) = (0.0, 0.0, 0.0);
    for &(u, v, _, _) in &pts {
        suu += u * u;
        suv += u * v;
        svv += v * v;
    }
    let tr = suu + svv;
    let det = suu * svv - suv * suv;
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    let (l_max, l_min) = (0.5 * tr + disc, 0.5 * tr - disc);
    if l_max <= 0.0 {
        return None;
    }
    let collinear = l_min <= 1e-10 * l_max;
    if !collinear && pts.len() < 6 {
        // A surface needs the paraboloid's six coefficients: a parabola through a
        // section would give half the mean curvature.
        return None;
    }
    if collinear {
        // The principal direction of the spread.
        let e = if suv.abs() > 1e-300 {
            let (x, y) = (l_max - svv, suv);
            let norm = (x * x + y * y).sqrt();
            (x / norm, y / norm)
        } else if suu >= svv {
            (1.0, 0.0)
        } else {
            (0.0, 1.0)
        };
        let rows: Vec<[f64; 3]> = pts
            .iter()
            .map(|&(u, v, _, _)| {
                let s = u * e.0 + v * e.1;
                [1.0, s, s * s]
            })
            .collect();
        let a = weighted_fit(&rows, &pts)?;
        let normal = (n - a[1] * (e.0 * t1 + e.1 * t2)).normalize();
        return Some((-2.0 * a[2] / (1.0 + a[1] * a[1]).powf(1.5), normal));
    }
    let rows: Vec<[f64; 6]> = pts
        .iter()
        .map(|&(u, v, _, _)| [1.0, u, v, u * u, u * v, v * v])
        .collect();
    let a = weighted_fit(&rows, &pts)?;
    let (a1, a2, a3, a4, a5) = (a[1], a[2], a[3], a[4], a[5]);
    let kappa = -(2.0 * a3 * (1.0 + a2 * a2) + 2.0 * a5 * (1.0 + a1 * a1) - 2.0 * a4 * a1 * a2)
        / (1.0 + a1 * a1 + a2 * a2).powf(1.5);
    Some((kappa, (n - a1 * t1 - a2 * t2).normalize()))
}

/// Weighted least squares $\min\sum_i w_i(\mathbf r_i\cdot\mathbf a - h_i)^2$ with the rows
/// scaled to unit columns (SVD; `None` if rank-deficient).
fn weighted_fit<const K: usize>(
    rows: &[[f64; K]],
    pts: &[(f64, f64, f64, f64)],
) -> Option<[f64; K]> {
    let m = rows.len();
    let mut scale = [0.0f64; K];
    for r in rows {
        for k in 0..K {
            scale[k] = scale[k].max(r[k].abs());
        }
    }
    if scale.contains(&0.0) {
        return None;
    }
    let a = DMatrix::from_fn(m, K, |i, k| pts[i].3.sqrt() * rows[i][k] / scale[k]);
    let b = DVector::from_fn(m, |i, _| pts[i].3.sqrt() * pts[i].2);
    let svd = a.svd(true, true);
    let smax = svd.singular_values.max();
    if svd.singular_values.min() < 1e-10 * smax {
        return None;
    }
    let x = svd.solve(&b, 1e-12 * smax).ok()?;
    Some(std::array::from_fn(|k| x[k] / scale[k]))
}

/// The surface-tension face force $\sigma\kappa_f(\alpha_N-\alpha_P)a_f$ of every local face
/// (per unit $(V/a_P)_f$, as [`crate::flow::Mixture`] takes it); zero on walls (no contact
/// line force yet) and where neither cell has a curvature.
pub fn face_force(
    mesh: &Mesh,
    geom: &FaceGeometry,
    alpha: &ScalarField,
    kappa: &[f64],
    sigma: f64,
    open_face: &[bool],
) -> Vec<f64> {
    let mut out = vec![0.0; mesh.n_faces()];
    for (f, v) in out.iter_mut().enumerate() {
        let p = mesh.owner[f];
        let (kf, jump) = if f < mesh.n_internal {
            let q = mesh.neighbour[f];
            let kf = match (kappa[p].is_nan(), kappa[q].is_nan()) {
                (false, false) => mesh.weight[f] * kappa[p] + (1.0 - mesh.weight[f]) * kappa[q],
                (false, true) => kappa[p],
                (true, false) => kappa[q],
                (true, true) => continue,
            };
            (kf, alpha.values[q] - alpha.values[p])
        } else {
            if !open_face[f - mesh.n_internal] || kappa[p].is_nan() {
                continue;
            }
            (
                kappa[p],
                alpha.boundary[f - mesh.n_internal] - alpha.values[p],
            )
        };
        *v = sigma * kf * jump * geom.delta_coeff_area[f];
    }
    out
}

/// The local cells within `layers` face layers of those where `mask` is positive
/// (local cells, ghosts current), as 1 / 0 with ghosts exchanged (collective).
pub(super) fn dilate(mesh: &Mesh, mut mask: Vec<f64>, layers: usize) -> Vec<f64> {
    for _ in 0..layers {
        let mut grown = mask.clone();
        for f in 0..mesh.n_internal {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            if mask[p] > 0.0 || mask[q] > 0.0 {
                grown[p] = 1.0;
                grown[q] = 1.0;
            }
        }
        mesh.exchange(&mut grown, 1);
        mask = grown;
    }
    mask
}

/// $\kappa = -\nabla\cdot(\nabla\alpha/|\nabla\alpha|)$ of the owned cells from the cell
/// gradients `grad` (local cells, ghosts exchanged), the unit vectors interpolated to the
/// faces (the owner's on boundary faces) [1/m]: first order, for under-resolved interface
/// only.
pub(crate) fn normal_divergence(mesh: &Mesh, grad: &[Vec3]) -> Vec<f64> {
    let unit: Vec<Vec3> = grad
        .iter()
        .map(|g| {
            let n = g.norm();
            if n > 0.0 {
                g / n
            } else {
                Vec3::zeros()
            }
        })
        .collect();
    let mut div = vec![0.0; mesh.n_owned];
    for f in 0..mesh.n_faces() {
        let p = mesh.owner[f];
        let nf = if f < mesh.n_internal {
            let w = mesh.weight[f];
            w * unit[p] + (1.0 - w) * unit[mesh.neighbour[f]]
        } else {
            unit[p]
        };
        let flux = nf.dot(&mesh.face_area[f]);
        if p < mesh.n_owned {
            div[p] -= flux;
        }
        if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
            div[mesh.neighbour[f]] += flux;
        }
    }
    for (c, d) in div.iter_mut().enumerate() {
        *d /= mesh.cell_volume[c];
    }
    div
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patch(id: usize, c: Vec3, n: Vec3) -> Patch {
        Patch {
            id: id as f64,
            centroid: c,
            normal: n.normalize(),
            area: 1.0,
        }
    }

    /// Centroids on a circle of radius R in one plane (as a slab's, which share z) give
    /// 1/R, on a sphere 2/R, with an error of second order in the spacing h (the
    /// paraboloid's truncation); a bubble has the opposite sign.
    #[test]
    fn fits_recover_circle_and_sphere_curvature() {
        let r = 0.25;
        let circle = |h: f64| -> Vec<Patch> {
            let mut s: Vec<Patch> = (-2..=2)
                .map(|k| {
                    let t = f64::from(k) * h / r + 0.3;
                    let n = Vec3::new(t.cos(), t.sin(), 0.0);
                    patch(k as usize + 10, r * n, n)
                })
                .collect();
            s.swap(0, 2);
            s
        };
        let sphere = |h: f64| -> Vec<Patch> {
            let mut s = Vec::new();
            for i in -2..=2 {
                for j in -2..=2 {
                    let (th, ph) = (1.0 + f64::from(i) * h / r, 0.4 + f64::from(j) * h / r);
                    let n = Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                    s.push(patch(s.len(), r * n, n));
                }
            }
            s.swap(0, 12);
            s
        };
        for (name, exact, points) in [
            ("circle", 1.0 / r, &circle as &dyn Fn(f64) -> Vec<Patch>),
            ("sphere", 2.0 / r, &sphere),
        ] {
            let e1 = (fit_curvature(&points(0.02)).unwrap().0 / exact - 1.0).abs();
            let e2 = (fit_curvature(&points(0.01)).unwrap().0 / exact - 1.0).abs();
            assert!(e2 < 5e-3, "{name}: relative error {e2}");
            assert!(
                e1 > 3.0 * e2,
                "{name}: errors {e1}, {e2} (not second order)"
            );
        }
        let inverted: Vec<Patch> = circle(0.01)
            .iter()
            .map(|p| Patch {
                normal: -p.normal,
                ..*p
            })
            .collect();
        assert!((fit_curvature(&inverted).unwrap().0 * r + 1.0).abs() < 5e-3);
    }
}

#[cfg(test)]
mod solid_tests {
    use super::*;
    use crate::coupling::void_fraction::tests::gmsh_mesh;
    use crate::fields::BoundaryCondition;

    /// The curvature without the solids that [`Curvature::curvatures`] evaluates again
    /// only within `REACH` cells of a solid equals the curvature computed without any
    /// solid everywhere, bit for bit, while the solid changes the curvature near it.
    #[test]
    fn the_plain_curvature_equals_the_curvature_without_solids() {
        let s = crate::linalg::test_session();
        let Some(m) = gmsh_mesh("hex_box.geo", 24, s.world()) else {
            return;
        };
        let bcs = vec![BoundaryCondition::ZeroGradient; m.patches.len()];
        let mut alpha = ScalarField::new("alpha", &m, bcs);
        // A wavy interface z = 0.5 + 0.1 cos(2 pi x), liquid below, by 4^3 samples a cell.
        let h = 1.0 / 24.0;
        let level = |x: f64| 0.5 + 0.1 * (2.0 * std::f64::consts::PI * x).cos();
        for c in 0..m.n_owned {
            let x = m.cell_centre[c];
            let mut wet = 0;
            for i in 0..4 {
                for k in 0..4 {
                    let px = x.x + (f64::from(i) - 1.5) * h / 4.0;
                    let pz = x.z + (f64::from(k) - 1.5) * h / 4.0;
                    if pz < level(px) {
                        wet += 4;
                    }
                }
            }
            alpha.values[c] = f64::from(wet) / 64.0;
        }
        alpha.exchange(&m);
        alpha.update_boundary(&m);
        let slopes = vec![0.0; m.patches.len()];
        let curvature =
            Curvature::new(&m, CurvatureMethod::HeightFunction, 0, &slopes, None).unwrap();
        let solid = Solid {
            centre: Vec3::new(0.3, 0.45, 0.55),
            radius: 0.1,
            cos_theta: 0.5,
            axis: None,
        };
        let (with, plain) = curvature.curvatures(&m, &alpha, &[solid], true);
        let plain = plain.unwrap();
        let none = curvature.curvature(&m, &alpha, &[]);
        let mut changed = 0;
        for c in 0..m.n_owned {
            assert_eq!(plain[c].to_bits(), none[c].to_bits(), "cell {c}");
            if with[c].to_bits() != none[c].to_bits() {
                changed += 1;
            }
        }
        assert!(
            m.sum_usize(changed) > 0,
            "the solid changes no cell's curvature"
        );
    }
}
