//! # robot-kin — the redundant 4-DOF double-differential rehabilitation robot
//!
//! Kinematics, Jacobians and Cartesian compliance of the upper-limb robot of Nelson, Nouaille &
//! Poisson, *A redundant rehabilitation robot with a variable stiffness mechanism*, Mech. Mach.
//! Theory 150 (2020) — equation numbers below are the paper's.
//!
//! ## Model and conventions
//! * Chain (eqs. 1–2): T = Rz(θ1) Rx(θ2) Sy(L1) Rz(θ3) Ry(θ4) Sx(L2); base at the origin, links of
//!   lengths L1, L2 \[m\]; the elbow is P1 = (−L1 s1 c2, L1 c1 c2, L1 s2) (eq. 12).
//! * The motors drive the differentials' inputs ϕ = (θ1+θ2, θ2−θ1, θ3+θ4, θ4−θ3) (eq. 17). The
//!   variable-stiffness elements sit on the inputs, so compliances `c` and the compliance matrix
//!   C_g = J diag(c) Jᵀ (eq. 23) default to the ϕ-Jacobian (eq. 19, [`Space::Input`]).
//! * One degree of redundancy: the elbow can be anywhere on the elbow circle of a target (eqs. 5–10),
//!   chosen by an angle ψ — ψ = 0 where the elbow is highest, right-handed about OP ([`ElbowCircle`]).
//! * SI units; angles in radians. Bad input is a typed [`KinError`] naming the value; iterative
//!   solvers report convergence as a status ([`TrackStatus`]).
//!
//! ## Example
//! ```
//! use robot_kin::{nalgebra::Vector3, IkBranch, Robot, Space, ComplianceEllipsoid, compliance};
//!
//! let robot = Robot::new(1.0, 1.0)?;
//! let p = Vector3::new(0.2, 0.2, 0.2);
//! // Closed-form IK with the elbow at its highest point on the circle (ψ = 0).
//! let theta = robot.ik(&p, 0.0, IkBranch::PRIMARY)?;
//! assert!((robot.fk(&theta)? - p).norm() < 1e-12);
//! // Cartesian compliance of unit actuator compliances (eq. 23) and its ellipsoid.
//! let j = robot.jacobian(&theta, Space::Input)?;
//! let c_g = compliance(&j, &robot_kin::nalgebra::Vector4::repeat(1.0))?;
//! let ellipsoid = ComplianceEllipsoid::new(&c_g)?;
//! assert!(ellipsoid.aspect_ratio() >= 1.0);
//! # Ok::<(), robot_kin::KinError>(())
//! ```
#![forbid(unsafe_code)]

pub use nalgebra;

// Clarabel's PSD cones need BLAS/LAPACK: link the system OpenBLAS (docs/build.md).
extern crate openblas_src;

pub mod atlas;
pub mod batch;
pub mod shaping;

mod compliance;
mod differential;
mod elbow_circle;
mod error;
mod fk;
mod human_arm;
mod ik;
mod interference;
mod jacobian;
mod pinv;
mod robot;
mod tracking;
mod trajectory;
mod trig;

pub use compliance::{compliance, compliance_unchecked, ComplianceEllipsoid};
pub use differential::{dtheta_dphi, inputs_to_joints, joints_to_inputs};
pub use elbow_circle::ElbowCircle;
pub use error::KinError;
pub use human_arm::{HumanArm, CONTACT_RADIUS};
pub use ik::{IkBranch, Sign};
pub use interference::{arm_with_lowest_elbow, segment_closest_points, Clearance};
pub use jacobian::{condition_number, null_space, Space};
pub use pinv::{pseudoinverse, PinvOptions, PinvPath, TrackStatus};
pub use robot::Robot;
pub use tracking::TrackedPoint;
pub use trajectory::{
    helix, line, min_jerk, min_jerk_samples, paper_helix, paper_line, polyline, Path, MAX_WAYPOINTS,
};
