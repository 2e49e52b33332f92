//! The numeric reverse map (Newton on the jet equations, from f and h alone) against the
//! hand-written maps, warm-started from the previous point of a reference as in the FTC tick:
//! three-tank z_α (jets of 3 entries, every 0.1 s) and quadrotor (x, y, z, ψ) (jets of 5
//! entries, every 0.01 s). Criterion reports per-call times; read the medians from
//! `target/criterion/*/new/estimates.json`.

use criterion::{Criterion, criterion_group, criterion_main};
use flatbed_ftc::analysis::{NumericFlatSet, SetOutputs, StateSubset};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams};
use flatbed_ftc::models::quadrotor_flat::{QuadrotorFlatSet, jet_from_polynomials};
use flatbed_ftc::models::three_tank::{AlphaSet, ThreeTank, ThreeTankParams};
use flatbed_ftc::{FlatPoint, FlatSet, Jet, Polynomial};
use nalgebra::SVector;
use std::hint::black_box;

/// Jets along a reference and, for each, the answer at the previous point (the warm start).
fn warm_pairs<const NX: usize, const NU: usize, const K: usize>(
    hand: &dyn FlatSet<NX, NU, K>,
    jets: Vec<Jet<NU, K>>,
) -> Vec<(Jet<NU, K>, FlatPoint<NX, NU>)> {
    let answers: Vec<_> = jets
        .iter()
        .map(|j| hand.reverse(j).expect("reference feasible"))
        .collect();
    jets.into_iter().skip(1).zip(answers).collect()
}

/// Benchmarks `set.reverse_near` cycling through `pairs`.
fn bench_set<const NX: usize, const NU: usize, const K: usize>(
    c: &mut Criterion,
    name: &str,
    set: &dyn FlatSet<NX, NU, K>,
    pairs: &[(Jet<NU, K>, FlatPoint<NX, NU>)],
) {
    let mut i = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            let (jet, guess) = &pairs[i % pairs.len()];
            i += 1;
            black_box(set.reverse_near(black_box(jet), guess))
        })
    });
}

fn three_tank(c: &mut Criterion) {
    let p = ThreeTankParams::default();
    let hand = AlphaSet(p);
    let numeric = NumericFlatSet::<_, _, 3, 2, 3, 7, 6>::new(
        ThreeTank(p),
        StateSubset::new([0, 2]).expect("valid"),
        "alpha",
        ["m", "m"],
        p.steady_state_alpha(0.45, 0.40).expect("steady state"),
    )
    .expect("sizes")
    .with_scale([0.5; 3], [1e-4; 2])
    .expect("scales");
    let polys = [(0.35, 0.45), (0.30, 0.40)]
        .map(|(a, b)| Polynomial::rest_to_rest(20.0, 200.0, a, b, 5).expect("polynomial"));
    // The moving part of the manoeuvre (20..220 s), every 0.1 s.
    let jets = (200..=2200)
        .map(|k| Jet::<2, 3>::from_fn(|r, c| polys[r].eval(k as f64 * 0.1, c)))
        .collect();
    let pairs = warm_pairs(&hand, jets);
    bench_set(
        c,
        "flat_reverse/three_tank_alpha/hand_written",
        &hand,
        &pairs,
    );
    bench_set(c, "flat_reverse/three_tank_alpha/numeric", &numeric, &pairs);
}

fn quadrotor(c: &mut Criterion) {
    let params = QuadrotorParams::default();
    let hand = QuadrotorFlatSet(params);
    let mut nominal = FlatPoint {
        x: SVector::zeros(),
        u: SVector::zeros(),
    };
    nominal.u[0] = params.mass_kg * params.g_m_s2;
    let numeric = NumericFlatSet::<_, _, 12, 4, 5, 28, 20>::new(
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
    let jets = (0..=4000)
        .map(|k| jet_from_polynomials(&polys, k as f64 * 0.01))
        .collect();
    let pairs = warm_pairs(&hand, jets);
    bench_set(c, "flat_reverse/quadrotor/hand_written", &hand, &pairs);
    bench_set(c, "flat_reverse/quadrotor/numeric", &numeric, &pairs);
}

criterion_group!(benches, three_tank, quadrotor);
criterion_main!(benches);
