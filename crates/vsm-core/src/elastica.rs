//! The exact large-deflection cantilever (inextensible Euler–Bernoulli elastica) under a tip force at a
//! fixed angle: the elliptic-integral closed form (Bisshopp & Drucker 1945 style, docs/prbm.md §3.1) and an
//! RK4 shooting solution as cross-check (docs/prbm.md §3.2).
//!
//! Normalised frame (Howell's): clamp at the origin, undeformed axis along +x, L = EI = 1, the tip force
//! at angle φ ∈ \[0, π\] from +x (counter-clockwise, towards the deflection side +y), no tip moment.
//! EI θ″ = −F sin(φ − θ), θ(0) = 0, θ′(1) = 0. Scale lengths by L, loads F L²/EI.

use crate::error::{finite, SolveStatus, VsmError};
use crate::roots::brent;
use core::f64::consts::{FRAC_PI_2, PI};

/// The tip of the normalised elastica (L = EI = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticaTip {
    /// Tip slope angle θ₀ = θ(L). Unit: \[rad\].
    pub theta0: f64,
    /// Tip coordinate along the undeformed axis, x/L. Dimensionless.
    pub x: f64,
    /// Tip coordinate towards the deflection side, y/L. Dimensionless.
    pub y: f64,
    /// Load F L²/EI. Dimensionless.
    pub load: f64,
    /// Clamp moment M₀ L/EI. Dimensionless.
    pub moment: f64,
}

/// A normalised elastica solved for a given load, with how the solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticaSolution {
    /// The tip.
    pub tip: ElasticaTip,
    /// Function evaluations of the root search.
    pub evaluations: u32,
    /// How the root search ended.
    pub status: SolveStatus,
}

fn check_phi(phi: f64) -> Result<f64, VsmError> {
    finite("phi", phi)?;
    if (0.0..=PI).contains(&phi) {
        Ok(phi)
    } else {
        Err(VsmError::OutOfRange {
            name: "phi",
            value: phi,
            min: 0.0,
            max: PI,
        })
    }
}

/// Closed form without input checks; NaN on failure of the special functions.
pub(crate) fn tip_for_angle_raw(phi: f64, theta0: f64) -> ElasticaTip {
    if theta0 <= 0.0 || phi <= 0.0 {
        return ElasticaTip {
            theta0: 0.0,
            x: 1.0,
            y: 0.0,
            load: 0.0,
            moment: 0.0,
        };
    }
    // docs/prbm.md §3.1: k = cos((φ − θ₀)/2), m = k², sin ξ_b = cos(φ/2)/k.
    let k = (0.5 * (phi - theta0)).cos();
    let m = k * k;
    let xi_b = ((0.5 * phi).cos() / k).clamp(-1.0, 1.0).asin();
    let kk = ellip::ellipk(m).unwrap_or(f64::NAN);
    let ek = ellip::ellipe(m).unwrap_or(f64::NAN);
    let fb = ellip::ellipf(xi_b, m).unwrap_or(f64::NAN);
    let eb = ellip::ellipeinc(xi_b, m).unwrap_or(f64::NAN);
    let lam = kk - fb; // λL = √(F L²/EI)
    let d_f = 1.0 - 2.0 / lam * (ek - eb);
    let cos_xb = xi_b.cos();
    let d_p = 2.0 * k * cos_xb / lam;
    let (s, c) = phi.sin_cos();
    ElasticaTip {
        theta0,
        x: d_f * c + d_p * s,
        y: d_f * s - d_p * c,
        load: lam * lam,
        moment: 2.0 * k * cos_xb * lam,
    }
}

