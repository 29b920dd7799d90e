//! Opening a link in real time: the blocking handshake the CLI and the Python bindings share.

use crate::error::{LinarmError, Result};
use crate::link::{Link, LinkConfig};
use crate::rt_loop::{Clock, MonotonicClock};
use std::time::Duration;

/// How long [`connect_realtime`] waits for the device's hello answer. Unit: \[s\].
pub const HANDSHAKE_TIMEOUT_S: f64 = 2.0;
/// How often the hello is repeated while no answer came. Unit: \[ns\].
const HELLO_REPEAT_NS: u64 = 200_000_000;

fn now(clock: &mut impl Clock) -> Duration {
    Duration::from_nanos(clock.now_ns())
}

/// Opens `cfg.path` and completes the versioned handshake on the wall clock, polling every 1 ms
/// and saying hello again every 200 ms, for at most [`HANDSHAKE_TIMEOUT_S`]. The device comes up
/// disabled; enabling it is the operator's explicit step. (Lockstep tests drive [`Link::connect`]
/// and the simulator's clock themselves instead.)
///
/// # Errors
/// As [`Link::connect`] (a refused 1200 baud, a port that does not open), and
/// [`LinarmError::HandshakeTimeout`] when the device does not answer in time.
pub fn connect_realtime(cfg: LinkConfig) -> Result<Link> {
    let mut clock = MonotonicClock;
    let mut link = Link::connect(cfg, now(&mut clock))?;
    let start = clock.now_ns();
    let limit = (HANDSHAKE_TIMEOUT_S * 1e9) as u64;
    let mut next_hello = start + HELLO_REPEAT_NS;
    while clock.now_ns() - start < limit {
        let t = clock.now_ns() + 1_000_000;
        clock.sleep_until(t);
        let _ = link.poll(now(&mut clock));
        if link.is_handshaken() {
            return Ok(link);
        }
        if clock.now_ns() >= next_hello {
            next_hello = clock.now_ns() + HELLO_REPEAT_NS;
            let _ = link.send_hello(now(&mut clock));
        }
    }
    Err(LinarmError::HandshakeTimeout {
        waited_s: HANDSHAKE_TIMEOUT_S,
    })
}
