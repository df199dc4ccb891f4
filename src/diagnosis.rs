//! What a failing step names: the cell or particle, the field or constraint, the value.
//!
//! Every effect's checks report through these types ([`NonFinite`] for a field that
//! turned NaN or infinite, [`Violation`] for a constraint the solution broke), so that
//! the time loop can stop any combination of effects with the same kind of message and
//! keep the last good state. They live below the physics: the mesh gives the cell's
//! global id, gmsh tag and centre ([`CellRef::of`]).

use crate::mesh::{Mesh, Vec3};

/// A cell as the user finds it: global id, gmsh element tag, centre.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CellRef {
    /// Global cell id.
    pub cell: usize,
    /// gmsh element tag (0 if unknown).
    pub element_tag: usize,
    /// Cell centre [m].
    pub centre: Vec3,
}

impl CellRef {
    /// Local cell `c` of `mesh`.
    pub fn of(mesh: &Mesh, c: usize) -> CellRef {
        CellRef {
            cell: mesh.global_id(c),
            element_tag: mesh.element_tag.get(c).copied().unwrap_or(0),
            centre: mesh.cell_centre.get(c).copied().unwrap_or_default(),
        }
    }
}

impl std::fmt::Display for CellRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cell {} (gmsh element {}, centre {:?})",
            self.cell,
            self.element_tag,
            [self.centre.x, self.centre.y, self.centre.z]
        )
    }
}

/// Where a check points.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Location {
    /// A mesh cell.
    Cell(CellRef),
    /// A particle: its permanent id and position [m].
    Particle {
        /// Permanent id.
        id: u64,
        /// Position [m].
        position: Vec3,
    },
    /// Nowhere in particular (a global quantity).
    #[default]
    Global,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Cell(c) => write!(f, "; worst in {c}"),
            Location::Particle { id, position } => write!(
                f,
                "; particle {id} at {:?}",
                [position.x, position.y, position.z]
            ),
            Location::Global => Ok(()),
        }
    }
}

/// A field became NaN or infinite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{stage}: field `{field}` is not finite in {cell}")]
pub struct NonFinite {
    /// Where it was detected (stage and step).
    pub stage: String,
    /// Field name.
    pub field: String,
    /// The first bad cell.
    pub cell: CellRef,
}

/// A step broke a constraint the solution must keep (continuity, bounds of the liquid
/// fraction, conservation).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("step {step} (t = {time:.6e}): {stage}: {constraint} = {value:.3e} exceeds {limit:.1e}{location}")]
pub struct Violation {
    /// Step number.
    pub step: usize,
    /// Time at the end of the step [s].
    pub time: f64,
    /// The stage whose result is checked (e.g. `flow`, `coupling correction`).
    pub stage: &'static str,
    /// Which constraint (e.g. `continuity error`).
    pub constraint: &'static str,
    /// Its value.
    pub value: f64,
    /// Its limit.
    pub limit: f64,
    /// Where the value is worst.
    pub location: Location,
}

/// The first owned cell of `values` (per-cell components `width`) that is not finite,
/// over all ranks: `None` when every value is finite. Collective.
pub fn first_non_finite(mesh: &Mesh, values: &[f64], width: usize) -> Option<CellRef> {
    let bad = (0..mesh.n_owned).find(|&c| {
        values[c * width..(c + 1) * width]
            .iter()
            .any(|v| !v.is_finite())
    });
    let any = mesh.max(if bad.is_some() { 1.0 } else { 0.0 }) > 0.0;
    if !any {
        return None;
    }
    // The lowest global id names it; ids travel as floats (exact below 2^53).
    let mine = bad.map_or(f64::INFINITY, |c| mesh.global_id(c) as f64);
    let id = -mesh.max(-mine);
    Some(CellRef::shared(
        mesh,
        bad.filter(|&c| mesh.global_id(c) as f64 == id),
    ))
}

impl CellRef {
    /// The cell one rank holds (`Some(local id)` there, `None` on the others), known to
    /// every rank. Collective.
    pub fn shared(mesh: &Mesh, local: Option<usize>) -> CellRef {
        let mut v = [0.0; 5];
        if let Some(c) = local {
            let r = CellRef::of(mesh, c);
            v = [
                r.cell as f64,
                r.element_tag as f64,
                r.centre.x,
                r.centre.y,
                r.centre.z,
            ];
        }
        let v = v.map(|x| mesh.sum(x));
        CellRef {
            cell: v[0] as usize,
            element_tag: v[1] as usize,
            centre: Vec3::new(v[2], v[3], v[4]),
        }
    }
}
