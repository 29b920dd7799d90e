//! The (L_b, φ) design sweep of Nelson et al. 2020, §7 ("values of L_b in the range \[1 5\] and values of
//! φ in the range \[0 π/2\] were simulated"): per design, the stiffness range over a carriage window and
//! the worst beam and lead-screw load ratios.
//!
//! [`DesignSpace`] widens the sweep to every axis of the mechanism — (L_b, φ, EI, r, carriage window
//! \[dl_min, dl_max\]) — and reports per design the joint stiffness range dτ/dΔ, the worst lead-screw
//! load, and the PRBM's error against the exact elastica at the same carriage positions
//! ([`DesignEval`]).

use crate::belt_idler::BeltIdlerVsm;
use crate::error::{dl_interval, finite, positive, VsmError};

/// The fixed parts of a design sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignSweep {
    /// Pulley half spacing c. Unit: \[m\].
    pub c: f64,
    /// Flexural rigidity EI. Unit: \[N·m²\].
    pub ei: f64,
    /// Pulley radius r. Unit: \[m\].
    pub pulley_radius: f64,
    /// Lower end of the carriage window. Unit: \[m\].
    pub dl_min: f64,
    /// Upper end of the carriage window. Unit: \[m\].
    pub dl_max: f64,
    /// Carriage positions evaluated per design (≥ 2).
    pub dl_samples: u32,
}

/// One design of the sweep. Carriage positions where the tip cannot reach the ellipse, or where the
/// PRBM is outside its validity (|Θ| > Θmax(n) or n outside the fits), are skipped and counted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignPoint {
    /// Beam length L_b. Unit: \[m\].
    pub l_b: f64,
    /// Undeflected beam angle φ. Unit: \[rad\].
    pub phi: f64,
    /// Carriage positions with a valid PRBM equilibrium.
    pub valid_samples: u32,
    /// Smallest K_app (eq. 39) over the valid positions. Unit: \[N·m\].
    pub k_app_min: f64,
    /// Largest K_app. Unit: \[N·m\].
    pub k_app_max: f64,
    /// Smallest true joint stiffness dτ/dΔ. Unit: \[N·m/rad\].
    pub joint_k_min: f64,
    /// Largest true joint stiffness dτ/dΔ. Unit: \[N·m/rad\].
    pub joint_k_max: f64,
    /// Worst beam angle ratio |Θ|/Θmax(n) over all reachable positions (valid or not).
    pub max_beam_angle_ratio: f64,
    /// Worst lead-screw load ratio |F_x|/|F| over the valid positions.
    pub max_screw_load_ratio: f64,
}

impl DesignSweep {
    /// Evaluate every (L_b, φ) pair of `l_b` × `phi`.
    ///
    /// # Errors
    /// Non-finite or non-positive c, EI, r; an empty carriage window; fewer than 2 samples; any
    /// (L_b, φ) that [`BeltIdlerVsm::new`] refuses.
    pub fn run(&self, l_b: &[f64], phi: &[f64]) -> Result<Vec<DesignPoint>, VsmError> {
        positive("c", self.c)?;
        positive("ei", self.ei)?;
        positive("pulley_radius", self.pulley_radius)?;
        finite("dl_min", self.dl_min)?;
        finite("dl_max", self.dl_max)?;
        if self.dl_min >= self.dl_max {
            return Err(VsmError::EmptyInterval {
                name: "dl",
                min: self.dl_min,
                max: self.dl_max,
            });
        }
        if self.dl_samples < 2 {
            return Err(VsmError::OutOfRange {
                name: "dl_samples",
                value: f64::from(self.dl_samples),
                min: 2.0,
                max: f64::INFINITY,
            });
        }
        let mut out = Vec::with_capacity(l_b.len() * phi.len());
        for &lb in l_b {
            for &ph in phi {
                let vsm = BeltIdlerVsm::new(self.c, lb, ph, self.ei, self.pulley_radius)?;
                out.push(self.point(&vsm));
            }
        }
        Ok(out)
    }

