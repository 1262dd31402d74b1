//! The FPM engine: particles, neighbours, least-squares operators, linear solvers, the
//! projection step, diagnostics and checkpoints. Knows nothing of HTTP or async.

pub mod checkpoint;
pub mod diagnostics;
pub mod domain;
pub mod drop_shape;
pub mod frame;
pub mod guards;
pub mod least_squares;
pub mod linear_solver;
pub mod management;
pub mod neighbours;
pub mod ordering;
pub mod particles;
pub mod poisson;
pub mod pressure;
pub mod quality;
pub mod run;
pub mod simulation;
pub mod sparse;
pub mod surface_tension;
pub mod timestep;
pub mod viscous;
pub mod wetting;

pub use simulation::{Simulation, StepInfo};

use crate::scene::SceneError;

/// Engine errors.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum EngineError {
    /// The scene is invalid.
    #[error("invalid scene: {0}")]
    Scene(#[from] SceneError),
    /// A guard tripped: the run cannot go on.
    #[error("diverged ({guard}) at step {step}, t = {time:.6e} s{}: {detail}", position.map(|p| format!(" near ({:.4e}, {:.4e})", p[0], p[1])).unwrap_or_default())]
    Diverged {
        /// Which guard.
        guard: &'static str,
        /// What it saw.
        detail: String,
        /// Step.
        step: u64,
        /// Time (s).
        time: f64,
        /// Where (m), when it is a place.
        position: Option<[f64; 2]>,
    },
    /// A checkpoint could not be read.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}
