//! The simulated LINarm inside the QEMU image: two velocity-servoed belt carriages, the
//! quadrangular spring, the handle with friction and end strokes, the six switches, the encoders.
//!
//! The same model as the host simulator's plant (`linarm_ctl::sim`, `docs/protocol.md` §9), in
//! `no_std` f64 with `libm`: the handle force is `vsm_core::QuadSpring`'s (Malosio et al. eq 5: the
//! difference of the two triangular springs' forces, eq 2) with the prototype's springs (§IV).

use linarm_proto::units::{HANDLE_INDEX_M, HANDLE_STROKE_M, RAIL_LENGTH_M};
use linarm_proto::Switches;
use vsm_core::QuadSpring;

/// Carriage speed at full drive: 80 RPM × 0.18 m/rev (Pololu 131.25:1 gearmotor). Unit: \[m/s\].
pub const CARRIAGE_SPEED_MAX: f64 = 80.0 / 60.0 * 0.18;
/// Carriage velocity loop time constant (first order). Unit: \[s\].
const CARRIAGE_TAU: f64 = 0.005;
/// Handle (and grip) mass. Unit: \[kg\].
const HANDLE_MASS: f64 = 0.4;
/// Handle viscous friction. Unit: \[N·s/m\].
const HANDLE_VISCOUS: f64 = 2.0;
/// Handle Coulomb friction (tanh-smoothed over 1 mm/s). Unit: \[N\].
const HANDLE_COULOMB: f64 = 0.3;
/// Stiffness and damping of the mechanical end strokes. Units: \[N/m\], \[N·s/m\].
const END_STOP_K: f64 = 2.0e5;
const END_STOP_C: f64 = 200.0;
/// Lowest and highest handle position (the 600 mm stroke centred on the rail). Unit: \[m\].
const HANDLE_MIN_M: f64 = (RAIL_LENGTH_M - HANDLE_STROKE_M) / 2.0;
const HANDLE_MAX_M: f64 = HANDLE_MIN_M + HANDLE_STROKE_M;
/// Travel of the carriage switches before the end stop; width of the handle switches' zones. Unit: \[m\].
const CARRIAGE_SWITCH_M: f64 = 1e-6;
const SWITCH_ZONE_M: f64 = 0.5e-3;
/// Longest integration step; a longer interval is cut into equal sub-steps. Unit: \[s\].
pub const MAX_STEP_S: f64 = 100e-6;

/// Encoder resolutions (Malosio et al. §IV): 0.02 mm per motor count, 0.95 mm per handle count.
const MOTOR_M_PER_COUNT: f64 = linarm_proto::units::MOTOR_M_PER_COUNT;
const HANDLE_M_PER_COUNT: f64 = linarm_proto::units::HANDLE_M_PER_COUNT;

/// The true continuous state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant {
    /// Carriage positions and velocities. Units: \[m\], \[m/s\].
    pub x1: f64,
    v1: f64,
    /// Carriage 2.
    pub x2: f64,
    v2: f64,
    /// Handle position and velocity. Units: \[m\], \[m/s\].
    pub xm: f64,
    vm: f64,
    /// Encoder origins: the power-on positions (raw counters start at 0 there). Unit: \[m\].
    origin: (f64, f64, f64),
    /// Velocity commands from the motor drives. Unit: \[m/s\].
    u: (f64, f64),
    /// LINarm's spring (`QuadSpring::linarm_prototype`).
    spring: QuadSpring,
}

impl Plant {
    /// Power-on pose: carriages somewhere along the rail (not at their switches, so homing has to
    /// find them), the handle resting between them where the springs balance.
    pub fn power_on() -> Self {
        let (x1, x2) = (0.25, 0.55);
        let xm = 0.5 * (x1 + x2);
        Self {
            x1,
            v1: 0.0,
            x2,
            v2: 0.0,
            xm,
            vm: 0.0,
            origin: (x1, x2, xm),
            u: (0.0, 0.0),
            spring: QuadSpring::linarm_prototype(),
        }
    }

    /// A motor drive: `drive` in \[−1, 1\] of full speed (clamped; NaN brakes).
    pub fn set_drive(&mut self, motor2: bool, drive: f32) {
        let d = if drive.is_finite() {
            f64::from(drive.clamp(-1.0, 1.0))
        } else {
            0.0
        };
        if motor2 {
            self.u.1 = d * CARRIAGE_SPEED_MAX;
        } else {
            self.u.0 = d * CARRIAGE_SPEED_MAX;
        }
    }

