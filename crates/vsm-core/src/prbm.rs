//! Howell's pseudo-rigid-body model (PRBM) of an end-loaded cantilever: the load ratio n, the
//! characteristic radius factor γ(n), the stiffness coefficient K_Θ(n) and the validity limit Θmax(n).
//!
//! Sources: γ(n) is the piecewise fit of Howell & Midha 1995 (J. Mech. Des. 117), K_Θ(n) the fit of
//! Howell, Midha & Norton 1996 (J. Mech. Des. 118:126), Θmax(n) the published 64.3° at n = 0 (Howell
//! 2001, Table 5.1) and values recomputed here from the elastica elsewhere (this project's, not
//! Howell's printed table).
//!
//! Sign convention (Howell 2001, §5): with u the undeformed beam axis (base → tip) and u⊥ = u
//! rotated by +90°, F_a = F·u and F_t = F·u⊥; n = −F_a/|F_t| (n > 0 ⇔ compression), and the beam
//! deflects to the side sign(F_t).

/// Lower end of the fits' range of n (exclusive).
pub(crate) const N_MIN: f64 = -5.0;
/// Upper end of the fits' range of n (inclusive).
pub(crate) const N_MAX: f64 = 10.0;

/// The boundary between the linear and quadratic pieces of γ(n) (docs/prbm.md §1.2: +0.5, not −0.5).
const GAMMA_BREAK_HI: f64 = 0.5;
/// The boundary between the two linear pieces of γ(n).
const GAMMA_BREAK_LO: f64 = -1.8316;

/// Howell's load ratio from a tip force `(fx, fy)` and the undeformed beam axis angle `axis` \[rad\]:
/// returns `(n, side)` with n = −F_a/|F_t| and side = ±1.0 the deflection side (sign of F_t; +1 for a
/// purely axial force). A purely axial force gives n = ±∞.
#[must_use]
pub fn howell_load_ratio(fx: f64, fy: f64, axis: f64) -> (f64, f64) {
    let (s, c) = axis.sin_cos();
    let f_a = fx * c + fy * s;
    let f_t = -fx * s + fy * c;
    let side = if f_t < 0.0 { -1.0 } else { 1.0 };
    (-f_a / f_t.abs(), side)
}

/// Characteristic radius factor γ(n) (Howell & Midha 1995). Outside the fit's range −5 < n ≤ 10 the
/// end value is held (check [`n_in_fit_range`]). Dimensionless.
#[must_use]
pub fn gamma(n: f64) -> f64 {
    let n = n.clamp(N_MIN, N_MAX);
    if n > GAMMA_BREAK_HI {
        0.841_655 - 0.006_780_7 * n + 0.000_438 * n * n
    } else if n > GAMMA_BREAK_LO {
        0.852_144 - 0.018_286_7 * n
    } else {
        0.912_364 + 0.014_592_8 * n
    }
}

/// dγ/dn of [`gamma`] (zero outside the fit's range; the jump at n = 0.5 is not a derivative).
#[must_use]
pub fn gamma_slope(n: f64) -> f64 {
    if !(N_MIN..=N_MAX).contains(&n) {
        0.0
    } else if n > GAMMA_BREAK_HI {
        -0.006_780_7 + 2.0 * 0.000_438 * n
    } else if n > GAMMA_BREAK_LO {
        -0.018_286_7
    } else {
        0.014_592_8
    }
}

/// Stiffness coefficient K_Θ(n) (Howell, Midha & Norton 1996); end value held outside −5 < n ≤ 10.
/// Dimensionless.
#[must_use]
pub fn k_theta(n: f64) -> f64 {
    let n = n.clamp(N_MIN, N_MAX);
    if n > -1.0 {
        2.654_855
            + n * (-0.050_989_6 + n * (0.012_674_9 + n * (-0.001_420_39 + n * 0.000_058_452_5)))
    } else if n > -2.5 {
        1.967_647
            + n * (-2.616_021
                + n * (-3.738_166 + n * (-2.649_437 + n * (-0.891_906 + n * -0.113_063))))
    } else {
        3.024_112 + n * (0.121_290 + n * 0.003_169)
    }
}

/// dK_Θ/dn of [`k_theta`] (zero outside the fit's range).
#[must_use]
pub fn k_theta_slope(n: f64) -> f64 {
    if !(N_MIN..=N_MAX).contains(&n) {
        0.0
    } else if n > -1.0 {
        -0.050_989_6
            + n * (2.0 * 0.012_674_9 + n * (3.0 * -0.001_420_39 + n * 4.0 * 0.000_058_452_5))
    } else if n > -2.5 {
        -2.616_021
            + n * (2.0 * -3.738_166
                + n * (3.0 * -2.649_437 + n * (4.0 * -0.891_906 + n * 5.0 * -0.113_063)))
    } else {
        0.121_290 + 2.0 * 0.003_169 * n
    }
}

