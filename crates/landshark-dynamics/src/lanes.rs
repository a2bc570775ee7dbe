//! Several full-model trajectories integrated at once, one per lane of a
//! short vector: the sweep's cells, four at a time.
//!
//! One trajectory is a chain of dependent floating-point operations, so a
//! core spends most of its time waiting on latencies. Four independent
//! trajectories side by side, each value a `[f64; LANES]` combined element
//! by element, give the compiler straight-line vector code (two SSE2
//! registers per value on baseline x86-64) and the core four chains to
//! overlap.
//!
//! **The scalar path's steps, each multiply-add rounded once.** Every lane
//! performs the operations of [`crate::dop853::Dop853`] stepping
//! [`crate::full::FullModel`] along one sinusoid, in the same order: the
//! same tableau sums, the same joint terms, the same `sin_cos` (its
//! small-angle branch is reproduced by a per-lane select). The one
//! difference: the integrator's multiply-adds (`a * b + c` in the tableau
//! sums, the evaluation and `sin_cos`'s kernels) are fused, rounded once
//! (`f64::mul_add`), where the scalar code rounds the product and then the
//! sum. A fused multiply-add is exactly rounded whether the processor does
//! it (`vfmadd` on the x86-64-v3 path) or libm does (the portable path), so
//! the lanes give the same bits on every machine and path; they differ from
//! the scalar integrator by rounding (measured at most 1.4e-12 of the
//! scales over a few cycles, with the same steps). With separate rounding
//! (`Separate`) the lanes are the scalar integrator bit for bit, which the
//! tests check, so the lanes' logic is checked exactly and their fused
//! arithmetic to the rounding (`lanes_are_the_scalar_integrator_bit_for_bit`,
//! `fused_lanes_are_one_result_on_every_path_and_the_scalar_one_to_the_tolerance`).
//! Each lane has its own step size, its own accept/reject decision and its
//! own end, so a lane's trajectory does not depend on the other lanes or on
//! how cells are batched. The step-size control (a few `powf` per step)
//! stays scalar per lane. The measurement of `rho_dot` at samples
//! ([`rho_and_rate_on_constraints`]) keeps separate rounding: it is the
//! scalar code's, bit for bit.
//!
//! Observers are the scalar [`Observer`]s, one per lane, called after each
//! of their lane's accepted steps with that lane's dense output.

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::angles::{hands_to_libm, sin_cos, COS_KERNEL, PIO2_1, PIO2_1T, SHIFT, SIN_KERNEL};
use crate::dop853::{scaled_error, step_factors, A, B, BHH, C, D, ER, FAC_MAX, FAC_MIN, SAFE};
use crate::error::SimError;
use crate::full::{FullModel, FULL_DIM};
use crate::gait::Waveform;
use crate::integrate::step_fraction;
use crate::integrate::{Dense, Flow, Integrated, Observer, Stats, Step, Tolerance};

/// Trajectories per batch.
pub const LANES: usize = 4;

const N: usize = FULL_DIM;

/// One value per lane, on a 32-byte boundary: one AVX register, so no
/// load or store of it straddles two cache lines (8-byte aligned, half of
/// them did; 2 % of a cell: docs/BENCHMARKS.md, seventeenth pass).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(align(32))]
struct V([f64; LANES]);

impl V {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        V([x; LANES])
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        V(std::array::from_fn(|l| f(self.0[l])))
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for V {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: V) -> V {
                let mut r = [0.0; LANES];
                for l in 0..LANES {
                    r[l] = self.0[l] $op o.0[l];
                }
                V(r)
            }
        }
        impl $tr<f64> for V {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: f64) -> V {
                let mut r = [0.0; LANES];
                for l in 0..LANES {
                    r[l] = self.0[l] $op o;
                }
                V(r)
            }
        }
        impl $tr<V> for f64 {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: V) -> V {
                let mut r = [0.0; LANES];
                for l in 0..LANES {
                    r[l] = self $op o.0[l];
                }
                V(r)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Neg for V {
    type Output = V;
    #[inline(always)]
    fn neg(self) -> V {
        self.map(|x| -x)
    }
}

impl From<f64> for V {
    #[inline(always)]
    fn from(x: f64) -> V {
        V::splat(x)
    }
}

/// How the lanes round the multiply-adds `a * b + c` of the evaluation and
/// the tableau sums.
trait Rounding {
    /// `a * b + c` in every lane.
    fn mad(a: impl Into<V>, b: impl Into<V>, c: impl Into<V>) -> V;
}

/// Rounded once (`f64::mul_add`): the integrator's arithmetic. The same
/// bits on every machine, since a fused multiply-add is exactly rounded
/// whether the processor does it (`vfmadd` on the x86-64-v3 path) or libm
/// does (the portable path).
struct Fused;

impl Rounding for Fused {
    // An index loop over the lanes, as `lane_op!`'s, which the compiler
    // turns into one vector instruction.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    fn mad(a: impl Into<V>, b: impl Into<V>, c: impl Into<V>) -> V {
        let (a, b, c) = (a.into(), b.into(), c.into());
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = a.0[l].mul_add(b.0[l], c.0[l]);
        }
        V(r)
    }
}

/// Rounded twice, the product and then the sum: the scalar code's
/// arithmetic, operation for operation (the sampling of `rho_dot`, and the
/// tests that check the lanes' logic against the scalar integrator).
struct Separate;

impl Rounding for Separate {
    #[inline(always)]
    fn mad(a: impl Into<V>, b: impl Into<V>, c: impl Into<V>) -> V {
        a.into() * b.into() + c.into()
    }
}

/// [`crate::angles::sin_cos`] in every lane, with the same bits.
#[inline(always)]
fn sin_cos_lanes<R: Rounding>(x: V) -> (V, V) {
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    const CC: [f64; 6] = COS_KERNEL;
    const S: [f64; 6] = SIN_KERNEL;
    // The scalar code skips the reduction for |x| <= pi/4; k = 0 there
    // gives the same r = (x - 0) - 0 = x and quadrant 0. Selections are bit
    // masks, so that the lanes take no branches.
    let shifted = x * FRAC_2_PI + SHIFT;
    let reduce: [u64; LANES] = std::array::from_fn(|l| {
        let a = x.0[l].abs();
        // All ones where the reduction applies (NaN compares false: k = 0,
        // and the lane is redone by libm below).
        0u64.wrapping_sub(u64::from(a > std::f64::consts::FRAC_PI_4))
    });
    let k = V(std::array::from_fn(|l| {
        f64::from_bits((shifted.0[l] - SHIFT).to_bits() & reduce[l])
    }));
    // The quadrant: the low bits of the shifted value are k's.
    let q: [u64; LANES] = std::array::from_fn(|l| shifted.0[l].to_bits() & 3 & reduce[l]);
    let r = R::mad(-k, PIO2_1T, R::mad(-k, PIO2_1, x));
    let z = r * r;
    let z2 = z * z;
    let z4 = z2 * z2;
    let sp = R::mad(
        z4,
        R::mad(z, S[5], S[4]),
        R::mad(z2, R::mad(z, S[3], S[2]), R::mad(z, S[1], S[0])),
    );
    let cp = R::mad(
        z4,
        R::mad(z, CC[5], CC[4]),
        R::mad(z2, R::mad(z, CC[3], CC[2]), R::mad(z, CC[1], CC[0])),
    );
    let (sin, cos) = (R::mad(r * z, sp, r), R::mad(z2, cp, R::mad(-0.5, z, 1.0)));
    // (sin, cos), (cos, -sin), (-sin, -cos), (-cos, sin) for q = 0..3:
    // swapped where q is odd, the sine negated where bit 1 of q is set and
    // the cosine where bit 1 of q + 1 is. Whole-vector bit operations, so
    // that no lane is picked apart.
    let (sb, cb): ([u64; LANES], [u64; LANES]) = (
        std::array::from_fn(|l| sin.0[l].to_bits()),
        std::array::from_fn(|l| cos.0[l].to_bits()),
    );
    let swap: [u64; LANES] = std::array::from_fn(|l| 0u64.wrapping_sub(q[l] & 1));
    let mut out = (
        V(std::array::from_fn(|l| {
            f64::from_bits(((sb[l] & !swap[l]) | (cb[l] & swap[l])) ^ ((q[l] & 2) << 62))
        })),
        V(std::array::from_fn(|l| {
            f64::from_bits(((cb[l] & !swap[l]) | (sb[l] & swap[l])) ^ (((q[l] + 1) & 2) << 62))
        })),
    );
    // Where the scalar code hands over to libm (rare: |x| > 1e5, NaN).
    // No lane does when the sum of the |x| is at most 1e5 (a NaN makes
    // the sum NaN): one test for the four lanes, and a closer look only
    // when it fails.
    let total = x.0.iter().fold(0.0, |acc, v| acc + v.abs());
    if total.is_nan() || total > 1e5 {
        for l in 0..LANES {
            if hands_to_libm(x.0[l]) {
                let (s, c) = sin_cos(x.0[l]);
                out.0 .0[l] = s;
                out.1 .0[l] = c;
            }
        }
    }
    out
}

