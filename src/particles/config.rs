//! The `[particles]` section of a case file built into a DEM scene: materials, pair
//! laws, walls, the domain, insertion, van der Waals, the DEM time step and output. The
//! schema (and its TOML example) is [`crate::case::particles`].
//!
//! Every value is checked here, before anything is built; errors name the file, the
//! line and the key, and for materials and particles their name or number.

// `!(x > 0.0)` is meant: it rejects NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::collections::BTreeMap;

use super::contact::van_der_waals::VanDerWaals;
use super::dem::{Constraint, DemSetup, Domain, NewParticle};
use super::insertion;
use super::material::{Material, PairLaw};
use super::walls::{Wall, WallShape};
use super::Vec3;
use crate::case::particles::{InsertKind, ParticleOutputSection, ParticlesSection};

/// A DEM scene ready to build: setup, particles and output settings.
#[derive(Debug)]
pub struct DemScene {
    /// Engine setup.
    pub setup: DemSetup,
    /// Particles to insert at t = 0.
    pub particles: Vec<NewParticle>,
    /// Rayleigh step of the inserted particles (Eq. 46, no safety factor) [s].
    pub rayleigh_dt: f64,
    /// Why dt has its value (logged).
    pub dt_reason: String,
    /// A warning when the given dt exceeds the safe one.
    pub dt_warning: Option<String>,
    /// Output.
    pub output: ParticleOutputSection,
}

/// Where a value came from, for messages: (line, key, message).
pub type Invalid = (usize, String, String);

/// What the mesh offers the particles: its patches (for walls) and its box and periodic
/// translations (when there is no `[particles.domain]`).
pub struct MeshInfo<'a> {
    /// The raw mesh.
    pub raw: &'a crate::mesh::raw::RawMesh,
    /// Periodic translations of the `[mesh] periodic` pairs [m].
    pub periodic: Vec<Vec3>,
}

fn axis(name: &str) -> Option<usize> {
    match name {
        "x" => Some(0),
        "y" => Some(1),
        "z" => Some(2),
        _ => None,
    }
}

