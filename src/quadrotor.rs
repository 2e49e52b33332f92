//! The quadrotor testbed (thesis section 3.2): builds the FTC layer, controller, reference and
//! plant of a scenario and runs them through the same closed loop as the three-tank.

use crate::calibration::{self, Variation};
use crate::closed_loop::{self, LoopOutcome, LoopParts, Reference};
use crate::scenario::{FaultSection, FaultTarget, Fidelity, QuadrotorSection, Scenario};
use anyhow::{Context, Result, anyhow};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use flatbed_ftc::models::quadrotor_flat::{QuadrotorFlatSet, jet_from_polynomials};
use flatbed_ftc::{
    FaultHypothesis, FaultSite, FlatOutputSet, FtcLayer, LqrController, Measured, Polynomial,
    ResidualSpec, SignatureTable, StrategyBand, ThresholdSet,
};
use flatbed_physics::{
    ActuatorChain, AnalyticalPlant, FaultKind, Plant, PlantFailure, RapierQuadParams,
    RapierQuadrotor, SensorChain,
};
use nalgebra::SVector;

/// The quadrotor's FTC layer: 12 states, 4 inputs, jets up to the 4th derivative, estimators
/// with a 4th-order low-pass filter (the filter order is the highest derivative used).
pub type QuadFtc = FtcLayer<12, 4, 5, 9>;
/// Outcome of one quadrotor run.
pub type QuadOutcome = LoopOutcome<12, 4, 5, 9>;

/// State names, as in `Quadrotor`'s model.
pub const STATES: [&str; 12] = [
    "x", "y", "z", "vx", "vy", "vz", "psi", "theta", "phi", "dpsi", "dtheta", "dphi",
];
/// Input names.
pub const INPUTS: [&str; 4] = ["u1", "u2", "u3", "u4"];

/// The residuals of thesis eq. 3.35: r1x = θ_m − θ̂, r2x = φ_m − φ̂, r1u..r4u = u_m − û.
pub fn residual_specs() -> Vec<ResidualSpec> {
    let spec = |name: &str, measured| ResidualSpec {
        name: name.to_string(),
        set: 0,
        measured,
    };
    vec![
        spec("r1x", Measured::State(idx::THETA)),
        spec("r2x", Measured::State(idx::PHI)),
        spec("r1u", Measured::Input(0)),
        spec("r2u", Measured::Input(1)),
        spec("r3u", Measured::Input(2)),
        spec("r4u", Measured::Input(3)),
    ]
}

/// The thesis' fault hypotheses (Table 3.3): sensors of x, y, z, ψ, θ, φ and the thrust input.
pub fn fault_hypotheses() -> Vec<FaultHypothesis> {
    let s = |l: &str, k| FaultHypothesis {
        label: l.to_string(),
        site: FaultSite::Sensor(k),
    };
    vec![
        s("Fx1", idx::X),
        s("Fx2", idx::Y),
        s("Fx3", idx::Z),
        s("Fx4", idx::PSI),
        s("Fx5", idx::THETA),
        s("Fx6", idx::PHI),
        FaultHypothesis {
            label: "Fu1".into(),
            site: FaultSite::Actuator(0),
        },
    ]
}

/// The fault targets in table order.
pub const FAULT_TARGETS: [FaultTarget; 7] = [
    FaultTarget::X,
    FaultTarget::Y,
    FaultTarget::Z,
    FaultTarget::Psi,
    FaultTarget::Theta,
    FaultTarget::Phi,
    FaultTarget::U1,
];

fn section(sc: &Scenario) -> Result<&QuadrotorSection> {
    sc.quadrotor
        .as_ref()
        .ok_or_else(|| anyhow!("scenario `{}` has no [quadrotor] section", sc.name))
}

fn reference_polynomials(q: &QuadrotorSection) -> Result<[Polynomial; 4]> {
    let t = &q.trajectory;
    let plan = |v: [f64; 2]| Polynomial::rest_to_rest(t.start_s, t.duration_s, v[0], v[1], t.order);
    Ok([plan(t.x_m)?, plan(t.y_m)?, plan(t.z_m)?, plan(t.psi_rad)?])
}

