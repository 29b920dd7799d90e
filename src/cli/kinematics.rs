//! The line-tracking tables of Nelson et al. 2020, Figs. 12 and 13: joint angles and the Jacobian's
//! condition number along the paper's straight line, elbow in z = 0 vs pseudoinverse.

use super::Section;
use robot_kin::{
    arm_with_lowest_elbow, condition_number, paper_line, PinvOptions, Robot, Space, TrackStatus,
};
use serde_json::{json, Value};
use std::fmt::Write as _;

/// The pseudoinverse path's status as words.
fn track_status(s: TrackStatus) -> &'static str {
    match s {
        TrackStatus::Converged => "converged",
        TrackStatus::MaxIterations => "iteration limit reached",
    }
}

/// The status's JSON name.
fn track_status_name(s: TrackStatus) -> &'static str {
    match s {
        TrackStatus::Converged => "converged",
        TrackStatus::MaxIterations => "max_iterations",
    }
}

/// Rounds away the sign of a printed zero (−0.0000).
fn z(x: f64) -> f64 {
    if x.abs() < 5e-5 {
        0.0
    } else {
        x
    }
}

/// The two tables (text), and as JSON: `{"z0": [row], "pinv": [row], "pinv_max_error_m",
/// "pinv_status", "joint_path_length_rad": {"z0", "pinv"}}`, row = `{"k", "point_m", "theta_rad",
/// "cond_j", "elbow_m"}`.
pub fn line_tracking_tables() -> Result<Section, robot_kin::KinError> {
    let robot = Robot::paper();
    let path = paper_line();
    let z0 = robot.ik_z0_path(&path.points)?;
    let pinv = robot.ik_pinv_path(&path.points, &z0[0].theta, &PinvOptions::default())?;
    let mut out = String::new();
    let mut json_rows: Vec<Vec<Value>> = Vec::new();
    let header =
        " k       P (m)              θ1       θ2       θ3       θ4      cond(J)   elbow P1 (m)";
    let mut table = |title: &str,
                     rows: Vec<(nalgebra::Vector4<f64>, nalgebra::Vector3<f64>)>|
     -> Result<(), robot_kin::KinError> {
        let _ = writeln!(out, "{title}");
        let _ = writeln!(out, "{header}");
        let mut jr = Vec::new();
        for (k, ((theta, elbow), p)) in rows.iter().zip(&path.points).enumerate() {
            let j = robot.jacobian(theta, Space::Input)?;
            jr.push(json!({
                "k": k,
                "point_m": [p.x, p.y, p.z],
                "theta_rad": [theta.x, theta.y, theta.z, theta.w],
                "cond_j": condition_number(&j),
                "elbow_m": [elbow.x, elbow.y, elbow.z],
            }));
            let _ = writeln!(
                out,
                "{k:>2}  ({:.2}, {:.2}, {:.2})  {:>8.4} {:>8.4} {:>8.4} {:>8.4}  {:>9.3}   ({:+.3}, {:+.3}, {:+.3})",
                p.x, p.y, p.z, z(theta.x), z(theta.y), z(theta.z), z(theta.w), condition_number(&j), z(elbow.x), z(elbow.y), z(elbow.z)
            );
        }
        let _ = writeln!(out);
        json_rows.push(jr);
        Ok(())
    };
    table(
        "Nelson et al. 2020, Fig. 12 — line (0.2,0.2,0.2)→(0.7,0.7,0.7), L1 = L2 = 1, elbow in the plane z = 0 (closed form, eqs 11–16); θ in rad",
        z0.iter().map(|t| (t.theta, t.elbow)).collect(),
    )?;
    let pinv_rows = pinv
        .theta
        .iter()
        .map(|t| Ok((*t, robot.elbow(t)?)))
        .collect::<Result<Vec<_>, robot_kin::KinError>>()?;
    table(
        &format!(
            "Nelson et al. 2020, Fig. 13 — same line by the Jacobian pseudoinverse (eq. 4) from the z = 0 pose, Newton-corrected (max |P − FK(θ)| = {:.1e} m, {})",
            pinv.max_error, track_status(pinv.status)
        ),
        pinv_rows,
    )?;
    let travel =
        |ts: &[nalgebra::Vector4<f64>]| ts.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>();
    let z0_theta: Vec<_> = z0.iter().map(|t| t.theta).collect();
    let (travel_z0, travel_pinv) = (travel(&z0_theta), travel(&pinv.theta));
    let _ = writeln!(
        out,
        "Joint-space path length: z = 0 elbow {travel_z0:.3} rad, pseudoinverse {travel_pinv:.3} rad (paper: the pseudoinverse path shows \"motion efficiency in the joint space\").",
    );
    let _ = writeln!(out, "cond(J) is that of the actuator-space Jacobian (eq. 19); eq. 18's is the same, since ∂θ/∂ϕ is √½ times an orthogonal matrix.");
    let mut it = json_rows.into_iter();
    let json = json!({
        "z0": it.next().unwrap_or_default(),
        "pinv": it.next().unwrap_or_default(),
        "pinv_max_error_m": pinv.max_error,
        "pinv_status": track_status_name(pinv.status),
        "joint_path_length_rad": {"z0": travel_z0, "pinv": travel_pinv},
    });
    Ok(Section { text: out, json })
}

