//! `linarm status`, `linarm home`, `linarm estop`, `linarm clear-estop`: one command to a device.
//! Each prints the device's state for a human, or with `--json` one document (`docs/cli.md`).

use crate::common::{connect, embedded_sim, PortArgs};
use crate::json_out::{self, SWITCH_NAMES};
use crate::stop_on_signals;
use linarm_ctl::{
    Clock, Controller, Device, Limits, LinarmError, Link, Measured, MonotonicClock, Safety,
    Session, SessionConfig,
};
use serde_json::json;
use std::process::ExitCode;

fn print_state(m: &Measured) {
    outln!(
        "t {:.3} s  x1 {:.4} m  x2 {:.4} m  handle {:.4} m  l_q {:.1} mm  d_q {:+.1} mm",
        m.t,
        m.x1,
        m.x2,
        m.x_m,
        m.l_q() * 1e3,
        m.d_q() * 1e3
    );
    let s = m.status;
    let yes = |b: bool| if b { "yes" } else { "no" };
    outln!(
        "homed {}  enabled {}  e-stop {}",
        yes(s.homed),
        yes(s.enabled),
        yes(s.estop)
    );
    if s.fault {
        outln!("{}", linarm_ctl::Fault::DeviceFault { code: s.fault_code });
    }
    let closed: Vec<&str> = SWITCH_NAMES
        .iter()
        .zip(m.switches)
        .filter_map(|(n, on)| on.then_some(*n))
        .collect();
    outln!(
        "switches closed: {}",
        if closed.is_empty() {
            "none".to_owned()
        } else {
            closed.join(", ")
        }
    );
}

fn with_device<R>(
    port: &PortArgs,
    f: impl FnOnce(&mut Session<Link>, &mut MonotonicClock) -> Result<R, LinarmError>,
) -> Result<R, LinarmError> {
    let (rt, path) = match &port.port {
        Some(p) => (None, p.clone()),
        None => {
            let rt = embedded_sim(port.baud)?;
            let p = rt.port_path().to_path_buf();
            errln!("no --port: using an embedded simulator at {}", p.display());
            (Some(rt), p)
        }
    };
    let link = connect(path, port.baud)?;
    let limits = Limits {
        state_timeout: Some(0.025),
        ..Limits::linarm_prototype()
    };
    let mut s = Session::new(
        link,
        Controller::linarm_prototype()?,
        Safety::new(limits),
        SessionConfig::default(),
    )?
    .with_stop_flag(stop_on_signals());
    let mut clock = MonotonicClock;
    let r = f(&mut s, &mut clock);
    drop(s);
    if let Some(rt) = rt {
        let _ = rt.stop();
    }
    r
}

pub fn cmd_status(port: &PortArgs, as_json: bool) -> Result<ExitCode, LinarmError> {
    with_device(port, |s, clock| {
        if as_json {
            let hello = s.device().hello_ack().map(|a| json_out::hello(&a));
            let m = s.wait_state(clock, 1.0)?;
            json_out::print(&json!({
                "hello": hello,
                "state": json_out::measured(&m),
                "link": json_out::link_stats(&s.device().stats()),
            }));
            return Ok(ExitCode::SUCCESS);
        }
        if let Some(a) = s.device().hello_ack() {
            outln!(
                "protocol v{}  firmware {}.{}  boot id {:#06x}  watchdog {} ms  state period {} µs",
                a.protocol_version,
                a.firmware_version >> 8,
                a.firmware_version & 0xFF,
                a.boot_id,
                a.watchdog_ms,
                a.state_period_us
            );
        }
        let m = s.wait_state(clock, 1.0)?;
        print_state(&m);
        let st = s.device().stats();
        outln!(
            "link: {} states received, {} lost, {} bad frames, {} reopens",
            st.states_rx,
            st.states_lost,
            st.bad_frames,
            st.reopens
        );
        Ok(ExitCode::SUCCESS)
    })
}

pub fn cmd_home(port: &PortArgs, as_json: bool) -> Result<ExitCode, LinarmError> {
    with_device(port, |s, clock| {
        errln!("homing…");
        let m = s.home(clock, 60.0)?;
        if as_json {
            json_out::print(&json!({"homed": true, "state": json_out::measured(&m)}));
            return Ok(ExitCode::SUCCESS);
        }
        outln!("homed");
        print_state(&m);
        Ok(ExitCode::SUCCESS)
    })
}

pub fn cmd_estop(port: &PortArgs, clear: bool, as_json: bool) -> Result<ExitCode, LinarmError> {
    with_device(port, |s, clock| {
        // A state first: the clear answers the challenge in the newest one.
        s.wait_state(clock, 1.0)?;
        if clear {
            s.clear_estop()?;
        } else {
            s.estop()?;
        }
        // Let the device answer, then show where it stands.
        let until = clock.now_ns() + 50_000_000;
        clock.sleep_until(until);
        let m = s.wait_state(clock, 1.0)?;
        let mut refused = Vec::new();
        s.device_mut().drain_events(&mut |e| {
            if let linarm_ctl::LinkEvent::Nack(n, _) = e {
                refused.push(n.reason.name());
            }
        });
        let still_latched = clear && m.status.estop;
        if as_json {
            json_out::print(&json!({
                "action": if clear { "clear_estop" } else { "estop" },
                "refused": refused,
                "estop_latched": m.status.estop,
                "state": json_out::measured(&m),
            }));
            return Ok(if refused.is_empty() && !still_latched {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            });
        }
        print_state(&m);
        if !refused.is_empty() {
            outln!("the device refused: {}", refused.join(", "));
            return Ok(ExitCode::FAILURE);
        }
        if still_latched {
            outln!("the e-stop is still latched");
            return Ok(ExitCode::FAILURE);
        }
        Ok(ExitCode::SUCCESS)
    })
}
