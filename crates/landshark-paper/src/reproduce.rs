//! Runs Table 1 on the full model and judges the paper's claims from the
//! numbers. Nothing here decides a verdict by hand: every `agrees` is a
//! comparison of simulated quantities with the printed statement.

use std::collections::BTreeMap;

use serde::Serialize;

use landshark_dynamics::stop::{plan_stop, StopPlan};
use landshark_dynamics::{Partition, Region, Sample, SimError};

use crate::table1::{rows, Row, END, SWITCH};

/// One claim of the paper and what the simulation says.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// Short identifier of the claim.
    pub id: String,
    /// What is claimed, in words.
    pub claim: String,
    /// The paper's statement.
    pub paper: String,
    /// The simulated numbers, in words.
    pub simulated: String,
    /// Whether the numbers bear the claim out.
    pub agrees: bool,
    /// The same numbers, machine-readable.
    pub numbers: BTreeMap<String, f64>,
}

/// The partition analysis of one robot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    /// The paper's Lambda; `None` when M1 = M2.
    pub lambda: Option<f64>,
    /// Written as its label in JSON.
    #[serde(serialize_with = "region_label")]
    pub region: Region,
    /// The MTI angle (rad), when `-1 < Lambda < 1`.
    pub mti_angle: Option<f64>,
    /// The critical amplitude (rad), where there is one.
    pub critical_amplitude: Option<f64>,
}

fn region_label<S: serde::Serializer>(region: &Region, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(region.label())
}

impl Analysis {
    fn of(row: &Row) -> Self {
        let p = Partition::new(&row.robot());
        Self {
            lambda: p.lambda(),
            region: p.region(),
            mti_angle: p.mti_angle(),
            critical_amplitude: p.critical_amplitude(),
        }
    }
}

/// A simulated Table 1 row.
#[derive(Debug, Clone, PartialEq)]
pub struct RowRun {
    /// The row as printed.
    pub row: Row,
    /// Lemmas 1-3 for its robot.
    pub analysis: Analysis,
    /// Samples on the output grid, 0 to 20 pi.
    pub samples: Vec<Sample>,
    /// The exact state at every segment boundary (0, [10 pi,] 20 pi).
    pub boundaries: Vec<Sample>,
}

impl RowRun {
    /// Net change of rho over segment `k`.
    pub fn delta_rho(&self, k: usize) -> f64 {
        self.boundaries[k + 1].rho - self.boundaries[k].rho
    }

    fn speed_x(s: &Sample) -> f64 {
        s.velocity()[0]
    }
}

/// A gait that does what the paper meant, where the printed one does not.
#[derive(Debug, Clone, PartialEq)]
pub struct Intent {
    /// The claim it answers.
    pub claim: String,
    /// What the amended gait is, in words.
    pub text: String,
    /// The row simulated with the amended gait (second segment amplitude).
    pub amplitude: f64,
    /// The simulated row with the amended gait.
    pub run: RowRun,
    /// Where it comes to rest when halted (row 3), if it does.
    pub stop: Option<Sample>,
}

/// Everything `landshark reproduce` reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Reproduction {
    /// The relative tolerance of every run.
    pub rtol: f64,
    /// The four rows, simulated.
    pub runs: Vec<RowRun>,
    /// The paper's claims and what the simulations say.
    pub claims: Vec<Claim>,
    /// Amended gaits for claims the printed gaits do not bear out.
    pub intents: Vec<Intent>,
    /// Fig. 6 (slip), when run ([`Reproduction::add_fig6`]).
    pub fig6: Option<crate::fig6::Fig6>,
}

fn sign_word(s: i8) -> &'static str {
    if s > 0 {
        "rho_dot > 0"
    } else {
        "rho_dot < 0"
    }
}

/// Simulates `row` with the given second-segment amplitude.
fn run_row(row: &Row, second: Option<f64>, rtol: f64, dt: f64) -> Result<RowRun, SimError> {
    let gait = row.gait_with(second);
    let samples = row.simulation(gait.clone(), rtol, dt, END).samples()?;
    let mut boundaries = vec![samples[0]];
    for s in &row.segments {
        // A run that ends exactly on the boundary gives the state there.
        let last = row
            .simulation(gait.clone(), rtol, s.t1, s.t1)
            .run(|_| {})?
            .last;
        boundaries.push(last);
    }
    Ok(RowRun {
        row: row.clone(),
        analysis: Analysis::of(row),
        samples,
        boundaries,
    })
}

