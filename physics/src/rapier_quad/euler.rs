//! The analytical model's Euler angles η = (ψ, θ, φ) and their relation to body rates.
//!
//! world_from_body = Rz(ψ)·Rx(−φ)·Ry(−θ). With the body angular velocity Ω (body frame),
//!
//! ```text
//! Ω = Wη·η̇,   Wη = [ sθ·cφ   0   −cθ ]
//!                  [ −sφ    −1    0  ]
//!                  [ cθ·cφ   0    sθ ]
//! ```
//! (columns: ψ̇, θ̇, φ̇), so at η = 0: Ω = (−φ̇, −θ̇, ψ̇). det Wη = −cφ: singular only at φ = ±90°.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// world_from_body for the angles (ψ, θ, φ), rad.
pub fn world_from_body(psi: f64, theta: f64, phi: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), psi)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -phi)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -theta)
}

/// The angles (ψ, θ, φ) of a rotation world_from_body, rad; ψ, θ ∈ (−π, π], φ ∈ [−π/2, π/2].
pub fn angles(world_from_body: &Rotation3<f64>) -> [f64; 3] {
    let r = world_from_body.matrix();
    // Row 3 of Rz(ψ)·Rx(α)·Ry(β) is (−cα·sβ, sα, cα·cβ); R12 = −sψ·cα, R22 = cψ·cα; α = −φ, β = −θ.
    let phi = -r[(2, 1)].clamp(-1.0, 1.0).asin();
    let theta = r[(2, 0)].atan2(r[(2, 2)]);
    let psi = (-r[(0, 1)]).atan2(r[(1, 1)]);
    [psi, theta, phi]
}

/// Wη: body rates from angle rates, Ω = Wη·(ψ̇, θ̇, φ̇).
pub fn w_eta(theta: f64, phi: f64) -> Matrix3<f64> {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    Matrix3::new(st * cp, 0.0, -ct, -sp, -1.0, 0.0, ct * cp, 0.0, st)
}

/// dWη/dt for the angle rates θ̇, φ̇.
pub fn w_eta_dot(theta: f64, phi: f64, dtheta: f64, dphi: f64) -> Matrix3<f64> {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    Matrix3::new(
        ct * cp * dtheta - st * sp * dphi,
        0.0,
        st * dtheta,
        -cp * dphi,
        0.0,
        0.0,
        -st * cp * dtheta - ct * sp * dphi,
        0.0,
        ct * dtheta,
    )
}

/// The angle rates (ψ̇, θ̇, φ̇) from body rates Ω, or `None` at the singularity φ = ±90°.
pub fn angle_rates(theta: f64, phi: f64, omega_body: &Vector3<f64>) -> Option<Vector3<f64>> {
    w_eta(theta, phi)
        .try_inverse()
        .map(|w_inv| w_inv * omega_body)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_round_trip_and_thrust_direction() {
        let (psi, theta, phi) = (0.7, -0.3, 0.4);
        let q = world_from_body(psi, theta, phi);
        let a = angles(&q.to_rotation_matrix());
        assert!(
            (a[0] - psi).abs() < 1e-12
                && (a[1] - theta).abs() < 1e-12
                && (a[2] - phi).abs() < 1e-12,
            "{a:?}"
        );
        // The model's thrust direction at ψ = 0.
        let z = world_from_body(0.0, theta, phi) * Vector3::z();
        let expect = Vector3::new(
            -theta.sin(),
            theta.cos() * phi.sin(),
            theta.cos() * phi.cos(),
        );
        assert!((z - expect).amax() < 1e-12, "{z} vs {expect}");
    }

    #[test]
    fn w_eta_matches_finite_differences_of_the_rotation() {
        let eta = Vector3::new(0.3, 0.2, -0.25);
        let deta = Vector3::new(0.5, -0.8, 1.1);
        let h = 1e-6;
        let r = |e: Vector3<f64>| {
            world_from_body(e[0], e[1], e[2])
                .to_rotation_matrix()
                .into_inner()
        };
        // Ω^ = Rᵀ·Ṙ, central differences.
        let rdot = (r(eta + deta * h) - r(eta - deta * h)) / (2.0 * h);
        let skew = r(eta).transpose() * rdot;
        let omega = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
        let w = w_eta(eta[1], eta[2]) * deta;
        assert!((omega - w).amax() < 1e-8, "{omega} vs {w}");
        // Ẇ by differences of W along the same motion.
        let wd = (w_eta(eta[1] + deta[1] * h, eta[2] + deta[2] * h)
            - w_eta(eta[1] - deta[1] * h, eta[2] - deta[2] * h))
            / (2.0 * h);
        assert!((wd - w_eta_dot(eta[1], eta[2], deta[1], deta[2])).amax() < 1e-8);
    }
}
