//! The Rapier rigid-body quadrotor as a [`Plant<12, 4>`], in f64 (`rapier3d-f64`).

use super::euler::{angle_rates, angles, w_eta, world_from_body};
use super::mixer::{Mixer, REACTION_SIGN, rotor_positions_body};
use super::params::RapierQuadParams;
use crate::failure::{PlantFailure, check_finite};
use crate::invalid_param::{InvalidParam, at_least, non_negative, positive};
use crate::io_chain::WhiteNoise;
use crate::plant::Plant;
use nalgebra::{
    Isometry3, Quaternion, Rotation3, SVector, Translation3, UnitQuaternion, Vector3, Vector4,
};
use rapier3d::prelude::{
    BroadPhaseBvh, CCDSolver, ColliderBuilder, ColliderHandle, ColliderSet, ImpulseJointSet,
    IntegrationParameters, IslandManager, MassProperties, MultibodyJointSet, NarrowPhase,
    PhysicsPipeline, Pose, QueryFilter, Ray, RigidBodyBuilder, RigidBodyHandle, RigidBodySet,
    Rotation, SoftBodySet, Vector,
};

/// Names of the 12 states, as in the analytical model.
const STATE_NAMES: [&str; 12] = [
    "x", "y", "z", "vx", "vy", "vz", "psi", "theta", "phi", "dpsi", "dtheta", "dphi",
];

fn to_rapier(v: &Vector3<f64>) -> Vector {
    Vector::new(v[0], v[1], v[2])
}

fn from_rapier(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// A quadrotor simulated as one Rapier rigid body over a flat ground (see the
/// [module docs](super) for frames, rotor layout and the order of one physics step).
pub struct RapierQuadrotor {
    params: RapierQuadParams,
    mixer: Mixer,
    rotor_positions: [Vector3<f64>; 4],
    bodies: RigidBodySet,
    colliders: ColliderSet,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    integration: IntegrationParameters,
    gravity: Vector,
    body: RigidBodyHandle,
    frame_collider: ColliderHandle,
    ground_collider: ColliderHandle,
    rotor_speed_rad_s: [f64; 4],
    rotor_effectiveness: [f64; 4],
    /// Rotor losses still to come, switched on at their onsets by [`Plant::step`].
    rotor_losses: Vec<RotorLoss>,
    gust_m_s: [f64; 3],
    gust_noise: WhiteNoise,
    t_s: f64,
    /// Vertical velocity before the last physics step (the impact speed if it made contact), m/s.
    vz_before: f64,
    failure: Option<PlantFailure>,
}

/// A loss of effectiveness of one rotor from an onset on (see
/// [`RapierQuadrotor::schedule_rotor_loss`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorLoss {
    /// The rotor, 0-based (0..4: rotors 1..4).
    pub rotor: usize,
    /// Onset, s of plant time.
    pub onset_s: f64,
    /// The effectiveness from the onset on (1: healthy, 0.7: 30 % loss, 0: rotor lost).
    pub effectiveness: f64,
}

/// A copy that goes on exactly as the original: every Rapier set is copied, and the physics
/// pipeline (workspace buffers only, rebuilt at every step) is a new one.
impl Clone for RapierQuadrotor {
    fn clone(&self) -> Self {
        Self {
            params: self.params.clone(),
            mixer: self.mixer.clone(),
            rotor_positions: self.rotor_positions,
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            pipeline: PhysicsPipeline::new(),
            islands: self.islands.clone(),
            broad_phase: self.broad_phase.clone(),
            narrow_phase: self.narrow_phase.clone(),
            impulse_joints: self.impulse_joints.clone(),
            multibody_joints: self.multibody_joints.clone(),
            soft_bodies: self.soft_bodies.clone(),
            ccd: self.ccd.clone(),
            integration: self.integration,
            gravity: self.gravity,
            body: self.body,
            frame_collider: self.frame_collider,
            ground_collider: self.ground_collider,
            rotor_speed_rad_s: self.rotor_speed_rad_s,
            rotor_effectiveness: self.rotor_effectiveness,
            rotor_losses: self.rotor_losses.clone(),
            gust_m_s: self.gust_m_s,
            gust_noise: self.gust_noise.clone(),
            t_s: self.t_s,
            vz_before: self.vz_before,
            failure: self.failure.clone(),
        }
    }
}

