//! Benchmarks of the LINarm control path.
//!
//! * `controller_tick`: one `Controller::update` (force estimate, stiffness split, cached pretension,
//!   admittance) on the prototype's `QuadSpring`; target ≤ 2 µs. Also `safety_step` and the two
//!   together.
//! * The real-time run (set `LINARM_RT_SECONDS`, e.g. `LINARM_RT_SECONDS=30 cargo bench -p linarm-ctl
//!   --bench controller -- realtime-only`; the filter matches no criterion bench, so only this runs):
//!   a 1 kHz session with absolute deadlines (`clock_nanosleep`, TIMER_ABSTIME)
//!   over a real pty to the simulator running in real time on its own thread, at `LINARM_RT_BAUD`
//!   (default 1 000 000: protocol v2 state frames are 32 bytes, so the link asks for 1 kHz from
//!   921 600 baud up and 2 ms at 460 800) with byte-time emulation; prints p50/p99/max period error
//!   and missed deadlines.
//!   `LINARM_RT_CLOCKING=device` runs it device-clocked instead (one tick per state; the period
//!   error is then that of the device time stamps, the lateness that of the arrivals).
//!   Never a test: wall-clock timing depends on the machine.
//!
//! # Results log (newest first)
//! * 2026-12-16 06:00 UTC, v0.1.0 + protocol v2 and the host's answer checks, shared 2-core VM with
//!   two other engineers compiling (load ≈ 3–5), SCHED_FIFO + mlockall granted
//!   (`cargo bench -p linarm-ctl --bench controller -- --warm-up-time 1 --measurement-time 3`):
//!   - `controller_tick` 83 ns, `safety_step` 83 ns, `controller_tick_plus_safety` 222 ns (load), and
//!     the new `answers_on_state` (every state's checks: device time, x1 ≤ x2, ENABLED, the run of
//!     refusals) 18.7 ns — well inside the 2 µs budget together.
//!   - real time (`LINARM_RT_SECONDS=10 … -- realtime-only`), 10 s, `Clocking::Deadline`:
//!     1 000 000 baud: 9 799 ticks, 9 661 states, completed; period error p50 12 µs, p99 699 µs, max
//!     6.0 ms; 203 missed deadlines (load ≈ 4.6). 460 800 baud: the link now asks for a 2 ms state
//!     period (32-byte v2 frames, 50 % margin): 9 957 ticks, 4 991 states, completed; p99 132 µs,
//!     max 4.0 ms, 47 missed.
//! * 2026-12-12 13:00 UTC, v0.1.0, the same machine quiet (load ≈ 1.2), SCHED_FIFO + mlockall granted:
//!   - `controller_tick` 66 ns (median), `safety_step` 55 ns, `controller_tick_plus_safety` 131 ns.
//!   - real time, 30 s, 1 kHz, 460 800 baud, `Clocking::Deadline`: 30 160 ticks, 29 992 states,
//!     168 ticks without a new state, completed. Period error p50 5 µs, p99 142 µs, max 1.91 ms;
//!     lateness p50 34 µs, p99 119 µs, max 1.96 ms; 11 missed deadlines (0.04 %).
//! * 2026-12-12, v0.1.0 (commit after 670e955), shared 2-core VM with 4 engineers compiling at the
//!   same time, rustc 1.95, `bench` profile; the process ran as root in its container, so
//!   `setup_realtime(BestEffort)` obtained SCHED_FIFO (priority 80) and mlockall:
//!   - `controller_tick`: 145–165 ns (median 154 ns): 13× under the 2 µs target.
//!     `safety_step` 141–159 ns; `controller_tick_plus_safety` 352–381 ns.
//!   - real time, 30 s, 1 kHz, 460 800 baud with byte-time emulation, `Clocking::Deadline`, simulator on
//!     its own (non-RT) thread: 30 237 ticks, 29 677 states, 560 ticks without a new state, completed
//!     (50 ms host watchdog). Period error p50 7 µs, p99 147 µs, max 13.0 ms; wake-up lateness p50
//!     31 µs, p99 76 µs, max 6.2 ms; 338 missed (skipped) deadlines (1.1 %). The tail is the shared
//!     VM (see `linarm-link.md`: a standard kernel on a loaded VM is late by whole periods now and
//!     then); it is why the tests never assert wall-clock timing.
//!   - real time, device-clocked (`LINARM_RT_CLOCKING=device`), 5 s at 460 800 baud, load average ≈ 6.5
//!     on the 2 cores: 4 864 ticks = 4 864 states; device-time period error p50 4 µs, p99 99 µs, max
//!     8.0 ms; arrival lateness p50 8 µs, p99 851 µs, max 8.7 ms; 137 states missed (2.8 %). One
//!     earlier run on the same load ended `Faulted(DeviceFault { code: 1 })`: a 55 ms stall of the
//!     whole VM starved the simulated firmware of commands, its 50 ms watchdog tripped and the session
//!     stopped safely, as designed.

// A bench that cannot build its controller has nothing to measure: panicking is fine here.
#![allow(clippy::panic)]

use criterion::Criterion;
use linarm_ctl::answers::AnswerMonitor;
use linarm_ctl::exercise::Progress;
use linarm_ctl::sim::PatientModel;
use linarm_ctl::{
    Clocking, Command, Controller, DeviceStatus, Exercise, Limits, Link, LinkConfig, Measured,
    MonotonicClock, Safety, Session, SessionConfig, Setpoint, SimConfig, Simulator, Telemetry,
};
use std::hint::black_box;
use std::time::Duration;

fn state(i: u32) -> Measured {
    let s = f64::from(i % 1000) * 1e-3;
    Measured {
        t: f64::from(i) * 1e-3,
        x1: 0.35 + 0.01 * s,
        x2: 0.45 + 0.01 * s,
        x_m: 0.40 + 0.02 * s,
        status: DeviceStatus {
            homed: true,
            enabled: true,
            ..Default::default()
        },
        ..Default::default()
    }
}

