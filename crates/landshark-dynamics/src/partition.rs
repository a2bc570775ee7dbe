//! Partition of the parameter space by the sign of `rho_dot` (section 3):
//! Lemmas 1-3, the Momentum Transition Inequality, and the critical gait
//! amplitude.
//!
//! From eq. 24, `rho_dot = 2 L1 L2 G(phi) phi_dot^2 / D^(3/2)` with
//!
//! `G(phi) = L1 L2 (M2 - M1) cos 2phi + L2^2 M2 - L1^2 M1`,
//!
//! so the sign of `rho_dot` is the sign of `G`. `G` is linear in `cos 2phi`,
//! hence monotone in `|phi|` on `[0, pi/2)`, and its two ends factor:
//!
//! * `G(0)    = (L1 + L2)(M2 L2 - M1 L1)`: the sign near `phi = 0`,
//! * `G(pi/2) = (L2 - L1)(M2 L2 + M1 L1)`: the sign near `|phi| = pi/2`.
//!
//! The region boundaries are therefore exactly `L2/L1 = 1` and
//! `M2 L2 = M1 L1`, the lines of Lemmas 1-3. The printed lemmas are this
//! partition (see the tests). The analysis assumes the paper's inertias
//! `J_i = M_i L_i^2`; for other inertias the signs are taken from the
//! numerically derived `K(phi)` instead, and `Lambda` is not defined.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt;
use std::str::FromStr;

use crate::gait::Waveform;
use crate::momentum::Momentum;
use crate::params::Robot;
use crate::roots::brent;

/// The five behaviours of the scaled momentum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Region {
    /// `rho_dot > 0` for every gait (Lemma 1).
    Increasing,
    /// `rho_dot < 0` for every gait (Lemma 2).
    Decreasing,
    /// `+` near `phi = 0`, `-` near `|phi| = pi/2` (Lemma 3; Table 1 row 3).
    GaitDependentPlus,
    /// `-` near `phi = 0`, `+` near `|phi| = pi/2` (Lemma 3; Table 1 row 4).
    GaitDependentMinus,
    /// `rho_dot = 0` identically (`M1 = M2` and `L1 = L2`).
    Neutral,
}

impl Region {
    /// The five regions.
    pub const ALL: [Region; 5] = [
        Region::Increasing,
        Region::Decreasing,
        Region::GaitDependentPlus,
        Region::GaitDependentMinus,
        Region::Neutral,
    ];

    /// The label used in every output.
    pub fn label(&self) -> &'static str {
        match self {
            Region::Increasing => "increasing",
            Region::Decreasing => "decreasing",
            Region::GaitDependentPlus => "gait_dependent_plus",
            Region::GaitDependentMinus => "gait_dependent_minus",
            Region::Neutral => "neutral",
        }
    }

    /// Classifies from the signs of `rho_dot` at the small-`|phi|` and the
    /// large-`|phi|` end of a range. A zero at one end (a boundary line)
    /// takes the sign of the other end: `rho_dot` then touches zero but
    /// never changes sign.
    pub fn from_end_signs(low: i8, high: i8) -> Region {
        match (low.signum(), high.signum()) {
            (0, 0) => Region::Neutral,
            (1 | 0, 1) | (1, 0) => Region::Increasing,
            (-1 | 0, -1) | (-1, 0) => Region::Decreasing,
            (1, -1) => Region::GaitDependentPlus,
            _ => Region::GaitDependentMinus,
        }
    }

    /// The lemma of section 3 that names this region (1, 2 or 3); `None`
    /// for the neutral point, which no lemma covers.
    pub fn lemma(&self) -> Option<u8> {
        match self {
            Region::Increasing => Some(1),
            Region::Decreasing => Some(2),
            Region::GaitDependentPlus | Region::GaitDependentMinus => Some(3),
            Region::Neutral => None,
        }
    }

    /// [`Region::lemma`] as the label the outputs use: `lemma1`, `lemma2`,
    /// `lemma3`, or `none` for the neutral point.
    pub fn lemma_label(&self) -> &'static str {
        match self {
            Region::Increasing => "lemma1",
            Region::Decreasing => "lemma2",
            Region::GaitDependentPlus | Region::GaitDependentMinus => "lemma3",
            Region::Neutral => "none",
        }
    }

    /// True for the two regions where the gait decides.
    pub fn is_gait_dependent(&self) -> bool {
        matches!(self, Region::GaitDependentPlus | Region::GaitDependentMinus)
    }
}