/// Validates `[particles]` and builds the scene. `line(offset)` maps a byte offset of
/// the case text to its line. `fixed_bodies`: the case has `[[coupling.fixed]]`, whose
/// materials these are, so a scene without particles is allowed (its DEM step is then
/// unbounded: one sub-step per CFD step).
pub fn build(
    s: &ParticlesSection,
    mesh: Option<&MeshInfo>,
    line: &dyn Fn(usize) -> usize,
    fixed_bodies: bool,
) -> Result<DemScene, Invalid> {
    let at = |span: std::ops::Range<usize>, key: &str, msg: String| {
        (line(span.start), key.to_string(), msg)
    };
    let top = |key: &str, msg: String| (0usize, format!("particles.{key}"), msg);

    // Materials.
    if s.material.is_empty() {
        return Err(top(
            "material",
            "at least one [[particles.material]] is needed".into(),
        ));
    }
    let mut materials = Vec::new();
    let mut index: BTreeMap<String, u32> = BTreeMap::new();
    for (k, m) in s.material.iter().enumerate() {
        let mat = Material {
            name: m.get_ref().name.clone(),
            density: m.get_ref().density,
            youngs_modulus: m.get_ref().youngs_modulus,
            poisson_ratio: m.get_ref().poisson_ratio,
        };
        mat.validate()
            .map_err(|e| at(m.span(), &format!("particles.material[{k}]"), e.to_string()))?;
        if index.insert(mat.name.clone(), k as u32).is_some() {
            return Err(at(
                m.span(),
                &format!("particles.material[{k}].name"),
                format!("material `{}` defined twice", mat.name),
            ));
        }
        materials.push(mat);
    }
    let names = || index.keys().cloned().collect::<Vec<_>>().join(", ");
    let find = |name: &str, span: std::ops::Range<usize>, key: &str| -> Result<u32, Invalid> {
        index.get(name).copied().ok_or_else(|| {
            at(
                span,
                key,
                format!("unknown material `{name}` (materials: {})", names()),
            )
        })
    };
    // Pair laws.
    let default_law = s.contact.as_ref().map(|c| PairLaw {
        restitution: c.restitution,
        friction: c.friction,
        rolling_friction: c.rolling_friction,
    });
    let nm = materials.len();
    let mut laws: Vec<Option<PairLaw>> = vec![default_law; nm * nm];
    for (k, p) in s.pair.iter().enumerate() {
        let key = format!("particles.pair[{k}]");
        let a = find(&p.get_ref().materials[0], p.span(), &key)?;
        let b = find(&p.get_ref().materials[1], p.span(), &key)?;
        let base = default_law.unwrap_or(PairLaw {
            restitution: f64::NAN,
            friction: 0.0,
            rolling_friction: 0.0,
        });
        let law = PairLaw {
            restitution: p.get_ref().restitution.unwrap_or(base.restitution),
            friction: p.get_ref().friction.unwrap_or(base.friction),
            rolling_friction: p
                .get_ref()
                .rolling_friction
                .unwrap_or(base.rolling_friction),
        };
        laws[a as usize * nm + b as usize] = Some(law);
        laws[b as usize * nm + a as usize] = Some(law);
    }
    let mut resolved = Vec::with_capacity(nm * nm);
    for a in 0..nm {
        for b in 0..nm {
            let pair = format!("{}/{}", materials[a].name, materials[b].name);
            let law = laws[a * nm + b].ok_or_else(|| {
                top("contact", format!("no contact law for the pair {pair}: add [particles.contact] or a [[particles.pair]]"))
            })?;
            law.validate(&pair)
                .map_err(|e| top("contact", e.to_string()))?;
            resolved.push(law);
        }
    }

    // Domain.
    let domain = match (&s.domain, mesh) {
        (Some(d), _) => {
            let mut periodic = [false; 3];
            for p in &d.periodic {
                let a = axis(p).ok_or_else(|| {
                    top("domain.periodic", format!("`{p}` is not an axis (x, y, z)"))
                })?;
                periodic[a] = true;
            }
            for a in 0..3 {
                if !(d.max[a] > d.min[a]) {
                    return Err(top(
                        "domain",
                        format!(
                            "max must exceed min along every axis (got {:?} to {:?})",
                            d.min, d.max
                        ),
                    ));
                }
            }
            Domain {
                lo: Vec3::from(d.min),
                hi: Vec3::from(d.max),
                periodic,
            }
        }
        (None, Some(m)) => {
            let mut lo = Vec3::repeat(f64::INFINITY);
            let mut hi = Vec3::repeat(f64::NEG_INFINITY);
            for x in &m.raw.nodes {
                lo = lo.inf(x);
                hi = hi.sup(x);
            }
            let mut periodic = [false; 3];
            for t in &m.periodic {
                let a = t.iamax();
                let off = t.norm() - t[a].abs();
                if off > 1e-9 * t.norm()
                    || ((t[a].abs() - (hi[a] - lo[a])).abs() > 1e-6 * (hi[a] - lo[a]))
                {
                    return Err(top("domain", format!("the mesh's periodic translation {:?} is not the box length along an axis: give [particles.domain]", t.as_slice())));
                }
                periodic[a] = true;
            }
            Domain { lo, hi, periodic }
        }
        (None, None) => {
            return Err(top(
                "domain",
                "a [particles.domain] box is needed (or a [mesh])".into(),
            ))
        }
    };

    // Walls.
    let mut walls = Vec::new();
    if let Some(d) = &s.domain {
        if let Some(mat) = &d.walls {
            let m = find(mat, 0..0, "particles.domain.walls")?;
            walls.extend(super::walls::box_planes(&domain, m));
        }
    }
    for (k, w) in s.wall.iter().enumerate() {
        let key = format!("particles.wall[{k}]");
        let ws = w.get_ref();
        let m = find(&ws.material, w.span(), &format!("{key}.material"))?;
        let shape = match (&ws.plane, ws.patches.is_empty()) {
            (Some(p), true) => {
                let n = Vec3::from(p.normal);
                if !(n.norm() > 0.0) {
                    return Err(at(
                        w.span(),
                        &format!("{key}.plane.normal"),
                        "must not be zero".into(),
                    ));
                }
                WallShape::Plane {
                    point: Vec3::from(p.point),
                    normal: n.normalize(),
                }
            }
            (None, false) => {
                let Some(mi) = mesh else {
                    return Err(at(
                        w.span(),
                        &format!("{key}.patches"),
                        "mesh patches need a [mesh] section".into(),
                    ));
                };
                let mw = super::mesh_wall::MeshWall::from_raw(mi.raw, &ws.name, &ws.patches)
                    .map_err(|e| at(w.span(), &format!("{key}.patches"), e.to_string()))?;
                WallShape::Mesh(Box::new(mw))
            }
            _ => {
                return Err(at(
                    w.span(),
                    &key,
                    format!(
                        "wall `{}` needs exactly one of `plane` and `patches`",
                        ws.name
                    ),
                ));
            }
        };
        walls.push(Wall {
            name: ws.name.clone(),
            material: m,
            shape,
        });
    }

    // Van der Waals.
    let van_der_waals = match &s.van_der_waals {
        None => None,
        Some(v) => {
            let key = "particles.van_der_waals";
            let vs = v.get_ref();
            if !(vs.cutoff > 0.0) {
                return Err(at(
                    v.span(),
                    &format!("{key}.cutoff"),
                    format!("must be > 0 (got {})", vs.cutoff),
                ));
            }
            if !(vs.range > vs.cutoff) {
                return Err(at(
                    v.span(),
                    &format!("{key}.range"),
                    format!("must exceed the cutoff {} (got {})", vs.cutoff, vs.range),
                ));
            }
            let hamaker = match (vs.hamaker_constant, vs.surface_energy) {
                (Some(h), None) => h,
                (None, Some(g)) => VanDerWaals::hamaker_from_surface_energy(g, vs.cutoff),
                _ => {
                    return Err(at(
                        v.span(),
                        key,
                        "give exactly one of hamaker_constant and surface_energy".into(),
                    ));
                }
            };
            if !(hamaker > 0.0) {
                return Err(at(
                    v.span(),
                    key,
                    format!("the Hamaker constant must be > 0 (got {hamaker})"),
                ));
            }
            Some(VanDerWaals {
                hamaker,
                h_min: vs.cutoff,
                range: vs.range,
            })
        }
    };

    // Motion constraint.
    let constraint = match &s.motion_axes {
        None => Constraint::FREE,
        Some(list) => {
            let mut free = [false; 3];
            for name in list.get_ref() {
                let a = axis(name).ok_or_else(|| {
                    at(
                        list.span(),
                        "particles.motion_axes",
                        format!("`{name}` is not an axis (x, y, z)"),
                    )
                })?;
                free[a] = true;
            }
            if !free.iter().any(|&f| f) {
                return Err(at(
                    list.span(),
                    "particles.motion_axes",
                    "needs at least one axis".into(),
                ));
            }
            Constraint::axes(free)
        }
    };

    // Insertion.
    let mut particles: Vec<NewParticle> = Vec::new();
    for (k, ins) in s.insert.iter().enumerate() {
        let key = format!("particles.insert[{k}]");
        let is = ins.get_ref();
        let bad = |field: &str, msg: String| at(ins.span(), &format!("{key}.{field}"), msg);
        let m = find(&is.material, ins.span(), &format!("{key}.material"))?;
        let radius = |req: bool| -> Result<f64, Invalid> {
            match is.radius {
                Some(r) if r > 0.0 => Ok(r),
                Some(r) => Err(bad("radius", format!("must be > 0 (got {r})"))),
                None if req => Err(bad("radius", "is required".into())),
                None => Ok(0.0),
            }
        };
        let lo = is.min.map(Vec3::from).unwrap_or(domain.lo);
        let hi = is.max.map(Vec3::from).unwrap_or(domain.hi);
        let mut new = Vec::new();
        match is.kind {
            InsertKind::List => {
                let r = radius(true)?;
                if is.positions.is_empty() {
                    return Err(bad("positions", "a list insertion needs positions".into()));
                }
                for (name, list) in [
                    ("velocities", &is.velocities),
                    ("angular_velocities", &is.angular_velocities),
                ] {
                    if !list.is_empty() && list.len() != is.positions.len() {
                        return Err(bad(
                            name,
                            format!(
                                "has {} entries for {} positions",
                                list.len(),
                                is.positions.len()
                            ),
                        ));
                    }
                }
                for (i, x) in is.positions.iter().enumerate() {
                    new.push(NewParticle {
                        x: Vec3::from(*x),
                        v: is
                            .velocities
                            .get(i)
                            .map(|v| Vec3::from(*v))
                            .unwrap_or_default(),
                        w: is
                            .angular_velocities
                            .get(i)
                            .map(|v| Vec3::from(*v))
                            .unwrap_or_default(),
                        radius: r,
                        material: m,
                        prescribed: is.prescribed,
                    });
                }
            }
            InsertKind::Lattice => {
                let r = radius(true)?;
                let kind = is.lattice.ok_or_else(|| {
                    bad(
                        "lattice",
                        "is required (simple_cubic, hexagonal_close_packed)".into(),
                    )
                })?;
                let spacing = is.spacing.unwrap_or(2.0 * r);
                if spacing < 2.0 * r * (1.0 - 1e-12) {
                    return Err(bad(
                        "spacing",
                        format!("{spacing} is less than a diameter {}", 2.0 * r),
                    ));
                }
                let periodic = [0, 1, 2]
                    .map(|a| domain.periodic[a] && lo[a] <= domain.lo[a] && hi[a] >= domain.hi[a]);
                let centres = insertion::lattice(kind, lo, hi, r, spacing, periodic)
                    .map_err(|m| bad("lattice", m))?;
                for x in centres {
                    new.push(NewParticle {
                        x,
                        v: Vec3::from(is.velocity),
                        w: Vec3::zeros(),
                        radius: r,
                        material: m,
                        prescribed: is.prescribed,
                    });
                }
                if new.is_empty() {
                    return Err(bad("min", "the lattice region holds no sphere".into()));
                }
            }
            InsertKind::Random => {
                let (r0, r1) = match (is.radius, is.radius_range) {
                    (Some(_), None) => {
                        let r = radius(true)?;
                        (r, r)
                    }
                    (None, Some([a, b])) if a > 0.0 && b >= a => (a, b),
                    (None, Some(rr)) => {
                        return Err(bad(
                            "radius_range",
                            format!("needs 0 < min <= max (got {rr:?})"),
                        ))
                    }
                    _ => {
                        return Err(bad(
                            "radius",
                            "give exactly one of radius and radius_range".into(),
                        ))
                    }
                };
                let vol = (hi - lo).iter().product::<f64>();
                let count = match (is.count, is.solid_fraction) {
                    (Some(n), None) => n,
                    (None, Some(phi)) if phi > 0.0 && phi < 0.5 => {
                        let rm = 0.5 * (r0 + r1);
                        (phi * vol / (4.0 / 3.0 * std::f64::consts::PI * rm.powi(3))).round()
                            as usize
                    }
                    (None, Some(phi)) => {
                        return Err(bad(
                            "solid_fraction",
                            format!("must be in (0, 0.5) for random insertion (got {phi})"),
                        ))
                    }
                    _ => {
                        return Err(bad(
                            "count",
                            "give exactly one of count and solid_fraction".into(),
                        ))
                    }
                };
                let placed = insertion::random_pack(
                    &key,
                    lo,
                    hi,
                    count,
                    r0,
                    r1,
                    is.seed,
                    Vec3::from(is.velocity),
                    Vec3::from(is.velocity_spread),
                    &domain,
                    is.max_attempts.unwrap_or(1000 * count.max(1)),
                )
                .map_err(|e| bad("count", e.to_string()))?;
                for (x, r, v) in placed {
                    new.push(NewParticle {
                        x,
                        v,
                        w: Vec3::zeros(),
                        radius: r,
                        material: m,
                        prescribed: is.prescribed,
                    });
                }
            }
        }
        insertion::check(&key, &new, &domain, &walls, s.overlap_tolerance)
            .map_err(|e| at(ins.span(), &key, e.to_string()))?;
        particles.extend(new);
    }
    if s.insert.len() > 1 {
        insertion::check(
            "particles.insert (all)",
            &particles,
            &domain,
            &walls,
            s.overlap_tolerance,
        )
        .map_err(|e| top("insert", e.to_string()))?;
    }
    if particles.is_empty() && !fixed_bodies {
        return Err(top(
            "insert",
            "no particles: add a [[particles.insert]] (or a [[coupling.fixed]] body)".into(),
        ));
    }

    // Time step: the one place the DEM step is decided.
    let mut rayleigh_dt = f64::INFINITY;
    for p in &particles {
        rayleigh_dt = rayleigh_dt.min(materials[p.material as usize].rayleigh_time(p.radius));
    }
    if !(s.rayleigh_safety > 0.0 && s.rayleigh_safety <= 1.0) {
        return Err(top(
            "rayleigh_safety",
            format!("must be in (0, 1] (got {})", s.rayleigh_safety),
        ));
    }
    let mut safe = s.rayleigh_safety * rayleigh_dt;
    let mut reason = format!(
        "{} x Rayleigh time {:.4e} s (Eq. 46)",
        s.rayleigh_safety, rayleigh_dt
    );
    if let Some(v) = s.impact_velocity {
        if !(v > 0.0) {
            return Err(top("impact_velocity", format!("must be > 0 (got {v})")));
        }
        let tc = hertz_duration_min(&particles, &materials, &resolved, &walls, v);
        let t = tc / s.steps_per_contact;
        if t < safe {
            safe = t;
            reason = format!(
                "Hertz contact {tc:.4e} s at {v} m/s / {} steps",
                s.steps_per_contact
            );
        }
    }
    let (dt, dt_reason, dt_warning) = match &s.dt {
        Some(d) => {
            let dt = *d.get_ref();
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(at(
                    d.span(),
                    "particles.dt",
                    format!("must be > 0 (got {dt})"),
                ));
            }
            let warn = (dt > safe * (1.0 + 1e-12)).then(|| {
                format!("particles.dt = {dt:.4e} s exceeds the safe step {safe:.4e} s ({reason}); it is {:.3} of the Rayleigh time", dt / rayleigh_dt)
            });
            (dt, "given (particles.dt)".to_string(), warn)
        }
        None => (safe, reason, None),
    };
    if !(s.max_overlap > 0.0) {
        return Err(top(
            "max_overlap",
            format!("must be > 0 (got {})", s.max_overlap),
        ));
    }
    if let Some(i) = s.output.interval {
        if !(i > 0.0) {
            return Err(top("output.interval", format!("must be > 0 (got {i})")));
        }
    }
    if !(s.fluid_density >= 0.0) {
        return Err(top(
            "fluid_density",
            format!("must be >= 0 (got {})", s.fluid_density),
        ));
    }
    Ok(DemScene {
        setup: DemSetup {
            materials,
            laws: resolved,
            walls,
            domain,
            gravity: Vec3::from(s.gravity),
            fluid_density: s.fluid_density,
            van_der_waals,
            constraint,
            dt,
            skin: s.skin,
            max_overlap: s.max_overlap,
            predict_velocity: s.velocity_prediction,
        },
        particles,
        rayleigh_dt,
        dt_reason,
        dt_warning,
        output: s.output.clone(),
    })
}

