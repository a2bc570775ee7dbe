//! Gaits: the prescribed joint angle `phi(t)` (half the inter-link angle).
//!
//! A gait is a schedule of segments in *global* time (the paper's Table 1
//! uses global time: the second gait is `0.46 sin(2t)` evaluated at the
//! global `t`, not at the time since the switch). `phi` must be continuous at
//! a switch; `phi_dot` may jump, which the full model answers with impulsive
//! constraint forces.
//!
//! New waveforms are added as variants of [`Waveform`]; everything downstream only
//! calls [`Waveform::eval`] and [`Waveform::max_abs_phi`].

use std::f64::consts::FRAC_PI_2;

use crate::error::GaitError;

/// Largest jump of `phi` at a switch treated as continuous (rad). Switch
/// times are usually given to ~1e-15 relative, so the sinusoids agree to
/// ~1e-13 rad where they are meant to; anything larger is a user error.
pub const CONTINUITY_TOLERANCE: f64 = 1e-9;

/// Fastest joint oscillation (rad/s), some 160 kHz: far beyond any
/// actuator. The model has no time scale of its own, so a faster gait only
/// runs the same path in less time; the bound keeps its accelerations,
/// amplitude omega^2, far from overflow (cells failed from about 1e150).
pub const MAX_OMEGA: f64 = 1e6;

/// What a refusal of an omega beyond [`MAX_OMEGA`] says to do.
pub const MAX_OMEGA_WHY: &str =
    "the model has no time scale: a slower gait gives the same path over a longer time";

/// Largest |phase| (rad): `omega t + phase` keeps the digits of `t` only
/// when the phase is of the order of a turn; give phases modulo 2 pi.
pub const MAX_PHASE: f64 = 1000.0;

/// Joint angle and its first two derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// `phi` (rad).
    pub phi: f64,
    /// `d phi / dt` (rad/s).
    pub phi_dot: f64,
    /// `d^2 phi / dt^2` (rad/s^2).
    pub phi_ddot: f64,
}

/// The waveform of one gait segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Waveform {
    /// `phi(t) = offset + amplitude sin(omega t + phase)`, `t` global time.
    Sinusoid {
        /// Mean joint angle (rad).
        offset: f64,
        /// Amplitude (rad).
        amplitude: f64,
        /// Angular frequency (rad/s).
        omega: f64,
        /// Phase at `t = 0` (rad).
        phase: f64,
    },
    /// The joint held still at `phi` (used to halt the robot).
    Hold {
        /// The joint angle held (rad).
        phi: f64,
    },
}

impl Waveform {
    /// A zero-offset, zero-phase sinusoid `amplitude sin(omega t)`.
    pub fn sine(amplitude: f64, omega: f64) -> Self {
        Waveform::Sinusoid {
            offset: 0.0,
            amplitude,
            omega,
            phase: 0.0,
        }
    }

    /// `phi`, `phi_dot`, `phi_ddot` at global time `t`.
    #[inline(always)]
    pub fn eval(&self, t: f64) -> JointState {
        match *self {
            Waveform::Sinusoid {
                offset,
                amplitude,
                omega,
                phase,
            } => {
                let (s, c) = crate::angles::sin_cos(omega * t + phase);
                JointState {
                    phi: offset + amplitude * s,
                    phi_dot: amplitude * omega * c,
                    phi_ddot: -amplitude * omega * omega * s,
                }
            }
            Waveform::Hold { phi } => JointState {
                phi,
                phi_dot: 0.0,
                phi_ddot: 0.0,
            },
        }
    }

    /// Upper bound of `|phi|` over all time.
    pub fn max_abs_phi(&self) -> f64 {
        match *self {
            Waveform::Sinusoid {
                offset, amplitude, ..
            } => offset.abs() + amplitude.abs(),
            Waveform::Hold { phi } => phi.abs(),
        }
    }

    /// Lower bound of `|phi|` over a full period (0 when the sinusoid
    /// crosses zero).
    pub fn min_abs_phi(&self) -> f64 {
        match *self {
            Waveform::Sinusoid {
                offset, amplitude, ..
            } => (offset.abs() - amplitude.abs()).max(0.0),
            Waveform::Hold { phi } => phi.abs(),
        }
    }

    /// Period in seconds, if the waveform is periodic and moving.
    pub fn period(&self) -> Option<f64> {
        match *self {
            Waveform::Sinusoid {
                omega, amplitude, ..
            } if omega > 0.0 && amplitude != 0.0 => Some(std::f64::consts::TAU / omega),
            _ => None,
        }
    }

