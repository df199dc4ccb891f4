//! Why a run stopped: the drivers' error, gathering each module's own.
//! [`SimError::exit_code`] maps it to the CLI's exit status: 2 for bad input (the case,
//! the mesh, their combination), 1 for a failure while solving.

use crate::case::CaseError;
use crate::diagnosis::{NonFinite, Violation};
use crate::linalg::LinalgError;
use crate::mesh::MeshError;

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Bad case file.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// Bad mesh file.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// Case and mesh do not fit together (e.g. a patch without a condition).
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
    /// A field became NaN or infinite.
    #[error(transparent)]
    NonFinite(#[from] NonFinite),
    /// A step broke a constraint the solution must keep.
    #[error(transparent)]
    Constraint(Box<Violation>),
    /// Writing output failed.
    #[error("{path}: {source}")]
    Io {
        /// File or folder.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// XDMF/HDF5 output failed.
    #[error(transparent)]
    Output(#[from] crate::io::xdmf::IoError),
    /// A DEM step failed (names the particle).
    #[error(transparent)]
    Dem(#[from] crate::particles::dem::DemError),
    /// Writing particle output failed.
    #[error("particle output: {0}")]
    ParticleOutput(String),
    /// A validation ended outside its tolerance.
    #[error("validation: {0}")]
    Validation(String),
}

impl SimError {
    /// 2 for bad input (case, mesh, their combination), 1 for failures while solving.
    pub fn exit_code(&self) -> i32 {
        match self {
            SimError::Case(_) | SimError::Mesh(_) | SimError::Input(_) => 2,
            _ => 1,
        }
    }
}

impl From<Violation> for SimError {
    fn from(v: Violation) -> Self {
        SimError::Constraint(Box::new(v))
    }
}

impl From<LinalgError> for SimError {
    fn from(e: LinalgError) -> Self {
        SimError::Solver {
            stage: "linear algebra".into(),
            source: e,
        }
    }
}

impl From<crate::flow::FlowError> for SimError {
    fn from(e: crate::flow::FlowError) -> Self {
        use crate::flow::FlowError as E;
        match e {
            E::Input(m) => SimError::Input(m),
            E::Solver { stage, source } => SimError::Solver { stage, source },
            E::NonFinite(n) => SimError::NonFinite(n),
        }
    }
}

impl From<crate::coupling::CouplingError> for SimError {
    fn from(e: crate::coupling::CouplingError) -> Self {
        use crate::coupling::CouplingError as E;
        match e {
            E::Input(m) => SimError::Input(m),
            E::Solver { stage, source } => SimError::Solver { stage, source },
            E::Flow(f) => f.into(),
        }
    }
}

impl From<crate::evaporation::EvaporationError> for SimError {
    fn from(e: crate::evaporation::EvaporationError) -> Self {
        use crate::evaporation::EvaporationError as E;
        match e {
            E::Input(m) => SimError::Input(m),
            E::Solver { stage, source } => SimError::Solver { stage, source },
        }
    }
}

impl From<crate::interface::InterfaceError> for SimError {
    fn from(e: crate::interface::InterfaceError) -> Self {
        use crate::interface::InterfaceError as E;
        match e {
            E::Input(m) => SimError::Input(m),
        }
    }
}

impl From<crate::particles::scene::SceneError> for SimError {
    fn from(e: crate::particles::scene::SceneError) -> Self {
        use crate::particles::scene::SceneError as E;
        match e {
            E::Case(c) => SimError::Case(c),
            E::Mesh(m) => SimError::Mesh(m),
            E::Input(m) => SimError::Input(m),
        }
    }
}

impl From<crate::poisson::PoissonError> for SimError {
    fn from(e: crate::poisson::PoissonError) -> Self {
        use crate::poisson::PoissonError as E;
        match e {
            E::Input(m) => SimError::Input(m),
            E::Solver { stage, source } => SimError::Solver { stage, source },
            E::NonFinite(n) => SimError::NonFinite(n),
        }
    }
}
