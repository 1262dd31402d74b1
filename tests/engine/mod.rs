//! Engine tests: operators, Poisson problems, single-phase flows against exact solutions,
//! pipeline stages, outputs, checkpoints, scene validation, the command line.

mod checkpoint;
mod cli;
mod flows;
mod fuzz;
mod guards;
mod operators;
mod poisson;
mod scene;
mod support;
mod surface_tension;
mod threads;
mod wetting;
