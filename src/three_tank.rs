//! The three-tank testbed: builds the FTC layer, controller, reference and plant of a scenario
//! and runs them through the closed loop.

use crate::calibration::{self, Variation};
use crate::closed_loop::{self, LoopOutcome, LoopParts, Reference};
use crate::scenario::{Fidelity, FlatCase, Scenario, ThreeTankSection};
use anyhow::{Context, Result, anyhow};
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTank, ThreeTankParams};
use flatbed_ftc::{
    FaultHypothesis, FaultSite, FlatOutputSet, FtcLayer, Jet, LqrController, Measured, Polynomial,
    ResidualSpec, SignatureTable,
};
use flatbed_physics::{
    ActuatorChain, AnalyticalPlant, FluidColumnTanks, FluidTanksParams, Plant, PlantFailure,
    SensorChain,
};
use nalgebra::SVector;

/// The FTC layer of the three-tank: 3 states, 2 inputs, jets up to the 2nd derivative, estimators
/// with a 2nd-order low-pass filter (the filter order is the highest derivative used).
pub type TankFtc = FtcLayer<3, 2, 3, 5>;
/// Outcome of one three-tank run.
pub type TankOutcome = LoopOutcome<3, 2, 3, 5>;

/// Height of each tank, m (DTS200); a level outside [0, height] ends the run.
pub const TANK_HEIGHT_M: f64 = 0.62;

/// The residuals of a case, named as in the thesis (eq. 3.44–3.45).
pub fn residual_specs(case: FlatCase) -> Vec<ResidualSpec> {
    let spec = |name: &str, set, measured| ResidualSpec {
        name: name.to_string(),
        set,
        measured,
    };
    let mut v = vec![
        spec("r1x_alpha", 0, Measured::State(1)),
        spec("r1u_alpha", 0, Measured::Input(0)),
        spec("r2u_alpha", 0, Measured::Input(1)),
    ];
    if case == FlatCase::B {
        v.extend([
            spec("r1x_beta", 1, Measured::State(0)),
            spec("r1u_beta", 1, Measured::Input(0)),
            spec("r2u_beta", 1, Measured::Input(1)),
        ]);
    }
    v
}

/// The fault hypotheses of the thesis' experiments: the three level sensors and the two pumps.
pub fn fault_hypotheses() -> Vec<FaultHypothesis> {
    [
        ("Fx1", FaultSite::Sensor(0)),
        ("Fx2", FaultSite::Sensor(1)),
        ("Fx3", FaultSite::Sensor(2)),
        ("Fu1", FaultSite::Actuator(0)),
        ("Fu2", FaultSite::Actuator(1)),
    ]
    .into_iter()
    .map(|(l, site)| FaultHypothesis {
        label: l.to_string(),
        site,
    })
    .collect()
}

fn flat_sets(
    model: ThreeTankParams,
    case: FlatCase,
) -> Vec<Box<dyn flatbed_ftc::FlatSet<3, 2, 3>>> {
    let mut sets: Vec<Box<dyn flatbed_ftc::FlatSet<3, 2, 3>>> = vec![Box::new(AlphaSet(model))];
    if case == FlatCase::B {
        sets.push(Box::new(BetaSet(model)));
    }
    sets
}

/// The reference polynomials of x1 and x3.
fn reference_polynomials(tt: &ThreeTankSection) -> Result<[Polynomial; 2]> {
    let tr = &tt.trajectory;
    let p1 = Polynomial::rest_to_rest(tr.start_s, tr.duration_s, tr.x1_m[0], tr.x1_m[1], tr.order)?;
    let p3 = Polynomial::rest_to_rest(tr.start_s, tr.duration_s, tr.x3_m[0], tr.x3_m[1], tr.order)?;
    Ok([p1, p3])
}

fn reference_jet(polys: &[Polynomial; 2], t: f64) -> Jet<2, 3> {
    Jet::<2, 3>::from_fn(|r, c| polys[r].eval(t, c))
}

