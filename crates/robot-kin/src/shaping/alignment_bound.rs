//! A certified bracket on the optimum of the paper's alignment objective (Fig. 14, Nelson et al.
//! 2020): branch and bound over the *direction* of the principal axis, each cell pruned by a
//! second-order cone program solved globally.
//!
//! **The relaxation.** Let u be a unit eigenvector of C = C_g(c) (eigenvalue μ) and u₀ a unit vector
//! with ‖u − u₀‖ ≤ h. With P₀ = I − u₀u₀ᵀ, P₀u₀ = 0 and (C − μI)u = 0 give
//!
//! ```text
//! P₀ C u₀ = P₀ (C − μI) u₀ = P₀ (C − μI)(u₀ − u),   so   ‖P₀ C u₀‖ ≤ ‖C − μI‖₂ h ≤ (λmax − λmin) h ≤ tr(C) h.
//! ```
//!
//! C is linear in c and the problem is scale-invariant, so with tr C = 1 and the homogenised box:
//! if `min ‖P₀ C(x) u₀‖ s.t. tr C(x) = 1, c_min t ≤ xᵢ ≤ c_max t` (an SOCP) is **above h**, no c
//! in the box has *any* eigenvector within h of u₀. The SOCP's dual objective is a proven lower
//! bound on its minimum, so a prune is certified.
//!
//! **The ordering.** The paper's objective only counts the two most compliant axes, and the least
//! compliant axis alone can often be turned onto τ exactly (Fig. 14, waypoint 0). If u is one of the
//! two most compliant axes, w = the least compliant axis is ⊥ u and uᵀCu ≥ wᵀCw. Write w in u₀⊥ as
//! the angle β of a basis (m₁, m₂) of u₀⊥ carried to u⊥ by the smallest rotation taking u₀ to u
//! (‖R − I‖ = ‖u − u₀‖ ≤ h); for w₀ at β₀ with |β − β₀| ≤ δ, ‖w − w₀‖ ≤ h + δ = g. For a unit
//! eigenvector v (eigenvalue ν) and a unit v₀ = v + e, 2vᵀe = −‖e‖² gives
//! v₀ᵀCv₀ = ν + eᵀ(C − νI)e, so u₀ᵀCu₀ ≥ μ − (μ − λmin)h² and w₀ᵀCw₀ ≤ λmin + (λmax − λmin)g²: the
//! linear inequality u₀ᵀCu₀ − w₀ᵀCw₀ ≥ −(h² + g²) tr C is necessary (second order in the cell size,
//! so it separates the least compliant axis from the others down to small eigenvalue gaps), and
//! joins the cone program of each (u, β) cell.
//!
//! **The search.** Directions near the tangent τ are u = (τ + a n₁ + b n₂)/‖·‖ ((n₁, n₂) a basis of
//! τ⊥); a square cell of the (a, b) plane with half-diagonal h maps into a ball of radius h around
//! its centre's direction (normalisation is 1-Lipschitz outside the unit ball). The angle of (a, b)
//! to τ is atan ‖(a, b)‖, so a cell's smallest angle is atan of its distance to the origin. Starting
//! from the square that holds the cap of angle `upper` (the best misalignment actually reached), cells
//! are taken smallest angle first; a cell whose SOCP proves no eigenvector inside is dropped, a
//! surviving cell is split in four, and the first surviving cell smaller than the tolerance gives the
//! lower bound: every direction closer to τ lies in a pruned cell. The paper's objective (the nearer
//! of the two most compliant axes) is at least the angle to the nearest eigenvector of any order, so
//! the bound holds for it.

use super::principal_axis::normal_basis;
use super::result::Status;
use super::sdp::ConicProblem;
use nalgebra::{Matrix3x4, Vector3};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// What the branch and bound proved.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignmentBracket {
    /// Proven lower bound on the optimal misalignment over the box. Unit: \[rad\].
    pub lower: f64,
    /// The best misalignment reached (an achieved value, so an upper bound). Unit: \[rad\].
    pub upper: f64,
    /// True when the search reached its tolerance (`upper − lower` ≤ tolerance, or the first
    /// surviving cell at the tolerance's size); false when it stopped at its solve budget (the
    /// bound is still proven, only looser).
    pub complete: bool,
    /// Second-order cone programs solved.
    pub solves: usize,
}

/// One cell of the (a, b) plane, with the angles β of the least compliant axis still possible there
/// (interval centres, all of half-width `beta_half`).
#[derive(Debug, Clone)]
struct Cell {
    a: f64,
    b: f64,
    half: f64,
    min_angle: f64,
    betas: Vec<f64>,
    beta_half: f64,
}

