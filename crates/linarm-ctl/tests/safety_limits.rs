//! Every pure safety function, inside, at and beyond its bound; and the supervisor's latching.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::safety::SafetyState;
use linarm_ctl::safety::{
    check_device_status, check_finite_command, check_finite_state, check_force, check_homed,
    check_position, check_positions, check_speed, check_spring_elongation, check_state_age,
    check_switches, clamp_opt, clamp_targets, rate_limit, safe_command, switch, Quantity,
};
use linarm_ctl::safety::{check_handle_moves, coil_length, frozen_handle_force, HandleWatch};
use linarm_ctl::{Command, DeviceStatus, Fault, Limits, Measured, Safety, Telemetry};

const EPS: f64 = 1e-9;

fn homed(x1: f64, x2: f64, x_m: f64) -> Measured {
    Measured::homed(1.0, x1, x2, x_m)
}

#[test]
fn position_inside_at_and_beyond() {
    let (lo, hi) = (Some(0.1), Some(0.7));
    assert!(check_position(Quantity::Handle, 0.4, lo, hi).is_ok());
    assert!(check_position(Quantity::Handle, 0.1, lo, hi).is_ok());
    assert!(check_position(Quantity::Handle, 0.7, lo, hi).is_ok());
    assert_eq!(
        check_position(Quantity::Handle, 0.7 + EPS, lo, hi),
        Err(Fault::PositionLimit {
            quantity: Quantity::Handle,
            value: 0.7 + EPS,
            min: lo,
            max: hi
        })
    );
    assert!(check_position(Quantity::Handle, 0.1 - EPS, lo, hi).is_err());
    assert!(check_position(Quantity::Handle, 1e9, None, None).is_ok());
    assert!(check_position(Quantity::Handle, f64::NAN, None, None).is_err());
}

#[test]
fn positions_of_the_prototype_stroke() {
    let l = Limits::linarm_prototype();
    assert!(check_positions(&homed(0.3, 0.5, 0.4), &l).is_ok());
    assert!(check_positions(&homed(0.0, 0.8, 0.7), &l).is_ok());
    assert!(matches!(
        check_positions(&homed(0.3, 0.5, 0.71), &l),
        Err(Fault::PositionLimit {
            quantity: Quantity::Handle,
            ..
        })
    ));
    assert!(matches!(
        check_positions(&homed(-0.001, 0.5, 0.4), &l),
        Err(Fault::PositionLimit {
            quantity: Quantity::Carriage1,
            ..
        })
    ));
    assert!(matches!(
        check_positions(&homed(0.3, 0.801, 0.4), &l),
        Err(Fault::PositionLimit {
            quantity: Quantity::Carriage2,
            ..
        })
    ));
}

#[test]
fn spring_elongation_inside_at_and_beyond() {
    let b: f64 = 0.0444;
    let max: f64 = 0.1504;
    let l_t_max = (max * max - b * b).sqrt();
    let l_q = 0.1;
    let d_at = l_t_max - 0.5 * l_q;
    assert!(check_spring_elongation(0.0, l_q, b, Some(max)).is_ok());
    assert!(check_spring_elongation(d_at - 1e-6, l_q, b, Some(max)).is_ok());
    assert!((coil_length(d_at, l_q, b) - max).abs() < 1e-12);
    assert!(check_spring_elongation(-(d_at - 1e-6), l_q, b, Some(max)).is_ok());
    match check_spring_elongation(d_at + 1e-4, l_q, b, Some(max)) {
        Err(Fault::SpringElongation { length, max: m }) => {
            assert!(length > max);
            assert_eq!(m, max);
        }
        other => panic!("{other:?}"),
    }
    assert!(check_spring_elongation(1.0, l_q, b, None).is_ok());
}

