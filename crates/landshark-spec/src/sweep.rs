//! The sweep spec.
//!
//! ```toml
//! name = "fig2"
//! model = "full"                 # "full" | "reduced"
//! rtol = 1e-8                    # default 1e-8
//! samples_per_cycle = 128        # rho_dot grid per gait period (kept near the sign decisions), default 128
//! chunk_cells = 2048             # cells per saved chunk (resume granularity), default 2048
//! max_steps = 1000000            # integrator steps allowed per cell before it is marked failed
//! [grid]
//! mass_ratio   = { logspace = [0.1, 10.0, 65] }   # or { linspace = [lo, hi, n] } or { values = [...] }
//! length_ratio = { logspace = [0.1, 10.0, 65] }
//! [gait]                         # the gait family: the cartesian product of these lists
//! amplitude = [0.05, 0.4, 0.8, 1.2, 1.45]
//! omega = [2.0]
//! phase = [0.0]                  # default [0.0]
//! offset = [0.0]                 # default [0.0]
//! cycles = 3                     # duration of each cell in periods of its gait (or t_end = seconds)
//! [output]
//! dir = "results/fig2"           # optional when --out is given
//! ```
//!
//! The canonical form (validated values, re-serialised, without the output
//! directory) is what gets hashed and stored in every output file: editing
//! comments or moving the output does not make a sweep "another spec".

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use landshark_dynamics::integrate::check_rtol;
use landshark_dynamics::simulate::MAX_T_END;
use landshark_dynamics::{ModelKind, Num, Robot};

use crate::{default_model, from_toml, SpecError};

mod slip_axes;
pub use slip_axes::{SlipSetting, SweepSlip, KEYS as SLIP_KEYS, MAX_SLIP_SETTINGS};

/// Default relative tolerance of sweeps.
pub const DEFAULT_RTOL: f64 = 1e-8;
/// Default number of rho_dot samples per gait period.
pub const DEFAULT_SAMPLES_PER_CYCLE: u32 = 128;
/// Default number of cells per chunk: enough to keep every core busy
/// between writes, few enough that a chunk's results stay small.
pub const DEFAULT_CHUNK_CELLS: u32 = 2048;
/// Most cells per chunk. A run holds up to two chunks of results at once
/// (each computing or being saved), about 2-3 KB of memory per cell of
/// `chunk_cells` (fig2's peak RSS on 2 threads: 34 MiB at 2048, 53-55 MiB
/// at 8100, 94-95 MiB at 32400), so this bounds that part of a run's
/// memory near 0.8 GB.
pub const MAX_CHUNK_CELLS: u32 = 262_144;
/// Default cap on integrator steps per cell.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000;

/// Most cells (grid points x gaits) of one sweep: 10^8 cells of a few
/// milliseconds each are already days of a 32-core machine.
pub const MAX_CELLS: u64 = 100_000_000;
/// Most gait periods simulated per cell.
pub const MAX_CYCLES: f64 = 10_000.0;
/// Fewest periods of its gait a cell runs (of the slowest gait, with
/// `t_end`): one period reaches every phi of a sinusoid.
pub const MIN_CYCLES: f64 = 1.0;
/// Most rho_dot samples per cell (cycles x samples_per_cycle), which bounds
/// the memory of a cell in flight (16 MB).
pub const MAX_SAMPLES_PER_CELL: f64 = 2_000_000.0;
/// Ratios M2/M1 and L2/L1 are kept within [1/RATIO_LIMIT, RATIO_LIMIT]:
/// beyond, the derived inertias lose their digits (the robot's own bound).
pub const RATIO_LIMIT: f64 = landshark_dynamics::params::SCALE_LIMIT;
/// Largest |phase| (rad): give phases modulo 2 pi (the gait's own bound).
pub const MAX_PHASE: f64 = landshark_dynamics::gait::MAX_PHASE;
/// Most characters of a sweep's name.
pub const MAX_NAME_CHARS: usize = 200;
/// Most points on one axis of a `logspace` or `linspace`.
pub const MAX_AXIS_POINTS: f64 = 10_000_000.0;

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    name: String,
    #[serde(default = "default_model")]
    model: String,
    rtol: Option<f64>,
    samples_per_cycle: Option<u32>,
    chunk_cells: Option<u32>,
    max_steps: Option<u64>,
    grid: RawGrid,
    gait: RawFamily,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    slip: Option<toml::Table>,
    output: Option<RawOutput>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    #[serde(deserialize_with = "axis_table")]
    mass_ratio: RawAxis,
    #[serde(deserialize_with = "axis_table")]
    length_ratio: RawAxis,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawAxis {
    #[serde(skip_serializing_if = "Option::is_none")]
    logspace: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    linspace: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    values: Option<Vec<f64>>,
}