fn fmt_signed(v: f64) -> String {
    format!("{v:+.6}")
}

fn segment_claim(run: &RowRun, k: usize, id: &str) -> Claim {
    let seg = run.row.segments[k];
    let d = run.delta_rho(k);
    let (a, b) = (&run.boundaries[k], &run.boundaries[k + 1]);
    let agrees = (d > 0.0 && seg.sign > 0) || (d < 0.0 && seg.sign < 0);
    let mut numbers = BTreeMap::new();
    numbers.insert("t0".into(), seg.t0);
    numbers.insert("t1".into(), seg.t1);
    numbers.insert("delta_rho".into(), d);
    numbers.insert("rho_t0".into(), a.rho);
    numbers.insert("rho_t1".into(), b.rho);
    numbers.insert("x_dot_t1".into(), RowRun::speed_x(b));
    let (com_distance, com_path) = (
        Point::CentreOfMass.distance(&run.boundaries[0], b),
        Point::CentreOfMass.path_length(run, b),
    );
    numbers.insert("com_distance_t1".into(), com_distance);
    numbers.insert("com_path_t1".into(), com_path);
    numbers.insert("amplitude".into(), seg.amplitude);
    if let Some(a_star) = run.analysis.critical_amplitude {
        numbers.insert("critical_amplitude".into(), a_star);
    }
    let why = match (agrees, run.analysis.critical_amplitude) {
        (false, Some(a_star)) => format!(
            "; the amplitude {} rad is {} the critical amplitude a* = {a_star:.4} rad, so the cycle-averaged rho_dot keeps the sign it has near phi = 0",
            seg.amplitude,
            if seg.amplitude < a_star { "below" } else { "above" }
        ),
        _ => String::new(),
    };
    Claim {
        id: id.into(),
        claim: format!(
            "Table 1 row {} (M2/M1 = {}, L2/L1 = {}), gait {} sin({}t) on {:.4} < t < {:.4}: the net change of the scaled momentum over the segment has the printed sign",
            run.row.number, run.row.mass_ratio, run.row.length_ratio, seg.amplitude, seg.omega, seg.t0, seg.t1
        ),
        paper: format!("{} ({} region)", sign_word(seg.sign), run.row.region.label()),
        simulated: format!(
            "delta rho = {} (rho {:.6} -> {:.6}); at t = {:.4}: x_dot = {:+.4} m/s, the centre of mass {com_distance:.2} m from its start in a straight line ({com_path:.2} m along its path){why}",
            fmt_signed(d),
            a.rho,
            b.rho,
            seg.t1,
            RowRun::speed_x(b),
        ),
        agrees,
        numbers,
    }
}

/// The two points of the robot whose travel the report gives: the paper's
/// Fig. 4 follows the joint (its "linkage point"), `landshark stop` and
/// Fig. 3 the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Point {
    /// The revolute joint (the paper's linkage point).
    Joint,
    /// The centre of mass of the two links.
    CentreOfMass,
}

impl Point {
    fn at(self, s: &Sample) -> (f64, f64) {
        match self {
            Point::Joint => (s.joint[0], s.joint[1]),
            Point::CentreOfMass => (s.x, s.y),
        }
    }

    /// Straight-line distance between the point's positions in `a` and `b`.
    pub fn distance(self, a: &Sample, b: &Sample) -> f64 {
        let ((xa, ya), (xb, yb)) = (self.at(a), self.at(b));
        (xb - xa).hypot(yb - ya)
    }

    /// Length of the point's path from the start of `run` to the state
    /// `until`: the polyline through the start, the output samples in
    /// between and `until` (it converges to the arc length from below as
    /// the output interval shrinks).
    pub fn path_length(self, run: &RowRun, until: &Sample) -> f64 {
        let pts: Vec<(f64, f64)> = std::iter::once(&run.boundaries[0])
            .chain(
                run.samples
                    .iter()
                    .filter(|s| s.t > run.boundaries[0].t && s.t < until.t),
            )
            .chain(std::iter::once(until))
            .map(|s| self.at(s))
            .collect();
        pts.windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum()
    }
}

/// "the joint is 2.88 m from its start in a straight line (12.9 m along its
/// path)", for the point between `t0` and the sample `at`.
fn travel_words(point: Point, run: &RowRun, at: &Sample) -> String {
    let name = match point {
        Point::Joint => "the joint",
        Point::CentreOfMass => "the centre of mass",
    };
    format!(
        "{name} is {:.2} m from its start in a straight line ({:.2} m along its path)",
        point.distance(&run.boundaries[0], at),
        point.path_length(run, at)
    )
}

