//! Voronoi local packing fraction, paper Eq. (A.4):
//!
//! $$ \phi_i = \frac{V_{s,i}}{V_{c,i}}, \qquad V_{s,i} = \tfrac43 \pi r_i^3 , $$
//!
//! the volume of sphere `i` over the volume of its cell in a tessellation of the
//! container box by the particle centres.
//!
//! **Tessellation.** The cells are those of the *radical* (Laguerre, power) tessellation
//! with the particle radii as weights: the face between particles `i` and `j` lies on the
//! plane where the power distances are equal,
//! $|\mathbf x - \mathbf x_i|^2 - r_i^2 = |\mathbf x - \mathbf x_j|^2 - r_j^2$.
//! For two touching spheres that plane is their common tangent plane, so in a
//! non-overlapping pack every sphere lies inside its own cell, whatever the size ratio;
//! the ordinary Voronoi bisector would cut a large sphere touching a small one.
//! For equal radii the radical tessellation *is* the ordinary Voronoi tessellation, so
//! monodisperse results are unchanged.
//!
//! **Computation.** voro++ (C. H. Rycroft, "Voro++: A three-dimensional Voronoi cell
//! library in C++", Chaos 19, 041111, 2009) through the `voro_rs` 0.3.0 binding: one
//! `container_poly` ([`ContainerRad`]) over the box, with a block grid of about
//! 5.6 particles per block (voro++'s `optimal_particles`), so the cost is O(N). Each
//! cell is computed with its neighbour list; voro++ reports a face on the box as a
//! negative neighbour id (−1/−2 for the low/high x face, −3/−4 for y, −5/−6 for z),
//! which gives [`Packing::touches_wall`]. Ids of faces on *periodic* axes are ignored
//! as a guard: voro++ starts a periodic cell as a box of ± half the period, and when a
//! particle is its own nearest image that initial face is also the true cell face (in
//! the tests voro++ relabels it with the image's id, but nothing documents that).
//!
//! **Units.** voro++'s geometric tolerance is absolute and, through `voro_rs`, sized for
//! lengths of order 1000 (see `voro_scale`). The box is scaled by a power of two to that
//! size before the tessellation and the volumes are scaled back, so the result is the
//! same in any length unit. Without it, the per-particle fractions of a millimetre pack
//! given in metres were off by up to 9 % in the tests.
//!
//! **Limits.**
//! - Rectangular, axis-aligned box container only; each axis is either bounded by the
//!   box faces or periodic with period `hi − lo`. No triclinic (sheared) periodic cell
//!   (`voro_rs` 0.3.0 does not bind `container_periodic`) and no curved walls.
//! - Cells touching a non-periodic face are clipped by it, so their fraction reflects
//!   the box as much as the pack: they are flagged, and usually left out of statistics.
//! - Centres on a non-periodic axis must lie in `[lo, hi)`; on a periodic axis they are
//!   wrapped into the box.
//! - voro++ ends the process (`exit`) on an internal fatal error, which cannot be caught
//!   from Rust; it takes inputs far beyond DEM sizes (e.g. more than 2²⁴ particles in one
//!   block).

use std::f64::consts::PI;

use voro_rs::prelude::{
    Container0, Container2, ContainerLoop, ContainerRad, LoopAll, VoroCell, VoroCellNbr,
};

use super::Vec3;

/// voro++'s target number of particles per computational block (its `config.hh`).
const PARTICLES_PER_BLOCK: f64 = 5.6;

/// Upper bound on blocks along one axis (keeps the grid size far inside `i32`).
const MAX_BLOCKS_PER_AXIS: f64 = 1024.0;

