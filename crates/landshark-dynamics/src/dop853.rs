//! DOP853: the explicit Runge-Kutta method of order 8(5,3) of Dormand and
//! Prince with its 7th-order dense output, after Hairer, Norsett & Wanner,
//! *Solving Ordinary Differential Equations I* (2nd ed.), section II.10, and
//! Hairer's reference code `dop853.f`.
//!
//! Why by hand (the measurement is in `docs/design.md`): the maintained
//! crates either interpolate wrongly between steps (`differential-equations`
//! 0.7.0: dense-output error 1e-7 at rtol 1e-11, zero only at the step
//! midpoint) or give no step-level access to the interpolant
//! (`ode_solvers` 0.6: output only on a fixed grid, collected into a `Vec`).
//! The sweep needs events located on the interpolant, streaming output and
//! no allocation per trajectory; this stepper does exactly that on
//! fixed-size arrays.
//!
//! The tableau is the published one (stage order 1..16; stage 13 is the
//! derivative at the new point, stages 14-16 exist for the dense output).

// The coefficients are kept with the digits they are published with.
#![allow(clippy::excessive_precision, clippy::unreadable_literal)]

use crate::angles::SHIFT;

/// Nodes `c_i`.
pub(crate) const C: [f64; 16] = [
    0.0,
    0.526001519587677318785587544488E-01,
    0.789002279381515978178381316732E-01,
    0.118350341907227396726757197510E+00,
    0.281649658092772603273242802490E+00,
    0.333333333333333333333333333333E+00,
    0.25E+00,
    0.307692307692307692307692307692E+00,
    0.651282051282051282051282051282E+00,
    0.6E+00,
    0.857142857142857142857142857142E+00,
    1.0,
    1.0,
    0.1E+00,
    0.2E+00,
    0.777777777777777777777777777778E+00,
];

