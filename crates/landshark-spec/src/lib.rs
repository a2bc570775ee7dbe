//! # landshark-spec
//!
//! The `simulate` spec (robot, gait, sim, initial) as TOML: parsing with
//! unknown keys rejected, and validation into a
//! [`landshark_dynamics::Simulation`]. Every error names the table and key
//! (or the line and column) and says what to do.

mod error;
mod simulate;
pub mod slip;

pub use error::SpecError;
pub use simulate::{parse_simulation, SimulateSpec};
pub use slip::SlipSpec;

/// Parses TOML into `T`, turning the parser's error into a [`SpecError`]
/// that carries the line and column.
pub fn from_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, SpecError> {
    toml::from_str(text).map_err(|e| SpecError::from_toml(text, &e))
}