#[test]
fn force_and_speed_inside_at_and_beyond() {
    assert!(check_force(10.0, Some(50.0)).is_ok());
    assert!(check_force(50.0, Some(50.0)).is_ok());
    assert!(check_force(-50.0, Some(50.0)).is_ok());
    assert_eq!(
        check_force(-50.1, Some(50.0)),
        Err(Fault::ForceLimit {
            force: -50.1,
            max: 50.0
        })
    );
    assert!(check_force(f64::NAN, Some(50.0)).is_err());
    assert!(check_force(1e6, None).is_ok());
    assert!(check_speed(0.5, Some(1.0)).is_ok());
    assert!(check_speed(1.0, Some(1.0)).is_ok());
    assert_eq!(
        check_speed(1.01, Some(1.0)),
        Err(Fault::SpeedLimit {
            speed: 1.01,
            max: 1.0
        })
    );
    assert!(check_speed(-1.01, Some(1.0)).is_err());
}

#[test]
fn state_age_inside_at_and_beyond() {
    assert!(check_state_age(0.001, Some(0.0025)).is_ok());
    assert!(check_state_age(0.0025, Some(0.0025)).is_ok());
    assert_eq!(
        check_state_age(0.003, Some(0.0025)),
        Err(Fault::StateTimeout {
            age: 0.003,
            timeout: 0.0025
        })
    );
    assert!(check_state_age(f64::NAN, Some(0.0025)).is_err());
    assert!(check_state_age(100.0, None).is_ok());
}

#[test]
fn finite_checks() {
    assert!(check_finite_state(&homed(0.3, 0.5, 0.4)).is_ok());
    let m = Measured {
        t: f64::INFINITY,
        ..homed(0.3, 0.5, 0.4)
    };
    assert_eq!(
        check_finite_state(&m),
        Err(Fault::NonFinite {
            quantity: Quantity::Time
        })
    );
    let m = Measured {
        x2: f64::NAN,
        ..homed(0.3, 0.5, 0.4)
    };
    assert_eq!(
        check_finite_state(&m),
        Err(Fault::NonFinite {
            quantity: Quantity::Carriage2
        })
    );
    assert!(check_finite_command(&Command {
        x1: 0.1,
        x2: 0.2,
        enable: true
    })
    .is_ok());
    assert_eq!(
        check_finite_command(&Command {
            x1: 0.1,
            x2: f64::NAN,
            enable: true
        }),
        Err(Fault::NonFinite {
            quantity: Quantity::Target2
        })
    );
}

#[test]
fn homing_and_device_status() {
    let unhomed = DeviceStatus::default();
    let ok = DeviceStatus {
        homed: true,
        ..Default::default()
    };
    assert!(
        check_homed(&unhomed, false, true).is_ok(),
        "holding still is allowed unhomed"
    );
    assert_eq!(check_homed(&unhomed, true, true), Err(Fault::NotHomed));
    assert!(check_homed(&unhomed, true, false).is_ok());
    assert!(check_homed(&ok, true, true).is_ok());
    assert!(check_device_status(&ok).is_ok());
    assert_eq!(
        check_device_status(&DeviceStatus { estop: true, ..ok }),
        Err(Fault::EStop)
    );
    assert_eq!(
        check_device_status(&DeviceStatus {
            fault: true,
            fault_code: 0x10,
            ..ok
        }),
        Err(Fault::DeviceFault { code: 0x10 })
    );
}

#[test]
fn switches_inside_at_and_beyond_their_tolerance() {
    // Binary-exact numbers so that "at" is exactly at the tolerance.
    let l = Limits {
        handle_min: Some(0.125),
        switch_tolerance: Some(0.0078125),
        ..Limits::linarm_prototype()
    };
    let mut m = homed(0.3, 0.5, 0.4);
    assert!(check_switches(&m, &l).is_ok());
    m.switches[switch::HANDLE_MIN] = true;
    m.x_m = 0.125 + 0.00390625;
    assert!(check_switches(&m, &l).is_ok(), "inside");
    m.x_m = 0.125 + 0.0078125;
    assert!(check_switches(&m, &l).is_ok(), "at");
    m.x_m = 0.125 + 0.0079;
    assert!(matches!(
        check_switches(&m, &l),
        Err(Fault::SwitchInconsistent {
            switch: switch::HANDLE_MIN,
            ..
        })
    ));
    let mut m = homed(0.3, 0.5, 0.4);
    m.switches[switch::V2_HOME] = true;
    assert!(
        check_switches(&m, &l).is_err(),
        "carriage 2 far from its home switch"
    );
    assert!(check_switches(
        &m,
        &Limits {
            switch_tolerance: None,
            ..l
        }
    )
    .is_ok());
}