/// The exact tip for a given tip angle θ₀ ∈ [0, φ) and force angle φ ∈ \[0, π\] (closed form,
/// docs/prbm.md §3.1). For φ = π (pure compression) and θ₀ → 0 this is Euler's buckled branch.
///
/// # Errors
/// Non-finite input, φ outside \[0, π\] or θ₀ outside [0, φ).
pub fn elastica_tip_for_angle(phi: f64, theta0: f64) -> Result<ElasticaTip, VsmError> {
    check_phi(phi)?;
    finite("theta0", theta0)?;
    let ok = (0.0..phi).contains(&theta0) || (theta0 == 0.0 && phi == 0.0);
    if !ok {
        return Err(VsmError::OutOfRange {
            name: "theta0",
            value: theta0,
            min: 0.0,
            max: phi,
        });
    }
    Ok(tip_for_angle_raw(phi, theta0))
}

/// The exact tip for a given load F L²/EI ≥ 0 at angle φ ∈ \[0, π\]: Brent's method on
/// λL(θ₀) = √(F L²/EI) over θ₀ ∈ (0, φ) (monotone, docs/prbm.md §3.1), to |Δθ₀| ≤ 1e-14.
/// A compressive load below Euler's buckling load (φ = π, F L²/EI ≤ π²/4) leaves the beam straight.
///
/// # Errors
/// Non-finite or negative load, φ outside \[0, π\].
pub fn elastica_tip_for_load(phi: f64, load: f64) -> Result<ElasticaSolution, VsmError> {
    check_phi(phi)?;
    crate::error::non_negative("load", load)?;
    let straight = ElasticaSolution {
        tip: ElasticaTip {
            theta0: 0.0,
            x: 1.0,
            y: 0.0,
            load,
            moment: 0.0,
        },
        evaluations: 0,
        status: SolveStatus::Converged,
    };
    let lam = load.sqrt();
    if load == 0.0 || phi == 0.0 || (phi >= PI && lam <= FRAC_PI_2) {
        return Ok(straight);
    }
    let g = |t: f64| tip_for_angle_raw(phi, t).load.sqrt() - lam;
    // λ(θ₀) grows without bound as θ₀ → φ; find an upper end where it exceeds the target.
    let mut hi = phi * (1.0 - 1e-3);
    let mut tries = 0;
    while g(hi) < 0.0 && tries < 60 {
        hi = phi - 0.1 * (phi - hi);
        tries += 1;
    }
    let lo = if phi >= PI { 1e-300 } else { 0.0 };
    let g0 = |t: f64| if t <= 0.0 { -lam } else { g(t) };
    match brent(g0, lo, hi, 1e-14, 200) {
        Some(r) => Ok(ElasticaSolution {
            tip: tip_for_angle_raw(phi, r.x),
            evaluations: r.evaluations,
            status: r.status,
        }),
        None => Ok(ElasticaSolution {
            status: SolveStatus::NumericalFailure,
            ..straight
        }),
    }
}

/// RK4 integration of θ″ = −λ² sin(φ − θ), x′ = cos θ, y′ = sin θ over s ∈ \[0, 1\] with θ(0) = 0,
/// θ′(0) = w; returns (θ(1), θ′(1), x(1), y(1)).
fn integrate(phi: f64, load: f64, w: f64, steps: u32) -> (f64, f64, f64, f64) {
    let h = 1.0 / f64::from(steps);
    let rhs = |th: f64, om: f64| (om, -load * (phi - th).sin(), th.cos(), th.sin());
    let (mut th, mut om, mut x, mut y) = (0.0_f64, w, 0.0_f64, 0.0_f64);
    for _ in 0..steps {
        let k1 = rhs(th, om);
        let k2 = rhs(th + 0.5 * h * k1.0, om + 0.5 * h * k1.1);
        let k3 = rhs(th + 0.5 * h * k2.0, om + 0.5 * h * k2.1);
        let k4 = rhs(th + h * k3.0, om + h * k3.1);
        th += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        om += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        x += h / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2);
        y += h / 6.0 * (k1.3 + 2.0 * k2.3 + 2.0 * k3.3 + k4.3);
    }
    (th, om, x, y)
}