    fn point(&self, vsm: &BeltIdlerVsm) -> DesignPoint {
        let mut p = DesignPoint {
            l_b: vsm.l_b(),
            phi: vsm.phi(),
            valid_samples: 0,
            k_app_min: f64::INFINITY,
            k_app_max: f64::NEG_INFINITY,
            joint_k_min: f64::INFINITY,
            joint_k_max: f64::NEG_INFINITY,
            max_beam_angle_ratio: 0.0,
            max_screw_load_ratio: 0.0,
        };
        let n = self.dl_samples;
        for i in 0..n {
            let dl = self.dl_min + (self.dl_max - self.dl_min) * f64::from(i) / f64::from(n - 1);
            let Ok(s) = vsm.state(dl) else { continue };
            p.max_beam_angle_ratio = p.max_beam_angle_ratio.max(s.beam_angle_ratio);
            if !(s.prbm_valid && s.status.is_converged()) {
                continue;
            }
            let Ok(j) = vsm.joint_stiffness(dl) else {
                continue;
            };
            p.valid_samples += 1;
            p.k_app_min = p.k_app_min.min(s.k_app);
            p.k_app_max = p.k_app_max.max(s.k_app);
            p.joint_k_min = p.joint_k_min.min(j.stiffness);
            p.joint_k_max = p.joint_k_max.max(j.stiffness);
            p.max_screw_load_ratio = p.max_screw_load_ratio.max(s.screw_load_ratio);
        }
        p
    }
}

/// One design of a [`DesignSpace`]: the beam, the pulley and the carriage window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Design {
    /// Beam length L_b. Unit: \[m\].
    pub l_b: f64,
    /// Undeflected beam angle φ. Unit: \[rad\].
    pub phi: f64,
    /// Flexural rigidity EI. Unit: \[N·m²\].
    pub ei: f64,
    /// Pulley radius r. Unit: \[m\].
    pub pulley_radius: f64,
    /// Lower end of the carriage window. Unit: \[m\].
    pub dl_min: f64,
    /// Upper end of the carriage window. Unit: \[m\].
    pub dl_max: f64,
}

/// Largest number of carriage positions per design in a [`DesignSpace`].
pub const MAX_DL_SAMPLES: u32 = 100_000;

/// The widened design sweep: the pulley half spacing c is fixed, every other parameter is an axis
/// ([`DesignSpace::run`]) or given per design ([`DesignSpace::evaluate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignSpace {
    /// Pulley half spacing c (the foci of the belt ellipse, eqs 24–25). Unit: \[m\].
    pub c: f64,
    /// Carriage positions evaluated per design, evenly spaced over its window, both ends included
    /// (2..=[`MAX_DL_SAMPLES`]).
    pub dl_samples: u32,
    /// Also solve the exact elastica at every valid position for the PRBM's error (three exact
    /// equilibria per position; `false`: the error fields are NaN and `exact_samples` 0).
    pub prbm_error: bool,
}

