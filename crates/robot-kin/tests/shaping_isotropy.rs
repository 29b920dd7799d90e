//! Global optimality of the isotropy shaping (Figs. 15/18, Nelson et al. 2020): the certified
//! optimum is never beaten by dense random sampling of c, and the fast solver agrees with Clarabel.

use robot_kin::nalgebra::{Matrix3x4, Vector4};
use robot_kin::shaping::{
    shape_isotropy, shape_isotropy_with, Bounds, IsotropySolver, Method, ShapingError, Status,
};

/// A small deterministic generator (xorshift), so the test needs no extra crate.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn jacobian(&mut self) -> Matrix3x4<f64> {
        Matrix3x4::from_fn(|_, _| 2.0 * self.next() - 1.0)
    }
}

fn kappa(j: &Matrix3x4<f64>, c: &Vector4<f64>) -> f64 {
    let m = j * Matrix3x4::from_columns(&[
        j.column(0) * c[0],
        j.column(1) * c[1],
        j.column(2) * c[2],
        j.column(3) * c[3],
    ])
    .transpose();
    let ev = m.symmetric_eigenvalues();
    ev.max() / ev.min()
}

#[test]
fn certified_optimum_is_never_beaten_by_random_sampling() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let b = Bounds::paper();
    for _ in 0..40 {
        let j = rng.jacobian();
        let r = shape_isotropy(&j, &b).unwrap();
        assert!(r.certified(), "{r:?}");
        assert!(r.c.iter().all(|&c| (b.c_min()..=b.c_max()).contains(&c)));
        assert!(r.certificate.bound <= r.kappa);
        for _ in 0..2000 {
            // Log-uniform samples over the whole box, plus corners.
            let c = Vector4::from_fn(|_, _| {
                let u = rng.next();
                if u < 0.1 {
                    b.c_min()
                } else if u > 0.9 {
                    b.c_max()
                } else {
                    (b.c_min().ln() + u * (b.c_max().ln() - b.c_min().ln())).exp()
                }
            });
            let k = kappa(&j, &c);
            assert!(
                k >= r.certificate.bound * (1.0 - 1e-9),
                "sample {k} beat bound {}",
                r.certificate.bound
            );
        }
    }
}

#[test]
fn fast_solver_agrees_with_clarabel() {
    let mut rng = Rng(12345);
    let b = Bounds::paper();
    for _ in 0..40 {
        let j = rng.jacobian();
        let f = shape_isotropy_with(&j, &b, IsotropySolver::Fast).unwrap();
        let c = shape_isotropy_with(&j, &b, IsotropySolver::Clarabel).unwrap();
        assert_eq!(f.method, Method::FastBarrier);
        assert_eq!(c.method, Method::Clarabel);
        assert!(f.certified(), "fast {f:?}");
        assert!(c.certified(), "clarabel {c:?}");
        let rel = (f.kappa - c.kappa).abs() / c.kappa;
        assert!(
            rel < 1e-6,
            "fast {} vs clarabel {} (rel {rel:e})",
            f.kappa,
            c.kappa
        );
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut j = Matrix3x4::identity();
    assert!(matches!(
        Bounds::new(0.0, 1.0),
        Err(ShapingError::InvalidBounds { .. })
    ));
    assert!(matches!(
        Bounds::new(-1.0, 1.0),
        Err(ShapingError::InvalidBounds { .. })
    ));
    assert!(matches!(
        Bounds::new(2.0, 1.0),
        Err(ShapingError::InvalidBounds { .. })
    ));
    assert!(matches!(
        Bounds::new(1.0, f64::NAN),
        Err(ShapingError::InvalidBounds { .. })
    ));
    // Rank 2: the third row is zero.
    assert!(matches!(
        shape_isotropy(&j.map(|v| v), &Bounds::paper()).map(|r| r.status),
        Ok(Status::Optimal)
    ));
    j[(2, 2)] = 0.0;
    assert!(matches!(
        shape_isotropy(&j, &Bounds::paper()),
        Err(ShapingError::RankDeficient { .. })
    ));
    j[(0, 1)] = f64::NAN;
    assert!(matches!(
        shape_isotropy(&j, &Bounds::paper()),
        Err(ShapingError::NonFiniteJacobian { row: 0, col: 1, .. })
    ));
}

#[test]
fn paper_jacobians_fast_matches_clarabel() {
    // The paper's line with the elbow in z = 0 (Figs. 12, 15, Nelson et al. 2020).
    let robot = robot_kin::Robot::paper();
    let path = robot_kin::paper_line();
    let b = Bounds::paper();
    for tp in robot.ik_z0_path(&path.points).unwrap() {
        let j = robot.jacobian(&tp.theta, robot_kin::Space::Input).unwrap();
        let f = shape_isotropy_with(&j, &b, IsotropySolver::Fast).unwrap();
        let c = shape_isotropy_with(&j, &b, IsotropySolver::Clarabel).unwrap();
        assert!(f.certified() && c.certified());
        assert!((f.kappa - c.kappa).abs() / c.kappa < 1e-6);
    }
}

#[test]
fn huge_finite_jacobian_gives_the_scale_free_kappa_not_nan() {
    let j = robot_kin::nalgebra::Matrix3x4::new(
        1.0, 0.2, 0.0, -0.3, 0.1, 1.0, 0.4, 0.2, 0.0, -0.2, 1.0, 0.5,
    );
    let small = shape_isotropy(&j, &Bounds::paper()).unwrap();
    let huge = shape_isotropy(&(j * 1e154), &Bounds::paper()).unwrap();
    assert!(huge.kappa.is_finite(), "κ = {}", huge.kappa);
    assert!(
        (huge.kappa - small.kappa).abs() <= 1e-6 * small.kappa,
        "{} vs {}",
        huge.kappa,
        small.kappa
    );
    assert!(huge.certified());
}