/// The same tip by shooting (docs/prbm.md §3.2): RK4 with `steps` steps, Brent on the clamp curvature
/// w = θ′(0) ∈ (0, F L²/EI] so that θ′(1) = 0. The cross-check of the closed form; also the route for a
/// tip moment or a non-uniform beam later.
///
/// # Errors
/// Non-finite or negative load, φ outside \[0, π\], `steps` = 0.
pub fn elastica_shooting(phi: f64, load: f64, steps: u32) -> Result<ElasticaSolution, VsmError> {
    check_phi(phi)?;
    crate::error::non_negative("load", load)?;
    if steps == 0 {
        return Err(VsmError::NotPositive {
            name: "steps",
            value: 0.0,
        });
    }
    if load == 0.0 || phi == 0.0 {
        return Ok(ElasticaSolution {
            tip: ElasticaTip {
                theta0: 0.0,
                x: 1.0,
                y: 0.0,
                load,
                moment: 0.0,
            },
            evaluations: 0,
            status: SolveStatus::Converged,
        });
    }
    let f = |w: f64| integrate(phi, load, w, steps).1;
    let Some(r) = brent(f, 0.0, load, 1e-14, 200) else {
        return Ok(ElasticaSolution {
            tip: ElasticaTip {
                theta0: f64::NAN,
                x: f64::NAN,
                y: f64::NAN,
                load,
                moment: f64::NAN,
            },
            evaluations: 0,
            status: SolveStatus::NumericalFailure,
        });
    };
    let (th, _, x, y) = integrate(phi, load, r.x, steps);
    Ok(ElasticaSolution {
        tip: ElasticaTip {
            theta0: th,
            x,
            y,
            load,
            moment: r.x,
        },
        evaluations: r.evaluations,
        status: r.status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// docs/prbm.md §3.3 table: (n, φ deg, F L²/EI, θ₀ deg, x/L, y/L).
    const FIXTURES: [(f64, f64, f64, f64, f64, f64); 16] = [
        (0.0, 90.0, 0.5, 14.010746, 0.98408104, 0.16214358),
        (0.0, 90.0, 1.0, 26.433520, 0.94356676, 0.30172077),
        (0.0, 90.0, 2.0, 44.790966, 0.83935828, 0.49345748),
        (0.0, 90.0, 4.0, 64.242282, 0.67105876, 0.66996418),
        (1.0, 135.0, 0.5, 11.681618, 0.98902307, 0.13459906),
        (1.0, 135.0, 1.0, 26.213406, 0.94549439, 0.29557384),
        (1.0, 135.0, 2.0, 56.194952, 0.75949724, 0.58307843),
        (1.0, 135.0, 4.0, 91.779453, 0.40068624, 0.79757495),
        (-1.0, 45.0, 0.5, 8.751388, 0.99373074, 0.10220552),
        (-1.0, 45.0, 1.0, 15.242966, 0.98084718, 0.17827355),
        (-1.0, 45.0, 2.0, 23.905834, 0.95223813, 0.28010212),
        (-1.0, 45.0, 4.0, 32.827870, 0.90735851, 0.38734718),
        (3.0, 161.5651, 0.5, 5.617404, 0.99746678, 0.06477878),
        (3.0, 161.5651, 1.0, 14.472801, 0.98341404, 0.16466507),
        (3.0, 161.5651, 2.0, 47.806036, 0.82752174, 0.50289957),
        (3.0, 161.5651, 4.0, 103.616256, 0.28899983, 0.81023542),
    ];

    #[test]
    fn closed_form_matches_every_fixture() {
        for (n, phi_deg, load, th_deg, x, y) in FIXTURES {
            // φ = 90° + atan n exactly (the table rounds 161.5651°).
            let phi = FRAC_PI_2 + f64::atan(n);
            assert!((phi.to_degrees() - phi_deg).abs() < 1e-4);
            let s = elastica_tip_for_load(phi, load).unwrap();
            assert!(s.status.is_converged());
            let t = s.tip;
            assert!(
                (t.theta0.to_degrees() - th_deg).abs() < 1e-6,
                "n {n} F {load}: θ₀ {}",
                t.theta0.to_degrees()
            );
            assert!((t.x - x).abs() < 1e-6, "n {n} F {load}: x {} vs {x}", t.x);
            assert!((t.y - y).abs() < 1e-6, "n {n} F {load}: y {} vs {y}", t.y);
        }
    }

    #[test]
    fn closed_form_matches_angle_fixture_and_bisshopp_drucker() {
        // docs/prbm.md §3.3: φ = 135°, θ₀ = 60° → F = 2.14821, x = 0.72757625, y = 0.61353028.
        let t = elastica_tip_for_angle(135f64.to_radians(), 60f64.to_radians()).unwrap();
        assert!((t.load - 2.14821).abs() < 1e-5);
        assert!((t.x - 0.727_576_25).abs() < 1e-6 && (t.y - 0.613_530_28).abs() < 1e-6);
        // Bisshopp–Drucker at P L²/EI = 1: θ₀ = 26.4335°, y = 0.301721, x = 0.943567.
        let t = elastica_tip_for_load(FRAC_PI_2, 1.0).unwrap().tip;
        assert!((t.theta0.to_degrees() - 26.4335).abs() < 1e-4);
        assert!((t.y - 0.301_721).abs() < 1e-6 && (t.x - 0.943_567).abs() < 1e-6);
    }

    #[test]
    fn shooting_matches_closed_form() {
        for (phi_deg, th_deg) in [
            (90.0, 30.0),
            (90.0, 70.0),
            (135.0, 60.0),
            (150.0, 100.0),
            (60.0, 40.0),
            (170.0, 120.0),
            (45.0, 30.0),
        ] {
            let phi = f64::to_radians(phi_deg);
            let exact = elastica_tip_for_angle(phi, f64::to_radians(th_deg)).unwrap();
            let shot = elastica_shooting(phi, exact.load, 2000).unwrap();
            assert!(shot.status.is_converged());
            let t = shot.tip;
            assert!(
                (t.x - exact.x).abs() < 1e-8 && (t.y - exact.y).abs() < 1e-8,
                "({phi_deg}, {th_deg}): shot ({}, {}) exact ({}, {})",
                t.x,
                t.y,
                exact.x,
                exact.y
            );
            assert!((t.theta0 - exact.theta0).abs() < 1e-8);
            assert!((t.moment - exact.moment).abs() < 1e-7);
        }
    }

    #[test]
    fn special_cases() {
        let s = elastica_tip_for_load(PI, 2.0).unwrap();
        assert_eq!(
            s.tip.theta0, 0.0,
            "below Euler buckling load π²/4 the column stays straight"
        );
        let s = elastica_tip_for_load(PI, 3.0).unwrap();
        assert!(s.tip.theta0 > 0.0 && s.status.is_converged());
        assert!(elastica_tip_for_load(4.0, 1.0).is_err());
        assert!(elastica_tip_for_load(1.0, -1.0).is_err());
        assert!(elastica_tip_for_angle(1.0, 1.0).is_err());
    }

    proptest! {
        #[test]
        fn arbitrary_input_never_panics(a in any::<f64>(), b in any::<f64>()) {
            let _ = elastica_tip_for_angle(a, b);
            let _ = elastica_tip_for_load(a, b);
            let _ = elastica_shooting(a, b, 50);
        }

        #[test]
        fn load_solve_inverts_angle_map(phi in 0.2..3.1f64, frac in 0.01..0.95f64) {
            let t = elastica_tip_for_angle(phi, frac * phi).unwrap();
            prop_assume!(t.load < 1e6);
            let s = elastica_tip_for_load(phi, t.load).unwrap();
            prop_assert!((s.tip.theta0 - t.theta0).abs() < 1e-9 * (1.0 + t.theta0));
        }
    }
}
