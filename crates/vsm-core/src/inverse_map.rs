//! The inverse joint-stiffness map as a value: target joint stiffness → carriage position.
//!
//! dτ/dΔ of the belt–idler–beam VSM is not monotone in dl (it peaks a little right of the neutral
//! position, where the belt is flattest, and falls on both sides), so the inverse is taken on the
//! monotone branch between the softest and the stiffest setting of the carriage range. A
//! [`StiffnessMap`] samples that branch once, per mechanism; each [`StiffnessMap::dl_for`] then
//! brackets the root between two neighbouring samples and refines it by Brent's method, instead of
//! re-sampling the whole range for every joint of every waypoint.

use crate::antagonistic::AntagonisticVsm;
use crate::belt_idler::BeltIdlerVsm;
use crate::error::{finite, SolveStatus, VsmError};
use crate::roots::brent;

/// The carriage position that gives a target joint stiffness ([`StiffnessMap::dl_for`], [`BeltIdlerVsm::dl_for_joint_stiffness`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlSolution {
    /// Carriage position. Unit: \[m\].
    pub dl: f64,
    /// The joint stiffness reached there. Unit: \[N·m/rad\].
    pub stiffness: f64,
    /// Function evaluations of the root search.
    pub evaluations: u32,
    /// How the root search ended.
    pub status: SolveStatus,
}

/// The sampled monotone branch of dτ/dΔ(dl) of one mechanism and its inverse
/// ([`BeltIdlerVsm::stiffness_map`], [`crate::AntagonisticVsm::stiffness_map`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StiffnessMap {
    mechanism: Mechanism,
    /// Carriage samples on the branch, ascending. Unit: \[m\].
    dl: Vec<f64>,
    /// Joint stiffness at each sample (strictly monotone). Unit: \[N·m/rad\].
    k: Vec<f64>,
}

/// The joint whose map it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Mechanism {
    /// One belt–idler–beam mechanism (one-sided, preloaded).
    OneSided(BeltIdlerVsm),
    /// The agonist/antagonist pair at symmetric settings.
    Antagonistic(AntagonisticVsm),
}

impl Mechanism {
    fn stiffness(&self, dl: f64) -> Result<f64, VsmError> {
        Ok(match self {
            Mechanism::OneSided(v) => v.joint_stiffness(dl)?.stiffness,
            Mechanism::Antagonistic(p) => p.joint_stiffness(dl)?.stiffness,
        })
    }

    fn neutral_dl(&self) -> f64 {
        match self {
            Mechanism::OneSided(v) => v.neutral_dl(),
            Mechanism::Antagonistic(p) => p.span().neutral_dl(),
        }
    }
}

impl StiffnessMap {
    /// Samples dτ/dΔ of `mechanism` at `samples` points over \[`dl_min`, `dl_max`\] (plus, for
    /// one mechanism, the neutral position when inside), and keeps the monotone branch between the
    /// smallest and the largest value.
    pub(crate) fn build(
        mechanism: Mechanism,
        dl_min: f64,
        dl_max: f64,
        samples: u32,
    ) -> Result<Self, VsmError> {
        finite("dl_min", dl_min)?;
        finite("dl_max", dl_max)?;
        if dl_min >= dl_max {
            return Err(VsmError::EmptyInterval {
                name: "dl",
                min: dl_min,
                max: dl_max,
            });
        }
        if !(3..=100_000).contains(&samples) {
            return Err(VsmError::OutOfRange {
                name: "samples",
                value: f64::from(samples),
                min: 3.0,
                max: 100_000.0,
            });
        }
        let mut grid: Vec<f64> = (0..samples)
            .map(|i| dl_min + (dl_max - dl_min) * f64::from(i) / f64::from(samples - 1))
            .collect();
        let neutral = mechanism.neutral_dl();
        // The pair's stiffness halves exactly at the neutral position (no preload: each span acts on
        // one side only), a point, not a branch: it is not sampled there.
        let one_sided = matches!(mechanism, Mechanism::OneSided(_));
        if one_sided && neutral > dl_min && neutral < dl_max {
            grid.push(neutral);
            grid.sort_by(f64::total_cmp);
            grid.dedup();
        }
        let mut k = Vec::with_capacity(grid.len());
        for &d in &grid {
            k.push(mechanism.stiffness(d)?);
        }
        let (mut i_lo, mut i_hi) = (0, 0);
        for (i, v) in k.iter().enumerate() {
            if *v < k[i_lo] {
                i_lo = i;
            }
            if *v > k[i_hi] {
                i_hi = i;
            }
        }
        let (a, b) = (i_lo.min(i_hi), i_lo.max(i_hi));
        let dl: Vec<f64> = grid[a..=b].to_vec();
        let k: Vec<f64> = k[a..=b].to_vec();
        let up = k.last() > k.first();
        for (w, d) in k.windows(2).zip(&dl[1..]) {
            if (w[1] > w[0]) != up || w[1] == w[0] {
                return Err(VsmError::NonMonotoneBranch {
                    dl_min: dl[0],
                    dl_max: dl[dl.len() - 1],
                    dl_turn: *d,
                });
            }
        }
        if dl.len() < 2 {
            return Err(VsmError::NonMonotoneBranch {
                dl_min,
                dl_max,
                dl_turn: grid[a],
            });
        }
        Ok(Self { mechanism, dl, k })
    }