/// The robot constants of [`FullModel::joint_terms`] and
/// [`FullModel::solve_terms`], one robot per lane.
#[derive(Clone, Copy)]
struct LaneModel {
    m: V,
    i_alpha: V,
    i_beta: V,
    i_cross: V,
    l1: V,
    l2: V,
    mu1: V,
    mu2: V,
    inv_m: V,
    /// `sqrt(m)`, as `Momentum` keeps it.
    sqrt_m: V,
}

/// `(offset, amplitude, omega, phase)` of a sinusoid.
fn sinusoid(w: &Waveform) -> Option<[f64; 4]> {
    match *w {
        Waveform::Sinusoid {
            offset,
            amplitude,
            omega,
            phase,
        } => Some([offset, amplitude, omega, phase]),
        Waveform::Hold { .. } => None,
    }
}

impl LaneModel {
    /// The robots of up to [`LANES`] lanes; unused lanes repeat the first
    /// (or a unit robot), so that they compute finite numbers nobody reads.
    fn gather<'m>(models: impl Iterator<Item = &'m FullModel>) -> Self {
        let mut lanes: [Option<&FullModel>; LANES] = [None; LANES];
        for (l, m) in models.take(LANES).enumerate() {
            lanes[l] = Some(m);
        }
        // A unit robot where there is none at all.
        let mut out = LaneModel {
            m: V::splat(1.0),
            i_alpha: V::splat(1.0),
            i_beta: V::splat(1.0),
            i_cross: V::splat(0.0),
            l1: V::splat(1.0),
            l2: V::splat(1.0),
            mu1: V::splat(0.5),
            mu2: V::splat(0.5),
            inv_m: V::splat(1.0),
            sqrt_m: V::splat(1.0),
        };
        for l in 0..LANES {
            if let Some(m) = lanes[l].or(lanes[0]) {
                out.set(l, m);
            }
        }
        out
    }

    /// Puts robot `m` in lane `l`.
    #[inline(always)]
    fn set(&mut self, l: usize, m: &FullModel) {
        self.m.0[l] = m.inertia.m;
        self.i_alpha.0[l] = m.inertia.i_alpha;
        self.i_beta.0[l] = m.inertia.i_beta;
        self.i_cross.0[l] = m.inertia.i_cross;
        self.l1.0[l] = m.constraints.l1;
        self.l2.0[l] = m.constraints.l2;
        self.mu1.0[l] = m.constraints.mu1;
        self.mu2.0[l] = m.constraints.mu2;
        self.inv_m.0[l] = m.inv_m;
        self.sqrt_m.0[l] = m.momentum.inertia.m.sqrt();
    }
}

impl LaneGait {
    /// The sinusoids of up to [`LANES`] lanes; other lanes (and waveforms
    /// that are not sinusoids) get `phi = 0`.
    fn gather(waveforms: impl Iterator<Item = Waveform>) -> Self {
        let mut out = LaneGait {
            offset: V::splat(0.0),
            amplitude: V::splat(0.0),
            omega: V::splat(1.0),
            phase: V::splat(0.0),
        };
        for (l, w) in waveforms.take(LANES).enumerate() {
            out.set(l, &w);
        }
        out
    }

    /// Puts sinusoid `w` in lane `l` (a waveform that is not one leaves
    /// the lane as it was).
    #[inline(always)]
    fn set(&mut self, l: usize, w: &Waveform) {
        if let Some([offset, amplitude, omega, phase]) = sinusoid(w) {
            self.offset.0[l] = offset;
            self.amplitude.0[l] = amplitude;
            self.omega.0[l] = omega;
            self.phase.0[l] = phase;
        }
    }
}

/// One sinusoid per lane.
#[derive(Clone, Copy)]
struct LaneGait {
    offset: V,
    amplitude: V,
    omega: V,
    phase: V,
}

/// [`crate::full::JointTerms`] with the joint, per lane.
#[derive(Clone, Copy)]
struct LaneTerms {
    phi: V,
    s2: V,
    c2: V,
    s11: V,
    pd: V,
    pdd: V,
    s: V,
    c: V,
    s12: V,
    ds11: V,
    inv_k11: V,
    w_theta: [V; 2],
    w_phi: [V; 2],
    s_inv: [[V; 2]; 2],
    k1: V,
    k2: V,
}

impl LaneModel {
    /// `Waveform::eval` and then `FullModel::joint_terms`, operation for
    /// operation.
    #[inline(always)]
    fn terms<R: Rounding>(&self, g: &LaneGait, t: V) -> LaneTerms {
        let (sw, cw) = sin_cos_lanes::<R>(g.omega * t + g.phase);
        let phi = R::mad(g.amplitude, sw, g.offset);
        let pd = g.amplitude * g.omega * cw;
        let pdd = -g.amplitude * g.omega * g.omega * sw;
        // PhiTrig::new.
        let (s, c) = sin_cos_lanes::<R>(phi);
        let s2 = 2.0 * s * c;
        let c2 = (c - s) * (c + s);
        // Inertia::shape_at.
        let cross = self.i_cross * c2;
        let dcross = -2.0 * self.i_cross * s2;
        let s11 = R::mad(2.0, cross, self.i_alpha + self.i_beta);
        let s12 = self.i_beta - self.i_alpha;
        let ds11 = 2.0 * dcross;
        // Constraints::shape_columns.
        let w02 = -self.mu2 * R::mad(self.l2, c2, self.l1);
        let wp0 = self.mu2 * R::mad(-self.l2, c2, self.l1);
        let w12 = self.mu1 * R::mad(self.l1, c2, self.l2);
        let wp1 = self.mu1 * R::mad(-self.l1, c2, self.l2);
        let m = self.m;
        let a00 = R::mad(m * w02, w02, s11);
        let a11 = R::mad(m * w12, w12, s11);
        let a01 = R::mad(m * w02, w12, c2 * s11);
        let det = R::mad(a00, a11, -(a01 * a01));
        let r = 1.0 / (s11 * det);
        let q = m * s11 * s11 * r;
        let s2pd = 2.0 * s2 * pd;
        LaneTerms {
            phi,
            s2,
            c2,
            s11,
            pd,
            pdd,
            s,
            c,
            s12,
            ds11,
            inv_k11: r * det,
            w_theta: [w02, w12],
            w_phi: [wp0, wp1],
            s_inv: [[a11 * q, -a01 * q], [-a01 * q, a00 * q]],
            k1: self.mu2 * self.l2 * s2pd,
            k2: self.mu1 * self.l1 * s2pd,
        }
    }

