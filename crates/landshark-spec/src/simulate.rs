//! The spec of `landshark simulate` (and `landshark stop`).
//!
//! ```toml
//! [robot]
//! m1 = 1.0              # kg, default 1
//! l1 = 1.0              # m, default 1 (half the link length)
//! mass_ratio = 2.1      # M2/M1; or m2 = ... (not both)
//! length_ratio = 0.5    # L2/L1; or l2 = ... (not both)
//! # j1, j2 optional: default M_i L_i^2
//!
//! [[gait]]              # phi(t) = offset + amplitude sin(omega t + phase), global t
//! amplitude = 0.1
//! omega = 9.2
//! until = 31.41592653589793
//!
//! [[gait]]
//! amplitude = 0.46
//! omega = 2.0
//!
//! [sim]
//! t_end = 62.83185307179586
//! model = "full"        # or "reduced"
//! output_dt = 0.01
//! rtol = 1e-10
//! method = "auto"       # or "dop853", "bdf" (see landshark_dynamics::stiff)
//!
//! [initial]             # optional: x, y, theta, rho (default 0)
//!
//! [slip]                # optional: wheel skid (see `crate::slip`)
//! model = "pacejka"
//! surface = "ice"
//! ```

use serde::Deserialize;

use landshark_dynamics::{
    Gait, GaitError, Initial, Method, ModelKind, Num, ParamError, Robot, Segment, SimError,
    Simulation, Waveform,
};

use crate::slip::SlipSpec;
use crate::{default_model, from_toml, SpecError};

/// Default relative tolerance of `simulate`: reference quality.
pub const DEFAULT_RTOL: f64 = 1e-10;
/// Default output interval (s).
pub const DEFAULT_OUTPUT_DT: f64 = 0.01;

/// `[robot]` as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// `m1`: mass of link 1 (kg), default 1.
    pub m1: Option<f64>,
    /// `l1`: half-length of link 1 (m), default 1.
    pub l1: Option<f64>,
    /// `m2`: mass of link 2 (kg), instead of `mass_ratio`.
    pub m2: Option<f64>,
    /// `l2`: half-length of link 2 (m), instead of `length_ratio`.
    pub l2: Option<f64>,
    /// `mass_ratio`: M2/M1, instead of `m2`.
    pub mass_ratio: Option<f64>,
    /// `length_ratio`: L2/L1, instead of `l2`.
    pub length_ratio: Option<f64>,
    /// `j1`: inertia of link 1 (kg m^2), default M1 L1^2.
    pub j1: Option<f64>,
    /// `j2`: inertia of link 2 (kg m^2), default M2 L2^2.
    pub j2: Option<f64>,
}

/// One `[[gait]]` table as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// Amplitude (rad).
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Phase at `t = 0` (rad), default 0.
    #[serde(default)]
    pub phase: f64,
    /// Mean joint angle (rad), default 0.
    #[serde(default)]
    pub offset: f64,
    /// Switch time to the next segment (s); absent on the last.
    pub until: Option<f64>,
}

/// `[sim]` as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// End time (s).
    pub t_end: f64,
    /// `full` or `reduced`, default `full`.
    #[serde(default = "default_model")]
    pub model: String,
    /// Output interval (s), default the smaller of 0.01 and `t_end`.
    pub output_dt: Option<f64>,
    /// Relative tolerance, default [`DEFAULT_RTOL`].
    pub rtol: Option<f64>,
    /// Integration method: `auto` (default), `dop853` or `bdf`.
    pub method: Option<String>,
}

/// `[initial]` as written.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// x of the centre of mass (m), default 0.
    #[serde(default)]
    pub x: f64,
    /// y of the centre of mass (m), default 0.
    #[serde(default)]
    pub y: f64,
    /// Heading (rad), default 0.
    #[serde(default)]
    pub theta: f64,
    /// Scaled momentum (kg m/s), default 0.
    #[serde(default)]
    pub rho: f64,
}

/// The spec as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateSpec {
    /// `[robot]`.
    pub robot: RobotSpec,
    /// The `[[gait]]` tables, in time order.
    pub gait: Vec<SegmentSpec>,
    /// `[sim]`.
    pub sim: SimSpec,
    /// `[initial]`, optional.
    #[serde(default)]
    pub initial: InitialSpec,
    /// Wheel skid; absent means the ideal constraints.
    pub slip: Option<SlipSpec>,
}

/// Parses and validates a `simulate` spec.
pub fn parse_simulation(text: &str) -> Result<Simulation, SpecError> {
    let spec: SimulateSpec = from_toml(text)?;
    spec.to_simulation()
}

