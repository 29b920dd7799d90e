//! The fault campaign: every fault the simulator can inject, repeatedly, during a reaching session
//! over the pty in lockstep. For every run: no panic, no command outside the limits, no step between
//! two consecutive enabled commands larger than `Limits::max_target_rate` × the simulated time
//! between them + one count (0.02 mm), the log complete up to the fault; and for **every** scenario a
//! detection-latency bound on the simulated clock (see [`Expect`]): a damaged frame to the host
//! counted by the link (bad frame, gap or duplicate) within 3–4 state periods; a damaged frame to the
//! device rejected by the firmware's CRC/COBS within 3 periods; a busy receive thread flagged
//! `RX_OVERFLOW` within 7 periods; link losses detected within 3 state periods and the simulated
//! device safe (disabled) within its command watchdog; stuck switches latched (`SWITCH`, by the
//! firmware) on the next state; a frozen motor encoder latched `FOLLOWING` within 100 ms + 3 periods
//! of the servo being commanded to move; a frozen handle encoder latched within
//! [`FROZEN_HANDLE_BOUND_NS`] of the fault, by the host's own plausibility check where the firmware
//! cannot see it (a handle that never crosses the index). Every trip stays latched until the explicit
//! re-enable.
//!
//! CI time: homing (≈ 6.8 s of simulated time per run, pure waiting) is polled every 10 ms instead
//! of every 1 ms, and the runs go in parallel threads (each has its own simulator and pty); every
//! run and every assertion is unchanged. `LINARM_CAMPAIGN_THREADS` overrides the thread count.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::protocol::{Faults, Status, Switches};
use linarm_ctl::session_log::LogOptions;
use linarm_ctl::sim::{Direction, Encoder, PatientModel, ReachingProfile, SimFault};
use linarm_ctl::{
    read_log, Controller, Device, ExerciseParams, Fault, Limits, LinkConfig, Mode, PointToPoint,
    Safety, Session, SessionConfig, SessionEnd, SessionLog, SimClock, SimConfig, SimDevice,
};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Duration;

const PERIOD_NS: u64 = 1_000_000;
/// The firmware's default command watchdog (docs/protocol.md). Unit: [ns].
const DEVICE_WATCHDOG_NS: u64 = 50_000_000;
/// A frozen handle encoder is latched within this of the fault, as long as the exercise moves the
/// spring after it (k_d = 250 N/m, 150 mm minimum-jerk reaches of 1.5 s): the host's check trips once
/// the force estimate has moved by 6.75 N (27 mm of anchor travel at k_d = 250 N/m) with the count
/// unchanged for ≥ 100 ms; the worst case is a fault during the 0.3 s hold, which waits for the
/// return movement to start. Unit: [ns].
const FROZEN_HANDLE_BOUND_NS: u64 = 800_000_000;
/// The exercise's (and the patient's) reach on the rail, crossing the handle index at 0.4 m. Unit: [m].
const REACH: (f64, f64) = (0.33, 0.48);
/// A reach that never crosses the handle index: the firmware cannot see a frozen handle encoder.
const REACH_NO_INDEX: (f64, f64) = (0.45, 0.60);
/// Homing poll period: heartbeats every 10 ms keep the 50 ms device watchdog fed. Unit: [ms].
const HOMING_POLL_MS: u64 = 10;

/// The firmware's following-error time (docs/protocol.md §5 `FOLLOWING`). Unit: [ns].
const FOLLOWING_NS: u64 = 100_000_000;
/// The firmware commands a motor at 60 /s × its position error; `FOLLOWING` watches only motors
/// commanded faster than 0.02 m/s, i.e. with an error above 0.02 / 60 m. Unit: [m].
const FOLLOWING_ARM_ERROR_M: f64 = 0.02 / 60.0;
/// One motor count (the rounding of a target to counts). Unit: [m].
const COUNT_M: f64 = 0.02e-3;

