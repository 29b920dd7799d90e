//! The end-to-end plan: task → inverse kinematics → stiffness shaping → VSM carriage positions.
//!
//! 1. **Task**: a path with unit tangents (the paper's line or helix, Figs. 12 and 17, Nelson et
//!    al. 2020).
//! 2. **IK**: the elbow in the plane z = 0 (Fig. 12), the pseudoinverse path (eq. 4, Fig. 13), or a
//!    free elbow angle ψ optimised with the compliances ([`robot_kin::shaping::shape_path`]).
//! 3. **Shaping**: actuator compliances cᵢ for the objective, with the bounds
//!    [1/k_max, 1/k_min] taken from the joint stiffness the VSM can actually reach.
//! 4. **VSM**: each joint stiffness kᵢ = 1/cᵢ mapped to the lead-screw carriage position dlᵢ by
//!    the inverse of the joint stiffness map (`vsm_core::StiffnessMap`, built once per plan, Nelson
//!    §6). By default each joint is the agonist/antagonist pair (`vsm_core::AntagonisticVsm`): the
//!    compliance C_g = J diag(c) Jᵀ (eq. 23) assumes a linear, symmetric joint spring, which one
//!    preloaded idler span is not (τ(0) = T₀r ≠ 0); the pair's torque is odd, and a requested
//!    stiffness k sets **both** carriages to the dl with 2k₁(dl) = k. [`Joint::OneSided`] keeps the
//!    single mechanism (one-sided: valid only as a linearisation about its preload).
//!
//! The paper gives no pulley radius; the presets use r = 1, and every plan prints it.
//!
//! Units: SI throughout — carriage positions dl in m, joint stiffnesses in N·m/rad, compliances in
//! rad/(N·m), angles in rad. The paper's own examples are dimensionless (L1 = L2 = 1; the fig8/fig9
//! presets' c = 10, EI = 3); read with those presets, the numbers are those of the paper's figures
//! in metres and newtons.

use robot_kin::nalgebra::{Vector3, Vector4};
use robot_kin::shaping::{
    shape_path_with, Bounds, Elbow, Objective, PathShape, RedundancyOptions, ShapingError, Status,
};
use robot_kin::{HumanArm, KinError, Path, Robot};
use std::fmt::Write as _;
use thiserror::Error;
use vsm_core::{AntagonisticVsm, SolveStatus, StiffnessMap, VsmError, VsmPreset};

/// How each actuator's joint spring is built from the preset's mechanism.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Joint {
    /// Two mechanisms in opposition on the two belt spans (the default): odd torque, τ(0) = 0,
    /// stiffness 2k₁(dl) with both carriages at dl.
    #[default]
    Antagonistic,
    /// One mechanism on one belt span: one-sided and preloaded (τ(0) = T₀r), its dτ/dΔ used as
    /// a symmetric stiffness only as a linearisation about the preload.
    OneSided,
}

impl std::str::FromStr for Joint {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "antagonistic" => Ok(Joint::Antagonistic),
            "one-sided" => Ok(Joint::OneSided),
            other => Err(format!(
                "unknown joint '{other}' (expected antagonistic or one-sided)"
            )),
        }
    }
}

