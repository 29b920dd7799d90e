//! Batch kernels: many configurations, points or Jacobians in one call, over flat row-major
//! buffers (what numpy hands over: θ as (N, 4), points as (N, 3), J as (N, 3, 4)), split into
//! chunks across a rayon pool.
//!
//! The physics is the per-row calls' ([`Robot::fk_jacobian`] shares the trigonometry of eq. 2 and
//! eqs. 18–19; [`Robot::ik`] is eqs. 5–16; [`shape_isotropy_practical`] the certified SDP of §8):
//! this file only moves rows in and out. Each row is computed exactly as the single call computes
//! it, whatever the thread count, so results never depend on `threads` (no warm start crosses a
//! row). An error names the lowest failing row.
//!
//! `threads`: `None` runs on rayon's global pool (all cores, or `RAYON_NUM_THREADS`), `Some(1)`
//! on the calling thread, `Some(n)` on a pool of n threads built for the call (≈ 0.1 ms). Batches
//! too small to be worth splitting run on the calling thread.
//!
//! ```
//! use robot_kin::{batch, Robot, Space};
//!
//! let robot = Robot::paper();
//! let thetas = [0.1, 0.2, 0.3, 0.4, -0.3, 0.5, 1.0, 0.2]; // two rows of θ [rad]
//! let mut pos = [0.0; 6];
//! let mut jac = [0.0; 24];
//! batch::fk_jacobian(&robot, &thetas, Space::Input, Some(&mut pos), Some(&mut jac), None)?;
//! let (p, j) = robot.fk_jacobian(&robot_kin::nalgebra::Vector4::new(-0.3, 0.5, 1.0, 0.2), Space::Input)?;
//! assert_eq!(&pos[3..], p.as_slice());
//! assert_eq!(jac[12 + 4], j[(1, 0)]); // row-major (3, 4) per configuration
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::shaping::{shape_isotropy_practical, Bounds, IsotropyResult, ShapingError};
use crate::{IkBranch, KinError, Robot, Space};
use nalgebra::{Matrix3x4, Vector3, Vector4};
use rayon::prelude::*;
use thiserror::Error;

/// Fewest kinematics rows per chunk (≈ 0.05–0.1 ms of work: below that, splitting costs more
/// than it gains).
pub const MIN_KINEMATICS_CHUNK: usize = 1024;

/// What went wrong in a batch, and at which row.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum BatchError {
    /// The kinematics refused row `row`.
    #[error("row {row}: {source}")]
    Kinematics {
        /// The row (0-based).
        row: usize,
        /// Why.
        source: KinError,
    },
    /// Shaping refused row `row` (a non-finite or rank-deficient Jacobian, bad bounds or ε).
    #[error("row {row}: {source}")]
    Shaping {
        /// The row (0-based).
        row: usize,
        /// Why.
        source: ShapingError,
    },
    /// Row `row` gave a non-finite value (inputs at the edge of float64's range).
    #[error("row {row}: the result is not finite (the inputs are outside the range where the model can be evaluated in float64)")]
    NonFinite {
        /// The row (0-based).
        row: usize,
    },
    /// A buffer's length does not match the rows.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// Which buffer.
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// Its length.
        got: usize,
    },
    /// `threads` is 0, or a pool of that size could not be started.
    #[error("threads: {reason}, got {requested}")]
    Threads {
        /// The requested thread count.
        requested: usize,
        /// Why it was refused.
        reason: &'static str,
    },
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), BatchError> {
    if got == expected {
        Ok(())
    } else {
        Err(BatchError::Length {
            what,
            expected,
            got,
        })
    }
}

/// The rows of a row-major buffer of `width` values per row.
fn rows(what: &'static str, buf: &[f64], width: usize) -> Result<usize, BatchError> {
    let n = buf.len() / width;
    check_len(what, buf.len(), n * width)?;
    Ok(n)
}

fn finite(row: usize, v: &[f64]) -> Result<(), BatchError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(BatchError::NonFinite { row })
    }
}