impl std::fmt::Debug for RapierQuadrotor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierQuadrotor")
            .field("t_s", &self.t_s)
            .field("state", &self.state())
            .field("rotor_speed_rad_s", &self.rotor_speed_rad_s)
            .field("rotor_effectiveness", &self.rotor_effectiveness)
            .finish_non_exhaustive()
    }
}

impl RapierQuadrotor {
    /// A quadrotor at state `x0` (analytical model coordinates) at t = 0, its rotors already
    /// spinning at hover speed, over a ground whose top face is at z = 0.
    pub fn new(params: RapierQuadParams, x0: &SVector<f64, 12>) -> Result<Self, InvalidParam> {
        validate(&params)?;
        let p = &params;
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let q = world_from_body(x0[6], x0[7], x0[8]);
        let omega_world = q * (w_eta(x0[7], x0[8]) * Vector3::new(x0[9], x0[10], x0[11]));
        let rotation = Rotation::from_xyzw(q.i, q.j, q.k, q.w).normalize();
        let [ixx, iyy, izz] = p.inertia_kg_m2;
        let rb = RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(
                to_rapier(&Vector3::new(x0[0], x0[1], x0[2])),
                rotation,
            ))
            .linvel(to_rapier(&Vector3::new(x0[3], x0[4], x0[5])))
            .angvel(to_rapier(&omega_world))
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                p.mass_kg,
                Vector::new(ixx, iyy, izz),
            ))
            .can_sleep(false);
        let body = bodies.insert(rb);
        let [hx, hy, hz] = p.frame_half_extents_m;
        let frame_collider = colliders.insert_with_parent(
            ColliderBuilder::cuboid(hx, hy, hz)
                .density(0.0)
                .friction(0.6),
            body,
            &mut bodies,
        );
        let ground_collider = colliders.insert(
            ColliderBuilder::cuboid(100.0, 100.0, 0.5).translation(Vector::new(0.0, 0.0, -0.5)),
        );
        let integration = IntegrationParameters {
            dt: p.physics_dt_s,
            num_solver_iterations: p.solver_substeps,
            ..Default::default()
        };
        let mut broad_phase = BroadPhaseBvh::new();
        // The ground is in the query structure from the start, so the range sensor works before
        // the first step.
        if let Some(ground) = colliders.get(ground_collider) {
            broad_phase.set_aabb(&integration, ground_collider, ground.compute_aabb());
        }
        let hover = p
            .hover_rotor_speed_rad_s()
            .clamp(p.rotor_speed_min_rad_s, p.rotor_speed_max_rad_s);
        let mut gust_noise = WhiteNoise::new(p.wind.seed, 0);
        let gust_m_s = if p.wind.enabled {
            [0, 1, 2].map(|_| gust_noise.sample(p.wind.gust_std_m_s))
        } else {
            [0.0; 3]
        };
        Ok(Self {
            mixer: Mixer::new(p),
            rotor_positions: rotor_positions_body(p.arm_length_m),
            gravity: Vector::new(0.0, 0.0, -(p.g_m_s2)),
            params,
            bodies,
            colliders,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase,
            narrow_phase: NarrowPhase::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            integration,
            body,
            frame_collider,
            ground_collider,
            rotor_speed_rad_s: [hover; 4],
            rotor_effectiveness: [1.0; 4],
            rotor_losses: Vec::new(),
            gust_m_s,
            gust_noise,
            t_s: 0.0,
            vz_before: 0.0,
            failure: None,
        })
    }

    /// Hovering at rest at height `z_m` (all angles and rates zero).
    pub fn hovering(params: RapierQuadParams, z_m: f64) -> Result<Self, InvalidParam> {
        let mut x0 = SVector::<f64, 12>::zeros();
        x0[2] = z_m;
        Self::new(params, &x0)
    }

    /// The parameters this plant was built with.
    pub fn params(&self) -> &RapierQuadParams {
        &self.params
    }

    /// The nominal mixer the plant uses to turn (u1, ψ̈, θ̈, φ̈) into rotor speed commands.
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// Sets the effectiveness of rotor `i` (0-based, 0..4): its thrust and reaction torque are
    /// multiplied by `eff` (1: healthy, 0.7: 30 % loss, 0: rotor lost). Values are clamped to
    /// [0, 1]; an index ≥ 4 is ignored.
    pub fn set_rotor_effectiveness(&mut self, i: usize, eff: f64) {
        if let Some(e) = self.rotor_effectiveness.get_mut(i) {
            *e = if eff.is_finite() {
                eff.clamp(0.0, 1.0)
            } else {
                1.0
            };
        }
    }

    /// Schedules a loss of effectiveness: from the first [`Plant::step`] that starts at or after
    /// `loss.onset_s`, rotor `loss.rotor` runs at `loss.effectiveness` (as
    /// [`Self::set_rotor_effectiveness`] sets it). The step-fault profile of a rotor fault.
    pub fn schedule_rotor_loss(&mut self, loss: RotorLoss) {
        self.rotor_losses.push(loss);
    }

    /// Switches on the scheduled losses whose onset has come.
    fn apply_rotor_losses(&mut self) {
        let t = self.t_s;
        let due: Vec<RotorLoss> = self
            .rotor_losses
            .iter()
            .filter(|l| t >= l.onset_s)
            .copied()
            .collect();
        self.rotor_losses.retain(|l| t < l.onset_s);
        for l in due {
            self.set_rotor_effectiveness(l.rotor, l.effectiveness);
        }
    }

    /// The effectiveness of each rotor (1 = healthy).
    pub fn rotor_effectiveness(&self) -> [f64; 4] {
        self.rotor_effectiveness
    }

    /// The rotor speeds ω_i, rad/s (rotors 1..4 at indices 0..3).
    pub fn rotor_speeds_rad_s(&self) -> [f64; 4] {
        self.rotor_speed_rad_s
    }

    /// The current wind velocity (constant part plus gust) in the world frame, m/s.
    pub fn wind_m_s(&self) -> Vector3<f64> {
        if self.params.wind.enabled {
            Vector3::from(self.params.wind.mean_m_s) + Vector3::from(self.gust_m_s)
        } else {
            Vector3::zeros()
        }
    }

    /// The body's pose: translation of the centre of mass and rotation world_from_body.
    pub fn world_from_body(&self) -> Isometry3<f64> {
        let (pos, q) = self.pose_f64();
        Isometry3::from_parts(Translation3::from(pos), q)
    }

    /// Tilt of the body z axis from the world z axis, rad.
    pub fn tilt_rad(&self) -> f64 {
        let (_, q) = self.pose_f64();
        (q * Vector3::z())[2].clamp(-1.0, 1.0).acos()
    }

    /// Whether the frame touches the ground (an active contact).
    pub fn on_ground(&self) -> bool {
        self.narrow_phase
            .contact_pair(self.frame_collider, self.ground_collider)
            .is_some_and(|pair| pair.has_any_active_contact())
    }

    /// The downward range sensor: a ray from the centre of mass along −body z, cast against the
    /// world (the vehicle excluded) with Rapier's query pipeline. Returns the **slant range**
    /// along the ray, m (equal to the height when level), or `None` beyond
    /// [`range_max_m`](RapierQuadParams::range_max_m) or when the ray points away from the ground.
    /// [`range_height_m`](Self::range_height_m) turns it into a vertical distance.
    pub fn range_to_ground_m(&self) -> Option<f64> {
        let body = self.bodies.get(self.body)?;
        let dir = body.rotation() * Vector::new(0.0, 0.0, -1.0);
        let ray = Ray::new(body.translation(), dir);
        let query = self.broad_phase.as_query_pipeline(
            self.narrow_phase.query_dispatcher(),
            &self.bodies,
            &self.colliders,
            QueryFilter::default().exclude_rigid_body(self.body),
        );
        query
            .cast_ray(&ray, self.params.range_max_m, true)
            .map(|(_, toi)| toi)
    }

    /// The range reading projected on the world vertical (slant range · cos tilt), m: the height
    /// of the centre of mass over flat ground, usable as the z measurement.
    pub fn range_height_m(&self) -> Option<f64> {
        let c = self.tilt_rad().cos();
        self.range_to_ground_m().map(|r| r * c)
    }

    fn pose_f64(&self) -> (Vector3<f64>, UnitQuaternion<f64>) {
        match self.bodies.get(self.body) {
            Some(b) => {
                let r = b.rotation();
                let q = UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z));
                (from_rapier(b.translation()), q)
            }
            // The body is inserted in `new` and never removed.
            None => (Vector3::repeat(f64::NAN), UnitQuaternion::identity()),
        }
    }

    fn velocities_f64(&self) -> (Vector3<f64>, Vector3<f64>) {
        self.bodies.get(self.body).map_or(
            (Vector3::repeat(f64::NAN), Vector3::repeat(f64::NAN)),
            |b| (from_rapier(b.linvel()), from_rapier(b.angvel())),
        )
    }

    /// One Rapier step of `h` seconds with the inputs `u` held.
    fn physics_step(&mut self, u: &Vector4<f64>, h: f64) {
        let x = self.state();
        let eta_dot = Vector3::new(x[9], x[10], x[11]);
        let cmd = self.mixer.rotor_speed_commands(u, x[7], x[8], &eta_dot);
        let tau_m = self.params.effective_motor_time_constant_s();
        let blend = if tau_m > 0.0 {
            1.0 - (-h / tau_m).exp()
        } else {
            1.0
        };
        for (w, c) in self.rotor_speed_rad_s.iter_mut().zip(cmd) {
            *w += (c - *w) * blend;
        }
        if self.params.wind.enabled {
            let wp = &self.params.wind;
            let a = (-h / wp.gust_time_constant_s).exp();
            let s = wp.gust_std_m_s * (1.0 - a * a).sqrt();
            for g in &mut self.gust_m_s {
                *g = a * *g + self.gust_noise.sample(s);
            }
        }
        let wind = self.wind_m_s();
        let (pos, q) = self.pose_f64();
        let (v, _) = self.velocities_f64();
        let p = &self.params;
        let z_world = q * Vector3::z();
        let mut torque_world = Vector3::zeros();
        let drag = if p.drag.enabled {
            let v_air = v - wind;
            -Vector3::from(p.drag.linear_n_s_m).component_mul(&v_air)
                - v_air * (p.drag.quadratic_n_s2_m2 * v_air.norm())
        } else {
            Vector3::zeros()
        };
        let vz_before = v[2];
        let rotor_points: [Vector3<f64>; 4] = self.rotor_positions.map(|r| pos + q * r);
        let Some(body) = self.bodies.get_mut(self.body) else {
            return;
        };
        body.reset_forces(false);
        body.reset_torques(false);
        for i in 0..4 {
            let w2 =
                self.rotor_speed_rad_s[i] * self.rotor_speed_rad_s[i] * self.rotor_effectiveness[i];
            let f = p.thrust_coeff_n_s2 * w2;
            body.add_force_at_point(
                to_rapier(&(z_world * f)),
                to_rapier(&rotor_points[i]),
                false,
            );
            torque_world += z_world * (REACTION_SIGN[i] * p.drag_torque_coeff_n_m_s2 * w2);
        }
        body.add_torque(to_rapier(&torque_world), false);
        body.add_force(to_rapier(&drag), false);
        self.integration.dt = h;
        self.pipeline.step(
            self.gravity,
            &self.integration,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
        self.vz_before = vz_before;
    }

    /// Ends the run on non-finite states, a hard ground contact or a flip.
    fn check(&self, vz_before: f64) -> Result<(), PlantFailure> {
        let x = self.state();
        check_finite(&STATE_NAMES, x.as_slice(), self.t_s)?;
        if self.on_ground() && -vz_before > self.params.crash_speed_m_s {
            return Err(PlantFailure::Crashed {
                t_s: self.t_s,
                speed_m_s: -vz_before,
            });
        }
        let tilt = self.tilt_rad();
        if tilt > self.params.flip_tilt_deg.to_radians() {
            return Err(PlantFailure::Flipped {
                t_s: self.t_s,
                tilt_rad: tilt,
            });
        }
        Ok(())
    }
}

