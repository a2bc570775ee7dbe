//! Trigonometry of the joint angle, computed once per evaluation.
//!
//! Every quantity of the model depends on `phi` through `sin phi`,
//! `cos phi`, `sin 2phi` and `cos 2phi`, and on the heading through the link
//! headings `alpha = theta - phi`, `beta = theta + phi`. One `sin_cos` of
//! `phi` and one of `theta` give them all by the addition formulas, instead
//! of five calls per right-hand side.

// The reduction and kernel constants of [`sin_cos`], shared with its
// batched twin in `lanes`; they keep the digits fdlibm publishes them with.
#[allow(clippy::excessive_precision)]
pub(crate) const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0; // 0x3FF921FB_54400000
#[allow(clippy::excessive_precision)]
pub(crate) const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
#[allow(clippy::excessive_precision)]
pub(crate) const SIN_KERNEL: [f64; 6] = [
    -1.666_666_666_666_663_243_48e-1,
    8.333_333_333_322_489_461_24e-3,
    -1.984_126_982_985_794_931_34e-4,
    2.755_731_370_707_006_767_89e-6,
    -2.505_076_025_340_686_341_95e-8,
    1.589_690_995_211_550_102_21e-10,
];
#[allow(clippy::excessive_precision)]
pub(crate) const COS_KERNEL: [f64; 6] = [
    4.166_666_666_666_660_190_37e-2,
    -1.388_888_888_887_410_957_49e-3,
    2.480_158_728_947_672_941_78e-5,
    -2.755_731_435_139_066_330_35e-7,
    2.087_572_321_298_174_827_90e-9,
    -1.135_964_755_778_819_482_65e-11,
];
/// Round to nearest by adding and subtracting 1.5 * 2^52.
pub(crate) const SHIFT: f64 = 6_755_399_441_055_744.0;

/// Where [`sin_cos`] hands over to libm: NaN, and `|x|` beyond the range
/// its reduction is exact for.
#[inline(always)]
pub(crate) fn hands_to_libm(x: f64) -> bool {
    x.is_nan() || x.abs() > 1e5
}

/// `(sin x, cos x)`, about twice as fast as `f64::sin_cos` (libm) and
/// within 2e-16 absolute of it for `|x| <= 1e5` (tested on a million
/// arguments); larger or non-finite arguments go to libm.
///
/// Cody-Waite reduction by pi/2 with a 33-bit leading part (exact for
/// `|k| < 2^20`), then the minimax kernels of fdlibm's `__kernel_sin` and
/// `__kernel_cos` on `[-pi/4, pi/4]`. Three calls per right-hand side make
/// libm's sincos the largest single cost of a trajectory (see
/// docs/BENCHMARKS.md), which is why this exists.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    const S: [f64; 6] = SIN_KERNEL;
    const C: [f64; 6] = COS_KERNEL;
    // The kernels, in Estrin's scheme: a shorter dependency chain than Horner.
    let kernels = |r: f64| {
        let z = r * r;
        let z2 = z * z;
        let z4 = z2 * z2;
        let sp = (S[0] + z * S[1]) + z2 * (S[2] + z * S[3]) + z4 * (S[4] + z * S[5]);
        let cp = (C[0] + z * C[1]) + z2 * (C[2] + z * C[3]) + z4 * (C[4] + z * C[5]);
        (r + r * z * sp, 1.0 - 0.5 * z + z2 * cp)
    };
    // Most angles here (phi, headings) need no reduction at all.
    if x.abs() <= std::f64::consts::FRAC_PI_4 {
        return kernels(x);
    }
    if hands_to_libm(x) {
        return x.sin_cos();
    }
    // Round to nearest by the 1.5 * 2^52 trick: f64::round is a libm call
    // on baseline x86-64, and this is exact for |x * 2/pi| < 2^51.
    let k = (x * FRAC_2_PI + SHIFT) - SHIFT;
    let r = (x - k * PIO2_1) - k * PIO2_1T;
    let (sin, cos) = kernels(r);
    match (k as i64) & 3 {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

/// `sin`/`cos` of `phi` and `2 phi`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhiTrig {
    /// `sin phi`.
    pub s: f64,
    /// `cos phi`.
    pub c: f64,
    /// `sin 2phi`.
    pub s2: f64,
    /// `cos 2phi`.
    pub c2: f64,
}

impl PhiTrig {
    /// The four values at `phi`.
    #[inline(always)]
    pub fn new(phi: f64) -> Self {
        let (s, c) = sin_cos(phi);
        Self {
            s,
            c,
            s2: 2.0 * s * c,
            c2: (c - s) * (c + s),
        }
    }

    /// `(sin, cos)` of `alpha = theta - phi` and of `beta = theta + phi`,
    /// given `(sin theta, cos theta)`.
    #[inline]
    pub fn link_headings(&self, (st, ct): (f64, f64)) -> ((f64, f64), (f64, f64)) {
        (
            (st * self.c - ct * self.s, ct * self.c + st * self.s),
            (st * self.c + ct * self.s, ct * self.c - st * self.s),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_sin_cos_matches_libm() {
        let mut state = 0x9E3779B97F4A7C15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut worst = 0.0f64;
        for i in 0..1_000_000 {
            // Small, moderate and large arguments, and near multiples of pi/2.
            let x = match i % 4 {
                0 => (next() - 0.5) * 8.0,
                1 => (next() - 0.5) * 2e3,
                2 => (next() - 0.5) * 2e5,
                _ => (next() * 1e4).round() * std::f64::consts::FRAC_PI_2 + (next() - 0.5) * 1e-6,
            };
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        eprintln!("fast sin_cos: worst absolute difference from libm {worst:e}");
        assert!(worst <= 2.5e-16, "worst absolute difference {worst:e}");
        assert!(sin_cos(f64::NAN).0.is_nan());
        assert_eq!(sin_cos(1e300), 1e300f64.sin_cos());
    }

    #[test]
    fn identities() {
        for &(phi, theta) in &[(0.3, -1.2), (-1.4, 2.9), (0.0, 0.0), (1.5, 0.7)] {
            let a = PhiTrig::new(phi);
            assert!((a.s2 - (2.0 * phi).sin()).abs() < 1e-15);
            assert!((a.c2 - (2.0 * phi).cos()).abs() < 1e-15);
            let ((sa, ca), (sb, cb)) = a.link_headings(f64::sin_cos(theta));
            assert!(
                (sa - (theta - phi).sin()).abs() < 1e-15
                    && (ca - (theta - phi).cos()).abs() < 1e-15
            );
            assert!(
                (sb - (theta + phi).sin()).abs() < 1e-15
                    && (cb - (theta + phi).cos()).abs() < 1e-15
            );
        }
    }
}