/// The structural signature table of a case, probed along the scenario's reference.
pub fn structural_table(sc: &Scenario, case: FlatCase) -> Result<SignatureTable> {
    let tt = section(sc)?;
    let polys = reference_polynomials(tt)?;
    let alpha = AlphaSet(tt.model);
    // Probe jets: flat outputs of each set along the reference (β's from α's flat estimates).
    let tr = &tt.trajectory;
    let mut jets_alpha = Vec::new();
    let mut jets_beta = Vec::new();
    for i in 0..=10 {
        let t = tr.start_s + tr.duration_s * (0.05 + 0.09 * i as f64);
        let ja = reference_jet(&polys, t);
        let pa = alpha
            .reverse(&ja)
            .map_err(|e| anyhow!("reference infeasible at t = {t} s: {e}"))?;
        // x2's derivatives by central differences of α's map along time.
        let h = 1e-2;
        let x2 = |tt_: f64| alpha.reverse(&reference_jet(&polys, tt_)).map(|p| p.x[1]);
        let (xp, xm) = (x2(t + h)?, x2(t - h)?);
        let jb = Jet::<2, 3>::from_row_slice(&[
            pa.x[1],
            (xp - xm) / (2.0 * h),
            (xp - 2.0 * pa.x[1] + xm) / (h * h),
            ja[(1, 0)],
            ja[(1, 1)],
            ja[(1, 2)],
        ]);
        jets_alpha.push(ja);
        jets_beta.push(jb);
    }
    let alpha_set = AlphaSet(tt.model);
    let beta_set = BetaSet(tt.model);
    // Each set is probed with jets of its own outputs.
    SignatureTable::structural(
        &[&alpha_set as &dyn flatbed_ftc::FlatSet<3, 2, 3>, &beta_set],
        &residual_specs(case),
        &fault_hypotheses(),
        &[jets_alpha, jets_beta],
    )
    .map_err(|e| anyhow!("{e}"))
}

fn section(sc: &Scenario) -> Result<&ThreeTankSection> {
    sc.three_tank
        .as_ref()
        .ok_or_else(|| anyhow!("scenario `{}` has no [three_tank] section", sc.name))
}