impl fmt::Display for Region {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

impl FromStr for Region {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Region::ALL
            .into_iter()
            .find(|r| r.label() == s)
            .ok_or_else(|| format!("unknown region label \"{s}\""))
    }
}

/// The partition analysis of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Partition {
    robot: Robot,
    momentum: Momentum,
    paper_inertia: bool,
}

/// Exact sign with a relative dead band for rounding.
fn sign_of(value: f64, scale: f64) -> i8 {
    if value.abs() <= 1e-13 * scale {
        0
    } else if value > 0.0 {
        1
    } else {
        -1
    }
}

/// Node counts of the periodic trapezoidal rule of
/// [`Partition::cycle_rho_change_per_a2_omega`]: the first, and the last
/// (powers of two).
const MIN_NODES: usize = 64;
const MAX_NODES: usize = 1 << 16;

/// `(sin s_j, cos s_j)` at the nodes `s_j = 2 pi j / MAX_NODES` of a
/// quarter period, computed once per process. The critical amplitude of a
/// point evaluates its cycle integral at dozens of amplitudes, each at
/// hundreds of nodes: a `sin_cos` per node was a third of that work, and in
/// a sweep of one gait that work is more than the cells'.
fn quarter_period_nodes() -> &'static [(f64, f64)] {
    static NODES: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    NODES.get_or_init(|| {
        let h = 2.0 * PI / MAX_NODES as f64;
        (0..MAX_NODES / 4)
            .map(|j| crate::angles::sin_cos(j as f64 * h))
            .collect()
    })
}

/// Amplitudes of the critical amplitude's scan: `a_max i / SCAN_STEPS`.
const SCAN_STEPS: usize = 64;

/// Amplitude `i` of the scan, up to just below folding.
fn scan_amplitude(i: usize) -> f64 {
    FRAC_PI_2 * (1.0 - 1e-9) * i as f64 / SCAN_STEPS as f64
}

impl Partition {
    /// The analysis of `robot`.
    pub fn new(robot: &Robot) -> Self {
        Self {
            robot: *robot,
            momentum: Momentum::new(robot),
            paper_inertia: robot.has_paper_inertia(),
        }
    }

    /// The robot analysed.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// `Lambda = (L1^2 M1 - L2^2 M2) / (L1 L2 (M2 - M1))`; `None` when
    /// `M1 = M2` (then `G` does not depend on `phi`) or for non-paper
    /// inertias.
    pub fn lambda(&self) -> Option<f64> {
        let r = &self.robot;
        let den = r.l1 * r.l2 * (r.m2 - r.m1);
        if !self.paper_inertia || den == 0.0 {
            return None;
        }
        Some((r.l1 * r.l1 * r.m1 - r.l2 * r.l2 * r.m2) / den)
    }

    /// `G(phi)`, whose sign is that of `rho_dot` (paper inertias).
    pub fn g(&self, phi: f64) -> f64 {
        let r = &self.robot;
        r.l1 * r.l2 * (r.m2 - r.m1) * (2.0 * phi).cos() + r.l2 * r.l2 * r.m2 - r.l1 * r.l1 * r.m1
    }

    fn g_scale(&self) -> f64 {
        let r = &self.robot;
        r.l1 * r.l2 * (r.m1 + r.m2) + r.l1 * r.l1 * r.m1 + r.l2 * r.l2 * r.m2
    }

    /// The natural scale `K0 (a omega)^2` of `rho_dot` for a joint
    /// oscillation of amplitude `a` and frequency `omega`, with `K0 = 2 L1
    /// L2 (L1 L2 (M1 + M2) + L1^2 M1 + L2^2 M2) / (L1 + L2)^3`: eq. 24 with
    /// `G` replaced by the sum of its terms' magnitudes (no cancellations)
    /// and `D` by its value at `phi = 0`. Sweeps measure the noise floor of
    /// `rho_dot` against it.
    pub fn rho_dot_scale(&self, amplitude: f64, omega: f64) -> f64 {
        let r = &self.robot;
        let k0 = 2.0 * r.l1 * r.l2 * self.g_scale() / (r.l1 + r.l2).powi(3);
        k0 * (amplitude * omega).powi(2)
    }

