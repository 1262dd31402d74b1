//! Meniscus: wetting and surface-tension driven two-phase flow with the Finite Pointset Method.
//!
//! Layers: [`scene`] (the input format, validated field by field), [`engine`] (the numerics,
//! no I/O beyond what it is given), [`cases`] (exact answers), [`output`] (files of a run),
//! [`service`] (HTTP/WebSocket job server), [`validate`] (the accuracy report).

// Index loops over axes and rows mirror the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod cases;
pub mod engine;
pub mod output;
pub mod scene;
pub mod service;
pub mod utc;
pub mod validate;

pub use engine::{EngineError, Simulation};
pub use scene::{Scene, SceneError};
