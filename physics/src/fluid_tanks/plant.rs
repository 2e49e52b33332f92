//! The fluid-column three-tank plant as a [`Plant<3, 2>`].

use super::params::{AtLimits, FluidTanksParams, PipeParams};
use super::vessel::Vessel;
use crate::failure::{PlantFailure, check_finite};
use crate::invalid_param::{InvalidParam, non_negative};
use crate::plant::{Plant, PlantReport};
use nalgebra::{SVector, Vector2, Vector3};
use parry3d::shape::SharedShape;

/// Internal state: volumes V1, V2, V3 (m³), column flows Q13, Q32, Q20 (m³/s), pump flows
/// qp1, qp2 (m³/s), leaked volume (m³).
type X = SVector<f64, 9>;

const NAMES: [&str; 9] = [
    "V1", "V2", "V3", "Q13", "Q32", "Q20", "qp1", "qp2", "leaked",
];

/// The pipes of the plant, in the order of [`FluidTanksParams::pipes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pipe {
    /// Tank 1 → tank 3.
    P13 = 0,
    /// Tank 3 → tank 2.
    P32 = 1,
    /// Tank 2 → reservoir.
    P20 = 2,
}

/// Three cylindrical (or box) tanks joined by pipes whose water columns have inertia, with tank
/// heights, overflow, running dry, lagged pumps, leaks and clogs. See the [module docs](super).
#[derive(Debug, Clone)]
pub struct FluidColumnTanks {
    params: FluidTanksParams,
    vessel: Vessel,
    x: X,
    /// Orifice coefficient × Sn of each pipe (clean), m².
    orifice_m2: [f64; 3],
    /// Whether each pipe's flow is a state (inertia on and L > 0).
    inertial: [bool; 3],
    leak_area_m2: [f64; 3],
    clog_factor: [f64; 3],
    t_s: f64,
    overflow_m3: f64,
    dry_deficit_m3: f64,
    dry_time_s: f64,
    dry_time_tank_s: [f64; 3],
    /// The failure that ended the simulation, returned again by every later step.
    failure: Option<PlantFailure>,
}

impl FluidColumnTanks {
    /// The plant at levels `x0` (m, finite, ≥ 0; above the rim is clipped) with the pumps already
    /// delivering `u0` (m³/s, saturated) and each pipe carrying the steady (Torricelli) flow of
    /// its head, at t = 0.
    pub fn new(
        params: FluidTanksParams,
        x0: &Vector3<f64>,
        u0: &Vector2<f64>,
    ) -> Result<Self, InvalidParam> {
        params.validate()?;
        let vessel = Vessel::new(
            &params.vessel,
            params.tank_height_m,
            params.volume_table_intervals,
        )?;
        let p = &params.tank;
        for &level in x0.iter() {
            non_negative("x0 (initial level)", level)?;
        }
        for &q in u0.iter() {
            if !q.is_finite() {
                return Err(InvalidParam {
                    name: "u0 (initial pump flow)",
                    value: q,
                    requirement: "finite",
                });
            }
        }
        let orifice_m2 = [p.az1 * p.sn_m2, p.az3 * p.sn_m2, p.az2 * p.sn_m2];
        let inertial = params
            .pipes
            .map(|pipe| params.pipe_inertia && pipe.length_m > 0.0);
        let mut plant = Self {
            vessel,
            x: X::zeros(),
            orifice_m2,
            inertial,
            leak_area_m2: [0.0; 3],
            clog_factor: [1.0; 3],
            t_s: 0.0,
            overflow_m3: 0.0,
            dry_deficit_m3: 0.0,
            dry_time_s: 0.0,
            dry_time_tank_s: [0.0; 3],
            failure: None,
            params,
        };
        for i in 0..3 {
            plant.x[i] = plant.vessel.volume_m3(x0[i]);
        }
        let q = plant.algebraic_flows(&plant.levels(&plant.x));
        for (j, qj) in q.into_iter().enumerate() {
            plant.x[3 + j] = qj;
        }
        let u = plant.saturate(u0);
        plant.x[6] = u[0];
        plant.x[7] = u[1];
        Ok(plant)
    }

