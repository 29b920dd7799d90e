//! Exercises: reaching and hand-to-mouth along LINarm's axis, minimum-jerk profiles, repetitions and
//! rest, in each mode; and the bilateral coupling of two devices (Malosio §IV plans "assisted
//! bilateral exercises using both upper limbs" with two coordinated devices).
//!
//! A movement is a straight line along the rail with the minimum-jerk profile (Flash & Hogan 1985):
//! x(τ) = x₀ + (x₁ − x₀)(10τ³ − 15τ⁴ + 6τ⁵), τ = t/T. Reaching (Nelson §8: "a rectilinear motion …
//! reaching for and grasping an object") goes out to the goal, holds, comes back and rests.
//! Hand-to-mouth, in one dimension, is the drinking task's lift–hold–lower (Alt Murphy et al. 2012,
//! Malosio ref. \[5\]): a slower lift toward the body, a longer hold at the mouth, a lower, and rest.
//!
//! [`Exercise::setpoint`] does not allocate: the segments are built once at construction.

use crate::error::{LinarmError, Result};
use crate::types::{Measured, Mode, Setpoint};

/// Minimum-jerk position between `x0` and `x1` \[m\] at normalised time `tau` (the profile is
/// `rehab_core::min_jerk`, shared with the robot's paths).
fn min_jerk_position(x0: f64, x1: f64, tau: f64) -> f64 {
    x0 + (x1 - x0) * rehab_core::min_jerk(tau).0
}

/// One piece of a repetition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// A minimum-jerk movement from `from` to `to` \[m\] over `duration` \[s\].
    Move {
        /// Start. Unit: \[m\].
        from: f64,
        /// End. Unit: \[m\].
        to: f64,
        /// Duration. Unit: \[s\].
        duration: f64,
    },
    /// Stay at `at` \[m\] for `duration` \[s\] after a movement (hold at the goal). The resistive anchor
    /// stays at the preceding movement's start (the patient holds against the spring).
    Hold {
        /// Position. Unit: \[m\].
        at: f64,
        /// Duration. Unit: \[s\].
        duration: f64,
    },
    /// Rest at `at` \[m\] for `duration` \[s\]: the anchor is `at` itself (no resistance).
    Rest {
        /// Position. Unit: \[m\].
        at: f64,
        /// Duration. Unit: \[s\].
        duration: f64,
    },
}

impl Segment {
    fn duration(&self) -> f64 {
        match *self {
            Segment::Move { duration, .. }
            | Segment::Hold { duration, .. }
            | Segment::Rest { duration, .. } => duration,
        }
    }
    /// (reference, anchor) at time `t` \[s\] into the segment; `prev_anchor` is the anchor of the
    /// segment before.
    fn eval(&self, t: f64, prev_anchor: f64) -> (f64, f64) {
        match *self {
            Segment::Move { from, to, duration } => {
                (min_jerk_position(from, to, t / duration), from)
            }
            Segment::Hold { at, .. } => (at, prev_anchor),
            Segment::Rest { at, .. } => (at, at),
        }
    }
    fn ends(&self) -> (f64, f64) {
        match *self {
            Segment::Move { from, to, .. } => (from, to),
            Segment::Hold { at, .. } | Segment::Rest { at, .. } => (at, at),
        }
    }
}

/// Where an exercise is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Progress {
    /// Current repetition, 1-based (0 before the start).
    pub rep: u32,
    /// Repetitions in total.
    pub reps: u32,
    /// Fraction of the whole exercise done, 0..=1.
    pub fraction: f64,
    /// The exercise is over.
    pub done: bool,
}

/// Something that produces the controller's setpoint at each tick.
pub trait Exercise {
    /// Setpoint at session time `t` \[s\] given the newest state, or `None` when the exercise is over.
    fn setpoint(&mut self, t: f64, m: &Measured) -> Option<Setpoint>;
    /// Where the exercise is (after the last `setpoint` call).
    fn progress(&self) -> Progress;
    /// Total duration. Unit: \[s\].
    fn duration(&self) -> f64;
}

/// Parameters shared by the point-to-point exercises.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExerciseParams {
    /// Mode.
    pub mode: Mode,
    /// Desired stiffness k_d (ignored in passive). Unit: \[N/m\].
    pub k_d: f64,
    /// Corrective corridor half-width. Unit: \[m\].
    pub corridor: f64,
    /// Repetitions.
    pub reps: u32,
    /// Rest between repetitions. Unit: \[s\].
    pub rest: f64,
    /// Lead-in hold at the start before the first repetition (lets the device settle). Unit: \[s\].
    pub lead_in: f64,
}

