//! Typed errors. Each message names the offending field and says what to do.

use thiserror::Error;

/// A robot parameter is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    #[error("`{field}` = {value} is not a finite number; give a finite value > 0")]
    NotFinite { field: &'static str, value: f64 },
    #[error("`{field}` = {value} must be > 0 (masses, lengths and inertias are positive)")]
    NotPositive { field: &'static str, value: f64 },
}

/// A gait schedule is malformed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GaitError {
    #[error("the gait has no segments; give at least one [[gait]] table")]
    Empty,
    #[error("gait segment {segment}: `{field}` = {value} is not a finite number")]
    NotFinite {
        segment: usize,
        field: &'static str,
        value: f64,
    },
    #[error("gait segment {segment}: `omega` = {value} must be > 0 (rad/s)")]
    NonPositiveOmega { segment: usize, value: f64 },
    #[error(
        "gait segment {segment}: |offset| + |amplitude| = {reach:.6} rad reaches pi/2 or more; \
         the links would fold onto each other, where the model is singular. \
         Keep |offset| + |amplitude| < pi/2 (1.5707963...)"
    )]
    Folds { segment: usize, reach: f64 },
    #[error(
        "gait segment {segment}: `until` = {until} must be later than the previous switch at {previous}"
    )]
    UntilNotIncreasing {
        segment: usize,
        until: f64,
        previous: f64,
    },
    #[error(
        "gait segment {segment} is not the last one, so it needs `until` (the switch time in s)"
    )]
    MissingUntil { segment: usize },
    #[error(
        "the last gait segment ({segment}) has `until` = {until}; the last segment runs to the end \
         of the simulation, so remove `until` from it"
    )]
    LastHasUntil { segment: usize, until: f64 },
    #[error(
        "the gait jumps at t = {t} s between segment {before} (phi = {phi_before:.9} rad) and \
         segment {after} (phi = {phi_after:.9} rad); phi must be continuous at a switch \
         (phi-dot may jump). Adjust `phase` or `offset` of segment {after}"
    )]
    Discontinuous {
        t: f64,
        before: usize,
        after: usize,
        phi_before: f64,
        phi_after: f64,
    },
}

/// The integrator could not finish a trajectory.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    #[error("invalid tolerance: {0}")]
    Tolerance(String),
    #[error("t_end = {0} must be finite and > 0 (s)")]
    BadEnd(f64),
    #[error("output_dt = {dt} must be finite, > 0 and <= t_end = {t_end} (s)")]
    BadOutputDt { dt: f64, t_end: f64 },
    #[error("the integrator failed at t = {t:.6} s: {reason}")]
    Integration { t: f64, reason: String },
    #[error("the state left the model's domain at t = {t:.6} s: {reason}")]
    Domain { t: f64, reason: String },
    #[error(transparent)]
    Gait(#[from] GaitError),
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("[slip] {0}")]
    Slip(#[from] SlipError),
}

/// A slip-model parameter is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("`{field}` = {value}: {fix}")]
pub struct SlipError {
    /// The key in the `[slip]` table.
    pub field: &'static str,
    pub value: f64,
    pub fix: String,
}

impl SlipError {
    pub fn new(field: &'static str, value: f64, fix: impl Into<String>) -> Self {
        Self {
            field,
            value,
            fix: fix.into(),
        }
    }
}
