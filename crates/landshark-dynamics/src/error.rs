//! Typed errors. Each message names the offending field and says what to do.

use thiserror::Error;

/// A number as an error message shows it: as written for everyday sizes,
/// in scientific notation beyond them, so that `1e300` reads `1e300`
/// rather than 301 digits (Rust's `{}` spells an `f64` out in full).
/// Both forms are the shortest that reads back as the same `f64`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl Num {
    /// Whether the number is of an everyday size (0, or 1e-4 <= |x| < 1e7,
    /// or not finite), which is shown as written rather than scientific.
    pub fn is_everyday(self) -> bool {
        let x = self.0;
        !x.is_finite() || x == 0.0 || (1e-4..1e7).contains(&x.abs())
    }
}

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if self.is_everyday() {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// A robot parameter is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// A parameter is NaN or infinite.
    #[error("`{field}` = {} is not a finite number; give a finite value > 0", Num(*.value))]
    NotFinite {
        /// The parameter (`m1`, `l2`, `mass_ratio`, ...).
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A parameter is zero or negative.
    #[error("`{field}` = {} must be > 0 (masses, lengths and inertias are positive)", Num(*.value))]
    NotPositive {
        /// The parameter.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A parameter, or a ratio of two, beyond [`crate::params::SCALE_LIMIT`]
    /// either way.
    #[error(
        "`{field}` = {} is outside [1e-6, 1e6] ({what}): the model multiplies masses, lengths and inertias together, and beyond that their products lose their digits or overflow; {fix}",
        Num(*.value)
    )]
    OutOfScale {
        /// The parameter, or the ratio (`j1 / (m1 l1^2)`).
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it is.
        what: &'static str,
        /// What to do.
        fix: &'static str,
    },
}

/// A gait schedule is malformed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GaitError {
    /// No segment at all.
    #[error("the gait has no segments; give it at least one")]
    Empty,
    /// A waveform parameter is NaN or infinite.
    #[error("gait segment {segment}: `{field}` = {} is not a finite number", Num(*.value))]
    NotFinite {
        /// The segment, counted from 1.
        segment: usize,
        /// The parameter (`amplitude`, `omega`, ...).
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A frequency is zero or negative.
    #[error("gait segment {segment}: `omega` = {} must be > 0 (rad/s)", Num(*.value))]
    NonPositiveOmega {
        /// The segment, counted from 1.
        segment: usize,
        /// The frequency given.
        value: f64,
    },
    /// A frequency beyond [`crate::gait::MAX_OMEGA`].
    #[error(
        "gait segment {segment}: `omega` = {} rad/s is beyond the limit of {} rad/s ({})",
        Num(*.value),
        Num(crate::gait::MAX_OMEGA),
        crate::gait::MAX_OMEGA_WHY
    )]
    OmegaTooLarge {
        /// The segment, counted from 1.
        segment: usize,
        /// The frequency given.
        value: f64,
    },
    /// A phase beyond [`crate::gait::MAX_PHASE`].
    #[error(
        "gait segment {segment}: `phase` = {} rad is beyond +-{}; give the phase modulo 2 pi",
        Num(*.value),
        Num(crate::gait::MAX_PHASE)
    )]
    PhaseTooLarge {
        /// The segment, counted from 1.
        segment: usize,
        /// The phase given.
        value: f64,
    },
    /// The links would fold (`|offset| + |amplitude| >= pi/2`).
    #[error(
        "gait segment {segment}: |offset| + |amplitude| = {} rad reaches pi/2 or more; \
         the links would fold onto each other, where the model is singular. \
         Keep |offset| + |amplitude| < pi/2 (1.5707963...)",
        Num(*.reach)
    )]
    Folds {
        /// The segment, counted from 1.
        segment: usize,
        /// The largest `|phi|` it reaches (rad).
        reach: f64,
    },
    /// A switch time is not after the previous one.
    #[error(
        "gait segment {segment}: `until` = {} must be later than the previous switch at {}",
        Num(*.until),
        Num(*.previous)
    )]
    UntilNotIncreasing {
        /// The segment, counted from 1.
        segment: usize,
        /// Its switch time (s).
        until: f64,
        /// The previous switch time (s).
        previous: f64,
    },
    /// A segment other than the last has no switch time.
    #[error(
        "gait segment {segment} is not the last one, so it needs `until` (the switch time in s)"
    )]
    MissingUntil {
        /// The segment, counted from 1.
        segment: usize,
    },
    /// The last segment has a switch time.
    #[error(
        "the last gait segment ({segment}) has `until` = {}; the last segment runs to the end \
         of the simulation, so remove `until` from it",
        Num(*.until)
    )]
    LastHasUntil {
        /// The last segment, counted from 1.
        segment: usize,
        /// The switch time it was given (s).
        until: f64,
    },
    /// `phi` jumps at a switch.
    #[error(
        "the gait jumps at t = {} s between segment {before} (phi = {phi_before:.9} rad) and \
         segment {after} (phi = {phi_after:.9} rad); phi must be continuous at a switch \
         (phi-dot may jump). Adjust `phase` or `offset` of segment {after}",
        Num(*.t)
    )]
    Discontinuous {
        /// The switch time (s).
        t: f64,
        /// The segment before the switch, counted from 1.
        before: usize,
        /// The segment after it.
        after: usize,
        /// `phi` of the segment before, at `t` (rad).
        phi_before: f64,
        /// `phi` of the segment after, at `t` (rad).
        phi_after: f64,
    },
}