/// Stage coefficients `a_ij`, row `i` for stage `i + 1`; zeros are skipped
/// in the sums through the `A_NZ` index lists below.
pub(crate) const A: [[f64; 15]; 16] = {
    let mut a = [[0.0; 15]; 16];
    a[1][0] = 5.26001519587677318785587544488E-2;
    a[2][0] = 1.97250569845378994544595329183E-2;
    a[2][1] = 5.91751709536136983633785987549E-2;
    a[3][0] = 2.95875854768068491816892993775E-2;
    a[3][2] = 8.87627564304205475450678981324E-2;
    a[4][0] = 2.41365134159266685502369798665E-1;
    a[4][2] = -8.84549479328286085344864962717E-1;
    a[4][3] = 9.24834003261792003115737966543E-1;
    a[5][0] = 3.7037037037037037037037037037E-2;
    a[5][3] = 1.70828608729473871279604482173E-1;
    a[5][4] = 1.25467687566822425016691814123E-1;
    a[6][0] = 3.7109375E-2;
    a[6][3] = 1.70252211019544039314978060272E-1;
    a[6][4] = 6.02165389804559606850219397283E-2;
    a[6][5] = -1.7578125E-2;
    a[7][0] = 3.70920001185047927108779319836E-2;
    a[7][3] = 1.70383925712239993810214054705E-1;
    a[7][4] = 1.07262030446373284651809199168E-1;
    a[7][5] = -1.53194377486244017527936158236E-2;
    a[7][6] = 8.27378916381402288758473766002E-3;
    a[8][0] = 6.24110958716075717114429577812E-1;
    a[8][3] = -3.36089262944694129406857109825E0;
    a[8][4] = -8.68219346841726006818189891453E-1;
    a[8][5] = 2.75920996994467083049415600797E1;
    a[8][6] = 2.01540675504778934086186788979E1;
    a[8][7] = -4.34898841810699588477366255144E1;
    a[9][0] = 4.77662536438264365890433908527E-1;
    a[9][3] = -2.48811461997166764192642586468E0;
    a[9][4] = -5.90290826836842996371446475743E-1;
    a[9][5] = 2.12300514481811942347288949897E1;
    a[9][6] = 1.52792336328824235832596922938E1;
    a[9][7] = -3.32882109689848629194453265587E1;
    a[9][8] = -2.03312017085086261358222928593E-2;
    a[10][0] = -9.3714243008598732571704021658E-1;
    a[10][3] = 5.18637242884406370830023853209E0;
    a[10][4] = 1.09143734899672957818500254654E0;
    a[10][5] = -8.14978701074692612513997267357E0;
    a[10][6] = -1.85200656599969598641566180701E1;
    a[10][7] = 2.27394870993505042818970056734E1;
    a[10][8] = 2.49360555267965238987089396762E0;
    a[10][9] = -3.0467644718982195003823669022E0;
    a[11][0] = 2.27331014751653820792359768449E0;
    a[11][3] = -1.05344954667372501984066689879E1;
    a[11][4] = -2.00087205822486249909675718444E0;
    a[11][5] = -1.79589318631187989172765950534E1;
    a[11][6] = 2.79488845294199600508499808837E1;
    a[11][7] = -2.85899827713502369474065508674E0;
    a[11][8] = -8.87285693353062954433549289258E0;
    a[11][9] = 1.23605671757943030647266201528E1;
    a[11][10] = 6.43392746015763530355970484046E-1;
    // Row 12 (stage 13) is the FSAL derivative: no coefficients.
    a[13][0] = 5.61675022830479523392909219681E-2;
    a[13][6] = 2.53500210216624811088794765333E-1;
    a[13][7] = -2.46239037470802489917441475441E-1;
    a[13][8] = -1.24191423263816360469010140626E-1;
    a[13][9] = 1.5329179827876569731206322685E-1;
    a[13][10] = 8.20105229563468988491666602057E-3;
    a[13][11] = 7.56789766054569976138603589584E-3;
    a[13][12] = -8.298E-3;
    a[14][0] = 3.18346481635021405060768473261E-2;
    a[14][5] = 2.83009096723667755288322961402E-2;
    a[14][6] = 5.35419883074385676223797384372E-2;
    a[14][7] = -5.49237485713909884646569340306E-2;
    a[14][10] = -1.08347328697249322858509316994E-4;
    a[14][11] = 3.82571090835658412954920192323E-4;
    a[14][12] = -3.40465008687404560802977114492E-4;
    a[14][13] = 1.41312443674632500278074618366E-1;
    a[15][0] = -4.28896301583791923408573538692E-1;
    a[15][5] = -4.69762141536116384314449447206E0;
    a[15][6] = 7.68342119606259904184240953878E0;
    a[15][7] = 4.06898981839711007970213554331E0;
    a[15][8] = 3.56727187455281109270669543021E-1;
    a[15][12] = -1.39902416515901462129418009734E-3;
    a[15][13] = 2.9475147891527723389556272149E0;
    a[15][14] = -9.15095847217987001081870187138E0;
    a
};

/// 8th-order weights (stages 1..12).
pub(crate) const B: [f64; 12] = [
    5.42937341165687622380535766363E-2,
    0.0,
    0.0,
    0.0,
    0.0,
    4.45031289275240888144113950566E0,
    1.89151789931450038304281599044E0,
    -5.8012039600105847814672114227E0,
    3.1116436695781989440891606237E-1,
    -1.52160949662516078556178806805E-1,
    2.01365400804030348374776537501E-1,
    4.47106157277725905176885569043E-2,
];

/// 3rd-order estimator weights on stages 1, 9 and 12.
pub(crate) const BHH: [f64; 3] = [
    0.244094488188976377952755905512E+00,
    0.733846688281611857341361741547E+00,
    0.220588235294117647058823529412E-01,
];

/// 5th-order error estimator (stages 1..12).
pub(crate) const ER: [f64; 12] = [
    0.1312004499419488073250102996E-01,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753E+01,
    -0.4957589496572501915214079952E+00,
    0.1664377182454986536961530415E+01,
    -0.3503288487499736816886487290E+00,
    0.3341791187130174790297318841E+00,
    0.8192320648511571246570742613E-01,
    -0.2235530786388629525884427845E-01,
];