    /// The map with the flat ends of the branch cut off: samples are dropped from either end while
    /// the local slope |Δk/Δdl| between neighbours is below `fraction` times the branch's mean
    /// slope. Near the stiffest setting dτ/dΔ peaks (dk/ddl = 0), so there a 1 % change of the
    /// requested stiffness can move the carriage across half its travel; without those ends every
    /// change of k moves the carriage by at most |Δk| / (fraction · mean slope).
    ///
    /// # Errors
    /// [`VsmError::OutOfRange`] for `fraction` outside [0, 1); [`VsmError::NonMonotoneBranch`] when
    /// fewer than two samples would remain.
    pub fn without_flat_ends(mut self, fraction: f64) -> Result<Self, VsmError> {
        if !(0.0..1.0).contains(&fraction) {
            return Err(VsmError::OutOfRange {
                name: "fraction",
                value: fraction,
                min: 0.0,
                max: 1.0,
            });
        }
        let n = self.dl.len();
        let mean = (self.k[n - 1] - self.k[0]).abs() / (self.dl[n - 1] - self.dl[0]);
        let slope = |i: usize| (self.k[i + 1] - self.k[i]).abs() / (self.dl[i + 1] - self.dl[i]);
        let (mut a, mut b) = (0, n - 1);
        while a + 1 < b && slope(a) < fraction * mean {
            a += 1;
        }
        while b > a + 1 && slope(b - 1) < fraction * mean {
            b -= 1;
        }
        if b <= a {
            return Err(VsmError::NonMonotoneBranch {
                dl_min: self.dl[0],
                dl_max: self.dl[n - 1],
                dl_turn: self.dl[a],
            });
        }
        self.dl = self.dl[a..=b].to_vec();
        self.k = self.k[a..=b].to_vec();
        Ok(self)
    }

