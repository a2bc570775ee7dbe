//! The paper's Table 1: four robots, one per region, and their gaits, in
//! global time (the two-segment gaits switch at t = 10 pi and end at 20 pi;
//! the single gaits run 20 pi).

use std::f64::consts::PI;

use landshark_dynamics::{Gait, Initial, ModelKind, Region, Robot, Segment, Simulation, Waveform};

/// The switch time of the two-segment gaits.
pub const SWITCH: f64 = 10.0 * PI;
/// The end of every Table 1 run.
pub const END: f64 = 20.0 * PI;

/// One gait segment as printed, with the printed sign of `rho_dot`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrintedSegment {
    /// Amplitude (rad).
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Start of the segment (s).
    pub t0: f64,
    /// End of the segment (s).
    pub t1: f64,
    /// +1 for "rho_dot > 0", -1 for "rho_dot < 0".
    pub sign: i8,
}

/// One row of Table 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Row number, from 1.
    pub number: usize,
    /// The region the paper places the robot in.
    pub region: Region,
    /// M2/M1.
    pub mass_ratio: f64,
    /// L2/L1.
    pub length_ratio: f64,
    /// The gait segments, in time order.
    pub segments: Vec<PrintedSegment>,
}

impl Row {
    /// The row's robot (the paper's, M1 = 1 kg, L1 = 1 m).
    pub fn robot(&self) -> Robot {
        Robot::paper(self.mass_ratio, self.length_ratio).expect("Table 1 ratios are positive")
    }

    /// The gait, optionally with the amplitude of segment 2 replaced.
    pub fn gait_with(&self, second_amplitude: Option<f64>) -> Gait {
        let n = self.segments.len();
        let segs = self
            .segments
            .iter()
            .enumerate()
            .map(|(i, s)| Segment {
                waveform: Waveform::sine(
                    if i == 1 {
                        second_amplitude.unwrap_or(s.amplitude)
                    } else {
                        s.amplitude
                    },
                    s.omega,
                ),
                until: (i + 1 < n).then_some(s.t1),
            })
            .collect();
        Gait::new(segs)
            .expect("Table 1 gaits are continuous: sin vanishes at 10 pi for both omegas")
    }

    /// The row's gait schedule.
    pub fn gait(&self) -> Gait {
        self.gait_with(None)
    }

    /// The printed gait as text, e.g. `0.1 sin(9.2t), 0 < t < 10pi`.
    pub fn gait_text(&self) -> String {
        self.gait_text_with(None)
    }

    /// The gait as text, with the amplitude of segment 2 replaced.
    pub fn gait_text_with(&self, second_amplitude: Option<f64>) -> String {
        self.segments
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let amplitude = if i == 1 {
                    second_amplitude.unwrap_or(s.amplitude)
                } else {
                    s.amplitude
                };
                let span = if self.segments.len() > 1 {
                    format!(", {} < t < {}", pi_text(s.t0), pi_text(s.t1))
                } else {
                    String::new()
                };
                let w = if s.omega == 1.0 {
                    String::new()
                } else {
                    format!("{}", s.omega)
                };
                format!("{amplitude} sin({w}t){span}")
            })
            .collect::<Vec<_>>()
            .join(", then ")
    }

    /// The simulation of this row with the full model.
    pub fn simulation(&self, gait: Gait, rtol: f64, output_dt: f64, t_end: f64) -> Simulation {
        Simulation {
            robot: self.robot(),
            gait,
            t_end,
            model: ModelKind::Full,
            output_dt,
            rtol,
            initial: Initial::default(),
            method: landshark_dynamics::Method::Auto,
        }
    }
}

fn pi_text(t: f64) -> String {
    let k = (t / PI).round();
    if k == 0.0 {
        "0".into()
    } else {
        format!("{k}pi")
    }
}

/// The four rows as printed.
pub fn rows() -> Vec<Row> {
    let single = |a: f64, w: f64, sign: i8| {
        vec![PrintedSegment {
            amplitude: a,
            omega: w,
            t0: 0.0,
            t1: END,
            sign,
        }]
    };
    let switching = |s1: i8, s2: i8| {
        vec![
            PrintedSegment {
                amplitude: 0.1,
                omega: 9.2,
                t0: 0.0,
                t1: SWITCH,
                sign: s1,
            },
            PrintedSegment {
                amplitude: 0.46,
                omega: 2.0,
                t0: SWITCH,
                t1: END,
                sign: s2,
            },
        ]
    };
    vec![
        Row {
            number: 1,
            region: Region::Increasing,
            mass_ratio: 2.0,
            length_ratio: 2.0,
            segments: single(0.05, 1.0, 1),
        },
        Row {
            number: 2,
            region: Region::Decreasing,
            mass_ratio: 1.0,
            length_ratio: 0.5,
            segments: single(0.1, 1.0, -1),
        },
        Row {
            number: 3,
            region: Region::GaitDependentPlus,
            mass_ratio: 2.1,
            length_ratio: 0.5,
            segments: switching(1, -1),
        },
        Row {
            number: 4,
            region: Region::GaitDependentMinus,
            mass_ratio: 0.48,
            length_ratio: 2.0,
            segments: switching(-1, 1),
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use landshark_dynamics::Partition;

    #[test]
    fn rows_are_in_the_regions_the_paper_names() {
        for row in rows() {
            assert_eq!(
                Partition::new(&row.robot()).region(),
                row.region,
                "row {}",
                row.number
            );
            row.gait();
        }
    }

    #[test]
    fn gait_text_reads_like_the_table() {
        assert_eq!(rows()[0].gait_text(), "0.05 sin(t)");
        assert_eq!(
            rows()[2].gait_text(),
            "0.1 sin(9.2t), 0 < t < 10pi, then 0.46 sin(2t), 10pi < t < 20pi"
        );
    }
}