/// Why a plan could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The shaping refused its input.
    #[error("shaping: {0}")]
    Shaping(#[from] ShapingError),
    /// The kinematics refused the path.
    #[error("kinematics: {0}")]
    Kinematics(#[from] KinError),
    /// The VSM model refused (no equilibrium, stiffness out of range).
    #[error("vsm: {0}")]
    Vsm(#[from] VsmError),
    /// The VSM's reachable joint stiffness is not a positive, increasing range.
    #[error("the VSM preset {preset} reaches no usable joint stiffness range: k in [{k_min}, {k_max}] N·m/rad")]
    NoStiffnessRange {
        /// Preset name.
        preset: &'static str,
        /// Smallest positive stiffness found. Unit: \[N·m/rad\].
        k_min: f64,
        /// Largest stiffness found. Unit: \[N·m/rad\].
        k_max: f64,
    },
}

/// The joint stiffness a VSM can reach, and the monotone carriage branch that reaches it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VsmRange {
    /// Smallest usable joint stiffness (> 0). Unit: \[N·m/rad\].
    pub k_min: f64,
    /// Largest joint stiffness. Unit: \[N·m/rad\].
    pub k_max: f64,
    /// Lower end of the monotone carriage branch between the two extremes. Unit: \[m\].
    pub dl_min: f64,
    /// Upper end of that branch. Unit: \[m\].
    pub dl_max: f64,
}

impl VsmRange {
    /// The compliance bounds [1/k_max, 1/k_min] this range allows.
    ///
    /// # Errors
    /// [`PlanError::Shaping`] if the range is degenerate.
    pub fn bounds(&self) -> Result<Bounds, PlanError> {
        Ok(Bounds::new(1.0 / self.k_max, 1.0 / self.k_min)?)
    }
}

/// Samples used to find the reachable range (and to build the inverse map).
const RANGE_SAMPLES: u32 = 81;

/// The plan's inverse map leaves out the flat ends of k(dl), where the local slope is below this
/// fraction of its mean over the branch (`StiffnessMap::without_flat_ends`): at the stiffness peak
/// dk/ddl = 0, and the exact inverse there moved a carriage by 2.2 of its 7.5 travel for a 1 %
/// change of k (the paper's line, fig9). The cost is a few per cent of the stiffest setting.
const MIN_SLOPE_FRACTION: f64 = 0.25;

/// The inverse joint-stiffness map of `preset` for the joint kind, over the preset's carriage range,
/// without the flat ends of k(dl) (a local slope of at least 25 % of the mean).
///
/// # Errors
/// [`PlanError::Vsm`] as [`vsm_core::BeltIdlerVsm::stiffness_map`].
pub fn stiffness_map(preset: &VsmPreset, joint: Joint) -> Result<StiffnessMap, PlanError> {
    Ok(full_map(preset, joint)?.without_flat_ends(MIN_SLOPE_FRACTION)?)
}

/// The inverse map over the whole monotone branch (flat ends included).
fn full_map(preset: &VsmPreset, joint: Joint) -> Result<StiffnessMap, PlanError> {
    Ok(match joint {
        Joint::Antagonistic => AntagonisticVsm::from_span(preset.vsm).stiffness_map(
            preset.dl_min,
            preset.dl_max,
            RANGE_SAMPLES,
        )?,
        Joint::OneSided => preset
            .vsm
            .stiffness_map(preset.dl_min, preset.dl_max, RANGE_SAMPLES)?,
    })
}

/// The reachable joint stiffness dτ/dΔ of `preset` over its carriage range, and the carriage
/// interval between the stiffest and the softest setting, on which the plan inverts the map.
///
/// The true joint stiffness of the belt–idler–beam VSM (vsm-core's `joint_stiffness`, the physical
/// quantity behind the paper's K_app) is not monotone over the paper's carriage range: it peaks
/// just right of the neutral position and falls towards `dl_max` (fig9: ≈ 1.29 at dl ≈ −2.5 down to
/// ≈ 0.46 at dl = 5). The branch between the two extremes is monotone, so every reachable stiffness
/// has one carriage position there.
///
/// # Errors
/// [`PlanError::Vsm`] for a carriage position without equilibrium, [`PlanError::NoStiffnessRange`]
/// when the stiffness is not positive or does not vary.
pub fn vsm_range(preset: &VsmPreset) -> Result<VsmRange, PlanError> {
    range_of(preset, &full_map(preset, Joint::OneSided)?)
}

fn range_of(preset: &VsmPreset, m: &StiffnessMap) -> Result<VsmRange, PlanError> {
    let (k_min, k_max) = (m.k_min(), m.k_max());
    if !(k_min > 0.0 && k_max > k_min && k_max.is_finite()) {
        return Err(PlanError::NoStiffnessRange {
            preset: preset.name,
            k_min,
            k_max,
        });
    }
    let (dl_min, dl_max) = m.dl_range();
    Ok(VsmRange {
        k_min,
        k_max,
        dl_min,
        dl_max,
    })
}

/// One waypoint of the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRow {
    /// Waypoint. Unit: \[m\].
    pub point: Vector3<f64>,
    /// Joint angles. Unit: \[rad\].
    pub theta: Vector4<f64>,
    /// Elbow angle on the elbow circle. Unit: \[rad\].
    pub psi: f64,
    /// Actuator compliances. Unit: \[rad/(N·m)\].
    pub c: Vector4<f64>,
    /// Joint stiffnesses kᵢ = 1/cᵢ. Unit: \[N·m/rad\].
    pub k: Vector4<f64>,
    /// VSM carriage positions (NaN where the root search failed); for the antagonistic joint both
    /// carriages of joint i sit at dlᵢ. Unit: \[m\].
    pub dl: Vector4<f64>,
    /// Carriage travel from the previous waypoint, maxᵢ |dlᵢ,ₖ − dlᵢ,ₖ₋₁| (0 at the first). Unit: \[m\].
    pub carriage_travel: f64,
    /// The certified optimal κ* (isotropy; NaN otherwise): `kappa` is within (1 + ε) of it.
    pub kappa_star: f64,
    /// Clearance to the arm (NaN without an arm). Unit: \[m\].
    pub clearance: f64,
    /// κ = λmax/λmin of C_g.
    pub kappa: f64,
    /// The paper's misalignment (Fig. 14). Unit: \[rad\].
    pub misalignment: f64,
    /// Mode ratio (NaN unless the objective is a mode).
    pub ratio: f64,
    /// Condition number of J.
    pub cond_j: f64,
    /// Whether the shaping is certified global.
    pub certified: bool,
    /// Status of the shaping.
    pub status: Status,
    /// Whether every dlᵢ root search converged.
    pub dl_converged: bool,
}

