//! # landshark-spec
//!
//! Every landshark spec, as TOML: the [`simulate`] spec (robot, gait, sim,
//! initial), validated into a [`landshark_dynamics::Simulation`], and the
//! [`sweep`] spec (grid, gait family, tolerances), validated into a
//! [`SweepSpec`]. Unknown keys are rejected; every error names the table and
//! key (or the line and column) and says what to do. Both accept the one
//! tolerance range of the integrator,
//! [`landshark_dynamics::integrate::RTOL_RANGE`].

mod error;
pub mod simulate;
pub mod slip;
pub mod sweep;

pub use error::SpecError;
pub use simulate::{parse_simulation, SimulateSpec};
pub use slip::SlipSpec;
pub use sweep::SweepSpec;

/// Largest spec file landshark reads: specs are a few kilobytes; the bound
/// keeps a path such as /dev/zero from being read until memory runs out.
pub const MAX_SPEC_BYTES: u64 = 4 << 20;

/// The model both spec formats use when `model` is not given.
pub(crate) fn default_model() -> String {
    landshark_dynamics::ModelKind::Full.to_string()
}

/// Parses TOML into `T`, turning the parser's error into a [`SpecError`]
/// that carries the line and column.
pub fn from_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, SpecError> {
    toml::from_str(text).map_err(|e| SpecError::from_toml(text, &e))
}