impl Default for ExerciseParams {
    fn default() -> Self {
        Self {
            mode: Mode::Assistive,
            k_d: 300.0,
            corridor: 0.02,
            reps: 10,
            rest: 0.5,
            lead_in: 0.5,
        }
    }
}

/// A repeated sequence of segments (reaching, hand-to-mouth, or any custom one).
#[derive(Clone, Debug, PartialEq)]
pub struct PointToPoint {
    name: &'static str,
    params: ExerciseParams,
    segments: Vec<Segment>,
    rep_duration: f64,
    start: f64,
    progress: Progress,
}

fn positive(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(LinarmError::ExerciseParameter { name, value: v })
    }
}

fn non_negative(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(LinarmError::ExerciseParameter { name, value: v })
    }
}

impl PointToPoint {
    /// A custom exercise: `segments` make one repetition (the last one ends where the first starts);
    /// `params.rest` is appended as a hold at the start position.
    pub fn new(name: &'static str, segments: Vec<Segment>, params: ExerciseParams) -> Result<Self> {
        non_negative("k_d", params.k_d)?;
        non_negative("corridor", params.corridor)?;
        non_negative("rest", params.rest)?;
        non_negative("lead_in", params.lead_in)?;
        if params.reps == 0 {
            return Err(LinarmError::ExerciseParameter {
                name: "reps",
                value: 0.0,
            });
        }
        let Some(first) = segments.first() else {
            return Err(LinarmError::ExerciseParameter {
                name: "segments",
                value: 0.0,
            });
        };
        let start = first.ends().0;
        non_negative("start", start.abs())?;
        let mut segments = segments;
        for s in &segments {
            positive("segment duration", s.duration())?;
            let (a, b) = s.ends();
            non_negative("segment position", a.abs())?;
            non_negative("segment position", b.abs())?;
        }
        if params.rest > 0.0 {
            segments.push(Segment::Rest {
                at: start,
                duration: params.rest,
            });
        }
        let rep_duration = segments.iter().map(Segment::duration).sum();
        Ok(Self {
            name,
            params,
            segments,
            rep_duration,
            start,
            progress: Progress {
                rep: 0,
                reps: params.reps,
                fraction: 0.0,
                done: false,
            },
        })
    }

    /// Reaching: from `start` out to `goal` \[m\] in `t_move` \[s\], hold `t_hold` \[s\], back in
    /// `t_move`, rest.
    pub fn reaching(
        start: f64,
        goal: f64,
        t_move: f64,
        t_hold: f64,
        params: ExerciseParams,
    ) -> Result<Self> {
        positive("t_move", t_move)?;
        let mut segs = vec![Segment::Move {
            from: start,
            to: goal,
            duration: t_move,
        }];
        if t_hold > 0.0 {
            segs.push(Segment::Hold {
                at: goal,
                duration: t_hold,
            });
        }
        segs.push(Segment::Move {
            from: goal,
            to: start,
            duration: t_move,
        });
        Self::new("reaching", segs, params)
    }

    /// Hand-to-mouth along the axis: lift from `table` to `mouth` \[m\] in 1.2·`t_move`, hold 1 s
    /// (drink), lower in `t_move`, rest.
    pub fn hand_to_mouth(
        table: f64,
        mouth: f64,
        t_move: f64,
        params: ExerciseParams,
    ) -> Result<Self> {
        positive("t_move", t_move)?;
        let segs = vec![
            Segment::Move {
                from: table,
                to: mouth,
                duration: 1.2 * t_move,
            },
            Segment::Hold {
                at: mouth,
                duration: 1.0,
            },
            Segment::Move {
                from: mouth,
                to: table,
                duration: t_move,
            },
        ];
        Self::new("hand-to-mouth", segs, params)
    }

    /// Name ("reaching", "hand-to-mouth", or the custom one).
    pub fn name(&self) -> &'static str {
        self.name
    }
    /// Parameters.
    pub fn params(&self) -> &ExerciseParams {
        &self.params
    }
    /// Start position. Unit: \[m\].
    pub fn start(&self) -> f64 {
        self.start
    }
    /// Duration of one repetition (rest included). Unit: \[s\].
    pub fn rep_duration(&self) -> f64 {
        self.rep_duration
    }

    /// (x_ref, x_anchor, rep) at time `t` \[s\], or `None` after the end.
    pub fn reference(&self, t: f64) -> Option<(f64, f64, u32)> {
        let t = if t.is_finite() { t.max(0.0) } else { 0.0 };
        if t < self.params.lead_in {
            return Some((self.start, self.start, 0));
        }
        let t = t - self.params.lead_in;
        let rep = (t / self.rep_duration).floor();
        if rep >= f64::from(self.params.reps) {
            return None;
        }
        let mut local = t - rep * self.rep_duration;
        let mut anchor = self.start;
        for s in &self.segments {
            let d = s.duration();
            let (x, a) = s.eval(local.min(d), anchor);
            if local < d {
                return Some((x, a, rep as u32 + 1));
            }
            anchor = a;
            local -= d;
        }
        Some((self.start, self.start, rep as u32 + 1))
    }
}