    /// `FullModel::rhs_terms`, operation for operation.
    #[inline(always)]
    fn rhs<R: Rounding>(&self, y: &[V; N], j: &LaneTerms) -> [V; N] {
        self.rhs_headings::<R>(y, j, &Headings::new::<R>(sin_cos_lanes::<R>(y[2]), j))
    }

    /// [`LaneModel::rhs`] with the link headings at hand
    /// (`FullModel::solve_headings`).
    #[inline(always)]
    fn rhs_headings<R: Rounding>(&self, y: &[V; N], j: &LaneTerms, hd: &Headings) -> [V; N] {
        let Headings { sa, ca, sb, cb } = *hd;
        let (xd, yd, thd) = (y[3], y[4], y[5]);
        let (pd, pdd) = (j.pd, j.pdd);
        let rdq0 = R::mad(j.k1, thd + pd, -(thd - pd) * R::mad(ca, xd, sa * yd));
        let rdq1 = R::mad(
            j.k2,
            pd,
            R::mad(-j.k2, thd, -(thd + pd) * R::mad(cb, xd, sb * yd)),
        );
        let h2 = R::mad(-j.s12, pdd, -(j.ds11 * pd * thd));
        let y2 = h2 * j.inv_k11;
        let r0 = R::mad(j.w_phi[0], pdd, j.w_theta[0] * y2) + rdq0;
        let r1 = R::mad(j.w_phi[1], pdd, j.w_theta[1] * y2) + rdq1;
        let l0 = R::mad(j.s_inv[0][0], r0, j.s_inv[0][1] * r1);
        let l1 = R::mad(j.s_inv[1][0], r0, j.s_inv[1][1] * r1);
        [
            xd,
            yd,
            thd,
            R::mad(sa, l0, sb * l1) * self.inv_m,
            -R::mad(ca, l0, cb * l1) * self.inv_m,
            R::mad(-j.w_theta[1], l1, R::mad(-j.w_theta[0], l0, h2)) * j.inv_k11,
        ]
    }
}

/// `(sin, cos)` of both link headings, per lane.
#[derive(Clone, Copy)]
struct Headings {
    sa: V,
    ca: V,
    sb: V,
    cb: V,
}

impl Headings {
    /// `PhiTrig::link_headings` from `(sin theta, cos theta)`.
    #[inline(always)]
    fn new<R: Rounding>((st, ct): (V, V), j: &LaneTerms) -> Self {
        Headings {
            sa: R::mad(st, j.c, -(ct * j.s)),
            ca: R::mad(ct, j.c, st * j.s),
            sb: R::mad(st, j.c, ct * j.s),
            cb: R::mad(ct, j.c, -(st * j.s)),
        }
    }
}

impl LaneModel {
    /// `|phi|`, `rho` and `rho_dot` of a full state at `t`, measured on the
    /// constraints: `FullModel::rho_and_rate_on_constraints` (the
    /// kinetic-energy projection, the full model's accelerations there, and
    /// `Momentum::rho_and_rate_from_full_at`), operation for operation.
    #[inline(always)]
    fn rho_and_rate_on_constraints(&self, g: &LaneGait, t: V, state: &[V; N]) -> [V; 3] {
        let j = self.terms::<Separate>(g, t);
        let sc = sin_cos_lanes::<Separate>(state[2]);
        let hd = Headings::new::<Separate>(sc, &j);
        let Headings { sa, ca, sb, cb } = hd;
        let (xd, yd, thd, pd) = (state[3], state[4], state[5], j.pd);
        // FullModel::velocity_jump with no change of the joint rate.
        let r0 = -sa * xd + ca * yd + j.w_theta[0] * thd + j.w_phi[0] * pd;
        let r1 = -sb * xd + cb * yd + j.w_theta[1] * thd + j.w_phi[1] * pd;
        let l0 = j.s_inv[0][0] * r0 + j.s_inv[0][1] * r1;
        let l1 = j.s_inv[1][0] * r0 + j.s_inv[1][1] * r1;
        let on = [
            state[0],
            state[1],
            state[2],
            xd + (sa * l0 + sb * l1) * self.inv_m,
            yd - (ca * l0 + cb * l1) * self.inv_m,
            thd + (-j.w_theta[0] * l0 - j.w_theta[1] * l1) * j.inv_k11,
        ];
        let f = self.rhs_headings::<Separate>(&on, &j, &hd);
        let (v, qdd) = ([on[3], on[4], on[5]], [f[3], f[4], f[5]]);
        // Momentum::rho_and_rate_from_full_at.
        let (s, c) = sc;
        let xi = [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]];
        let (a0, a1) = (c * qdd[0] + s * qdd[1], -s * qdd[0] + c * qdd[1]);
        let xi_dot = [a0 + v[2] * xi[1], a1 - v[2] * xi[0], qdd[2]];
        let (m, pdd) = (self.m, j.pdd);
        let mu = [m * xi[0], m * xi[1], j.s11 * xi[2] + j.s12 * pd];
        let mu_dot = [
            m * xi_dot[0],
            m * xi_dot[1],
            j.s11 * xi_dot[2] + j.ds11 * pd * xi[2] + j.s12 * pdd,
        ];
        // Momentum::null_direction_at and locked_inertia.
        let (sp, cp, s2, c2) = (j.s, j.c, j.s2, j.c2);
        let a = -self.mu2 * (self.l1 + self.l2 * c2);
        let b = self.mu1 * (self.l1 * c2 + self.l2);
        let da = 2.0 * self.mu2 * self.l2 * s2;
        let db = -2.0 * self.mu1 * self.l1 * s2;
        let n = [cp * (b - a), -sp * (a + b), s2];
        let dn = [
            -sp * (b - a) + cp * (db - da),
            -cp * (a + b) - sp * (da + db),
            2.0 * c2,
        ];
        let e = m * (n[0] * n[0] + n[1] * n[1]) + j.s11 * n[2] * n[2];
        let de =
            2.0 * (m * (n[0] * dn[0] + n[1] * dn[1]) + j.s11 * n[2] * dn[2]) + j.ds11 * n[2] * n[2];
        let dot = |a: &[V; 3], b: &[V; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let p = dot(&n, &mu);
        let p_dot = pd * dot(&dn, &mu) + dot(&n, &mu_dot);
        let se = e.map(f64::sqrt);
        let rho = self.sqrt_m * p / (2.0 * se);
        let rho_dot = self.sqrt_m / (2.0 * se) * (p_dot - 0.5 * p * de * pd / e);
        [j.phi.map(f64::abs), rho, rho_dot]
    }
}

/// `base + h sum_j coeffs[j] k[j]` over the first `S` stages, skipping the
/// tableau's zeros: `dop853::combine_fixed` per lane.
#[inline(always)]
fn combine<R: Rounding, const S: usize>(
    base: &[V; N],
    h: V,
    coeffs: &[f64],
    k: &[[V; N]; 16],
) -> [V; N] {
    let mut acc = [V::splat(0.0); N];
    for j in 0..S {
        let c = coeffs[j];
        if c != 0.0 {
            for i in 0..N {
                acc[i] = R::mad(c, k[j][i], acc[i]);
            }
        }
    }
    std::array::from_fn(|i| R::mad(h, acc[i], base[i]))
}

/// The state at which stage `s` (1 to 11) of a step is evaluated:
/// [`combine`] with that stage's row of the tableau.
#[inline(always)]
fn stage_input<R: Rounding>(s: usize, y: &[V; N], h: V, k: &[[V; N]; 16]) -> [V; N] {
    macro_rules! arms {
        ($($s:literal),*) => {
            match s {
                $($s => combine::<R, $s>(y, h, &A[$s], k),)*
                _ => unreachable!("DOP853 has stages 1 to 11"),
            }
        };
    }
    arms!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11)
}

