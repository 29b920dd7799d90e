//! The simulated plant: two velocity-controlled belt carriages, the quadrangular spring (Malosio et
//! al. §II, eqs 1–6, `vsm_core::QuadSpring`), the handle with friction and end strokes, the six
//! switches, and the raw encoder counters a board reads. no_std: the host simulator
//! (`linarm_ctl::sim`) and the QEMU firmware image run this same model.

use crate::board::Encoders;
use crate::patient::PatientModel;
use linarm_proto::units::{
    HANDLE_INDEX_M, HANDLE_M_PER_COUNT, HANDLE_STROKE_M, MOTOR_M_PER_COUNT, RAIL_LENGTH_M,
};
use linarm_proto::Switches;
use vsm_core::QuadSpring;

/// Raw handle count at the index switch (an arbitrary origin, as a real counter has one).
const HANDLE_RAW_AT_INDEX: i32 = 10_000;

/// Physical parameters of the simulated device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams {
    /// The quadrangular spring (Malosio et al. §II-B; `QuadSpring::linarm_prototype()`).
    pub spring: QuadSpring,
    /// Carriage speed limit: 80 RPM × 0.18 m/rev = 0.24 m/s (Pololu 131.25:1 gearmotor). Unit: \[m/s\].
    pub carriage_speed_max: f64,
    /// Carriage velocity loop time constant (first-order). Unit: \[s\].
    pub carriage_tau: f64,
    /// Handle (and hand-grip) mass. Unit: \[kg\].
    pub handle_mass: f64,
    /// Handle viscous friction (linear bushings). Unit: \[N·s/m\].
    pub handle_viscous: f64,
    /// Handle Coulomb friction. Unit: \[N\].
    pub handle_coulomb: f64,
    /// Stiffness of the mechanical end strokes (handle stroke, spring end strokes). Unit: \[N/m\].
    pub end_stop_stiffness: f64,
    /// Damping of the mechanical end strokes. Unit: \[N·s/m\].
    pub end_stop_damping: f64,
}

impl PlantParams {
    /// The LINarm prototype (Malosio et al. §IV) with assumed handle mass and friction.
    pub fn linarm_prototype() -> Self {
        Self {
            spring: QuadSpring::linarm_prototype(),
            carriage_speed_max: 80.0 / 60.0 * 0.18,
            carriage_tau: 0.005,
            handle_mass: 0.4,
            handle_viscous: 2.0,
            handle_coulomb: 0.3,
            end_stop_stiffness: 2.0e5,
            end_stop_damping: 200.0,
        }
    }
}

/// Lowest handle position (left end of the 600 mm stroke). Unit: \[m\].
pub const HANDLE_MIN_M: f64 = (RAIL_LENGTH_M - HANDLE_STROKE_M) / 2.0;
/// Highest handle position. Unit: \[m\].
pub const HANDLE_MAX_M: f64 = HANDLE_MIN_M + HANDLE_STROKE_M;
/// Travel of the carriage switches before the end stop. Unit: \[m\].
const CARRIAGE_SWITCH_M: f64 = 1e-6;
/// Width of the handle switches' closed zones. Unit: \[m\].
const SWITCH_ZONE_M: f64 = 0.5e-3;
/// Half width of the handle index switch's closed zone: under half a handle count (0.95 mm), so
/// the raw count at its closing edge is the count of the index position itself and the firmware's
/// reference (count 0 at the edge) is exact to the count. Unit: \[m\].
const INDEX_ZONE_M: f64 = 0.4e-3;

/// True continuous state of the plant (SI, rail frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Plant {
    /// Carriage 1 position. Unit: \[m\].
    pub x1: f64,
    /// Carriage 1 velocity. Unit: \[m/s\].
    pub v1: f64,
    /// Carriage 2 position. Unit: \[m\].
    pub x2: f64,
    /// Carriage 2 velocity. Unit: \[m/s\].
    pub v2: f64,
    /// Handle position x_m. Unit: \[m\].
    pub xm: f64,
    /// Handle velocity. Unit: \[m/s\].
    pub vm: f64,
    /// Spring force on the handle (last step). Unit: \[N\].
    pub f_spring: f64,
    /// Patient's force on the handle (last step). Unit: \[N\].
    pub f_patient: f64,
    /// End-stroke force on the handle (last step). Unit: \[N\].
    pub f_end_stop: f64,
}

impl Plant {
    /// Spring force on the handle from the true positions, with the coil springs' end strokes as a stiff
    /// contact beyond l_t,max. Unit: \[N\].
    fn spring_force(p: &PlantParams, x1: f64, x2: f64, xm: f64, vm: f64) -> (f64, f64) {
        let t = p.spring.triangular();
        let lmax = p.spring.l_t_max();
        let l1 = xm - x1; // span to V1: pulls the handle towards V1 (−x)
        let l2 = x2 - xm; // span to V2: pulls towards V2 (+x)
        let f = t.force_unchecked(l2) - t.force_unchecked(l1);
        let mut stop = 0.0;
        if l1 > lmax {
            stop -= p.end_stop_stiffness * (l1 - lmax) + p.end_stop_damping * vm.max(0.0);
        }
        if l2 > lmax {
            stop += p.end_stop_stiffness * (l2 - lmax) - p.end_stop_damping * vm.min(0.0);
        }
        (f, stop)
    }

