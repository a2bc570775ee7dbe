use thiserror::Error;

/// A figure could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    /// Drawing or encoding a figure failed (the format, what failed).
    #[error("cannot draw the {0}: {1}")]
    Render(&'static str, String),
    /// There is no data to draw.
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// The figure could not be written.
    #[error(transparent)]
    Store(#[from] landshark_store::StoreError),
}
