//! Particle insertion: explicit lists, lattices (simple cubic, hexagonal close packed) and
//! random non-overlapping packs, plus the checks every inserted set passes (no overlap
//! beyond a tolerance, inside the domain).
//!
//! Random packs use random sequential addition with a ChaCha8 generator seeded from the
//! case (reproducible on every platform and rank) and a cell grid for the overlap test,
//! O(N) for fractions well below the jamming limit (≲ 0.35 for monodisperse spheres).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::dem::{Domain, NewParticle};
use super::walls::{Wall, WallShape};
use super::Vec3;
use crate::case::particles::Lattice;

/// Why a set cannot be inserted. Names the particle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InsertError {
    /// Two particles overlap by more than the tolerance.
    #[error("{source_name}: particles {a} and {b} overlap by {overlap:.3e} m ({ratio:.3e} of the smaller radius; tolerance {tolerance:e})")]
    Overlap {
        /// Which insertion (case key).
        source_name: String,
        /// First particle (insertion order, 0-based).
        a: usize,
        /// Second particle.
        b: usize,
        /// Overlap [m].
        overlap: f64,
        /// Relative to the smaller radius.
        ratio: f64,
        /// Allowed ratio.
        tolerance: f64,
    },
    /// A particle outside the domain or behind a wall.
    #[error("{source_name}: particle {index} at {position:?} (radius {radius:e}) is {message}")]
    Outside {
        /// Which insertion.
        source_name: String,
        /// Particle (insertion order, 0-based).
        index: usize,
        /// Centre.
        position: [f64; 3],
        /// Radius.
        radius: f64,
        /// Where it is.
        message: String,
    },
    /// A random pack could not be completed.
    #[error("{source_name}: placed only {placed} of {wanted} particles in {attempts} attempts; the region is too full for random insertion (lower the count or enlarge the region)")]
    TooDense {
        /// Which insertion.
        source_name: String,
        /// Placed.
        placed: usize,
        /// Asked for.
        wanted: usize,
        /// Attempts made.
        attempts: usize,
    },
}

/// Centres of a lattice whose spheres of radius `r` fit in the box `[lo, hi]`
/// (a sphere fits if its centre is at least `r` from every face, to 1e-9 r). Along a
/// `periodic` axis the lattice instead tiles the period, which must then be a whole
/// number of lattice steps (two rows for the hexagonal y direction, two layers in z).
pub fn lattice(
    kind: Lattice,
    lo: Vec3,
    hi: Vec3,
    r: f64,
    spacing: f64,
    periodic: [bool; 3],
) -> Result<Vec<Vec3>, String> {
    let (step, pattern) = match kind {
        Lattice::SimpleCubic => (Vec3::repeat(spacing), [1usize; 3]),
        Lattice::HexagonalClosePacked => (
            Vec3::new(
                spacing,
                spacing * 3f64.sqrt() / 2.0,
                spacing * (2.0f64 / 3.0).sqrt(),
            ),
            [1, 2, 2],
        ),
        Lattice::Hexagonal => (
            Vec3::new(spacing, spacing * 3f64.sqrt() / 2.0, spacing),
            [1, 2, 1],
        ),
    };
    let axis = ["x", "y", "z"];
    let mut count = [0usize; 3];
    for a in 0..3 {
        let len = hi[a] - lo[a];
        if periodic[a] {
            let n = (len / step[a]).round();
            let whole = n as usize % pattern[a] == 0 && n >= 1.0;
            if (n * step[a] - len).abs() > 1e-9 * len || !whole {
                return Err(format!(
                    "the period along {} ({len:e} m) is not a whole number of lattice steps ({:e} m{})",
                    axis[a],
                    step[a],
                    if pattern[a] > 1 { ", an even number of them" } else { "" }
                ));
            }
            count[a] = n as usize;
        } else {
            count[a] = (((len - 2.0 * r) / step[a] + 1e-9).floor() as i64 + 1).max(0) as usize;
        }
    }
    let mut out = Vec::new();
    for k in 0..count[2] {
        // B layers sit over the centroids of the A triangles.
        let (ox, oy) = match kind {
            Lattice::HexagonalClosePacked if k % 2 == 1 => (0.5 * spacing, step[1] / 3.0),
            _ => (0.0, 0.0),
        };
        for j in 0..count[1] {
            let shift = match kind {
                Lattice::HexagonalClosePacked | Lattice::Hexagonal if j % 2 == 1 => 0.5 * spacing,
                _ => 0.0,
            };
            for i in 0..count[0] {
                let mut x = Vec3::new(
                    lo[0] + r + ox + shift + i as f64 * step[0],
                    lo[1] + r + oy + j as f64 * step[1],
                    lo[2] + r + k as f64 * step[2],
                );
                let mut inside = true;
                for a in 0..3 {
                    if periodic[a] {
                        x[a] = lo[a] + (x[a] - lo[a]).rem_euclid(hi[a] - lo[a]);
                    } else if x[a] > hi[a] - r + 1e-9 * r {
                        inside = false;
                    }
                }
                if inside {
                    out.push(x);
                }
            }
        }
    }
    Ok(out)
}

