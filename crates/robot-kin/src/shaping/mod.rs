//! Stiffness shaping: choosing the four actuator compliances c ∈ [c_min, c_max] that give the
//! Cartesian compliance C_g(c) = J diag(c) Jᵀ = Σ cᵢ jᵢjᵢᵀ (eq. 23, Nelson et al. 2020) a wanted shape.
//!
//! C_g is linear in c, which makes most objectives convex (semidefinite or second-order cone
//! programs) once the scale of c is homogenised. Every result says whether it is **certified**
//! global (a convex problem solved to a relative duality gap ≤ [`CERTIFIED_GAP`], the gap computed
//! from a dual feasible point we build ourselves) or **local**, and carries a [`Status`]. Bad input is
//! a [`ShapingError`]; an infeasible or non-converged solve is a status.
//!
//! * [`shape_isotropy`] — maximise λmin/λmax (Figs. 15 and 18). The SDP
//!   `min κ s.t. I ≼ Σ xᵢ jᵢjᵢᵀ ≼ κI, c_min t ≤ xᵢ ≤ c_max t`, solved by a fixed-size barrier method
//!   with a closed-form dual certificate (≈ µs, see `benches/optimiser.rs`) or by Clarabel;
//!   [`shape_isotropy_from`] warm-starts it from a nearby solution (the previous waypoint), with
//!   the same certificate, falling back to a cold start when the warm one does not certify.
//! * [`shape_isotropy_practical`] — the same certified optimum κ*, then a second stage: among c
//!   with κ(c) ≤ (1 + ε)β (β the proven lower bound, ε = 1 % by default) the c nearest the previous
//!   waypoint's in log c, or the most central in the box (the optimum is flat: the first stage's
//!   c is an arbitrary, often bang-bang member of a wide near-optimal set).
//! * [`shape_alignment`] — the paper's Fig. 14 objective (angle between the path tangent and the
//!   nearer of the two most compliant axes), local multistart as the paper's fmincon; and the convex
//!   problem that makes the tangent the most compliant principal axis, solved globally.
//! * [`shape_mode`] — assistive/resistive, corrective and passive (§5) as convex problems on the
//!   ratio of tangent to normal compliance with the tangent kept a principal axis.
//! * [`shape_waypoint`] and [`shape_path`] — the redundancy the paper leaves open (§8–9): the elbow
//!   angle ψ optimised together with c, per waypoint (grid then refinement) and over a whole path
//!   (dynamic programming over a ψ grid with a smoothness cost, then local refinement), never worse
//!   than the fixed elbow.
//!
//! ```
//! use robot_kin::nalgebra::Matrix3x4;
//! use robot_kin::shaping::{shape_isotropy, Bounds};
//!
//! let j = Matrix3x4::new(1.0, 0.2, 0.0, -0.3, 0.1, 1.0, 0.4, 0.2, 0.0, -0.2, 1.0, 0.5);
//! let r = shape_isotropy(&j, &Bounds::paper())?;
//! assert!(r.certified() && r.kappa >= 1.0);
//! # Ok::<(), robot_kin::shaping::ShapingError>(())
//! ```

mod alignment;
mod alignment_bound;
mod bounds;
mod error;
mod fast_isotropy;
mod isotropy;
mod local;
mod modes;
mod practical;
mod practical_axis;
mod principal_axis;
mod redundancy;
mod result;
mod sdp;

pub use alignment::{
    shape_alignment, shape_alignment_with, AlignmentBracket, AlignmentOptions, AlignmentResult,
    LocalAlignment, PrincipalAxisAlignment,
};
pub use bounds::{Bounds, RANK_TOL};
pub use error::ShapingError;
pub use isotropy::{
    shape_isotropy, shape_isotropy_along, shape_isotropy_from, shape_isotropy_practical,
    shape_isotropy_with, IsotropySolver, DEFAULT_EPSILON,
};
pub use modes::{shape_mode, shape_mode_practical, Mode, ModeResult};
pub use redundancy::{
    shape_path, shape_path_with, shape_waypoint, Elbow, Objective, PathShape, RedundancyOptions,
    WaypointShape, DEFAULT_CLEARANCE, DEFAULT_JOINT_RATE, DEFAULT_PSI_RATE,
};
pub use result::{
    Certificate, EigenStructure, IsotropyResult, Method, Selection, Start, Status, CERTIFIED_GAP,
};