fn stop_claim(run: &RowRun, plan: &StopPlan) -> Claim {
    let (at_switch, at_end) = (&run.boundaries[1], &run.boundaries[2]);
    let d2 = run.delta_rho(1);
    // Momentum stops building: its magnitude falls over the second gait.
    let draining = d2 * at_switch.rho < 0.0;
    let start = &run.boundaries[0];
    let mut numbers = BTreeMap::new();
    numbers.insert("rho_switch".into(), at_switch.rho);
    numbers.insert("rho_end".into(), at_end.rho);
    numbers.insert("delta_rho_after_switch".into(), d2);
    for (name, at) in [("switch", at_switch), ("end", at_end)] {
        numbers.insert(
            format!("joint_distance_{name}"),
            Point::Joint.distance(start, at),
        );
        numbers.insert(
            format!("joint_path_{name}"),
            Point::Joint.path_length(run, at),
        );
    }
    numbers.insert("paper_travel".into(), 1.8);
    let (stops, stop_text) = match plan {
        StopPlan::Stops { event, .. } if event.t > SWITCH && event.t <= END => {
            numbers.insert("t_stop".into(), event.t);
            numbers.insert(
                "joint_distance_stop".into(),
                Point::Joint.distance(start, &event.sample),
            );
            numbers.insert(
                "com_distance_stop".into(),
                Point::CentreOfMass.distance(start, &event.sample),
            );
            (
                true,
                format!(
                    "rho returns to zero at t = {:.6} s; halting the joint there leaves the robot at rest, its centre of mass {:.2} m and its joint {:.2} m from their starts in a straight line",
                    event.t,
                    Point::CentreOfMass.distance(start, &event.sample),
                    Point::Joint.distance(start, &event.sample)
                ),
            )
        }
        StopPlan::Stops { event, .. } => (
            false,
            format!("rho first returns to zero at t = {:.4} s, outside 10pi < t <= 20pi", event.t),
        ),
        StopPlan::NeverReturns { .. } => (
            false,
            "rho never returns to zero before t = 20pi, so halting the joint cannot bring the robot to rest".into(),
        ),
    };
    Claim {
        id: "fig4-stop".into(),
        claim: "After the switch the Table 1 row 3 robot stops building momentum and can be brought to rest by halting the joint".into(),
        paper: "\"after moving about 1.8 meters, the Land-shark is merely moving in place\" and ceasing actuation keeps it in place (Fig. 4)".into(),
        simulated: format!(
            "after the switch rho goes {:.6} -> {:.6} (delta rho = {}, momentum {}); {stop_text}; at the switch {}, at t = 20pi {}",
            at_switch.rho,
            at_end.rho,
            fmt_signed(d2),
            if draining { "draining" } else { "still building" },
            travel_words(Point::Joint, run, at_switch),
            travel_words(Point::Joint, run, at_end),
        ),
        agrees: draining && stops,
        numbers,
    }
}

/// An amplitude comfortably past `a*`, rounded up to 0.05 rad.
fn amended_amplitude(a_star: f64) -> f64 {
    (((a_star + 0.05) * 20.0).ceil() / 20.0).min(1.5)
}

/// rho at t = 20pi of row 3 with second amplitude `a`.
fn rho_at_end(row: &Row, a: f64, rtol: f64) -> Result<f64, SimError> {
    Ok(row
        .simulation(row.gait_with(Some(a)), rtol, END, END)
        .run(|_| {})?
        .last
        .rho)
}

