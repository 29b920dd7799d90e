//! The controller on its own, against an in-process quasi-static model of LINarm: no pty, no
//! simulator, no clock. Rendered stiffness (eq 7), the modes, clamping, robustness to any input,
//! and no allocation in `update`.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::{
    Controller, ControllerConfig, DeviceStatus, Measured, Mode, Setpoint, SpringModel,
};
use proptest::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use vsm_core::QuadSpring;

// ---- allocation counter (per thread, so parallel tests do not disturb each other) ----
struct Counting;
thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocs() -> u64 {
    ALLOCS.with(Cell::get)
}

/// A quasi-static LINarm: carriages follow their targets through a first-order servo with the
/// gearmotors' speed limit; the handle sits where the spring balances a hand holding it at `hand`
/// through a stiff arm `k_arm` (or, with `k_arm = 0`, a constant push `push`).
struct Plant {
    spring: QuadSpring,
    x1: f64,
    x2: f64,
    x_m: f64,
    hand: f64,
    k_arm: f64,
    push: f64,
}

impl Plant {
    fn new(x1: f64, x2: f64) -> Self {
        Self {
            spring: QuadSpring::linarm_prototype(),
            x1,
            x2,
            x_m: 0.5 * (x1 + x2),
            hand: 0.5 * (x1 + x2),
            k_arm: 0.0,
            push: 0.0,
        }
    }
    fn hand_force(&self, x: f64) -> f64 {
        self.k_arm * (self.hand - x) + self.push
    }
    fn step(&mut self, t1: f64, t2: f64, dt: f64) {
        let v_max = 0.24; // 80 RPM × 180 mm
        let servo = |x: f64, t: f64| x + ((t - x) * dt / 0.01).clamp(-v_max * dt, v_max * dt);
        self.x1 = servo(self.x1, t1);
        self.x2 = servo(self.x2, t2);
        // Handle: root of f_q(x − x_e, l_q) + f_hand(x) = 0 by bisection over the spring's stroke.
        let x_e = 0.5 * (self.x1 + self.x2);
        let l_q = self.x2 - self.x1;
        let reach = self.spring.l_t_max() - 0.5 * l_q;
        let g = |x: f64| SpringModel::force(&self.spring, x - x_e, l_q) + self.hand_force(x);
        let (mut lo, mut hi) = (x_e - reach + 1e-9, x_e + reach - 1e-9);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if g(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        self.x_m = 0.5 * (lo + hi);
    }
    fn measured(&self, t: f64) -> Measured {
        Measured {
            t,
            x1: self.x1,
            x2: self.x2,
            x_m: self.x_m,
            status: DeviceStatus {
                homed: true,
                enabled: true,
                ..Default::default()
            },
            ..Default::default()
        }
    }
}

fn settle(ctl: &mut Controller, plant: &mut Plant, seconds: f64) {
    let dt = 1e-3;
    for i in 0..(seconds / dt) as usize {
        let c = ctl.update(&plant.measured(i as f64 * dt), dt);
        plant.step(c.x1, c.x2, dt);
    }
}

#[test]
fn rendered_stiffness_matches_the_request_over_the_feasible_range() {
    let x0 = 0.4;
    for k_d in [20.0, 50.0, 100.0, 200.0, 350.0, 500.0, 650.0, 800.0] {
        let mut ctl = Controller::linarm_prototype().unwrap();
        assert!(k_d < ctl.k_d_max());
        ctl.set_setpoint(Setpoint::hold(x0, k_d));
        let mut plant = Plant::new(0.35, 0.45);
        // Hold the hand 30 N/k_d away (at most 60 mm), through a stiff arm.
        let offset = (30.0 / k_d).min(0.06);
        plant.hand = x0 + offset;
        plant.k_arm = 50_000.0;
        settle(&mut ctl, &mut plant, 3.0);
        let f_hand = -SpringModel::force(
            &plant.spring,
            plant.x_m - 0.5 * (plant.x1 + plant.x2),
            plant.x2 - plant.x1,
        );
        let k = f_hand / (plant.x_m - x0);
        let rel = (k - k_d).abs() / k_d;
        assert!(rel < 0.01, "k_d {k_d}: rendered {k} ({:.3} %)", rel * 100.0);
        let tel = ctl.telemetry();
        assert!(tel.k_q > tel.k_d, "k_q exceeds k_d: {tel:?}");
        assert!(!tel.stiffness_clamped);
        // The estimate is the model's exact force here (no quantisation in this plant).
        assert!(
            (tel.force - f_hand).abs() < 1e-6 * f_hand.abs().max(1.0),
            "{} vs {f_hand}",
            tel.force
        );
    }
}

#[test]
fn infeasible_stiffness_is_clamped_to_the_largest_renderable_and_reported() {
    let mut ctl = Controller::linarm_prototype().unwrap();
    let k_max = ctl.k_d_max();
    ctl.set_setpoint(Setpoint::hold(0.4, 2.0 * k_max));
    let mut plant = Plant::new(0.35, 0.45);
    plant.hand = 0.43;
    plant.k_arm = 50_000.0;
    settle(&mut ctl, &mut plant, 3.0);
    let tel = *ctl.telemetry();
    assert!(tel.stiffness_clamped);
    assert_eq!(tel.k_requested, 2.0 * k_max);
    assert!((tel.k_d - k_max).abs() < 1e-9);
    let f = -SpringModel::force(
        &plant.spring,
        plant.x_m - 0.5 * (plant.x1 + plant.x2),
        plant.x2 - plant.x1,
    );
    let k = f / (plant.x_m - 0.4);
    assert!(
        (k - k_max).abs() / k_max < 0.01,
        "rendered {k}, clamp {k_max}"
    );
}

#[test]
fn passive_mode_yields_to_a_push() {
    let mut ctl = Controller::linarm_prototype().unwrap();
    let sp = Setpoint {
        mode: Mode::Passive,
        x_ref: 0.4,
        x_anchor: 0.4,
        k_d: 500.0,
        corridor: 0.0,
    };
    ctl.set_setpoint(sp);
    let mut plant = Plant::new(0.35, 0.45);
    plant.push = 4.0;
    let x_before = plant.x_m;
    settle(&mut ctl, &mut plant, 1.0);
    // Pushed with 4 N through the 10 N·s/m damper: it moves (at the carriages' 0.24 m/s limit).
    assert!(plant.x_m - x_before > 0.1, "moved {}", plant.x_m - x_before);
    assert_eq!(ctl.telemetry().k_d, 0.0);
    assert_eq!(ctl.telemetry().k_c, 0.0);
}

#[test]
fn corrective_mode_is_free_inside_the_corridor_and_stiff_outside() {
    let k_d = 400.0;
    let w = 0.02;
    for (offset, expect_force) in [(0.01, 0.0), (0.05, k_d * (0.05 - w))] {
        let mut ctl = Controller::linarm_prototype().unwrap();
        ctl.set_setpoint(Setpoint {
            mode: Mode::Corrective,
            x_ref: 0.4,
            x_anchor: 0.4,
            k_d,
            corridor: w,
        });
        let mut plant = Plant::new(0.35, 0.45);
        plant.hand = 0.4 + offset;
        plant.k_arm = 50_000.0;
        settle(&mut ctl, &mut plant, 4.0);
        let f = ctl.telemetry().force;
        assert!(
            (f - expect_force).abs() < 0.03 * expect_force.max(1.0),
            "offset {offset}: force {f}, expected {expect_force}"
        );
    }
}

#[test]
fn resistive_mode_anchors_at_the_movement_start() {
    let mut ctl = Controller::linarm_prototype().unwrap();
    // The reference has moved on to 0.45, but the resistive spring is anchored at 0.35.
    ctl.set_setpoint(Setpoint {
        mode: Mode::Resistive,
        x_ref: 0.45,
        x_anchor: 0.35,
        k_d: 200.0,
        corridor: 0.0,
    });
    let mut plant = Plant::new(0.30, 0.40);
    plant.hand = 0.42;
    plant.k_arm = 50_000.0;
    settle(&mut ctl, &mut plant, 3.0);
    let tel = ctl.telemetry();
    assert_eq!(tel.x_d, 0.35);
    assert!(
        (tel.force - 200.0 * (plant.x_m - 0.35)).abs() < 0.2,
        "{tel:?}"
    );
}

#[test]
fn equilibrium_beyond_reach_is_clamped_and_reported() {
    let mut ctl = Controller::linarm_prototype().unwrap();
    ctl.set_setpoint(Setpoint::hold(0.79, 300.0));
    let mut plant = Plant::new(0.35, 0.45);
    settle(&mut ctl, &mut plant, 0.2);
    let tel = ctl.telemetry();
    assert!(tel.reach_clamped);
    let c = ctl.update(&plant.measured(1.0), 1e-3);
    assert!(c.x2 <= ctl.config().carriage_max + 1e-12, "{c:?}");
}

#[test]
fn mode_change_keeps_the_equilibrium_continuous() {
    let mut ctl = Controller::linarm_prototype().unwrap();
    ctl.set_setpoint(Setpoint::hold(0.4, 300.0));
    let mut plant = Plant::new(0.35, 0.45);
    settle(&mut ctl, &mut plant, 1.0);
    let before = ctl.telemetry().x_e;
    ctl.set_setpoint(Setpoint {
        mode: Mode::Resistive,
        x_ref: 0.4,
        x_anchor: 0.3,
        k_d: 300.0,
        corridor: 0.0,
    });
    let _ = ctl.update(&plant.measured(1.0), 1e-3);
    // The anchor moved by 0.1 m; the equilibrium starts from where it was and moves by one
    // admittance step only (dt·k_c/b_v of the way, ≈ 1.6 %), not by the anchor's jump.
    let step = (ctl.telemetry().x_e - before).abs();
    assert!(
        step < 0.025 * 0.1,
        "jumped {before} → {}",
        ctl.telemetry().x_e
    );
}

#[test]
fn update_does_not_allocate() {
    let mut ctl = Controller::linarm_prototype().unwrap();
    let mut plant = Plant::new(0.35, 0.45);
    plant.hand = 0.42;
    plant.k_arm = 5000.0;
    let modes = Mode::ALL;
    // Warm up (nothing is lazily allocated, but be fair).
    ctl.set_setpoint(Setpoint::hold(0.4, 300.0));
    let _ = ctl.update(&plant.measured(0.0), 1e-3);
    let states: Vec<Measured> = (0..1000)
        .map(|i| {
            let s = f64::from(i) * 1e-3;
            Measured {
                x_m: 0.40 + 0.05 * (s * 7.0).sin(),
                ..plant.measured(s)
            }
        })
        .collect();
    let before = allocs();
    for (i, m) in states.iter().enumerate() {
        // Change mode and stiffness too: the pretension is re-solved.
        let mode = modes[i / 250];
        let k = 100.0 + (i % 7) as f64 * 90.0;
        ctl.set_setpoint(Setpoint {
            mode,
            x_ref: 0.4,
            x_anchor: 0.38,
            k_d: k,
            corridor: 0.01,
        });
        let c = ctl.update(m, 1e-3);
        std::hint::black_box(c);
    }
    assert_eq!(allocs() - before, 0, "update allocated");
}

#[test]
fn config_is_validated() {
    let bad = [
        ControllerConfig {
            max_ratio: 0.3,
            ..Default::default()
        },
        ControllerConfig {
            k_q_min: -1.0,
            ..Default::default()
        },
        ControllerConfig {
            k_q_min: 5000.0,
            ..Default::default()
        },
        ControllerConfig {
            max_deflection: 0.2,
            ..Default::default()
        },
        ControllerConfig {
            min_damping: 0.0,
            ..Default::default()
        },
        ControllerConfig {
            carriage_max: -1.0,
            ..Default::default()
        },
        ControllerConfig {
            nominal_dt: f64::NAN,
            ..Default::default()
        },
    ];
    for cfg in bad {
        assert!(
            Controller::new(QuadSpring::linarm_prototype(), cfg).is_err(),
            "{cfg:?}"
        );
    }
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -1.0..2.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => any::<f64>(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    /// Any input: no panic; a finite state gives finite targets inside the carriages' travel.
    #[test]
    fn any_input_never_panics_and_finite_states_give_finite_targets(
        x1 in any_f64(), x2 in any_f64(), xm in any_f64(), dt in any_f64(),
        k in any_f64(), xr in any_f64(), mode in 0u8..4,
    ) {
        let mut ctl = Controller::linarm_prototype().unwrap();
        let mode = Mode::from_code(mode).unwrap();
        ctl.set_setpoint(Setpoint { mode, x_ref: xr, x_anchor: xr, k_d: k, corridor: 0.01 });
        let m = Measured { t: 0.0, x1, x2, x_m: xm, ..Default::default() };
        for _ in 0..3 {
            let c = ctl.update(&m, dt);
            if m.is_finite() {
                prop_assert!(c.is_finite(), "{c:?}");
                prop_assert!(c.x1 >= ctl.config().carriage_min - 1e-9 && c.x2 <= ctl.config().carriage_max + 1e-9, "{c:?}");
            }
        }
    }
}