/// Dense-output coefficients `d_{4..7, j}` over stages 1..16.
pub(crate) const D: [[f64; 16]; 4] = [
    [
        -0.84289382761090128651353491142E+01,
        0.0,
        0.0,
        0.0,
        0.0,
        0.56671495351937776962531783590E+00,
        -0.30689499459498916912797304727E+01,
        0.23846676565120698287728149680E+01,
        0.21170345824450282767155149946E+01,
        -0.87139158377797299206789907490E+00,
        0.22404374302607882758541771650E+01,
        0.63157877876946881815570249290E+00,
        -0.88990336451333310820698117400E-01,
        0.18148505520854727256656404962E+02,
        -0.91946323924783554000451984436E+01,
        -0.44360363875948939664310572000E+01,
    ],
    [
        0.10427508642579134603413151009E+02,
        0.0,
        0.0,
        0.0,
        0.0,
        0.24228349177525818288430175319E+03,
        0.16520045171727028198505394887E+03,
        -0.37454675472269020279518312152E+03,
        -0.22113666853125306036270938578E+02,
        0.77334326684722638389603898808E+01,
        -0.30674084731089398182061213626E+02,
        -0.93321305264302278729567221706E+01,
        0.15697238121770843886131091075E+02,
        -0.31139403219565177677282850411E+02,
        -0.93529243588444783865713862664E+01,
        0.35816841486394083752465898540E+02,
    ],
    [
        0.19985053242002433820987653617E+02,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.38703730874935176555105901742E+03,
        -0.18917813819516756882830838328E+03,
        0.52780815920542364900561016686E+03,
        -0.11573902539959630126141871134E+02,
        0.68812326946963000169666922661E+01,
        -0.10006050966910838403183860980E+01,
        0.77771377980534432092869265740E+00,
        -0.27782057523535084065932004339E+01,
        -0.60196695231264120758267380846E+02,
        0.84320405506677161018159903784E+02,
        0.11992291136182789328035130030E+02,
    ],
    [
        -0.25693933462703749003312586129E+02,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.15418974869023643374053993627E+03,
        -0.23152937917604549567536039109E+03,
        0.35763911791061412378285349910E+03,
        0.93405324183624310003907691704E+02,
        -0.37458323136451633156875139351E+02,
        0.10409964950896230045147246184E+03,
        0.29840293426660503123344363579E+02,
        -0.43533456590011143754432175058E+02,
        0.96324553959188282948394950600E+02,
        -0.39177261675615439165231486172E+02,
        -0.14972683625798562581422125276E+03,
    ],
];

/// `base + h sum_{j < S} coeffs[j] k[j]`, skipping the tableau's zeros;
/// written as axpys over whole states so that it vectorises, with `S` a
/// constant so that unrolled calls fold the coefficients.
#[inline(always)]
fn combine_fixed<const N: usize, const S: usize>(
    base: &[f64; N],
    h: f64,
    coeffs: &[f64],
    k: &[[f64; N]; 16],
) -> [f64; N] {
    let mut acc = [0.0; N];
    for j in 0..S {
        let c = coeffs[j];
        if c != 0.0 {
            for i in 0..N {
                acc[i] += c * k[j][i];
            }
        }
    }
    std::array::from_fn(|i| base[i] + h * acc[i])
}

/// A right-hand side `f(t, y)` split into a part that depends on `t` only
/// (`aux`, e.g. a prescribed joint angle and its trigonometry) and the rest.
/// The stepper evaluates the time-only part of all stages of a step up
/// front. Any `Fn(f64, &[f64; N]) -> [f64; N]` is one, with `aux = t`.
pub trait Rhs<const N: usize> {
    /// What the right-hand side needs from `t` alone.
    type Aux: Copy;
    /// The time-only part at `t`.
    fn aux(&self, t: f64) -> Self::Aux;
    /// `f(t, y)` from the time-only part of `t`.
    fn eval(&self, aux: &Self::Aux, y: &[f64; N]) -> [f64; N];
    /// `f(t, y)`.
    #[inline]
    fn call(&self, t: f64, y: &[f64; N]) -> [f64; N] {
        self.eval(&self.aux(t), y)
    }
}

impl<const N: usize, F: Fn(f64, &[f64; N]) -> [f64; N]> Rhs<N> for F {
    type Aux = f64;
    #[inline]
    fn aux(&self, t: f64) -> f64 {
        t
    }
    #[inline]
    fn eval(&self, t: &f64, y: &[f64; N]) -> [f64; N] {
        self(*t, y)
    }
}