#[test]
fn clamps_and_rate_limits() {
    assert_eq!(clamp_opt(0.5, Some(0.0), Some(1.0)), (0.5, false));
    assert_eq!(clamp_opt(1.0, Some(0.0), Some(1.0)), (1.0, false));
    assert_eq!(clamp_opt(1.5, Some(0.0), Some(1.0)), (1.0, true));
    assert_eq!(clamp_opt(-1.5, None, Some(1.0)), (-1.5, false));
    let l = Limits::linarm_prototype();
    let inside = Command {
        x1: 0.3,
        x2: 0.5,
        enable: true,
    };
    assert_eq!(clamp_targets(&inside, &l), (inside, false));
    let at = Command {
        x1: 0.0,
        x2: 0.2,
        enable: true,
    };
    assert_eq!(clamp_targets(&at, &l), (at, false));
    let (c, moved) = clamp_targets(
        &Command {
            x1: -0.05,
            x2: 0.15,
            enable: true,
        },
        &l,
    );
    assert!(moved);
    assert!(
        (c.x1 - 0.0).abs() < 1e-12 && (c.x2 - 0.2).abs() < 1e-12,
        "pretension kept: {c:?}"
    );
    let (c, moved) = clamp_targets(
        &Command {
            x1: 0.5,
            x2: 0.3,
            enable: true,
        },
        &l,
    );
    assert!(moved && c.x1 == c.x2, "negative pretension → 0: {c:?}");
    let (c, moved) = clamp_targets(
        &Command {
            x1: 0.1,
            x2: 0.7,
            enable: true,
        },
        &l,
    );
    assert!(moved && c.x2 - c.x1 <= l.max_pretension.unwrap() + 1e-12);

    let prev = Command {
        x1: 0.3,
        x2: 0.5,
        enable: true,
    };
    let step = 0.3 * 1e-3;
    let within = Command {
        x1: 0.3 + 0.5 * step,
        x2: 0.5,
        enable: true,
    };
    assert_eq!(
        rate_limit(&prev, &within, Some(0.3), None, 1e-3),
        (within, false)
    );
    let at = Command {
        x1: 0.3 + step,
        x2: 0.5 - step,
        enable: true,
    };
    assert!(!rate_limit(&prev, &at, Some(0.3), None, 1e-3).1);
    let beyond = Command {
        x1: 0.4,
        x2: 0.5,
        enable: true,
    };
    let (c, limited) = rate_limit(&prev, &beyond, Some(0.3), None, 1e-3);
    assert!(limited && (c.x1 - (0.3 + step)).abs() < 1e-15);
    assert_eq!(
        rate_limit(&prev, &beyond, None, None, 1e-3),
        (beyond, false)
    );
}