fn one_of(
    table: &str,
    ratio_key: &str,
    ratio: Option<f64>,
    abs_key: &str,
    abs: Option<f64>,
) -> Result<(Option<f64>, Option<f64>), SpecError> {
    match (ratio, abs) {
        (Some(_), Some(_)) => Err(SpecError::invalid(
            format!("[{table}] {ratio_key}"),
            format!("give either `{ratio_key}` or `{abs_key}`, not both"),
        )),
        (None, None) => Err(SpecError::invalid(
            format!("[{table}] {ratio_key}"),
            format!("missing: give `{ratio_key}` (a ratio) or `{abs_key}` (an absolute value)"),
        )),
        other => Ok(other),
    }
}

fn param_error(e: ParamError) -> SpecError {
    let field = match &e {
        ParamError::NotFinite { field, .. } | ParamError::NotPositive { field, .. } => *field,
        // A ratio is the key of its larger side's value, or the ratio key.
        ParamError::OutOfScale { field, .. } => match *field {
            "M2/M1" => "mass_ratio",
            "L2/L1" => "length_ratio",
            f if f.starts_with("j1") => "j1",
            f if f.starts_with("j2") => "j2",
            f => f,
        },
    };
    SpecError::invalid(format!("[robot] {field}"), e.to_string())
}

fn gait_error(e: GaitError) -> SpecError {
    let field = match &e {
        GaitError::Empty => {
            return SpecError::invalid(
                "[[gait]]",
                "no gait segment; give at least one [[gait]] table",
            )
        }
        GaitError::NotFinite { segment, field, .. } => format!("[[gait]] #{segment} {field}"),
        GaitError::NonPositiveOmega { segment, .. } | GaitError::OmegaTooLarge { segment, .. } => {
            format!("[[gait]] #{segment} omega")
        }
        GaitError::PhaseTooLarge { segment, .. } => format!("[[gait]] #{segment} phase"),
        GaitError::Folds { segment, .. } => format!("[[gait]] #{segment} amplitude"),
        GaitError::UntilNotIncreasing { segment, .. }
        | GaitError::MissingUntil { segment }
        | GaitError::LastHasUntil { segment, .. } => format!("[[gait]] #{segment} until"),
        GaitError::Discontinuous { after, .. } => format!("[[gait]] #{after}"),
    };
    SpecError::invalid(field, e.to_string())
}

/// Largest |rho| at `t = 0`: beyond it the velocities (and their squares in
/// the energy) leave the range where the integrator's step control works.
pub const MAX_INITIAL_RHO: f64 = 1e6;

impl RobotSpec {
    /// The validated robot.
    pub fn to_robot(&self) -> Result<Robot, SpecError> {
        let (mass_ratio, m2) = one_of("robot", "mass_ratio", self.mass_ratio, "m2", self.m2)?;
        let (length_ratio, l2) = one_of("robot", "length_ratio", self.length_ratio, "l2", self.l2)?;
        let m1 = self.m1.unwrap_or(1.0);
        let l1 = self.l1.unwrap_or(1.0);
        for (key, v) in [("mass_ratio", mass_ratio), ("length_ratio", length_ratio)] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(SpecError::invalid(
                        format!("[robot] {key}"),
                        format!("{} must be a finite number > 0", Num(v)),
                    ));
                }
            }
        }
        let m2 = m2.unwrap_or_else(|| mass_ratio.expect("one is set") * m1);
        let l2 = l2.unwrap_or_else(|| length_ratio.expect("one is set") * l1);
        Robot::new(m1, m2, l1, l2, self.j1, self.j2).map_err(param_error)
    }
}

impl SegmentSpec {
    fn to_segment(&self) -> Segment {
        Segment {
            waveform: Waveform::Sinusoid {
                offset: self.offset,
                amplitude: self.amplitude,
                omega: self.omega,
                phase: self.phase,
            },
            until: self.until,
        }
    }
}

impl SimulateSpec {
    /// The validated gait schedule.
    pub fn to_gait(&self) -> Result<Gait, SpecError> {
        Gait::new(self.gait.iter().map(SegmentSpec::to_segment).collect()).map_err(gait_error)
    }