impl PartialEq for Cell {
    fn eq(&self, other: &Self) -> bool {
        self.min_angle == other.min_angle
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cell {
    // BinaryHeap is a max-heap: the smallest angle first.
    fn cmp(&self, other: &Self) -> Ordering {
        other.min_angle.total_cmp(&self.min_angle)
    }
}

fn cell(a: f64, b: f64, half: f64, betas: Vec<f64>, beta_half: f64) -> Cell {
    let dx = (a.abs() - half).max(0.0);
    let dy = (b.abs() - half).max(0.0);
    Cell {
        a,
        b,
        half,
        min_angle: dx.hypot(dy).atan(),
        betas,
        beta_half,
    }
}

/// True when the cone program of the (u₀, β₀) cell proves that no c in the box has one of its two
/// most compliant axes within `h` of u₀ with the least compliant axis within `g` of w₀ (module docs).
fn pruned(
    an: &Matrix3x4<f64>,
    u0: &Vector3<f64>,
    w0: &Vector3<f64>,
    h: f64,
    g: f64,
    rho: f64,
) -> bool {
    let (m1, m2) = normal_basis(u0);
    // Variables (x₁..x₄, t, s): minimise s s.t. ‖(o₁, o₂)‖ ≤ s, tr C(x) = 1, the ordering, box.
    let mut p = ConicProblem::new(6, &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let mut tr = vec![0.0; 6];
    let mut o1 = vec![0.0; 6];
    let mut o2 = vec![0.0; 6];
    let mut order = vec![0.0; 6];
    for i in 0..4 {
        let col = an.column(i);
        let pu = col.dot(u0);
        let pw = col.dot(w0);
        tr[i] = col.norm_squared();
        o1[i] = pu * col.dot(&m1);
        o2[i] = pu * col.dot(&m2);
        // w₀ᵀCw₀ − u₀ᵀCu₀ ≤ h² + g² (tr C = 1).
        order[i] = pw * pw - pu * pu;
    }
    p.eq(&[(tr, 1.0)]);
    let mut sv = vec![0.0; 6];
    sv[5] = 1.0;
    p.soc(&[(sv, 0.0), (o1, 0.0), (o2, 0.0)]);
    p.le(&[(order, h * h + g * g)]);
    p.homogenised_box(rho);
    let sol = p.solve(1e-10);
    match sol.status {
        // A certificate of infeasibility: no such c at all.
        Status::Infeasible => true,
        // The dual objective is a lower bound on min ‖P₀Cu₀‖; less the solver's tolerance.
        s if s.has_solution() && sol.dual.is_finite() => sol.dual - 1e-9 > h,
        _ => false,
    }
}

/// Branch and bound for the lower end of the bracket; `an` is the normalised Jacobian, `t` the unit
/// tangent, `rho` the box ratio, `upper` the best misalignment reached, `tolerance` the bracket width
/// asked for and `max_solves` the budget.
pub(crate) fn alignment_bracket(
    an: &Matrix3x4<f64>,
    t: &Vector3<f64>,
    rho: f64,
    upper: f64,
    tolerance: f64,
    max_solves: usize,
) -> AlignmentBracket {
    let upper = upper.clamp(0.0, std::f64::consts::FRAC_PI_2);
    let (n1, n2) = normal_basis(t);
    let mut heap = BinaryHeap::new();
    // Angles up to 85° in the plane's coordinates; beyond that the bound is simply the cap's edge.
    let cap = upper.min(85f64.to_radians());
    let reach = cap.tan();
    // β ∈ [0, π) (w and −w are the same axis): one interval of half-width π/2.
    let half_pi = std::f64::consts::FRAC_PI_2;
    heap.push(cell(0.0, 0.0, reach.max(1e-12), vec![half_pi], half_pi));
    let mut solves = 0;
    while let Some(c) = heap.pop() {
        if c.min_angle >= upper - tolerance {
            // Every open cell is at least this far from τ.
            return AlignmentBracket {
                lower: c.min_angle.min(cap),
                upper,
                complete: true,
                solves,
            };
        }
        let h = c.half * std::f64::consts::SQRT_2;
        if solves >= max_solves {
            return AlignmentBracket {
                lower: c.min_angle.min(cap),
                upper,
                complete: false,
                solves,
            };
        }
        let u0 = (t + n1 * c.a + n2 * c.b).normalize();
        let (m1, m2) = normal_basis(&u0);
        // Refine β along with u: intervals no wider than the cell.
        let mut betas = c.betas.clone();
        let mut beta_half = c.beta_half;
        while beta_half > h {
            beta_half *= 0.5;
            betas = betas
                .iter()
                .flat_map(|b| [b - beta_half, b + beta_half])
                .collect();
        }
        let mut alive = Vec::with_capacity(betas.len());
        for beta in betas {
            solves += 1;
            let w0 = m1 * beta.cos() + m2 * beta.sin();
            if !pruned(an, &u0, &w0, h, h + beta_half, rho) {
                alive.push(beta);
            }
        }
        if alive.is_empty() {
            continue;
        }
        // A surviving cell of the tolerance's angular size: every direction nearer τ was pruned.
        if 2.0 * h < tolerance {
            return AlignmentBracket {
                lower: c.min_angle.min(cap),
                upper,
                complete: true,
                solves,
            };
        }
        {
            let q = c.half * 0.5;
            for (da, db) in [(-q, -q), (-q, q), (q, -q), (q, q)] {
                heap.push(cell(c.a + da, c.b + db, q, alive.clone(), beta_half));
            }
        }
    }
    // Every cell pruned: no eigenvector within the cap at all (cannot happen when `upper` was
    // reached, the cell holding it is never pruned), so the cap's edge is the bound.
    AlignmentBracket {
        lower: cap,
        upper,
        complete: true,
        solves,
    }
}
