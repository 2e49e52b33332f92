//! From the controller's inputs (u1, ψ̈, θ̈, φ̈) to rotor speed commands.
//!
//! 1. Body torque for the commanded angular accelerations, from the rigid-body equations (exact,
//!    no Lagrangian needed): Ω = Wη·η̇, Ω̇ = Ẇη·η̇ + Wη·η̈, τ_body = I·Ω̇ + Ω × (I·Ω). This is the
//!    thesis' change of inputs τ = M(η)·ũ + C(η, η̇)·η̇ (eq. 3.28) written in body coordinates,
//!    with Wη for this crate's angle convention (see [`euler`](super::euler)).
//! 2. The thesis' torques (eq. 3.14) are body-axis components with the sign of the angle they
//!    drive: τ_θ = −τ_body,y, τ_φ = −τ_body,x, τ_ψ = τ_body,z.
//! 3. Rotor geometry (eq. 3.13–3.14), f_i = k·ω_i², c = d/k:
//!    u1 = f1 + f2 + f3 + f4, τ_θ = (f2 − f4)·l, τ_φ = (f3 − f1)·l, τ_ψ = c·(−f1 + f2 − f3 + f4),
//!    inverted in closed form.
//! 4. ω_i = √(f_i/k), saturated to [ω_min, ω_max] (a negative f_i gives ω_min).

use super::euler::{w_eta, w_eta_dot};
use super::params::RapierQuadParams;
use nalgebra::{Matrix3, Vector3, Vector4};

/// Rotor positions in the body frame for arm length `l`, m: rotor 1 on +y, 2 on +x, 3 on −y,
/// 4 on −x (so that thrust on rotor 2 raises θ and thrust on rotor 3 raises φ).
pub fn rotor_positions_body(l: f64) -> [Vector3<f64>; 4] {
    [
        Vector3::new(0.0, l, 0.0),
        Vector3::new(l, 0.0, 0.0),
        Vector3::new(0.0, -l, 0.0),
        Vector3::new(-l, 0.0, 0.0),
    ]
}

/// Sign of each rotor's reaction torque about body z: rotors 1 and 3 spin counter-clockwise seen
/// from above (reaction −d·ω²), rotors 2 and 4 clockwise (+d·ω²).
pub const REACTION_SIGN: [f64; 4] = [-1.0, 1.0, -1.0, 1.0];

/// The nominal mixer (it does not know about rotor faults).
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    inertia: Matrix3<f64>,
    l: f64,
    k: f64,
    c: f64,
    omega_min: f64,
    omega_max: f64,
}

impl Mixer {
    /// The mixer for the nominal vehicle `p`.
    pub fn new(p: &RapierQuadParams) -> Self {
        let [ixx, iyy, izz] = p.inertia_kg_m2;
        Self {
            inertia: Matrix3::from_diagonal(&Vector3::new(ixx, iyy, izz)),
            l: p.arm_length_m,
            k: p.thrust_coeff_n_s2,
            c: p.drag_torque_coeff_n_m_s2 / p.thrust_coeff_n_s2,
            omega_min: p.rotor_speed_min_rad_s,
            omega_max: p.rotor_speed_max_rad_s,
        }
    }

    /// Body torque (N·m, body frame) that gives the angular accelerations `eta_ddot` = (ψ̈, θ̈, φ̈)
    /// at angles (θ, φ) and angle rates `eta_dot` = (ψ̇, θ̇, φ̇).
    pub fn body_torque(
        &self,
        theta: f64,
        phi: f64,
        eta_dot: &Vector3<f64>,
        eta_ddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        let w = w_eta(theta, phi);
        let omega = w * eta_dot;
        let omega_dot = w_eta_dot(theta, phi, eta_dot[1], eta_dot[2]) * eta_dot + w * eta_ddot;
        self.inertia * omega_dot + omega.cross(&(self.inertia * omega))
    }

    /// Rotor thrusts (N, unsaturated, may be negative) for total thrust `u1` and body torque `tau`.
    pub fn rotor_thrusts(&self, u1: f64, tau: &Vector3<f64>) -> Vector4<f64> {
        let (tau_theta, tau_phi, tau_psi) = (-tau[1], -tau[0], tau[2]);
        let s24 = 0.5 * (u1 + tau_psi / self.c);
        let s13 = 0.5 * (u1 - tau_psi / self.c);
        Vector4::new(
            0.5 * (s13 - tau_phi / self.l),
            0.5 * (s24 + tau_theta / self.l),
            0.5 * (s13 + tau_phi / self.l),
            0.5 * (s24 - tau_theta / self.l),
        )
    }

    /// Total thrust (N) and body torque (N·m) of rotor thrusts `f` (N): the forward geometry.
    pub fn wrench(&self, f: &Vector4<f64>) -> (f64, Vector3<f64>) {
        let tau_theta = (f[1] - f[3]) * self.l;
        let tau_phi = (f[2] - f[0]) * self.l;
        let tau_psi = self.c * (-f[0] + f[1] - f[2] + f[3]);
        (f.sum(), Vector3::new(-tau_phi, -tau_theta, tau_psi))
    }

    /// Saturated rotor speed commands (rad/s) for the inputs `u` = (u1, ψ̈, θ̈, φ̈) at angles (θ, φ)
    /// and angle rates `eta_dot`.
    pub fn rotor_speed_commands(
        &self,
        u: &Vector4<f64>,
        theta: f64,
        phi: f64,
        eta_dot: &Vector3<f64>,
    ) -> [f64; 4] {
        let tau = self.body_torque(theta, phi, eta_dot, &Vector3::new(u[1], u[2], u[3]));
        let f = self.rotor_thrusts(u[0], &tau);
        f.map(|fi| {
            (fi.max(0.0) / self.k)
                .sqrt()
                .clamp(self.omega_min, self.omega_max)
        })
        .into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_inverts_and_matches_the_cross_products() {
        let p = RapierQuadParams::default();
        let m = Mixer::new(&p);
        let tau = Vector3::new(0.01, -0.02, 0.003);
        let f = m.rotor_thrusts(5.0, &tau);
        let (u1, tau2) = m.wrench(&f);
        assert!(
            (u1 - 5.0).abs() < 1e-12 && (tau2 - tau).amax() < 1e-12,
            "{u1} {tau2}"
        );
        // The same torque from r_i × (f_i·e_z) plus reaction torques.
        let r = rotor_positions_body(p.arm_length_m);
        let c = p.drag_torque_coeff_n_m_s2 / p.thrust_coeff_n_s2;
        let tau3: Vector3<f64> = (0..4)
            .map(|i| {
                r[i].cross(&(Vector3::z() * f[i])) + Vector3::z() * (REACTION_SIGN[i] * c * f[i])
            })
            .sum();
        assert!((tau3 - tau).amax() < 1e-12, "{tau3} vs {tau}");
    }

    #[test]
    fn hover_speeds_are_equal() {
        let p = RapierQuadParams::default();
        let w = Mixer::new(&p).rotor_speed_commands(
            &Vector4::new(p.hover_thrust_n(), 0.0, 0.0, 0.0),
            0.0,
            0.0,
            &Vector3::zeros(),
        );
        for wi in w {
            assert!((wi - p.hover_rotor_speed_rad_s()).abs() < 1e-9, "{w:?}");
        }
    }
}
