//! Parameters of the fluid-column three-tank plant.

use crate::invalid_param::{InvalidParam, at_least, non_negative, positive};
use flatbed_ftc::models::three_tank::ThreeTankParams;
use serde::{Deserialize, Serialize};

/// The shape of each tank vessel (all three tanks alike), standing on its base at level 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum VesselShape {
    /// A vertical cylinder of the given inner radius, m.
    Cylinder {
        /// Inner radius, m.
        radius_m: f64,
    },
    /// A vertical box of the given inner length and width, m.
    Cuboid {
        /// Inner length (x), m.
        length_m: f64,
        /// Inner width (y), m.
        width_m: f64,
    },
}

impl VesselShape {
    /// The cylinder whose cross-section is `s_m2`.
    pub fn cylinder_of_section(s_m2: f64) -> Self {
        Self::Cylinder {
            radius_m: (s_m2 / std::f64::consts::PI).sqrt(),
        }
    }
}

impl Default for VesselShape {
    /// A cylinder of cross-section 0.0154 m² (thesis; DTS200 tanks are Plexiglas cylinders),
    /// radius ≈ 0.0700 m.
    fn default() -> Self {
        Self::cylinder_of_section(ThreeTankParams::default().s_m2)
    }
}

/// A connecting pipe's water column.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipeParams {
    /// Length L of the water column, m; 0 makes this pipe's flow algebraic. Default 0.3 (an
    /// assumption of this crate: the thesis gives no pipe lengths).
    pub length_m: f64,
    /// Cross-section A of the water column, m². Default 5e-5 (the thesis' Sn).
    pub area_m2: f64,
}

impl Default for PipeParams {
    fn default() -> Self {
        Self {
            length_m: 0.3,
            area_m2: 5e-5,
        }
    }
}

/// What the plant does when a tank's water reaches a limit (its rim, or empty).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AtLimits {
    /// End the run with a typed failure at the first internal step that ends with a tank above
    /// its capacity ([`PlantFailure::Overflowed`](crate::PlantFailure::Overflowed)) or asked
    /// for more water than it held ([`PlantFailure::RanDry`](crate::PlantFailure::RanDry)).
    /// Any amount counts, however small: spilled water is gone whatever happens next, and the
    /// analytical plant's level check has no tolerance either (it ends the run at the first
    /// control tick with a level outside [0, height], so the fluid-column plant can end up to
    /// one control tick earlier). A tank resting exactly empty, with no outflow asked of it,
    /// has not run dry. The default: both fidelities end such runs the same way.
    #[default]
    Fail,
    /// Spill over the rim and clip empty tanks at 0, counting the volumes and times (see
    /// [`Plant::report`](crate::Plant::report)), and go on: a rig whose water may overflow.
    Clip,
}

/// Parameters of [`FluidColumnTanks`](super::FluidColumnTanks).
///
/// The orifice coefficients, Sn, g and the pump limit come from the analytical model's
/// [`ThreeTankParams`]; its S is **not** used: the cross-section comes from the vessel shape
/// (whose default reproduces S = 0.0154 m²).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidTanksParams {
    /// Orifice coefficients, Sn, g, pump limit (the analytical model's parameters).
    pub tank: ThreeTankParams,
    /// Height of each tank, m; water above it overflows. Default 0.62 (DTS200).
    pub tank_height_m: f64,
    /// The vessel shape. Default: the cylinder of cross-section 0.0154 m².
    pub vessel: VesselShape,
    /// Whether the pipes' water columns have inertia (unsteady Bernoulli); false gives the
    /// algebraic Torricelli flows. Default true.
    pub pipe_inertia: bool,
    /// The water columns of pipe 1→3, pipe 3→2 and tank 2's outlet, in this order.
    pub pipes: [PipeParams; 3],
    /// Whether the pumps follow their command with a first-order lag. Default true.
    pub pump_lag: bool,
    /// Pump time constant, s. Default 1.
    pub pump_time_constant_s: f64,
    /// Longest internal RK4 step, s (shortened further when the water columns are stiff).
    /// Default 0.005.
    pub max_step_s: f64,
    /// Number of intervals of the level ↔ volume table built from the vessel shape. Default 1000.
    pub volume_table_intervals: usize,
    /// What a tank overflowing or running dry does: `fail` (end the run, default) or `clip`.
    pub at_limits: AtLimits,
}