    fn validate(&self, segment: usize) -> Result<(), GaitError> {
        let finite = |field: &'static str, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(GaitError::NotFinite {
                    segment,
                    field,
                    value,
                })
            }
        };
        match *self {
            Waveform::Sinusoid {
                offset,
                amplitude,
                omega,
                phase,
            } => {
                finite("offset", offset)?;
                finite("amplitude", amplitude)?;
                finite("omega", omega)?;
                finite("phase", phase)?;
                if omega <= 0.0 {
                    return Err(GaitError::NonPositiveOmega {
                        segment,
                        value: omega,
                    });
                }
                if omega > MAX_OMEGA {
                    return Err(GaitError::OmegaTooLarge {
                        segment,
                        value: omega,
                    });
                }
                if phase.abs() > MAX_PHASE {
                    return Err(GaitError::PhaseTooLarge {
                        segment,
                        value: phase,
                    });
                }
            }
            Waveform::Hold { phi } => finite("phi", phi)?,
        }
        let reach = self.max_abs_phi();
        if reach >= FRAC_PI_2 {
            return Err(GaitError::Folds { segment, reach });
        }
        Ok(())
    }
}

/// One segment of a schedule: `waveform` holds until `until` (exclusive), the
/// last segment has no end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// The joint's motion during this segment.
    pub waveform: Waveform,
    /// Global time (s) at which the next segment takes over; `None` on the last segment.
    pub until: Option<f64>,
}

/// A validated piecewise gait.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    segments: Vec<Segment>,
}

impl Gait {
    /// Validates and builds a schedule. Segments are numbered from 1 in
    /// errors, as a user counts `[[gait]]` tables.
    pub fn new(segments: Vec<Segment>) -> Result<Self, GaitError> {
        if segments.is_empty() {
            return Err(GaitError::Empty);
        }
        let last = segments.len() - 1;
        let mut previous = f64::NEG_INFINITY;
        for (i, seg) in segments.iter().enumerate() {
            let number = i + 1;
            seg.waveform.validate(number)?;
            match (i == last, seg.until) {
                (false, None) => return Err(GaitError::MissingUntil { segment: number }),
                (true, Some(until)) => {
                    return Err(GaitError::LastHasUntil {
                        segment: number,
                        until,
                    })
                }
                (false, Some(until)) => {
                    if !until.is_finite() {
                        return Err(GaitError::NotFinite {
                            segment: number,
                            field: "until",
                            value: until,
                        });
                    }
                    if until <= previous || until <= 0.0 {
                        return Err(GaitError::UntilNotIncreasing {
                            segment: number,
                            until,
                            previous: previous.max(0.0),
                        });
                    }
                    previous = until;
                }
                (true, None) => {}
            }
        }
        for (i, pair) in segments.windows(2).enumerate() {
            let t = pair[0].until.expect("checked above");
            let before = pair[0].waveform.eval(t).phi;
            let after = pair[1].waveform.eval(t).phi;
            if (before - after).abs() > CONTINUITY_TOLERANCE {
                return Err(GaitError::Discontinuous {
                    t,
                    before: i + 1,
                    after: i + 2,
                    phi_before: before,
                    phi_after: after,
                });
            }
        }
        Ok(Self { segments })
    }

    /// A single waveform for all time.
    pub fn single(waveform: Waveform) -> Result<Self, GaitError> {
        Self::new(vec![Segment {
            waveform,
            until: None,
        }])
    }

    /// The segments, in time order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Start time of segment `k` (the previous segment's `until`, or -inf).
    pub fn segment_start(&self, k: usize) -> f64 {
        if k == 0 {
            f64::NEG_INFINITY
        } else {
            self.segments[k - 1].until.expect("validated")
        }
    }

    /// End time of segment `k` (`+inf` for the last).
    pub fn segment_end(&self, k: usize) -> f64 {
        self.segments[k].until.unwrap_or(f64::INFINITY)
    }

    /// Index of the segment in force at `t` (right-continuous: at a switch
    /// the new segment is in force).
    pub fn segment_index(&self, t: f64) -> usize {
        self.segments
            .iter()
            .position(|s| s.until.is_none_or(|u| t < u))
            .unwrap_or(self.segments.len() - 1)
    }

    /// The joint state at `t` (right-continuous at switches).
    pub fn eval(&self, t: f64) -> JointState {
        self.segments[self.segment_index(t)].waveform.eval(t)
    }

    /// Switch times strictly inside `(t0, t1)`.
    pub fn switches_between(&self, t0: f64, t1: f64) -> Vec<f64> {
        self.segments
            .iter()
            .filter_map(|s| s.until)
            .filter(|&u| u > t0 && u < t1)
            .collect()
    }