/// The smallest second-gait amplitude that brings the row 3 robot's
/// momentum back to zero by t = 20pi (so that it can be halted within the
/// printed run), rounded up to 0.05 rad, and where it then stops.
fn stop_intent(run: &RowRun, rtol: f64, output_dt: f64) -> Result<Option<Intent>, SimError> {
    let Some(a_star) = run.analysis.critical_amplitude else {
        return Ok(None);
    };
    let row = &run.row;
    let (lo, hi) = (a_star, 1.5);
    let (f_lo, f_hi) = (rho_at_end(row, lo, rtol)?, rho_at_end(row, hi, rtol)?);
    if f_lo.signum() == f_hi.signum() {
        return Ok(None);
    }
    // Brent on the amplitude; each evaluation is one trajectory.
    let mut failure = None;
    let root = landshark_dynamics::roots::brent(
        |a| match rho_at_end(row, a, rtol) {
            Ok(r) => r,
            Err(e) => {
                failure = Some(e);
                f64::NAN
            }
        },
        lo,
        hi,
        1e-6,
    );
    if let Some(e) = failure {
        return Err(e);
    }
    let Some(a_zero) = root else {
        return Ok(None);
    };
    let a = ((a_zero * 20.0).ceil() / 20.0).max(a_zero + 1e-3).min(1.5);
    let amended = run_row(row, Some(a), rtol, output_dt)?;
    let stop = match plan_stop(
        &row.simulation(row.gait_with(Some(a)), rtol, output_dt, END),
        0.0,
    )? {
        StopPlan::Stops { event, .. } if event.t > SWITCH => Some(event.sample),
        _ => None,
    };
    let text = match &stop {
        Some(s) => format!(
            "Row 3: a second gait a sin(2t) brings rho back to zero by t = 20pi once a >= {a_zero:.4} rad; with {a} sin(2t) rho returns to zero at t = {:.4} s, where halting the joint leaves the robot at rest: {} (as `landshark stop` reports it), and {}",
            s.t,
            travel_words(Point::CentreOfMass, &amended, s),
            travel_words(Point::Joint, &amended, s),
        ),
        None => format!("Row 3: with {a} sin(2t) after the switch rho does not return to zero by 20pi"),
    };
    Ok(Some(Intent {
        claim: "fig4-stop".into(),
        text,
        amplitude: a,
        run: amended,
        stop,
    }))
}

/// Runs Table 1 and judges every claim, at relative tolerance `rtol`, with
/// samples every `output_dt` seconds.
pub fn reproduce(rtol: f64, output_dt: f64) -> Result<Reproduction, SimError> {
    let table = rows();
    let runs: Vec<RowRun> = table
        .iter()
        .map(|row| run_row(row, None, rtol, output_dt))
        .collect::<Result<_, _>>()?;
    let mut claims = vec![
        segment_claim(&runs[0], 0, "table1-row1"),
        segment_claim(&runs[1], 0, "table1-row2"),
        segment_claim(&runs[2], 0, "table1-row3-gait1"),
        segment_claim(&runs[2], 1, "table1-row3-gait2"),
        segment_claim(&runs[3], 0, "table1-row4-gait1"),
        segment_claim(&runs[3], 1, "table1-row4-gait2"),
    ];
    let row3 = &runs[2];
    let stop = plan_stop(
        &row3.row.simulation(row3.row.gait(), rtol, output_dt, END),
        0.0,
    )?;
    claims.push(stop_claim(row3, &stop));

    // For every disagreeing second-gait claim, the amplitude that does what
    // the paper meant: past the critical amplitude.
    let mut intents = Vec::new();
    for (id, run) in [
        ("table1-row3-gait2", &runs[2]),
        ("table1-row4-gait2", &runs[3]),
    ] {
        let (Some(a_star), false) = (
            run.analysis.critical_amplitude,
            claims.iter().any(|c| c.id == id && c.agrees),
        ) else {
            continue;
        };
        let a = amended_amplitude(a_star);
        let amended = run_row(&run.row, Some(a), rtol, output_dt)?;
        let d = amended.delta_rho(1);
        intents.push(Intent {
            claim: id.into(),
            text: format!(
                "Row {}: replace the second gait 0.46 sin(2t) by {a} sin(2t) (any amplitude above a* = {a_star:.4} rad): the net change of rho over 10pi < t < 20pi becomes {} ({})",
                run.row.number,
                fmt_signed(d),
                if (d > 0.0) == (run.row.segments[1].sign > 0) { "the printed sign" } else { "still not the printed sign" },
            ),
            amplitude: a,
            run: amended,
            stop: None,
        });
    }
    if claims.iter().any(|c| c.id == "fig4-stop" && !c.agrees) {
        if let Some(i) = stop_intent(row3, rtol, output_dt)? {
            intents.push(i);
        }
    }
    Ok(Reproduction {
        rtol,
        runs,
        claims,
        intents,
        fig6: None,
    })
}

impl Reproduction {
    /// Adds Fig. 6 and its claims.
    pub fn add_fig6(&mut self, f: crate::fig6::Fig6) {
        self.claims.extend(f.claims.iter().cloned());
        self.fig6 = Some(f);
    }

    /// The region analysis of each row, by row number.
    pub fn regions(&self) -> Vec<(usize, Region, &Analysis)> {
        self.runs
            .iter()
            .map(|r| (r.row.number, r.row.region, &r.analysis))
            .collect()
    }
}