#[test]
fn a_long_tick_never_scales_the_step_beyond_the_largest_safe_step() {
    let prev = Command {
        x1: 0.3,
        x2: 0.5,
        enable: true,
    };
    let far = Command {
        x1: 0.35,
        x2: 0.45,
        enable: true,
    };
    // After a 101 ms stall, 0.3 m/s would allow 30.3 mm: the step is held to 1 mm.
    let (c, limited) = rate_limit(&prev, &far, Some(0.3), Some(1e-3), 0.101);
    assert!(limited);
    assert!(((c.x1 - prev.x1) - 1e-3).abs() < 1e-15);
    assert!(((prev.x2 - c.x2) - 1e-3).abs() < 1e-15);
    // Inside the step both limits agree with the rate.
    let (c, _) = rate_limit(&prev, &far, Some(0.3), Some(1e-3), 1e-3);
    assert!(((c.x1 - prev.x1) - 0.3e-3).abs() < 1e-15);
    // The step limit alone, and a NaN dt (no motion, never an unlimited one).
    let (c, _) = rate_limit(&prev, &far, None, Some(2e-3), 1.0);
    assert!(((c.x1 - prev.x1) - 2e-3).abs() < 1e-15);
    let (c, _) = rate_limit(&prev, &far, Some(0.3), None, f64::NAN);
    assert_eq!((c.x1, c.x2), (prev.x1, prev.x2));
    // Beyond the step: exactly at it passes, a hair more is limited.
    let at = Command {
        x1: 0.3 + 1e-3,
        ..prev
    };
    assert!(!rate_limit(&prev, &at, Some(0.3), Some(1e-3), 0.1).1);
}

#[test]
fn safe_command_holds_measured_or_falls_back() {
    let m = homed(0.31, 0.52, 0.4);
    let last = Command {
        x1: 0.3,
        x2: 0.5,
        enable: true,
    };
    assert_eq!(
        safe_command(Some(&m), &last),
        Command {
            x1: 0.31,
            x2: 0.52,
            enable: false
        }
    );
    let bad = Measured { x1: f64::NAN, ..m };
    assert_eq!(
        safe_command(Some(&bad), &last),
        Command {
            enable: false,
            ..last
        }
    );
    assert_eq!(
        safe_command(None, &last),
        Command {
            enable: false,
            ..last
        }
    );
}

#[test]
fn any_trip_disables_latches_and_needs_explicit_reenable() {
    let mut s = Safety::new(Limits::linarm_prototype());
    let m = homed(0.35, 0.45, 0.4);
    let c = Command {
        x1: 0.35,
        x2: 0.45,
        enable: true,
    };
    // Disabled: the safe command.
    assert!(!s.step(&m, &Telemetry::default(), &c, 1e-3).command.enable);
    s.enable().unwrap();
    assert!(s.step(&m, &Telemetry::default(), &c, 1e-3).command.enable);
    let tel = Telemetry {
        force: 80.0,
        ..Default::default()
    };
    let out = s.step(&m, &tel, &c, 1e-3);
    assert_eq!(
        out.tripped,
        Some(Fault::ForceLimit {
            force: 80.0,
            max: 50.0
        })
    );
    assert!(!out.command.enable);
    assert_eq!(
        s.state(),
        SafetyState::Faulted(Fault::ForceLimit {
            force: 80.0,
            max: 50.0
        })
    );
    // The cause is gone, but the fault stays latched.
    for _ in 0..10 {
        assert!(!s.step(&m, &Telemetry::default(), &c, 1e-3).command.enable);
    }
    assert!(s.enable().is_err());
    assert!(s.clear_and_enable().is_some());
    assert!(s.step(&m, &Telemetry::default(), &c, 1e-3).command.enable);
    assert_eq!(s.counters().trips, 1);
}

#[test]
fn enabled_but_unhomed_trips() {
    let mut s = Safety::new(Limits::linarm_prototype());
    s.enable().unwrap();
    let m = Measured {
        status: DeviceStatus::default(),
        ..homed(0.35, 0.45, 0.4)
    };
    let out = s.step(
        &m,
        &Telemetry::default(),
        &Command {
            x1: 0.35,
            x2: 0.45,
            enable: true,
        },
        1e-3,
    );
    assert_eq!(out.tripped, Some(Fault::NotHomed));
}

#[test]
fn watchdog_trips_once_and_latches() {
    let mut s = Safety::new(Limits::linarm_prototype());
    s.enable().unwrap();
    assert_eq!(s.watch_state_age(0.002), None);
    assert!(matches!(
        s.watch_state_age(0.003),
        Some(Fault::StateTimeout { .. })
    ));
    assert_eq!(s.watch_state_age(0.004), None, "already latched");
    assert!(s.latched().is_some());
}

