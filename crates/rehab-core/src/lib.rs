//! What every part of vsrehab shares, in one place: the **rehabilitation modes** of Nelson et al.
//! 2020, §5 ([`Mode`]: the robot's compliance shaping in `robot-kin` and LINarm's device loop in
//! `linarm-fw` both render them) and the **minimum-jerk profile** ([`min_jerk`]: the timing of the
//! robot's planned paths and of LINarm's exercises).
//!
//! `#![no_std]`, no dependencies, no allocation: the firmware uses it as the host does.
//!
//! ```
//! use rehab_core::{min_jerk, Mode};
//!
//! assert_eq!("assistive".parse::<Mode>(), Ok(Mode::Assistive));
//! let (s, ds, _) = min_jerk(0.5);
//! assert_eq!(s, 0.5);
//! assert_eq!(ds, 1.875); // peak speed: 15/8 of the mean
//! ```

#![no_std]

mod min_jerk;
mod mode;

pub use min_jerk::min_jerk;
pub use mode::{Mode, UnknownMode};