/// Why a step could not be taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepError {
    /// The step size fell below rounding of `t`.
    StepSizeTooSmall {
        /// Time reached.
        t: f64,
    },
    /// More than the allowed number of steps.
    TooManySteps {
        /// Time reached.
        t: f64,
    },
    /// The right-hand side produced a non-finite value.
    NonFinite {
        /// Time reached.
        t: f64,
    },
}

/// Result of one attempted step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Attempt {
    /// The step met the tolerance; the state advanced.
    Accepted,
    /// The step failed the tolerance and will be retried with a smaller step.
    Rejected,
}

/// The DOP853 stepper on `N`-dimensional states.
#[derive(Debug, Clone)]
pub struct Dop853<const N: usize> {
    rtol: f64,
    atol: [f64; N],
    t: f64,
    y: [f64; N],
    /// Derivative at `(t, y)` (first stage of the next step).
    f: [f64; N],
    h: f64,
    t_prev: f64,
    h_prev: f64,
    /// State at `t_prev` and the stages of the last accepted step: the
    /// dense output is built from them on first use, so a step whose
    /// interior nobody asks about costs no extra evaluations.
    y_prev: [f64; N],
    k: [[f64; N]; 16],
    dense_ready: bool,
    cont: [[f64; N]; 8],
    facold: f64,
    rejected_last: bool,
    steps: usize,
    max_steps: usize,
    /// Right-hand-side evaluations so far.
    pub evaluations: usize,
    /// Accepted steps so far.
    pub accepted: usize,
    /// Rejected steps so far.
    pub rejected: usize,
}

pub(crate) const SAFE: f64 = 0.9;
/// The new step is at least `FAC_MIN` and at most `FAC_MAX` times the old.
pub(crate) const FAC_MIN: f64 = 0.333;
pub(crate) const FAC_MAX: f64 = 6.0;
/// Exponent of the step-size rule (order 8).
pub(crate) const EXPO: f64 = 1.0 / 8.0;
pub(crate) const BETA: f64 = 0.04;

/// The error of a step of size `h` from the sums of squares of its
/// 5th-order (`err`) and 3rd-order (`err2`) estimates over `n` components,
/// as in Hairer's `dop853.f`. Shared by `Dop853::step` and the lanes, so
/// that a lane controls its steps as the scalar stepper does.
#[inline(always)]
pub(crate) fn scaled_error(err: f64, err2: f64, h: f64, n: usize) -> f64 {
    let deno = err + 0.01 * err2;
    let deno = if deno <= 0.0 { 1.0 } else { deno };
    h.abs() * err * (1.0 / (n as f64 * deno)).sqrt()
}

/// The step-size rule's factors: `fac11 = err^(EXPO - 0.2 BETA)` and
/// `fac11 / facold^BETA` (Hairer's names), from a short log2 and exp2
/// instead of two libm `pow`s, which took 6 % of a sweep. They only size
/// the next step, and within 2e-8 of `pow` they size it the same. They are
/// plain IEEE arithmetic without branches, so every CPU gives the same
/// bits and the lanes compute four at once (`lanes.rs`).
#[inline(always)]
pub(crate) fn step_factors(err: f64, facold: f64) -> (f64, f64) {
    // Below 1e-30 both factors are far under the floor `1 / FAC_MAX` that
    // the caller clamps them to, so clamping `err` first changes nothing
    // and keeps zero and subnormals away from the logarithm.
    let fac11 = exp2((EXPO - 0.2 * BETA) * log2(err.max(1e-30)));
    (fac11, fac11 * exp2(-BETA * log2(facold)))
}