/// The workers a batch will use: 1 for `Some(1)` or when rayon's global pool has one thread.
fn workers(threads: Option<usize>) -> Result<usize, BatchError> {
    match threads {
        Some(0) => Err(BatchError::Threads {
            requested: 0,
            reason: "must be >= 1",
        }),
        Some(k) => Ok(k),
        None => Ok(rayon::current_num_threads()),
    }
}

/// Rows per chunk for `n` rows on `w` workers: about four chunks per worker (load balance on a
/// shared machine), never fewer than `min_rows`.
fn chunk_rows(n: usize, w: usize, min_rows: usize) -> usize {
    n.div_ceil(4 * w.max(1)).max(min_rows).max(1)
}

/// A thread count that was refused: 0, or a pool of that size that could not be started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("threads: {reason}, got {requested}")]
pub struct PoolError {
    /// The requested thread count.
    pub requested: usize,
    /// Why it was refused.
    pub reason: &'static str,
}

impl From<PoolError> for BatchError {
    fn from(e: PoolError) -> Self {
        BatchError::Threads {
            requested: e.requested,
            reason: e.reason,
        }
    }
}

/// Runs `run` so that its rayon work uses `threads` workers: `None` (or the current pool's size)
/// in the current pool, `Some(k)` in a pool of k threads built for the call. The one place the
/// crate's thread policy lives (the batch kernels, the atlas) and what bindings use for theirs.
///
/// # Errors
/// [`PoolError`] for `Some(0)` or a pool that could not be started.
pub fn in_pool<T: Send>(
    threads: Option<usize>,
    run: impl FnOnce() -> T + Send,
) -> Result<T, PoolError> {
    match threads {
        Some(0) => Err(PoolError {
            requested: 0,
            reason: "must be >= 1",
        }),
        Some(k) if k != rayon::current_num_threads() => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(k)
            .build()
            .map_err(|_| PoolError {
                requested: k,
                reason: "could not start a thread pool of that size",
            })?
            .install(run)),
        _ => Ok(run()),
    }
}

/// Runs `f` on every task, on `threads` workers; the first (lowest) task's error wins.
fn run_tasks<T: Send>(
    tasks: Vec<T>,
    threads: Option<usize>,
    f: impl Fn(T) -> Result<(), BatchError> + Sync + Send,
) -> Result<(), BatchError> {
    if workers(threads)? == 1 || tasks.len() <= 1 {
        return tasks.into_iter().try_for_each(f);
    }
    in_pool(threads, || {
        let results: Vec<Result<(), BatchError>> = tasks.into_par_iter().map(&f).collect();
        results.into_iter().collect()
    })?
}

/// Splits an optional output buffer into `chunks` pieces of `rows × stride` values (the last one
/// shorter), or `chunks` `None`s.
fn split_out(
    out: Option<&mut [f64]>,
    stride: usize,
    rows: usize,
    chunks: usize,
) -> Vec<Option<&mut [f64]>> {
    match out {
        Some(o) => o.chunks_mut(rows * stride).map(Some).collect(),
        None => (0..chunks).map(|_| None).collect(),
    }
}

/// Positions and, when `jac` is given, Jacobians of the configurations `thetas`.
///
/// * `thetas`: θ \[rad\], row-major (N, 4).
/// * `pos`: filled with the end-effector positions \[m\], row-major (N, 3) (eq. 2).
/// * `jac`: filled with the Jacobians \[m/rad\] in `space`, row-major (N, 3, 4) (eqs. 18–19).
///
/// With `jac` `None` only the forward kinematics runs. Rows are independent and split over
/// `threads` workers (see the module docs).
///
/// # Errors
/// [`BatchError::Length`] for buffers of the wrong length (`thetas` not a multiple of 4, `pos`
/// not 3N, `jac` not 12N), [`BatchError::Kinematics`] for a non-finite angle,
/// [`BatchError::NonFinite`] for a non-finite result, [`BatchError::Threads`] for `Some(0)`. The
/// outputs' rows before the failing chunk may have been written.
pub fn fk_jacobian(
    robot: &Robot,
    thetas: &[f64],
    space: Space,
    pos: Option<&mut [f64]>,
    jac: Option<&mut [f64]>,
    threads: Option<usize>,
) -> Result<(), BatchError> {
    let n = rows("thetas", thetas, 4)?;
    if let Some(p) = pos.as_deref() {
        check_len("positions", p.len(), 3 * n)?;
    }
    if let Some(j) = jac.as_deref() {
        check_len("jacobians", j.len(), 12 * n)?;
    }
    if n == 0 {
        return Ok(());
    }
    let rows = chunk_rows(n, workers(threads)?, MIN_KINEMATICS_CHUNK);
    let chunks = n.div_ceil(rows);
    let tasks: Vec<_> = thetas
        .chunks(4 * rows)
        .zip(split_out(pos, 3, rows, chunks))
        .zip(split_out(jac, 12, rows, chunks))
        .enumerate()
        .map(|(k, ((t, p), j))| (k * rows, t, p, j))
        .collect();
    run_tasks(tasks, threads, |(first, t, p, j)| {
        fk_jacobian_rows(robot, first, t, space, p, j)
    })
}