/// `true` when n lies in the fits' range −5 < n ≤ 10.
#[must_use]
pub fn n_in_fit_range(n: f64) -> bool {
    n > N_MIN && n <= N_MAX
}

/// Θmax(n) knots: (n, Θmax in degrees); docs/prbm.md §1.5 "usable Θmax(n)" (n = 0 published, the rest ours).
const THETA_MAX_DEG: [(f64, f64); 17] = [
    (-5.0, 9.7),
    (-4.0, 12.2),
    (-3.0, 16.1),
    (-2.0, 23.3),
    (-1.5, 28.7),
    (-1.0, 36.3),
    (-0.5, 47.9),
    (0.0, 64.3),
    (0.5, 81.8),
    (1.0, 95.0),
    (1.5, 103.5),
    (2.0, 109.1),
    (3.0, 115.6),
    (4.0, 119.2),
    (5.0, 121.4),
    (7.5, 124.5),
    (10.0, 126.1),
];

/// The PRBM's validity limit Θmax(n) \[rad\]: linear interpolation in n of docs/prbm.md §1.5, end values held.
#[must_use]
pub fn theta_max(n: f64) -> f64 {
    let n = if n.is_nan() {
        0.0
    } else {
        n.clamp(N_MIN, N_MAX)
    };
    let mut prev = (N_MIN, 9.7);
    for &(nk, tk) in &THETA_MAX_DEG {
        if n <= nk {
            let (n0, t0) = prev;
            let w = if nk > n0 { (n - n0) / (nk - n0) } else { 0.0 };
            return (t0 + w * (tk - t0)).to_radians();
        }
        prev = (nk, tk);
    }
    126.1_f64.to_radians()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn transverse_force_gives_n_zero_and_compression_positive() {
        // docs/prbm.md §1.1: purely transverse → n = 0; a component towards the base → n > 0.
        let (n, side) = howell_load_ratio(0.0, 1.0, 0.0);
        assert_eq!(n, 0.0);
        assert_eq!(side, 1.0);
        let (n, _) = howell_load_ratio(-1.0, 1.0, 0.0);
        assert!(
            (n - 1.0).abs() < 1e-15,
            "compression must be n > 0, got {n}"
        );
        let (n, _) = howell_load_ratio(1.0, 1.0, 0.0);
        assert!((n + 1.0).abs() < 1e-15, "tension must be n < 0, got {n}");
        // Rotated axis and a force to the other side.
        let axis = 0.7_f64;
        let (s, c) = axis.sin_cos();
        let (fx, fy) = (-c * 2.0 + s * 1.0, -s * 2.0 - c * 1.0); // F_a = -2, F_t = -1
        let (n, side) = howell_load_ratio(fx, fy, axis);
        assert!((n - 2.0).abs() < 1e-12);
        assert_eq!(side, -1.0);
    }

    #[test]
    fn fits_match_published_values() {
        assert!((gamma(0.0) - 0.852_144).abs() < 1e-12);
        assert!((gamma(0.5) - 0.843_000_65).abs() < 1e-6);
        assert!((gamma(1.0) - 0.835_312).abs() < 1e-5);
        assert!((gamma(-1.8316) - 0.885_638).abs() < 1e-5);
        assert!((k_theta(0.0) - 2.654_855).abs() < 1e-12);
        assert!((k_theta(10.0) - 2.5766).abs() < 1e-3);
        assert!((k_theta(-5.0 + 1e-12) - 2.4969).abs() < 1e-3);
        assert!((theta_max(0.0).to_degrees() - 64.3).abs() < 1e-12);
        assert!((theta_max(0.25).to_degrees() - 73.05).abs() < 1e-9);
        assert!((theta_max(100.0).to_degrees() - 126.1).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn slopes_match_central_differences(n in -4.99..9.99f64) {
            let h = 1e-6;
            for brk in [-2.5, -1.8316, -1.0, 0.5] {
                prop_assume!((n - brk).abs() > 2.0 * h);
            }
            let fd_g = (gamma(n + h) - gamma(n - h)) / (2.0 * h);
            let fd_k = (k_theta(n + h) - k_theta(n - h)) / (2.0 * h);
            prop_assert!((gamma_slope(n) - fd_g).abs() < 1e-7);
            prop_assert!((k_theta_slope(n) - fd_k).abs() < 1e-6);
        }

        #[test]
        fn arbitrary_input_never_panics(n in any::<f64>(), a in any::<f64>(), b in any::<f64>()) {
            let _ = (gamma(n), k_theta(n), theta_max(n), gamma_slope(n), k_theta_slope(n));
            let _ = howell_load_ratio(n, a, b);
        }
    }
}