fn bench_tick(c: &mut Criterion) {
    let mut ctl = Controller::linarm_prototype().unwrap_or_else(|e| panic!("{e}"));
    ctl.set_setpoint(Setpoint::hold(0.4, 300.0));
    let states: Vec<Measured> = (0..1000).map(state).collect();
    let mut i = 0usize;
    c.bench_function("controller_tick", |b| {
        b.iter(|| {
            i = (i + 1) % states.len();
            let m = states.get(i).copied().unwrap_or_default();
            black_box(ctl.update(black_box(&m), 1e-3))
        })
    });
    let mut safety = Safety::new(Limits::linarm_prototype());
    let _ = safety.enable();
    let tel = Telemetry::default();
    let cmd = Command {
        x1: 0.35,
        x2: 0.45,
        enable: true,
    };
    c.bench_function("safety_step", |b| {
        b.iter(|| {
            i = (i + 1) % states.len();
            let m = states.get(i).copied().unwrap_or_default();
            black_box(safety.step(black_box(&m), &tel, black_box(&cmd), 1e-3))
        })
    });
    c.bench_function("controller_tick_plus_safety", |b| {
        b.iter(|| {
            i = (i + 1) % states.len();
            let m = states.get(i).copied().unwrap_or_default();
            let k = ctl.update(&m, 1e-3);
            let tel = *ctl.telemetry();
            black_box(safety.step(&m, &tel, &k, 1e-3))
        })
    });
    // The host's checks of every answer (answers.rs), once per state: device time, x1 ≤ x2,
    // ENABLED once the enable was processed, the run of refusals.
    let limits = Limits::linarm_prototype();
    let mut mon = AnswerMonitor::new();
    mon.on_enable_sent(0);
    let mut now_ns = 0u64;
    let mut n = 0u32;
    c.bench_function("answers_on_state", |b| {
        b.iter(|| {
            n = n.wrapping_add(1);
            now_ns += 1_000_000;
            let m = Measured {
                t: f64::from(n) * 1e-3,
                ..state(n)
            };
            black_box(mon.on_state(black_box(&m), now_ns, 1e-3, 1e-3, &limits))
        })
    });
}

struct HoldFor(f64);

impl Exercise for HoldFor {
    fn setpoint(&mut self, t: f64, _m: &Measured) -> Option<Setpoint> {
        (t < self.0).then(|| Setpoint::hold(0.4, 300.0))
    }
    fn progress(&self) -> Progress {
        Progress::default()
    }
    fn duration(&self) -> f64 {
        self.0
    }
}

fn rt_run(seconds: f64, baud: u32, clocking: Clocking) -> Result<(), linarm_ctl::LinarmError> {
    let rt = linarm_ctl::rt_loop::setup_realtime(linarm_ctl::rt_loop::RtPolicy::BestEffort, 80)?;
    let patient = PatientModel::Held {
        x_m: 0.42,
        k: 2000.0,
        c: 20.0,
    };
    let sim = Simulator::new(SimConfig {
        baud,
        patient,
        ..SimConfig::default()
    })?;
    let rts = sim.spawn_realtime(Duration::from_micros(250))?;
    let mut clock = MonotonicClock;
    let cfg = LinkConfig {
        baud,
        ..LinkConfig::new(rts.port_path())
    };
    let mut link = Link::connect(
        cfg,
        Duration::from_nanos(linarm_ctl::Clock::now_ns(&mut clock)),
    )?;
    for _ in 0..2000 {
        let t = linarm_ctl::Clock::now_ns(&mut clock);
        linarm_ctl::Clock::sleep_until(&mut clock, t + 1_000_000);
        let _ = link.poll(Duration::from_nanos(linarm_ctl::Clock::now_ns(&mut clock)));
        if link.is_handshaken() {
            break;
        }
    }
    let limits = Limits {
        state_timeout: Some(0.05),
        ..Limits::linarm_prototype()
    };
    let mut s = Session::new(
        link,
        Controller::linarm_prototype()?,
        Safety::new(limits),
        SessionConfig {
            clocking,
            ..SessionConfig::default()
        },
    )?;
    s.home(&mut clock, 60.0)?;
    let summary = s.run(&mut HoldFor(seconds), &mut clock, |_, _| {})?;
    println!(
        "real-time run: {seconds} s at {baud} baud, {clocking:?}, SCHED_FIFO {}, mlockall {}",
        rt.sched_fifo, rt.mlockall
    );
    println!(
        "  end {:?}, ticks {}, states {}, ticks without state {}",
        summary.end, summary.ticks, summary.states, summary.ticks_without_state
    );
    let j = summary.jitter;
    println!(
        "  period error p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; lateness p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; missed deadlines {}",
        j.period_error_p50 * 1e6,
        j.period_error_p99 * 1e6,
        j.period_error_max * 1e6,
        j.lateness_p50 * 1e6,
        j.lateness_p99 * 1e6,
        j.lateness_max * 1e6,
        j.missed
    );
    let _ = rts.stop();
    Ok(())
}

fn main() {
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .configure_from_args();
    bench_tick(&mut c);
    c.final_summary();
    if let Some(secs) = std::env::var("LINARM_RT_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
    {
        let baud = std::env::var("LINARM_RT_BAUD")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1_000_000);
        let clocking = match std::env::var("LINARM_RT_CLOCKING").as_deref() {
            Ok("device") => Clocking::DeviceClocked,
            _ => Clocking::Deadline,
        };
        if let Err(e) = rt_run(secs, baud, clocking) {
            eprintln!("real-time run failed: {e}");
        }
    }
}