#[test]
fn stepped_commands_never_leave_the_limits() {
    // A wild controller: the supervisor keeps every command inside the limits and rate limited.
    let mut s = Safety::new(Limits {
        max_force: None,
        max_handle_speed: None,
        ..Limits::linarm_prototype()
    });
    s.enable().unwrap();
    let m = homed(0.35, 0.45, 0.4);
    let mut prev: Option<Command> = None;
    let mut x = 0.123_f64;
    for _ in 0..10_000 {
        x = (x * 3.7).fract();
        let wild = Command {
            x1: 2.0 * x - 0.5,
            x2: 1.5 - 2.0 * x,
            enable: true,
        };
        let out = s.step(&m, &Telemetry::default(), &wild, 1e-3);
        assert!(s.command_within_limits(&out.command), "{:?}", out.command);
        if let Some(p) = prev {
            assert!((out.command.x1 - p.x1).abs() <= 0.3e-3 + 1e-12);
            assert!((out.command.x2 - p.x2).abs() <= 0.3e-3 + 1e-12);
        }
        prev = Some(out.command);
    }
}

fn any_f64() -> impl proptest::strategy::Strategy<Value = f64> {
    use proptest::prelude::*;
    prop_oneof![
        8 => -1.0..2.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => any::<f64>(),
    ]
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(3000))]
    /// Whatever the state and the proposal: no panic, and an enabling command is inside the limits.
    #[test]
    fn any_state_and_proposal_give_a_safe_or_limited_command(
        x1 in any_f64(), x2 in any_f64(), xm in any_f64(), c1 in any_f64(), c2 in any_f64(),
        f in any_f64(), v in any_f64(), dt in any_f64(), is_homed in proptest::bool::ANY,
    ) {
        let mut s = Safety::new(Limits::linarm_prototype());
        s.enable().unwrap();
        let m = Measured { status: DeviceStatus { homed: is_homed, ..Default::default() }, ..homed(x1, x2, xm) };
        let tel = Telemetry { force: f, velocity: v, ..Default::default() };
        for _ in 0..3 {
            let out = s.step(&m, &tel, &Command { x1: c1, x2: c2, enable: true }, dt);
            if out.command.enable {
                proptest::prop_assert!(s.command_within_limits(&out.command), "{:?}", out.command);
            }
        }
    }
}

/// Binary-exact frozen-handle limits: 2⁻¹⁰ m × 4096 N/m + 0.5 N = 4.5 N, judged after 0.125 s.
fn frozen_limits() -> Limits {
    Limits {
        handle_resolution: 0.000_976_562_5,
        max_hold_stiffness: Some(4096.0),
        hold_force_margin: 0.5,
        min_still_time: 0.125,
        ..Limits::linarm_prototype()
    }
}

#[test]
fn frozen_handle_force_is_one_count_of_the_stiffest_hold_plus_the_margin() {
    assert_eq!(frozen_handle_force(0.000_976_562_5, 4096.0, 0.5), 4.5);
    // The prototype: 0.95 mm × 5 kN/m + 2 N.
    let l = Limits::linarm_prototype();
    let f = frozen_handle_force(
        l.handle_resolution,
        l.max_hold_stiffness.unwrap(),
        l.hold_force_margin,
    );
    assert!((f - 6.75).abs() < 1e-12, "{f}");
    // Nonsense inputs never make the bound smaller than the margin.
    assert_eq!(frozen_handle_force(-0.000_976_562_5, -1.0, -3.0), 0.0);
}