    /// The parameters this plant was built with.
    pub fn params(&self) -> &FluidTanksParams {
        &self.params
    }

    /// The vessel shape shared by the three tanks (parry; local y vertical, centred at mid-height).
    pub fn vessel_shape(&self) -> &SharedShape {
        self.vessel.shape()
    }

    /// Horizontal cross-section of a tank at `level_m`, m².
    pub fn cross_section_m2(&self, level_m: f64) -> f64 {
        self.vessel.cross_section_m2(level_m)
    }

    /// Water volumes of tanks 1, 2, 3, m³.
    pub fn volumes_m3(&self) -> [f64; 3] {
        [self.x[0], self.x[1], self.x[2]]
    }

    /// The flows Q13, Q32, Q20 now (m³/s, signed: positive from the first-named tank).
    pub fn flows_m3_s(&self) -> [f64; 3] {
        self.flows(&self.x, &self.levels(&self.x))
    }

    /// The flows the pumps deliver now, m³/s.
    pub fn pump_flows_m3_s(&self) -> [f64; 2] {
        [self.x[6], self.x[7]]
    }

    /// Opens a leak in tank `i` (0-based: 0..3 for tanks 1..3): a hole at its bottom of effective
    /// area `area_m2` (discharge coefficient included), outflow area·√(2g·h). 0 closes it.
    /// Negative or non-finite values are treated as 0; an index ≥ 3 is ignored.
    pub fn set_leak_area_m2(&mut self, i: usize, area_m2: f64) {
        if let Some(a) = self.leak_area_m2.get_mut(i) {
            *a = if area_m2.is_finite() {
                area_m2.max(0.0)
            } else {
                0.0
            };
        }
    }

    /// Clogs a pipe: its effective orifice area is multiplied by `factor` ∈ [0, 1] (1: clean,
    /// 0: blocked). Values are clamped to [0, 1].
    pub fn set_clog_factor(&mut self, pipe: Pipe, factor: f64) {
        self.clog_factor[pipe as usize] = if factor.is_finite() {
            factor.clamp(0.0, 1.0)
        } else {
            1.0
        };
    }

    /// Sets the flows of the water columns (m³/s, order Q13, Q32, Q20), e.g. 0 for columns at
    /// rest when the valves open; pipes without inertia ignore it.
    pub fn set_column_flows_m3_s(&mut self, q: [f64; 3]) {
        for (j, qj) in q.into_iter().enumerate() {
            if self.inertial[j] && qj.is_finite() {
                self.x[3 + j] = qj;
            }
        }
    }

    /// The current leak areas (m²) and clog factors.
    pub fn component_faults(&self) -> ([f64; 3], [f64; 3]) {
        (self.leak_area_m2, self.clog_factor)
    }

    fn saturate(&self, u: &Vector2<f64>) -> Vector2<f64> {
        u.map(|ui| {
            if ui.is_finite() {
                ui.clamp(0.0, self.params.tank.pump_max_m3_s)
            } else {
                0.0
            }
        })
    }

    fn levels(&self, x: &X) -> [f64; 3] {
        [
            self.vessel.level_m(x[0]),
            self.vessel.level_m(x[1]),
            self.vessel.level_m(x[2]),
        ]
    }

    /// Heads driving the three pipes, m.
    fn heads(h: &[f64; 3]) -> [f64; 3] {
        [h[0] - h[2], h[2] - h[1], h[1]]
    }

    /// The steady Torricelli flows of the current heads, with clogs: Q = c·a·Sn·sgn(Δh)·√(2g|Δh|)
    /// (Q20 ≥ 0: the outlet cannot draw from the reservoir).
    fn algebraic_flows(&self, h: &[f64; 3]) -> [f64; 3] {
        let dh = Self::heads(h);
        let g2 = 2.0 * self.params.tank.g_m_s2;
        let mut q = [0.0; 3];
        for j in 0..3 {
            let a = self.orifice_m2[j] * self.clog_factor[j];
            q[j] = a * dh[j].signum() * (g2 * dh[j].abs()).sqrt();
        }
        q[2] = q[2].max(0.0);
        q
    }

