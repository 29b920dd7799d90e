//! Patient models: the force a hand applies to the handle (the simulated plant's load; no_std).

/// A back-and-forth minimum-jerk reaching profile (Flash & Hogan 1985): `start_m` → `end_m` in
/// `duration_s`, rest `rest_s`, back, rest, repeated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachingProfile {
    /// Start of each reach. Unit: \[m\] (rail frame).
    pub start_m: f64,
    /// End of each reach. Unit: \[m\] (rail frame).
    pub end_m: f64,
    /// Duration of one movement. Unit: \[s\].
    pub duration_s: f64,
    /// Rest at each end. Unit: \[s\].
    pub rest_s: f64,
    /// When the first movement starts (simulated time). Unit: \[s\].
    pub t0_s: f64,
}

impl ReachingProfile {
    /// Desired hand position at simulated time `t_s`. Unit: \[m\].
    pub fn position(&self, t_s: f64) -> f64 {
        let d = self.duration_s.max(1e-6);
        let r = self.rest_s.max(0.0);
        let cycle = 2.0 * (d + r);
        let tau = libm::fmod((t_s - self.t0_s).max(0.0), cycle);
        let mj = |s: f64| {
            let s = s.clamp(0.0, 1.0);
            s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        };
        let (a, b) = (self.start_m, self.end_m);
        if tau < d {
            a + (b - a) * mj(tau / d)
        } else if tau < d + r {
            b
        } else if tau < 2.0 * d + r {
            b + (a - b) * mj((tau - d - r) / d)
        } else {
            a
        }
    }
}

/// What the patient's hand does to the handle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PatientModel {
    /// Hand off the handle: no force.
    Free,
    /// A constant push. Unit: \[N\] (+x).
    Push {
        /// The force. Unit: \[N\].
        force_n: f64,
    },
    /// The hand holds the handle at `x_m` through a spring–damper (arm impedance).
    Held {
        /// Where the hand stays. Unit: \[m\].
        x_m: f64,
        /// Arm stiffness. Unit: \[N/m\].
        k: f64,
        /// Arm damping. Unit: \[N·s/m\].
        c: f64,
    },
    /// The hand follows a reaching profile through a spring–damper.
    Reaching {
        /// The profile the hand tries to follow.
        profile: ReachingProfile,
        /// Arm stiffness. Unit: \[N/m\].
        k: f64,
        /// Arm damping. Unit: \[N·s/m\].
        c: f64,
    },
}

impl PatientModel {
    /// Force on the handle at time `t_s` with the handle at `x` \[m\] moving at `v` \[m/s\]. Unit: \[N\].
    pub fn force(&self, t_s: f64, x: f64, v: f64) -> f64 {
        match *self {
            Self::Free => 0.0,
            Self::Push { force_n } => force_n,
            Self::Held { x_m, k, c } => k * (x_m - x) - c * v,
            Self::Reaching { profile, k, c } => {
                let xd = profile.position(t_s);
                let h = 1e-3;
                let vd = (profile.position(t_s + h) - profile.position(t_s - h)) / (2.0 * h);
                k * (xd - x) + c * (vd - v)
            }
        }
    }
}