fn fk_jacobian_rows(
    robot: &Robot,
    first: usize,
    thetas: &[f64],
    space: Space,
    mut pos: Option<&mut [f64]>,
    mut jac: Option<&mut [f64]>,
) -> Result<(), BatchError> {
    for (i, th) in thetas.chunks_exact(4).enumerate() {
        let row = first + i;
        let t = Vector4::new(th[0], th[1], th[2], th[3]);
        let Some(out_j) = jac.as_deref_mut() else {
            // Positions only: the forward kinematics of eq. 2 without the Jacobian.
            if let Some(out) = pos.as_deref_mut() {
                let p = robot
                    .fk(&t)
                    .map_err(|source| BatchError::Kinematics { row, source })?;
                finite(row, p.as_slice())?;
                out[3 * i..3 * i + 3].copy_from_slice(p.as_slice());
            }
            continue;
        };
        let (p, j) = robot
            .fk_jacobian(&t, space)
            .map_err(|source| BatchError::Kinematics { row, source })?;
        finite(row, j.as_slice())?;
        let o = &mut out_j[12 * i..12 * i + 12];
        for r in 0..3 {
            for c in 0..4 {
                o[4 * r + c] = j[(r, c)];
            }
        }
        if let Some(out) = pos.as_deref_mut() {
            finite(row, p.as_slice())?;
            out[3 * i..3 * i + 3].copy_from_slice(p.as_slice());
        }
    }
    Ok(())
}

/// Closed-form inverse kinematics (eqs. 5–16) of `points` (row-major (N, 3) \[m\]) with the elbow
/// at `psi[i]` \[rad\] (one value for every row when `psi` has length 1) on `branch`, into `out`
/// (row-major (N, 4) θ \[rad\]).
///
/// # Errors
/// [`BatchError::Length`] for buffers of the wrong length, [`BatchError::Kinematics`] for a
/// point out of reach, at the origin or non-finite, [`BatchError::NonFinite`] for a non-finite
/// result, [`BatchError::Threads`] for `Some(0)`.
pub fn ik(
    robot: &Robot,
    points: &[f64],
    psi: &[f64],
    branch: IkBranch,
    out: &mut [f64],
    threads: Option<usize>,
) -> Result<(), BatchError> {
    let n = rows("points", points, 3)?;
    if psi.len() != 1 {
        check_len("psi", psi.len(), n)?;
    }
    check_len("thetas", out.len(), 4 * n)?;
    if n == 0 {
        return Ok(());
    }
    let rows = chunk_rows(n, workers(threads)?, MIN_KINEMATICS_CHUNK);
    let tasks: Vec<_> = points
        .chunks(3 * rows)
        .zip(out.chunks_mut(4 * rows))
        .enumerate()
        .map(|(k, (p, o))| (k * rows, p, o))
        .collect();
    run_tasks(tasks, threads, |(first, pts, o)| {
        for (i, p) in pts.chunks_exact(3).enumerate() {
            let row = first + i;
            let s = if psi.len() == 1 { psi[0] } else { psi[row] };
            let t = robot
                .ik(&Vector3::new(p[0], p[1], p[2]), s, branch)
                .map_err(|source| BatchError::Kinematics { row, source })?;
            finite(row, t.as_slice())?;
            o[4 * i..4 * i + 4].copy_from_slice(t.as_slice());
        }
        Ok(())
    })
}