/// Why the packing fraction could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum VoronoiError {
    /// The centre and radius lists differ in length.
    #[error("{centres} centres but {radii} radii")]
    LengthMismatch {
        /// Number of centres.
        centres: usize,
        /// Number of radii.
        radii: usize,
    },
    /// The box is empty or not finite along an axis.
    #[error("box axis {axis}: lo = {lo}, hi = {hi} (need finite lo < hi)")]
    InvalidBox {
        /// Axis (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A centre has a NaN or infinite coordinate.
    #[error("particle {index}: centre ({}, {}, {}) is not finite", centre[0], centre[1], centre[2])]
    NonFiniteCentre {
        /// Particle index in the input.
        index: usize,
        /// Its centre.
        centre: [f64; 3],
    },
    /// A radius is not a finite positive number.
    #[error("particle {index}: radius {radius} is not finite and positive")]
    InvalidRadius {
        /// Particle index in the input.
        index: usize,
        /// Its radius.
        radius: f64,
    },
    /// A centre lies outside the box along a non-periodic axis.
    #[error(
        "particle {index}: centre coordinate {axis} = {value} is outside the box [{lo}, {hi}) \
         (axis not periodic)"
    )]
    OutsideBox {
        /// Particle index in the input.
        index: usize,
        /// Axis (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// The offending coordinate.
        value: f64,
        /// Lower box bound on that axis.
        lo: f64,
        /// Upper box bound on that axis.
        hi: f64,
    },
    /// More particles than voro++'s 32-bit ids can number.
    #[error("{0} particles: voro++ numbers particles with 32-bit ids")]
    TooManyParticles(usize),
    /// voro++ returned no cell for a particle: it was not stored (a centre rounded onto
    /// the upper box face) or its cell was cut away entirely: coincident centres, or an
    /// empty radical cell, which needs a sphere lying mostly inside a larger overlapping
    /// one (never the case in a non-overlapping pack).
    #[error(
        "particle {index}: voro++ computed no cell (coincident centres, or a sphere mostly \
         inside a larger overlapping one, whose radical cell is empty)"
    )]
    NoCell {
        /// Particle index in the input.
        index: usize,
    },
}

/// Local packing fraction per particle, in input order.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// φ_i = (4/3 π r_i³) / V_cell,i, Eq. (A.4).
    pub fraction: Vec<f64>,
    /// Volume of the radical Voronoi cell of each particle, clipped by non-periodic faces.
    pub cell_volume: Vec<f64>,
    /// True when the cell has a face on a non-periodic box face (its volume is clipped
    /// by the box).
    pub touches_wall: Vec<bool>,
}

/// Local packing fraction of each particle, Eq. (A.4), from the radical Voronoi
/// tessellation of the box `[lo, hi]` (see the module documentation).
///
/// `periodic[k]` makes axis `k` periodic with period `hi[k] − lo[k]`; centres on a
/// periodic axis are wrapped into the box, centres on a bounded axis must lie in
/// `[lo, hi)`. Particles whose cell touches a bounded face are returned too, with their
/// cell clipped by the box, and flagged in [`Packing::touches_wall`].
pub fn packing_fractions(
    centres: &[Vec3],
    radii: &[f64],
    lo: Vec3,
    hi: Vec3,
    periodic: [bool; 3],
) -> Result<Packing, VoronoiError> {
    let n = centres.len();
    if radii.len() != n {
        return Err(VoronoiError::LengthMismatch {
            centres: n,
            radii: radii.len(),
        });
    }
    if i32::try_from(n).is_err() {
        return Err(VoronoiError::TooManyParticles(n));
    }
    for axis in 0..3 {
        if !(lo[axis].is_finite() && hi[axis].is_finite() && lo[axis] < hi[axis]) {
            return Err(VoronoiError::InvalidBox {
                axis,
                lo: lo[axis],
                hi: hi[axis],
            });
        }
    }
    let points = checked_points(centres, radii, lo, hi, periodic)?;
    if n == 0 {
        return Ok(Packing {
            fraction: Vec::new(),
            cell_volume: Vec::new(),
            touches_wall: Vec::new(),
        });
    }

    let length = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let s = voro_scale(length, periodic);
    let mut con = ContainerRad::new(
        [lo[0] * s, lo[1] * s, lo[2] * s],
        [hi[0] * s, hi[1] * s, hi[2] * s],
        block_grid(n, length),
        periodic,
    );
    for (id, (p, &r)) in (0i32..).zip(points.iter().zip(radii)) {
        con.put(id, [p[0] * s, p[1] * s, p[2] * s], r * s);
    }

    let mut cell_volume = vec![f64::NAN; n];
    let mut touches_wall = vec![false; n];
    let mut done = vec![false; n];
    let mut cells = LoopAll::of_container_rad(&mut con);
    if cells.start() {
        loop {
            let id = cells.particle_id();
            let cell: Option<VoroCellNbr> = con.compute_cell(&mut cells);
            if let (Some(mut cell), Ok(i)) = (cell, usize::try_from(id)) {
                if i < n {
                    cell_volume[i] = cell.volume() / (s * s * s);
                    touches_wall[i] = cell
                        .neighbors()
                        .iter()
                        .any(|&k| on_bounded_face(k, periodic));
                    done[i] = true;
                }
            }
            if !cells.inc() {
                break;
            }
        }
    }
    if let Some(index) = done.iter().position(|d| !d) {
        return Err(VoronoiError::NoCell { index });
    }
    if let Some(index) = cell_volume.iter().position(|v| v.is_nan() || *v <= 0.0) {
        return Err(VoronoiError::NoCell { index });
    }

    let fraction = radii
        .iter()
        .zip(&cell_volume)
        .map(|(r, v)| 4.0 / 3.0 * PI * r.powi(3) / v)
        .collect();
    Ok(Packing {
        fraction,
        cell_volume,
        touches_wall,
    })
}

