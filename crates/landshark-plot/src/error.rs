use std::path::PathBuf;

use thiserror::Error;

/// A figure could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    /// Drawing or encoding a figure failed (its path, what failed).
    #[error("cannot draw {0}: {1}")]
    Draw(PathBuf, String),
    /// There is no data to draw.
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// The figure could not be written.
    #[error(transparent)]
    Store(#[from] landshark_store::StoreError),
}
