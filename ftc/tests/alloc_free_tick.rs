//! Invariant: one FTC tick (estimators, both flat-output sets, residuals, decision, isolation,
//! reconfiguration) performs no heap allocation, whatever the decision rule.

use flatbed_ftc::decision::{
    AdaptiveDesign, AdaptiveParams, CusumDesign, CusumParams, GlrDesign, GlrParams,
};
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTankParams};
use flatbed_ftc::{
    DecisionParams, DecisionRule, EstimatorTuning, Expect, FaultHypothesis, FaultSite, FlatSet,
    FtcLayer, FtcSettings, IsolationRule, Measured, Protection, ReconfigMethod, ResidualSpec,
    SignatureTable,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the test's own thread is counted (the harness allocates on others).
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

// Forwards to the system allocator and counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const THRESHOLDS: [f64; 3] = [1e-3, 1e-6, 1e-3];

/// Every rule, with parameters of the size of the thresholds (none for `fixed`).
fn rules() -> Vec<(DecisionRule, Option<Vec<DecisionParams>>)> {
    let per_residual = |f: &dyn Fn(f64) -> DecisionParams| Some(THRESHOLDS.map(f).to_vec());
    let cusum = CusumDesign::default();
    let glr = GlrDesign { window_s: 10.0 };
    let adaptive = AdaptiveDesign { tau_s: 50.0 };
    vec![
        (DecisionRule::Fixed, None),
        (
            DecisionRule::Cusum(cusum),
            per_residual(&|t| {
                DecisionParams::Cusum(CusumParams {
                    mean: 0.0,
                    sigma: t / 3.0,
                    drift_sigma: cusum.drift_sigma,
                    h: 20.0,
                })
            }),
        ),
        (
            DecisionRule::Glr(glr),
            per_residual(&|t| {
                DecisionParams::Glr(GlrParams {
                    mean: 0.0,
                    sigma: t / 3.0,
                    window_s: glr.window_s,
                    h: 20.0,
                })
            }),
        ),
        (
            DecisionRule::Adaptive(adaptive),
            per_residual(&|t| {
                DecisionParams::Adaptive(AdaptiveParams {
                    tau_s: adaptive.tau_s,
                    scale: t / 3.0,
                    c: 3.0,
                })
            }),
        ),
    ]
}

#[test]
fn a_tick_does_not_allocate() {
    for (rule, params) in rules() {
        let allocations = count_allocations(rule, params.as_deref(), IsolationRule::Graded);
        assert_eq!(
            allocations, 0,
            "{rule:?}: heap allocations during 2000 ticks"
        );
    }
    for isolation in [
        IsolationRule::Binary,
        IsolationRule::Profile,
        IsolationRule::NearestProfile,
    ] {
        let allocations = count_allocations(DecisionRule::Fixed, None, isolation);
        assert_eq!(
            allocations, 0,
            "{isolation:?}: heap allocations during 2000 ticks"
        );
    }
}

/// Allocations during 2000 ticks with the decision and isolation rules, through detection,
/// isolation and reconfiguration (profiles installed for the rules that read them).
fn count_allocations(
    rule: DecisionRule,
    params: Option<&[DecisionParams]>,
    isolation: IsolationRule,
) -> usize {
    let p = ThreeTankParams::default();
    let sets: Vec<Box<dyn FlatSet<3, 2, 3>>> = vec![Box::new(AlphaSet(p)), Box::new(BetaSet(p))];
    let specs = vec![
        ResidualSpec::new("r1x_alpha", 0, Measured::State(1)),
        ResidualSpec::new("r1u_alpha", 0, Measured::Input(0)),
        ResidualSpec::new("r1x_beta", 1, Measured::State(0)),
    ];
    let faults = vec![
        FaultHypothesis {
            label: "Fx1".into(),
            site: FaultSite::Sensor(0),
        },
        FaultHypothesis {
            label: "Fx2".into(),
            site: FaultSite::Sensor(1),
        },
    ];
    let table = SignatureTable {
        faults,
        residuals: specs.iter().map(|s| s.name.clone()).collect(),
        cells: vec![
            vec![Expect::Fires, Expect::Fires, Expect::Fires],
            vec![Expect::Fires, Expect::Quiet, Expect::Fires],
        ],
    };
    let settings = FtcSettings {
        estimator: EstimatorTuning {
            cutoff_rad_s: 0.1,
            epsilon_s: 2.0,
        },
        decision_start_s: 1.0,
        isolation_window_s: 1.0,
        reconfiguration: ReconfigMethod::FlatEstimate,
        blend_s: 1.0,
        isolation_rule: isolation,
        decision: rule,
        protection: Protection::Substitute,
    };
    let mut ftc =
        FtcLayer::<3, 2, 3, 5>::new(sets, specs, table, THRESHOLDS.to_vec(), settings, 0.1)
            .expect("layer");
    if let Some(params) = params {
        ftc.set_decision_params(params)
            .expect("parameters for the rule");
    }
    if isolation.uses_profiles() {
        ftc.set_isolation_profiles(
            &[vec![1.0, 1.0, 1.0], vec![1.0, 0.0, 1.0]],
            Some(&[vec![-1.0, 1.0, -1.0], vec![-1.0, 0.0, -1.0]]),
        )
        .expect("profiles");
    }
    let ss = p.steady_state_alpha(0.45, 0.40).expect("steady state");
    ftc.reset(&ss.x, &ss.u);
    // Warm up, then inject a sensor fault so that detection, isolation and reconfiguration all
    // happen inside the counted window.
    for k in 0..10 {
        ftc.tick(k as f64 * 0.1, &ss.x, &ss.u);
    }
    COUNTING.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    // Whether x1 was protected (handed its substitute) between detection and isolation.
    let mut protected = false;
    for k in 10..2010 {
        let mut y = ss.x;
        if k > 500 {
            y[0] += 0.08;
        }
        let used = ftc.tick(k as f64 * 0.1, &y, &ss.u);
        protected |= ftc.reconfiguration().is_none() && used[0] != y[0];
        std::hint::black_box(used);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(false));
    assert!(
        ftc.detection_t_s().is_some_and(|t| t > 50.0)
            && protected
            && ftc.reconfiguration().is_some(),
        "{rule:?}: the window must exercise every stage after the fault"
    );
    after - before
}