#[test]
fn frozen_handle_check_inside_at_and_beyond() {
    let l = frozen_limits();
    assert!(check_handle_moves(4.0, 0.25, &l).is_ok(), "inside");
    assert!(check_handle_moves(-4.5, 0.25, &l).is_ok(), "at");
    assert_eq!(
        check_handle_moves(4.5 + 1e-9, 0.25, &l),
        Err(Fault::HandleEncoderFrozen {
            force_change: 4.5 + 1e-9,
            max_force_change: 4.5
        }),
        "beyond"
    );
    assert!(check_handle_moves(f64::NAN, 0.25, &l).is_err(), "NaN");
    // The still time: below it nothing is judged, at it the force is judged.
    assert!(check_handle_moves(100.0, 0.124_999, &l).is_ok());
    assert!(check_handle_moves(100.0, 0.125, &l).is_err());
    // No limit, no check.
    let off = Limits {
        max_hold_stiffness: None,
        ..l
    };
    assert!(check_handle_moves(100.0, 10.0, &off).is_ok());
}

#[test]
fn handle_watch_measures_the_force_change_since_the_count_last_changed() {
    let r = 0.000_976_562_5;
    let mut w = HandleWatch::default();
    let mut m = homed(0.35, 0.45, 0.4);
    assert_eq!(w.update(&m, 1.0, r), (0.0, 0.0));
    // Still handle (less than half a count), the force moves: the largest |ΔF| is kept.
    m.t = 1.1;
    m.x_m = 0.4 + 0.4 * r;
    assert_eq!(w.update(&m, 4.0, r), (3.0, m.t - 1.0));
    m.t = 1.2;
    assert_eq!(w.update(&m, 2.0, r).0, 3.0);
    // One count: the reference restarts there.
    m.t = 1.3;
    m.x_m = 0.4 + r;
    assert_eq!(w.update(&m, 9.0, r), (0.0, 0.0));
    m.t = 1.4;
    assert_eq!(w.update(&m, 10.0, r).0, 1.0);
    // Against an end stop the handle cannot move: every state restarts the reference.
    m.switches[switch::HANDLE_MAX] = true;
    m.t = 1.5;
    assert_eq!(w.update(&m, 30.0, r), (0.0, 0.0));
    m.t = 1.6;
    assert_eq!(w.update(&m, 60.0, r), (0.0, 0.0));
    // A device-time wrap restarts it too.
    m.switches[switch::HANDLE_MAX] = false;
    m.t = 0.001;
    assert_eq!(w.update(&m, 61.0, r), (0.0, 0.0));
    w.reset();
    assert_eq!((w.force_change(), w.still_for()), (0.0, 0.0));
}

#[test]
fn a_frozen_handle_trips_the_supervisor_only_while_enabled_and_latches() {
    let l = frozen_limits();
    let cmd = Command {
        x1: 0.35,
        x2: 0.45,
        enable: true,
    };
    let run = |s: &mut Safety, from_ms: u32, ticks: u32, df_per_tick: f64| {
        let mut tripped = None;
        for i in 0..ticks {
            let mut m = homed(0.35, 0.45, 0.4);
            m.t = f64::from(from_ms + i) * 1e-3;
            let tel = Telemetry {
                force: df_per_tick * f64::from(i),
                ..Telemetry::default()
            };
            let out = s.step(&m, &tel, &cmd, 1e-3);
            if out.tripped.is_some() {
                tripped = out.tripped.map(|f| (i, f));
                break;
            }
        }
        tripped
    };
    // Disabled: never judged.
    let mut s = Safety::new(l);
    assert_eq!(run(&mut s, 0, 500, 0.1), None);
    // Enabled, 0.1 N per ms with the count frozen: 4.5 N after 45 ms, but judged only from
    // 125 ms of stillness on.
    s.enable().unwrap();
    let (at, f) = run(&mut s, 1000, 500, 0.1).unwrap();
    assert_eq!(at, 125);
    assert!(
        matches!(f, Fault::HandleEncoderFrozen { max_force_change, .. } if max_force_change == 4.5)
    );
    assert!(matches!(s.state(), SafetyState::Faulted(_)));
    // Latched until the explicit re-enable; then the watch starts afresh (a slow drift is fine).
    assert_eq!(s.enable(), Err(f));
    s.clear_and_enable();
    assert_eq!(run(&mut s, 2000, 500, 0.005), None);
}