/// Checks every parameter is one the plant can simulate (see [`RapierQuadParams::validate`]).
pub(super) fn validate(p: &RapierQuadParams) -> Result<(), InvalidParam> {
    positive("mass_kg", p.mass_kg)?;
    for i in p.inertia_kg_m2 {
        positive("inertia_kg_m2", i)?;
    }
    non_negative("g_m_s2", p.g_m_s2)?;
    positive("arm_length_m", p.arm_length_m)?;
    positive("thrust_coeff_n_s2", p.thrust_coeff_n_s2)?;
    positive("drag_torque_coeff_n_m_s2", p.drag_torque_coeff_n_m_s2)?;
    non_negative("rotor_speed_min_rad_s", p.rotor_speed_min_rad_s)?;
    positive(
        "rotor_speed_max_rad_s",
        p.rotor_speed_max_rad_s - p.rotor_speed_min_rad_s,
    )?;
    non_negative("motor_time_constant_s", p.motor_time_constant_s)?;
    for h in p.frame_half_extents_m {
        positive("frame_half_extents_m", h)?;
    }
    at_least("physics_dt_s", p.physics_dt_s, 1e-6)?;
    at_least("solver_substeps", p.solver_substeps as f64, 1.0)?;
    positive("crash_speed_m_s", p.crash_speed_m_s)?;
    positive("flip_tilt_deg", p.flip_tilt_deg)?;
    positive("range_max_m", p.range_max_m)?;
    for c in p.drag.linear_n_s_m {
        non_negative("drag.linear_n_s_m", c)?;
    }
    non_negative("drag.quadratic_n_s2_m2", p.drag.quadratic_n_s2_m2)?;
    non_negative("wind.gust_std_m_s", p.wind.gust_std_m_s)?;
    positive("wind.gust_time_constant_s", p.wind.gust_time_constant_s)?;
    Ok(())
}

