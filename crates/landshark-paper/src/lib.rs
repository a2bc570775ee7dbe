//! # landshark-paper
//!
//! Reproduces the paper's simulations on the full model and checks its
//! claims against the numbers: [`table1`] holds the four robots and gaits
//! as printed, [`reproduce`] runs them and judges each claim, [`write`]
//! writes the time series, Figs. 3 and 4, `claims.json` and `report.md`.

pub mod fig6;
mod report;
pub mod reproduce;
pub mod table1;
pub mod write;

use std::path::PathBuf;

use thiserror::Error;

pub use reproduce::{reproduce, Claim, Reproduction};
pub use write::write;

/// Reproduction failed.
#[derive(Debug, Error)]
pub enum PaperError {
    /// A simulation failed.
    #[error(transparent)]
    Sim(#[from] landshark_dynamics::SimError),
    /// An output could not be written.
    #[error(transparent)]
    Store(#[from] landshark_store::StoreError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] landshark_plot::PlotError),
    /// A directory could not be created (the path and the system's reason).
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
}