/// A plan: per-waypoint IK, shaping and VSM settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The objective shaped for.
    pub objective: Objective,
    /// How the elbow was placed.
    pub elbow: Elbow,
    /// The VSM's reachable joint stiffness (for `joint`).
    pub range: VsmRange,
    /// How each joint spring is built.
    pub joint: Joint,
    /// The pulley radius r of the preset (the paper gives none: r = 1 in the presets). Unit: \[m\].
    pub pulley_radius: f64,
    /// ε of the practical isotropy stage.
    pub epsilon: f64,
    /// The compliance bounds used.
    pub bounds: Bounds,
    /// One row per waypoint.
    pub rows: Vec<PlanRow>,
    /// The shaping behind the rows (with its fixed-elbow reference).
    pub shape: PathShape,
}

/// Plans `path` for `objective` with the elbow placed by `elbow` and the VSM of `preset` on every
/// actuator input.
///
/// # Errors
/// [`PlanError`] for a path the robot cannot follow, a shaping input it refuses, or a VSM without a
/// usable stiffness range.
pub fn plan(
    robot: &Robot,
    path: &Path,
    objective: Objective,
    elbow: Elbow,
    preset: &VsmPreset,
    opts: &RedundancyOptions,
) -> Result<Plan, PlanError> {
    plan_with(
        robot,
        path,
        objective,
        elbow,
        preset,
        Joint::default(),
        opts,
        None,
    )
}