/// 2^52: a float at or above it has no fraction bits.
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// `log2 x` for a normal positive finite `x`, to about 4e-8.
#[inline(always)]
fn log2(x: f64) -> f64 {
    let bits = x.to_bits();
    // The biased exponent as a float, by placing it in the mantissa of 2^52.
    let e = f64::from_bits((bits >> 52) | TWO_52.to_bits()) - (TWO_52 + 1023.0);
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 1f64.to_bits());
    // m in [sqrt 1/2, sqrt 2), chosen by selects rather than a branch.
    let big = m > std::f64::consts::SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let e = if big { e + 1.0 } else { e };
    // ln m = 2 atanh t, |t| <= 0.172: four terms leave 3e-8.
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let ln_m = 2.0 * t * ((1.0 + t2 * (1.0 / 3.0)) + (t2 * t2) * (1.0 / 5.0 + t2 * (1.0 / 7.0)));
    e + ln_m * std::f64::consts::LOG2_E
}

/// `2^y` for `|y| < 1000`, to about 1e-8.
#[inline(always)]
fn exp2(y: f64) -> f64 {
    // The rounding trick of `angles::SHIFT` rounds y to an integer k,
    // which `shifted` holds in its low bits.
    let shifted = y + SHIFT;
    let k = shifted - SHIFT;
    let f = (y - k) * std::f64::consts::LN_2;
    // exp f for |f| <= 0.347 by Taylor to degree 7 (error 5e-9), in
    // Estrin's form for a short chain.
    let f2 = f * f;
    let p = ((1.0 + f) + f2 * (1.0 / 2.0 + f * (1.0 / 6.0)))
        + (f2 * f2) * ((1.0 / 24.0 + f * (1.0 / 120.0)) + f2 * (1.0 / 720.0 + f * (1.0 / 5040.0)));
    // 2^k: k + 1023 shifted into the exponent field (the higher bits of
    // `shifted` fall off the top).
    p * f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52)
}

impl<const N: usize> Dop853<N> {
    /// A stepper positioned at `(t0, y0)` heading to `t_end`, with the
    /// initial step chosen as in Hairer's `HINIT`.
    pub fn new(
        f: &impl Rhs<N>,
        t0: f64,
        y0: [f64; N],
        t_end: f64,
        rtol: f64,
        atol: [f64; N],
        max_steps: usize,
    ) -> Self {
        let f0 = f.call(t0, &y0);
        let mut s = Self {
            rtol,
            atol,
            t: t0,
            y: y0,
            f: f0,
            h: 0.0,
            t_prev: t0,
            h_prev: 0.0,
            y_prev: y0,
            k: [[0.0; N]; 16],
            dense_ready: true,
            cont: [y0; 8],
            facold: 1e-4,
            rejected_last: false,
            steps: 0,
            max_steps,
            evaluations: 1,
            accepted: 0,
            rejected: 0,
        };
        s.h = s.initial_step(f, t_end);
        s
    }

    fn sk(&self, i: usize, y: f64) -> f64 {
        self.atol[i] + self.rtol * y.abs()
    }

