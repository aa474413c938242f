//! The verification problems of docs/verification.md, one module per family,
//! in one test binary so that the test threads share all of them (as separate
//! binaries, each ran alone to its slowest test while the other core idled).

#[path = "../common/mod.rs"]
mod common;

mod bar;
mod bodies;
mod contact;
mod interface;
mod plastic;
mod ramps;
