//! # landshark-dynamics
//!
//! The motion of a two-link nonholonomic "swimmer" (the Land-shark; the
//! Roller Racer when one link is light): two planar links joined by an
//! actuated revolute joint, a passive wheel pair at each link's centre of
//! mass, propelled only by oscillating the joint.
//!
//! This crate is pure: no I/O, no printing. It holds
//!
//! * [`params`]: masses, half-lengths, inertias;
//! * [`gait`]: prescribed joint angle schedules;
//! * [`full`]: the Euler-Lagrange equations with the two wheel constraints
//!   and their multipliers;
//! * [`momentum`] and [`reduced`]: the nonholonomic momentum, the scaled
//!   momentum `rho`, the reconstruction and momentum equations;
//! * [`integrate`] and [`simulate`]: integration along a gait and sampled
//!   output;
//! * [`partition`]: the sign of `rho_dot` over the parameter space, the MTI
//!   and the critical amplitude;
//! * [`stop`]: bringing the robot to rest by halting the joint;
//! * [`slip`]: wheel skid (section 4): the paper's linear skid-angle law and
//!   a Pacejka tyre model in place of the ideal constraints.
//!
//! Coordinates follow the paper: `q = (x, y, theta, phi)`, `(x, y)` the
//! centre of mass, `phi` half the inter-link angle, `alpha = theta - phi`
//! and `beta = theta + phi` the link headings.

// Index loops over small fixed-size arrays read best in the tests.
#![cfg_attr(test, allow(clippy::needless_range_loop))]

pub mod angles;
pub mod constraints;
pub mod dop853;
pub mod error;
pub mod full;
pub mod gait;
pub mod integrate;
pub mod lagrangian;
pub mod lanes;
pub mod momentum;
pub mod params;
pub mod partition;
pub mod reduced;
pub mod roots;
pub mod se2;
pub mod simulate;
pub mod slip;
pub mod stiff;
pub mod stop;

pub use error::{GaitError, Num, ParamError, SimError, SlipError};
pub use full::FullModel;
pub use gait::{Gait, JointState, Segment, Waveform};
pub use params::{RatioOptions, Robot};
pub use partition::{Partition, Region};
pub use reduced::ReducedModel;
pub use simulate::{Initial, ModelKind, Sample, Simulation, SlipSample};
pub use slip::{MagicFormula, SlipLaw, SlipModel, Surface};
pub use stiff::Method;
