//! Physics that both paths and the outputs share: shape functions, constitutive
//! laws and contact-law arithmetic. Pure functions of the model and node or
//! particle state; `cpu/`, `gpu/` and `output/` depend on this, never on each
//! other. Each function has a WGSL twin of the same name in shaders/.

pub mod contact;
pub mod geometry;
pub mod materials;
pub mod regression;
pub mod shape;

pub use contact::{node_contact, ContactTally, NodeContact};
