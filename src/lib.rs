//! mmpm: explicit multimaterial MPM (every material its own velocity field on
//! the grid) on the GPU through wgpu/WGSL, with a CPU reference path.
//!
//! Flow, one way: [`scene::Scene`] (TOML, validated) → [`model::Model`] →
//! solver state ([`cpu::CpuSolver`] or [`gpu::GpuSolver`], opened by
//! [`backend::open_solver`]) → outputs. The `mmpm` command line and the
//! benchmark and study harness are the `mmpm-cli` package (cli/).

// `!(x < y)` on floats is deliberate throughout: it is true for NaN, so a
// non-finite value is treated as "not in contact" / "empty" rather than passing.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod backend;
pub mod cpu;
pub mod error;
pub mod gpu;
pub mod model;
pub mod output;
pub mod physics;
pub mod scene;
pub mod sim;
pub mod solver;
pub mod step;

pub use backend::{open_solver, Backend, BackendOptions, Device};
pub use error::{GpuError, SolverError};
pub use model::Model;
pub use scene::{Scene, SceneError};
pub use solver::Solver;