/// The evaluation of one [`Design`] over its carriage window.
///
/// A carriage position is **valid** when the PRBM equilibrium (eqs 30–38) exists, converged, and is
/// inside the PRBM's validity (|Θ| ≤ Θmax(n), n inside Howell's fits). Positions where the tip
/// cannot reach the belt ellipse are skipped. Every min/max below is over the valid positions and is
/// NaN when there is none.
///
/// **PRBM error.** At each valid position where the exact elastica equilibrium
/// ([`BeltIdlerVsm::state_exact`], [`BeltIdlerVsm::joint_stiffness_exact`]) converged too (counted in
/// `exact_samples`):
/// * `prbm_stiffness_error` = max |k_PRBM − k_exact| / |k_exact|, with k = dτ/dΔ at Δ = 0 — the PRBM's by
///   implicit differentiation ([`BeltIdlerVsm::joint_stiffness`]), the exact one by a central difference
///   of the exact joint torque (step 1e-4 rad);
/// * `prbm_force_error` = max |F_PRBM − F_exact| / F_exact of the belt force on the idler (the tip
///   force, [`crate::PrbmError::tip_force`]).
///
/// Both are dimensionless, and NaN when no position has an exact solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignEval {
    /// The design evaluated.
    pub design: Design,
    /// Valid carriage positions (of `dl_samples`).
    pub valid_samples: u32,
    /// Valid positions whose exact elastica equilibrium converged (the PRBM error's support).
    pub exact_samples: u32,
    /// Smallest joint stiffness dτ/dΔ (PRBM). Unit: \[N·m/rad\].
    pub joint_k_min: f64,
    /// Largest joint stiffness dτ/dΔ (PRBM). Unit: \[N·m/rad\].
    pub joint_k_max: f64,
    /// Smallest K_app = M/α (eq. 39). Unit: \[N·m\].
    pub k_app_min: f64,
    /// Largest K_app. Unit: \[N·m\].
    pub k_app_max: f64,
    /// Worst axial lead-screw load |F_x| = |F| |cos φ_F| (the belt force's component along the
    /// carriage's screw, eqs 32–34). Unit: \[N\].
    pub max_screw_load: f64,
    /// Worst lead-screw load ratio |F_x|/|F|. Dimensionless.
    pub max_screw_load_ratio: f64,
    /// Worst beam angle ratio |Θ|/Θmax(n) over all reachable positions (valid or not; NaN when
    /// none is reachable).
    pub max_beam_angle_ratio: f64,
    /// Max relative error of the PRBM joint stiffness against the exact elastica (see above).
    pub prbm_stiffness_error: f64,
    /// Max relative error of the PRBM tip force against the exact elastica (see above).
    pub prbm_force_error: f64,
}

fn nan_if_inf(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        f64::NAN
    }
}

impl DesignSpace {
    fn check(&self) -> Result<(), VsmError> {
        positive("c", self.c)?;
        if !(2..=MAX_DL_SAMPLES).contains(&self.dl_samples) {
            return Err(VsmError::OutOfRange {
                name: "dl_samples",
                value: f64::from(self.dl_samples),
                min: 2.0,
                max: f64::from(MAX_DL_SAMPLES),
            });
        }
        Ok(())
    }

    /// The checks of [`Self::evaluate`] alone, without any equilibrium solve (cheap: a batch can
    /// check every design before starting any work).
    ///
    /// # Errors
    /// As [`Self::evaluate`].
    pub fn check_design(&self, d: &Design) -> Result<BeltIdlerVsm, VsmError> {
        self.check()?;
        dl_interval(d.dl_min, d.dl_max)?;
        BeltIdlerVsm::new(self.c, d.l_b, d.phi, d.ei, d.pulley_radius)
    }

