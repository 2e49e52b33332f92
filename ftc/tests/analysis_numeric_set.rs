//! Invariant: the numeric reverse map, built from f and h alone, reproduces the hand-written flat
//! maps (three-tank α and β, quadrotor) along reference trajectories, converging in one to three
//! Newton iterations when warm-started from the previous point; where the map is singular or
//! Newton fails it returns typed errors, never numbers.

use flatbed_ftc::analysis::{NewtonSettings, NumericFlatSet, SetOutputs, StateSubset};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use flatbed_ftc::models::quadrotor_flat::{QuadrotorFlatSet, jet_from_polynomials};
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTank, ThreeTankParams};
use flatbed_ftc::{AnalysisError, FlatError, FlatOutputSet, FlatPoint, FlatSet, Jet, Polynomial};
use nalgebra::SVector;

type TankSet = NumericFlatSet<ThreeTank, StateSubset<3, 2>, 3, 2, 3, 7, 6>;
type QuadSet = NumericFlatSet<Quadrotor, SetOutputs<QuadrotorFlatSet, 5>, 12, 4, 5, 28, 20>;

fn tank_set(outputs: [usize; 2], name: &'static str) -> TankSet {
    let p = ThreeTankParams::default();
    // Nominal: a steady state away from the references below.
    let nominal = p.steady_state_alpha(0.5, 0.4).expect("steady state");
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

fn quad_set() -> QuadSet {
    let p = QuadrotorParams::default();
    // Nominal: hover at the origin, yaw 0.
    let mut nominal = FlatPoint {
        x: SVector::zeros(),
        u: SVector::zeros(),
    };
    nominal.u[0] = p.mass_kg * p.g_m_s2;
    NumericFlatSet::new(
        Quadrotor(p),
        SetOutputs::new(QuadrotorFlatSet(p)),
        "alpha",
        ["m", "m", "m", "rad"],
        nominal,
    )
    .expect("sizes")
}

/// Largest error of `numeric` against `hand` over a trajectory, over the components, each
/// relative to the component's largest magnitude along the trajectory.
fn relative_error<const N: usize>(numeric: &[SVector<f64, N>], hand: &[SVector<f64, N>]) -> f64 {
    (0..N)
        .map(|i| {
            let peak = hand.iter().map(|v| v[i].abs()).fold(0.0, f64::max);
            let err = numeric
                .iter()
                .zip(hand)
                .map(|(a, b)| (a[i] - b[i]).abs())
                .fold(0.0, f64::max);
            if peak > 0.0 { err / peak } else { err }
        })
        .fold(0.0, f64::max)
}

/// What following a trajectory gave.
struct Followed {
    /// Largest relative error of the states.
    x_error: f64,
    /// Largest relative error of the inputs.
    u_error: f64,
    /// Newton iterations at each point (the first cold, the others warm).
    iterations: Vec<usize>,
}

/// Runs the numeric map along `jets` — cold at the first point, then warm-started from its own
/// last answer, as in the FTC tick — and compares with the hand-written map.
fn follow<const NX: usize, const NU: usize, const K: usize>(
    numeric: impl Fn(
        &Jet<NU, K>,
        Option<&FlatPoint<NX, NU>>,
    ) -> Result<(FlatPoint<NX, NU>, usize), FlatError>,
    hand: &dyn FlatSet<NX, NU, K>,
    jets: &[Jet<NU, K>],
) -> Followed {
    let mut last: Option<FlatPoint<NX, NU>> = None;
    let mut iterations = Vec::new();
    let (mut nx, mut hx, mut nu, mut hu) = (vec![], vec![], vec![], vec![]);
    for jet in jets {
        let (p, it) = numeric(jet, last.as_ref()).expect("numeric map converges");
        let h = hand.reverse(jet).expect("hand-written map");
        nx.push(p.x);
        hx.push(h.x);
        nu.push(p.u);
        hu.push(h.u);
        iterations.push(it);
        last = Some(p);
    }
    Followed {
        x_error: relative_error(&nx, &hx),
        u_error: relative_error(&nu, &hu),
        iterations,
    }
}

impl Followed {
    fn warm_max(&self) -> usize {
        self.iterations[1..].iter().copied().max().unwrap_or(0)
    }
    fn warm_mean(&self) -> f64 {
        self.iterations[1..].iter().sum::<usize>() as f64 / (self.iterations.len() - 1) as f64
    }
}

/// Jets of two rest-to-rest 5th-order polynomials over 20..220 s, every 0.1 s (the scenario's
/// control period) from 0 to 240 s.
fn tank_jets(from: [f64; 2], to: [f64; 2]) -> Vec<Jet<2, 3>> {
    let polys = [0, 1]
        .map(|i| Polynomial::rest_to_rest(20.0, 200.0, from[i], to[i], 5).expect("polynomial"));
    (0..=2400)
        .map(|k| {
            let t = k as f64 * 0.1;
            Jet::<2, 3>::from_fn(|r, c| polys[r].eval(t, c))
        })
        .collect()
}

/// The quadrotor reference: 7th order from (0, 0, 10, 0) to (6, 4, 13, 0.3) over 0..40 s, every
/// 0.01 s (the scenario's control period).
fn quad_jets() -> Vec<Jet<4, 5>> {
    let ends = [(0.0, 6.0), (0.0, 4.0), (10.0, 13.0), (0.0, 0.3)];
    let polys =
        ends.map(|(a, b)| Polynomial::rest_to_rest(0.0, 40.0, a, b, 7).expect("polynomial"));
    (0..=4000)
        .map(|k| jet_from_polynomials(&polys, k as f64 * 0.01))
        .collect()
}

/// Follows a three-tank reference with the numeric set and checks it against `hand`.
fn check_tank(set: &TankSet, hand: &dyn FlatSet<3, 2, 3>, from: [f64; 2], to: [f64; 2]) {
    let r = follow(
        |jet, guess| set.solve(jet, guess).map(|s| (s.point(), s.iterations)),
        hand,
        &tank_jets(from, to),
    );
    println!(
        "{}: max relative error x {:.1e}, u {:.1e}; cold {} iterations, warm ≤ {} (mean {:.2})",
        FlatOutputSet::name(set),
        r.x_error,
        r.u_error,
        r.iterations[0],
        r.warm_max(),
        r.warm_mean()
    );
    assert!(
        r.x_error < 1e-9 && r.u_error < 1e-9,
        "{:e} {:e}",
        r.x_error,
        r.u_error
    );
    assert!((1..=3).contains(&r.warm_max()));
}

#[test]
fn numeric_alpha_and_beta_match_the_hand_written_maps_along_references() {
    let p = ThreeTankParams::default();
    check_tank(
        &tank_set([0, 2], "alpha"),
        &AlphaSet(p),
        [0.35, 0.30],
        [0.45, 0.40],
    );
    check_tank(
        &tank_set([1, 2], "beta"),
        &BetaSet(p),
        [0.15, 0.30],
        [0.20, 0.35],
    );
}

#[test]
fn numeric_quadrotor_map_matches_the_hand_written_one_along_the_reference() {
    let set = quad_set();
    let hand = QuadrotorFlatSet(QuadrotorParams::default());
    let jets = quad_jets();
    let r = follow(
        |jet, guess| set.solve(jet, guess).map(|s| (s.point(), s.iterations)),
        &hand,
        &jets,
    );
    println!(
        "quadrotor: max relative error x {:.1e}, u {:.1e}; cold {} iterations, warm ≤ {} (mean {:.2})",
        r.x_error,
        r.u_error,
        r.iterations[0],
        r.warm_max(),
        r.warm_mean()
    );
    assert!(
        r.x_error < 1e-9 && r.u_error < 1e-9,
        "{:e} {:e}",
        r.x_error,
        r.u_error
    );
    assert!((1..=3).contains(&r.warm_max()));
    // Cold, mid-manoeuvre (tilted, accelerating), from hover at the origin.
    let mid = &jets[2000];
    let cold = set.solve(mid, None).expect("cold start converges");
    let h = FlatOutputSet::reverse(&hand, mid).expect("hand-written map");
    println!(
        "quadrotor cold start at t = 20 s: {} iterations",
        cold.iterations
    );
    let p = cold.point::<12, 4>();
    assert!((p.x - h.x).amax() < 1e-12 && (p.u - h.u).amax() < 1e-12);
}

#[test]
fn free_fall_is_singular_for_the_numeric_map_too() {
    let set = quad_set();
    let mut jet = Jet::<4, 5>::zeros();
    jet[(2, 0)] = 5.0;
    jet[(2, 2)] = -QuadrotorParams::default().g_m_s2;
    let e = FlatOutputSet::reverse(&set, &jet);
    assert!(matches!(e, Err(FlatError::Singular { .. })), "{e:?}");
    // Hover is regular, with the weight as thrust.
    jet[(2, 2)] = 0.0;
    let p = FlatOutputSet::reverse(&set, &jet).expect("hover");
    assert!((p.u[0] - 0.52 * 9.81).abs() < 1e-12 && p.x[idx::THETA].abs() < 1e-15);
}

#[test]
fn failures_are_typed_errors() {
    // One iteration from a far nominal point is not enough.
    let set = tank_set([0, 2], "alpha")
        .with_settings(NewtonSettings {
            max_iterations: 1,
            ..NewtonSettings::default()
        })
        .expect("valid settings");
    let zero = NewtonSettings {
        tolerance: 0.0,
        ..NewtonSettings::default()
    };
    assert!(matches!(
        tank_set([0, 2], "alpha").with_settings(zero),
        Err(AnalysisError::BadSetting { value: 0.0, .. })
    ));
    let jet = tank_jets([0.35, 0.30], [0.45, 0.40])[0];
    match set.solve(&jet, None) {
        Err(FlatError::NotConverged {
            iterations,
            residual,
        }) => assert!(iterations == 1 && residual > 1e-10, "{residual}"),
        other => panic!("expected non-convergence, got {other:?}"),
    }
    // Non-finite jets are rejected.
    let mut bad = jet;
    bad[(1, 1)] = f64::NAN;
    assert!(matches!(
        set.solve(&bad, None),
        Err(FlatError::NonFinite { .. })
    ));
    // Sizes that do not match NX + NU·(K − 1) and NU·K.
    let p = ThreeTankParams::default();
    let nominal = p.steady_state_alpha(0.5, 0.4).expect("steady state");
    let e = NumericFlatSet::<_, _, 3, 2, 3, 8, 6>::new(
        ThreeTank(p),
        StateSubset::<3, 2>::new([0, 2]).expect("valid"),
        "alpha",
        ["m", "m"],
        nominal,
    );
    assert!(matches!(
        e,
        Err(AnalysisError::Dimension {
            expected: 7,
            got: 8,
            ..
        })
    ));
}
