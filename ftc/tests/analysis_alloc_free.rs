//! Invariant: the numeric reverse map allocates nothing — neither inside a full FTC tick with
//! two numeric flat-output sets (three-tank case B) nor called directly along the quadrotor
//! reference.

use flatbed_ftc::analysis::{NumericFlatSet, SetOutputs, StateSubset};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams};
use flatbed_ftc::models::quadrotor_flat::{QuadrotorFlatSet, jet_from_polynomials};
use flatbed_ftc::models::three_tank::{ThreeTank, ThreeTankParams};
use flatbed_ftc::{
    EstimatorTuning, Expect, FaultHypothesis, FaultSite, FlatOutputSet, FlatPoint, FlatSet,
    FtcLayer, FtcSettings, IsolationRule, Measured, Polynomial, ReconfigMethod, ResidualSpec,
    SignatureTable,
};
use nalgebra::SVector;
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

/// Heap allocations made by `f` on this thread.
fn allocations_in(f: impl FnOnce()) -> usize {
    COUNTING.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    f();
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(false));
    after - before
}

fn tank_set(
    outputs: [usize; 2],
    name: &'static str,
) -> NumericFlatSet<ThreeTank, StateSubset<3, 2>, 3, 2, 3, 7, 6> {
    let p = ThreeTankParams::default();
    let nominal = p.steady_state_alpha(0.45, 0.40).expect("steady state");
    NumericFlatSet::new(
        ThreeTank(p),
        StateSubset::new(outputs).expect("valid"),
        name,
        ["m", "m"],
        nominal,
    )
    .expect("sizes")
    .with_scale([0.5; 3], [1e-4; 2])
    .expect("scales")
}

#[test]
fn a_tick_with_numeric_flat_sets_does_not_allocate() {
    let p = ThreeTankParams::default();
    let sets: Vec<Box<dyn FlatSet<3, 2, 3>>> = vec![
        Box::new(tank_set([0, 2], "alpha")),
        Box::new(tank_set([1, 2], "beta")),
    ];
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
        isolation_rule: IsolationRule::Graded,
        decision: Default::default(),
        protection: Default::default(),
    };
    let mut ftc =
        FtcLayer::<3, 2, 3, 5>::new(sets, specs, table, vec![1e-3, 1e-6, 1e-3], settings, 0.1)
            .expect("layer");
    let ss = p.steady_state_alpha(0.45, 0.40).expect("steady state");
    ftc.reset(&ss.x, &ss.u);
    for k in 0..10 {
        ftc.tick(k as f64 * 0.1, &ss.x, &ss.u);
    }
    let count = allocations_in(|| {
        for k in 10..2010 {
            let mut y = ss.x;
            if k > 500 {
                y[0] += 0.08;
            }
            std::hint::black_box(ftc.tick(k as f64 * 0.1, &y, &ss.u));
        }
    });
    assert!(
        ftc.detection_t_s().is_some() && ftc.reconfiguration().is_some(),
        "the window must exercise every stage"
    );
    assert_eq!(count, 0, "heap allocations during 2000 ticks");
    // The numeric maps ran (and converged) in the counted ticks.
    println!("numeric map failures: {}", ftc.map_failures());
    assert_eq!(ftc.map_failures(), 0);
}

#[test]
fn the_numeric_quadrotor_map_does_not_allocate() {
    let params = QuadrotorParams::default();
    let mut nominal = FlatPoint {
        x: SVector::zeros(),
        u: SVector::zeros(),
    };
    nominal.u[0] = params.mass_kg * params.g_m_s2;
    let set = NumericFlatSet::<_, _, 12, 4, 5, 28, 20>::new(
        Quadrotor(params),
        SetOutputs::new(QuadrotorFlatSet(params)),
        "alpha",
        ["m", "m", "m", "rad"],
        nominal,
    )
    .expect("sizes");
    let ends = [(0.0, 6.0), (0.0, 4.0), (10.0, 13.0), (0.0, 0.3)];
    let polys =
        ends.map(|(a, b)| Polynomial::rest_to_rest(0.0, 40.0, a, b, 7).expect("polynomial"));
    let jets: Vec<_> = (0..=400)
        .map(|k| jet_from_polynomials(&polys, k as f64 * 0.1))
        .collect();
    let mut guess = set.reverse(&jets[0]).expect("cold start");
    let mut solved = 0;
    let count = allocations_in(|| {
        for jet in &jets[1..] {
            if let Ok(p) = set.reverse_near(jet, &guess) {
                guess = p;
                solved += 1;
            }
        }
    });
    assert_eq!(solved, 400, "every point must converge");
    assert_eq!(count, 0, "heap allocations in 400 warm-started calls");
}
