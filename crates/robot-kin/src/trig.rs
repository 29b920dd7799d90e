//! Four sines and cosines at once, for the kinematics hot path.
//!
//! fdlibm's kernels (`__kernel_sin`, `__kernel_cos`, Sun Microsystems 1993, the polynomials of
//! glibc, musl and Rust's `libm`) after a three-part Cody–Waite reduction by π/2, written lane-wise
//! over `[f64; 4]` so the compiler can vectorise it. Accurate to about one ulp for |x| < 2¹⁹·π/2;
//! anything larger or non-finite takes `f64::sin_cos` instead, so the result is always as good as
//! the standard library's.

// The constants are fdlibm's, digit for digit, as published.
#![allow(clippy::excessive_precision)]

// π/2 split in three parts of 33 bits (fdlibm `__ieee754_rem_pio2`): n·PIO2_1 and n·PIO2_2 are
// exact for |n| < 2²⁰.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
const LIMIT: f64 = 823_549.6; // 2¹⁹ · π/2
const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// (sin xᵢ, cos xᵢ) for four angles.
#[inline(always)]
pub(crate) fn sin_cos4(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    if !x.iter().all(|v| v.abs() < LIMIT) {
        // Also catches NaN (the comparison is false).
        let mut s = [0.0; 4];
        let mut c = [0.0; 4];
        for i in 0..4 {
            (s[i], c[i]) = x[i].sin_cos();
        }
        return (s, c);
    }
    let mut s = [0.0; 4];
    let mut c = [0.0; 4];
    for i in 0..4 {
        // Round to nearest by the 1.5·2⁵² trick (no SSE4.1 `round` needed); the quadrant is in the
        // low mantissa bits of the sum.
        let t = x[i] * INV_PIO2 + MAGIC;
        let n = t - MAGIC;
        // r = x − n π/2 in three exact-product steps, plus the tail of the last.
        let r = ((x[i] - n * PIO2_1) - n * PIO2_2) - n * PIO2_3 - n * PIO2_3T;
        let z = r * r;
        // __kernel_sin(r, 0): r + r³ (S1 + z (S2 + …)).
        let ps = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
        let sin_r = r + r * z * (S1 + z * ps);
        // __kernel_cos(r, 0): 1 − z/2 + z² (C1 + z (C2 + …)), with fdlibm's compensated 1 − z/2.
        let pc = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
        let hz = 0.5 * z;
        let w = 1.0 - hz;
        let cos_r = w + (((1.0 - w) - hz) + z * pc);
        // Quadrant n mod 4, branch-free so the lanes stay vectorisable.
        let q = t.to_bits() & 3;
        let swap = q & 1 == 1;
        let (a, b) = if swap { (cos_r, sin_r) } else { (sin_r, cos_r) };
        let sv = if q & 2 == 2 { -a } else { a };
        let cv = if (q + 1) & 2 == 2 { -b } else { b };
        s[i] = sv;
        c[i] = cv;
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn check(x: f64) {
        let (s, c) = sin_cos4([x, -x, 0.5 * x, x + 1.0]);
        for (i, v) in [x, -x, 0.5 * x, x + 1.0].iter().enumerate() {
            let (es, ec) = v.sin_cos();
            assert!((s[i] - es).abs() <= 4.5e-16, "sin({v}) = {} vs {es}", s[i]);
            assert!((c[i] - ec).abs() <= 4.5e-16, "cos({v}) = {} vs {ec}", c[i]);
        }
    }

    #[test]
    fn matches_std_at_quadrant_boundaries_and_special_values() {
        for k in -40..=40 {
            let b = k as f64 * std::f64::consts::FRAC_PI_2;
            for d in [0.0, 1e-300, 1e-17, -1e-12, 1e-6, 0.3, -0.7] {
                check(b + d);
            }
        }
        for x in [0.0, -0.0, 1e5, -3e5, 8e5, 9e5, 1e300, f64::MIN_POSITIVE] {
            check(x);
        }
        let (s, c) = sin_cos4([f64::NAN, f64::INFINITY, 0.0, 1.0]);
        assert!(s[0].is_nan() && c[1].is_nan() && s[2] == 0.0 && c[2] == 1.0);
    }

    proptest! {
        #[test]
        fn matches_std_sin_cos(x in -1.0e4f64..1.0e4) {
            check(x);
        }

        #[test]
        fn matches_std_on_small_angles(x in -10.0f64..10.0) {
            check(x);
        }
    }
}
