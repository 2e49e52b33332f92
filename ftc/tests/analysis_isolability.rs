//! Invariant: the structural (MSO) analysis and the flat-output signature tables agree on what
//! the three-tank can isolate: with three level sensors and both pump flows measured every one
//! of the five faults is isolable by the MSO sets and by the case-B table (z_α and z_β), while
//! case A (z_α only) leaves Fx1|Fx3 ambiguous (thesis Table 3.4). The MSO algorithm finds exactly
//! the sets a brute-force enumeration finds.

use flatbed_ftc::analysis::{IsolabilityReport, Region, StructuralModel};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams};
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTank, ThreeTankParams};
use flatbed_ftc::{
    FaultHypothesis, FaultSite, FlatOutputSet, FlatSet, Jet, Measured, Polynomial, ResidualSpec,
    SignatureTable,
};
use std::collections::BTreeSet;

fn tank_region() -> Region<3, 2> {
    Region {
        x_min: [0.40, 0.05, 0.25],
        x_max: [0.55, 0.20, 0.38],
        u_min: [1e-5, 1e-5],
        u_max: [1e-4, 1e-4],
        u_rate_max: [1e-6, 1e-6],
    }
}

/// The residuals of the thesis' eq. 3.44 (case A) and 3.45 (case B).
fn residuals(case_b: bool) -> Vec<ResidualSpec> {
    let mut v = vec![
        ResidualSpec::new("r1x_alpha", 0, Measured::State(1)),
        ResidualSpec::new("r1u_alpha", 0, Measured::Input(0)),
        ResidualSpec::new("r2u_alpha", 0, Measured::Input(1)),
    ];
    if case_b {
        v.extend([
            ResidualSpec::new("r1x_beta", 1, Measured::State(0)),
            ResidualSpec::new("r1u_beta", 1, Measured::Input(0)),
            ResidualSpec::new("r2u_beta", 1, Measured::Input(1)),
        ]);
    }
    v
}

