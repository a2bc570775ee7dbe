//! # landshark-peers
//!
//! No library code: this crate holds the measurements of landshark's
//! hand-written DOP853 against peer ODE crates, so that their dependencies
//! (differential-equations, ode_solvers, and through them nalgebra, simba
//! and wide) are built only when these measurements are.
//!
//! * `benches/trajectory.rs`: per-trajectory cost of the full and the reduced
//!   model, against the same full model stepped by differential-equations'
//!   DOP853 (`cargo bench -p landshark-peers --bench trajectory`);
//! * `examples/higher_order_pairs.rs`: evaluations against end-state error of
//!   DOP853 and Verner's 7(6), 8(7) and 9(8) pairs on cells of fig2, the
//!   measurement behind keeping DOP853 for the sweep (docs/BENCHMARKS.md);
//! * `examples/dense_output_peers.rs`: the dense-output error of three DOP853
//!   implementations, the measurement behind hand-writing it (docs/design.md;
//!   `cargo run --release -p landshark-peers --example dense_output_peers`).