    #[allow(clippy::needless_range_loop)]
    fn initial_step(&mut self, f: &impl Rhs<N>, t_end: f64) -> f64 {
        let span = t_end - self.t;
        let (mut dnf, mut dny) = (0.0, 0.0);
        for i in 0..N {
            let sk = self.sk(i, self.y[i]);
            dnf += (self.f[i] / sk).powi(2);
            dny += (self.y[i] / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(span.abs());
        let y1: [f64; N] = std::array::from_fn(|i| self.y[i] + h * self.f[i]);
        let f1 = f.call(self.t + h, &y1);
        self.evaluations += 1;
        let mut der2 = 0.0;
        for i in 0..N {
            let sk = self.sk(i, self.y[i]);
            der2 += ((f1[i] - self.f[i]) / sk).powi(2);
        }
        der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(EXPO)
        };
        (100.0 * h).min(h1).min(span.abs())
    }

    /// The step size the next attempt will take and the derivative at the
    /// current point (what [`crate::lanes`] starts a lane from).
    pub(crate) fn next_step(&self) -> (f64, [f64; N]) {
        (self.h, self.f)
    }

    /// The current time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// The current state.
    pub fn y(&self) -> &[f64; N] {
        &self.y
    }

    /// The time at the start of the last accepted step.
    pub fn t_prev(&self) -> f64 {
        self.t_prev
    }

    /// Attempts one step towards `t_end`, landing on it exactly when close.
    #[allow(clippy::needless_range_loop)]
    pub fn step<R: Rhs<N>>(&mut self, f: &R, t_end: f64) -> Result<Attempt, StepError> {
        if self.steps >= self.max_steps {
            return Err(StepError::TooManySteps { t: self.t });
        }
        if 0.1 * self.h.abs() <= self.t.abs() * f64::EPSILON {
            return Err(StepError::StepSizeTooSmall { t: self.t });
        }
        let mut h = self.h;
        let mut last = false;
        if self.t + 1.01 * h >= t_end {
            h = t_end - self.t;
            last = true;
        }
        self.steps += 1;
        let (t, y) = (self.t, &self.y);
        // Stages are written in place: they are the dense output's input,
        // valid until the next call to `step`.
        let k = &mut self.k;
        k[0] = self.f;
        // Stages unrolled with constant indices, so that the tableau's
        // coefficients are folded in and its zeros drop out. The time-only
        // part of each stage does not depend on the previous stages, so the
        // processor overlaps it with them.
        macro_rules! stage {
            ($($s:literal),*) => {$(
                let aux = f.aux(t + C[$s] * h);
                let ys = combine_fixed::<N, $s>(y, h, &A[$s], k);
                k[$s] = f.eval(&aux, &ys);
            )*};
        }
        stage!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10);
        let aux_last = f.aux(t + h);
        let ys = combine_fixed::<N, 11>(y, h, &A[11], k);
        k[11] = f.eval(&aux_last, &ys);
        self.evaluations += 11;
        // 8th-order solution and the two error estimates.
        let incr = combine_fixed::<N, 12>(&[0.0; N], 1.0, &B, k);
        let e5 = combine_fixed::<N, 12>(&[0.0; N], 1.0, &ER, k);
        let y_new: [f64; N] = std::array::from_fn(|i| y[i] + h * incr[i]);
        let (mut err, mut err2) = (0.0, 0.0);
        for i in 0..N {
            let sk = self.atol[i] + self.rtol * y[i].abs().max(y_new[i].abs());
            let e3 = incr[i] - BHH[0] * k[0][i] - BHH[1] * k[8][i] - BHH[2] * k[11][i];
            err2 += (e3 / sk) * (e3 / sk);
            err += (e5[i] / sk) * (e5[i] / sk);
        }
        if !(err.is_finite() && err2.is_finite()) {
            // A blown-up stage: retry with a much smaller step.
            self.h = h * 0.1;
            self.rejected += 1;
            self.rejected_last = true;
            return if self.h.abs() <= self.t.abs() * f64::EPSILON * 10.0 {
                Err(StepError::NonFinite { t: self.t })
            } else {
                Ok(Attempt::Rejected)
            };
        }
        let err = scaled_error(err, err2, h, N);
        let (fac11, ratio) = step_factors(err, self.facold);
        let fac = (1.0 / FAC_MAX).max((1.0 / FAC_MIN).min(ratio / SAFE));
        let mut h_new = h / fac;
        if err <= 1.0 {
            self.facold = err.max(1e-4);
            // Stage 12 sits at t + h, like the new point.
            let f_new = f.eval(&aux_last, &y_new);
            self.evaluations += 1;
            if !f_new.iter().fold(0.0, |a, v| a + v).is_finite() {
                return Err(StepError::NonFinite { t: t + h });
            }
            k[12] = f_new;
            self.dense_ready = false;
            self.t_prev = t;
            self.h_prev = h;
            self.y_prev = self.y;
            self.y = y_new;
            self.f = f_new;
            self.t = if last { t_end } else { t + h };
            if self.rejected_last {
                h_new = h_new.abs().min(h.abs());
            }
            self.rejected_last = false;
            self.h = h_new;
            self.accepted += 1;
            Ok(Attempt::Accepted)
        } else {
            self.h = h / (1.0 / FAC_MIN).min(fac11 / SAFE);
            self.rejected_last = true;
            self.rejected += 1;
            Ok(Attempt::Rejected)
        }
    }

