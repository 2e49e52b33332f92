//! The protection of the interval between detection and isolation (`Protection`), in the FTC
//! layer alone (three-tank, case B residuals, open-loop measurements of a steady state with a
//! +8 cm bias on the level sensor of tank 1): from the detection on the suspects are handed
//! their substitutes, the reconfiguration takes over at the isolation, and trust returns when
//! the isolation names no single fault.

use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTankParams};
use flatbed_ftc::{
    EstimatorTuning, Expect, FaultHypothesis, FaultSite, FlatSet, FtcLayer, FtcSettings,
    IsolationRule, Measured, Protection, ReconfigMethod, ResidualSpec, SignatureTable,
};
use nalgebra::SVector;

const DT: f64 = 0.1;
const ONSET: f64 = 100.0;
const WINDOW: f64 = 20.0;

/// A layer on α and β with residuals on x2 (α), u1 (α), x1 (β) and u1 (β), and the rows `cells` for the
/// sensor hypotheses x1, x2, x3 (in that order, as many as rows).
fn layer(protection: Protection, cells: Vec<Vec<Expect>>) -> FtcLayer<3, 2, 3, 5> {
    let p = ThreeTankParams::default();
    let sets: Vec<Box<dyn FlatSet<3, 2, 3>>> = vec![Box::new(AlphaSet(p)), Box::new(BetaSet(p))];
    let specs = vec![
        ResidualSpec::new("r1x_alpha", 0, Measured::State(1)),
        ResidualSpec::new("r1u_alpha", 0, Measured::Input(0)),
        ResidualSpec::new("r1x_beta", 1, Measured::State(0)),
        ResidualSpec::new("r1u_beta", 1, Measured::Input(0)),
    ];
    let table = SignatureTable {
        faults: (0..cells.len())
            .map(|k| FaultHypothesis {
                label: format!("Fx{}", k + 1),
                site: FaultSite::Sensor(k),
            })
            .collect(),
        residuals: specs.iter().map(|s| s.name.clone()).collect(),
        cells,
    };
    let settings = FtcSettings {
        estimator: EstimatorTuning {
            cutoff_rad_s: 0.5,
            epsilon_s: 1.0,
        },
        decision_start_s: 10.0,
        isolation_window_s: WINDOW,
        reconfiguration: ReconfigMethod::FlatEstimate,
        blend_s: 0.0,
        isolation_rule: IsolationRule::Graded,
        decision: Default::default(),
        protection,
    };
    // Thresholds far above the fault-free residuals of noiseless measurements, far below the
    // fault's (a level bias of 8 cm, a flow bias of about 1e-5 m³/s through α's u1).
    let thresholds = vec![0.01, 2e-6, 0.01, 2e-6];
    let mut ftc = FtcLayer::new(sets, specs, table, thresholds, settings, DT).expect("layer");
    let ss = p.steady_state_alpha(0.45, 0.40).expect("steady state");
    ftc.reset(&ss.x, &ss.u);
    ftc
}

/// The structural rows of the three sensors for these residuals (x1 is read by α's outputs
/// and measured against β; x2 measured against α, read by β; x3 read by both).
fn structural_rows() -> Vec<Vec<Expect>> {
    let (q, f) = (Expect::Quiet, Expect::Fires);
    vec![vec![f, f, f, q], vec![f, q, f, f], vec![f; 4]]
}

/// What the layer hands on, tick by tick: (t, measurement, handed on).
fn run(ftc: &mut FtcLayer<3, 2, 3, 5>) -> Vec<(f64, SVector<f64, 3>, SVector<f64, 3>)> {
    let ss = ThreeTankParams::default()
        .steady_state_alpha(0.45, 0.40)
        .expect("steady state");
    (1..=1600)
        .map(|k| {
            let t = k as f64 * DT;
            let mut y = ss.x;
            if t >= ONSET {
                y[0] += 0.08;
            }
            (t, y, ftc.tick(t, &y, &ss.u))
        })
        .collect()
}

#[test]
fn from_the_detection_the_suspect_is_handed_its_flat_estimate_until_the_switch() {
    let mut off = layer(Protection::Off, structural_rows());
    let mut on = layer(Protection::Substitute, structural_rows());
    let unprotected = run(&mut off);
    let ticks = run(&mut on);
    let td = on.detection_t_s().expect("detected");
    let ti = on.isolation_t_s().expect("isolated");
    assert_eq!(
        Some(td),
        off.detection_t_s(),
        "protection changes no decision"
    );
    assert_eq!(Some(ti), off.isolation_t_s());
    assert!(td >= ONSET && ti >= td + WINDOW - 1e-9, "{td} {ti}");
    assert_eq!(on.isolated(), 0b001, "Fx1");
    let rc = on.reconfiguration().expect("reconfigured at the isolation");
    assert_eq!((rc.state, rc.set, rc.t_s), (0, 1, ti));
    for ((t, y, used), (_, _, used_off)) in ticks.iter().zip(&unprotected) {
        if *t < td {
            assert_eq!(used, y, "t = {t}: before the detection nothing changes");
        } else if *t < ti {
            assert_eq!(used_off, y, "t = {t}: without protection the measurement");
            assert!(
                (used[0] - y[0]).abs() > 0.07,
                "t = {t}: x1 handed {} for the measured {}",
                used[0],
                y[0]
            );
        }
        // No set stands in for x3 (both read it): a suspect too, it is trusted.
        assert_eq!(used[2], y[2], "t = {t}");
    }
    // The switch takes over the protection's substitute: no step at the isolation.
    let at = ticks
        .iter()
        .position(|(t, _, _)| *t == ti)
        .expect("isolation tick");
    assert!((ticks[at].2[0] - ticks[at - 1].2[0]).abs() < 1e-3);
}

#[test]
fn trust_returns_when_the_isolation_names_no_single_fault() {
    // x2's row made x1's: the isolation cannot tell them apart and names both (x3's made one
    // the first firings rule out).
    let (q, f) = (Expect::Quiet, Expect::Fires);
    let rows = vec![vec![f, f, f, q], vec![f, f, f, q], vec![q, q, f, f]];
    let mut ftc = layer(Protection::Substitute, rows);
    let ticks = run(&mut ftc);
    let td = ftc.detection_t_s().expect("detected");
    let ti = ftc.isolation_t_s().expect("decided");
    assert_eq!(ftc.isolated().count_ones(), 2, "ambiguous");
    assert!(ftc.reconfiguration().is_none());
    let mut protected_x2 = false;
    for (t, y, used) in &ticks {
        if *t >= td && *t < ti {
            assert!((used[0] - y[0]).abs() > 0.07, "t = {t}: x1 protected");
            protected_x2 |= used[1] != y[1];
        } else {
            assert_eq!(used, y, "t = {t}: trusted");
        }
    }
    assert!(protected_x2, "x2, a suspect too, handed α's estimate");
}