/// Builds and runs one three-tank scenario with the given thresholds (one per residual of the
/// scenario's case; `None`: infinite, nothing fires) and signature table.
pub fn simulate(
    sc: &Scenario,
    thresholds: Option<&[f64]>,
    table: &SignatureTable,
    record: bool,
) -> Result<TankOutcome> {
    let tt = section(sc)?;
    let model = tt.model;
    let case = sc.ftc.case;
    let polys = reference_polynomials(tt)?;
    let alpha = AlphaSet(model);
    let reference: Reference<3, 2> = Box::new(move |t| alpha.reverse(&reference_jet(&polys, t)));

    // Operating point: the end of the manoeuvre.
    let end = model
        .steady_state_alpha(tt.trajectory.x1_m[1], tt.trajectory.x3_m[1])
        .map_err(|e| anyhow!("final levels infeasible: {e}"))?;
    let start = reference(0.0).map_err(|e| anyhow!("initial levels infeasible: {e}"))?;
    let u_min = SVector::<f64, 2>::zeros();
    let u_max = SVector::<f64, 2>::repeat(model.pump_max_m3_s);
    let controller = LqrController::<3, 2, 2>::design(
        &ThreeTank(model),
        &end.x,
        &end.u,
        [0, 1],
        &tt.controller,
        u_min,
        u_max,
        sc.dt_s,
    )
    .context("designing the LQR")?;

    let specs = residual_specs(case);
    let n = specs.len();
    let thresholds = thresholds.map_or_else(|| vec![f64::INFINITY; n], <[f64]>::to_vec);
    if thresholds.len() != n {
        return Err(anyhow!(
            "{} thresholds given for {} residuals of case {:?}",
            thresholds.len(),
            n,
            case
        ));
    }
    let settings = sc.ftc.settings();
    let ftc = TankFtc::new(
        flat_sets(model, case),
        specs,
        table.clone(),
        thresholds,
        settings,
        sc.dt_s,
    )
    .context("building the FTC layer")?;

    // The plant, with its own flow coefficients.
    let mm = tt.plant_mismatch;
    let plant_params = ThreeTankParams {
        az1: model.az1 * (1.0 + mm.az1),
        az2: model.az2 * (1.0 + mm.az2),
        az3: model.az3 * (1.0 + mm.az3),
        ..model
    };
    let plant: Box<dyn Plant<3, 2>> = match sc.fidelity {
        Fidelity::Analytical => Box::new(AnalyticalPlant::new(
            ThreeTank(plant_params),
            start.x,
            tt.plant_step_s,
        )),
        Fidelity::FluidColumn => {
            let params = FluidTanksParams {
                tank: plant_params,
                ..tt.fluid_column.clone()
            };
            Box::new(
                FluidColumnTanks::new(params, &start.x, &start.u)
                    .context("building the fluid-column plant")?,
            )
        }
        Fidelity::Rapier => return Err(anyhow!("fidelity \"rapier\" is a quadrotor plant")),
    };
    let mut sensors = SensorChain::<3>::new([tt.noise.level_sigma_m; 3], sc.seed, 0);
    let input_meter = SensorChain::<2>::new([tt.noise.flow_sigma_m3_s; 2], sc.seed, 1);
    let mut actuators = ActuatorChain::<2>::new([0.0; 2], [model.pump_max_m3_s; 2]);
    closed_loop::inject_faults(&sc.faults, sc.plant, &mut sensors, &mut actuators)?;
    let check = Box::new(|x: &SVector<f64, 3>, t_s: f64| {
        for (i, &l) in x.iter().enumerate() {
            if !(0.0..=TANK_HEIGHT_M).contains(&l) {
                return Err(PlantFailure::LevelOutOfRange {
                    tank: i + 1,
                    level_m: l,
                    t_s,
                });
            }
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
    Ok(closed_loop::run(
        parts,
        ["x1", "x2", "x3"],
        ["u1", "u2"],
        record,
    ))
}

/// The fault-free calibration runs of thesis 2.5.4: az1 and az3 each ±10 % alone, then both
/// +10 % and both −10 %, each with `seeds` noise realisations (seeds `base + 1000 + i`, apart from
/// the experiments' seeds). Thresholds = margin × worst peak after the start-up transient.
pub fn calibrate(sc: &Scenario, seeds: u64) -> Result<flatbed_ftc::ThresholdSet> {
    let case = sc.ftc.case;
    let table = structural_table(sc, case)?;
    let flows = |d1: f64, d3: f64| {
        move |s: &mut Scenario| -> Result<()> {
            let tt = s
                .three_tank
                .as_mut()
                .ok_or_else(|| anyhow!("no [three_tank] section"))?;
            tt.plant_mismatch.az1 = d1;
            tt.plant_mismatch.az3 = d3;
            Ok(())
        }
    };
    let (a_up, a_down, b_up, b_down, all_up, all_down) = (
        flows(0.1, 0.0),
        flows(-0.1, 0.0),
        flows(0.0, 0.1),
        flows(0.0, -0.1),
        flows(0.1, 0.1),
        flows(-0.1, -0.1),
    );
    let variations: [Variation<'_>; 6] = [
        ("az1+10%", &a_up),
        ("az1-10%", &a_down),
        ("az3+10%", &b_up),
        ("az3-10%", &b_down),
        ("all+10%", &all_up),
        ("all-10%", &all_down),
    ];
    let names = residual_specs(case).into_iter().map(|r| r.name).collect();
    calibration::thresholds(sc, seeds, &variations, names, |s| {
        let out = simulate(s, None, &table, false)?;
        Ok((out.exit, out.peak_raw))
    })
}