    /// The validated simulation.
    pub fn to_simulation(&self) -> Result<Simulation, SpecError> {
        let robot = self.robot.to_robot()?;
        // A switch at or past the end: the segments after it would never
        // run (and the gait's own checks would judge it at a time never
        // reached). Only of a valid t_end (its own check says what is wrong
        // with another), and not of the last segment (which has no until:
        // the gait's own check says so).
        let t_end = self.sim.t_end;
        let valid_end = t_end.is_finite() && t_end > 0.0;
        let before_last = self.gait.len().saturating_sub(1);
        if let Some((k, until)) = self
            .gait
            .iter()
            .take(before_last)
            .enumerate()
            .filter(|_| valid_end)
            .find_map(|(k, s)| s.until.filter(|u| *u >= t_end).map(|u| (k, u)))
        {
            return Err(SpecError::invalid(
                format!("[[gait]] #{} until", k + 1),
                format!(
                    "{} is not before [sim] t_end = {}: the segments after it would never run; \
                     switch earlier, raise t_end, or remove the later segments and this until",
                    Num(until),
                    Num(t_end)
                ),
            ));
        }
        let gait = self.to_gait()?;
        let model: ModelKind = self
            .sim
            .model
            .parse()
            .map_err(|m: String| SpecError::invalid("[sim] model", m))?;
        let model = match self.slip.as_ref().map(SlipSpec::to_law).transpose()? {
            Some(Some(_)) if model == ModelKind::Reduced => {
                return Err(SpecError::invalid(
                    "[slip] model",
                    "there is no reduced model under slip (the reduction needs the ideal \
                     constraints); set [sim] model = \"full\" or remove [slip]",
                ))
            }
            Some(Some(law)) => ModelKind::Slip(law),
            _ => model,
        };
        let method = match &self.sim.method {
            None => Method::Auto,
            Some(m) => m
                .parse()
                .map_err(|e: String| SpecError::invalid("[sim] method", e))?,
        };
        let output_dt = self.sim.output_dt.unwrap_or(DEFAULT_OUTPUT_DT.min(t_end));
        let rtol = self.sim.rtol.unwrap_or(DEFAULT_RTOL);
        let i = &self.initial;
        for (key, v) in [("x", i.x), ("y", i.y), ("theta", i.theta), ("rho", i.rho)] {
            if !v.is_finite() {
                return Err(SpecError::invalid(
                    format!("[initial] {key}"),
                    format!("{} is not a finite number", Num(v)),
                ));
            }
        }
        if i.rho.abs() > MAX_INITIAL_RHO {
            return Err(SpecError::invalid(
                "[initial] rho",
                format!(
                    "{} is larger in size than {MAX_INITIAL_RHO:e} kg m/s, the most landshark takes: \
                     the robot would move faster than the integrator can follow (the Table 1 robots \
                     reach rho of order 1; at 1e6 the row 3 run already exceeds its step budget)",
                    Num(i.rho)
                ),
            ));
        }
        let sim = Simulation {
            robot,
            gait,
            t_end,
            model,
            output_dt,
            rtol,
            initial: Initial {
                x: i.x,
                y: i.y,
                theta: i.theta,
                rho: i.rho,
            },
            method,
        };
        // The simulation's own checks of t_end, output_dt and rtol, with the
        // field they concern.
        sim.validate().map_err(|e| {
            let field = match e {
                SimError::BadEnd(_) | SimError::EndTooLate { .. } => "[sim] t_end",
                SimError::BadOutputDt { .. } | SimError::TooManyRows { .. } => "[sim] output_dt",
                SimError::Tolerance(_) => "[sim] rtol",
                _ => "[sim]",
            };
            SpecError::invalid(field, e.to_string())
        })?;
        Ok(sim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[robot]
mass_ratio = 2.1
length_ratio = 0.5

[[gait]]
amplitude = 0.1
omega = 9.2
until = 31.41592653589793

[[gait]]
amplitude = 0.46
omega = 2.0

[sim]
t_end = 62.83185307179586
model = "full"
output_dt = 0.01
rtol = 1e-10
"#;

    fn err(text: &str) -> String {
        parse_simulation(text).unwrap_err().to_string()
    }

    #[test]
    fn parses_the_issue_example() {
        let s = parse_simulation(GOOD).unwrap();
        assert_eq!(s.model, ModelKind::Full);
        assert!((s.robot.m2 - 2.1).abs() < 1e-15);
        assert_eq!(s.gait.segments().len(), 2);
        assert_eq!(s.rtol, 1e-10);
    }

    #[test]
    fn a_switch_at_or_past_t_end_names_the_segment_and_t_end() {
        for until in ["62.83185307179586", "100.0"] {
            let e = err(&GOOD.replace("until = 31.41592653589793", &format!("until = {until}")));
            assert!(
                e.contains("[[gait]] #1 until") && e.contains("t_end"),
                "{e}"
            );
        }
        // A bad t_end is told as such, and an until on the last segment
        // as the gait's own error.
        let e = err(&GOOD.replace("t_end = 62.83185307179586", "t_end = 0.0"));
        assert!(e.contains("t_end") && !e.contains("#1 until"), "{e}");
        let e = err(&GOOD.replace("omega = 2.0\n", "omega = 2.0\nuntil = 100.0\n"));
        assert!(e.contains("#2 until") && !e.contains("never run"), "{e}");
        // Before it (at 15 pi both segments are at phi = 0): accepted.
        let fifteen_pi = format!("until = {}", 15.0 * std::f64::consts::PI);
        parse_simulation(&GOOD.replace("until = 31.41592653589793", &fifteen_pi)).unwrap();
    }

    #[test]
    fn an_initial_momentum_past_the_bound_names_the_field_and_the_bound() {
        for rho in ["1e300", "-1.1e6"] {
            let e = err(&format!("{GOOD}\n[initial]\nrho = {rho}\n"));
            assert!(e.contains("[initial] rho") && e.contains("1e6"), "{e}");
        }
        let ok = parse_simulation(&format!("{GOOD}\n[initial]\nrho = -1e6\n")).unwrap();
        assert_eq!(ok.initial.rho, -1e6);
    }

    #[test]
    fn unknown_keys_name_the_key_and_line() {
        let e = err(&GOOD.replace("model = \"full\"", "modle = \"full\""));
        assert!(e.contains("modle") && e.contains("line 17"), "{e}");
        let e = err(&format!("{GOOD}\n[extra]\nx = 1\n"));
        assert!(e.contains("extra"), "{e}");
    }

    #[test]
    fn slip_tables_parse_into_their_laws() {
        use landshark_dynamics::{SlipLaw, Surface};
        let s =
            parse_simulation(&format!("{GOOD}\n[slip]\nmodel = \"linear\"\na = 0.05\n")).unwrap();
        assert!(matches!(s.model, ModelKind::Slip(SlipLaw::Linear { a, .. }) if a == [0.05, 0.05]));
        let s = parse_simulation(&format!(
            "{GOOD}\n[slip]\nmodel = \"linear\"\na1 = 0.05\na2 = 0.1\nv_eps = 1e-5\n"
        ))
        .unwrap();
        assert!(
            matches!(s.model, ModelKind::Slip(SlipLaw::Linear { a, v_eps }) if a == [0.05, 0.1] && v_eps == 1e-5)
        );
        let s = parse_simulation(&format!(
            "{GOOD}\n[slip]\nmodel = \"pacejka\"\nsurface = \"ice\"\n"
        ))
        .unwrap();
        assert!(
            matches!(s.model, ModelKind::Slip(SlipLaw::Pacejka { tyre, g, .. }) if tyre == Surface::Ice.coefficients() && g == 9.81)
        );
        let s = parse_simulation(&format!(
            "{GOOD}\n[slip]\nmodel = \"pacejka\"\nB = 8\nC = 1.5\nD = 0.5\n"
        ))
        .unwrap();
        assert!(matches!(s.model, ModelKind::Slip(SlipLaw::Pacejka { tyre, .. }) if tyre.e == 1.0));
        let s = parse_simulation(&format!(
            "{GOOD}\n[slip]\nmodel = \"linear-directional\"\na = 0.05\n"
        ))
        .unwrap();
        assert!(
            matches!(s.model, ModelKind::Slip(SlipLaw::LinearDirectional { a, .. }) if a == [0.05, 0.05])
        );
        assert_eq!(s.model.as_str(), "linear-directional");
        // "none" is the ideal model, bit for bit the same simulation.
        let s = parse_simulation(&format!("{GOOD}\n[slip]\nmodel = \"none\"\n")).unwrap();
        assert_eq!(s, parse_simulation(GOOD).unwrap());
    }

    #[test]
    fn bad_slip_input_names_the_field() {
        let slip = |body: &str| err(&format!("{GOOD}\n[slip]\n{body}\n"));
        for (body, key) in [
            ("model = \"linear\"\na = 0.0", "[slip] a1"),
            ("model = \"linear\"\na = -1", "[slip] a1"),
            ("model = \"linear\"\na = nan", "[slip] a1"),
            ("model = \"linear\"\na1 = 0.1\na2 = inf", "[slip] a2"),
            ("model = \"linear\"\na1 = 0.1", "[slip] a2"),
            ("model = \"linear\"", "[slip] a"),
            ("model = \"linear\"\na = 0.1\nv_eps = 0", "[slip] v_eps"),
            ("model = \"linear-directional\"\na = 0", "[slip] a1"),
            (
                "model = \"linear-directional\"\na = 0.1\nsurface = \"dry\"",
                "[slip] surface",
            ),
            (
                "model = \"linear\"\na = 0.1\nsurface = \"ice\"",
                "[slip] surface",
            ),
            (
                "model = \"pacejka\"\nsurface = \"gravel\"",
                "[slip] surface",
            ),
            ("model = \"pacejka\"\nB = 0\nC = 2\nD = 1", "[slip] B"),
            ("model = \"pacejka\"\nB = 4\nC = -2\nD = 1", "[slip] C"),
            ("model = \"pacejka\"\nB = 4\nC = 2\nD = 0", "[slip] D"),
            ("model = \"pacejka\"\nB = 4\nC = 2", "[slip] D"),
            (
                "model = \"pacejka\"\nsurface = \"ice\"\nv_eps = -1e-3",
                "[slip] v_eps",
            ),
            (
                "model = \"pacejka\"\nsurface = \"ice\"\na = 0.1",
                "[slip] a",
            ),
            ("model = \"skid\"", "[slip] model"),
            ("model = \"none\"\na = 0.1", "[slip] a"),
        ] {
            let e = slip(body);
            assert!(e.starts_with(&format!("`{key}`")), "{body}: {e}");
        }
        let e = slip("model = \"pacejka\"\nsurface = \"ice\"\nmu = 1");
        assert!(e.contains("mu"), "{e}");
        let e = err(&format!(
            "{}\n[slip]\nmodel = \"linear\"\na = 0.1\n",
            GOOD.replace("\"full\"", "\"reduced\"")
        ));
        assert!(
            e.starts_with("`[slip] model`") && e.contains("no reduced model"),
            "{e}"
        );
    }

    #[test]
    fn method_is_parsed_and_bad_names_are_refused() {
        use landshark_dynamics::Method;
        assert_eq!(parse_simulation(GOOD).unwrap().method, Method::Auto);
        for m in Method::ALL {
            let text = GOOD.replace("rtol = 1e-10", &format!("rtol = 1e-10\nmethod = \"{m}\""));
            assert_eq!(parse_simulation(&text).unwrap().method, m);
        }
        let e = err(&GOOD.replace("rtol = 1e-10", "rtol = 1e-10\nmethod = \"euler\""));
        assert!(e.starts_with("`[sim] method`") && e.contains("bdf"), "{e}");
    }

    #[test]
    fn malformed_toml_gives_line_and_column() {
        let e = parse_simulation("[robot\nmass_ratio = 1").unwrap_err();
        match e {
            SpecError::Toml { line, column, .. } => {
                assert_eq!(line, Some(1));
                assert!(column.is_some());
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn semantic_errors_name_the_field() {
        let cases = [
            (
                GOOD.replace("mass_ratio = 2.1", "mass_ratio = 2.1\nm2 = 3.0"),
                "mass_ratio",
            ),
            (
                GOOD.replace("mass_ratio = 2.1", "mass_ratio = -1.0"),
                "mass_ratio",
            ),
            (
                GOOD.replace("mass_ratio = 2.1", "mass_ratio = 2.1\nm1 = nan"),
                "m1",
            ),
            (
                GOOD.replace("length_ratio = 0.5", "length_ratio = 0.5\nj2 = 0.0"),
                "j2",
            ),
            (
                GOOD.replace("amplitude = 0.46", "amplitude = 1.6"),
                "#2 amplitude",
            ),
            (
                GOOD.replace("amplitude = 0.46", "amplitude = 0.46\noffset = 0.2"),
                "#2",
            ),
            (
                GOOD.replace("t_end = 62.83185307179586", "t_end = 0.0"),
                "t_end",
            ),
            (
                GOOD.replace("output_dt = 0.01", "output_dt = 100.0"),
                "output_dt",
            ),
            (
                GOOD.replace("output_dt = 0.01", "output_dt = -1.0"),
                "output_dt",
            ),
            (
                GOOD.replace("model = \"full\"", "model = \"fast\""),
                "model",
            ),
        ];
        for (text, field) in cases {
            let e = err(&text);
            assert!(e.contains(field), "expected `{field}` in: {e}");
        }
        assert!(
            err(&GOOD.replace("amplitude = 0.46", "amplitude = 0.46\noffset = 0.2"))
                .contains("continuous")
        );
    }
}