    /// Upper bound of `|phi|` over the whole schedule.
    pub fn max_abs_phi(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| s.waveform.max_abs_phi())
            .fold(0.0, f64::max)
    }

    /// The schedule with `phi` negated (the mirror-image gait).
    pub fn mirrored(&self) -> Self {
        let segments = self
            .segments
            .iter()
            .map(|s| Segment {
                waveform: match s.waveform {
                    Waveform::Sinusoid {
                        offset,
                        amplitude,
                        omega,
                        phase,
                    } => Waveform::Sinusoid {
                        offset: -offset,
                        amplitude: -amplitude,
                        omega,
                        phase,
                    },
                    Waveform::Hold { phi } => Waveform::Hold { phi: -phi },
                },
                until: s.until,
            })
            .collect();
        Self { segments }
    }

    /// This schedule up to `t_hold`, then the joint held at `phi(t_hold)`.
    /// Continuous by construction; `phi_dot` drops to zero at `t_hold`.
    pub fn halted_at(&self, t_hold: f64) -> Self {
        let k = self.segment_index(t_hold);
        let phi = self.segments[k].waveform.eval(t_hold).phi;
        let mut segments: Vec<Segment> = self.segments[..=k].to_vec();
        segments[k].until = Some(t_hold);
        segments.push(Segment {
            waveform: Waveform::Hold { phi },
            until: None,
        });
        // A hold at a time that coincides with an earlier switch would leave
        // an empty segment; drop any such.
        segments.dedup_by(|b, a| a.until.is_some() && a.until == b.until);
        Self { segments }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table1_row3() -> Vec<Segment> {
        let ts = 10.0 * std::f64::consts::PI;
        vec![
            Segment {
                waveform: Waveform::sine(0.1, 9.2),
                until: Some(ts),
            },
            Segment {
                waveform: Waveform::sine(0.46, 2.0),
                until: None,
            },
        ]
    }

    #[test]
    fn table1_gait_is_continuous_and_switches_in_global_time() {
        let g = Gait::new(table1_row3()).unwrap();
        let ts = 10.0 * std::f64::consts::PI;
        assert_eq!(g.segment_index(ts - 1e-9), 0);
        assert_eq!(g.segment_index(ts), 1);
        let j = g.eval(ts);
        assert!(j.phi.abs() < 1e-12);
        assert!((j.phi_dot - 0.92).abs() < 1e-12);
        assert_eq!(
            g.switches_between(0.0, 20.0 * std::f64::consts::PI),
            vec![ts]
        );
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let s = Waveform::Sinusoid {
            offset: 0.2,
            amplitude: 0.3,
            omega: 2.5,
            phase: 0.7,
        };
        let h = 1e-6;
        for &t in &[0.0, 0.3, 1.7, 4.2] {
            let (a, b, c) = (s.eval(t - h), s.eval(t), s.eval(t + h));
            assert!(((c.phi - a.phi) / (2.0 * h) - b.phi_dot).abs() < 1e-8);
            assert!(((c.phi_dot - a.phi_dot) / (2.0 * h) - b.phi_ddot).abs() < 1e-7);
        }
    }

    #[test]
    fn discontinuity_names_segments_and_values() {
        let mut segs = table1_row3();
        segs[1].waveform = Waveform::Sinusoid {
            offset: 0.1,
            amplitude: 0.46,
            omega: 2.0,
            phase: 0.0,
        };
        let e = Gait::new(segs).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(
                e,
                GaitError::Discontinuous {
                    before: 1,
                    after: 2,
                    ..
                }
            ),
            "{msg}"
        );
        assert!(msg.contains("0.100000000"), "{msg}");
    }

    #[test]
    fn folding_gaits_are_rejected() {
        let e = Gait::single(Waveform::Sinusoid {
            offset: 0.6,
            amplitude: 1.0,
            omega: 1.0,
            phase: 0.0,
        })
        .unwrap_err();
        assert!(matches!(e, GaitError::Folds { segment: 1, .. }));
        assert!(Gait::single(Waveform::sine(1.57, 1.0)).is_ok());
    }

    #[test]
    fn frequencies_and_phases_are_bounded_at_their_limits() {
        let wave = |omega: f64, phase: f64| Waveform::Sinusoid {
            offset: 0.0,
            amplitude: 0.3,
            omega,
            phase,
        };
        assert!(Gait::single(wave(MAX_OMEGA, MAX_PHASE)).is_ok());
        assert!(Gait::single(wave(1.0, -MAX_PHASE)).is_ok());
        let e = Gait::single(wave(MAX_OMEGA * 1.000001, 0.0)).unwrap_err();
        assert!(
            matches!(e, GaitError::OmegaTooLarge { segment: 1, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("1000000 rad/s"), "{e}");
        let e = Gait::single(wave(1.0, 1e300)).unwrap_err();
        assert!(
            matches!(e, GaitError::PhaseTooLarge { segment: 1, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("1e300"), "{e}");
    }

    #[test]
    fn until_rules() {
        let mut segs = table1_row3();
        segs[0].until = None;
        assert!(matches!(
            Gait::new(segs).unwrap_err(),
            GaitError::MissingUntil { segment: 1 }
        ));
        let mut segs = table1_row3();
        segs[1].until = Some(100.0);
        assert!(matches!(
            Gait::new(segs).unwrap_err(),
            GaitError::LastHasUntil { segment: 2, .. }
        ));
    }

    #[test]
    fn halting_holds_phi_and_stops_phi_dot() {
        let g = Gait::new(table1_row3()).unwrap();
        let t = 40.0;
        let h = g.halted_at(t);
        assert!((h.eval(t).phi - g.eval(t).phi).abs() < 1e-15);
        assert_eq!(h.eval(t + 1.0).phi_dot, 0.0);
        assert_eq!(h.eval(t - 1.0), g.eval(t - 1.0));
        let early = g.halted_at(3.0);
        assert_eq!(early.segments().len(), 2);
    }
}