    /// `K(phi)` with `rho_dot = K phi_dot^2`.
    pub fn rho_dot_coefficient(&self, phi: f64) -> f64 {
        if self.paper_inertia {
            self.momentum.paper_rho_dot_coefficient(phi)
        } else {
            self.momentum.rho_dot_coefficient(phi)
        }
    }

    /// The sign of `rho_dot` (for `phi_dot != 0`) at `|phi|`.
    pub fn sign_at(&self, phi: f64) -> i8 {
        let r = &self.robot;
        if self.paper_inertia {
            let a = phi.abs();
            // The two ends factor exactly; use that so boundary lines are exact.
            if a == 0.0 {
                return sign_of(r.m2 * r.l2 - r.m1 * r.l1, r.m2 * r.l2 + r.m1 * r.l1);
            }
            if a >= FRAC_PI_2 {
                return sign_of(r.l2 - r.l1, r.l2 + r.l1);
            }
            sign_of(self.g(phi), self.g_scale())
        } else {
            let k = self.rho_dot_coefficient(phi);
            let scale = self.rho_dot_coefficient(0.0).abs() + self.rho_dot_coefficient(1.5).abs();
            sign_of(k, scale)
        }
    }

    /// The region of the whole parameter point (Lemmas 1-3).
    pub fn region(&self) -> Region {
        self.region_in_range(0.0, FRAC_PI_2)
    }

    /// The region as seen by gaits whose `|phi|` stays in `[low, high]`.
    /// `G` is monotone in `|phi|`, so its sign at the two ends decides.
    pub fn region_in_range(&self, low: f64, high: f64) -> Region {
        Region::from_end_signs(self.sign_at(low), self.sign_at(high))
    }

    /// The MTI angle `phi* in (0, pi/2)` with `cos 2phi* = Lambda`, where
    /// `rho_dot` changes sign; `None` unless the point is gait-dependent
    /// (Lemma 3; then `-1 < Lambda < 1`). The region decides, not `Lambda`
    /// alone: on the boundary lines `|Lambda| = 1` (`M2 L2 = M1 L1`, `L2 =
    /// L1`) the computed `Lambda` rounds to either side of 1, and a point
    /// that the region calls increasing or decreasing must not get an angle
    /// where `rho_dot` would change sign.
    pub fn mti_angle(&self) -> Option<f64> {
        let l = self.lambda()?;
        self.region()
            .is_gait_dependent()
            .then(|| 0.5 * l.clamp(-1.0, 1.0).acos())
    }

    /// Whether the Momentum Transition Inequality `cos 2phi < Lambda`
    /// (eq. 25) holds at `phi`.
    pub fn mti_holds(&self, phi: f64) -> Option<bool> {
        self.lambda().map(|l| (2.0 * phi).cos() < l)
    }

    /// Net change of `rho` over one period of `phi = a sin(omega t)`,
    /// divided by `a^2 omega`: `F(a) = int_0^{2pi} K(a sin s) cos^2 s ds`.
    /// Its sign does not depend on `omega`. Computed with the periodic
    /// trapezoidal rule, which converges geometrically for this analytic
    /// integrand, folded onto a quarter period (`K` is even); the node count
    /// doubles until two estimates agree to 1e-14 of the integrand's scale.
    pub fn cycle_rho_change_per_a2_omega(&self, a: f64) -> f64 {
        let k0 = self.rho_dot_coefficient(0.0);
        let scale = PI * k0.abs();
        // The quarter-period sum of the rule with n nodes; doubling n adds
        // the new (odd) nodes to it, so every node is evaluated once.
        let mut n = MIN_NODES;
        let mut sum = 0.5 * k0 + self.node_sum(a, n, 1, 1); // s = 0 (cos^2 = 1); s = pi/2 has cos^2 = 0
        let mut prev = 4.0 * sum * (2.0 * PI / n as f64);
        loop {
            n *= 2;
            sum += self.node_sum(a, n, 1, 2);
            let next = 4.0 * sum * (2.0 * PI / n as f64);
            if (next - prev).abs() <= 1e-14 * (scale + next.abs()) || n >= MAX_NODES {
                return next;
            }
            prev = next;
        }
    }