    /// Smallest joint stiffness on the branch. Unit: \[N·m/rad\].
    #[must_use]
    pub fn k_min(&self) -> f64 {
        self.k.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Largest joint stiffness on the branch. Unit: \[N·m/rad\].
    #[must_use]
    pub fn k_max(&self) -> f64 {
        self.k.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The carriage interval of the branch (ascending). Unit: \[m\].
    #[must_use]
    pub fn dl_range(&self) -> (f64, f64) {
        (self.dl[0], self.dl[self.dl.len() - 1])
    }

    /// The carriage position of the softest setting. Unit: \[m\].
    #[must_use]
    pub fn dl_at_k_min(&self) -> f64 {
        if self.k[0] < self.k[self.k.len() - 1] {
            self.dl[0]
        } else {
            self.dl[self.dl.len() - 1]
        }
    }

    /// The sampled branch: carriage positions \[m\] and joint stiffnesses \[N·m/rad\].
    #[must_use]
    pub fn samples(&self) -> (&[f64], &[f64]) {
        (&self.dl, &self.k)
    }

    /// The carriage position on the branch whose joint stiffness is `k` \[N·m/rad\]: the bracketing
    /// pair of samples, then Brent's method to 1e-12 in dl.
    ///
    /// # Errors
    /// Non-finite `k`; [`VsmError::JointStiffnessOutOfRange`] outside \[k_min, k_max\].
    pub fn dl_for(&self, k: f64) -> Result<DlSolution, VsmError> {
        finite("k", k)?;
        let (lo, hi) = (self.k_min(), self.k_max());
        if !(k >= lo && k <= hi) {
            return Err(VsmError::JointStiffnessOutOfRange {
                k,
                min: lo,
                max: hi,
            });
        }
        // Exact sample hits (the ends above all) need no search.
        if let Some(i) = self.k.iter().position(|v| *v == k) {
            return Ok(DlSolution {
                dl: self.dl[i],
                stiffness: k,
                evaluations: 0,
                status: SolveStatus::Converged,
            });
        }
        let i = self
            .k
            .windows(2)
            .position(|w| k >= w[0].min(w[1]) && k <= w[0].max(w[1]))
            .unwrap_or(0);
        let (a, b) = (self.dl[i], self.dl[i + 1]);
        let f = |d: f64| self.mechanism.stiffness(d).map_or(f64::NAN, |v| v - k);
        let tol = 1e-12 * (1.0 + a.abs().max(b.abs()));
        Ok(match brent(f, a, b, tol, 200) {
            Some(r) => DlSolution {
                dl: r.x,
                stiffness: f(r.x) + k,
                evaluations: r.evaluations,
                status: r.status,
            },
            None => DlSolution {
                dl: f64::NAN,
                stiffness: f64::NAN,
                evaluations: 0,
                status: SolveStatus::NumericalFailure,
            },
        })
    }
}

impl BeltIdlerVsm {
    /// The inverse joint-stiffness map of this (one-sided) mechanism over \[`dl_min`, `dl_max`\],
    /// sampled at `samples` (3..=100 000) points: build it once, then call
    /// [`StiffnessMap::dl_for`] per target.
    ///
    /// # Errors
    /// Non-finite or empty interval, bad `samples`, a sample without equilibrium, or
    /// [`VsmError::NonMonotoneBranch`].
    pub fn stiffness_map(
        &self,
        dl_min: f64,
        dl_max: f64,
        samples: u32,
    ) -> Result<StiffnessMap, VsmError> {
        StiffnessMap::build(Mechanism::OneSided(*self), dl_min, dl_max, samples)
    }

    /// Inverse map: a carriage position in \[`dl_min`, `dl_max`\] whose joint stiffness dτ/dΔ equals
    /// `k` \[N·m/rad\], by Brent's method on a monotone branch: a one-off
    /// convenience that samples the interval on every call (build a [`StiffnessMap`] for many targets).
    ///
    /// dτ/dΔ is not monotone in dl: it peaks a little to the right of the neutral position (the belt is
    /// flattest at the top of the ellipse) and falls on both sides. The interval is sampled at 33
    /// points to locate the peak; the search runs on the branch right of the peak,
    /// \[dl_peak, dl_max\] (the longer, falling branch in the paper's presets), when `k` lies in its
    /// range, else on the left branch \[dl_min, dl_peak\].
    ///
    /// # Errors
    /// Non-finite input, empty interval, any sampled dl without an equilibrium, or
    /// [`VsmError::JointStiffnessOutOfRange`] when neither branch reaches `k`.
    pub fn dl_for_joint_stiffness(
        &self,
        k: f64,
        dl_min: f64,
        dl_max: f64,
    ) -> Result<DlSolution, VsmError> {
        finite("k", k)?;
        finite("dl_min", dl_min)?;
        finite("dl_max", dl_max)?;
        if dl_min >= dl_max {
            return Err(VsmError::EmptyInterval {
                name: "dl",
                min: dl_min,
                max: dl_max,
            });
        }
        const SAMPLES: u32 = 33;
        let mut peak = (dl_min, f64::NEG_INFINITY);
        let (mut k_lo_end, mut k_hi_end) = (f64::NAN, f64::NAN);
        let mut overall = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..SAMPLES {
            let dl = dl_min + (dl_max - dl_min) * f64::from(i) / f64::from(SAMPLES - 1);
            let kk = self.joint_stiffness(dl)?.stiffness;
            if i == 0 {
                k_lo_end = kk;
            }
            k_hi_end = kk;
            overall = (overall.0.min(kk), overall.1.max(kk));
            if kk > peak.1 {
                peak = (dl, kk);
            }
        }
        let f = |d: f64| {
            self.joint_stiffness(d)
                .map_or(f64::NAN, |j| j.stiffness - k)
        };
        let within = |a: f64, b: f64| k >= a.min(b) && k <= a.max(b);
        let branch = if within(peak.1, k_hi_end) {
            Some((peak.0, dl_max))
        } else if within(k_lo_end, peak.1) {
            Some((dl_min, peak.0))
        } else {
            None
        };
        let Some((a, b)) = branch else {
            return Err(VsmError::JointStiffnessOutOfRange {
                k,
                min: overall.0,
                max: overall.1,
            });
        };
        if a == b {
            return Ok(DlSolution {
                dl: a,
                stiffness: peak.1,
                evaluations: 0,
                status: SolveStatus::Converged,
            });
        }
        match brent(f, a, b, 1e-12 * (1.0 + dl_max.abs()), 200) {
            Some(r) => Ok(DlSolution {
                dl: r.x,
                stiffness: f(r.x) + k,
                evaluations: r.evaluations,
                status: r.status,
            }),
            None => Ok(DlSolution {
                dl: f64::NAN,
                stiffness: f64::NAN,
                evaluations: 0,
                status: SolveStatus::NumericalFailure,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belt_idler::tests::fig8;
    use crate::presets::VsmPreset;

    #[test]
    fn inverse_map_round_trip() {
        let v = fig8();
        let r = v.joint_stiffness_range(v.neutral_dl(), 7.0, 20).unwrap();
        assert!(r.k_min < r.k_max);
        for frac in [0.1, 0.5, 0.9] {
            let k = r.k_min + frac * (r.k_max - r.k_min);
            let sol = v.dl_for_joint_stiffness(k, -2.0, 7.0).unwrap();
            assert!(sol.status.is_converged());
            assert!((v.joint_stiffness(sol.dl).unwrap().stiffness - k).abs() < 1e-8 * k);
        }
        // Values between k(neutral) and the peak (right of neutral) are reachable too.
        let peak = v.joint_stiffness_range(-2.0, 7.0, 91).unwrap();
        let k_neutral = v.joint_stiffness(v.neutral_dl()).unwrap().stiffness;
        let k = 0.5 * (k_neutral + peak.k_max);
        let sol = v.dl_for_joint_stiffness(k, -2.0, 7.0).unwrap();
        assert!((v.joint_stiffness(sol.dl).unwrap().stiffness - k).abs() < 1e-8 * k);
        assert!(matches!(
            v.dl_for_joint_stiffness(1e6, -2.0, 7.0),
            Err(VsmError::JointStiffnessOutOfRange { .. })
        ));
    }

    #[test]
    fn stiffness_map_round_trips_on_its_branch() {
        for p in [VsmPreset::fig8(), VsmPreset::fig9()] {
            let m = p.vsm.stiffness_map(p.dl_min, p.dl_max, 81).unwrap();
            let (lo, hi) = (m.k_min(), m.k_max());
            assert!(lo > 0.0 && hi > lo);
            let (d0, d1) = m.dl_range();
            for frac in [0.0, 0.01, 0.3, 0.77, 1.0] {
                let k = lo + frac * (hi - lo);
                let s = m.dl_for(k).unwrap();
                assert!(s.status.is_converged());
                assert!((d0..=d1).contains(&s.dl));
                let back = p.vsm.joint_stiffness(s.dl).unwrap().stiffness;
                assert!(
                    (back - k).abs() <= 1e-9 * k,
                    "{}: {k} -> {} -> {back}",
                    p.name,
                    s.dl
                );
            }
            assert!(matches!(
                m.dl_for(hi * 1.01),
                Err(VsmError::JointStiffnessOutOfRange { .. })
            ));
            assert!(matches!(
                m.dl_for(f64::NAN),
                Err(VsmError::NonFinite { .. })
            ));
        }
        let p = VsmPreset::fig9();
        let m = p.vsm.stiffness_map(p.dl_min, p.dl_max, 81).unwrap();
        let t = m.clone().without_flat_ends(0.25).unwrap();
        let (dl, k) = t.samples();
        let mean = (k[k.len() - 1] - k[0]).abs() / (dl[dl.len() - 1] - dl[0]);
        assert!(t.k_max() < m.k_max() && t.k_max() > 0.9 * m.k_max());
        assert!((k[1] - k[0]).abs() / (dl[1] - dl[0]) >= 0.25 * mean * 0.5);
        assert!(m.clone().without_flat_ends(1.5).is_err());
        let v = fig8();
        assert!(v.stiffness_map(1.0, 1.0, 10).is_err());
        assert!(v.stiffness_map(-2.0, 7.0, 2).is_err());
    }
}
