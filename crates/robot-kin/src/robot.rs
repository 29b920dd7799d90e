//! The robot's parameters: two links of lengths L1 and L2 (Nelson et al. 2020, §3–4, Fig. 3).

use crate::error::{check_finite, KinError};

/// The redundant 4-DOF double-differential robot of Nelson, Nouaille & Poisson (2020).
///
/// Two serial links joined by actuated differentials (universal joints):
/// T = Rz(θ1) Rx(θ2) Sy(L1) Rz(θ3) Ry(θ4) Sx(L2) (eq. 1–2). The base differential drives (θ1, θ2),
/// the elbow differential (θ3, θ4); the motors drive the differentials' inputs ϕ (eq. 17).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    l1: f64,
    l2: f64,
}

impl Robot {
    /// A robot with upper link `l1` and forearm link `l2`. Unit: \[m\].
    ///
    /// # Errors
    /// [`KinError::NonFinite`] or [`KinError::NonPositiveLength`] for a length that is not a finite
    /// positive number.
    pub fn new(l1: f64, l2: f64) -> Result<Self, KinError> {
        check_finite("l1", &[l1])?;
        check_finite("l2", &[l2])?;
        if l1 <= 0.0 {
            return Err(KinError::NonPositiveLength {
                name: "l1",
                value: l1,
            });
        }
        if l2 <= 0.0 {
            return Err(KinError::NonPositiveLength {
                name: "l2",
                value: l2,
            });
        }
        Ok(Self { l1, l2 })
    }

    /// The paper's examples: L1 = L2 = 1 (Nelson et al. 2020, §8).
    pub fn paper() -> Self {
        Self { l1: 1.0, l2: 1.0 }
    }

    /// Upper link length L1 (base differential to elbow). Unit: \[m\].
    pub fn l1(&self) -> f64 {
        self.l1
    }

    /// Forearm link length L2 (elbow to end effector). Unit: \[m\].
    pub fn l2(&self) -> f64 {
        self.l2
    }

    /// Inner and outer radius of the reachable shell, |L1 − L2| and L1 + L2. Unit: \[m\].
    pub fn reach(&self) -> (f64, f64) {
        ((self.l1 - self.l2).abs(), self.l1 + self.l2)
    }
}

impl Default for Robot {
    fn default() -> Self {
        Self::paper()
    }
}