/// What one lane is doing.
#[derive(Clone, Copy, PartialEq)]
enum LaneState {
    /// Stepping towards its end.
    Running,
    /// Reached its end, stopped by its observer, or failed.
    Finished,
}

/// The per-lane scalars of `Dop853`.
#[derive(Clone, Copy)]
struct Control {
    t: f64,
    h: f64,
    t_prev: f64,
    h_prev: f64,
    t_end: f64,
    facold: f64,
    rejected_last: bool,
    steps: usize,
    max_steps: usize,
    rtol: f64,
    atol: [f64; N],
    stats: Stats,
    state: LaneState,
}

/// Four trajectories of the full model, each along its own sinusoid.
struct Batch<R> {
    rounding: std::marker::PhantomData<R>,
    model: LaneModel,
    gait: LaneGait,
    ctl: [Control; LANES],
    y: [V; N],
    f: [V; N],
    y_prev: [V; N],
    k: [[V; N]; 16],
    cont: [[V; N]; 8],
    dense_ready: bool,
}

/// One lane's view of the batch's dense output.
struct LaneDense<'a, R> {
    batch: &'a mut Batch<R>,
    lane: usize,
    wanted: &'a mut [bool; LANES],
}

impl<R: Rounding> Dense<N> for LaneDense<'_, R> {
    #[inline(always)]
    fn at(&mut self, t: f64) -> [f64; N] {
        let l = self.lane;
        if !self.batch.dense_ready {
            self.batch.prepare_dense();
            self.batch.dense_ready = true;
        }
        if !self.wanted[l] {
            // The scalar stepper's three evaluations for this step.
            self.wanted[l] = true;
            self.batch.ctl[l].stats.evaluations += 3;
        }
        let c = &self.batch.ctl[l];
        let s = step_fraction(t.clamp(c.t_prev, c.t), c.t_prev, c.h_prev);
        let s1 = 1.0 - s;
        let cont = &self.batch.cont;
        std::array::from_fn(|i| {
            let q = |r: usize| cont[r][i].0[l];
            let conpar = q(4) + s * (q(5) + s1 * (q(6) + s * q(7)));
            q(0) + s * (q(1) + s1 * (q(2) + s * (q(3) + s1 * conpar)))
        })
    }

    #[inline(always)]
    fn hermite_at(&mut self, t: f64) -> [f64; N] {
        let (l, b) = (self.lane, &*self.batch);
        let c = &b.ctl[l];
        let s = step_fraction(t.clamp(c.t_prev, c.t), c.t_prev, c.h_prev);
        std::array::from_fn(|i| {
            crate::integrate::hermite_component(
                s,
                c.h_prev,
                (b.y_prev[i].0[l], b.k[0][i].0[l]),
                (b.y[i].0[l], b.k[12][i].0[l]),
            )
        })
    }
}

impl<R: Rounding> Batch<R> {
    #[inline(always)]
    fn eval(&self, t: V, y: &[V; N]) -> [V; N] {
        self.model
            .rhs::<R>(y, &self.model.terms::<R>(&self.gait, t))
    }

    #[inline(always)]
    fn t_vec(&self, f: impl Fn(&Control) -> f64) -> V {
        V(std::array::from_fn(|l| f(&self.ctl[l])))
    }

    /// `Dop853::prepare_dense` in every lane, from each lane's last step.
    #[inline(always)]
    fn prepare_dense(&mut self) {
        let t = self.t_vec(|c| c.t_prev);
        let h = self.t_vec(|c| c.h_prev);
        let y = self.y_prev;
        for s in 13..16 {
            let ys = combine::<R, 15>(&y, h, &A[s], &self.k);
            self.k[s] = self.eval(t + C[s] * h, &ys);
        }
        let k = &self.k;
        for i in 0..N {
            let ydiff = self.y[i] - y[i];
            let bspl = h * k[0][i] - ydiff;
            self.cont[0][i] = y[i];
            self.cont[1][i] = ydiff;
            self.cont[2][i] = bspl;
            self.cont[3][i] = ydiff - h * k[12][i] - bspl;
        }
        for (r, d) in D.iter().enumerate() {
            self.cont[4 + r] = combine::<R, 16>(&[V::splat(0.0); N], h, d, k);
        }
    }

    /// One attempt in every running lane: `Dop853::step` lane by lane.
    /// Returns which lanes accepted, and the lanes that failed with why.
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn step(&mut self) -> ([bool; LANES], [Option<SimError>; LANES]) {
        let mut accepted = [false; LANES];
        let mut failed: [Option<SimError>; LANES] = Default::default();
        let mut hv = [0.0; LANES];
        let mut last = [false; LANES];
        for l in 0..LANES {
            let c = &mut self.ctl[l];
            if c.state != LaneState::Running {
                continue;
            }
            if c.steps >= c.max_steps {
                failed[l] = Some(describe_too_many(c.t));
                c.state = LaneState::Finished;
                continue;
            }
            if 0.1 * c.h.abs() <= c.t.abs() * f64::EPSILON {
                failed[l] = Some(describe_too_small(c.t));
                c.state = LaneState::Finished;
                continue;
            }
            let mut h = c.h;
            if c.t + 1.01 * h >= c.t_end {
                h = c.t_end - c.t;
                last[l] = true;
            }
            c.steps += 1;
            hv[l] = h;
        }
        if self.ctl.iter().all(|c| c.state != LaneState::Running) {
            return (accepted, failed);
        }
        let h = V(hv);
        let t = self.t_vec(|c| c.t);
        let y = self.y;
        self.k[0] = self.f;
        // A loop, not an unrolled chain: the evaluation is by far the
        // largest code in the step, and inlining it once per stage made
        // this module most of the workspace's build time. Each arm of
        // `stage_input` still sums its stage with constant coefficients.
        // (C[11] = 1, and 1 * h = h: the same stage time as `t + h`.) The
        // new point sits at that time too, and its evaluation reuses the
        // last stage's joint terms, as `Dop853::step` does: computing them
        // again was 10-15 % of a fig2 sweep's CPU (docs/BENCHMARKS.md,
        // "Eighth pass").
        let mut last_terms = None;
        for s in 1..12 {
            let ys = stage_input::<R>(s, &y, h, &self.k);
            let j = self.model.terms::<R>(&self.gait, t + C[s] * h);
            self.k[s] = self.model.rhs::<R>(&ys, &j);
            if s == 11 {
                last_terms = Some(j);
            }
        }
        let t_last = t + h;
        let last_terms = last_terms.unwrap_or_else(|| self.model.terms::<R>(&self.gait, t_last));
        let k = &self.k;
        let incr = combine::<R, 12>(&[V::splat(0.0); N], V::splat(1.0), &B, k);
        let e5 = combine::<R, 12>(&[V::splat(0.0); N], V::splat(1.0), &ER, k);
        let y_new: [V; N] = std::array::from_fn(|i| y[i] + h * incr[i]);
        let f_new = self.model.rhs::<R>(&y_new, &last_terms);
        // The two error norms of `Dop853::step`, every lane at once (the
        // same operations in the same order per lane).
        let rtol = self.t_vec(|c| c.rtol);
        let (mut err_v, mut err2_v) = (V::splat(0.0), V::splat(0.0));
        for i in 0..N {
            let atol = self.t_vec(|c| c.atol[i]);
            let big = V(std::array::from_fn(|l| {
                y[i].0[l].abs().max(y_new[i].0[l].abs())
            }));
            let sk = atol + rtol * big;
            let e3 = incr[i] - BHH[0] * k[0][i] - BHH[1] * k[8][i] - BHH[2] * k[11][i];
            let (q3, q5) = (e3 / sk, e5[i] / sk);
            err2_v = err2_v + q3 * q3;
            err_v = err_v + q5 * q5;
        }
        // The scaled error and the step-size factors of every lane at once
        // (branch-free, so the four lanes share one vector chain; the
        // functions of `Dop853::step`, so the same bits per lane). A lane
        // whose error is not finite never reads its factors.
        // Plain loops, not `array::from_fn`, which the compiler left out of
        // line, in baseline SSE2 code outside the vector context.
        let mut scaled = [0.0; LANES];
        let mut factors = [(0.0, 0.0); LANES];
        for l in 0..LANES {
            scaled[l] = scaled_error(err_v.0[l], err2_v.0[l], hv[l], N);
        }
        for l in 0..LANES {
            factors[l] = step_factors(scaled[l], self.ctl[l].facold);
        }
        let mut any_accepted = false;
        for l in 0..LANES {
            let c = &mut self.ctl[l];
            if c.state != LaneState::Running {
                continue;
            }
            c.stats.evaluations += 11;
            let h = hv[l];
            let (err, err2) = (err_v.0[l], err2_v.0[l]);
            if !(err.is_finite() && err2.is_finite()) {
                c.h = h * 0.1;
                c.stats.rejected += 1;
                c.rejected_last = true;
                if c.h.abs() <= c.t.abs() * f64::EPSILON * 10.0 {
                    failed[l] = Some(describe_non_finite(c.t));
                    c.state = LaneState::Finished;
                }
                continue;
            }
            let err = scaled[l];
            let (fac11, ratio) = factors[l];
            let fac = (1.0 / FAC_MAX).max((1.0 / FAC_MIN).min(ratio / SAFE));
            let mut h_new = h / fac;
            if err <= 1.0 {
                c.facold = err.max(1e-4);
                c.stats.evaluations += 1;
                let fl: [f64; N] = std::array::from_fn(|i| f_new[i].0[l]);
                if !fl.iter().fold(0.0, |a, v| a + v).is_finite() {
                    failed[l] = Some(describe_non_finite(c.t + h));
                    c.state = LaneState::Finished;
                    continue;
                }
                c.t_prev = c.t;
                c.h_prev = h;
                c.t = if last[l] { c.t_end } else { c.t + h };
                if c.rejected_last {
                    h_new = h_new.abs().min(h.abs());
                }
                c.rejected_last = false;
                c.h = h_new;
                c.stats.accepted += 1;
                accepted[l] = true;
                any_accepted = true;
            } else {
                c.h = h / (1.0 / FAC_MIN).min(fac11 / SAFE);
                c.rejected_last = true;
                c.stats.rejected += 1;
            }
        }
        if any_accepted {
            for l in 0..LANES {
                if accepted[l] {
                    for i in 0..N {
                        self.y_prev[i].0[l] = y[i].0[l];
                        self.y[i].0[l] = y_new[i].0[l];
                        self.f[i].0[l] = f_new[i].0[l];
                        self.k[12][i].0[l] = f_new[i].0[l];
                    }
                }
            }
            self.dense_ready = false;
        }
        (accepted, failed)
    }
}