fn faults() -> Vec<FaultHypothesis> {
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

/// The structural signature table of a case, probed along the scenario's reference: α's jets
/// from the reference polynomials, β's from α's flat estimate of x2 (derivatives by central
/// differences of α's map in time).
fn flat_table(case_b: bool) -> SignatureTable {
    let p = ThreeTankParams::default();
    let alpha = AlphaSet(p);
    let beta = BetaSet(p);
    let polys = [(0.35, 0.45), (0.30, 0.40)]
        .map(|(a, b)| Polynomial::rest_to_rest(20.0, 200.0, a, b, 5).expect("polynomial"));
    let jet = |t: f64| Jet::<2, 3>::from_fn(|r, c| polys[r].eval(t, c));
    let x2 = |t: f64| alpha.reverse(&jet(t)).expect("feasible").x[1];
    let (mut jets_a, mut jets_b) = (Vec::new(), Vec::new());
    for i in 0..=10 {
        let t = 20.0 + 200.0 * (0.05 + 0.09 * i as f64);
        let ja = jet(t);
        let h = 1e-2;
        let (xm, x0, xp) = (x2(t - h), x2(t), x2(t + h));
        jets_b.push(Jet::<2, 3>::from_row_slice(&[
            x0,
            (xp - xm) / (2.0 * h),
            (xp - 2.0 * x0 + xm) / (h * h),
            ja[(1, 0)],
            ja[(1, 1)],
            ja[(1, 2)],
        ]));
        jets_a.push(ja);
    }
    SignatureTable::structural(
        &[&alpha as &dyn FlatSet<3, 2, 3>, &beta],
        &residuals(case_b),
        &faults(),
        &[jets_a, jets_b],
    )
    .expect("table")
}

fn tank_structure() -> StructuralModel {
    StructuralModel::from_model(
        &ThreeTank(ThreeTankParams::default()),
        &tank_region(),
        8,
        1,
        &[0, 1, 2],
        &[0, 1],
    )
    .expect("structural model")
}

#[test]
fn case_a_leaves_fx1_fx3_ambiguous_and_case_b_isolates_everything() {
    let a = IsolabilityReport::of(&flat_table(false));
    let b = IsolabilityReport::of(&flat_table(true));
    println!("case A:\n{a}\ncase B:\n{b}");
    assert_eq!(a.ambiguities(), ["Fx1|Fx3"]);
    assert_eq!(a.isolable_faults(), ["Fx2", "Fu1", "Fu2"]);
    assert!(b.ambiguities().is_empty());
    assert_eq!(b.isolable_faults(), ["Fx1", "Fx2", "Fx3", "Fu1", "Fu2"]);
    let d = a.diff(&b);
    println!("adding z_β: {d}");
    assert_eq!(d.now_isolable, ["Fx1", "Fx3"]);
    assert!(d.no_longer_isolable.is_empty() && d.now_detectable.is_empty());
    assert_eq!(d.ambiguities_before, ["Fx1|Fx3"]);
    assert!(d.ambiguities_after.is_empty());
}

#[test]
fn mso_sets_isolate_all_five_three_tank_faults_as_case_b_does() {
    let m = tank_structure();
    let analysis = m.analyse();
    println!("{analysis}");
    assert!(analysis.report.isolable.iter().all(|&i| i), "{analysis}");
    // Also without exoneration: for every pair some MSO set sees one fault and not the other.
    assert!(
        analysis.strongly_isolable().iter().all(|&i| i),
        "{analysis}"
    );
    let case_b = IsolabilityReport::of(&flat_table(true));
    assert_eq!(analysis.report.isolable_faults(), case_b.isolable_faults());
    // 11 equations over 8 unknowns: redundancy 3.
    assert_eq!(m.redundancy(m.all()), 3);
}

/// MSO sets by brute force: every subset M with M = M⁺ and φ(M) = 1 (an MSO set is exactly a
/// PSO set of redundancy one).
fn brute_force_mso(m: &StructuralModel) -> BTreeSet<u64> {
    (1..=m.all())
        .filter(|&s| m.overdetermined(s) == s && m.redundancy(s) == 1)
        .collect()
}

/// MSO sets by the basic recursion (remove each equation in turn from the overdetermined part),
/// with a memo of visited sets: slower, but an independent way to the same answer.
fn basic_mso(m: &StructuralModel) -> BTreeSet<u64> {
    fn visit(m: &StructuralModel, s: u64, seen: &mut BTreeSet<u64>, out: &mut BTreeSet<u64>) {
        if !seen.insert(s) {
            return;
        }
        if m.redundancy(s) == 1 {
            out.insert(s);
            return;
        }
        let mut rest = s;
        while rest != 0 {
            let e = rest.trailing_zeros();
            rest &= rest - 1;
            visit(m, m.overdetermined(s & !(1u64 << e)), seen, out);
        }
    }
    let mut out = BTreeSet::new();
    visit(m, m.overdetermined(m.all()), &mut BTreeSet::new(), &mut out);
    out
}

#[test]
fn mso_algorithm_finds_the_brute_force_sets_once_each() {
    let m = tank_structure();
    let found = m.mso_sets();
    let unique: BTreeSet<u64> = found.iter().copied().collect();
    assert_eq!(unique.len(), found.len(), "an MSO set was found twice");
    assert_eq!(unique, brute_force_mso(&m));
    // With only two level sensors the redundancy drops and so do the MSO sets.
    let fewer = StructuralModel::from_model(
        &ThreeTank(ThreeTankParams::default()),
        &tank_region(),
        8,
        1,
        &[0, 2],
        &[0, 1],
    )
    .expect("model");
    let sets: BTreeSet<u64> = fewer.mso_sets().into_iter().collect();
    assert_eq!(sets, brute_force_mso(&fewer));
    assert!(sets.len() < unique.len());
}

#[test]
fn quadrotor_mso_sets_match_the_basic_recursion() {
    let region = Region {
        x_min: [
            -5.0, -5.0, 1.0, -2.0, -2.0, -2.0, -3.0, -0.5, -0.5, -1.0, -1.0, -1.0,
        ],
        x_max: [5.0, 5.0, 10.0, 2.0, 2.0, 2.0, 3.0, 0.5, 0.5, 1.0, 1.0, 1.0],
        u_min: [2.0, -2.0, -2.0, -2.0],
        u_max: [10.0, 2.0, 2.0, 2.0],
        u_rate_max: [1.0; 4],
    };
    // Positions and attitude measured (no velocity or rate sensors), all inputs known.
    let m = StructuralModel::from_model(
        &Quadrotor(QuadrotorParams::default()),
        &region,
        8,
        1,
        &[0, 1, 2, 6, 7, 8],
        &[0, 1, 2, 3],
    )
    .expect("model");
    let start = std::time::Instant::now();
    let found = m.mso_sets();
    println!(
        "quadrotor: {} MSO sets in {:?}",
        found.len(),
        start.elapsed()
    );
    let unique: BTreeSet<u64> = found.iter().copied().collect();
    assert_eq!(unique.len(), found.len());
    assert_eq!(unique, basic_mso(&m));
    let analysis = m.analyse();
    println!("{}", analysis.report);
}