/// An axis of `[grid]`, read as a table only. serde's derive would also
/// take a list as the struct's fields in order, and then `mass_ratio =
/// [1.0, 2.0]` reads as "a float where `logspace` is due"; and its message
/// for a number names the Rust type.
fn axis_table<'de, D: serde::Deserializer<'de>>(d: D) -> Result<RawAxis, D::Error> {
    struct Table;
    impl<'de> serde::de::Visitor<'de> for Table {
        type Value = RawAxis;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(
                "an axis table: { logspace = [lo, hi, n] }, { linspace = [lo, hi, n] } or { values = [v1, v2, ...] }",
            )
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<RawAxis, A::Error> {
            RawAxis::deserialize(serde::de::value::MapAccessDeserializer::new(map))
        }
    }
    d.deserialize_map(Table)
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawFamily {
    amplitude: Vec<f64>,
    omega: Vec<f64>,
    #[serde(default = "zero_list")]
    phase: Vec<f64>,
    #[serde(default = "zero_list")]
    offset: Vec<f64>,
    cycles: Option<f64>,
    t_end: Option<f64>,
}

fn zero_list() -> Vec<f64> {
    vec![0.0]
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    dir: String,
}

/// How an axis of the grid is spaced.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// `n` values from `lo` to `hi`, evenly spaced in log10.
    Logspace {
        /// First value.
        lo: f64,
        /// Last value.
        hi: f64,
        /// Number of values.
        n: usize,
    },
    /// `n` evenly spaced values from `lo` to `hi`.
    Linspace {
        /// First value.
        lo: f64,
        /// Last value.
        hi: f64,
        /// Number of values.
        n: usize,
    },
    /// The values given, strictly increasing.
    Values(Vec<f64>),
}

impl Axis {
    /// The number of values.
    pub fn len(&self) -> usize {
        match self {
            Axis::Values(v) => v.len(),
            Axis::Logspace { n, .. } | Axis::Linspace { n, .. } => *n,
        }
    }

    /// Never: an axis has at least one value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The axis values, strictly increasing, endpoints exact.
    pub fn values(&self) -> Vec<f64> {
        match self {
            Axis::Values(v) => v.clone(),
            Axis::Logspace { lo, hi, n } => spaced(*lo, *hi, *n, |lo, hi, f| {
                10f64.powf(lo.log10() + f * (hi.log10() - lo.log10()))
            }),
            Axis::Linspace { lo, hi, n } => spaced(*lo, *hi, *n, |lo, hi, f| lo + f * (hi - lo)),
        }
    }

    fn to_raw(&self) -> RawAxis {
        let none = RawAxis {
            logspace: None,
            linspace: None,
            values: None,
        };
        match self {
            Axis::Logspace { lo, hi, n } => RawAxis {
                logspace: Some(vec![*lo, *hi, *n as f64]),
                ..none
            },
            Axis::Linspace { lo, hi, n } => RawAxis {
                linspace: Some(vec![*lo, *hi, *n as f64]),
                ..none
            },
            Axis::Values(v) => RawAxis {
                values: Some(v.clone()),
                ..none
            },
        }
    }
}

fn spaced(lo: f64, hi: f64, n: usize, at: impl Fn(f64, f64, f64) -> f64) -> Vec<f64> {
    if n == 1 {
        return vec![lo];
    }
    (0..n)
        .map(|i| match i {
            0 => lo,
            _ if i == n - 1 => hi,
            _ => at(lo, hi, i as f64 / (n - 1) as f64),
        })
        .collect()
}

/// How long each cell runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Duration {
    /// Periods of the cell's own gait.
    Cycles(f64),
    /// Seconds.
    Seconds(f64),
}

/// The gait family: every combination of these values is one gait.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    /// Amplitudes (rad).
    pub amplitude: Vec<f64>,
    /// Angular frequencies (rad/s).
    pub omega: Vec<f64>,
    /// Phases at `t = 0` (rad).
    pub phase: Vec<f64>,
    /// Mean joint angles (rad).
    pub offset: Vec<f64>,
    /// How long each cell runs.
    pub duration: Duration,
}

/// A validated sweep spec.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// The sweep's name.
    pub name: String,
    /// The model of every cell.
    pub model: ModelKind,
    /// Relative tolerance of every cell.
    pub rtol: f64,
    /// `rho_dot` samples per gait period.
    pub samples_per_cycle: u32,
    /// About this many cells (whole grid points) make one saved chunk.
    pub chunk_cells: u32,
    /// Integrator steps allowed per cell; a cell that needs more fails.
    pub max_steps: u64,
    /// The M2/M1 axis.
    pub mass_ratio: Axis,
    /// The L2/L1 axis.
    pub length_ratio: Axis,
    /// The gait family.
    pub family: Family,
    /// `[slip]`: the slip settings every grid point is simulated with;
    /// `None` for the ideal constraints.
    pub slip: Option<SweepSlip>,
    /// `[output] dir`, if given.
    pub output_dir: Option<String>,
}

fn invalid(field: &str, message: impl Into<String>) -> SpecError {
    SpecError::invalid(field, message)
}

/// What the values of an axis are, for the checks and the words of
/// [`parse_axis`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Domain {
    /// `[grid]`: ratios, finite and > 0.
    Ratio,
    /// A `[slip]` key: finite numbers, whose sign the key's own check
    /// judges (the curvature factor `E` may be of either sign); a logspace
    /// needs lo, hi > 0 all the same.
    Number,
}