/// Validates the input and returns the centres as voro++ wants them, wrapped into the
/// box on periodic axes.
fn checked_points(
    centres: &[Vec3],
    radii: &[f64],
    lo: Vec3,
    hi: Vec3,
    periodic: [bool; 3],
) -> Result<Vec<[f64; 3]>, VoronoiError> {
    let mut points = Vec::with_capacity(centres.len());
    for (index, (c, &radius)) in centres.iter().zip(radii).enumerate() {
        let centre = [c[0], c[1], c[2]];
        if centre.iter().any(|v| !v.is_finite()) {
            return Err(VoronoiError::NonFiniteCentre { index, centre });
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(VoronoiError::InvalidRadius { index, radius });
        }
        let mut p = centre;
        for axis in 0..3 {
            let (a, b) = (lo[axis], hi[axis]);
            if periodic[axis] {
                let w = a + (p[axis] - a).rem_euclid(b - a);
                // rem_euclid of a tiny negative offset can round up to the full period.
                p[axis] = if w < b { w } else { a };
            } else if !(p[axis] >= a && p[axis] < b) {
                return Err(VoronoiError::OutsideBox {
                    index,
                    axis,
                    value: p[axis],
                    lo: a,
                    hi: b,
                });
            }
        }
        points.push(p);
    }
    Ok(points)
}

/// Power of two by which lengths are multiplied before voro++ sees them.
///
/// voro++ decides whether a vertex lies on a cutting plane with an *absolute* tolerance,
/// `tol = 10 ε · max_len_sq`, in squared length. voro++ sizes `max_len_sq` from the
/// container (squared box diagonal, a quarter on periodic axes), but `voro_rs` creates
/// its cells with the default constructor, for which `max_len_sq = 1000²`: in SI units a
/// millimetre pack would see a tolerance of 2·10⁻⁹ m², a large fraction of r². Scaling
/// the box to a diagonal of about 1000 restores voro++'s intended relative tolerance;
/// a power of two keeps the scaling exact.
fn voro_scale(length: [f64; 3], periodic: [bool; 3]) -> f64 {
    let max_len_sq: f64 = (0..3)
        .map(|k| length[k] * length[k] * if periodic[k] { 0.25 } else { 1.0 })
        .sum();
    let exponent = (1000.0 / max_len_sq.sqrt()).log2().round();
    // Boxes are far inside the f64 range; the clamp only guards the cast.
    2f64.powi(exponent.clamp(-1000.0, 1000.0) as i32)
}

/// voro++ block grid with about [`PARTICLES_PER_BLOCK`] particles per block: blocks are
/// cubic as far as possible; an axis too thin for one block gets one, and the other
/// axes share the target count (so a single layer gets a 2-D grid, not a sparse 3-D one).
fn block_grid(n: usize, length: [f64; 3]) -> [i32; 3] {
    let target = (n as f64 / PARTICLES_PER_BLOCK).max(1.0);
    let mut thin = [false; 3];
    let mut side = 0.0;
    for _ in 0..3 {
        let free: Vec<usize> = (0..3).filter(|&k| !thin[k]).collect();
        if free.is_empty() {
            break;
        }
        let volume: f64 = free.iter().map(|&k| length[k]).product();
        side = (volume / target).powf(1.0 / free.len() as f64);
        let newly_thin: Vec<usize> = free.iter().copied().filter(|&k| length[k] < side).collect();
        if newly_thin.is_empty() {
            break;
        }
        for k in newly_thin {
            thin[k] = true;
        }
    }
    let mut grid = [1i32; 3];
    for k in 0..3 {
        if !thin[k] && side > 0.0 {
            // In [1, 1024], so the cast is exact.
            grid[k] = (length[k] / side).round().clamp(1.0, MAX_BLOCKS_PER_AXIS) as i32;
        }
    }
    grid
}