    #[allow(clippy::needless_range_loop)]
    fn prepare_dense(&mut self, f: &impl Rhs<N>) {
        let (t, y, h, y_new) = (self.t_prev, self.y_prev, self.h_prev, self.y);
        let k = &mut self.k;
        for s in 13..16 {
            // A[s] is zero beyond stage s.
            let ys = combine_fixed::<N, 15>(&y, h, &A[s], k);
            k[s] = f.call(t + C[s] * h, &ys);
        }
        self.evaluations += 3;
        let k = &self.k;
        for i in 0..N {
            let ydiff = y_new[i] - y[i];
            let bspl = h * k[0][i] - ydiff;
            self.cont[0][i] = y[i];
            self.cont[1][i] = ydiff;
            self.cont[2][i] = bspl;
            self.cont[3][i] = ydiff - h * k[12][i] - bspl;
        }
        for (r, d) in D.iter().enumerate() {
            self.cont[4 + r] = combine_fixed::<N, 16>(&[0.0; N], h, d, k);
        }
    }

    /// The dense output on the last accepted step `[t_prev, t]`; `f` is the
    /// right-hand side the step was taken with (three more evaluations the
    /// first time a step is interpolated). Valid until the next `step`.
    #[inline]
    pub fn dense(&mut self, f: &impl Rhs<N>, t: f64) -> [f64; N] {
        if !self.dense_ready {
            self.prepare_dense(f);
            self.dense_ready = true;
        }
        let s = crate::integrate::step_fraction(t, self.t_prev, self.h_prev);
        let s1 = 1.0 - s;
        let c = &self.cont;
        std::array::from_fn(|i| {
            let conpar = c[4][i] + s * (c[5][i] + s1 * (c[6][i] + s * c[7][i]));
            c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * conpar)))
        })
    }

    /// The cubic Hermite interpolant on the last accepted step `[t_prev, t]`
    /// (`crate::integrate::Dense::hermite_at`): the step's end states and
    /// derivatives (`k[0]` and the FSAL `k[12]`), no evaluation.
    #[inline]
    pub fn hermite(&self, t: f64) -> [f64; N] {
        let s = crate::integrate::step_fraction(t, self.t_prev, self.h_prev);
        crate::integrate::hermite(
            s,
            self.h_prev,
            (&self.y_prev, &self.k[0]),
            (&self.y, &self.k[12]),
        )
    }
}

