//! Batch kernels of `Robot`: many configurations or points in one call, written straight into
//! numpy buffers (the caller's `out=` arrays or fresh ones) with the GIL released. The physics is
//! `robot_kin`'s (`Robot::fk_jacobian` shares the trigonometry of eq 2 and eqs 18–19 per row); this
//! file only moves rows in and out.

use crate::errors::{err, Kind, ToPyErr};
use nalgebra::{Vector3, Vector4};
use pyo3::PyErr;
use robot_kin::{IkBranch, KinError, Robot, Space};

/// What went wrong at which row (so a batch error names the offending configuration).
#[derive(Debug)]
pub enum RowError {
    /// The core refused row `.0`.
    Kin(usize, KinError),
    /// Row `.0` gave a non-finite value (lengths or angles at the edge of f64's range).
    NonFinite(usize),
}

impl ToPyErr for RowError {
    fn to_py(self) -> PyErr {
        match self {
            RowError::Kin(i, e) => {
                let kind = match e {
                    KinError::InvalidArgument { .. } => Kind::Input,
                    _ => Kind::Kinematics,
                };
                err(kind, format!("row {i}: {e}"))
            }
            RowError::NonFinite(i) => err(
                Kind::Input,
                format!("row {i}: the result is not finite (the inputs are outside the range where the model can be evaluated in float64)"),
            ),
        }
    }
}

fn finite(i: usize, v: &[f64]) -> Result<(), RowError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(RowError::NonFinite(i))
    }
}

/// Positions (row-major (N, 3)) and, when `jac` is given, Jacobians (row-major (N, 3, 4)) of the
/// configurations `thetas` (row-major (N, 4)). The slices must have those lengths.
pub fn fk_jacobian_into(
    robot: &Robot,
    thetas: &[f64],
    space: Space,
    pos: Option<&mut [f64]>,
    jac: Option<&mut [f64]>,
) -> Result<(), RowError> {
    let n = thetas.len() / 4;
    let mut pos = pos;
    let mut jac = jac;
    for i in 0..n {
        let t = Vector4::new(
            thetas[4 * i],
            thetas[4 * i + 1],
            thetas[4 * i + 2],
            thetas[4 * i + 3],
        );
        if jac.is_none() {
            // Positions only: the forward kinematics of eq 2 without the Jacobian.
            if let Some(out) = pos.as_deref_mut() {
                let p = robot.fk(&t).map_err(|e| RowError::Kin(i, e))?;
                finite(i, p.as_slice())?;
                out[3 * i..3 * i + 3].copy_from_slice(p.as_slice());
            }
            continue;
        }
        let (p, j) = robot
            .fk_jacobian(&t, space)
            .map_err(|e| RowError::Kin(i, e))?;
        if let Some(out) = pos.as_deref_mut() {
            finite(i, p.as_slice())?;
            out[3 * i..3 * i + 3].copy_from_slice(p.as_slice());
        }
        if let Some(out) = jac.as_deref_mut() {
            finite(i, j.as_slice())?;
            let o = &mut out[12 * i..12 * i + 12];
            for r in 0..3 {
                for c in 0..4 {
                    o[4 * r + c] = j[(r, c)];
                }
            }
        }
    }
    Ok(())
}

/// θ (row-major (N, 4)) for the points (row-major (N, 3)) with the elbow at `psi[i]` (one value
/// for all rows when `psi` has length 1) on branch `branch` (eqs 5–16).
pub fn ik_into(
    robot: &Robot,
    points: &[f64],
    psi: &[f64],
    branch: IkBranch,
    out: &mut [f64],
) -> Result<(), RowError> {
    let n = points.len() / 3;
    for i in 0..n {
        let p = Vector3::new(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
        let s = if psi.len() == 1 { psi[0] } else { psi[i] };
        let t = robot.ik(&p, s, branch).map_err(|e| RowError::Kin(i, e))?;
        finite(i, t.as_slice())?;
        out[4 * i..4 * i + 4].copy_from_slice(t.as_slice());
    }
    Ok(())
}