/// Hertz contact duration of two equal spheres (or a sphere on a wall) approaching at
/// `v`: $t_c = 2.9432\,(15m^*/(16E^*\sqrt{R^*}))^{2/5} v^{-1/5}$ [s].
pub fn hertz_duration(m_eff: f64, r_eff: f64, e_star: f64, v: f64) -> f64 {
    2.9432751843247047 * (15.0 * m_eff / (16.0 * e_star * r_eff.sqrt())).powf(0.4) * v.powf(-0.2)
}

fn hertz_duration_min(
    particles: &[NewParticle],
    materials: &[Material],
    laws: &[PairLaw],
    walls: &[Wall],
    v: f64,
) -> f64 {
    let nm = materials.len();
    let mut t = f64::INFINITY;
    let mut seen = std::collections::BTreeSet::new();
    for p in particles {
        if !seen.insert((p.material, p.radius.to_bits())) {
            continue;
        }
        let rho = materials[p.material as usize].density;
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3);
        let a = &materials[p.material as usize];
        let e_pp = super::material::PairProps::new(
            a,
            a,
            &laws[p.material as usize * nm + p.material as usize],
        )
        .e_star;
        t = t.min(hertz_duration(0.5 * m, 0.5 * p.radius, e_pp, v));
        for w in walls {
            let b = &materials[w.material as usize];
            let e_pw = super::material::PairProps::new(
                a,
                b,
                &laws[p.material as usize * nm + w.material as usize],
            )
            .e_star;
            t = t.min(hertz_duration(m, p.radius, e_pw, v));
        }
    }
    t
}