fn parse_axis(field: &str, raw: &RawAxis, domain: Domain) -> Result<Axis, SpecError> {
    let given = [
        raw.logspace.is_some(),
        raw.linspace.is_some(),
        raw.values.is_some(),
    ]
    .iter()
    .filter(|&&b| b)
    .count();
    if given != 1 {
        return Err(invalid(
            field,
            "give exactly one of { logspace = [lo, hi, n] }, { linspace = [lo, hi, n] }, { values = [...] }",
        ));
    }
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let allowed = |v: f64| match domain {
        Domain::Ratio => positive(v),
        Domain::Number => v.is_finite(),
    };
    let range = |kind: &str, v: &[f64]| -> Result<(f64, f64, usize), SpecError> {
        if v.len() != 3 {
            return Err(invalid(
                field,
                format!("{kind} takes [lo, hi, n] (3 numbers), got {}", v.len()),
            ));
        }
        let (lo, hi, n) = (v[0], v[1], v[2]);
        let ok = |v: f64| {
            if kind == "logspace" {
                positive(v)
            } else {
                allowed(v)
            }
        };
        if !(ok(lo) && ok(hi)) {
            let need = match (domain, kind) {
                (Domain::Ratio, _) => "are ratios and must be finite and > 0",
                (Domain::Number, "logspace") => {
                    "must be finite and > 0 on a log scale (linspace or values take numbers of any sign)"
                }
                (Domain::Number, _) => "must be finite",
            };
            return Err(invalid(
                field,
                format!("{kind}: lo and hi {need} (got {}, {})", Num(lo), Num(hi)),
            ));
        }
        if n.fract() != 0.0 || !(1.0..=MAX_AXIS_POINTS).contains(&n) {
            return Err(invalid(
                field,
                format!(
                    "{kind}: n = {} must be a whole number of points from 1 to {MAX_AXIS_POINTS}",
                    Num(n)
                ),
            ));
        }
        if n > 1.0 && lo >= hi {
            return Err(invalid(
                field,
                format!("{kind}: lo = {} must be < hi = {}", Num(lo), Num(hi)),
            ));
        }
        Ok((lo, hi, n as usize))
    };
    // Points so close that neighbours round to one double would be one
    // robot in several rows of the map.
    let distinct = |kind: &str, axis: Axis| -> Result<Axis, SpecError> {
        match axis.values().windows(2).find(|w| w[0] >= w[1]) {
            None => Ok(axis),
            Some(w) => Err(invalid(
                field,
                format!(
                    "{kind}: {} points from lo to hi are closer than double precision can tell apart (two are both {}); give fewer points or a wider range",
                    axis.len(),
                    Num(w[1])
                ),
            )),
        }
    };
    if let Some(v) = &raw.logspace {
        let (lo, hi, n) = range("logspace", v)?;
        return distinct("logspace", Axis::Logspace { lo, hi, n });
    }
    if let Some(v) = &raw.linspace {
        let (lo, hi, n) = range("linspace", v)?;
        return distinct("linspace", Axis::Linspace { lo, hi, n });
    }
    let v = raw.values.clone().unwrap_or_default();
    let noun = match domain {
        Domain::Ratio => "ratio",
        Domain::Number => "number",
    };
    if v.is_empty() {
        return Err(invalid(
            field,
            format!("values is empty; list at least one {noun}"),
        ));
    }
    if let Some(bad) = v.iter().find(|x| !allowed(**x)) {
        let need = match domain {
            Domain::Ratio => "a finite ratio > 0",
            Domain::Number => "a finite number",
        };
        return Err(invalid(field, format!("value {} is not {need}", Num(*bad))));
    }
    if v.windows(2).any(|w| w[0] >= w[1]) {
        return Err(invalid(field, "values must be strictly increasing"));
    }
    Ok(Axis::Values(v))
}

/// Every robot of the grid must be one the model can simulate: the corner
/// ratios bound all derived masses, lengths and inertias.
fn check_robots(mass: &Axis, length: &Axis) -> Result<(), SpecError> {
    let (mv, lv) = (mass.values(), length.values());
    for (field, v) in [("[grid] mass_ratio", &mv), ("[grid] length_ratio", &lv)] {
        if let Some(x) = v
            .iter()
            .find(|x| !(1.0 / RATIO_LIMIT..=RATIO_LIMIT).contains(*x))
        {
            return Err(invalid(
                field,
                format!(
                    "ratio {} is outside [1e-6, 1e6], where the derived inertias lose their digits",
                    Num(*x)
                ),
            ));
        }
    }
    let ends = |v: &[f64]| [v.first().copied(), v.last().copied()];
    for m in ends(&mv).into_iter().flatten() {
        for l in ends(&lv).into_iter().flatten() {
            Robot::paper(m, l).map_err(|e| {
                invalid(
                    "[grid]",
                    format!(
                        "the robot at mass_ratio {}, length_ratio {} is not valid: {e}",
                        Num(m),
                        Num(l)
                    ),
                )
            })?;
        }
    }
    Ok(())
}

/// Each value of a gait list once (the gaits are their cartesian product).
fn check_distinct(field: &str, v: &[f64]) -> Result<(), SpecError> {
    for (i, x) in v.iter().enumerate() {
        if v[..i].contains(x) {
            return Err(invalid(
                field,
                format!("{} is listed twice; list each value once", Num(*x)),
            ));
        }
    }
    Ok(())
}

/// The work of one cell: its simulated time and its rho_dot samples.
fn check_work(d: Duration, omega: &[f64], samples_per_cycle: u32) -> Result<(), SpecError> {
    let (lo, hi) = omega
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
    let tau = std::f64::consts::TAU;
    let (t_end, cycles, field) = match d {
        Duration::Cycles(c) => (c * tau / lo, c, "[gait] cycles"),
        Duration::Seconds(t) => (t, t * hi / tau, "[gait] t_end"),
    };
    if t_end > MAX_T_END {
        return Err(invalid(
            field,
            format!("with omega = {} a cell runs {t_end:.3e} s, beyond the limit of {MAX_T_END} s; use fewer cycles or a faster gait", Num(lo)),
        ));
    }
    // A cell's empirical region is set beside the analytic region of the
    // whole |phi| range of its gait, which a sinusoid reaches only over a
    // full period: a shorter cell would be judged on what it never saw.
    let least = match d {
        Duration::Cycles(c) => c,
        Duration::Seconds(t) => t * lo / tau,
    };
    if least < MIN_CYCLES {
        return Err(invalid(
            field,
            format!(
                "with omega = {} a cell runs {} periods of its gait, less than one: it would not reach the whole |phi| range its region is judged on; give at least {MIN_CYCLES} period{}",
                Num(lo),
                Num(least),
                if let Duration::Seconds(_) = d {
                    format!(" (t_end >= {} s)", Num(MIN_CYCLES * tau / lo))
                } else {
                    String::new()
                }
            ),
        ));
    }
    if cycles > MAX_CYCLES {
        return Err(invalid(
            field,
            format!("with omega = {} a cell runs {cycles:.3e} periods, beyond the limit of {MAX_CYCLES}; give a shorter t_end", Num(hi)),
        ));
    }
    let samples = cycles * f64::from(samples_per_cycle);
    if samples > MAX_SAMPLES_PER_CELL {
        return Err(invalid(
            field,
            format!("{} periods x samples_per_cycle {samples_per_cycle} = {samples:.3e} samples per cell, beyond the limit of {MAX_SAMPLES_PER_CELL:e}; use fewer cycles or samples_per_cycle", Num(cycles)),
        ));
    }
    Ok(())
}

