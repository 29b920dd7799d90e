//! The minimum-jerk profile (Flash & Hogan 1985), the timing of point-to-point movements.

/// The minimum-jerk progress s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ at normalised time τ and its derivatives
/// (ds/dτ, d²s/dτ²). τ is clamped to [0, 1] (NaN counts as the end, 1), so s goes from 0 to 1 with
/// zero speed and acceleration at both ends. For a movement from x₀ to x₁ of duration T:
/// x = x₀ + (x₁ − x₀)·s, ẋ = (x₁ − x₀)·(ds/dτ)/T, ẍ = (x₁ − x₀)·(d²s/dτ²)/T².
pub fn min_jerk(tau: f64) -> (f64, f64, f64) {
    let t = if tau.is_nan() {
        1.0
    } else {
        tau.clamp(0.0, 1.0)
    };
    let (t2, t3) = (t * t, t * t * t);
    let s = t3 * (10.0 - 15.0 * t + 6.0 * t2);
    let u = 1.0 - t;
    let ds = 30.0 * t2 * u * u;
    let dds = 60.0 * t * u * (1.0 - 2.0 * t);
    (s, ds, dds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundary_conditions_and_symmetry() {
        assert_eq!(min_jerk(0.0), (0.0, 0.0, 0.0));
        assert_eq!(min_jerk(1.0), (1.0, 0.0, 0.0));
        assert_eq!(min_jerk(-3.0), (0.0, 0.0, 0.0));
        assert_eq!(min_jerk(f64::INFINITY), (1.0, 0.0, 0.0));
        assert_eq!(min_jerk(f64::NAN), (1.0, 0.0, 0.0));
        for k in 1..100 {
            let t = f64::from(k) / 100.0;
            let (a, va, aa) = min_jerk(t);
            let (b, vb, ab) = min_jerk(1.0 - t);
            assert!((a + b - 1.0).abs() < 1e-12 && (va - vb).abs() < 1e-12);
            assert!((aa + ab).abs() < 1e-9);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-6;
        for k in 1..20 {
            let t = f64::from(k) / 20.0;
            let (_, ds, dds) = min_jerk(t);
            let fd = (min_jerk(t + h).0 - min_jerk(t - h).0) / (2.0 * h);
            let fdd = (min_jerk(t + h).1 - min_jerk(t - h).1) / (2.0 * h);
            assert!((ds - fd).abs() < 1e-6, "{t}: {ds} vs {fd}");
            assert!((dds - fdd).abs() < 1e-5, "{t}: {dds} vs {fdd}");
        }
    }
}