/// [`plan`] with the joint kind chosen and, optionally, the patient's arm kept at the clearance
/// margin of `opts` (free ψ only; otherwise reported).
///
/// # Errors
/// As [`plan`].
#[allow(clippy::too_many_arguments)] // the plan's whole problem statement
pub fn plan_with(
    robot: &Robot,
    path: &Path,
    objective: Objective,
    elbow: Elbow,
    preset: &VsmPreset,
    joint: Joint,
    opts: &RedundancyOptions,
    arm: Option<&HumanArm>,
) -> Result<Plan, PlanError> {
    let _span = tracing::debug_span!(
        "plan",
        waypoints = path.points.len(),
        preset = preset.name,
        ?objective,
        ?elbow,
        ?joint
    )
    .entered();
    // The inverse map is built once per plan, not re-sampled per joint and waypoint.
    let map = stiffness_map(preset, joint)?;
    let range = range_of(preset, &map)?;
    let bounds = range.bounds()?;
    tracing::debug!(
        k_min = range.k_min,
        k_max = range.k_max,
        c_min = bounds.c_min(),
        c_max = bounds.c_max(),
        "VSM stiffness range and compliance bounds"
    );
    let shape = shape_path_with(robot, path, objective, elbow, &bounds, opts, arm)?;
    tracing::debug!(
        total_cost = shape.total_cost,
        constraints_met = shape.constraints_met,
        "path shaped"
    );
    let mut rows: Vec<PlanRow> = Vec::with_capacity(shape.waypoints.len());
    for (w, point) in shape.waypoints.iter().zip(&path.points) {
        let k = w.c.map(|c| 1.0 / c);
        let mut dl = Vector4::repeat(f64::NAN);
        let mut dl_converged = true;
        for i in 0..4 {
            // Clamp against rounding at the ends of the range.
            let ki = k[i].clamp(range.k_min, range.k_max);
            match map.dl_for(ki) {
                Ok(s) if s.status == SolveStatus::Converged => dl[i] = s.dl,
                Ok(s) => {
                    tracing::warn!(waypoint = rows.len(), joint = i, k = ki, status = %s.status, "carriage position did not converge");
                    dl[i] = s.dl;
                    dl_converged = false;
                }
                Err(e) => {
                    tracing::warn!(waypoint = rows.len(), joint = i, k = ki, error = %e, "no carriage position for this stiffness");
                    dl_converged = false;
                }
            }
        }
        let carriage_travel = rows.last().map_or(0.0, |p| {
            (0..4).map(|i| (dl[i] - p.dl[i]).abs()).fold(0.0, f64::max)
        });
        rows.push(PlanRow {
            point: *point,
            theta: w.theta,
            psi: w.psi,
            c: w.c,
            k,
            dl,
            carriage_travel,
            kappa_star: w.kappa_star,
            clearance: w.clearance,
            kappa: w.kappa,
            misalignment: w.misalignment,
            ratio: w.ratio,
            cond_j: w.cond_j,
            certified: w.certified,
            status: w.status,
            dl_converged,
        });
    }
    Ok(Plan {
        objective,
        elbow,
        range,
        joint,
        pulley_radius: preset.pulley_radius(),
        epsilon: opts.epsilon,
        bounds,
        rows,
        shape,
    })
}

impl Plan {
    /// The largest carriage travel between neighbouring waypoints. Unit: \[m\].
    pub fn max_carriage_travel(&self) -> f64 {
        self.rows
            .iter()
            .map(|r| r.carriage_travel)
            .fold(0.0, f64::max)
    }

    /// The plan as CSV: one header line, one line per waypoint.
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "i,x,y,z,theta1,theta2,theta3,theta4,psi,c1,c2,c3,c4,k1,k2,k3,k4,dl1,dl2,dl3,dl4,kappa,misalignment_rad,ratio,cond_j,certified,status,kappa_star,carriage_travel,clearance\n",
        );
        for (i, r) in self.rows.iter().enumerate() {
            let _ = write!(s, "{i},{},{},{}", r.point.x, r.point.y, r.point.z);
            for v in r
                .theta
                .iter()
                .chain(std::iter::once(&r.psi))
                .chain(r.c.iter())
                .chain(r.k.iter())
                .chain(r.dl.iter())
            {
                let _ = write!(s, ",{v}");
            }
            let _ = writeln!(
                s,
                ",{},{},{},{},{},{},{},{},{}",
                r.kappa,
                r.misalignment,
                r.ratio,
                r.cond_j,
                r.certified,
                r.status,
                r.kappa_star,
                r.carriage_travel,
                r.clearance
            );
        }
        s
    }

    /// The per-waypoint table for a terminal.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:>3} {:>28} {:>6} {:>27} {:>7} {:>7} {:>7} {:>27} {:>6} {:>6} {:>9}",
            "i",
            "theta [rad]",
            "psi",
            "c (compliance)",
            "kappa*",
            "kappa",
            "mis[deg]",
            "dl (carriage)",
            "travel",
            "clear",
            "cert"
        );
        for (i, r) in self.rows.iter().enumerate() {
            let _ = writeln!(
                s,
                "{i:>3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>7.3} {:>7.3} {:>8.2} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>9}",
                r.theta[0],
                r.theta[1],
                r.theta[2],
                r.theta[3],
                r.psi,
                r.c[0],
                r.c[1],
                r.c[2],
                r.c[3],
                r.kappa_star,
                r.kappa,
                r.misalignment.to_degrees(),
                r.dl[0],
                r.dl[1],
                r.dl[2],
                r.dl[3],
                r.carriage_travel,
                r.clearance,
                if r.certified { "certified" } else { "local" }
            );
        }
        s
    }
}