fn describe_too_many(t: f64) -> SimError {
    SimError::Integration {
        t,
        reason: "too many steps; loosen rtol or shorten the run".into(),
    }
}

fn describe_too_small(t: f64) -> SimError {
    SimError::Integration {
        t,
        reason: "the step size collapsed (are the links close to folding?)".into(),
    }
}

fn describe_non_finite(t: f64) -> SimError {
    SimError::Domain {
        t,
        reason: "the state became non-finite".into(),
    }
}

/// One trajectory of a batch: a full model driven by one sinusoid from
/// `y0` at `t = 0` to `t_end`.
pub struct LaneTask<'a> {
    /// The model.
    pub model: &'a FullModel,
    /// The joint's waveform (a sinusoid).
    pub waveform: Waveform,
    /// The initial state.
    pub y0: [f64; N],
    /// The end time.
    pub t_end: f64,
    /// Error control.
    pub tol: Tolerance<N>,
}

/// Integrates any number of trajectories, [`LANES`] at a time, each as
/// [`crate::integrate::integrate`] integrates it alone (the same steps and
/// observer calls, each multiply-add rounded once: see the module's notes),
/// handing each task's steps to its own observer. A task's result does not
/// depend on the other tasks, their order or the machine. A lane whose task ends takes the next task at once. A task
/// whose waveform is not a sinusoid, or with a bad end, gets its error; the
/// others are unaffected. Tasks of like length side by side waste least at
/// the end, where fewer tasks than lanes are left.
pub fn integrate_lanes<O: Observer<N>>(
    tasks: &[LaneTask<'_>],
    observers: &mut [O],
) -> Vec<Result<Integrated<N>, SimError>> {
    let mut observers: Vec<&mut dyn Observer<N>> = observers
        .iter_mut()
        .map(|o| o as &mut dyn Observer<N>)
        .collect();
    integrate_lanes_dyn(tasks, &mut observers)
}

/// [`integrate_lanes`] behind one non-generic entry point. The batched
/// integrator is large straight-line code, compiled once per instruction
/// set; taking the observers as trait objects compiles it once, here,
/// instead of again for every observer type in every crate that uses it
/// (which tripled the test build's time). An observer call per accepted
/// step costs nothing next to the step.
fn integrate_lanes_dyn(
    tasks: &[LaneTask<'_>],
    observers: &mut [&mut dyn Observer<N>],
) -> Vec<Result<Integrated<N>, SimError>> {
    integrate_lanes_rounded::<Fused>(tasks, observers)
}

/// [`integrate_lanes`] with the multiply-adds rounded as `R` says, on the
/// best instruction set of the processor.
fn integrate_lanes_rounded<R: Rounding>(
    tasks: &[LaneTask<'_>],
    observers: &mut [&mut dyn Observer<N>],
) -> Vec<Result<Integrated<N>, SimError>> {
    pulp::Arch::new().dispatch(Job::<R> {
        tasks,
        observers,
        rounding: std::marker::PhantomData,
    })
}

/// Which code path [`integrate_lanes`] takes on this machine: `"x86-64-v3"`
/// (AVX2 and FMA, chosen at run time) or `"portable"`. Both give the same
/// bits (tested): their fused multiply-adds are exactly rounded, by the
/// processor on the first and by libm on the second.
pub fn simd_path() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    if pulp::x86::V3::try_new().is_some() {
        return "x86-64-v3";
    }
    "portable"
}

/// A full-model state at an instant of its gait, for
/// [`rho_and_rate_on_constraints`].
#[derive(Debug, Clone, Copy)]
pub struct LaneSample<'a> {
    /// The model.
    pub model: &'a FullModel,
    /// The joint's waveform.
    pub waveform: Waveform,
    /// The instant.
    pub t: f64,
    /// The state at `t`.
    pub state: [f64; N],
}

/// `(|phi|, rho, rho_dot)` at every sample, [`LANES`] at a time: exactly
/// (bit for bit) `|waveform.eval(t).phi|` and
/// [`FullModel::rho_and_rate_on_constraints`] at each, whatever the other
/// samples beside it. Samples of any robots and sinusoids can share a
/// batch; a waveform that is not a sinusoid is measured by the scalar code.
pub fn rho_and_rate_on_constraints(samples: &[LaneSample<'_>]) -> Vec<[f64; 3]> {
    pulp::Arch::new().dispatch(SampleJob { samples })
}

/// [`rho_and_rate_on_constraints`] as a `pulp` operation.
struct SampleJob<'a, 'b> {
    samples: &'a [LaneSample<'b>],
}

impl pulp::WithSimd for SampleJob<'_, '_> {
    type Output = Vec<[f64; 3]>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        rho_and_rate_here(self.samples)
    }
}