impl Exercise for PointToPoint {
    fn setpoint(&mut self, t: f64, _m: &Measured) -> Option<Setpoint> {
        let total = self.duration();
        match self.reference(t) {
            Some((x_ref, x_anchor, rep)) => {
                self.progress.rep = rep;
                self.progress.fraction = if total > 0.0 {
                    (t / total).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                Some(Setpoint {
                    mode: self.params.mode,
                    x_ref,
                    x_anchor,
                    k_d: self.params.k_d,
                    corridor: self.params.corridor,
                })
            }
            None => {
                self.progress.fraction = 1.0;
                self.progress.done = true;
                None
            }
        }
    }
    fn progress(&self) -> Progress {
        self.progress
    }
    fn duration(&self) -> f64 {
        self.params.lead_in + self.rep_duration * f64::from(self.params.reps)
    }
}

/// How two devices are coupled in a bilateral exercise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coupling {
    /// Both devices follow the same exercise reference (a shared target).
    SharedTarget,
    /// The follower's reference is the leader's (filtered) handle position mirrored about `axis` \[m\]:
    /// the patient's leading arm drives the other (mirror therapy).
    Mirror {
        /// The mirror position on the rail. Unit: \[m\].
        axis: f64,
    },
    /// The leader's reference is the exercise's; the follower tracks the leader's handle directly.
    Follow,
}

/// Setpoints of the two devices of a bilateral exercise from the exercise's setpoint `sp` and the
/// leader's filtered handle position `leader_x` \[m\].
pub fn bilateral_setpoints(
    coupling: Coupling,
    sp: &Setpoint,
    leader_x: f64,
) -> (Setpoint, Setpoint) {
    match coupling {
        Coupling::SharedTarget => (*sp, *sp),
        Coupling::Mirror { axis } => {
            let x = 2.0 * axis - leader_x;
            let a = 2.0 * axis - sp.x_anchor;
            (
                *sp,
                Setpoint {
                    mode: Mode::Assistive,
                    x_ref: x,
                    x_anchor: a,
                    ..*sp
                },
            )
        }
        Coupling::Follow => (
            *sp,
            Setpoint {
                mode: Mode::Assistive,
                x_ref: leader_x,
                ..*sp
            },
        ),
    }
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_endpoints_and_midpoint() {
        assert_eq!(min_jerk_position(0.2, 0.5, 0.0), 0.2);
        assert_eq!(min_jerk_position(0.2, 0.5, 1.0), 0.5);
        assert!((min_jerk_position(0.2, 0.5, 0.5) - 0.35).abs() < 1e-15);
    }

    #[test]
    fn reaching_runs_its_reps_and_ends() {
        let p = ExerciseParams {
            reps: 3,
            rest: 0.5,
            lead_in: 0.5,
            ..Default::default()
        };
        let mut ex = PointToPoint::reaching(0.3, 0.5, 1.0, 0.2, p).unwrap();
        assert!((ex.duration() - (0.5 + 3.0 * 2.7)).abs() < 1e-12);
        let m = Measured::default();
        let sp = ex.setpoint(0.5 + 1.0, &m).unwrap();
        assert!((sp.x_ref - 0.5).abs() < 1e-12);
        assert_eq!(ex.progress().rep, 1);
        ex.setpoint(0.5 + 2.7 + 0.1, &m).unwrap();
        assert_eq!(ex.progress().rep, 2);
        assert!(ex.setpoint(ex.duration() + 1e-6, &m).is_none());
        assert!(ex.progress().done);
    }

    #[test]
    fn bad_parameters_are_errors() {
        let p = ExerciseParams {
            reps: 0,
            ..Default::default()
        };
        assert!(PointToPoint::reaching(0.3, 0.5, 1.0, 0.0, p).is_err());
        assert!(PointToPoint::reaching(0.3, 0.5, -1.0, 0.0, ExerciseParams::default()).is_err());
        assert!(
            PointToPoint::reaching(f64::NAN, 0.5, 1.0, 0.0, ExerciseParams::default()).is_err()
        );
    }

    #[test]
    fn mirror_coupling_reflects_the_leader() {
        let sp = Setpoint::hold(0.35, 200.0);
        let (a, b) = bilateral_setpoints(Coupling::Mirror { axis: 0.4 }, &sp, 0.3);
        assert_eq!(a, sp);
        assert!((b.x_ref - 0.5).abs() < 1e-12);
    }
}