/// [`shape_isotropy_practical`] of every Jacobian in `jacobians` (each row independent: no
/// previous waypoint, so with ε > 0 the most central ε-optimal c), split over `threads` workers.
///
/// # Errors
/// [`BatchError::Shaping`] for the lowest row the shaping refused, [`BatchError::NonFinite`] for
/// a non-finite c or κ, [`BatchError::Threads`] for `Some(0)`.
pub fn shape_isotropy(
    jacobians: &[Matrix3x4<f64>],
    bounds: &Bounds,
    epsilon: f64,
    threads: Option<usize>,
) -> Result<Vec<IsotropyResult>, BatchError> {
    let n = jacobians.len();
    let mut out: Vec<Option<IsotropyResult>> = vec![None; n];
    if n > 0 {
        // One certified solve is ~10 µs: a chunk of a few rows is already worth a worker.
        let rows = chunk_rows(n, workers(threads)?, 4);
        let tasks: Vec<_> = jacobians
            .chunks(rows)
            .zip(out.chunks_mut(rows))
            .enumerate()
            .map(|(k, (j, o))| (k * rows, j, o))
            .collect();
        run_tasks(tasks, threads, |(first, js, o)| {
            for (i, (j, slot)) in js.iter().zip(o.iter_mut()).enumerate() {
                let row = first + i;
                let r = shape_isotropy_practical(j, bounds, epsilon, None)
                    .map_err(|source| BatchError::Shaping { row, source })?;
                finite(row, r.c.as_slice())?;
                finite(row, &[r.kappa, r.kappa_star])?;
                *slot = Some(r);
            }
            Ok(())
        })?;
    }
    // Every slot is filled once run_tasks returned Ok.
    Ok(out.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaping::shape_isotropy_practical;

    /// Deterministic pseudo-random angles in [−3, 3) (xorshift).
    fn angles(n: usize) -> Vec<f64> {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
            })
            .collect()
    }

    #[test]
    fn fk_jacobian_rows_equal_the_single_calls_on_any_thread_count() {
        let robot = Robot::paper();
        let n = 5000;
        let th = angles(4 * n);
        for threads in [Some(1), Some(2), Some(3), None] {
            let mut pos = vec![0.0; 3 * n];
            let mut jac = vec![0.0; 12 * n];
            fk_jacobian(
                &robot,
                &th,
                Space::Joint,
                Some(&mut pos),
                Some(&mut jac),
                threads,
            )
            .unwrap();
            let mut fk_only = vec![0.0; 3 * n];
            fk_jacobian(&robot, &th, Space::Joint, Some(&mut fk_only), None, threads).unwrap();
            for i in 0..n {
                let t = Vector4::from_column_slice(&th[4 * i..4 * i + 4]);
                let (p, j) = robot.fk_jacobian(&t, Space::Joint).unwrap();
                assert_eq!(&pos[3 * i..3 * i + 3], p.as_slice(), "row {i}");
                assert_eq!(&fk_only[3 * i..3 * i + 3], robot.fk(&t).unwrap().as_slice());
                for r in 0..3 {
                    for c in 0..4 {
                        assert_eq!(jac[12 * i + 4 * r + c], j[(r, c)], "row {i} ({r}, {c})");
                    }
                }
            }
        }
    }

    #[test]
    fn the_lowest_failing_row_is_named_whatever_the_split() {
        let robot = Robot::paper();
        let n = 6000;
        let mut th = angles(4 * n);
        th[4 * 4500 + 2] = f64::NAN;
        th[4 * 2100 + 1] = f64::INFINITY;
        for threads in [Some(1), Some(2), None] {
            let mut jac = vec![0.0; 12 * n];
            let e =
                fk_jacobian(&robot, &th, Space::Input, None, Some(&mut jac), threads).unwrap_err();
            assert!(
                matches!(e, BatchError::Kinematics { row: 2100, .. }),
                "{threads:?}: {e}"
            );
        }
    }

    #[test]
    fn buffers_of_the_wrong_length_and_zero_threads_are_refused() {
        let robot = Robot::paper();
        let th = angles(8);
        let mut short = [0.0; 5];
        assert!(matches!(
            fk_jacobian(&robot, &th, Space::Input, Some(&mut short), None, None),
            Err(BatchError::Length {
                what: "positions",
                expected: 6,
                got: 5
            })
        ));
        assert!(matches!(
            fk_jacobian(&robot, &th[..7], Space::Input, None, None, None),
            Err(BatchError::Length { what: "thetas", .. })
        ));
        let mut pos = [0.0; 6];
        assert!(matches!(
            fk_jacobian(&robot, &th, Space::Input, Some(&mut pos), None, Some(0)),
            Err(BatchError::Threads { requested: 0, .. })
        ));
        let mut out = [0.0; 8];
        assert!(matches!(
            ik(
                &robot,
                &[0.3, 0.4, 0.5, 0.1, 0.2, 0.3],
                &[0.0, 0.1, 0.2],
                IkBranch::PRIMARY,
                &mut out,
                None
            ),
            Err(BatchError::Length {
                what: "psi",
                expected: 2,
                got: 3
            })
        ));
    }

    #[test]
    fn ik_rows_invert_the_fk_rows_and_name_an_unreachable_row() {
        let robot = Robot::paper();
        let n = 3000;
        let pts: Vec<f64> = (0..n)
            .flat_map(|i| {
                let a = i as f64 * 0.01;
                [0.6 * a.cos(), 0.6 * a.sin(), 0.3 + 0.2 * (3.0 * a).sin()]
            })
            .collect();
        let psi: Vec<f64> = (0..n).map(|i| (i as f64 * 0.003).sin()).collect();
        let mut th = vec![0.0; 4 * n];
        ik(&robot, &pts, &psi, IkBranch::PRIMARY, &mut th, Some(2)).unwrap();
        let mut back = vec![0.0; 3 * n];
        fk_jacobian(&robot, &th, Space::Input, Some(&mut back), None, Some(2)).unwrap();
        let worst = pts
            .iter()
            .zip(&back)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst}");
        let mut far = pts.clone();
        far[3 * 1777] = 5.0;
        let e = ik(&robot, &far, &psi, IkBranch::PRIMARY, &mut th, Some(2)).unwrap_err();
        assert!(matches!(e, BatchError::Kinematics { row: 1777, .. }), "{e}");
    }

    #[test]
    fn isotropy_rows_equal_the_single_calls_and_name_a_refused_row() {
        let robot = Robot::paper();
        let bounds = Bounds::paper();
        let th = angles(4 * 24);
        let js: Vec<Matrix3x4<f64>> = th
            .chunks_exact(4)
            .map(|t| {
                robot
                    .jacobian(&Vector4::from_column_slice(t), Space::Input)
                    .unwrap()
            })
            .collect();
        for eps in [0.0, 0.01] {
            let single: Vec<_> = js
                .iter()
                .map(|j| shape_isotropy_practical(j, &bounds, eps, None).unwrap())
                .collect();
            for threads in [Some(1), Some(2), None] {
                let b = shape_isotropy(&js, &bounds, eps, threads).unwrap();
                assert_eq!(b.len(), js.len());
                for (i, (x, y)) in b.iter().zip(&single).enumerate() {
                    assert_eq!(x.c, y.c, "ε {eps}, {threads:?}, row {i}");
                    assert_eq!(x.kappa, y.kappa);
                }
            }
        }
        let mut bad = js.clone();
        bad[17][(1, 2)] = f64::NAN;
        bad[20] = Matrix3x4::zeros();
        let e = shape_isotropy(&bad, &bounds, 0.0, Some(2)).unwrap_err();
        assert!(matches!(e, BatchError::Shaping { row: 17, .. }), "{e}");
        assert!(shape_isotropy(&[], &bounds, 0.0, None).unwrap().is_empty());
    }
}
