//! The paper's Table 1 robots and gaits, shared by the integration tests.

// Each test binary uses its own part of this module.
#![allow(dead_code)]

use landshark_dynamics::{Gait, Robot, Segment, Waveform};

/// The two-segment gait of Table 1 rows 3-4: `0.1 sin(9.2 t)` until
/// `switch_at` (the paper's 10 pi), then `0.46 sin(2 t)`.
pub fn switching(switch_at: f64) -> Gait {
    Gait::new(vec![
        Segment {
            waveform: Waveform::sine(0.1, 9.2),
            until: Some(switch_at),
        },
        Segment {
            waveform: Waveform::sine(0.46, 2.0),
            until: None,
        },
    ])
    .unwrap()
}

/// The four Table 1 robots with their gaits, rows 3-4 switching at
/// `switch_at`.
pub fn table1(switch_at: f64) -> Vec<(Robot, Gait)> {
    vec![
        (
            Robot::paper(2.0, 2.0).unwrap(),
            Gait::single(Waveform::sine(0.05, 1.0)).unwrap(),
        ),
        (
            Robot::paper(1.0, 0.5).unwrap(),
            Gait::single(Waveform::sine(0.1, 1.0)).unwrap(),
        ),
        (Robot::paper(2.1, 0.5).unwrap(), switching(switch_at)),
        (Robot::paper(0.48, 2.0).unwrap(), switching(switch_at)),
    ]
}
