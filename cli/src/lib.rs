//! The harness around the solver library `mmpm`: benchmarks ([`bench`]) and the
//! accuracy study ([`study`]), which the `mmpm` binary's `bench` and `study`
//! subcommands run. The library never prints: progress goes to a `log` callback.

// `!(x < y)` on floats is deliberate: it is true for NaN, so a non-finite
// value fails a bound instead of passing it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod common;
pub mod study;