/// The integrator could not finish a trajectory.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// The relative tolerance is outside [`crate::integrate::RTOL_RANGE`].
    #[error("invalid tolerance: {0}")]
    Tolerance(String),
    /// The end time is not a finite positive number.
    #[error("t_end = {} must be finite and > 0 (s)", Num(*.0))]
    BadEnd(f64),
    /// The output interval is not in `(0, t_end]`.
    #[error("output_dt = {} must be finite, > 0 and <= t_end = {} (s)", Num(*.dt), Num(*.t_end))]
    BadOutputDt {
        /// The output interval given (s).
        dt: f64,
        /// The end time (s).
        t_end: f64,
    },
    /// `t_end` is beyond [`crate::simulate::MAX_T_END`].
    #[error("t_end = {} s is beyond the limit of {max} s of one simulation; simulate a shorter time", Num(*.t_end))]
    EndTooLate {
        /// The end time given (s).
        t_end: f64,
        /// The limit (s).
        max: f64,
    },
    /// The output grid would have more than
    /// [`crate::simulate::MAX_OUTPUT_ROWS`] rows.
    #[error(
        "output_dt = {} s over t_end = {} s asks for {} output rows, more than the \
         limit of {max}; give output_dt >= {min_dt:e} s (or a shorter t_end)",
        Num(*.dt),
        Num(*.t_end),
        row_count(*.rows)
    )]
    TooManyRows {
        /// The output interval given (s).
        dt: f64,
        /// The end time (s).
        t_end: f64,
        /// The rows asked for.
        rows: f64,
        /// The limit.
        max: u64,
        /// The smallest output interval within the limit (s).
        min_dt: f64,
    },
    /// The integrator could not go on (step size underflow, too many steps,
    /// a non-finite derivative).
    #[error("the integrator failed at t = {t:.6} s: {reason}")]
    Integration {
        /// Time reached (s).
        t: f64,
        /// Why.
        reason: String,
    },
    /// The state became one the model is not defined for.
    #[error("the state left the model's domain at t = {t:.6} s: {reason}")]
    Domain {
        /// Time reached (s).
        t: f64,
        /// Why.
        reason: String,
    },
    /// The gait is malformed.
    #[error(transparent)]
    Gait(#[from] GaitError),
    /// A robot parameter is out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A slip-model parameter is out of range.
    #[error("[slip] {0}")]
    Slip(#[from] SlipError),
}

/// A slip-model parameter is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("`{field}` = {}: {fix}", Num(self.value))]
pub struct SlipError {
    /// The key in the `[slip]` table.
    pub field: &'static str,
    /// The value given.
    pub value: f64,
    /// What to do.
    pub fix: String,
}

impl SlipError {
    /// The error for `field` = `value`, with the fix.
    pub fn new(field: &'static str, value: f64, fix: impl Into<String>) -> Self {
        Self {
            field,
            value,
            fix: fix.into(),
        }
    }
}

/// A count of rows in words: whole below 1e15 (10000001, not the
/// 1.000e7 that reads as the limit itself), in powers of ten above.
fn row_count(rows: f64) -> String {
    if rows < 1e15 {
        format!("{rows:.0}")
    } else {
        format!("{rows:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Everyday sizes as written, the rest in scientific notation; either
    /// way the text reads back as the same number.
    #[test]
    fn numbers_in_messages_are_short_and_exact() {
        for (x, text) in [
            (0.0, "0"),
            (0.5, "0.5"),
            (-2.0, "-2"),
            (2048.0, "2048"),
            (1e-4, "0.0001"),
            (9_999_999.0, "9999999"),
            (std::f64::consts::FRAC_PI_2, "1.5707963267948966"),
            (1e7, "1e7"),
            (1e308, "1e308"),
            (-2.5e-7, "-2.5e-7"),
            (1e-300, "1e-300"),
            (6.02214076e23, "6.02214076e23"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            let shown = Num(x).to_string();
            assert_eq!(shown, text);
            if x.is_finite() {
                assert_eq!(shown.parse::<f64>().unwrap(), x, "{shown}");
            }
        }
    }

    /// Before, `{}` spelt 1e300 out in 301 digits.
    #[test]
    fn a_huge_value_in_an_error_is_one_short_number() {
        let e = ParamError::NotPositive {
            field: "m1",
            value: -1e300,
        };
        assert_eq!(
            e.to_string(),
            "`m1` = -1e300 must be > 0 (masses, lengths and inertias are positive)"
        );
        let e = GaitError::Folds {
            segment: 2,
            reach: 1e200,
        };
        assert!(e.to_string().contains("= 1e200 rad reaches pi/2"), "{e}");
    }
}