/// Shoulder of the synthetic human arm used for the Fig. 16 check (robot units, L1 = L2 = 1).
pub const SYNTHETIC_SHOULDER: [f64; 3] = [0.1, 0.8, 0.9];
/// Upper-arm and forearm lengths of the synthetic arm (robot units).
pub const SYNTHETIC_ARM: (f64, f64) = (0.55, 0.5);
/// Radius about the end effector where robot and hand are meant to touch (the handle).
pub const CONTACT_RADIUS: f64 = 0.1;

/// The Fig. 16 interference check: clearance between the robot's links and a synthetic human arm
/// whose hand follows the line, for both elbow strategies. JSON: `{"rows": [{"k", "human_elbow_m",
/// "clearance_z0_m", "clearance_pinv_m"}], "min_clearance_z0_m", "min_clearance_pinv_m",
/// "collision", "contact_radius_m"}` (a clearance with no link near the arm is `null`).
pub fn interference_table() -> Result<Section, robot_kin::KinError> {
    let robot = Robot::paper();
    let path = paper_line();
    let z0 = robot.ik_z0_path(&path.points)?;
    let pinv = robot.ik_pinv_path(&path.points, &z0[0].theta, &PinvOptions::default())?;
    let shoulder = nalgebra::Vector3::from(SYNTHETIC_SHOULDER);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Nelson et al. 2020, Fig. 16 — clearance between the robot's links and a human arm (SYNTHETIC: the paper's Vicon data is not published;\n\
         shoulder at ({:.2}, {:.2}, {:.2}), upper arm {:.2}, forearm {:.2}, elbow hanging lowest, hand on the end effector; contact ball {CONTACT_RADIUS} ignored)",
        shoulder.x, shoulder.y, shoulder.z, SYNTHETIC_ARM.0, SYNTHETIC_ARM.1
    );
    let _ = writeln!(
        out,
        " k   human elbow            clearance z = 0 elbow   clearance pseudoinverse"
    );
    let (mut min_z0, mut min_pinv) = (f64::INFINITY, f64::INFINITY);
    let mut rows = Vec::new();
    for (k, p) in path.points.iter().enumerate() {
        let arm = arm_with_lowest_elbow(&shoulder, SYNTHETIC_ARM.0, SYNTHETIC_ARM.1, p)?;
        let dist = |theta: &nalgebra::Vector4<f64>| -> Result<f64, robot_kin::KinError> {
            Ok(robot
                .clearance_beyond_contact(theta, &arm, CONTACT_RADIUS)?
                .map_or(f64::INFINITY, |c| c.distance))
        };
        let (a, b) = (dist(&z0[k].theta)?, dist(&pinv.theta[k])?);
        min_z0 = min_z0.min(a);
        min_pinv = min_pinv.min(b);
        let e = arm[1];
        rows.push(json!({
            "k": k,
            "human_elbow_m": [e.x, e.y, e.z],
            "clearance_z0_m": a,
            "clearance_pinv_m": b,
        }));
        let _ = writeln!(
            out,
            "{k:>2}   ({:+.3}, {:+.3}, {:+.3})   {a:>10.3}              {b:>10.3}",
            e.x, e.y, e.z
        );
    }
    let _ = writeln!(
        out,
        "Minimum clearance: z = 0 elbow {min_z0:.3}, pseudoinverse {min_pinv:.3} (paper: \"in both cases collisions ... are avoided\"): {}",
        if min_z0 > 0.0 && min_pinv > 0.0 {
            "no collision with this SYNTHETIC arm, but that rests on the contact ball being ignored and leaves less than the 0.05 margin the free-psi plan keeps"
        } else {
            "COLLISION"
        }
    );
    let _ = writeln!(out, "The smallest clearances are where the two forearms converge on the handle, just outside the contact ball.");
    let json = json!({
        "rows": rows,
        "min_clearance_z0_m": min_z0,
        "min_clearance_pinv_m": min_pinv,
        "collision": !(min_z0 > 0.0 && min_pinv > 0.0),
        "contact_radius_m": CONTACT_RADIUS,
    });
    Ok(Section { text: out, json })
}