    /// The pipe flows at state `x` with levels `h` (m): the column states where inertial,
    /// algebraic otherwise.
    fn flows(&self, x: &X, h: &[f64; 3]) -> [f64; 3] {
        let alg = self.algebraic_flows(h);
        [0, 1, 2].map(|j| if self.inertial[j] { x[3 + j] } else { alg[j] })
    }

    /// ẋ at state `x` with pump commands `u` (saturated).
    fn f(&self, x: &X, u: &Vector2<f64>) -> X {
        let tp = &self.params.tank;
        let h = self.levels(x);
        let q = self.flows(x, &h);
        let dh = Self::heads(&h);
        let mut dx = X::zeros();
        for j in 0..3 {
            if !self.inertial[j] {
                continue;
            }
            let pipe = &self.params.pipes[j];
            let a = self.orifice_m2[j] * self.clog_factor[j];
            // (L/(g·A))·dQ/dt = Δh − Q·|Q|/(2g·(c·a·Sn)²); a blocked pipe's column stops at once.
            dx[3 + j] = if a > 0.0 {
                tp.g_m_s2 * pipe.area_m2 / pipe.length_m
                    * (dh[j] - q[j] * q[j].abs() / (2.0 * tp.g_m_s2 * a * a))
            } else {
                0.0
            };
        }
        let qp = if self.params.pump_lag {
            let tau = self.params.pump_time_constant_s;
            dx[6] = (u[0] - x[6]) / tau;
            dx[7] = (u[1] - x[7]) / tau;
            [x[6].max(0.0), x[7].max(0.0)]
        } else {
            [u[0], u[1]]
        };
        let leak = [0, 1, 2].map(|i| self.leak_area_m2[i] * (2.0 * tp.g_m_s2 * h[i]).sqrt());
        dx[0] = qp[0] - q[0] - leak[0];
        dx[1] = qp[1] + q[1] - q[2] - leak[1];
        dx[2] = q[0] - q[1] - leak[2];
        dx[8] = leak.iter().sum();
        dx
    }

    /// The internal step for the current state: at most `max_step_s`, and short enough for the
    /// stiffest water column (h·λ ≤ 1 with λ = (g·A/L)·|Q|/(g·(c·a·Sn)²) at a generous |Q|).
    fn internal_step(&self) -> f64 {
        let tp = &self.params.tank;
        let mut h = self.params.max_step_s;
        for j in 0..3 {
            let a = self.orifice_m2[j] * self.clog_factor[j];
            if self.inertial[j] && a > 0.0 {
                let q = self.x[3 + j].abs().max(2.0 * tp.pump_max_m3_s).max(1e-6);
                h = h.min(column_step_s(&self.params.pipes[j], q, a));
            }
        }
        h
    }

    /// Clips volumes to [0, capacity] and the outlet flow to ≥ 0, counting what was clipped;
    /// returns the first tank that overflowed or ran dry (at time `t_s`, s), if one did.
    fn clip(&mut self, h: f64, t_s: f64) -> Option<PlantFailure> {
        let cap = self.vessel.capacity_m3();
        let mut dry = false;
        let mut first = None;
        for i in 0..3 {
            if self.x[i] > cap {
                first = first.or(Some(PlantFailure::Overflowed {
                    tank: i + 1,
                    volume_m3: self.x[i],
                    capacity_m3: cap,
                    t_s,
                }));
                self.overflow_m3 += self.x[i] - cap;
                self.x[i] = cap;
            } else if self.x[i] <= 0.0 {
                if self.x[i] < 0.0 {
                    first = first.or(Some(PlantFailure::RanDry {
                        tank: i + 1,
                        deficit_m3: -self.x[i],
                        t_s,
                    }));
                }
                self.dry_deficit_m3 -= self.x[i];
                self.x[i] = 0.0;
                self.dry_time_tank_s[i] += h;
                dry = true;
            }
        }
        if dry {
            self.dry_time_s += h;
        }
        if self.inertial[2] && self.x[5] < 0.0 {
            self.x[5] = 0.0;
        }
        if self.params.pump_lag {
            self.x[6] = self.x[6].max(0.0);
            self.x[7] = self.x[7].max(0.0);
        }
        first
    }
}

