//! The fault campaign: every fault the simulator can inject, repeatedly, during a reaching session
//! over the pty in lockstep. For every run: no panic, no command outside the limits, the log complete
//! up to the fault; for link losses, detection within 3 state periods and the simulated device safe
//! (disabled) within its command watchdog; every trip latched until the explicit re-enable.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::{
    read_log, Controller, Direction, Encoder, ExerciseParams, Fault, Limits, LinkConfig,
    LogOptions, Mode, PatientModel, PointToPoint, ReachingProfile, Safety, Session, SessionConfig,
    SessionEnd, SessionLog, SimClock, SimConfig, SimDevice, SimFault, Status, Switches,
};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

const PERIOD_NS: u64 = 1_000_000;
/// The firmware's default command watchdog (docs/protocol.md). Unit: [ns].
const DEVICE_WATCHDOG_NS: u64 = 50_000_000;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// The link is lost: detected within 3 state periods, device disabled within its watchdog.
    LinkLoss,
    /// The session must end in a latched fault (device-detected or host-detected).
    Trip,
    /// Either outcome is fine (a corrupted byte may cost a state or nothing).
    Either,
}

fn scenarios() -> Vec<(&'static str, SimFault, Expect)> {
    use Direction::{ToDevice, ToHost};
    vec![
        (
            "drop 3 bytes to host",
            SimFault::DropBytes {
                dir: ToHost,
                count: 3,
            },
            Expect::Either,
        ),
        (
            "drop 3 bytes to device",
            SimFault::DropBytes {
                dir: ToDevice,
                count: 3,
            },
            Expect::Either,
        ),
        (
            "flip 2 bytes to host",
            SimFault::FlipBits {
                dir: ToHost,
                count: 2,
                mask: 0x10,
            },
            Expect::Either,
        ),
        (
            "flip 2 bytes to device",
            SimFault::FlipBits {
                dir: ToDevice,
                count: 2,
                mask: 0x41,
            },
            Expect::Either,
        ),
        (
            "insert garbage to host",
            SimFault::InsertBytes {
                dir: ToHost,
                bytes: vec![0x00, 0x13, 0x37, 0xFF, 0x00],
            },
            Expect::Either,
        ),
        (
            "insert garbage to device",
            SimFault::InsertBytes {
                dir: ToDevice,
                bytes: vec![0x55, 0x00, 0xAA],
            },
            Expect::Either,
        ),
        ("duplicate frame", SimFault::DuplicateFrame, Expect::Either),
        (
            "truncate frame",
            SimFault::TruncateFrame { keep: 7 },
            Expect::Either,
        ),
        (
            "stall 30 ms",
            SimFault::Stall {
                duration: Duration::from_millis(30),
            },
            Expect::LinkLoss,
        ),
        (
            "unplug",
            SimFault::Unplug {
                replug_after: Some(Duration::from_millis(100)),
            },
            Expect::LinkLoss,
        ),
        ("firmware reboot", SimFault::Reboot, Expect::LinkLoss),
        (
            "stuck handle-min switch",
            SimFault::StuckSwitch {
                switch: Switches::HANDLE_MIN,
                closed: true,
                duration: Some(Duration::from_millis(50)),
            },
            Expect::Trip,
        ),
        (
            "frozen motor-1 encoder",
            SimFault::FrozenEncoder {
                encoder: Encoder::Motor1,
                duration: None,
            },
            Expect::Either,
        ),
        (
            "frozen handle encoder",
            SimFault::FrozenEncoder {
                encoder: Encoder::Handle,
                duration: None,
            },
            Expect::Either,
        ),
        (
            "busy firmware rx",
            SimFault::RxServicePeriod {
                period: Duration::from_millis(5),
            },
            Expect::Either,
        ),
    ]
}

struct Outcome {
    end: SessionEnd,
    detect_ns: Option<u64>,
    commands_outside: u64,
}