/// Random non-overlapping spheres in `[lo, hi]` (centres at least a radius from the
/// faces, except along periodic axes where the region spans the domain).
/// `radius` is drawn uniformly from `[r_min, r_max]`; velocities uniform in
/// `mean ± spread` per component. `existing` are spheres already placed (centre,
/// radius) to avoid.
#[allow(clippy::too_many_arguments)]
pub fn random_pack(
    source_name: &str,
    lo: Vec3,
    hi: Vec3,
    count: usize,
    r_min: f64,
    r_max: f64,
    seed: u64,
    mean: Vec3,
    spread: Vec3,
    domain: &Domain,
    max_attempts: usize,
) -> Result<Vec<(Vec3, f64, Vec3)>, InsertError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let len = domain.hi - domain.lo;
    let periodic_span =
        |a: usize| domain.periodic[a] && lo[a] <= domain.lo[a] && hi[a] >= domain.hi[a];
    let cell = 2.0 * r_max;
    let mut dims = [1usize; 3];
    for a in 0..3 {
        dims[a] = (((hi[a] - lo[a]) / cell).floor() as usize).clamp(1, 1 << 9);
    }
    let lin = |x: &Vec3| -> usize {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let f = ((x[a] - lo[a]) / (hi[a] - lo[a]) * dims[a] as f64).floor();
            c[a] = (f.max(0.0) as usize).min(dims[a] - 1);
        }
        (c[2] * dims[1] + c[1]) * dims[0] + c[0]
    };
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let mut placed: Vec<(Vec3, f64, Vec3)> = Vec::with_capacity(count);
    let mut attempts = 0;
    let reach_cells = |r: f64, a: usize| -> i64 {
        ((r + r_max) / ((hi[a] - lo[a]) / dims[a] as f64)).ceil() as i64
    };
    while placed.len() < count {
        if attempts >= max_attempts {
            return Err(InsertError::TooDense {
                source_name: source_name.to_string(),
                placed: placed.len(),
                wanted: count,
                attempts,
            });
        }
        attempts += 1;
        let r = if r_max > r_min {
            rng.random_range(r_min..=r_max)
        } else {
            r_min
        };
        let mut x = Vec3::zeros();
        for a in 0..3 {
            let (a0, a1) = if periodic_span(a) {
                (lo[a], hi[a])
            } else {
                (lo[a] + r, hi[a] - r)
            };
            if a1 < a0 {
                return Err(InsertError::TooDense {
                    source_name: source_name.to_string(),
                    placed: 0,
                    wanted: count,
                    attempts,
                });
            }
            x[a] = if a1 > a0 {
                rng.random_range(a0..a1)
            } else {
                a0
            };
        }
        let c = lin(&x);
        let cc = [
            c % dims[0],
            (c / dims[0]) % dims[1],
            c / (dims[0] * dims[1]),
        ];
        let mut free = true;
        'search: for dz in -reach_cells(r, 2)..=reach_cells(r, 2) {
            for dy in -reach_cells(r, 1)..=reach_cells(r, 1) {
                for dx in -reach_cells(r, 0)..=reach_cells(r, 0) {
                    let mut q = [0usize; 3];
                    for (a, o) in [dx, dy, dz].into_iter().enumerate() {
                        let v = cc[a] as i64 + o;
                        let m = dims[a] as i64;
                        if v < 0 || v >= m {
                            if periodic_span(a) {
                                q[a] = v.rem_euclid(m) as usize;
                            } else {
                                continue;
                            }
                        } else {
                            q[a] = v as usize;
                        }
                    }
                    for &k in &grid[(q[2] * dims[1] + q[1]) * dims[0] + q[0]] {
                        let (y, ry, _) = placed[k as usize];
                        let mut d = x - y;
                        for a in 0..3 {
                            if periodic_span(a) {
                                d[a] -= len[a] * (d[a] / len[a]).round();
                            }
                        }
                        if d.norm_squared() < (r + ry) * (r + ry) {
                            free = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if !free {
            continue;
        }
        let mut v = Vec3::zeros();
        for a in 0..3 {
            v[a] = mean[a]
                + if spread[a] > 0.0 {
                    rng.random_range(-spread[a]..=spread[a])
                } else {
                    0.0
                };
        }
        grid[c].push(placed.len() as u32);
        placed.push((x, r, v));
    }
    Ok(placed)
}

/// Checks a set before it enters the simulation: every sphere inside the domain (on
/// non-periodic axes), in front of every plane wall, and no two overlapping by more
/// than `tolerance` of the smaller radius.
pub fn check(
    source_name: &str,
    particles: &[NewParticle],
    domain: &Domain,
    walls: &[Wall],
    tolerance: f64,
) -> Result<(), InsertError> {
    let len = domain.hi - domain.lo;
    for (k, p) in particles.iter().enumerate() {
        let outside = |message: String| InsertError::Outside {
            source_name: source_name.to_string(),
            index: k,
            position: p.x.into(),
            radius: p.radius,
            message,
        };
        for a in 0..3 {
            if domain.periodic[a] {
                continue;
            }
            let axis = ["x", "y", "z"][a];
            if p.x[a] - p.radius < domain.lo[a] - tolerance * p.radius
                || p.x[a] + p.radius > domain.hi[a] + tolerance * p.radius
            {
                return Err(outside(format!(
                    "outside the domain along {axis} ([{}, {}])",
                    domain.lo[a], domain.hi[a]
                )));
            }
        }
        for w in walls {
            if let WallShape::Plane { point, normal } = &w.shape {
                let d = (p.x - point).dot(normal);
                if d < p.radius * (1.0 - tolerance) {
                    return Err(outside(format!(
                        "{} wall `{}` (distance {d:.3e} m < radius)",
                        if d < 0.0 { "behind" } else { "cut by" },
                        w.name
                    )));
                }
            }
        }
    }
    // Overlaps through a cell grid (wrapped along periodic axes), O(N).
    let r_max = particles.iter().map(|p| p.radius).fold(0.0, f64::max);
    if particles.len() < 2 || r_max <= 0.0 {
        return Ok(());
    }
    let mut lo = particles[0].x;
    let mut hi = particles[0].x;
    for p in particles {
        lo = lo.inf(&p.x);
        hi = hi.sup(&p.x);
    }
    for a in 0..3 {
        if domain.periodic[a] {
            lo[a] = domain.lo[a];
            hi[a] = domain.hi[a];
        }
    }
    let cell = 2.0 * r_max;
    let mut dims = [1usize; 3];
    for a in 0..3 {
        let n = ((hi[a] - lo[a]) / cell).floor() as usize;
        dims[a] = if domain.periodic[a] { n } else { n + 1 }.clamp(1, 1 << 9);
    }
    // Cells at least a diameter wide: 2 R_max, or the period split evenly.
    let csize: [f64; 3] = [0, 1, 2].map(|a| {
        if domain.periodic[a] {
            len[a] / dims[a] as f64
        } else {
            cell
        }
    });
    let coord = |x: &Vec3| -> [usize; 3] {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let mut v = x[a] - lo[a];
            if domain.periodic[a] {
                v = v.rem_euclid(len[a]);
            }
            c[a] = ((v / csize[a]).floor().max(0.0) as usize).min(dims[a] - 1);
        }
        c
    };
    let mut grid: std::collections::HashMap<[usize; 3], Vec<usize>> = Default::default();
    for (k, p) in particles.iter().enumerate() {
        grid.entry(coord(&p.x)).or_default().push(k);
    }
    let overlap_of = |k: usize, m: usize| -> Result<(), InsertError> {
        let (p, o) = (&particles[k], &particles[m]);
        let mut d = p.x - o.x;
        for a in 0..3 {
            if domain.periodic[a] {
                d[a] -= len[a] * (d[a] / len[a]).round();
            }
        }
        let overlap = p.radius + o.radius - d.norm();
        let rmin = p.radius.min(o.radius);
        if overlap > tolerance * rmin {
            return Err(InsertError::Overlap {
                source_name: source_name.to_string(),
                a: k.min(m),
                b: k.max(m),
                overlap,
                ratio: overlap / rmin,
                tolerance,
            });
        }
        Ok(())
    };
    for (k, p) in particles.iter().enumerate() {
        let c = coord(&p.x);
        let mut seen: Vec<[usize; 3]> = Vec::with_capacity(27);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let mut q = [0usize; 3];
                    let mut inside = true;
                    for (a, o) in [dx, dy, dz].into_iter().enumerate() {
                        let v = c[a] as i64 + o;
                        let n = dims[a] as i64;
                        if domain.periodic[a] {
                            q[a] = v.rem_euclid(n) as usize;
                        } else if (0..n).contains(&v) {
                            q[a] = v as usize;
                        } else {
                            inside = false;
                        }
                    }
                    if !inside || seen.contains(&q) {
                        continue;
                    }
                    seen.push(q);
                    for &m in grid.get(&q).map(|v| v.as_slice()).unwrap_or(&[]) {
                        if m > k {
                            overlap_of(k, m)?;
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn domain(periodic: [bool; 3]) -> Domain {
        Domain {
            lo: Vec3::zeros(),
            hi: Vec3::new(0.01, 0.01, 0.01),
            periodic,
        }
    }

    fn new(x: Vec3, r: f64) -> NewParticle {
        NewParticle {
            x,
            v: Vec3::zeros(),
            w: Vec3::zeros(),
            radius: r,
            material: 0,
            prescribed: false,
        }
    }

    #[test]
    fn lattices_touch_without_overlap() {
        let r = 0.5e-3;
        let sc = lattice(
            Lattice::SimpleCubic,
            Vec3::zeros(),
            Vec3::new(0.01, 0.01, 0.001),
            r,
            2.0 * r,
            [false; 3],
        )
        .unwrap();
        assert_eq!(sc.len(), 100);
        let hcp = lattice(
            Lattice::HexagonalClosePacked,
            Vec3::zeros(),
            Vec3::new(0.01, 0.01, 0.01),
            r,
            2.0 * r,
            [false; 3],
        )
        .unwrap();
        let ps: Vec<NewParticle> = hcp.iter().map(|&x| new(x, r)).collect();
        check("hcp", &ps, &domain([false; 3]), &[], 1e-9).unwrap();
        // Nearest neighbours touch: 12 in the bulk.
        let c = hcp
            .iter()
            .position(|x| (x - Vec3::new(0.005, 0.005, 0.005)).norm() < 0.8e-3)
            .unwrap();
        let touching = hcp
            .iter()
            .filter(|x| ((*x - hcp[c]).norm() - 2.0 * r).abs() < 1e-12)
            .count();
        assert_eq!(touching, 12);
        // Solid fraction of the bulk tends to π/(3√2) = 0.7405.
        let v = hcp.len() as f64 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / 1e-6;
        assert!(v > 0.55 && v < 0.7405, "{v}");
    }

    #[test]
    fn periodic_lattice_tiles_the_period() {
        let r = 0.5e-3;
        let dy = 3f64.sqrt() / 2.0 * 1e-3;
        let hi = Vec3::new(6e-3, 4.0 * dy, 1e-3);
        let hcp = lattice(
            Lattice::Hexagonal,
            Vec3::zeros(),
            hi,
            r,
            2.0 * r,
            [true, true, true],
        )
        .unwrap();
        assert_eq!(hcp.len(), 24);
        let d = Domain {
            lo: Vec3::zeros(),
            hi,
            periodic: [true; 3],
        };
        let ps: Vec<NewParticle> = hcp.iter().map(|&x| new(x, r)).collect();
        check("hcp", &ps, &d, &[], 1e-9).unwrap();
        let e = lattice(
            Lattice::HexagonalClosePacked,
            Vec3::zeros(),
            Vec3::new(6e-3, 3.0 * dy, 1e-3),
            r,
            2.0 * r,
            [false, true, false],
        )
        .unwrap_err();
        assert!(e.contains("along y") && e.contains("even"), "{e}");
    }

    #[test]
    fn random_pack_is_reproducible_and_disjoint() {
        let d = domain([true, false, false]);
        let go = || {
            random_pack(
                "r",
                d.lo,
                d.hi,
                300,
                2e-4,
                3e-4,
                7,
                Vec3::zeros(),
                Vec3::new(0.1, 0.1, 0.1),
                &d,
                100000,
            )
            .unwrap()
        };
        let a = go();
        assert_eq!(a, go());
        let ps: Vec<NewParticle> = a.iter().map(|&(x, r, _)| new(x, r)).collect();
        check("r", &ps, &d, &[], 1e-12).unwrap();
        // One particle moved to touch another across a cell (or the periodic x) boundary
        // is found, whichever pair it is.
        for (i, j) in [(0, 299), (17, 150), (250, 3)] {
            let mut moved = ps.clone();
            let dir = Vec3::new(1.0, 0.3, -0.2).normalize();
            let mut x = moved[j].x + dir * (moved[j].radius + moved[i].radius) * 0.9;
            x.x = d.lo.x + (x.x - d.lo.x).rem_euclid(d.hi.x - d.lo.x);
            x.y = x.y.clamp(d.lo.y + 3e-4, d.hi.y - 3e-4);
            x.z = x.z.clamp(d.lo.z + 3e-4, d.hi.z - 3e-4);
            moved[i].x = x;
            let e = check("r", &moved, &d, &[], 1e-12).unwrap_err().to_string();
            assert!(e.contains("overlap"), "{e}");
        }
        assert!(a.iter().all(|&(_, r, _)| (2e-4..=3e-4).contains(&r)));
        assert!(a.iter().all(|&(_, _, v)| v.x.abs() <= 0.1));
    }

    #[test]
    fn overlap_and_outside_are_named() {
        let d = domain([false; 3]);
        let ps = [
            new(Vec3::new(0.005, 0.005, 0.005), 1e-3),
            new(Vec3::new(0.0065, 0.005, 0.005), 1e-3),
        ];
        let e = check("particles.insert[0]", &ps, &d, &[], 1e-6)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("particles.insert[0]") && e.contains("particles 0 and 1 overlap"),
            "{e}"
        );
        let ps = [new(Vec3::new(0.0095, 0.005, 0.005), 1e-3)];
        let e = check("list", &ps, &d, &[], 1e-6).unwrap_err().to_string();
        assert!(
            e.contains("particle 0") && e.contains("outside the domain along x"),
            "{e}"
        );
        // Across a periodic boundary.
        let d = domain([true, false, false]);
        let ps = [
            new(Vec3::new(0.0005, 0.005, 0.005), 1e-3),
            new(Vec3::new(0.0095, 0.005, 0.005), 1e-3),
        ];
        assert!(check("p", &ps, &d, &[], 1e-6)
            .unwrap_err()
            .to_string()
            .contains("overlap"));
    }

    #[test]
    fn too_dense_random_pack_fails_clearly() {
        let d = domain([false; 3]);
        let e = random_pack(
            "dense",
            d.lo,
            d.hi,
            5000,
            5e-4,
            5e-4,
            1,
            Vec3::zeros(),
            Vec3::zeros(),
            &d,
            20000,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("dense") && e.contains("too full"), "{e}");
    }
}