/// Integrates to `t1`, collecting dense output at the quarter points of
/// every step.
#[cfg(test)]
fn solve<const N: usize>(
    f: impl Fn(f64, &[f64; N]) -> [f64; N],
    t0: f64,
    y0: [f64; N],
    t1: f64,
    rtol: f64,
) -> (Dop853<N>, Vec<(f64, [f64; N])>) {
    let mut m = Dop853::new(&f, t0, y0, t1, rtol, [rtol; N], 1_000_000);
    let mut dense = Vec::new();
    while m.t() < t1 {
        if m.step(&f, t1).unwrap() == Attempt::Accepted {
            for q in 1..4 {
                let tq = m.t_prev() + (m.t() - m.t_prev()) * q as f64 / 4.0;
                dense.push((tq, m.dense(&f, tq)));
            }
        }
    }
    (m, dense)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_factor_matches_pow() {
        let mut worst = 0.0f64;
        for i in 0..=600 {
            let err = 10f64.powf(-30.0 + 0.1 * i as f64);
            for j in 0..=40 {
                let facold = 10f64.powf(-4.0 + 0.1 * j as f64);
                let fac11 = err.powf(EXPO - 0.2 * BETA);
                let (f, r) = step_factors(err, facold);
                worst = worst.max((f / fac11 - 1.0).abs());
                worst = worst.max((r / (fac11 / facold.powf(BETA)) - 1.0).abs());
            }
        }
        assert!(worst < 2e-8, "step_factors off pow by {worst:e}");
        // Zero and subnormal errors give a factor below the rule's floor.
        for err in [0.0, 1e-320, 1e-200] {
            let (f, r) = step_factors(err, 1e-4);
            assert!(f.max(r) < 1e-2 * SAFE / FAC_MAX);
        }
    }

    #[test]
    fn honours_the_tightest_accepted_tolerance() {
        // y1'' = -y1 and y3' = t - y3, exact solution known: the global
        // error at t = 10 stays within 2 rtol over the whole accepted range.
        let f = |t: f64, y: &[f64; 3]| [y[1], -y[0], t - y[2]];
        let (lo, hi) = crate::integrate::RTOL_RANGE;
        for rtol in [hi, 1e-8, 1e-12, lo] {
            let mut m = Dop853::new(&f, 0.0, [0.0, 1.0, 1.0], 10.0, rtol, [rtol; 3], 1_000_000);
            while m.t() < 10.0 {
                m.step(&f, 10.0).unwrap();
            }
            let t: f64 = 10.0;
            let exact = [t.sin(), t.cos(), t - 1.0 + 2.0 * (-t).exp()];
            let err = (0..3)
                .map(|i| (m.y()[i] - exact[i]).abs())
                .fold(0.0, f64::max);
            assert!(err <= 2.0 * rtol, "rtol {rtol:e}: error {err:e}");
        }
    }

    fn exact(t: f64) -> [f64; 2] {
        [t.sin(), t - 1.0 + 2.0 * (-t).exp()]
    }

    fn rhs(t: f64, y: &[f64; 2]) -> [f64; 2] {
        [t.cos(), -y[1] + t]
    }

    #[test]
    fn step_ends_and_dense_output_meet_the_tolerance() {
        for rtol in [1e-6, 1e-9, 1e-12] {
            let (m, dense) = solve(rhs, 0.0, [0.0, 1.0], 10.0, rtol);
            assert_eq!(m.t(), 10.0);
            let e = exact(10.0);
            assert!((m.y()[0] - e[0]).abs() < 50.0 * rtol, "rtol {rtol}");
            assert!((m.y()[1] - e[1]).abs() < 50.0 * rtol * 10.0);
            for (t, y) in dense {
                let e = exact(t);
                assert!(
                    (y[0] - e[0]).abs() < 100.0 * rtol,
                    "dense at {t}: {}",
                    y[0] - e[0]
                );
                assert!((y[1] - e[1]).abs() < 100.0 * rtol * 10.0);
            }
        }
    }

    #[test]
    fn dense_output_interpolates_step_ends() {
        let (mut m, _) = solve(rhs, 0.0, [0.0, 1.0], 3.0, 1e-10);
        let a = m.dense(&rhs, m.t());
        for i in 0..2 {
            assert!((a[i] - m.y()[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn hermite_reads_are_third_order_and_exact_at_the_ends() {
        // One step of the harmonic oscillator from t = 0: the cubic
        // Hermite read at the middle is off by ~h^4 (ratio 16 for halved
        // steps), and at the ends it is the step's states (to rounding).
        let f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
        let err_with = |h: f64| {
            let mut m = Dop853::new(&f, 0.0, [1.0, 0.0], h, 1.0, [1.0; 2], 10);
            m.h = h;
            assert_eq!(m.step(&f, h).unwrap(), Attempt::Accepted);
            assert_eq!(m.hermite(0.0), [1.0, 0.0]);
            let end = m.hermite(h);
            assert!((0..2).all(|i| (end[i] - m.y()[i]).abs() <= 1e-16));
            (m.hermite(h / 2.0)[0] - (h / 2.0).cos()).abs()
        };
        let (e1, e2) = (err_with(0.4), err_with(0.2));
        let order = (e1 / e2).log2();
        assert!((3.7..4.3).contains(&order), "observed {order}");
    }

    #[test]
    fn eighth_order_convergence_on_fixed_steps() {
        // Harmonic oscillator; error ratio for halved steps ~ 2^8.
        let f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
        let err_with = |n: usize| {
            let h = 2.0 / n as f64;
            let mut m = Dop853::new(&f, 0.0, [1.0, 0.0], 2.0, 1.0, [1.0; 2], 10_000);
            for _ in 0..n {
                m.h = h;
                let target = m.t() + h;
                // A huge tolerance accepts every step; land exactly.
                assert_eq!(m.step(&f, target).unwrap(), Attempt::Accepted);
            }
            (m.y()[0] - 2f64.cos()).abs()
        };
        let (e1, e2) = (err_with(4), err_with(8));
        let order = (e1 / e2).log2();
        assert!(order > 7.5, "observed order {order}");
    }
}
