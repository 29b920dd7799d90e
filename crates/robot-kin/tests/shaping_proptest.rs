//! Hostile input never panics the shaping: arbitrary f64 (NaN, ±∞, huge, tiny) in the Jacobian,
//! the bounds and the tangent give a typed error or a result.

use proptest::prelude::*;
use robot_kin::nalgebra::{Matrix3x4, Vector3, Vector4};
use robot_kin::shaping::{
    shape_alignment, shape_isotropy, shape_isotropy_from, shape_isotropy_with, shape_mode, Bounds,
    IsotropySolver, Mode, Start,
};

fn hostile() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(f64::MAX),
        Just(1e-300),
        Just(1e300),
        -2.0..2.0f64,
        any::<f64>(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn isotropy_never_panics(v in proptest::collection::vec(hostile(), 12), lo in hostile(), hi in hostile()) {
        let j = Matrix3x4::from_iterator(v);
        let b = Bounds::new(lo, hi).unwrap_or_default();
        if let Ok(r) = shape_isotropy(&j, &b) {
            prop_assert!(r.kappa >= 1.0 || !r.status.has_solution() || r.kappa.is_nan());
        }
        let _ = shape_isotropy_with(&j, &b, IsotropySolver::Fast);
    }

    #[test]
    fn alignment_and_modes_never_panic(v in proptest::collection::vec(hostile(), 12), t in proptest::collection::vec(hostile(), 3)) {
        let j = Matrix3x4::from_iterator(v);
        let t = Vector3::from_iterator(t);
        let b = Bounds::paper();
        let _ = shape_alignment(&j, &t, &b);
        let _ = shape_mode(&j, &t, Mode::Assistive, &b);
        let _ = shape_mode(&j, &t, Mode::Passive, &b);
    }

    #[test]
    fn random_jacobians_are_certified(v in proptest::collection::vec(-1.0..1.0f64, 12), e in -3.0..0.0f64) {
        let j = Matrix3x4::from_iterator(v);
        let b = Bounds::new(10f64.powf(e), 10.0).unwrap();
        if let Ok(r) = shape_isotropy(&j, &b) {
            prop_assert!(r.certified(), "{r:?}");
            prop_assert!(r.certificate.bound <= r.kappa * (1.0 + 1e-12));
        }
    }

    #[test]
    fn warm_start_from_hostile_previous_never_panics(v in proptest::collection::vec(hostile(), 12), p in proptest::collection::vec(hostile(), 4)) {
        let j = Matrix3x4::from_iterator(v);
        let _ = shape_isotropy_from(&j, &Bounds::paper(), &Vector4::from_iterator(p));
    }

    #[test]
    fn warm_start_from_any_previous_is_certified(v in proptest::collection::vec(-1.0..1.0f64, 12), p in proptest::collection::vec(hostile(), 4), e in -3.0..0.0f64) {
        let j = Matrix3x4::from_iterator(v);
        let b = Bounds::new(10f64.powf(e), 10.0).unwrap();
        let prev = Vector4::from_iterator(p);
        if let (Ok(cold), Ok(r)) = (shape_isotropy(&j, &b), shape_isotropy_from(&j, &b, &prev)) {
            prop_assert!(r.certified(), "{r:?}");
            prop_assert!(r.start != Start::Cold, "{r:?}");
            prop_assert!(r.kappa >= cold.certificate.bound && cold.kappa >= r.certificate.bound);
        }
    }
}