impl Plant<12, 4> for RapierQuadrotor {
    /// Runs round(dt_s / physics_dt_s) Rapier steps (at least one, of equal length summing to
    /// `dt_s`), holding `u` = (u1 in N, ψ̈, θ̈, φ̈ in rad/s²); the mixer runs at every physics step,
    /// like an onboard attitude loop. After a failure every further call returns it again.
    fn step(&mut self, u: &SVector<f64, 4>, dt_s: f64) -> Result<(), PlantFailure> {
        if let Some(f) = &self.failure {
            return Err(f.clone());
        }
        self.apply_rotor_losses();
        let n = (dt_s / self.params.physics_dt_s).round().max(1.0) as usize;
        let h = dt_s / n as f64;
        let t0 = self.t_s;
        for k in 1..=n {
            self.physics_step(u, h);
            // Time from the step count, so that it does not drift by round-off.
            self.t_s = t0 + dt_s * k as f64 / n as f64;
            if let Err(f) = self.check(self.vz_before) {
                self.failure = Some(f.clone());
                return Err(f);
            }
        }
        Ok(())
    }

    /// (x, y, z, ẋ, ẏ, ż, ψ, θ, φ, ψ̇, θ̇, φ̇): the centre of mass and its world velocity, the angles
    /// of world_from_body = Rz(ψ)·Rx(−φ)·Ry(−θ) and η̇ = Wη⁻¹·Ω (NaN rates at φ = ±90°).
    fn state(&self) -> SVector<f64, 12> {
        let (pos, q) = self.pose_f64();
        let (v, omega_world) = self.velocities_f64();
        let [psi, theta, phi] = angles(&Rotation3::from(q));
        let omega_body = q.inverse() * omega_world;
        let eta_dot =
            angle_rates(theta, phi, &omega_body).unwrap_or_else(|| Vector3::repeat(f64::NAN));
        SVector::from([
            pos[0], pos[1], pos[2], v[0], v[1], v[2], psi, theta, phi, eta_dot[0], eta_dot[1],
            eta_dot[2],
        ])
    }

    fn sensed_state(&self) -> SVector<f64, 12> {
        let mut x = self.state();
        if self.params.height_from_range {
            // Beyond the sensor's reach the reading is lost; the loop then sees the true height
            // (a range finder with a barometric fallback).
            if let Some(h) = self.range_height_m() {
                x[2] = h;
            }
        }
        x
    }

    fn time_s(&self) -> f64 {
        self.t_s
    }
}