fn check_list(field: &str, v: &[f64], positive: bool) -> Result<(), SpecError> {
    if v.is_empty() {
        return Err(invalid(field, "the list is empty; give at least one value"));
    }
    for x in v {
        if !x.is_finite() || (positive && *x <= 0.0) {
            let need = if positive {
                "a finite number > 0"
            } else {
                "a finite number"
            };
            return Err(invalid(field, format!("{} is not {need}", Num(*x))));
        }
    }
    Ok(())
}

impl SweepSpec {
    /// Parses and validates a sweep spec.
    pub fn parse(text: &str) -> Result<Self, SpecError> {
        let raw: RawSpec = from_toml(text)?;
        Self::from_raw(&raw)
    }

    fn from_raw(raw: &RawSpec) -> Result<Self, SpecError> {
        let name = raw.name.trim().to_string();
        if name.is_empty() {
            return Err(invalid("name", "give the sweep a name"));
        }
        // The name goes into file footers and figure titles (SVG, where a
        // control character is not even well-formed XML).
        let chars = name.chars().count();
        if chars > MAX_NAME_CHARS {
            return Err(invalid(
                "name",
                format!("is {chars} characters long; give at most {MAX_NAME_CHARS}"),
            ));
        }
        if let Some(c) = name.chars().find(|c| c.is_control()) {
            return Err(invalid(
                "name",
                format!(
                    "holds the control character {c:?}; it titles the figures, so give printable text"
                ),
            ));
        }
        let model: ModelKind = raw.model.parse().map_err(|m: String| invalid("model", m))?;
        let rtol = check_rtol(raw.rtol.unwrap_or(DEFAULT_RTOL))
            .map_err(|e| invalid("rtol", e.to_string()))?;
        let samples_per_cycle = raw.samples_per_cycle.unwrap_or(DEFAULT_SAMPLES_PER_CYCLE);
        if !(8..=1_000_000).contains(&samples_per_cycle) {
            return Err(invalid(
                "samples_per_cycle",
                format!("{samples_per_cycle} is outside [8, 1000000]"),
            ));
        }
        let chunk_cells = raw.chunk_cells.unwrap_or(DEFAULT_CHUNK_CELLS);
        if !(1..=MAX_CHUNK_CELLS).contains(&chunk_cells) {
            return Err(invalid(
                "chunk_cells",
                format!(
                    "{chunk_cells} is outside [1, {MAX_CHUNK_CELLS}]: a run holds up to two chunks \
                     in memory, about 3 KB per cell of chunk_cells; the default is {DEFAULT_CHUNK_CELLS}"
                ),
            ));
        }
        let max_steps = raw.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
        if max_steps < 10 {
            return Err(invalid(
                "max_steps",
                format!("{max_steps} is too few; the default is {DEFAULT_MAX_STEPS}"),
            ));
        }
        let mass_ratio = parse_axis("[grid] mass_ratio", &raw.grid.mass_ratio, Domain::Ratio)?;
        let length_ratio =
            parse_axis("[grid] length_ratio", &raw.grid.length_ratio, Domain::Ratio)?;
        check_robots(&mass_ratio, &length_ratio)?;
        let g = &raw.gait;
        check_list("[gait] amplitude", &g.amplitude, true)?;
        check_list("[gait] omega", &g.omega, true)?;
        check_list("[gait] phase", &g.phase, false)?;
        check_list("[gait] offset", &g.offset, false)?;
        if let Some(w) = g
            .omega
            .iter()
            .find(|w| **w > landshark_dynamics::gait::MAX_OMEGA)
        {
            return Err(invalid(
                "[gait] omega",
                format!(
                    "{} rad/s is beyond the limit of {} rad/s ({})",
                    Num(*w),
                    Num(landshark_dynamics::gait::MAX_OMEGA),
                    landshark_dynamics::gait::MAX_OMEGA_WHY
                ),
            ));
        }
        if let Some(p) = g.phase.iter().find(|p| p.abs() > MAX_PHASE) {
            return Err(invalid(
                "[gait] phase",
                format!(
                    "{} rad is beyond +-{MAX_PHASE}; give the phase modulo 2 pi",
                    Num(*p)
                ),
            ));
        }
        for (field, v) in [
            ("[gait] amplitude", &g.amplitude),
            ("[gait] omega", &g.omega),
            ("[gait] phase", &g.phase),
            ("[gait] offset", &g.offset),
        ] {
            check_distinct(field, v)?;
        }
        let points = mass_ratio.len() as u64 * length_ratio.len() as u64;
        let gaits = [&g.amplitude, &g.omega, &g.phase, &g.offset]
            .iter()
            .fold(1u64, |n, v| n.saturating_mul(v.len() as u64));
        let slip = match &raw.slip {
            Some(t) => slip_axes::parse(t, model == ModelKind::Reduced)?,
            None => None,
        };
        let settings = slip.as_ref().map_or(1, |s| s.settings.len() as u64);
        let cells = points.saturating_mul(gaits).saturating_mul(settings);
        if cells > MAX_CELLS {
            let slips = if slip.is_some() {
                format!(" x {settings} slip settings")
            } else {
                String::new()
            };
            return Err(invalid(
                "[grid]",
                format!(
                    "{points} grid points x {gaits} gaits{slips} = {cells} cells, more than the limit of {MAX_CELLS} per sweep; use fewer points, gaits or slip settings (or split the sweep into several specs)"
                ),
            ));
        }
        if let Some(o) = &raw.output {
            if o.dir.trim().is_empty() {
                return Err(invalid(
                    "[output] dir",
                    "is empty; name a directory, or remove [output] and give the directory on the command line",
                ));
            }
        }
        let max_a = g.amplitude.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        let max_o = g.offset.iter().fold(0.0f64, |m, o| m.max(o.abs()));
        if max_a + max_o >= FRAC_PI_2 {
            return Err(invalid(
                "[gait] amplitude",
                format!(
                    "largest |offset| + amplitude = {} reaches pi/2, where the links fold and the model is singular; keep it below 1.5707963",
                    Num(max_a + max_o)
                ),
            ));
        }
        let duration = match (g.cycles, g.t_end) {
            (Some(_), Some(_)) => {
                return Err(invalid("[gait] cycles", "give cycles or t_end, not both"))
            }
            (None, None) => {
                return Err(invalid(
                    "[gait] cycles",
                    "missing: give cycles (periods per cell) or t_end (seconds)",
                ))
            }
            (Some(c), None) if c.is_finite() && c > 0.0 && c <= MAX_CYCLES => Duration::Cycles(c),
            (Some(c), None) => {
                return Err(invalid(
                    "[gait] cycles",
                    format!(
                        "{} must be > 0 and at most {MAX_CYCLES} periods per cell",
                        Num(c)
                    ),
                ))
            }
            (None, Some(t)) if t.is_finite() && t > 0.0 && t <= MAX_T_END => Duration::Seconds(t),
            (None, Some(t)) => {
                return Err(invalid(
                    "[gait] t_end",
                    format!("{} must be > 0 and at most {MAX_T_END} s", Num(t)),
                ))
            }
        };
        check_work(duration, &g.omega, samples_per_cycle)?;
        Ok(Self {
            name,
            model,
            rtol,
            samples_per_cycle,
            chunk_cells,
            max_steps,
            mass_ratio,
            length_ratio,
            family: Family {
                amplitude: g.amplitude.clone(),
                omega: g.omega.clone(),
                phase: g.phase.clone(),
                offset: g.offset.clone(),
                duration,
            },
            slip,
            output_dir: raw.output.as_ref().map(|o| o.dir.clone()),
        })
    }