/// What the campaign asserts for a scenario, each with a detection-latency bound on the simulated
/// clock, measured from the injection to the first host tick that shows the evidence.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// The link is lost: detected within 3 state periods, device disabled within its watchdog.
    LinkLoss,
    /// A frame towards the host is damaged, lost or doubled: the link counts it (bad frame, sequence
    /// gap or duplicate) within `within_ns`. The session may go on (a lost state is not a fault).
    HostSees { within_ns: u64 },
    /// A frame towards the device is damaged: the firmware's receive thread rejects it (COBS/CRC,
    /// nothing executed) within `within_ns`, and the host sees the loss as its command not being
    /// acknowledged (the state's `ack` skips it) — or the session trips.
    DeviceRejects { within_ns: u64 },
    /// The firmware's receive thread falls behind: `RX_OVERFLOW` in a state the host reads within
    /// `within_ns`.
    RxOverflow { within_ns: u64 },
    /// A latched fault named one of these, detected within `within_ns` of the injection; a
    /// `device_fault` must then carry one of the `device_bits` (if not empty).
    TripWithin {
        faults: &'static [&'static str],
        device_bits: u16,
        within_ns: u64,
    },
    /// A frozen motor encoder: the device's `FOLLOWING` (in the state's fault word) within 100 ms +
    /// `slack_ns` of the first tick at which the frozen reading leaves the servo an error large enough
    /// to command more than 0.02 m/s (the freeze itself if the carriage is moving, else the start of
    /// the next movement); the session ends in that device fault.
    Following { slack_ns: u64 },
}

struct Scenario {
    name: &'static str,
    fault: SimFault,
    expect: Expect,
    reach: (f64, f64),
}

fn scenarios() -> Vec<Scenario> {
    let mut v: Vec<Scenario> = basic_scenarios()
        .into_iter()
        .map(|(name, fault, expect)| Scenario {
            name,
            fault,
            expect,
            reach: REACH,
        })
        .collect();
    v.push(Scenario {
        name: "frozen handle, no index",
        fault: SimFault::FrozenEncoder {
            encoder: Encoder::Handle,
            duration: None,
        },
        // Only the host can catch it here.
        expect: Expect::TripWithin {
            faults: &["handle_encoder_frozen"],
            device_bits: 0,
            within_ns: FROZEN_HANDLE_BOUND_NS,
        },
        reach: REACH_NO_INDEX,
    });
    v
}