impl Default for FluidTanksParams {
    fn default() -> Self {
        Self {
            tank: ThreeTankParams::default(),
            tank_height_m: 0.62,
            vessel: VesselShape::default(),
            pipe_inertia: true,
            pipes: [PipeParams::default(); 3],
            pump_lag: true,
            pump_time_constant_s: 1.0,
            max_step_s: 0.005,
            volume_table_intervals: 1000,
            at_limits: AtLimits::Fail,
        }
    }
}

impl FluidTanksParams {
    /// Checks every parameter is one the plant can simulate: positive sizes and coefficients, a
    /// volume table of 10 to 10⁶ intervals, an integration step of at least 1 µs.
    pub fn validate(&self) -> Result<(), InvalidParam> {
        let p = &self.tank;
        positive("tank.sn_m2", p.sn_m2)?;
        positive("tank.g_m_s2", p.g_m_s2)?;
        non_negative("tank.pump_max_m3_s", p.pump_max_m3_s)?;
        for a in [p.az1, p.az3, p.az2] {
            positive("tank.az", a)?;
        }
        positive("tank_height_m", self.tank_height_m)?;
        match self.vessel {
            VesselShape::Cylinder { radius_m } => positive("vessel.radius_m", radius_m)?,
            VesselShape::Cuboid { length_m, width_m } => {
                positive("vessel.length_m", length_m)?;
                positive("vessel.width_m", width_m)?;
            }
        }
        for pipe in &self.pipes {
            non_negative("pipes.length_m", pipe.length_m)?;
            positive("pipes.area_m2", pipe.area_m2)?;
        }
        at_least("max_step_s", self.max_step_s, 1e-6)?;
        if self.pump_lag {
            positive("pump_time_constant_s", self.pump_time_constant_s)?;
        }
        if !(10..=1_000_000).contains(&self.volume_table_intervals) {
            return Err(InvalidParam {
                name: "volume_table_intervals",
                value: self.volume_table_intervals as f64,
                requirement: "between 10 and 1e6",
            });
        }
        Ok(())
    }

    /// The shortest internal step the plant takes while its flows stay within what its heads
    /// and pumps drive (|Q| up to max(2·pump_max, a·Sn·√(2g·height)) per pipe, clean pipes), s:
    /// at most [`max_step_s`](Self::max_step_s), shorter for stiff water columns (short, wide
    /// pipes, small orifices). A caller divides its sample time by this to bound the work per
    /// step.
    pub fn stiffest_step_s(&self) -> f64 {
        let p = &self.tank;
        let orifice_m2 = [p.az1 * p.sn_m2, p.az3 * p.sn_m2, p.az2 * p.sn_m2];
        let mut h = self.max_step_s;
        for (pipe, a) in self.pipes.iter().zip(orifice_m2) {
            if self.pipe_inertia && pipe.length_m > 0.0 && a > 0.0 {
                let q = (2.0 * p.pump_max_m3_s)
                    .max(a * (2.0 * p.g_m_s2 * self.tank_height_m).sqrt())
                    .max(1e-6);
                h = h.min(super::plant::column_step_s(pipe, q, a));
            }
        }
        h
    }

    /// Every extra effect off (no pipe inertia, no pump lag), the vessel a cylinder of the
    /// analytical S: the plant then reproduces the analytical model.
    pub fn ideal(tank: ThreeTankParams) -> Self {
        Self {
            tank,
            vessel: VesselShape::cylinder_of_section(tank.s_m2),
            pipe_inertia: false,
            pump_lag: false,
            ..Self::default()
        }
    }
}