    /// The canonical TOML of the spec (no output directory): what is hashed
    /// and stored in the outputs.
    pub fn canonical_toml(&self) -> String {
        let (cycles, t_end) = match self.family.duration {
            Duration::Cycles(c) => (Some(c), None),
            Duration::Seconds(t) => (None, Some(t)),
        };
        let raw = RawSpec {
            name: self.name.clone(),
            model: self.model.to_string(),
            rtol: Some(self.rtol),
            samples_per_cycle: Some(self.samples_per_cycle),
            chunk_cells: Some(self.chunk_cells),
            max_steps: Some(self.max_steps),
            grid: RawGrid {
                mass_ratio: self.mass_ratio.to_raw(),
                length_ratio: self.length_ratio.to_raw(),
            },
            gait: RawFamily {
                amplitude: self.family.amplitude.clone(),
                omega: self.family.omega.clone(),
                phase: self.family.phase.clone(),
                offset: self.family.offset.clone(),
                cycles,
                t_end,
            },
            slip: self.slip.as_ref().map(|s| s.table.clone()),
            output: None,
        };
        toml::to_string(&raw).expect("a spec always serialises")
    }

    /// SHA-256 of the canonical TOML, hex.
    pub fn hash(&self) -> String {
        let digest = Sha256::digest(self.canonical_toml().as_bytes());
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub const FIG2: &str = r#"
name = "fig2"
model = "full"
rtol = 1e-8
[grid]
mass_ratio   = { logspace = [0.1, 10.0, 65] }
length_ratio = { logspace = [0.1, 10.0, 65] }
[gait]
amplitude = [0.05, 0.4, 0.8, 1.2, 1.45]
omega = [2.0]
phase = [0.0]
offset = [0.0]
cycles = 3
[output]
dir = "results/fig2"
"#;

    #[test]
    fn parses_the_issue_example() {
        let s = SweepSpec::parse(FIG2).unwrap();
        let m = s.mass_ratio.values();
        assert_eq!(m.len(), 65);
        assert_eq!((m[0], m[32], m[64]), (0.1, 1.0, 10.0));
        assert_eq!(s.family.duration, Duration::Cycles(3.0));
        assert_eq!(s.output_dir.as_deref(), Some("results/fig2"));
    }

    #[test]
    fn canonical_form_ignores_comments_and_output_and_round_trips() {
        let a = SweepSpec::parse(FIG2).unwrap();
        let b = SweepSpec::parse(&FIG2.replace("[output]\ndir = \"results/fig2\"", "# a comment"))
            .unwrap();
        assert_eq!(a.hash(), b.hash());
        let c = SweepSpec::parse(&a.canonical_toml()).unwrap();
        assert_eq!(c.canonical_toml(), a.canonical_toml());
        let d = SweepSpec::parse(&FIG2.replace("omega = [2.0]", "omega = [2.5]")).unwrap();
        assert_ne!(a.hash(), d.hash());
    }

    #[test]
    fn errors_name_the_field() {
        let cases = [
            (
                FIG2.replace("cycles = 3", "cycles = 3\nt_end = 4.0"),
                "cycles",
            ),
            (FIG2.replace("cycles = 3", ""), "cycles"),
            (
                FIG2.replace(
                    "amplitude = [0.05, 0.4, 0.8, 1.2, 1.45]",
                    "amplitude = [1.6]",
                ),
                "amplitude",
            ),
            (
                FIG2.replace("amplitude = [0.05, 0.4, 0.8, 1.2, 1.45]", "amplitude = []"),
                "amplitude",
            ),
            (FIG2.replace("omega = [2.0]", "omega = [0.0]"), "omega"),
            (
                FIG2.replace(
                    "{ logspace = [0.1, 10.0, 65] }\nlength",
                    "{ logspace = [0.0, 10.0, 65] }\nlength",
                ),
                "mass_ratio",
            ),
            (
                FIG2.replace(
                    "{ logspace = [0.1, 10.0, 65] }\nlength",
                    "{ logspace = [10.0, 0.1, 65] }\nlength",
                ),
                "mass_ratio",
            ),
            (
                FIG2.replace(
                    "length_ratio = { logspace = [0.1, 10.0, 65] }",
                    "length_ratio = { linspace = [0.1, 10.0, 6.5] }",
                ),
                "length_ratio",
            ),
            (
                FIG2.replace(
                    "length_ratio = { logspace = [0.1, 10.0, 65] }",
                    "length_ratio = { logspace = [1.0, 1.0000000000000002, 5] }",
                ),
                "double precision",
            ),
            // Type errors name the key and say what is due in a spec's words.
            (
                FIG2.replace(
                    "length_ratio = { logspace = [0.1, 10.0, 65] }",
                    "length_ratio = [0.1, 10.0]",
                ),
                "`length_ratio`: invalid type: sequence, expected an axis table",
            ),
            (
                FIG2.replace(
                    "length_ratio = { logspace = [0.1, 10.0, 65] }",
                    "length_ratio = { values = 2.0 }",
                ),
                "`values` takes a list",
            ),
            (
                FIG2.replace("cycles = 3", "cycles = [3]"),
                "`cycles`: invalid type: sequence, expected a number",
            ),
            (
                FIG2.replace("cycles = 3", "cycles = 3\ncycles = 4"),
                "`cycles`: duplicate key",
            ),
            (
                FIG2.replace(
                    "length_ratio = { logspace = [0.1, 10.0, 65] }",
                    "length_ratio = { values = [2.0, 1.0] }",
                ),
                "increasing",
            ),
            (
                FIG2.replace("model = \"full\"", "model = \"quick\""),
                "model",
            ),
            (FIG2.replace("rtol = 1e-8", "rtol = 1.0"), "rtol"),
            (FIG2.replace("rtol = 1e-8", "rtl = 1e-8"), "rtl"),
            // Issue 7: bounds on what the physics and the machine can take.
            (
                FIG2.replace(
                    "length_ratio = { logspace = [0.1, 10.0, 65] }",
                    "length_ratio = { values = [5e-324] }",
                ),
                "length_ratio",
            ),
            (
                FIG2.replace("phase = [0.0]", "phase = [3e19]"),
                "modulo 2 pi",
            ),
            (FIG2.replace("cycles = 3", "cycles = 1e308"), "at most 10000"),
            (FIG2.replace("cycles = 3", "cycles = 1e6"), "at most 10000"),
            (FIG2.replace("cycles = 3", "t_end = 1e308"), "at most 1000000 s"),
            (FIG2.replace("cycles = 3", "t_end = 1e5"), "periods"),
            (FIG2.replace("omega = [2.0]", "omega = [1e-300]"), "faster gait"),
            (
                FIG2.replace("omega = [2.0]", "omega = [1e300]"),
                "limit of 1000000 rad/s",
            ),
            (FIG2.replace("cycles = 3", "cycles = 1e-300"), "less than one"),
            (FIG2.replace("cycles = 3", "t_end = 3.0"), "t_end >= 3.14159"),
            (
                FIG2.replace("cycles = 3", "cycles = 9000")
                    .replace("rtol = 1e-8", "rtol = 1e-8\nsamples_per_cycle = 1000"),
                "samples per cell",
            ),
            (
                FIG2.replace(
                    "mass_ratio   = { logspace = [0.1, 10.0, 65] }\nlength_ratio = { logspace = [0.1, 10.0, 65] }",
                    "mass_ratio   = { logspace = [0.1, 10.0, 1000000] }\nlength_ratio = { logspace = [0.1, 10.0, 1000000] }",
                ),
                "cells, more than the limit",
            ),
            (
                FIG2.replace("omega = [2.0]", "omega = [2.0, 3.0, 2.0]"),
                "listed twice",
            ),
            (FIG2.replace("dir = \"results/fig2\"", "dir = \"\""), "[output] dir"),
            // Bounds are stated, and numbers are shown short.
            (
                FIG2.replace("rtol = 1e-8", "rtol = 1e-8\nchunk_cells = 4294967295"),
                "4294967295 is outside [1, 262144]",
            ),
            (
                FIG2.replace("rtol = 1e-8", "rtol = 1e-8\nchunk_cells = 0"),
                "chunk_cells",
            ),
            (
                FIG2.replace(
                    "length_ratio = { logspace = [0.1, 10.0, 65] }",
                    "length_ratio = { logspace = [0.1, 10.0, 1e8] }",
                ),
                "n = 1e8 must be a whole number of points from 1 to 10000000",
            ),
            (
                FIG2.replace(
                    "amplitude = [0.05, 0.4, 0.8, 1.2, 1.45]",
                    "amplitude = [1e308]",
                ),
                "amplitude = 1e308 reaches pi/2",
            ),
            (FIG2.replace("rtol = 1e-8", "rtol = 1e-300"), "rtol = 1e-300 is outside"),
            (FIG2.replace("omega = [2.0]", "omega = [1e-300]"), "with omega = 1e-300 a cell"),
            (
                FIG2.replace("omega = [2.0]", "omega = 2.0"),
                "`omega` takes a list: put its values in brackets",
            ),
            (
                FIG2.replace("name = \"fig2\"", &format!("name = \"{}\"", "x".repeat(201))),
                "is 201 characters long; give at most 200",
            ),
            (
                FIG2.replace("name = \"fig2\"", "name = \"a\\u0007b\""),
                "control character",
            ),
        ];
        for (text, needle) in cases {
            let e = SweepSpec::parse(&text).unwrap_err().to_string();
            assert!(e.contains(needle), "expected `{needle}` in: {e}");
        }
    }

    fn slip(body: &str) -> Result<SweepSpec, SpecError> {
        SweepSpec::parse(&format!("{FIG2}\n[slip]\n{body}\n"))
    }

    #[test]
    fn slip_axes_expand_into_their_product() {
        use landshark_dynamics::{SlipLaw, Surface};
        let s = slip("model = \"linear\"\na = { logspace = [1e-4, 1e-1, 4] }\nv_eps = { values = [1e-5, 1e-4] }").unwrap();
        let set = &s.slip.as_ref().unwrap().settings;
        assert_eq!(set.len(), 8);
        // v_eps innermost, a outermost; the axis endpoints exact.
        let got: Vec<(f64, f64)> = set
            .iter()
            .map(|x| match x.law {
                SlipLaw::Linear { a, v_eps } => {
                    assert_eq!(a[0], a[1]);
                    (a[0], v_eps)
                }
                other => panic!("linear expected, got {other:?}"),
            })
            .collect();
        assert_eq!(got[0], (1e-4, 1e-5));
        assert_eq!(got[1], (1e-4, 1e-4));
        assert_eq!(got[7], (1e-1, 1e-4));
        assert!((got[2].0 / 1e-3 - 1.0).abs() < 1e-12);
        assert!(set.iter().enumerate().all(|(i, x)| x.index == i));
        // The cell limit counts the slip settings.
        let e = slip("model = \"linear\"\na = { logspace = [1e-4, 1e-1, 9000] }").unwrap_err();
        assert!(e.to_string().contains("slip settings"), "{e}");
        // An axis takes what its key takes: the curvature factor E numbers
        // of either sign, as the number alone does; a compliance > 0 only,
        // with the key's own reason.
        let pacejka = "model = \"pacejka\"\nB = 10.0\nC = 1.9\nD = 1.0\n";
        for e in [
            "-1.0",
            "{ values = [-1.0, 0.5] }",
            "{ linspace = [-1.0, 0.5, 3] }",
        ] {
            let s = slip(&format!("{pacejka}E = {e}")).unwrap();
            let first = &s.slip.as_ref().unwrap().settings[0].law;
            assert!(
                matches!(first, SlipLaw::Pacejka { tyre, .. } if tyre.e == -1.0),
                "E = {e}: {first:?}"
            );
        }
        let e = slip(&format!("{pacejka}E = {{ logspace = [-1.0, 0.5, 3] }}")).unwrap_err();
        assert!(e.to_string().contains("log scale"), "{e}");
        let e = slip("model = \"linear\"\na = { values = [-1.0, 0.5] }").unwrap_err();
        assert!(e.to_string().contains("skid compliance"), "{e}");

        let s =
            slip("model = \"pacejka\"\nsurface = [\"ice\", \"snow\", \"dry\"]\ng = 9.81").unwrap();
        let set = &s.slip.as_ref().unwrap().settings;
        let surfaces: Vec<_> = set.iter().map(|x| x.surface).collect();
        assert_eq!(
            surfaces,
            [Some(Surface::Ice), Some(Surface::Snow), Some(Surface::Dry)]
        );
        assert!(
            matches!(set[1].law, SlipLaw::Pacejka { tyre, .. } if tyre == Surface::Snow.coefficients())
        );
        // The direction-aware variant sweeps like the paper's law.
        let s = slip("model = \"linear-directional\"\na = { values = [0.01, 0.1] }").unwrap();
        let set = &s.slip.as_ref().unwrap().settings;
        assert_eq!(set.len(), 2);
        assert!(set
            .iter()
            .all(|x| matches!(x.law, SlipLaw::LinearDirectional { a, .. } if a[0] == a[1])));
        let s =
            slip("model = \"pacejka\"\nB = 4\nC = 2\nD = { linspace = [0.1, 1.0, 3] }").unwrap();
        let set = &s.slip.as_ref().unwrap().settings;
        assert_eq!(set.len(), 3);
        assert!(set.iter().all(|x| x.surface.is_none()));
    }

    #[test]
    fn slip_canonical_form_round_trips_and_none_is_the_ideal_spec() {
        let ideal = SweepSpec::parse(FIG2).unwrap();
        // No [slip] and model = "none" are the same spec, hash and all.
        let none = slip("model = \"none\"").unwrap();
        assert!(none.slip.is_none());
        assert_eq!(none.canonical_toml(), ideal.canonical_toml());
        for body in [
            "model = \"linear\"\na = { logspace = [1e-4, 1e-1, 7] }",
            "model = \"linear\"\na1 = 0.01\na2 = { values = [0.02, 0.03] }\nv_eps = 1e-4",
            "model = \"pacejka\"\nsurface = [\"ice\", \"dry\"]",
            "model = \"pacejka\"\nsurface = \"wet\"\nv_eps = { linspace = [1e-4, 1e-3, 3] }",
            "model = \"pacejka\"\nB = 4\nC = 2\nD = 0.1\nE = -0.5",
        ] {
            let mut a = slip(body).unwrap();
            a.output_dir = None;
            assert_ne!(a.hash(), ideal.hash(), "{body}");
            let b = SweepSpec::parse(&a.canonical_toml()).unwrap();
            assert_eq!(b, a, "{body}\n{}", a.canonical_toml());
            assert_eq!(b.canonical_toml(), a.canonical_toml());
        }
        let a = slip("model = \"linear\"\na = 0.05").unwrap();
        let b = slip("model = \"linear\"\na = 0.06").unwrap();
        assert_ne!(a.hash(), b.hash());
    }

    #[test]
    fn bad_slip_tables_name_the_field() {
        let cases = [
            ("model = \"linear\"\na = 0", "[slip] a"),
            ("model = \"linear\"\na = -0.1", "[slip] a"),
            ("model = \"linear\"\na = nan", "[slip] a"),
            ("model = \"linear\"\na = inf", "[slip] a"),
            (
                "model = \"linear\"\na = { logspace = [0.0, 1e-1, 7] }",
                "[slip] a",
            ),
            (
                "model = \"linear\"\na = { logspace = [1e-1, 1e-4, 7] }",
                "[slip] a",
            ),
            (
                "model = \"linear\"\na = { logspace = [1e-4, 1e-1] }",
                "[slip] a",
            ),
            ("model = \"linear\"\na = { values = [] }", "[slip] a"),
            ("model = \"linear\"\na = { range = [1, 2] }", "[slip] a"),
            (
                "model = \"linear\"\na = [0.1, 0.2]",
                "`[slip] a`: is an array; give",
            ),
            (
                "model = \"linear\"\na = \"big\"",
                "`[slip] a`: is a string; give",
            ),
            (
                "model = \"linear\"\na1 = 0.1\na2 = { values = [0.2, -1] }",
                "[slip] a2",
            ),
            ("model = \"linear\"\na = 0.1\nv_eps = 0", "[slip] v_eps"),
            (
                "model = \"linear\"\na = 0.1\nv_eps = { values = [1e-4, 0.0] }",
                "[slip] v_eps",
            ),
            ("model = \"linear\"", "[slip] a"),
            (
                "model = \"linear\"\na = 0.1\nsurface = \"ice\"",
                "[slip] surface",
            ),
            (
                "model = \"pacejka\"\nsurface = \"gravel\"",
                "[slip] surface",
            ),
            (
                "model = \"pacejka\"\nsurface = [\"ice\", \"mud\"]",
                "[slip] surface",
            ),
            (
                "model = \"pacejka\"\nsurface = [\"ice\", \"ice\"]",
                "[slip] surface",
            ),
            ("model = \"pacejka\"\nsurface = []", "[slip] surface"),
            ("model = \"pacejka\"\nB = 0\nC = 2\nD = 1", "[slip] B"),
            (
                "model = \"pacejka\"\nB = 4\nC = { values = [1, -2] }\nD = 1",
                "[slip] C",
            ),
            ("model = \"pacejka\"\nB = 4\nC = 2\nD = 0", "[slip] D"),
            ("model = \"pacejka\"\nB = 4\nC = 2", "[slip] D"),
            ("model = \"pacejka\"\nB = 4\nC = 3.5\nD = 1", "[slip] C"),
            ("model = \"pacejka\"\nsurface = \"ice\"\ng = 0", "[slip] g"),
            (
                "model = \"pacejka\"\nsurface = \"ice\"\nv_eps = -1",
                "[slip] v_eps",
            ),
            (
                "model = \"pacejka\"\nsurface = \"ice\"\nmu = 1",
                "[slip] mu",
            ),
            ("model = \"skid\"", "[slip] model"),
            ("model = [\"linear\", \"pacejka\"]\na = 0.1", "[slip] model"),
            ("a = 0.1", "[slip] model"),
            ("model = \"none\"\na = 0.1", "[slip] a"),
        ];
        for (body, needle) in cases {
            let e = slip(body).unwrap_err().to_string();
            assert!(e.contains(needle), "{body}: expected `{needle}` in: {e}");
        }
        // Slip with the reduced model: there is none.
        let text = format!("{FIG2}\n[slip]\nmodel = \"linear\"\na = 0.1\n")
            .replace("model = \"full\"", "model = \"reduced\"");
        let e = SweepSpec::parse(&text).unwrap_err().to_string();
        assert!(e.contains("[slip] model") && e.contains("reduced"), "{e}");
        let text = format!("{FIG2}\n[slip]\nmodel = \"none\"\n")
            .replace("model = \"full\"", "model = \"reduced\"");
        assert!(SweepSpec::parse(&text).unwrap().slip.is_none());
    }
}