    /// `sum K(a sin s_i) cos^2 s_i` over the nodes `s_i = 2 pi i / n`,
    /// `i = first, first + stride, ...` below `n / 4` (the quarter period of
    /// the periodic trapezoidal rule, `n` a multiple of 4).
    fn node_sum(&self, a: f64, n: usize, first: usize, stride: usize) -> f64 {
        // Node i of n is node i * (MAX_NODES / n) of the finest rule, the
        // same f64 (2 pi / n is 2 pi scaled by a power of two, so i h rounds
        // like (i MAX_NODES / n) (2 pi / MAX_NODES)): read off one table
        // shared by every robot and amplitude instead of a sin_cos each.
        let nodes = quarter_period_nodes();
        let step = MAX_NODES / n;
        (first..n / 4)
            .step_by(stride)
            .map(|i| {
                let (s, c) = nodes[i * step];
                self.rho_dot_coefficient(a * s) * c * c
            })
            .sum()
    }

    /// Net change of `rho` over one period of `a sin(omega t)`.
    pub fn cycle_rho_change(&self, a: f64, omega: f64) -> f64 {
        a * a * omega * self.cycle_rho_change_per_a2_omega(a)
    }

    /// Net change of `rho` from `t0` to `t1` under the ideal constraints with
    /// the joint driven by `waveform`: `int K(phi) phi_dot^2 dt` (`rho_dot`
    /// does not depend on `rho`). This is what the partition predicts for a
    /// whole run, gait and duration included, without integrating the
    /// motion. Composite 5-point Gauss-Legendre on panels of at most 1/32
    /// of a gait period: the integrand is analytic and periodic, and each
    /// panel is exact to degree 9 (relative error below 1e-13 for the
    /// amplitudes a gait can have).
    pub fn rho_change(&self, waveform: &Waveform, t0: f64, t1: f64) -> f64 {
        let omega = match *waveform {
            Waveform::Sinusoid { omega, .. } => omega,
            Waveform::Hold { .. } => return 0.0,
        };
        if t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
            return 0.0;
        }
        // Nodes and weights of 5-point Gauss-Legendre on [-1, 1].
        let r = (10.0f64 / 7.0).sqrt();
        let (x1, x2) = ((5.0 - 2.0 * r).sqrt() / 3.0, (5.0 + 2.0 * r).sqrt() / 3.0);
        let s = 70.0f64.sqrt();
        let (w1, w2) = ((322.0 + 13.0 * s) / 900.0, (322.0 - 13.0 * s) / 900.0);
        let nodes = [
            (0.0, 128.0 / 225.0),
            (x1, w1),
            (-x1, w1),
            (x2, w2),
            (-x2, w2),
        ];
        let panels = (((t1 - t0) * omega / TAU * 32.0).ceil() as usize).max(1);
        let h = (t1 - t0) / panels as f64;
        let mut sum = 0.0;
        for p in 0..panels {
            let mid = t0 + (p as f64 + 0.5) * h;
            let mut panel = 0.0;
            for (x, w) in nodes {
                let j = waveform.eval(mid + 0.5 * h * x);
                panel += w * self.rho_dot_coefficient(j.phi) * j.phi_dot * j.phi_dot;
            }
            sum += panel;
        }
        0.5 * h * sum
    }

    /// The critical amplitude `a*` in `(0, pi/2)`: the smallest amplitude of
    /// `phi = a sin(omega t)` at which the net change of `rho` over a cycle
    /// changes sign. `None` where it keeps its sign up to folding (always
    /// outside the gait-dependent regions, and in parts of them).
    pub fn critical_amplitude(&self) -> Option<f64> {
        if !self.region().is_gait_dependent() {
            return None;
        }
        // Below the MTI angle K keeps the sign of K(0) at every node, so F
        // does too: the scan would find no change there. It starts at the
        // last grid amplitude below 0.999 phi* (the margin keeps K's
        // computed sign clear of rounding), where it would have arrived
        // with the same state, so the result is the same bits.
        let first = self.mti_angle().map_or(0, |phi_star| {
            (1..=SCAN_STEPS)
                .take_while(|&i| scan_amplitude(i) <= 0.999 * phi_star)
                .last()
                .unwrap_or(0)
        });
        self.scan_from(first)
    }

    /// The scan of `F` on the grid `scan_amplitude(i)` from `i = first`
    /// (from `a = 1e-6` when `first` is 0) to the first change of sign,
    /// refined by Brent's method (F is smooth in `a`: steps of about
    /// pi/128 cannot hide a pair of roots in practice).
    fn scan_from(&self, first: usize) -> Option<f64> {
        let f = |a: f64| self.cycle_rho_change_per_a2_omega(a);
        let mut a_prev = if first > 0 {
            scan_amplitude(first)
        } else {
            1e-6
        };
        let mut f_prev = f(a_prev);
        for i in first + 1..=SCAN_STEPS {
            let a = scan_amplitude(i);
            let fa = f(a);
            if fa == 0.0 {
                return Some(a);
            }
            if fa.signum() != f_prev.signum() {
                return brent(f, a_prev, a, 1e-13);
            }
            a_prev = a;
            f_prev = fa;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(mu: f64, ell: f64) -> Partition {
        Partition::new(&Robot::paper(mu, ell).unwrap())
    }

    #[test]
    fn lemma_labels_name_the_lemma_numbers() {
        for r in Region::ALL {
            let expected = r
                .lemma()
                .map_or("none".to_string(), |n| format!("lemma{n}"));
            assert_eq!(r.lemma_label(), expected, "{r:?}");
        }
    }

    /// The lemmas exactly as printed in section 3.
    fn printed_lemmas(mu: f64, ell: f64) -> Option<Region> {
        let inv = 1.0 / ell; // L1/L2
        if (mu > 1.0 && ell > 1.0) || (mu < 1.0 && mu > inv) {
            Some(Region::Increasing)
        } else if (mu < 1.0 && ell < 1.0) || (mu > 1.0 && mu < inv) {
            Some(Region::Decreasing)
        } else if (mu > 1.0 && mu > inv && ell < 1.0) || (mu < 1.0 && mu < inv && ell > 1.0) {
            None // Lemma 3: gait dependent
        } else {
            Some(Region::Neutral)
        }
    }

    #[test]
    fn table1_regions() {
        assert_eq!(part(2.0, 2.0).region(), Region::Increasing);
        assert_eq!(part(1.0, 0.5).region(), Region::Decreasing);
        assert_eq!(part(2.1, 0.5).region(), Region::GaitDependentPlus);
        assert_eq!(part(0.48, 2.0).region(), Region::GaitDependentMinus);
        assert_eq!(part(1.0, 1.0).region(), Region::Neutral);
    }

    #[test]
    fn lemmas_on_random_samples() {
        // A fixed LCG keeps the test deterministic.
        let mut state = 0x2545F4914F6CDD1Du64;
        let mut uniform = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..5000 {
            let mu = 10f64.powf(-1.0 + 2.0 * uniform());
            let ell = 10f64.powf(-1.0 + 2.0 * uniform());
            let p = part(mu, ell);
            let region = p.region();
            match printed_lemmas(mu, ell) {
                Some(r) => assert_eq!(region, r, "mu {mu} ell {ell}"),
                None => assert!(region.is_gait_dependent(), "mu {mu} ell {ell}"),
            }
            // The label's meaning: the sign of K near 0 and near pi/2.
            let k0 = p.rho_dot_coefficient(1e-4).signum();
            let k1 = p.rho_dot_coefficient(FRAC_PI_2 - 1e-4).signum();
            let expect = Region::from_end_signs(k0 as i8, k1 as i8);
            assert_eq!(region, expect, "mu {mu} ell {ell}");
            if let Some(phi) = p.mti_angle() {
                assert!(region.is_gait_dependent());
                assert!(p.g(phi).abs() < 1e-12 * p.g_scale());
                // The MTI is what flips the sign.
                let holds = p.mti_holds(phi + 1e-3).unwrap();
                let sign = p.sign_at(phi + 1e-3);
                let m2_gt_m1 = mu > 1.0;
                // rho_dot > 0 iff cos 2phi > Lambda (M2 > M1), or < (M2 < M1).
                assert_eq!(sign > 0, m2_gt_m1 != holds, "mu {mu} ell {ell}");
            } else {
                assert!(!region.is_gait_dependent());
            }
        }
    }

    /// On the boundary line M2 L2 = M1 L1 of a log grid (as sweeps make
    /// it: `mu_i = 10^(-1 + 2 i / 128)`, `ell = 1 / mu` to rounding) the
    /// computed Lambda falls on either side of 1; the MTI angle follows the
    /// region, never Lambda's rounding.
    #[test]
    fn no_mti_angle_on_the_boundary_lines_whichever_way_lambda_rounds() {
        let (mut below, mut above) = (0, 0);
        for i in 0..=128 {
            let mu = 10f64.powf(-1.0 + 2.0 * f64::from(i) / 128.0);
            let ell = 10f64.powf(1.0 - 2.0 * f64::from(i) / 128.0);
            let p = part(mu, ell);
            let Some(l) = p.lambda() else { continue };
            below += usize::from(l.abs() < 1.0);
            above += usize::from(l.abs() > 1.0);
            assert!(!p.region().is_gait_dependent(), "mu {mu} ell {ell}");
            assert_eq!(p.mti_angle(), None, "mu {mu} ell {ell}: Lambda {l}");
        }
        // The line is a test of rounding only if Lambda rounds both ways.
        assert!(below > 10 && above > 10, "{below} below, {above} above 1");
        // The probe's point: Lambda = 0.9999999999999999, region increasing.
        let p = part(0.4216965034285822, 2.371373705661655);
        assert!(p.lambda().unwrap() < 1.0);
        assert_eq!((p.region(), p.mti_angle()), (Region::Increasing, None));
    }

    #[test]
    fn exact_boundaries() {
        // L2 = L1, M2 != M1: rho_dot has one sign, touching zero at pi/2.
        assert_eq!(part(2.0, 1.0).region(), Region::Increasing);
        assert_eq!(part(0.5, 1.0).region(), Region::Decreasing);
        // M2 L2 = M1 L1: touching zero at phi = 0.
        assert_eq!(part(2.0, 0.5).region(), Region::Decreasing);
        assert_eq!(part(0.5, 2.0).region(), Region::Increasing);
        assert_eq!(part(0.25, 4.0).region(), Region::Increasing);
        // Both: neutral, and rho_dot vanishes identically.
        let p = part(1.0, 1.0);
        assert_eq!(p.lambda(), None);
        for i in 0..20 {
            assert_eq!(p.rho_dot_coefficient(0.07 * i as f64), 0.0);
        }
        // Lambda = +-1 exactly on the lines.
        assert!((part(2.0, 0.5).lambda().unwrap() - 1.0).abs() < 1e-15);
        assert!((part(3.0, 1.0).lambda().unwrap() + 1.0).abs() < 1e-15);
    }

    #[test]
    fn in_range_classification() {
        let p = part(2.1, 0.5);
        let phi_star = p.mti_angle().unwrap();
        assert_eq!(p.region_in_range(0.0, phi_star * 0.9), Region::Increasing);
        assert_eq!(
            p.region_in_range(0.0, phi_star * 1.1),
            Region::GaitDependentPlus
        );
        assert_eq!(p.region_in_range(phi_star * 1.1, 1.4), Region::Decreasing);
    }

    #[test]
    fn the_scan_from_the_mti_angle_finds_what_the_whole_scan_finds() {
        // The scan of every amplitude from the start, as before the skip
        // below phi*: the same root, to the bit, over gait-dependent points
        // of both kinds with phi* anywhere in (0, pi/2).
        let whole = |p: &Partition| p.scan_from(0);
        let mut checked = 0;
        for i in 0..24 {
            for j in 0..24 {
                let mu = 10f64.powf(-1.0 + 2.0 * i as f64 / 23.0);
                let ell = 10f64.powf(-1.0 + 2.0 * j as f64 / 23.0);
                let p = part(mu, ell);
                if !p.region().is_gait_dependent() {
                    continue;
                }
                let (got, want) = (p.critical_amplitude(), whole(&p));
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "mu {mu} ell {ell}"
                );
                checked += usize::from(p.mti_angle().is_some_and(|s| s > 0.05));
            }
        }
        assert!(checked > 20, "only {checked} points skip part of the scan");
    }

    #[test]
    fn critical_amplitude_against_direct_quadrature() {
        for (mu, ell) in [(2.1, 0.5), (0.48, 2.0), (5.0, 0.3), (0.2, 6.0)] {
            let p = part(mu, ell);
            let Some(a) = p.critical_amplitude() else {
                continue;
            };
            // Independent: composite Simpson over one period in time of the
            // quantity rho_dot itself, at two omegas.
            for omega in [1.0, 9.2] {
                let net = |amp: f64| {
                    let period = 2.0 * PI / omega;
                    let n = 20000;
                    let h = period / n as f64;
                    let f = |t: f64| {
                        let phi = amp * (omega * t).sin();
                        let pd = amp * omega * (omega * t).cos();
                        p.rho_dot_coefficient(phi) * pd * pd
                    };
                    let mut s = f(0.0) + f(period);
                    for i in 1..n {
                        s += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
                    }
                    s * h / 3.0
                };
                let (lo, hi) = (net(a - 1e-6), net(a + 1e-6));
                assert!(lo.signum() != hi.signum(), "mu {mu} ell {ell}: {lo} {hi}");
                for amp in [0.5 * a, 0.9 * a, (1.1 * a).min(1.5)] {
                    let direct = net(amp);
                    let fast = p.cycle_rho_change(amp, omega);
                    assert!(
                        (fast - direct).abs() < 1e-9 * direct.abs(),
                        "{fast} vs {direct}"
                    );
                }
            }
            // a* lies beyond the MTI angle: the cycle average needs |phi| past phi*.
            assert!(a > p.mti_angle().unwrap());
        }
    }

    #[test]
    fn no_critical_amplitude_outside_gait_dependent_regions() {
        assert_eq!(part(2.0, 2.0).critical_amplitude(), None);
        assert_eq!(part(1.0, 0.5).critical_amplitude(), None);
    }

    #[test]
    fn rho_change_of_whole_cycles_is_the_cycle_change() {
        // Gauss-Legendre over [0, t] against the folded periodic trapezoid
        // of cycle_rho_change: two quadratures of one integral.
        for (mu, ell) in [(2.1, 0.5), (0.48, 2.0), (2.0, 2.0), (1.0, 0.5)] {
            let p = part(mu, ell);
            for (a, omega, phase) in [(0.46, 2.0, 0.0), (1.2, 3.0, 0.7), (0.05, 9.2, -2.0)] {
                let w = Waveform::Sinusoid {
                    offset: 0.0,
                    amplitude: a,
                    omega,
                    phase,
                };
                let t = 3.0 * TAU / omega;
                let got = p.rho_change(&w, 0.0, t);
                let want = 3.0 * p.cycle_rho_change(a, omega);
                let scale = p.rho_dot_scale(a, omega) * t;
                assert!(
                    (got - want).abs() < 1e-12 * scale,
                    "{mu} {ell} {a}: {got} {want}"
                );
                // Additive over a cut anywhere.
                let cut = 0.37 * t;
                let parts = p.rho_change(&w, 0.0, cut) + p.rho_change(&w, cut, t);
                assert!((parts - got).abs() < 1e-12 * scale);
            }
        }
        // Lemma 1: positive for every gait, offset and fraction of a cycle.
        let p = part(2.0, 2.0);
        assert_eq!(p.region(), Region::Increasing);
        let w = Waveform::Sinusoid {
            offset: 0.3,
            amplitude: 0.9,
            omega: 2.0,
            phase: 1.0,
        };
        assert!(p.rho_change(&w, 0.0, 1.234) > 0.0);
        assert_eq!(p.rho_change(&Waveform::Hold { phi: 0.3 }, 0.0, 5.0), 0.0);
    }
}