/// [`rho_and_rate_on_constraints`] with the instruction set of the caller.
#[inline(always)]
fn rho_and_rate_here(samples: &[LaneSample<'_>]) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(samples.len());
    // A trajectory's samples are side by side, so most chunks have the
    // robots and gaits of the chunk before (gathering them was a fifth of
    // the measure's instructions).
    let Some(first) = samples.first() else {
        return out;
    };
    let mut model = LaneModel::gather(std::iter::once(first.model));
    let mut gait = LaneGait::gather(std::iter::once(first.waveform));
    let mut prev: &[LaneSample<'_>] = &[];
    for chunk in samples.chunks(LANES) {
        // To the bit: `-0.0 == 0.0`, but they are not the same offset.
        let same_gait = |a: &Waveform, b: &Waveform| {
            sinusoid(a).map(|w| w.map(f64::to_bits)) == sinusoid(b).map(|w| w.map(f64::to_bits))
        };
        let same = prev.len() == chunk.len()
            && prev.iter().zip(chunk).all(|(a, b)| {
                std::ptr::eq(a.model, b.model) && same_gait(&a.waveform, &b.waveform)
            });
        if !same {
            model = LaneModel::gather(chunk.iter().map(|p| p.model));
            gait = LaneGait::gather(chunk.iter().map(|p| p.waveform));
        }
        prev = chunk;
        let t = V(std::array::from_fn(|l| chunk.get(l).map_or(0.0, |p| p.t)));
        let state: [V; N] = std::array::from_fn(|i| {
            V(std::array::from_fn(|l| {
                chunk.get(l).map_or(0.0, |p| p.state[i])
            }))
        });
        let r = model.rho_and_rate_on_constraints(&gait, t, &state);
        for (l, p) in chunk.iter().enumerate() {
            out.push(if sinusoid(&p.waveform).is_some() {
                [r[0].0[l], r[1].0[l], r[2].0[l]]
            } else {
                let joint = p.waveform.eval(p.t);
                let (rho, rho_dot) = p.model.rho_and_rate_on_constraints(&p.state, &joint);
                [joint.phi.abs(), rho, rho_dot]
            });
        }
    }
    out
}

/// The batch as a `pulp` operation: compiled once per instruction set and
/// run with the best one the processor has.
struct Job<'a, 'b, 'c, R> {
    tasks: &'a [LaneTask<'b>],
    observers: &'a mut [&'c mut dyn Observer<N>],
    rounding: std::marker::PhantomData<R>,
}

impl<R: Rounding> pulp::WithSimd for Job<'_, '_, '_, R> {
    type Output = Vec<Result<Integrated<N>, SimError>>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        integrate_lanes_here::<R>(self.tasks, self.observers)
    }
}

/// [`integrate_lanes`] with the instruction set of the caller.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn integrate_lanes_here<R: Rounding>(
    tasks: &[LaneTask<'_>],
    observers: &mut [&mut dyn Observer<N>],
) -> Vec<Result<Integrated<N>, SimError>> {
    assert!(tasks.len() == observers.len());
    let mut out: Vec<Option<Result<Integrated<N>, SimError>>> =
        tasks.iter().map(|_| None).collect();
    // Every lane starts with the robot and gait of the first task, so that
    // a lane no task ever fills computes finite numbers nobody reads.
    let first = tasks.iter().take(1);
    let idle = Control {
        t: 0.0,
        h: 0.0,
        t_prev: 0.0,
        h_prev: 0.0,
        t_end: 0.0,
        facold: 1e-4,
        rejected_last: false,
        steps: 0,
        max_steps: 0,
        rtol: 1.0,
        atol: [1.0; N],
        stats: Stats::default(),
        state: LaneState::Finished,
    };
    let mut batch = Batch::<R> {
        rounding: std::marker::PhantomData,
        model: LaneModel::gather(first.clone().map(|t| t.model)),
        gait: LaneGait::gather(first.map(|t| t.waveform)),
        ctl: [idle; LANES],
        y: [V::splat(0.0); N],
        f: [V::splat(0.0); N],
        y_prev: [V::splat(0.0); N],
        k: [[V::splat(0.0); N]; 16],
        cont: [[V::splat(0.0); N]; 8],
        dense_ready: true,
    };
    // The task in each lane. A lane whose task ends takes the next one at
    // once, so that no lane idles while others run (a batch of fixed
    // members lasts as long as its slowest); each lane's arithmetic is its
    // own, so the results do not depend on which lane or partners a task
    // had.
    let mut slot: [Option<usize>; LANES] = [None; LANES];
    let mut next = 0;
    for l in 0..LANES {
        slot[l] = start_next(&mut batch, l, tasks, observers, &mut out, &mut next);
    }
    loop {
        // A lane at its end is done (the scalar driver's loop test).
        for l in 0..LANES {
            let Some(i) = slot[l] else { continue };
            let c = &mut batch.ctl[l];
            if c.state == LaneState::Running && c.t >= c.t_end {
                c.state = LaneState::Finished;
                let state = std::array::from_fn(|k| batch.y[k].0[l]);
                out[i] = Some(Ok(Integrated {
                    t: c.t_end,
                    state,
                    stopped: false,
                    stats: c.stats,
                }));
            }
            if batch.ctl[l].state != LaneState::Running {
                slot[l] = start_next(&mut batch, l, tasks, observers, &mut out, &mut next);
            }
        }
        if batch.ctl.iter().all(|c| c.state != LaneState::Running) {
            break;
        }
        let (accepted, failed) = batch.step();
        for (l, e) in failed.into_iter().enumerate() {
            if let (Some(e), Some(i)) = (e, slot[l]) {
                out[i] = Some(Err(e));
            }
        }
        // Dense output wanted after this step is prepared here, in the
        // vector code, not behind the observers' `Dense` calls.
        if !batch.dense_ready
            && (0..LANES).any(|l| {
                accepted[l] && slot[l].is_some_and(|i| observers[i].wants_dense(batch.ctl[l].t))
            })
        {
            batch.prepare_dense();
            batch.dense_ready = true;
        }
        let mut wanted = [false; LANES];
        for l in 0..LANES {
            let Some(i) = slot[l] else { continue };
            if !accepted[l] {
                continue;
            }
            let c = batch.ctl[l];
            let state = std::array::from_fn(|k| batch.y[k].0[l]);
            let mut dense = LaneDense {
                batch: &mut batch,
                lane: l,
                wanted: &mut wanted,
            };
            let mut step = Step {
                segment: 0,
                t_prev: c.t_prev,
                t: c.t,
                state,
                dense: &mut dense,
            };
            if let Flow::StopAt(ts) = observers[i].step(&mut step) {
                let at = step.dense.at(ts);
                let c = &mut batch.ctl[l];
                c.state = LaneState::Finished;
                out[i] = Some(Ok(Integrated {
                    t: ts,
                    state: at,
                    stopped: true,
                    stats: c.stats,
                }));
            }
        }
    }
    out.into_iter()
        .map(|r| r.unwrap_or(Err(SimError::BadEnd(f64::NAN))))
        .collect()
}