fn run_one(name: &str, fault: &SimFault, expect: Expect, fault_at_s: f64, rep: usize) -> Outcome {
    let dev = SimDevice::new(SimConfig::default(), LinkConfig::new).unwrap();
    let clock = SimClock::new();
    clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap());
    let mut clock = clock;
    let ctl = Controller::linarm_prototype().unwrap();
    let limits = Limits::linarm_prototype();
    let mut s = Session::new(dev, ctl, Safety::new(limits), SessionConfig::default()).unwrap();
    s.home(&mut clock, 60.0).unwrap();
    let path = std::env::temp_dir().join(format!(
        "linarm-campaign-{}-{rep}-{}.csv",
        std::process::id(),
        name.replace(' ', "_")
    ));
    let log =
        SessionLog::create(&path, &[("fault", name.to_owned())], LogOptions::default()).unwrap();
    let mut s = s.with_log(log);

    let t_start = s.device().now();
    let profile = ReachingProfile {
        start_m: 0.33,
        end_m: 0.48,
        duration_s: 1.5,
        rest_s: 0.3,
        t0_s: t_start.as_secs_f64() + 0.5,
    };
    s.device_mut()
        .sim_mut()
        .set_patient(PatientModel::Reaching {
            profile,
            k: 300.0,
            c: 10.0,
        });
    let fault_at = t_start + Duration::from_secs_f64(fault_at_s);
    s.device_mut().sim_mut().schedule(fault_at, fault.clone());
    let params = ExerciseParams {
        mode: Mode::Assistive,
        k_d: 250.0,
        reps: 1,
        rest: 0.3,
        lead_in: 0.5,
        ..Default::default()
    };
    let mut ex = PointToPoint::reaching(0.33, 0.48, 1.5, 0.3, params).unwrap();

    let lim = *s.safety().limits();
    let mut outside = 0u64;
    let summary = s
        .run(&mut ex, &mut clock, |r, _| {
            let c = r.command;
            let ok = c.x1.is_finite()
                && c.x2.is_finite()
                && c.x1 >= lim.carriage_min.unwrap() - 1e-12
                && c.x2 <= lim.carriage_max.unwrap() + 1e-12
                && c.x2 >= c.x1 - 1e-12
                && c.x2 - c.x1 <= lim.max_pretension.unwrap() + 1e-12;
            outside += u64::from(!ok);
        })
        .unwrap();
    let stats = s.finish_log().unwrap().unwrap();
    let fault_ns = u64::try_from(fault_at.as_nanos()).unwrap();
    let detect_ns = summary.fault_at_ns.map(|t| t.saturating_sub(fault_ns));

    // The log is complete up to the fault: nothing dropped, the fault line after the last record,
    // and a record for every tick up to the one that tripped.
    let d = read_log(&path).unwrap();
    assert_eq!(stats.dropped, 0, "{name}");
    assert!(d.complete, "{name}");
    if let SessionEnd::Faulted(f) = summary.end {
        assert_eq!(d.faults.len(), 1, "{name}");
        assert_eq!(d.faults[0].name, f.name(), "{name}");
        assert_eq!(
            d.faults[0].after_record,
            d.records.len(),
            "{name}: records after the fault line"
        );
        // Every tick ran through the log except the one that detected a link loss or stale stream
        // (no state, or the read failed) — that one is the fault line itself.
        let ticks = summary.ticks as usize;
        assert!(
            d.records.len() + 1 >= ticks,
            "{name}: {} records for {ticks} ticks",
            d.records.len()
        );
    }
    let _ = std::fs::remove_file(&path);

    match expect {
        Expect::LinkLoss => {
            assert!(
                matches!(summary.end, SessionEnd::Faulted(_)),
                "{name}: {:?}",
                summary.end
            );
            let det = detect_ns.unwrap();
            assert!(
                det <= 3 * PERIOD_NS,
                "{name}: link loss detected after {det} ns"
            );
            // The device is safe within its watchdog, whether or not our disable got through.
            let deadline = fault_at + Duration::from_nanos(DEVICE_WATCHDOG_NS + 5 * PERIOD_NS);
            s.device_mut().advance(deadline).unwrap();
            let st = s.device().sim().status();
            assert!(
                !st.contains(Status::ENABLED),
                "{name}: device still enabled: {st}"
            );
        }
        Expect::Trip => assert!(
            matches!(summary.end, SessionEnd::Faulted(_)),
            "{name}: {:?}",
            summary.end
        ),
        Expect::Either => {}
    }

    // Latched: a new run is refused until the explicit re-enable.
    if let SessionEnd::Faulted(_) = summary.end {
        let mut again = PointToPoint::reaching(0.33, 0.48, 1.5, 0.3, params).unwrap();
        let refused = s.run(&mut again, &mut clock, |_, _| {});
        assert!(
            matches!(refused, Err(linarm_ctl::LinarmError::FaultLatched { .. })),
            "{name}: {refused:?}"
        );
        assert!(s.safety().latched().is_some());
        // Reconnect if needed (re-resolving the replugged port), then the operator re-enables.
        s.reconnect(&mut clock, 0.5).unwrap();
        assert!(s.device().link().is_handshaken(), "{name}: no reconnect");
        let st = s.device().sim().status();
        assert!(
            !st.contains(Status::ENABLED),
            "{name}: enabled without operator: {st}"
        );
        let cleared = s.clear_and_enable().unwrap();
        assert!(cleared.is_some());
    }
    Outcome {
        end: summary.end,
        detect_ns,
        commands_outside: outside,
    }
}

#[test]
fn fault_campaign() {
    let mut panics = 0;
    let mut outside = 0;
    let mut table = Vec::new();
    for (name, fault, expect) in scenarios() {
        for (rep, at) in [1.1, 1.537, 2.203].into_iter().enumerate() {
            let r = catch_unwind(AssertUnwindSafe(|| run_one(name, &fault, expect, at, rep)));
            match r {
                Ok(o) => {
                    outside += o.commands_outside;
                    let end = match o.end {
                        SessionEnd::Faulted(f) => f.name().to_owned(),
                        e => format!("{e:?}"),
                    };
                    table.push(format!(
                        "{name:26} t={at:5.3}s → {end:16} detect {:?} µs",
                        o.detect_ns.map(|n| n / 1000)
                    ));
                }
                Err(e) => {
                    panics += 1;
                    let msg = e
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| e.downcast_ref::<&str>().map(|s| (*s).to_owned()));
                    table.push(format!("{name:26} t={at:5.3}s → PANIC {msg:?}"));
                }
            }
        }
    }
    for l in &table {
        eprintln!("{l}");
    }
    assert_eq!(panics, 0, "panics in the campaign");
    assert_eq!(outside, 0, "commands outside the limits");
}

#[test]
fn nan_like_garbage_never_reaches_the_wire() {
    // The safety stage's own test on the pure path: a non-finite proposal trips and disables.
    let mut s = Safety::new(Limits::linarm_prototype());
    s.enable().unwrap();
    let m = linarm_ctl::Measured {
        x1: 0.35,
        x2: 0.45,
        x_m: 0.4,
        status: linarm_ctl::DeviceStatus {
            homed: true,
            enabled: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let bad = linarm_ctl::Command {
        x1: f64::NAN,
        x2: 0.45,
        enable: true,
    };
    let out = s.step(&m, &linarm_ctl::Telemetry::default(), &bad, 1e-3);
    assert!(matches!(out.tripped, Some(Fault::NonFinite { .. })));
    assert!(!out.command.enable && out.command.x1 == 0.35);
}
