use std::path::PathBuf;

use thiserror::Error;

/// A figure could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    #[error("cannot draw {0}: {1}")]
    Draw(PathBuf, String),
    #[error("nothing to plot: {0}")]
    Empty(String),
    #[error(transparent)]
    Store(#[from] landshark_store::StoreError),
}