/// The longest stable RK4 step of a water column carrying `q_m3_s` through an orifice of
/// effective area `a_m2`: 1/λ with λ = (A/L)·|Q|/(c·a·Sn)², s.
pub(super) fn column_step_s(pipe: &PipeParams, q_m3_s: f64, a_m2: f64) -> f64 {
    let lambda = pipe.area_m2 / pipe.length_m * q_m3_s / (a_m2 * a_m2);
    1.0 / lambda
}

impl Plant<3, 2> for FluidColumnTanks {
    /// Integrates `dt_s` seconds with classical RK4 in equal internal steps (see
    /// [`max_step_s`](FluidTanksParams::max_step_s)), the pump commands `u` (m³/s) saturated to
    /// [0, pump_max] and held. After each internal step a tank above its rim or asked for more
    /// water than it held ends the run ([`AtLimits::Fail`], the default) or is clipped to
    /// [0, height] and counted ([`AtLimits::Clip`]). After a failure every further call returns
    /// it again.
    fn step(&mut self, u: &SVector<f64, 2>, dt_s: f64) -> Result<(), PlantFailure> {
        if let Some(f) = &self.failure {
            return Err(f.clone());
        }
        let u = self.saturate(u);
        if !self.params.pump_lag {
            self.x[6] = u[0];
            self.x[7] = u[1];
        }
        let n = (dt_s / self.internal_step()).ceil().max(1.0) as usize;
        let h = dt_s / n as f64;
        for k in 1..=n {
            let x = self.x;
            let k1 = self.f(&x, &u);
            let k2 = self.f(&(x + k1 * (h / 2.0)), &u);
            let k3 = self.f(&(x + k2 * (h / 2.0)), &u);
            let k4 = self.f(&(x + k3 * h), &u);
            self.x = x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            let t_s = self.t_s + h * k as f64;
            let limit = self.clip(h, t_s);
            let failure = check_finite(&NAMES, self.x.as_slice(), t_s)
                .err()
                .or(limit.filter(|_| self.params.at_limits == AtLimits::Fail));
            if let Some(f) = failure {
                self.t_s = t_s;
                self.failure = Some(f.clone());
                return Err(f);
            }
        }
        self.t_s += dt_s;
        Ok(())
    }

    /// Levels (x1, x2, x3) above each tank's bottom, m.
    fn state(&self) -> SVector<f64, 3> {
        Vector3::from(self.levels(&self.x))
    }

    fn time_s(&self) -> f64 {
        self.t_s
    }

    /// `overflow_volume_m3` (spilled over the rims), `dry_time_s` (time with at least one tank
    /// empty), `dry_time_tank{1,2,3}_s`, `dry_deficit_volume_m3` (outflow an empty tank could not
    /// deliver) and `leaked_volume_m3`.
    fn report(&self) -> PlantReport {
        PlantReport {
            quantities: vec![
                ("overflow_volume_m3".to_string(), self.overflow_m3),
                ("dry_time_s".to_string(), self.dry_time_s),
                ("dry_time_tank1_s".to_string(), self.dry_time_tank_s[0]),
                ("dry_time_tank2_s".to_string(), self.dry_time_tank_s[1]),
                ("dry_time_tank3_s".to_string(), self.dry_time_tank_s[2]),
                ("dry_deficit_volume_m3".to_string(), self.dry_deficit_m3),
                ("leaked_volume_m3".to_string(), self.x[8]),
            ],
        }
    }
}
