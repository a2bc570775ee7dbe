//! # landshark-sweep
//!
//! Sweeps of the Land-shark's parameter space: a TOML [`spec`] (defined in
//! `landshark-spec`) names a grid
//! of (M2/M1, L2/L1) points and a family of sinusoidal gaits; every grid
//! point x gait is a *cell*, simulated by [`cell`]; the cells of a grid point
//! are aggregated by [`classify`] into one row of the map (the empirical
//! region next to the analytic one). The [`engine`] fans cells over all cores
//! with rayon, a chunk of whole grid points at a time, and persists every
//! finished chunk atomically, which gives bounded memory, resume and
//! sharding for free; [`merge`] joins shards computed on other machines.
//!
//! Same spec, same bytes: chunking depends only on the spec, results are
//! collected in cell order, and no file holds anything time-dependent.

pub mod cell;
pub mod classify;
pub mod compare;
pub mod engine;
mod error;
pub mod grid;
pub mod layout;
pub mod merge;
pub mod plan;
pub mod status;
pub mod tables;

/// The sweep spec, defined with every other spec in `landshark-spec`.
pub use landshark_spec::sweep as spec;

pub use engine::{run, Outcome, Progress, RunOptions};
pub use error::SweepError;
pub use grid::{Grid, Shard};
pub use layout::{inspect, Inventory, State};
pub use merge::merge;
pub use spec::SweepSpec;
