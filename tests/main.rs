//! All integration tests, in one binary (links once).

mod engine;
mod service;
mod validate;