/// Whether a voro++ neighbour id is a face on a non-periodic box face
/// (−1/−2: x low/high, −3/−4: y, −5/−6: z).
fn on_bounded_face(neighbour: i32, periodic: [bool; 3]) -> bool {
    match neighbour {
        -6..=-1 => {
            // (-neighbour - 1) / 2 is in 0..=2 here.
            let axis = ((-neighbour - 1) / 2) as usize;
            !periodic[axis]
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::plot::plot_packing;
    use std::path::Path;

    const R: f64 = 0.5e-3;

    /// n x n spheres on a square lattice of spacing 2R in the plane z = z0.
    fn square_layer(n: usize, origin: Vec3) -> Vec<Vec3> {
        let mut c = Vec::new();
        for j in 0..n {
            for i in 0..n {
                c.push(origin + Vec3::new(2.0 * R * i as f64, 2.0 * R * j as f64, 0.0));
            }
        }
        c
    }

    /// Touching spheres on a triangular lattice: `rows` rows of `per_row` spheres, rows
    /// sqrt(3) R apart, odd rows shifted by R.
    fn hexagonal_layer(per_row: usize, rows: usize, origin: Vec3) -> Vec<Vec3> {
        let dy = 3f64.sqrt() * R;
        let mut c = Vec::new();
        for j in 0..rows {
            let shift = if j % 2 == 1 { R } else { 0.0 };
            for i in 0..per_row {
                c.push(origin + Vec3::new(shift + 2.0 * R * i as f64, dy * j as f64, 0.0));
            }
        }
        c
    }

    /// Minimal LCG (Knuth's MMIX constants), uniform in [0, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn max_err(values: &[f64], exact: f64) -> f64 {
        values.iter().map(|v| (v - exact).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn simple_cubic_layer_is_pi_over_6() {
        let n = 6;
        let origin = Vec3::new(0.01, -0.002, 0.003);
        let c = square_layer(n, origin);
        let r = vec![R; c.len()];
        // The box is exactly the union of the 2R cubes around the spheres.
        let lo = origin - Vec3::new(R, R, R);
        let hi = origin + Vec3::new((2 * n - 1) as f64 * R, (2 * n - 1) as f64 * R, R);
        let exact = PI / 6.0;

        let p = packing_fractions(&c, &r, lo, hi, [false; 3]).expect("voronoi");
        let e = max_err(&p.fraction, exact);
        println!("simple cubic, bounded box: max |phi - pi/6| = {e:.3e}");
        assert!(e < 1e-9, "max error {e}");
        // Every cell has a face on the z faces of the box.
        assert!(p.touches_wall.iter().all(|&t| t));

        // x and y periodic: only the z faces bound the cells.
        let p = packing_fractions(&c, &r, lo, hi, [true, true, false]).expect("voronoi");
        let e = max_err(&p.fraction, exact);
        println!("simple cubic, x-y periodic: max |phi - pi/6| = {e:.3e}");
        assert!(e < 1e-9, "max error {e}");
        assert!(p.touches_wall.iter().all(|&t| t));

        // Fully periodic, z period 2R (each sphere is its own z image): no wall at all.
        let p = packing_fractions(&c, &r, lo, hi, [true; 3]).expect("voronoi");
        let e = max_err(&p.fraction, exact);
        println!("simple cubic, fully periodic: max |phi - pi/6| = {e:.3e}");
        assert!(e < 1e-9, "max error {e}");
        assert!(p.touches_wall.iter().all(|&t| !t));

        // Only x bounded: exactly the first and last columns touch a wall.
        let p = packing_fractions(&c, &r, lo, hi, [false, true, true]).expect("voronoi");
        for (k, t) in p.touches_wall.iter().enumerate() {
            let i = k % n;
            assert_eq!(*t, i == 0 || i == n - 1, "particle {k}");
        }
    }

    #[test]
    fn hexagonal_layer_is_pi_over_3_sqrt3() {
        let (per_row, rows) = (6, 6);
        let dy = 3f64.sqrt() * R;
        let origin = Vec3::new(-0.004, 0.02, 0.0);
        let c = hexagonal_layer(per_row, rows, origin);
        let r = vec![R; c.len()];
        let lo = origin - Vec3::new(R, 0.5 * dy, R);
        let hi = lo + Vec3::new(2.0 * R * per_row as f64, dy * rows as f64, 2.0 * R);
        let exact = PI / (3.0 * 3f64.sqrt());
        assert!((exact - 0.604_599_788).abs() < 1e-9);

        // x and y periodic: every particle.
        let p = packing_fractions(&c, &r, lo, hi, [true, true, false]).expect("voronoi");
        let e = max_err(&p.fraction, exact);
        println!("hexagonal, x-y periodic: max |phi - pi/(3 sqrt 3)| = {e:.3e}");
        assert!(e < 1e-9, "max error {e}");

        // y bounded (z periodic, period 2R, so only the y faces can be walls): the first
        // and last rows touch the wall, the others are exact.
        let p = packing_fractions(&c, &r, lo, hi, [true, false, true]).expect("voronoi");
        let mut interior = Vec::new();
        for (k, t) in p.touches_wall.iter().enumerate() {
            let row = k / per_row;
            assert_eq!(*t, row == 0 || row == rows - 1, "particle {k}");
            if !t {
                interior.push(p.fraction[k]);
            }
        }
        assert_eq!(interior.len(), per_row * (rows - 2));
        let e = max_err(&interior, exact);
        println!("hexagonal, y bounded: interior max |phi - pi/(3 sqrt 3)| = {e:.3e}");
        assert!(e < 1e-9, "max error {e}");
        // The wall rows are clipped, but a wall at half the row spacing leaves them a
        // cell of the same area: half a hexagon plus a 2R x (sqrt(3)/2) R rectangle.
        let e = max_err(&p.fraction, exact);
        println!("hexagonal, y bounded: wall rows max |phi - pi/(3 sqrt 3)| = {e:.3e}");
        assert!(e < 1e-9, "max error {e}");
        // A wall closer to the centres than that shrinks the wall-row cells.
        let lo_near = lo + Vec3::new(0.0, 0.2 * dy, 0.0);
        let p = packing_fractions(&c, &r, lo_near, hi, [true, false, true]).expect("voronoi");
        let shrunk = 2.0 * R * 0.2 * dy * 2.0 * R;
        let v_hex = 2.0 * 3f64.sqrt() * R * R * 2.0 * R;
        for k in 0..per_row {
            let rel = (p.cell_volume[k] - (v_hex - shrunk)).abs() / v_hex;
            assert!(rel < 1e-12, "particle {k}: relative volume error {rel}");
        }
    }

    /// Random overlapping pack with polydisperse radii in `[lo, hi]`.
    fn random_pack(n: usize, lo: Vec3, hi: Vec3, seed: u64) -> (Vec<Vec3>, Vec<f64>) {
        let mut rng = Lcg(seed);
        let d = hi - lo;
        let spacing = (d.x * d.y * d.z / n as f64).cbrt();
        let mut c = Vec::with_capacity(n);
        let mut r = Vec::with_capacity(n);
        for _ in 0..n {
            c.push(lo + Vec3::new(d.x * rng.next(), d.y * rng.next(), d.z * rng.next()));
            r.push(spacing * (0.15 + 0.1 * rng.next()));
        }
        (c, r)
    }

    #[test]
    fn cell_volumes_fill_the_box() {
        let lo = Vec3::new(-1e-3, 2e-3, 0.0);
        let hi = Vec3::new(4e-3, 5e-3, 6e-3);
        let box_volume = (hi - lo).product();
        let (c, r) = random_pack(2000, lo, hi, 12345);
        for periodic in [[false; 3], [true, false, true], [true; 3]] {
            let p = packing_fractions(&c, &r, lo, hi, periodic).expect("voronoi");
            let sum: f64 = p.cell_volume.iter().sum();
            let rel = (sum / box_volume - 1.0).abs();
            println!("random pack, periodic {periodic:?}: |sum V / V_box - 1| = {rel:.3e}");
            assert!(rel < 1e-10, "relative error {rel}");
            assert!(p.fraction.iter().all(|f| f.is_finite() && *f > 0.0));
        }
    }

    #[test]
    fn radical_plane_between_unequal_spheres() {
        // Two spheres on the x axis in a box: the face between them is the radical
        // plane x* = (r1^2 - r2^2) / (4 a), not the bisector x = 0.
        let a = 1.0;
        let (r1, r2) = (0.9, 0.5);
        let c = [Vec3::new(-a, 0.0, 0.0), Vec3::new(a, 0.0, 0.0)];
        let lo = Vec3::new(-2.0, -1.0, -1.0);
        let hi = Vec3::new(2.0, 1.0, 1.0);
        let p = packing_fractions(&c, &[r1, r2], lo, hi, [false; 3]).expect("voronoi");
        let xs = (r1 * r1 - r2 * r2) / (4.0 * a);
        let v1 = (xs + 2.0) * 4.0;
        assert!(
            (p.cell_volume[0] - v1).abs() < 1e-12,
            "{}",
            p.cell_volume[0]
        );
        assert!((p.cell_volume[1] - (16.0 - v1)).abs() < 1e-12);
        let phi1 = 4.0 / 3.0 * PI * r1.powi(3) / v1;
        assert!((p.fraction[0] - phi1).abs() < 1e-12);

        // Equal radii: the ordinary Voronoi bisector.
        let p = packing_fractions(&c, &[0.7, 0.7], lo, hi, [false; 3]).expect("voronoi");
        assert!((p.cell_volume[0] - 8.0).abs() < 1e-12);
    }

    #[test]
    fn result_does_not_depend_on_the_length_unit() {
        // voro++'s tolerances are absolute; the scaling in `voro_scale` must make a pack in
        // metres, millimetres or kilometres give the same fractions.
        let lo = Vec3::new(-1.0, 0.0, 2.0);
        let hi = Vec3::new(3.0, 2.0, 5.0);
        let (c, r) = random_pack(500, lo, hi, 2024);
        let reference = packing_fractions(&c, &r, lo, hi, [true, false, false]).expect("voronoi");
        for unit in [1e-3, 1e-6, 1e3] {
            let cs: Vec<Vec3> = c.iter().map(|x| x * unit).collect();
            let rs: Vec<f64> = r.iter().map(|x| x * unit).collect();
            let p = packing_fractions(&cs, &rs, lo * unit, hi * unit, [true, false, false])
                .expect("voronoi");
            let e = p
                .fraction
                .iter()
                .zip(&reference.fraction)
                .map(|(a, b)| (a - b).abs() / b)
                .fold(0.0, f64::max);
            assert!(e < 1e-9, "unit {unit}: max relative difference {e}");
        }
    }

    #[test]
    fn periodic_centres_are_wrapped() {
        let (c, r) = random_pack(300, Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0), 7);
        let lo = Vec3::zeros();
        let hi = Vec3::new(1.0, 1.0, 1.0);
        let p = packing_fractions(&c, &r, lo, hi, [true; 3]).expect("voronoi");
        let shifted: Vec<Vec3> = c
            .iter()
            .enumerate()
            .map(|(i, x)| x + Vec3::new(i as f64 % 3.0 - 1.0, -2.0, 3.0))
            .collect();
        let q = packing_fractions(&shifted, &r, lo, hi, [true; 3]).expect("voronoi");
        assert!(
            max_err(
                &p.fraction
                    .iter()
                    .zip(&q.fraction)
                    .map(|(x, y)| x - y)
                    .collect::<Vec<_>>(),
                0.0
            ) < 1e-9
        );
    }

    #[test]
    fn errors_name_the_particle() {
        let lo = Vec3::zeros();
        let hi = Vec3::new(1.0, 1.0, 1.0);
        let c = vec![
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::new(0.2, 0.3, 0.4),
            Vec3::new(0.5, 1.7, 0.5),
        ];
        let r = vec![0.1; 3];
        match packing_fractions(&c, &r, lo, hi, [false; 3]) {
            Err(
                e @ VoronoiError::OutsideBox {
                    index: 2, axis: 1, ..
                },
            ) => {
                assert!(e.to_string().contains("particle 2"), "{e}");
            }
            other => panic!("expected OutsideBox for particle 2, got {other:?}"),
        }
        // The upper face itself is outside; periodic in y the same centre is fine.
        let on_face = vec![c[0], c[1], Vec3::new(0.5, 1.0, 0.5)];
        assert!(matches!(
            packing_fractions(&on_face, &r, lo, hi, [false; 3]),
            Err(VoronoiError::OutsideBox { index: 2, .. })
        ));
        assert!(packing_fractions(&c, &r, lo, hi, [false, true, false]).is_ok());

        assert!(matches!(
            packing_fractions(&c, &[0.1, -0.1, 0.1], lo, hi, [false; 3]),
            Err(VoronoiError::InvalidRadius { index: 1, .. })
        ));
        assert!(matches!(
            packing_fractions(&c, &r[..2], lo, hi, [false; 3]),
            Err(VoronoiError::LengthMismatch {
                centres: 3,
                radii: 2
            })
        ));
        let nan = vec![c[0], Vec3::new(f64::NAN, 0.1, 0.1), c[1]];
        assert!(matches!(
            packing_fractions(&nan, &r, lo, hi, [true; 3]),
            Err(VoronoiError::NonFiniteCentre { index: 1, .. })
        ));
        assert!(matches!(
            packing_fractions(&c, &r, lo, Vec3::new(1.0, 0.0, 1.0), [false; 3]),
            Err(VoronoiError::InvalidBox { axis: 1, .. })
        ));
        // Coincident centres: voro++ cannot give both a cell.
        let twins = vec![c[0], c[1], c[1]];
        assert!(matches!(
            packing_fractions(&twins, &r, lo, hi, [false; 3]),
            Err(VoronoiError::NoCell { .. })
        ));
        // No particle: empty result.
        let p = packing_fractions(&[], &[], lo, hi, [false; 3]).expect("empty");
        assert!(p.fraction.is_empty());
    }

    fn is_png(path: &Path) -> bool {
        let bytes = std::fs::read(path).expect("read png");
        bytes.len() > 1000 && bytes.starts_with(&[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a])
    }

    #[test]
    fn plot_writes_png() {
        let dir = std::env::temp_dir();

        // The two lattices of the paper (Eqs. A.5, A.6), x-y periodic.
        let n = 6;
        let c = square_layer(n, Vec3::zeros());
        let r = vec![R; c.len()];
        let lo = -Vec3::new(R, R, R);
        let hi = Vec3::new((2 * n - 1) as f64 * R, (2 * n - 1) as f64 * R, R);
        let p = packing_fractions(&c, &r, lo, hi, [true, true, false]).expect("voronoi");
        let path = dir.join("meniscus_voronoi_simple_cubic.png");
        plot_packing(
            &path,
            &c,
            &r,
            &p.fraction,
            (0, 1),
            "simple cubic layer, φ = π/6",
        )
        .expect("plot");
        assert!(is_png(&path));

        let dy = 3f64.sqrt() * R;
        let c = hexagonal_layer(6, 6, Vec3::zeros());
        let r = vec![R; c.len()];
        let lo = -Vec3::new(R, 0.5 * dy, R);
        let hi = lo + Vec3::new(12.0 * R, 6.0 * dy, 2.0 * R);
        let p = packing_fractions(&c, &r, lo, hi, [true, false, true]).expect("voronoi");
        let path = dir.join("meniscus_voronoi_hexagonal.png");
        plot_packing(
            &path,
            &c,
            &r,
            &p.fraction,
            (0, 1),
            "hexagonal layer, φ = π/(3√3), y bounded",
        )
        .expect("plot");
        assert!(is_png(&path));

        // A random polydisperse pack seen from the side.
        let lo = Vec3::zeros();
        let hi = Vec3::new(4e-3, 2e-3, 3e-3);
        let (c, r) = random_pack(400, lo, hi, 99);
        let p = packing_fractions(&c, &r, lo, hi, [true, true, false]).expect("voronoi");
        let path = dir.join("meniscus_voronoi_random_xz.png");
        plot_packing(&path, &c, &r, &p.fraction, (0, 2), "random pack, x-z").expect("plot");
        assert!(is_png(&path));

        assert!(plot_packing(&path, &c, &r, &p.fraction, (1, 1), "bad").is_err());
        assert!(plot_packing(&path, &c, &r[..3], &p.fraction, (0, 1), "bad").is_err());
    }
}