    /// Advances by `dt` \[s\] with carriage velocity commands `u1`, `u2` \[m/s\] (0 when braked).
    pub fn step(
        &mut self,
        p: &PlantParams,
        dt: f64,
        u1: f64,
        u2: f64,
        patient: &PatientModel,
        t_s: f64,
    ) {
        let vmax = p.carriage_speed_max;
        let a = (dt / p.carriage_tau.max(dt)).min(1.0);
        self.v1 += (u1.clamp(-vmax, vmax) - self.v1) * a;
        self.v2 += (u2.clamp(-vmax, vmax) - self.v2) * a;
        self.x1 = (self.x1 + self.v1 * dt).clamp(0.0, RAIL_LENGTH_M);
        self.x2 = (self.x2 + self.v2 * dt).clamp(0.0, RAIL_LENGTH_M);
        if self.x1 <= 0.0 || self.x1 >= RAIL_LENGTH_M {
            self.v1 = 0.0;
        }
        if self.x2 <= 0.0 || self.x2 >= RAIL_LENGTH_M {
            self.v2 = 0.0;
        }
        let (f_spring, mut stop) = Self::spring_force(p, self.x1, self.x2, self.xm, self.vm);
        if self.xm < HANDLE_MIN_M {
            stop += p.end_stop_stiffness * (HANDLE_MIN_M - self.xm)
                - p.end_stop_damping * self.vm.min(0.0);
        }
        if self.xm > HANDLE_MAX_M {
            stop -= p.end_stop_stiffness * (self.xm - HANDLE_MAX_M)
                + p.end_stop_damping * self.vm.max(0.0);
        }
        let f_patient = patient.force(t_s, self.xm, self.vm);
        let friction = -p.handle_viscous * self.vm - p.handle_coulomb * libm::tanh(self.vm / 1e-3);
        let acc = (f_spring + stop + f_patient + friction) / p.handle_mass.max(1e-3);
        self.vm += acc * dt; // semi-implicit Euler
        self.xm += self.vm * dt;
        self.f_spring = f_spring;
        self.f_patient = f_patient;
        self.f_end_stop = stop;
    }

    /// At rest at carriage positions `x1`, `x2` and handle position `xm`. Unit: \[m\].
    pub fn at_rest(x1: f64, x2: f64, xm: f64) -> Self {
        Self {
            x1,
            x2,
            xm,
            ..Self::default()
        }
    }

    /// The raw encoder counters a board reads: the motor counters 0 at x = 0 (0.02 mm per count),
    /// the handle counter with an arbitrary origin (0.95 mm per count), rounded to the count.
    pub fn encoders(&self) -> Encoders {
        let count = |x: f64, res: f64, base: i32| -> i32 {
            let c = libm::round(x / res).clamp(-1e9, 1e9);
            #[allow(clippy::cast_possible_truncation)]
            let c = c as i32;
            c.saturating_add(base)
        };
        Encoders {
            motor1: count(self.x1, MOTOR_M_PER_COUNT, 0),
            motor2: count(self.x2, MOTOR_M_PER_COUNT, 0),
            handle: count(
                self.xm - HANDLE_INDEX_M,
                HANDLE_M_PER_COUNT,
                HANDLE_RAW_AT_INDEX,
            ),
        }
    }

    /// Spring force on the handle from true positions (no end strokes). Unit: \[N\].
    pub fn spring_force_now(&self, p: &PlantParams) -> f64 {
        Self::spring_force(p, self.x1, self.x2, self.xm, self.vm).0
    }

    /// True restoring stiffness k_q,d at the true (d_q, l_q) (Malosio et al. eq 6). Unit: \[N/m\].
    pub fn stiffness_now(&self, p: &PlantParams) -> f64 {
        let t = p.spring.triangular();
        t.stiffness_unchecked(self.xm - self.x1) + t.stiffness_unchecked(self.x2 - self.xm)
    }

    /// [`Plant::step`] with the board's motor drives (fractions of full speed, as
    /// [`Board::set_motor`](crate::Board::set_motor) receives them): u = drive ·
    /// [`PlantParams::carriage_speed_max`].
    pub fn step_drive(
        &mut self,
        p: &PlantParams,
        dt: f64,
        drive: [f32; 2],
        patient: &PatientModel,
        t_s: f64,
    ) {
        let [d1, d2] = drive;
        let vmax = p.carriage_speed_max;
        self.step(
            p,
            dt,
            f64::from(d1) * vmax,
            f64::from(d2) * vmax,
            patient,
            t_s,
        );
    }

    /// The six microswitches from the true positions.
    pub fn switches(&self, p: &PlantParams) -> Switches {
        let mut s = Switches::EMPTY;
        // The carriage switches close against the mechanical end stops (the homing references).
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
            (self.xm - HANDLE_INDEX_M).abs() <= INDEX_ZONE_M,
        );
        let lmax = p.spring.l_t_max();
        s.set(
            Switches::SPRING_END,
            self.xm - self.x1 >= lmax || self.x2 - self.xm >= lmax,
        );
        s
    }
}
