//! The differentials: joint angles θ ↔ actuator inputs ϕ (eq. 17, Nelson et al. 2020).

use nalgebra::{Matrix4, Vector4};

/// ϕ = [θ1 + θ2, θ2 − θ1, θ3 + θ4, θ4 − θ3] (eq. 17, inverse transformation). Unit: \[rad\].
pub fn joints_to_inputs(theta: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(
        theta.x + theta.y,
        theta.y - theta.x,
        theta.z + theta.w,
        theta.w - theta.z,
    )
}

/// θ = ½[ϕ1 − ϕ2, ϕ1 + ϕ2, ϕ3 − ϕ4, ϕ3 + ϕ4] (eq. 17, forward transformation). Unit: \[rad\].
pub fn inputs_to_joints(phi: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(
        0.5 * (phi.x - phi.y),
        0.5 * (phi.x + phi.y),
        0.5 * (phi.z - phi.w),
        0.5 * (phi.z + phi.w),
    )
}

/// ∂θ/∂ϕ, the constant matrix of eq. (19) including its factor ½: J_ϕ = J_θ · `dtheta_dphi()`.
pub fn dtheta_dphi() -> Matrix4<f64> {
    Matrix4::new(
        0.5, -0.5, 0.0, 0.0, //
        0.5, 0.5, 0.0, 0.0, //
        0.0, 0.0, 0.5, -0.5, //
        0.0, 0.0, 0.5, 0.5,
    )
}