/// Starts lane `l` on the next task that needs integrating (from
/// `tasks[*next]` on), and returns it; the tasks it passes over (a bad end,
/// a waveform that is not a sinusoid, an observer that stops at the start)
/// get their outcome at once. `None` when no task is left: the lane idles.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn start_next<R: Rounding>(
    batch: &mut Batch<R>,
    l: usize,
    tasks: &[LaneTask<'_>],
    observers: &mut [&mut dyn Observer<N>],
    out: &mut [Option<Result<Integrated<N>, SimError>>],
    next: &mut usize,
) -> Option<usize> {
    while *next < tasks.len() {
        let i = *next;
        *next += 1;
        let task = &tasks[i];
        if !task.t_end.is_finite() || task.t_end <= 0.0 {
            out[i] = Some(Err(SimError::BadEnd(task.t_end)));
            continue;
        }
        if sinusoid(&task.waveform).is_none() {
            out[i] = Some(Err(SimError::Integration {
                t: 0.0,
                reason: "the batched integrator drives sinusoids only".into(),
            }));
            continue;
        }
        if let Flow::StopAt(ts) = observers[i].segment_start(0.0, &task.y0, 0) {
            out[i] = Some(Ok(Integrated {
                t: ts,
                state: task.y0,
                stopped: true,
                stats: Stats::default(),
            }));
            continue;
        }
        // The scalar start (HINIT, two evaluations), so that the first
        // step is the scalar one.
        let waveform = task.waveform;
        let rhs = |t: f64, y: &[f64; N]| task.model.rhs(y, &waveform.eval(t));
        let scalar = crate::dop853::Dop853::new(
            &rhs,
            0.0,
            task.y0,
            task.t_end,
            task.tol.rtol,
            task.tol.atol,
            task.tol.max_steps,
        );
        let (h, f0) = scalar.next_step();
        batch.model.set(l, task.model);
        batch.gait.set(l, &task.waveform);
        for k in 0..N {
            batch.y[k].0[l] = task.y0[k];
            batch.y_prev[k].0[l] = task.y0[k];
            batch.f[k].0[l] = f0[k];
        }
        batch.ctl[l] = Control {
            t: 0.0,
            h,
            t_prev: 0.0,
            h_prev: 0.0,
            t_end: task.t_end,
            facold: 1e-4,
            rejected_last: false,
            steps: 0,
            max_steps: task.tol.max_steps,
            rtol: task.tol.rtol,
            atol: task.tol.atol,
            stats: Stats {
                evaluations: scalar.evaluations,
                ..Stats::default()
            },
            state: LaneState::Running,
        };
        return Some(i);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{integrate, NoObserver, Scales};
    use crate::simulate::Probe;
    use crate::{Gait, Initial, Robot};

    /// Records every accepted step and dense output at its quarter points.
    #[derive(Default)]
    struct Record(Vec<(f64, [f64; N])>);
    impl Observer<N> for Record {
        fn step(&mut self, step: &mut Step<'_, N>) -> Flow {
            let (a, b) = (step.t_prev, step.t);
            self.0.push((b, step.state));
            // Only some steps, as the sweep's sampler asks; the Hermite
            // reads on others (and on some of these, before and after).
            let read = (b * 7.0).sin();
            for q in 1..4 {
                let t = a + (b - a) * q as f64 / 4.0;
                if read > 0.3 {
                    self.0.push((t, step.dense.at(t)));
                }
                if read < 0.5 {
                    self.0.push((t, step.dense.hermite_at(t)));
                }
            }
            Flow::Continue
        }
    }

    /// Robots and gaits of the integrator tests: `(M2/M1, L2/L1, amplitude,
    /// omega, phase, offset, cycles)`, from short smooth runs to one near
    /// folding.
    const CASES: [(f64, f64, f64, f64, f64, f64, f64); 6] = [
        (2.1, 0.5, 0.5, 2.0, 0.0, 0.0, 2.0),
        (0.48, 2.0, 1.45, 2.0, 0.0, 0.0, 3.0),
        (5.0, 0.2, 0.05, 3.0, 0.3, 0.1, 1.5),
        (0.2, 5.0, 1.2, 1.0, -0.4, 0.0, 2.5),
        (1.0, 1.0, 0.8, 2.0, 0.0, 0.2, 1.0),
        (3.0, 0.7, 1.0, 0.5, 1.0, -0.3, 2.0),
    ];

    #[test]
    fn lanes_are_the_scalar_integrator_bit_for_bit() {
        let cases = CASES;
        let mut robots = Vec::new();
        let mut tasks_in = Vec::new();
        for &(mu, ell, a, w, psi, off, cycles) in &cases {
            let robot = Robot::paper(mu, ell).unwrap();
            let waveform = Waveform::Sinusoid {
                offset: off,
                amplitude: a,
                omega: w,
                phase: psi,
            };
            let t_end = cycles * std::f64::consts::TAU / w;
            robots.push((robot, FullModel::new(&robot)));
            tasks_in.push((waveform, t_end));
        }
        // Scalar reference.
        let mut reference = Vec::new();
        for ((robot, model), (waveform, t_end)) in robots.iter().zip(&tasks_in) {
            let gait = Gait::single(*waveform).unwrap();
            let tol = Tolerance::for_model(model, 1e-8, &Scales::new(robot, &gait)).unwrap();
            let y0 = model.initial_state(&Initial::default(), &gait.eval(0.0));
            let mut rec = Record::default();
            let end = integrate(model, &gait, (0.0, y0), *t_end, &tol, &mut rec).unwrap();
            let bare = integrate(model, &gait, (0.0, y0), *t_end, &tol, &mut NoObserver).unwrap();
            assert_eq!(bare.state, end.state);
            reference.push((end, rec.0, tol, y0));
        }
        // Batches of every size and offset, up to more tasks than lanes
        // (lanes refilled as their tasks end): results do not depend on
        // their lane or partners.
        for start in 0..cases.len() {
            for len in 1..=cases.len() - start {
                let idx: Vec<usize> = (start..start + len).collect();
                let tasks: Vec<LaneTask<'_>> = idx
                    .iter()
                    .map(|&i| LaneTask {
                        model: &robots[i].1,
                        waveform: tasks_in[i].0,
                        y0: reference[i].3,
                        t_end: tasks_in[i].1,
                        tol: reference[i].2,
                    })
                    .collect();
                for path in ["dispatched", "portable"] {
                    let mut obs: Vec<Record> = idx.iter().map(|_| Record::default()).collect();
                    let mut refs: Vec<&mut dyn Observer<N>> =
                        obs.iter_mut().map(|o| o as &mut dyn Observer<N>).collect();
                    let ends = if path == "portable" {
                        integrate_lanes_here::<Separate>(&tasks, &mut refs)
                    } else {
                        integrate_lanes_rounded::<Separate>(&tasks, &mut refs)
                    };
                    for (k, &i) in idx.iter().enumerate() {
                        let end = ends[k].as_ref().unwrap();
                        let (r_end, r_rec, _, _) = &reference[i];
                        let bits = |s: &[f64; N]| s.map(f64::to_bits);
                        assert_eq!(bits(&end.state), bits(&r_end.state), "case {i} in {idx:?}");
                        assert_eq!(end.stats, r_end.stats, "case {i}");
                        assert_eq!(obs[k].0.len(), r_rec.len(), "case {i}");
                        for (a, b) in obs[k].0.iter().zip(r_rec) {
                            assert_eq!(a.0.to_bits(), b.0.to_bits());
                            assert_eq!(bits(&a.1), bits(&b.1), "case {i} at t = {}", a.0);
                        }
                    }
                }
            }
        }
        eprintln!(
            "batched integrator, multiply-adds rounded twice: {} path checked against portable and scalar",
            simd_path()
        );
    }

    #[test]
    fn fused_lanes_are_one_result_on_every_path_and_the_scalar_one_to_the_tolerance() {
        // The integrator's own rounding (one per multiply-add): the same bits
        // on the dispatched and the portable path, in every batch, and the
        // scalar integrator's trajectory to within the error its tolerance
        // allows (the two differ by rounding, which the steps carry on).
        let cases = CASES;
        let mut runs = Vec::new();
        for &(mu, ell, a, w, psi, off, cycles) in &cases {
            let robot = Robot::paper(mu, ell).unwrap();
            let model = FullModel::new(&robot);
            let waveform = Waveform::Sinusoid {
                offset: off,
                amplitude: a,
                omega: w,
                phase: psi,
            };
            let gait = Gait::single(waveform).unwrap();
            let tol = Tolerance::for_model(&model, 1e-8, &Scales::new(&robot, &gait)).unwrap();
            let y0 = model.initial_state(&Initial::default(), &gait.eval(0.0));
            let t_end = cycles * std::f64::consts::TAU / w;
            let scalar = integrate(&model, &gait, (0.0, y0), t_end, &tol, &mut NoObserver).unwrap();
            runs.push((
                model,
                waveform,
                y0,
                t_end,
                tol,
                scalar,
                Scales::new(&robot, &gait),
            ));
        }
        let tasks: Vec<LaneTask<'_>> = runs
            .iter()
            .map(|(model, waveform, y0, t_end, tol, _, _)| LaneTask {
                model,
                waveform: *waveform,
                y0: *y0,
                t_end: *t_end,
                tol: *tol,
            })
            .collect();
        let run = |portable: bool, tasks: &[LaneTask<'_>]| {
            let mut obs: Vec<Record> = tasks.iter().map(|_| Record::default()).collect();
            let mut refs: Vec<&mut dyn Observer<N>> =
                obs.iter_mut().map(|o| o as &mut dyn Observer<N>).collect();
            let ends = if portable {
                integrate_lanes_here::<Fused>(tasks, &mut refs)
            } else {
                integrate_lanes(tasks, &mut obs)
            };
            let ends: Vec<Integrated<N>> = ends.into_iter().map(Result::unwrap).collect();
            (ends, obs)
        };
        let bits = |s: &[f64; N]| s.map(f64::to_bits);
        let (all, all_obs) = run(false, &tasks);
        let (portable, portable_obs) = run(true, &tasks);
        for (i, (a, b)) in all.iter().zip(&portable).enumerate() {
            assert_eq!(
                bits(&a.state),
                bits(&b.state),
                "case {i}: dispatched against portable"
            );
            assert_eq!(a.stats, b.stats, "case {i}");
            for (x, y) in all_obs[i].0.iter().zip(&portable_obs[i].0) {
                assert_eq!(
                    (x.0.to_bits(), bits(&x.1)),
                    (y.0.to_bits(), bits(&y.1)),
                    "case {i}"
                );
            }
        }
        // Alone, or in a batch started elsewhere: the same bits.
        for start in 1..tasks.len() {
            let (part, _) = run(false, &tasks[start..]);
            for (k, end) in part.iter().enumerate() {
                assert_eq!(
                    bits(&end.state),
                    bits(&all[start + k].state),
                    "case {}",
                    start + k
                );
            }
        }
        for (i, (end, run)) in all.iter().zip(&runs).enumerate() {
            let (scalar, scales) = (&run.5, &run.6);
            // Positions against the lengths, velocities against the speeds
            // and rates of the run. Measured: at most 1.4e-12 of them (the
            // rounding of one run against the other's), against the 1e-8
            // the tolerance allows; the bound is a tenth of that.
            let speed = scales.length * scales.rate;
            let scale = [scales.length, scales.length, 1.0, speed, speed, scales.rate];
            for k in 0..N {
                let d = (end.state[k] - scalar.state[k]).abs();
                assert!(
                    d <= 1e-9 * (scale[k] + scalar.state[k].abs()),
                    "case {i} component {k}: {} against {} (scale {})",
                    end.state[k],
                    scalar.state[k],
                    scale[k]
                );
            }
            let (a, b) = (end.stats.accepted as f64, scalar.stats.accepted as f64);
            assert!(
                (a - b).abs() <= 0.02 * b + 1.0,
                "case {i}: {a} steps against {b}"
            );
        }
    }

    #[test]
    fn lane_rho_and_rate_is_the_scalar_one_bit_for_bit() {
        // States off the constraints (the projection must do its work),
        // robots of every kind, several gaits, and a held joint (scalar).
        let robots = [
            Robot::paper(2.1, 0.5).unwrap(),
            Robot::paper(0.48, 2.0).unwrap(),
            Robot::new(1.3, 0.4, 0.8, 1.9, Some(0.2), Some(2.0)).unwrap(),
        ];
        let models: Vec<FullModel> = robots.iter().map(FullModel::new).collect();
        let waveforms = [
            Waveform::Sinusoid {
                offset: 0.0,
                amplitude: 0.5,
                omega: 2.0,
                phase: 0.0,
            },
            Waveform::Sinusoid {
                offset: 0.2,
                amplitude: 1.4,
                omega: 0.7,
                phase: -0.3,
            },
            Waveform::Hold { phi: 0.4 },
        ];
        let mut samples = Vec::new();
        for k in 0..23 {
            let x = k as f64;
            samples.push(LaneSample {
                model: &models[k % models.len()],
                waveform: waveforms[(k / 2) % waveforms.len()],
                t: 0.37 * x,
                state: [
                    0.1 * x,
                    -0.2 * x,
                    (1.3 * x).sin() * 3.0,
                    (0.7 * x).cos(),
                    (0.9 * x).sin(),
                    0.3 - 0.05 * x,
                ],
            });
        }
        let dispatched = rho_and_rate_on_constraints(&samples);
        let portable = rho_and_rate_here(&samples);
        // A different batching: the samples one at a time.
        let alone: Vec<[f64; 3]> = samples
            .iter()
            .flat_map(|p| rho_and_rate_on_constraints(std::slice::from_ref(p)))
            .collect();
        for (k, p) in samples.iter().enumerate() {
            let joint = p.waveform.eval(p.t);
            let (rho, rho_dot) = p.model.rho_and_rate_on_constraints(&p.state, &joint);
            let want = [joint.phi.abs(), rho, rho_dot].map(f64::to_bits);
            assert_eq!(dispatched[k].map(f64::to_bits), want, "sample {k}");
            assert_eq!(portable[k].map(f64::to_bits), want, "sample {k}");
            assert_eq!(alone[k].map(f64::to_bits), want, "sample {k}");
        }
    }

    #[test]
    fn lane_sin_cos_is_the_scalar_one() {
        let xs = [
            0.0,
            -0.0,
            std::f64::consts::FRAC_PI_4,
            -std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_4 * (1.0 + f64::EPSILON),
            0.3,
            -2.9,
            17.0,
            1e5,
            2e5,
            f64::NAN,
            -1234.5678,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -1e5,
            -2e5,
        ];
        // And every quadrant, on both sides of each multiple of pi/4.
        let dense = (-4000..4000).map(|i| i as f64 * (std::f64::consts::FRAC_PI_4 / 97.0));
        let xs: Vec<f64> = xs.into_iter().chain(dense).collect();
        for chunk in xs.chunks(LANES) {
            let mut v = V::splat(0.1);
            v.0[..chunk.len()].copy_from_slice(chunk);
            let (s, c) = sin_cos_lanes::<Separate>(v);
            let (fs, fc) = sin_cos_lanes::<Fused>(v);
            for l in 0..LANES {
                let x = v.0[l];
                let (s0, c0) = sin_cos(x);
                assert_eq!(s.0[l].to_bits(), s0.to_bits(), "sin {x}");
                assert_eq!(c.0[l].to_bits(), c0.to_bits(), "cos {x}");
                // Fused: as accurate (against libm, within 2e-16 of 1, as the
                // separate kernel is), and the libm hand-over the same.
                if x.is_finite() {
                    let (s1, c1) = x.sin_cos();
                    assert!(
                        (fs.0[l] - s1).abs() <= 2.3e-16,
                        "fused sin {x}: {}",
                        fs.0[l] - s1
                    );
                    assert!(
                        (fc.0[l] - c1).abs() <= 2.3e-16,
                        "fused cos {x}: {}",
                        fc.0[l] - c1
                    );
                    assert!((s0 - s1).abs() <= 2.3e-16 && (c0 - c1).abs() <= 2.3e-16);
                } else {
                    assert!(fs.0[l].is_nan() && fc.0[l].is_nan(), "fused {x}");
                }
            }
        }
    }
}