    /// Advances by `dt` \[s\] in sub-steps of at most [`MAX_STEP_S`], the patient's hand off the
    /// handle (the QEMU device has no patient).
    pub fn advance(&mut self, dt: f64) {
        if dt.is_nan() || dt <= 0.0 {
            return;
        }
        let n = libm::ceil(dt / MAX_STEP_S).min(10_000.0);
        let h = dt / n;
        let mut i = 0.0;
        while i < n {
            self.step(h);
            i += 1.0;
        }
    }

    /// One semi-implicit Euler step of `h` \[s\].
    fn step(&mut self, h: f64) {
        let a = (h / CARRIAGE_TAU.max(h)).min(1.0);
        let vmax = CARRIAGE_SPEED_MAX;
        self.v1 += (self.u.0.clamp(-vmax, vmax) - self.v1) * a;
        self.v2 += (self.u.1.clamp(-vmax, vmax) - self.v2) * a;
        self.x1 = (self.x1 + self.v1 * h).clamp(0.0, RAIL_LENGTH_M);
        self.x2 = (self.x2 + self.v2 * h).clamp(0.0, RAIL_LENGTH_M);
        if self.x1 <= 0.0 || self.x1 >= RAIL_LENGTH_M {
            self.v1 = 0.0;
        }
        if self.x2 <= 0.0 || self.x2 >= RAIL_LENGTH_M {
            self.v2 = 0.0;
        }
        // Handle force: V2's span pulls towards +x, V1's towards −x (eq 5), plus the coil springs'
        // end strokes beyond l_t,max and the handle's stroke ends as stiff contacts.
        let t = self.spring.triangular();
        let lmax = self.spring.l_t_max();
        let (l1, l2) = (self.xm - self.x1, self.x2 - self.xm);
        let f_spring = t.force_unchecked(l2) - t.force_unchecked(l1);
        let mut stop = 0.0;
        if l1 > lmax {
            stop -= END_STOP_K * (l1 - lmax) + END_STOP_C * self.vm.max(0.0);
        }
        if l2 > lmax {
            stop += END_STOP_K * (l2 - lmax) - END_STOP_C * self.vm.min(0.0);
        }
        if self.xm < HANDLE_MIN_M {
            stop += END_STOP_K * (HANDLE_MIN_M - self.xm) - END_STOP_C * self.vm.min(0.0);
        }
        if self.xm > HANDLE_MAX_M {
            stop -= END_STOP_K * (self.xm - HANDLE_MAX_M) + END_STOP_C * self.vm.max(0.0);
        }
        let friction = -HANDLE_VISCOUS * self.vm - HANDLE_COULOMB * libm::tanh(self.vm / 1e-3);
        let acc = (f_spring + stop + friction) / HANDLE_MASS;
        self.vm += acc * h;
        self.xm += self.vm * h;
    }

    /// Raw encoder counters (0 at the power-on pose, positive toward +x, rounded to the count).
    pub fn encoders(&self) -> (i32, i32, i32) {
        let count = |x: f64, o: f64, res: f64| libm::round((x - o) / res) as i32;
        (
            count(self.x1, self.origin.0, MOTOR_M_PER_COUNT),
            count(self.x2, self.origin.1, MOTOR_M_PER_COUNT),
            count(self.xm, self.origin.2, HANDLE_M_PER_COUNT),
        )
    }

    /// The six microswitches from the true positions (closed = set).
    pub fn switches(&self) -> Switches {
        let mut s = Switches::EMPTY;
        s.set(Switches::V1_HOME, self.x1 <= CARRIAGE_SWITCH_M);
        s.set(
            Switches::V2_HOME,
            self.x2 >= RAIL_LENGTH_M - CARRIAGE_SWITCH_M,
        );
        s.set(
            Switches::HANDLE_MIN,
            self.xm <= HANDLE_MIN_M + SWITCH_ZONE_M,
        );
        s.set(
            Switches::HANDLE_MAX,
            self.xm >= HANDLE_MAX_M - SWITCH_ZONE_M,
        );
        s.set(
            Switches::HANDLE_INDEX,
            libm::fabs(self.xm - HANDLE_INDEX_M) <= SWITCH_ZONE_M,
        );
        let lmax = self.spring.l_t_max();
        s.set(
            Switches::SPRING_END,
            self.xm - self.x1 >= lmax || self.x2 - self.xm >= lmax,
        );
        s
    }
}
