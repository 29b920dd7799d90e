//! Alignment (Fig. 14, Nelson et al. 2020) and the modes (§5): the local solve never beats a
//! certified convex bound, and the convex answers mean what they say.

use robot_kin::nalgebra::{Matrix3x4, Vector3, Vector4};
use robot_kin::shaping::{
    shape_alignment, shape_mode, Bounds, EigenStructure, Method, Mode, ShapingError, Status,
};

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
    fn unit(&mut self) -> Vector3<f64> {
        Vector3::from_fn(|_, _| 2.0 * self.next() - 1.0).normalize()
    }
}

#[test]
fn local_alignment_never_beats_the_certified_bound() {
    let mut rng = Rng(77);
    let b = Bounds::paper();
    for _ in 0..12 {
        let j = rng.jacobian();
        let t = rng.unit();
        let r = shape_alignment(&j, &t, &b).unwrap();
        assert!(r.lower_bound >= 0.0);
        assert!(r.local.misalignment >= r.lower_bound - 1e-12, "{r:?}");
        assert!(r.misalignment >= r.lower_bound - 1e-12);
        // The practical choice among exactly aligned c is 0 to the solver's tolerance (≤ 1e-6).
        assert!(r.misalignment <= r.local.misalignment + 1e-6);
        // The reported objective is the paper's, recomputed from c.
        let e = EigenStructure::of(&j, &r.c);
        // acos near 1 turns an ulp of rounding into ~1e-8 rad.
        assert!(
            (e.misalignment(&t) - r.misalignment).abs() < 1e-6,
            "{} vs {}: {r:?}",
            e.misalignment(&t),
            r.misalignment
        );
        assert!(r.c.iter().all(|&c| (b.c_min()..=b.c_max()).contains(&c)));
        if r.certified {
            assert!(r.misalignment < 1e-6);
        }
    }
}

