//! Bilateral exercises: two devices on one schedule (Malosio §IV).

use crate::controller::SpringModel;
use crate::device::Device;
use crate::error::Result;
use crate::exercise::{bilateral_setpoints, Coupling, Exercise, Progress};
use crate::fault::Fault;
use crate::rt_loop::Clock;
use crate::session::{Session, SessionEnd, SessionSummary, TickReport};
use crate::types::Setpoint;

/// Run a bilateral exercise on two devices (Malosio §IV: "the coordinate motion of two distinct
/// devices … to perform assisted bilateral exercises using both upper limbs"). Device `a` leads:
/// it gets the exercise's setpoint; device `b` gets the coupled one ([`bilateral_setpoints`]: the
/// same target, the mirror of `a`'s handle, or `a`'s handle itself). Both run on one schedule
/// (`a`'s period, on `clock`); a fault on either safe-stops both (the other one with
/// [`Fault::Aborted`]).
pub fn run_bilateral<
    DA: Device,
    DB: Device,
    SA: SpringModel,
    SB: SpringModel,
    C: Clock,
    E: Exercise,
>(
    a: &mut Session<DA, SA>,
    b: &mut Session<DB, SB>,
    coupling: Coupling,
    exercise: &mut E,
    clock: &mut C,
    mut observer: impl FnMut(&TickReport, Option<&TickReport>),
) -> Result<(SessionSummary, SessionSummary)> {
    let mut ra = a.begin(clock)?;
    // If `b` cannot start, `ra`'s guard safe-stops `a` on the way out.
    let mut rb = b.begin(clock)?;
    let (ea, eb) = loop {
        let (now, dt) = match ra.wait(clock) {
            Ok(x) => x,
            Err(end) => break (end, SessionEnd::Faulted(Fault::Aborted)),
        };
        let mut sp_a: Option<(Setpoint, Progress)> = None;
        let mut rep_a: Option<TickReport> = None;
        let end_a = ra.tick(
            clock,
            now,
            dt,
            |t, m| {
                let r = exercise.setpoint(t, m).map(|sp| (sp, exercise.progress()));
                sp_a = r;
                r
            },
            |r, _| rep_a = Some(*r),
        );
        if let Some(end) = end_a {
            let partner = match end {
                SessionEnd::Faulted(_) => SessionEnd::Faulted(Fault::Aborted),
                other => other,
            };
            break (end, partner);
        }
        let leader_x = ra.session().controller().telemetry().position;
        let coupled = sp_a.map(|(sp, p)| (bilateral_setpoints(coupling, &sp, leader_x).1, p));
        let mut rep_b: Option<TickReport> = None;
        let end_b = rb.tick(clock, now, dt, |_, _| coupled, |r, _| rep_b = Some(*r));
        if let Some(r) = rep_a.as_ref() {
            observer(r, rep_b.as_ref());
        }
        if let Some(end) = end_b {
            let partner = match end {
                SessionEnd::Faulted(_) => SessionEnd::Faulted(Fault::Aborted),
                other => other,
            };
            break (partner, end);
        }
    };
    let sa = ra.end(ea, clock);
    let sb = rb.end(eb, clock);
    Ok((sa, sb))
}