/// The largest thrust of the nominal (fault-free) reference, N: the thesis sizes the thrust
/// fault as 20 % of it.
pub fn max_reference_thrust(sc: &Scenario) -> Result<f64> {
    let q = section(sc)?;
    let polys = reference_polynomials(q)?;
    let set = QuadrotorFlatSet(q.model);
    let n = 2000;
    let mut max: f64 = 0.0;
    for i in 0..=n {
        let t = sc.duration_s * i as f64 / n as f64;
        let p = set
            .reverse(&jet_from_polynomials(&polys, t))
            .map_err(|e| anyhow!("reference infeasible at {t} s: {e}"))?;
        max = max.max(p.u[0]);
    }
    Ok(max)
}

/// The thesis' fault of each row (section 3.2.3): +1 m on x, y, z; +1° on ψ; `angle_deg` on θ
/// and φ; +20 % of the nominal maximum thrust on u1. Onset at `onset_s`.
pub fn thesis_fault(
    sc: &Scenario,
    target: FaultTarget,
    angle_deg: f64,
    onset_s: f64,
) -> Result<FaultSection> {
    let amplitude = match target {
        FaultTarget::X | FaultTarget::Y | FaultTarget::Z => 1.0,
        FaultTarget::Psi => 1f64.to_radians(),
        FaultTarget::Theta | FaultTarget::Phi => angle_deg.to_radians(),
        FaultTarget::U1 => 0.2 * max_reference_thrust(sc)?,
        other => return Err(anyhow!("no thesis fault on {other:?}")),
    };
    Ok(FaultSection {
        target,
        kind: FaultKind::Additive,
        amplitude,
        onset_s,
        ramp_s: 0.0,
    })
}

/// The structural signature table (which measured signal each residual reads), probed along
/// the reference. For the quadrotor it does not separate every fault (θ̂ reads ẍ, ÿ and z̈), so
/// isolation uses the empirical table from [`empirical_table`].
pub fn structural_table(sc: &Scenario) -> Result<SignatureTable> {
    let q = section(sc)?;
    let polys = reference_polynomials(q)?;
    let t = &q.trajectory;
    let jets: Vec<_> = (0..=10)
        .map(|i| jet_from_polynomials(&polys, t.start_s + t.duration_s * (0.05 + 0.09 * i as f64)))
        .collect();
    let set = QuadrotorFlatSet(q.model);
    SignatureTable::structural(
        &[&set as &dyn flatbed_ftc::FlatSet<12, 4, 5>],
        &residual_specs(),
        &fault_hypotheses(),
        &[jets],
    )
    .map_err(|e| anyhow!("probing the flat map: {e}"))
}

/// The empirical signature table: each thesis fault injected in `seeds` training runs (noise
/// seeds `base + 2000 + i`, apart from the experiments' seeds), with reconfiguration off; a cell is
/// `1`/`0` when it fired in all/none of the runs, `·` otherwise.
pub fn empirical_table(
    sc: &Scenario,
    thresholds: &ThresholdSet,
    seeds: u64,
) -> Result<SignatureTable> {
    let structural = structural_table(sc)?;
    let onset = training_onset(sc);
    let mut fired = Vec::new();
    for target in FAULT_TARGETS {
        let mut row = vec![0.0; thresholds.values.len()];
        for i in 0..seeds {
            let mut s = sc.clone();
            s.seed = sc.seed + 2000 + i;
            s.ftc.reconfiguration = flatbed_ftc::ReconfigMethod::Off;
            s.faults = vec![thesis_fault(sc, target, 3.0, onset)?];
            let out = simulate(&s, Some(&thresholds.values), &structural, false)?;
            for (r, v) in row.iter_mut().enumerate() {
                if out.fired_after_onset & (1 << r) != 0 {
                    *v += 1.0 / seeds as f64;
                }
            }
        }
        fired.push(row);
    }
    Ok(SignatureTable::empirical(
        fault_hypotheses(),
        thresholds.residuals.clone(),
        &fired,
        0.0,
    ))
}

/// The fault onset used for training and the reproduction: the scenario's own fault onset, or
/// 50 s (thesis).
pub fn training_onset(sc: &Scenario) -> f64 {
    sc.faults
        .iter()
        .map(|f| f.onset_s)
        .reduce(f64::min)
        .unwrap_or(50.0)
}

