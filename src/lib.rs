//! mmpm: explicit multimaterial MPM (every material its own velocity field on
//! the grid) on the GPU through wgpu/WGSL, with a CPU reference path.
//!
//! Flow, one way: [`scene::Scene`] (TOML, validated) → [`model::Model`] →
//! solver state ([`cpu::CpuSolver`] or [`gpu::GpuSolver`]) → outputs.

pub mod cpu;
pub mod gpu;
pub mod model;
pub mod scene;
pub mod solver;
pub mod step;

pub use model::Model;
pub use scene::Scene;
pub use solver::{Solver, SolverError};