fn basic_scenarios() -> Vec<(&'static str, SimFault, Expect)> {
    use Direction::{ToDevice, ToHost};
    vec![
        (
            "drop 3 bytes to host",
            SimFault::DropBytes {
                dir: ToHost,
                count: 3,
            },
            Expect::HostSees {
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "drop 3 bytes to device",
            SimFault::DropBytes {
                dir: ToDevice,
                count: 3,
            },
            Expect::DeviceRejects {
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "flip 2 bytes to host",
            SimFault::FlipBits {
                dir: ToHost,
                count: 2,
                mask: 0x10,
            },
            Expect::HostSees {
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "flip 2 bytes to device",
            SimFault::FlipBits {
                dir: ToDevice,
                count: 2,
                mask: 0x41,
            },
            Expect::DeviceRejects {
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "insert garbage to host",
            SimFault::InsertBytes {
                dir: ToHost,
                bytes: vec![0x00, 0x13, 0x37, 0xFF, 0x00],
            },
            Expect::HostSees {
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "insert garbage to device",
            SimFault::InsertBytes {
                dir: ToDevice,
                bytes: vec![0x55, 0x00, 0xAA],
            },
            Expect::DeviceRejects {
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "duplicate frame",
            SimFault::DuplicateFrame,
            Expect::HostSees {
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "truncate frame",
            SimFault::TruncateFrame { keep: 7 },
            // The truncated frame loses its delimiter and swallows the next one: the CRC failure
            // shows at the delimiter of the frame after, two frames on (+ one host tick).
            Expect::HostSees {
                within_ns: 4 * PERIOD_NS,
            },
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
            // The firmware's stuck-switch check (SWITCH: HANDLE_MIN closed with the handle count far
            // from the stroke's end) or the host's switch check, on the next state.
            Expect::TripWithin {
                faults: &["device_fault", "switch_inconsistent"],
                device_bits: Faults::SWITCH.0,
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "stuck V2-home switch",
            SimFault::StuckSwitch {
                switch: Switches::V2_HOME,
                closed: true,
                duration: Some(Duration::from_millis(50)),
            },
            // The firmware: END_STROKE (closing edge while enabled) and SWITCH (motor2 far from
            // 40 000), or the host's switch check, on the next state.
            Expect::TripWithin {
                faults: &["device_fault", "switch_inconsistent"],
                device_bits: Faults::SWITCH.0 | Faults::END_STROKE.0,
                within_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "frozen motor-1 encoder",
            SimFault::FrozenEncoder {
                encoder: Encoder::Motor1,
                duration: None,
            },
            Expect::Following {
                slack_ns: 3 * PERIOD_NS,
            },
        ),
        (
            "frozen handle encoder",
            SimFault::FrozenEncoder {
                encoder: Encoder::Handle,
                duration: None,
            },
            // The host's plausibility check or the firmware at the index crossing, whichever first.
            Expect::TripWithin {
                faults: &["handle_encoder_frozen", "device_fault"],
                device_bits: Faults::ENCODER.0,
                within_ns: FROZEN_HANDLE_BOUND_NS,
            },
        ),
        (
            "busy firmware rx",
            SimFault::RxServicePeriod {
                period: Duration::from_millis(5),
            },
            Expect::RxOverflow {
                within_ns: 7 * PERIOD_NS,
            },
        ),
    ]
}

struct Outcome {
    end: SessionEnd,
    /// The latency asserted for this scenario (evidence or trip, per its `Expect`). Unit: [ns].
    latency_ns: Option<u64>,
    commands_outside: u64,
    /// Consecutive enabled commands whose step exceeded `max_target_rate` × their time apart + 1 count.
    rate_violations: u64,
    /// The largest such excess. Unit: [m].
    worst_rate_excess_m: f64,
    /// Frozen motor: when the servo was first commanded past 0.02 m/s after the freeze. Unit: [ns].
    armed_ns: Option<u64>,
}

/// What the observer saw after the injection, on the simulated clock (ns since the injection).
#[derive(Default)]
struct Watch {
    /// Counters at the last tick before the injection: (host bad+lost+duplicate frames, device
    /// rejected frames).
    base: (u64, u64),
    host_sees_ns: Option<u64>,
    device_rejects_ns: Option<u64>,
    rx_overflow_ns: Option<u64>,
    following_ns: Option<u64>,
    following_armed_ns: Option<u64>,
    prev_cmd: Option<(u64, f64, f64)>,
    rate_violations: u64,
    worst_rate_excess_m: f64,
}

impl Watch {
    fn observe(&mut self, r: &linarm_ctl::TickReport, d: &SimDevice, fault_ns: u64, max_rate: f64) {
        let now = r.now_ns;
        // Rate: every step between two consecutive enabled commands, in absolute time.
        let c = r.command;
        if c.enable {
            if let Some((t0, x1, x2)) = self.prev_cmd {
                let dt = now.saturating_sub(t0) as f64 * 1e-9;
                let allowed = max_rate * dt + COUNT_M + 1e-12;
                let step = (c.x1 - x1).abs().max((c.x2 - x2).abs());
                if step > allowed {
                    self.rate_violations += 1;
                    self.worst_rate_excess_m = self.worst_rate_excess_m.max(step - allowed);
                }
            }
            self.prev_cmd = Some((now, c.x1, c.x2));
        } else {
            self.prev_cmd = None;
        }
        let ls = d.link().stats();
        let host = ls.bad_frames + ls.states_lost + ls.duplicates;
        let dev = d.sim().stats().firmware.rx_bad_frames;
        if now < fault_ns {
            self.base = (host, dev);
            return;
        }
        let since = now - fault_ns;
        if host > self.base.0 {
            self.host_sees_ns.get_or_insert(since);
        }
        if dev > self.base.1 {
            self.device_rejects_ns.get_or_insert(since);
        }
        if let Some(st) = d.link().last_state() {
            if st.status.contains(Status::RX_OVERFLOW) {
                self.rx_overflow_ns.get_or_insert(since);
            }
            if st.faults.contains(Faults::FOLLOWING) {
                self.following_ns.get_or_insert(since);
            }
        }
        if let Some(m) = r.measured {
            if c.enable && (c.x1 - m.x1).abs() > FOLLOWING_ARM_ERROR_M + COUNT_M {
                self.following_armed_ns.get_or_insert(since);
            }
        }
    }
}

/// Home in lockstep, polling every [`HOMING_POLL_MS`] (homing is pure waiting; the session's own
/// `Session::home` is tested at 1 kHz elsewhere). Returns once the device reports homed.
fn home(dev: &mut SimDevice) {
    Device::home(dev).unwrap();
    let mut t = dev.now();
    for _ in 0..60_000 / HOMING_POLL_MS {
        t += Duration::from_millis(HOMING_POLL_MS);
        let m = dev.poll_state(t).unwrap();
        if let Some(m) = m {
            assert!(
                !m.status.fault,
                "fault while homing: {:#06x}",
                m.status.fault_code
            );
            if m.status.homed {
                return;
            }
        }
        Device::heartbeat(dev).unwrap();
    }
    panic!("homing did not finish");
}

fn run_one(sc: &Scenario, fault_at_s: f64, rep: usize) -> Outcome {
    let (name, fault, expect) = (sc.name, &sc.fault, sc.expect);
    let (start, goal) = sc.reach;
    let mut dev = SimDevice::new(SimConfig::default(), LinkConfig::new).unwrap();
    home(&mut dev);
    let clock = SimClock::new();
    clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap());
    let mut clock = clock;
    let ctl = Controller::linarm_prototype().unwrap();
    let limits = Limits::linarm_prototype();
    let s = Session::new(dev, ctl, Safety::new(limits), SessionConfig::default()).unwrap();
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
        start_m: start,
        end_m: goal,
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
    let mut ex = PointToPoint::reaching(start, goal, 1.5, 0.3, params).unwrap();

    let lim = *s.safety().limits();
    let mut outside = 0u64;
    let fault_ns = u64::try_from(fault_at.as_nanos()).unwrap();
    let max_rate = lim.max_target_rate.unwrap();
    let mut watch = Watch::default();
    let summary = s
        .run(&mut ex, &mut clock, |r, d| {
            watch.observe(r, d, fault_ns, max_rate);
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

    let tripped = matches!(summary.end, SessionEnd::Faulted(_));
    // Evidence, or the trip if the session ended first (the trip is then the detection).
    let seen = |e: Option<u64>| match (e, detect_ns) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    let latency_ns = match expect {
        Expect::LinkLoss | Expect::TripWithin { .. } => detect_ns,
        Expect::HostSees { .. } => seen(watch.host_sees_ns),
        Expect::DeviceRejects { .. } => seen(watch.device_rejects_ns),
        Expect::RxOverflow { .. } => seen(watch.rx_overflow_ns),
        Expect::Following { .. } => watch.following_ns,
    };
    match expect {
        Expect::HostSees { within_ns }
        | Expect::DeviceRejects { within_ns }
        | Expect::RxOverflow { within_ns } => {
            let det =
                latency_ns.unwrap_or_else(|| panic!("{name}: never detected ({:?})", summary.end));
            assert!(
                det <= within_ns,
                "{name}: detected after {det} ns > {within_ns}"
            );
        }
        Expect::Following { slack_ns } => {
            assert!(tripped, "{name}: {:?}", summary.end);
            let f = summary.fault().unwrap();
            assert!(
                matches!(f, Fault::DeviceFault { code } if code & Faults::FOLLOWING.0 != 0),
                "{name}: {f:?}"
            );
            let det = watch
                .following_ns
                .unwrap_or_else(|| panic!("{name}: no FOLLOWING in the states ({f:?})"));
            let armed = watch
                .following_armed_ns
                .unwrap_or_else(|| panic!("{name}: the servo was never commanded to move"));
            let bound = armed + FOLLOWING_NS + slack_ns;
            assert!(
                det <= bound,
                "{name}: FOLLOWING {det} ns after the freeze, armed at {armed} ns, bound {bound}"
            );
        }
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
        Expect::TripWithin {
            faults,
            device_bits,
            within_ns,
        } => {
            let f = summary.fault();
            assert!(
                f.is_some_and(|f| faults.contains(&f.name())),
                "{name}: {:?}, expected one of {faults:?}",
                summary.end
            );
            if let Some(Fault::DeviceFault { code }) = f {
                assert!(
                    device_bits == 0 || code & device_bits != 0,
                    "{name}: device fault {} , expected one of {}",
                    Faults(code),
                    Faults(device_bits)
                );
            }
            let det = detect_ns.unwrap();
            assert!(det <= within_ns, "{name}: detected after {det} ns");
        }
    }

    // Latched: a new run is refused until the explicit re-enable.
    if let SessionEnd::Faulted(_) = summary.end {
        let mut again = PointToPoint::reaching(start, goal, 1.5, 0.3, params).unwrap();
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
        latency_ns,
        commands_outside: outside,
        rate_violations: watch.rate_violations,
        worst_rate_excess_m: watch.worst_rate_excess_m,
        armed_ns: matches!(expect, Expect::Following { .. })
            .then_some(watch.following_armed_ns)
            .flatten(),
    }
}

#[test]
fn fault_campaign() {
    let scenarios = scenarios();
    let jobs: Vec<(usize, usize, f64)> = (0..scenarios.len())
        .flat_map(|i| {
            [1.1, 1.537, 2.203]
                .into_iter()
                .enumerate()
                .map(move |(rep, at)| (i, rep, at))
        })
        .collect();
    let threads = std::env::var("LINARM_CAMPAIGN_THREADS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .unwrap_or(4)
        .clamp(1, jobs.len());
    // Each run has its own simulator, pty and log file: they are independent, so they run in
    // parallel; the table is printed in the scenarios' order.
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(i, rep, at)) = jobs.get(k) else {
                    break;
                };
                let sc = &scenarios[i];
                let r = catch_unwind(AssertUnwindSafe(|| run_one(sc, at, rep)));
                results
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push((k, r));
            });
        }
    });
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.sort_by_key(|(k, _)| *k);
    assert_eq!(results.len(), jobs.len(), "every run reported");
    let mut panics = 0;
    let mut outside = 0;
    let mut rate_violations = 0;
    let mut worst_excess: f64 = 0.0;
    let mut table = Vec::new();
    for (k, r) in results {
        let (i, _, at) = jobs[k];
        let name = scenarios[i].name;
        {
            match r {
                Ok(o) => {
                    outside += o.commands_outside;
                    rate_violations += o.rate_violations;
                    worst_excess = worst_excess.max(o.worst_rate_excess_m);
                    let end = match o.end {
                        SessionEnd::Faulted(Fault::DeviceFault { code }) => {
                            format!("device {}", Faults(code))
                        }
                        SessionEnd::Faulted(f) => f.name().to_owned(),
                        e => format!("{e:?}"),
                    };
                    table.push(format!(
                        "{name:26} t={at:5.3}s → {end:22} latency {:?} µs{}, rate violations {}",
                        o.latency_ns.map(|n| n / 1000),
                        o.armed_ns
                            .map(|a| format!(" (servo armed at {} µs)", a / 1000))
                            .unwrap_or_default(),
                        o.rate_violations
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
    assert_eq!(
        rate_violations, 0,
        "command steps beyond max_target_rate × elapsed time + 1 count (worst excess {worst_excess:e} m)"
    );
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