#[test]
fn achievable_alignment_is_certified_zero() {
    // Columns along the axes: C_g is diagonal for every c, so the tangent x is always a principal
    // axis and the most compliant one once c1 is large.
    let j = Matrix3x4::new(1.0, 0.0, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let r = shape_alignment(&j, &Vector3::x(), &Bounds::paper()).unwrap();
    assert!(r.certified, "{r:?}");
    assert_eq!(r.method, Method::Clarabel);
    assert!(r.misalignment < 1e-6);
    assert!(r.principal_axis.ratio >= 1.0);
    assert!(r.principal_axis.certificate.certified);
}

/// (λτ/λmin(N), λτ/λmax(N)) for C_g(c) about tangent t.
fn ratios(j: &Matrix3x4<f64>, c: &Vector4<f64>, t: &Vector3<f64>) -> (f64, f64) {
    let cg = EigenStructure::of(j, c).c_g;
    let t = t.normalize();
    let helper = if t.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let n1 = (helper - t * t.dot(&helper)).normalize();
    let n2 = t.cross(&n1);
    let n = robot_kin::nalgebra::Matrix2::new(
        n1.dot(&(cg * n1)),
        n1.dot(&(cg * n2)),
        n2.dot(&(cg * n1)),
        n2.dot(&(cg * n2)),
    );
    let ev = n.symmetric_eigenvalues();
    let lt = t.dot(&(cg * t));
    (lt / ev.min(), lt / ev.max())
}

#[test]
fn modes_order_and_passive_is_closed_form() {
    let mut rng = Rng(5);
    let b = Bounds::paper();
    for _ in 0..8 {
        let j = rng.jacobian();
        let t = rng.unit();
        let p = shape_mode(&j, &t, Mode::Passive, &b).unwrap();
        assert_eq!(p.c, Vector4::repeat(b.c_max()));
        assert!(p.certificate.certified);
        let a = shape_mode(&j, &t, Mode::Assistive, &b).unwrap();
        let rs = shape_mode(&j, &t, Mode::Resistive, &b).unwrap();
        let c = shape_mode(&j, &t, Mode::Corrective, &b).unwrap();
        assert_eq!(a.c, rs.c, "assistive and resistive shape C_g alike");
        for m in [&a, &c] {
            assert!(
                matches!(
                    m.status,
                    Status::Optimal | Status::ReducedAccuracy | Status::Relaxed
                ),
                "{m:?}"
            );
            assert!(m.c.iter().all(|&v| (b.c_min()..=b.c_max()).contains(&v)));
            if m.status == Status::Optimal {
                assert!(m.deflection < 1e-4, "tangent kept a principal axis: {m:?}");
            }
        }
        // Both exact (tangent a principal axis): each optimum is feasible for the other problem, so
        // neither beats the other on its own ratio.
        if a.status == Status::Optimal && c.status == Status::Optimal {
            let (a_min, a_max) = ratios(&j, &a.c, &t);
            let (c_min, c_max) = ratios(&j, &c.c, &t);
            assert!(a.ratio <= c_min * (1.0 + 1e-6), "{a:?} {c:?}");
            assert!(c.ratio >= a_max * (1.0 - 1e-6), "{a:?} {c:?}");
            assert!((a.ratio - a_min).abs() <= 1e-9 * a_min.max(1.0));
            assert!((c.ratio - c_max).abs() <= 1e-9 * c_max.max(1.0));
        }
    }
}

#[test]
fn bad_tangent_is_a_typed_error() {
    let j = Matrix3x4::identity();
    let b = Bounds::paper();
    for t in [
        Vector3::zeros(),
        Vector3::new(f64::NAN, 0.0, 1.0),
        Vector3::new(f64::INFINITY, 0.0, 0.0),
    ] {
        assert!(matches!(
            shape_alignment(&j, &t, &b),
            Err(ShapingError::InvalidTangent { .. })
        ));
        assert!(matches!(
            shape_mode(&j, &t, Mode::Corrective, &b),
            Err(ShapingError::InvalidTangent { .. })
        ));
    }
    let mut singular = Matrix3x4::identity();
    singular[(1, 1)] = 0.0;
    assert!(matches!(
        shape_alignment(&singular, &Vector3::x(), &b),
        Err(ShapingError::RankDeficient { .. })
    ));
    assert!(matches!(
        "sideways".parse::<Mode>().map_err(ShapingError::from),
        Err(ShapingError::UnknownName { what: "mode", .. })
    ));
}

#[test]
fn grid_starts_find_the_global_basin_at_the_first_line_waypoint() {
    // Fig. 14, waypoint 0: corner starts alone stopped at 6.53°; a dense scan of the box (and a
    // global search) finds ≈ 4.19°.
    let robot = robot_kin::Robot::paper();
    let line = robot_kin::paper_line();
    let z0 = robot.ik_z0_path(&line.points[..1]).unwrap();
    let j = robot
        .jacobian(&z0[0].theta, robot_kin::Space::Input)
        .unwrap();
    let b = Bounds::paper();
    let r = shape_alignment(&j, &line.tangents[0], &b).unwrap();
    assert!(
        r.misalignment.to_degrees() < 4.2,
        "{}",
        r.misalignment.to_degrees()
    );
    // No point of an independent, finer log scan (one compliance at c_max) does better.
    let best = scan_min(&j, &line.tangents[0], &b, 13);
    assert!(
        r.misalignment <= best + 1e-9,
        "{} vs scan {}",
        r.misalignment,
        best
    );
}

#[test]
fn certified_bracket_at_the_first_line_waypoint() {
    // Fig. 14, waypoint 0: the optimum is not 0; branch and bound over the principal axis's
    // direction proves how close to the best reached misalignment the optimum must be.
    use robot_kin::shaping::{shape_alignment_with, AlignmentOptions};
    let robot = robot_kin::Robot::paper();
    let line = robot_kin::paper_line();
    let z0 = robot.ik_z0_path(&line.points[..1]).unwrap();
    let j = robot
        .jacobian(&z0[0].theta, robot_kin::Space::Input)
        .unwrap();
    let opts = AlignmentOptions {
        bracket_tolerance: Some(0.05f64.to_radians()),
        ..AlignmentOptions::default()
    };
    let r = shape_alignment_with(&j, &line.tangents[0], &Bounds::paper(), &opts).unwrap();
    let b = r.bracket.expect("bracket asked for");
    eprintln!(
        "bracket [{:.4}°, {:.4}°] solves {} complete {}",
        b.lower.to_degrees(),
        b.upper.to_degrees(),
        b.solves,
        b.complete
    );
    assert!(b.lower <= b.upper && (b.upper - r.misalignment).abs() < 1e-12);
    assert!(r.lower_bound >= b.lower);
    // Proven, but weak here: with c₂ at c_max the two least compliant eigenvalues nearly coincide
    // in the plane ⊥ j₂, which holds τ (joints 1 and 2 cannot move the hand along τ), and the
    // first-order eigenvector test is loose by λmax/(λ₂ − λ₃) ≈ 2000 there (docs/shaping-and-vsm.md).
    assert!(b.lower < 1f64.to_radians());
}

/// Deterministic numbers in [−1, 1) from a 64-bit LCG: the sequence the bracket cases were picked
/// from (the xorshift [`Rng`] above draws other Jacobians).
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// The smallest paper objective over a log grid of the box (one compliance at c_max: the objective
/// is scale-invariant), n points per axis.
fn scan_min(j: &Matrix3x4<f64>, t: &Vector3<f64>, b: &Bounds, n: usize) -> f64 {
    let (l0, l1) = (b.c_min().ln(), b.c_max().ln());
    let lv = |k: usize| (l0 + (l1 - l0) * k as f64 / (n - 1) as f64).exp();
    let mut best = f64::INFINITY;
    for face in 0..4 {
        for a in 0..n {
            for bb in 0..n {
                for d in 0..n {
                    let mut it = [a, bb, d].into_iter();
                    let c = Vector4::from_fn(|i, _| {
                        if i == face {
                            b.c_max()
                        } else {
                            lv(it.next().unwrap_or(0))
                        }
                    });
                    best = best.min(EigenStructure::of(j, &c).misalignment(t));
                }
            }
        }
    }
    best
}

#[test]
fn certified_bracket_is_a_valid_and_tight_bound_on_generic_jacobians() {
    use robot_kin::shaping::{shape_alignment_with, AlignmentOptions};
    let tol = 0.1f64.to_radians();
    let opts = AlignmentOptions {
        bracket_tolerance: Some(tol),
        ..AlignmentOptions::default()
    };
    let b = Bounds::new(0.1, 10.0).unwrap();
    let mut rnd = lcg(12345);
    let mut tight = 0;
    for case in 0..12 {
        let j = Matrix3x4::from_fn(|_, _| rnd());
        let t = Vector3::new(rnd(), rnd(), rnd());
        if ![0, 1, 2, 6, 11].contains(&case) {
            continue;
        }
        let r = shape_alignment_with(&j, &t, &b, &opts).unwrap();
        let Some(br) = r.bracket else {
            // Certified 0 by the convex answer: nothing to bracket.
            assert!(r.certified && r.misalignment < 1e-6, "case {case}");
            continue;
        };
        // Valid: no point of an independent scan beats the proven lower bound.
        let scan = scan_min(&j, &t, &b, 9);
        assert!(
            br.lower <= scan + 1e-12 && br.lower <= br.upper,
            "case {case}: lower {} scan {} upper {}",
            br.lower.to_degrees(),
            scan.to_degrees(),
            br.upper.to_degrees()
        );
        eprintln!(
            "case {case}: [{:.3}°, {:.3}°], {} solves, complete {}",
            br.lower.to_degrees(),
            br.upper.to_degrees(),
            br.solves,
            br.complete
        );
        if br.complete && br.upper - br.lower <= tol {
            tight += 1;
        }
    }
    // Cases 6 and 11 close to the tolerance ([3.17°, 3.27°], [22.39°, 22.49°]); 0 and 1 stop at
    // the budget with [3.77°, 4.21°] and [4.65°, 4.95°]; 2 is certified 0.
    assert!(tight >= 2, "{tight} tight brackets");
}