/// Thresholds by the thesis protocol for the quadrotor: the mass varied ±10 % (the only
/// parameter), `seeds` noise realisations each (seeds `base + 1000 + i`).
pub fn calibrate(sc: &Scenario, seeds: u64) -> Result<ThresholdSet> {
    let table = structural_table(sc)?;
    let mass = |dm: f64| {
        move |s: &mut Scenario| -> Result<()> {
            s.quadrotor
                .as_mut()
                .ok_or_else(|| anyhow!("no [quadrotor] section"))?
                .mass_mismatch = dm;
            Ok(())
        }
    };
    let (heavy, light) = (mass(0.1), mass(-0.1));
    let variations: [Variation<'_>; 2] = [("mass+10%", &heavy), ("mass-10%", &light)];
    let names = residual_specs().into_iter().map(|r| r.name).collect();
    calibration::thresholds(sc, seeds, &variations, names, |s| {
        let out = simulate(s, None, &table, false)?;
        Ok((out.exit, out.peak_raw))
    })
}

/// Builds and runs one quadrotor scenario with the given thresholds (`None`: nothing fires) and
/// signature table.
pub fn simulate(
    sc: &Scenario,
    thresholds: Option<&[f64]>,
    table: &SignatureTable,
    record: bool,
) -> Result<QuadOutcome> {
    let q = section(sc)?;
    let model = q.model;
    let polys = reference_polynomials(q)?;
    let set = QuadrotorFlatSet(model);
    let reference: Reference<12, 4> =
        Box::new(move |t| set.reverse(&jet_from_polynomials(&polys, t)));
    let start =
        reference(0.0).map_err(|e| anyhow!("initial point of the reference infeasible: {e}"))?;

    // LQR at hover, integral action on the position.
    let mut hover = SVector::<f64, 12>::zeros();
    hover[idx::Z] = q.trajectory.z_m[1];
    let u_hover = SVector::<f64, 4>::new(model.mass_kg * model.g_m_s2, 0.0, 0.0, 0.0);
    let a = q.limits.angular_accel_max_rad_s2;
    let u_min = SVector::<f64, 4>::new(0.0, -a, -a, -a);
    let u_max = SVector::<f64, 4>::new(q.limits.thrust_max_n, a, a, a);
    let controller = LqrController::<12, 4, 3>::design(
        &Quadrotor(model),
        &hover,
        &u_hover,
        [idx::X, idx::Y, idx::Z],
        &q.controller,
        u_min,
        u_max,
        sc.dt_s,
    )
    .context("designing the LQR")?;

    let specs = residual_specs();
    let thresholds = thresholds.map_or_else(|| vec![f64::INFINITY; specs.len()], <[f64]>::to_vec);
    if thresholds.len() != specs.len() {
        return Err(anyhow!(
            "{} thresholds given for {} quadrotor residuals",
            thresholds.len(),
            specs.len()
        ));
    }
    let settings = sc.ftc.settings();
    let sets: Vec<Box<dyn flatbed_ftc::FlatSet<12, 4, 5>>> =
        vec![Box::new(QuadrotorFlatSet(model))];
    let mut ftc = QuadFtc::new(sets, specs, table.clone(), thresholds, settings, sc.dt_s)
        .context("building the FTC layer")?;
    let band = |state, b: [f64; 2]| StrategyBand {
        state,
        passive_below: b[0].to_radians(),
        restructure_above: b[1].to_radians(),
    };
    ftc.set_strategy_bands(vec![
        band(idx::THETA, q.strategy.theta_band_deg),
        band(idx::PHI, q.strategy.phi_band_deg),
    ]);

    let plant_model = QuadrotorParams {
        mass_kg: model.mass_kg * (1.0 + q.mass_mismatch),
        ..model
    };
    let plant: Box<dyn Plant<12, 4>> = match sc.fidelity {
        Fidelity::Analytical => Box::new(AnalyticalPlant::new(
            Quadrotor(plant_model),
            start.x,
            q.plant_step_s,
        )),
        Fidelity::Rapier => {
            let params = RapierQuadParams {
                mass_kg: plant_model.mass_kg,
                ..q.rapier.clone()
            };
            let inner =
                RapierQuadrotor::new(params, &start.x).context("building the Rapier quadrotor")?;
            let faults = sc
                .faults
                .iter()
                .filter_map(|f| f.target.rotor().map(|i| (i, f.onset_s, 1.0 + f.amplitude)))
                .collect();
            Box::new(RotorFaults { inner, faults })
        }
        Fidelity::FluidColumn => {
            return Err(anyhow!("fidelity \"fluid-column\" is a three-tank plant"));
        }
    };
    let n = &q.noise;
    let sigma = [
        n.position_sigma_m,
        n.position_sigma_m,
        n.position_sigma_m,
        n.velocity_sigma_m_s,
        n.velocity_sigma_m_s,
        n.velocity_sigma_m_s,
        n.angle_sigma_rad,
        n.angle_sigma_rad,
        n.angle_sigma_rad,
        n.rate_sigma_rad_s,
        n.rate_sigma_rad_s,
        n.rate_sigma_rad_s,
    ];
    let mut sensors = SensorChain::<12>::new(sigma, sc.seed, 0);
    // The FTC layer knows the commanded inputs exactly.
    let input_meter = SensorChain::<4>::new([0.0; 4], sc.seed, 1);
    let mut actuators = ActuatorChain::<4>::new(u_min.into(), u_max.into());
    closed_loop::inject_faults(&sc.faults, sc.plant, &mut sensors, &mut actuators)?;
    let check = Box::new(|x: &SVector<f64, 12>, t_s: f64| {
        if x[idx::Z] < 0.0 {
            return Err(PlantFailure::Crashed {
                t_s,
                speed_m_s: x[idx::VZ].abs(),
            });
        }
        let tilt = (x[idx::THETA].cos() * x[idx::PHI].cos())
            .clamp(-1.0, 1.0)
            .acos();
        if tilt > 80f64.to_radians() {
            return Err(PlantFailure::Flipped {
                t_s,
                tilt_rad: tilt,
            });
        }
        Ok(())
    });
    let parts = LoopParts {
        plant,
        sensors,
        input_meter,
        actuators,
        reference,
        controller,
        ftc,
        check,
        dt_s: sc.dt_s,
        duration_s: sc.duration_s,
        fault_onset_s: sc.first_fault_onset_s(),
        fidelity: sc.fidelity,
    };
    Ok(closed_loop::run(parts, STATES, INPUTS, record))
}

/// RMS of the true position error (‖p − p_ref‖) after `onset_s`, m, from a recorded series.
pub fn position_rms_after(out: &QuadOutcome, onset_s: f64) -> f64 {
    let s = &out.series;
    let (Some(t), Some(x), Some(y), Some(z), Some(rx), Some(ry), Some(rz)) = (
        s.column("t_s"),
        s.column("true_x"),
        s.column("true_y"),
        s.column("true_z"),
        s.column("ref_x"),
        s.column("ref_y"),
        s.column("ref_z"),
    ) else {
        return f64::NAN;
    };
    let mut sum = 0.0;
    let mut n = 0;
    for i in 0..t.len() {
        if t[i] >= onset_s {
            sum += (x[i] - rx[i]).powi(2) + (y[i] - ry[i]).powi(2) + (z[i] - rz[i]).powi(2);
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// The Rapier quadrotor with loss-of-effectiveness faults of single rotors switched on at their
/// onset: (rotor, onset s, remaining effectiveness).
struct RotorFaults {
    inner: RapierQuadrotor,
    faults: Vec<(usize, f64, f64)>,
}

impl Plant<12, 4> for RotorFaults {
    fn step(&mut self, u: &SVector<f64, 4>, dt_s: f64) -> Result<(), PlantFailure> {
        let t = self.inner.time_s();
        for &(rotor, onset_s, effectiveness) in &self.faults {
            if t >= onset_s && self.inner.rotor_effectiveness()[rotor] != effectiveness {
                self.inner.set_rotor_effectiveness(rotor, effectiveness);
            }
        }
        self.inner.step(u, dt_s)
    }
    fn state(&self) -> SVector<f64, 12> {
        self.inner.state()
    }
    fn sensed_state(&self) -> SVector<f64, 12> {
        self.inner.sensed_state()
    }
    fn time_s(&self) -> f64 {
        self.inner.time_s()
    }
    fn report(&self) -> flatbed_physics::PlantReport {
        self.inner.report()
    }
}
