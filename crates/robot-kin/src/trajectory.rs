//! Task paths: the paper's straight line and helix (Nelson et al. 2020, §8, Figs. 12 and 17),
//! arbitrary polylines, and minimum-jerk timing (Flash & Hogan 1985).

use crate::error::{check_finite, KinError};
use nalgebra::Vector3;
use std::f64::consts::TAU;

/// Waypoints with the unit path tangent at each.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Waypoints. Unit: \[m\].
    pub points: Vec<Vector3<f64>>,
    /// Unit tangent (direction of travel) at each waypoint.
    pub tangents: Vec<Vector3<f64>>,
}

impl Path {
    /// Number of waypoints.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no waypoints.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Most waypoints a generated path may have (a path is held in memory: asking for more must be an
/// error, not an allocation failure that aborts the process).
pub const MAX_WAYPOINTS: usize = 10_000_000;

fn check_count(n: usize, min: usize) -> Result<(), KinError> {
    if n < min {
        return Err(KinError::InvalidArgument {
            name: "n",
            value: n as f64,
            reason: "too few waypoints (a line needs 2, a helix 2)",
        });
    }
    if n > MAX_WAYPOINTS {
        return Err(KinError::InvalidArgument {
            name: "n",
            value: n as f64,
            reason: "more than MAX_WAYPOINTS = 10 000 000 waypoints",
        });
    }
    Ok(())
}

/// The paper's line (0.2, 0.2, 0.2) → (0.7, 0.7, 0.7) with 11 waypoints (Fig. 12).
pub fn paper_line() -> Path {
    let p0 = Vector3::new(0.2, 0.2, 0.2);
    let p1 = Vector3::new(0.7, 0.7, 0.7);
    let t = (p1 - p0).normalize();
    let points = (0..11)
        .map(|i| p0 + (p1 - p0) * (i as f64 / 10.0))
        .collect();
    Path {
        points,
        tangents: vec![t; 11],
    }
}

/// `n` equally spaced waypoints from `p0` to `p1` (both included).
///
/// # Errors
/// [`KinError::NonFinite`], [`KinError::InvalidArgument`] for n < 2 or p0 = p1.
pub fn line(p0: &Vector3<f64>, p1: &Vector3<f64>, n: usize) -> Result<Path, KinError> {
    check_finite("p0", p0.as_slice())?;
    check_finite("p1", p1.as_slice())?;
    check_count(n, 2)?;
    let d = p1 - p0;
    let len = d.norm();
    if len <= f64::MIN_POSITIVE || !len.is_finite() {
        return Err(KinError::InvalidArgument {
            name: "|p1 − p0|",
            value: len,
            reason: "a line needs two distinct finite end points",
        });
    }
    let t = d / len;
    let points = (0..n)
        .map(|i| p0 + d * (i as f64 / (n - 1) as f64))
        .collect();
    Ok(Path {
        points,
        tangents: vec![t; n],
    })
}

/// A helix about the vertical through `center`: p(s) = center + (r cos 2πks, r sin 2πks, h k s)
/// for s ∈ [0, 1], k = `turns`, h = `pitch` (rise per turn), `n` waypoints.
///
/// # Errors
/// [`KinError::NonFinite`], [`KinError::InvalidArgument`] for n < 2, radius ≤ 0 or turns ≤ 0.
pub fn helix(
    center: &Vector3<f64>,
    radius: f64,
    pitch: f64,
    turns: f64,
    n: usize,
) -> Result<Path, KinError> {
    check_finite("center", center.as_slice())?;
    check_finite("radius, pitch, turns", &[radius, pitch, turns])?;
    check_count(n, 2)?;
    if radius <= 0.0 {
        return Err(KinError::NonPositiveLength {
            name: "radius",
            value: radius,
        });
    }
    if turns <= 0.0 {
        return Err(KinError::InvalidArgument {
            name: "turns",
            value: turns,
            reason: "must be > 0",
        });
    }
    let mut points = Vec::with_capacity(n);
    let mut tangents = Vec::with_capacity(n);
    for i in 0..n {
        let s = i as f64 / (n - 1) as f64;
        let a = TAU * turns * s;
        let (sa, ca) = a.sin_cos();
        points.push(center + Vector3::new(radius * ca, radius * sa, pitch * turns * s));
        tangents.push(Vector3::new(-radius * TAU * sa, radius * TAU * ca, pitch).normalize());
    }
    Ok(Path { points, tangents })
}

/// The helix used for the paper's second example (Fig. 17), whose parameters the paper does not
/// print: one turn of radius 0.2 m and pitch 0.3 m about (0.4, 0.4, 0.3), inside the L1 = L2 = 1
/// workspace. `n` waypoints.
///
/// # Errors
/// [`KinError::InvalidArgument`] for n < 2.
pub fn paper_helix(n: usize) -> Result<Path, KinError> {
    helix(&Vector3::new(0.4, 0.4, 0.3), 0.2, 0.3, 1.0, n)
}

/// A polyline through `vertices` resampled at `n` points equally spaced in arc length; the tangent
/// is that of the segment each point lies on.
///
/// # Errors
/// [`KinError::NonFinite`]; [`KinError::InvalidArgument`] for fewer than 2 vertices, n < 2, or a
/// polyline of zero length.
pub fn polyline(vertices: &[Vector3<f64>], n: usize) -> Result<Path, KinError> {
    for v in vertices {
        check_finite("vertex", v.as_slice())?;
    }
    check_count(n, 2)?;
    if vertices.len() < 2 {
        return Err(KinError::InvalidArgument {
            name: "vertices",
            value: vertices.len() as f64,
            reason: "a polyline needs at least 2 vertices",
        });
    }
    let segs: Vec<(Vector3<f64>, Vector3<f64>, f64)> = vertices
        .windows(2)
        .filter_map(|w| match w {
            [a, b] => Some((*a, *b, (b - a).norm())),
            _ => None,
        })
        .filter(|s| s.2 > 0.0)
        .collect();
    let total: f64 = segs.iter().map(|s| s.2).sum();
    if segs.is_empty() || total <= 0.0 || !total.is_finite() {
        return Err(KinError::InvalidArgument {
            name: "polyline length",
            value: total,
            reason: "must be finite and > 0",
        });
    }
    let mut points = Vec::with_capacity(n);
    let mut tangents = Vec::with_capacity(n);
    for i in 0..n {
        let mut s = total * i as f64 / (n - 1) as f64;
        for (k, (a, b, l)) in segs.iter().enumerate() {
            if s <= *l || k + 1 == segs.len() {
                let u = (s / l).clamp(0.0, 1.0);
                points.push(a + (b - a) * u);
                tangents.push((b - a) / *l);
                break;
            }
            s -= l;
        }
    }
    Ok(Path { points, tangents })
}

/// The minimum-jerk profile (`rehab_core::min_jerk`): s(τ) and its derivatives at normalised time τ.
pub use rehab_core::min_jerk;

/// Positions along `path` at `n_samples` instants of a minimum-jerk traversal of total `duration`,
/// progress measured in arc length along the waypoints. Returns (time \[s\], position \[m\]) pairs.
///
/// # Errors
/// As [`polyline`]; [`KinError::NonFinite`] for a non-finite duration,
/// [`KinError::InvalidArgument`] for duration ≤ 0.
pub fn min_jerk_samples(
    path: &Path,
    duration: f64,
    n_samples: usize,
) -> Result<Vec<(f64, Vector3<f64>)>, KinError> {
    check_finite("duration", &[duration])?;
    if duration <= 0.0 {
        return Err(KinError::InvalidArgument {
            name: "duration",
            value: duration,
            reason: "must be > 0 s",
        });
    }
    let fine = polyline(&path.points, 2001)?;
    check_count(n_samples, 2)?;
    let mut out = Vec::with_capacity(n_samples);
    for i in 0..n_samples {
        let t = duration * i as f64 / (n_samples - 1) as f64;
        let (s, _, _) = min_jerk(t / duration);
        let idx = ((s * 2000.0).round() as usize).min(2000);
        if let Some(p) = fine.points.get(idx) {
            out.push((t, *p));
        }
    }
    Ok(out)
}
