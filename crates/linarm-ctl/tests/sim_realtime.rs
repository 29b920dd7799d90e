//! Real-time mode smoke test: the simulator on its own thread, the host on the test thread. Waits are
//! bounded generously and nothing about timing is asserted (timing is measured by benchmarks).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::protocol::Status;
use linarm_ctl::sim::SimFault;
use linarm_ctl::{Link, LinkConfig, SimConfig, Simulator};
use std::time::{Duration, Instant};

#[test]
fn realtime_simulator_streams_states_and_can_be_stopped() {
    let sim = Simulator::new(SimConfig::default()).unwrap();
    let rt = sim.spawn_realtime(Duration::from_millis(1)).unwrap();
    let start = Instant::now();
    let mut link = Link::connect(LinkConfig::new(rt.port_path()), start.elapsed()).unwrap();
    let mut states = 0;
    while states < 50 && start.elapsed() < Duration::from_secs(20) {
        let _ = link.wait_readable(Duration::from_millis(20));
        let now = start.elapsed();
        if let Ok(Some(s)) = link.latest_state(now) {
            assert!(s.status.contains(Status::HANDSHAKEN));
            states += 1;
        }
        let _ = link.heartbeat();
        if !link.is_handshaken() && link.phase() != linarm_ctl::link::LinkPhase::Handshaking {
            let _ = link.reconnect(now);
        }
    }
    assert!(states >= 50, "only {states} states");
    rt.inject(SimFault::DropBytes {
        dir: linarm_ctl::sim::Direction::ToHost,
        count: 3,
    });
    assert!(rt.truth().unwrap().t_s > 0.0);
    let sim = rt.stop().unwrap();
    assert!(sim.stats().firmware.states >= 50);
}