    /// Evaluates one design (see [`DesignEval`]).
    ///
    /// # Errors
    /// Non-positive or non-finite c; `dl_samples` outside 2..=[`MAX_DL_SAMPLES`]; a non-finite or empty
    /// carriage window; a design [`BeltIdlerVsm::new`] refuses (L_b, φ, EI, r).
    pub fn evaluate(&self, d: &Design) -> Result<DesignEval, VsmError> {
        let vsm = self.check_design(d)?;
        let mut e = DesignEval {
            design: *d,
            valid_samples: 0,
            exact_samples: 0,
            joint_k_min: f64::INFINITY,
            joint_k_max: f64::NEG_INFINITY,
            k_app_min: f64::INFINITY,
            k_app_max: f64::NEG_INFINITY,
            max_screw_load: f64::NEG_INFINITY,
            max_screw_load_ratio: f64::NEG_INFINITY,
            max_beam_angle_ratio: f64::NEG_INFINITY,
            prbm_stiffness_error: f64::NEG_INFINITY,
            prbm_force_error: f64::NEG_INFINITY,
        };
        let n = self.dl_samples;
        for i in 0..n {
            let dl = d.dl_min + (d.dl_max - d.dl_min) * f64::from(i) / f64::from(n - 1);
            let Ok(eq) = vsm.equilibrium(dl, self.prbm_error) else {
                continue;
            };
            let s = eq.state;
            e.max_beam_angle_ratio = e.max_beam_angle_ratio.max(s.beam_angle_ratio);
            if !(s.prbm_valid && s.status.is_converged() && eq.joint.stiffness.is_finite()) {
                continue;
            }
            e.valid_samples += 1;
            e.joint_k_min = e.joint_k_min.min(eq.joint.stiffness);
            e.joint_k_max = e.joint_k_max.max(eq.joint.stiffness);
            e.k_app_min = e.k_app_min.min(s.k_app);
            e.k_app_max = e.k_app_max.max(s.k_app);
            e.max_screw_load = e.max_screw_load.max(s.screw_load_ratio * s.tip_force.abs());
            e.max_screw_load_ratio = e.max_screw_load_ratio.max(s.screw_load_ratio);
            let Some(x) = eq.exact.filter(|x| x.status.is_converged()) else {
                continue;
            };
            let Ok(kx) = vsm.joint_stiffness_exact(dl) else {
                continue;
            };
            if !(kx.status.is_converged() && kx.stiffness.is_finite() && kx.stiffness != 0.0) {
                continue;
            }
            e.exact_samples += 1;
            let k_err = (eq.joint.stiffness - kx.stiffness).abs() / kx.stiffness.abs();
            e.prbm_stiffness_error = e.prbm_stiffness_error.max(k_err);
            e.prbm_force_error = e.prbm_force_error.max(x.prbm_error.tip_force);
        }
        for v in [
            &mut e.joint_k_min,
            &mut e.joint_k_max,
            &mut e.k_app_min,
            &mut e.k_app_max,
            &mut e.max_screw_load,
            &mut e.max_screw_load_ratio,
            &mut e.max_beam_angle_ratio,
            &mut e.prbm_stiffness_error,
            &mut e.prbm_force_error,
        ] {
            *v = nan_if_inf(*v);
        }
        Ok(e)
    }

    /// Every design of the grid `l_b` × `phi` × `ei` × `pulley_radius` × `dl_windows` (each window
    /// `[dl_min, dl_max]`), in C order (the last axis fastest), serially.
    ///
    /// # Errors
    /// As [`Self::evaluate`], for the first design refused; [`VsmError::OutOfRange`] when the grid
    /// holds more than `max_designs` designs (checked before any allocation).
    pub fn run(
        &self,
        l_b: &[f64],
        phi: &[f64],
        ei: &[f64],
        pulley_radius: &[f64],
        dl_windows: &[[f64; 2]],
        max_designs: usize,
    ) -> Result<Vec<DesignEval>, VsmError> {
        let total = [phi.len(), ei.len(), pulley_radius.len(), dl_windows.len()]
            .iter()
            .try_fold(l_b.len(), |a, &b| a.checked_mul(b))
            .filter(|&t| t <= max_designs);
        let Some(total) = total else {
            return Err(VsmError::OutOfRange {
                name: "designs",
                value: f64::INFINITY,
                min: 0.0,
                max: max_designs as f64,
            });
        };
        let mut out = Vec::with_capacity(total);
        for &l in l_b {
            for &p in phi {
                for &k in ei {
                    for &r in pulley_radius {
                        for w in dl_windows {
                            out.push(self.evaluate(&Design {
                                l_b: l,
                                phi: p,
                                ei: k,
                                pulley_radius: r,
                                dl_min: w[0],
                                dl_max: w[1],
                            })?);
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn arbitrary_input_never_panics(
            c in any::<f64>(), ei in any::<f64>(), r in any::<f64>(), lo in any::<f64>(), hi in any::<f64>(),
            n in 0u32..6, lb in any::<f64>(), ph in any::<f64>(),
        ) {
            let sweep = DesignSweep { c, ei, pulley_radius: r, dl_min: lo, dl_max: hi, dl_samples: n };
            let _ = sweep.run(&[lb, 2.0], &[ph, 0.7]);
        }
    }

    #[test]
    fn sweep_covers_the_papers_ranges() {
        let sweep = DesignSweep {
            c: 10.0,
            ei: 3.0,
            pulley_radius: 1.0,
            dl_min: -5.0,
            dl_max: 7.0,
            dl_samples: 13,
        };
        let l_b = [1.0, 2.0, 3.0, 4.0, 5.0];
        let phi = [0.1, 0.4, 0.8, 1.2, 1.5];
        let pts = sweep.run(&l_b, &phi).unwrap();
        assert_eq!(pts.len(), 25);
        assert!(pts.iter().any(|p| p.valid_samples > 0));
        // The fig8 design is in the sweep's neighbourhood and behaves as its preset.
        let p = sweep.run(&[2.0], &[core::f64::consts::FRAC_PI_4]).unwrap();
        assert!(p[0].max_screw_load_ratio < 0.35);
        assert!(sweep.run(&[-1.0], &[0.5]).is_err());
        let bad = DesignSweep {
            dl_samples: 1,
            ..sweep
        };
        assert!(bad.run(&l_b, &phi).is_err());
    }

    fn space() -> DesignSpace {
        DesignSpace {
            c: 10.0,
            dl_samples: 7,
            prbm_error: true,
        }
    }

    /// The same numbers from the model's separate public calls, position by position.
    fn by_hand(d: &Design, n: u32) -> DesignEval {
        let vsm = BeltIdlerVsm::new(10.0, d.l_b, d.phi, d.ei, d.pulley_radius).unwrap();
        let (mut kmin, mut kmax, mut load, mut ke, mut fe) =
            (f64::NAN, f64::NAN, f64::NAN, f64::NAN, f64::NAN);
        let (mut valid, mut exact) = (0, 0);
        for i in 0..n {
            let dl = d.dl_min + (d.dl_max - d.dl_min) * f64::from(i) / f64::from(n - 1);
            let Ok(s) = vsm.state(dl) else { continue };
            if !(s.prbm_valid && s.status.is_converged()) {
                continue;
            }
            valid += 1;
            let k = vsm.joint_stiffness(dl).unwrap().stiffness;
            kmin = kmin.min(k);
            kmax = kmax.max(k);
            // |F_x| from the belt-force direction itself.
            load = load.max((s.tip_force * s.phi_f.cos()).abs());
            let x = vsm.state_exact(dl).unwrap();
            let kx = vsm.joint_stiffness_exact(dl).unwrap();
            if x.status.is_converged() && kx.status.is_converged() {
                exact += 1;
                ke = ke.max((k - kx.stiffness).abs() / kx.stiffness.abs());
                fe = fe.max((s.tip_force - x.tip_force).abs() / x.tip_force);
            }
        }
        DesignEval {
            design: *d,
            valid_samples: valid,
            exact_samples: exact,
            joint_k_min: kmin,
            joint_k_max: kmax,
            k_app_min: f64::NAN,
            k_app_max: f64::NAN,
            max_screw_load: load,
            max_screw_load_ratio: f64::NAN,
            max_beam_angle_ratio: f64::NAN,
            prbm_stiffness_error: ke,
            prbm_force_error: fe,
        }
    }

    #[test]
    fn design_space_matches_the_models_own_calls() {
        let designs = [
            Design {
                l_b: 2.0,
                phi: core::f64::consts::FRAC_PI_4,
                ei: 3.0,
                pulley_radius: 1.0,
                dl_min: -1.0,
                dl_max: 5.0,
            },
            Design {
                l_b: 3.0,
                phi: 0.6,
                ei: 7.0,
                pulley_radius: 0.5,
                dl_min: -2.0,
                dl_max: 3.0,
            },
        ];
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-12);
        for d in &designs {
            let e = space().evaluate(d).unwrap();
            let h = by_hand(d, 7);
            assert!(e.valid_samples >= 3 && e.exact_samples >= 3, "{e:?}");
            assert_eq!(
                (e.valid_samples, e.exact_samples),
                (h.valid_samples, h.exact_samples)
            );
            assert!(close(e.joint_k_min, h.joint_k_min) && close(e.joint_k_max, h.joint_k_max));
            assert!(close(e.max_screw_load, h.max_screw_load), "{e:?} {h:?}");
            assert!(close(e.prbm_stiffness_error, h.prbm_stiffness_error));
            assert!(close(e.prbm_force_error, h.prbm_force_error));
            // The PRBM is an approximation, not the exact beam: a small but non-zero error.
            assert!(
                e.prbm_force_error > 0.0 && e.prbm_force_error < 0.2,
                "{e:?}"
            );
            assert!(
                e.prbm_stiffness_error > 0.0 && e.prbm_stiffness_error < 0.5,
                "{e:?}"
            );
            assert!(e.joint_k_min <= e.joint_k_max && e.max_screw_load_ratio <= 1.0);
        }
        // The C-order grid holds the same evaluations.
        let g = space()
            .run(
                &[2.0, 3.0],
                &[0.6],
                &[3.0, 7.0],
                &[0.5],
                &[[-2.0, 3.0], [-1.0, 5.0]],
                100,
            )
            .unwrap();
        assert_eq!(g.len(), 8);
        let d = Design {
            l_b: 3.0,
            phi: 0.6,
            ei: 7.0,
            pulley_radius: 0.5,
            dl_min: -2.0,
            dl_max: 3.0,
        };
        assert_eq!(g[6], space().evaluate(&d).unwrap());
        // Without the elastica: the same PRBM numbers, NaN errors.
        let fast = DesignSpace {
            prbm_error: false,
            ..space()
        }
        .evaluate(&d)
        .unwrap();
        assert_eq!(fast.joint_k_max, g[6].joint_k_max);
        assert!(fast.prbm_force_error.is_nan() && fast.exact_samples == 0);
    }

    #[test]
    fn design_space_refuses_bad_input_before_work() {
        let d = Design {
            l_b: 2.0,
            phi: 0.7,
            ei: 3.0,
            pulley_radius: 1.0,
            dl_min: -1.0,
            dl_max: 5.0,
        };
        let bad_d = [
            Design { ei: -1.0, ..d },
            Design {
                pulley_radius: f64::NAN,
                ..d
            },
            Design { dl_min: 5.0, ..d },
            Design {
                dl_max: f64::INFINITY,
                ..d
            },
            Design { l_b: 0.0, ..d },
        ];
        for b in bad_d {
            assert!(space().evaluate(&b).is_err(), "{b:?}");
        }
        for s in [
            DesignSpace { c: 0.0, ..space() },
            DesignSpace {
                dl_samples: 1,
                ..space()
            },
            DesignSpace {
                dl_samples: MAX_DL_SAMPLES + 1,
                ..space()
            },
        ] {
            assert!(s.evaluate(&d).is_err());
        }
        let big = vec![1.0; 1 << 20];
        assert!(matches!(
            space().run(&big, &big, &big, &[1.0], &[[0.0, 1.0]], 1_000_000),
            Err(VsmError::OutOfRange {
                name: "designs",
                ..
            })
        ));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn design_space_never_panics(
            lb in any::<f64>(), ph in any::<f64>(), ei in any::<f64>(), r in any::<f64>(),
            lo in any::<f64>(), hi in any::<f64>(), n in 0u32..5,
        ) {
            let s = DesignSpace { c: 10.0, dl_samples: n, prbm_error: true };
            let _ = s.evaluate(&Design { l_b: lb, phi: ph, ei, pulley_radius: r, dl_min: lo, dl_max: hi });
        }
    }
}
