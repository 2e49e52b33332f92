//! Invariant: the numeric flatness test finds the flat outputs the thesis derives by hand, and
//! rejects candidates that leave a state free (a zero dynamics, or a coordinate no equation
//! reads).
//!
//! A state that f does not read (a position: the models are translation invariant) can only be
//! recovered from the jet of z if z reads it; so among state subsets the only candidates are
//! those containing every such state, which pins down the expected tables below.

use flatbed_ftc::analysis::{
    FlatnessSettings, Outputs, Region, Sample, StateSubset, candidate_table, check_points,
    test_flatness,
};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use flatbed_ftc::models::three_tank::{ThreeTank, ThreeTankParams};
use flatbed_ftc::{AnalysisError, Model, Scalar};

/// The kinematic car (thesis eq. 1.10): ẋ = v cos θ, ẏ = v sin θ, θ̇ = (v/l) tan φ.
struct Car {
    /// Wheelbase l, m.
    wheelbase_m: f64,
}

impl Model<3, 2> for Car {
    fn state_names(&self) -> [&'static str; 3] {
        ["x", "y", "theta"]
    }
    fn input_names(&self) -> [&'static str; 2] {
        ["v", "phi"]
    }
    fn state_units(&self) -> [&'static str; 3] {
        ["m", "m", "rad"]
    }
    fn input_units(&self) -> [&'static str; 2] {
        ["m/s", "rad"]
    }
    fn f<T: Scalar>(&self, x: &[T; 3], u: &[T; 2]) -> [T; 3] {
        let (v, phi) = (u[0], u[1]);
        [
            v * x[2].cos(),
            v * x[2].sin(),
            v * phi.tan() / self.wheelbase_m,
        ]
    }
}

/// z = (y − x·tan θ, θ) (thesis eq. 2.30).
struct CarSkewed;

impl Outputs<3, 2> for CarSkewed {
    fn label(&self, _: &[&'static str; 3]) -> String {
        "(y - x tan theta, theta)".into()
    }
    fn h<T: Scalar>(&self, x: &[T; 3]) -> [T; 2] {
        [x[1] - x[0] * x[2].tan(), x[2]]
    }
}

fn car_region() -> Region<3, 2> {
    Region {
        x_min: [-10.0, -10.0, -1.2],
        x_max: [10.0, 10.0, 1.2],
        u_min: [0.5, -0.6],
        u_max: [5.0, 0.6],
        u_rate_max: [1.0, 1.0],
    }
}

/// The planar ducted fan (PVTOL form): m ẍ = F₁ cos θ − F₂ sin θ, m ÿ = F₁ sin θ + F₂ cos θ − m g,
/// J θ̈ = r F₁; states (x, y, θ, ẋ, ẏ, θ̇), inputs (F₁, F₂) in N.
struct DuctedFan {
    mass_kg: f64,
    inertia_kg_m2: f64,
    arm_m: f64,
    g_m_s2: f64,
}

const FAN: DuctedFan = DuctedFan {
    mass_kg: 1.5,
    inertia_kg_m2: 0.05,
    arm_m: 0.25,
    g_m_s2: 9.81,
};

impl DuctedFan {
    /// ε = J/(m r), m.
    fn epsilon_m(&self) -> f64 {
        self.inertia_kg_m2 / (self.mass_kg * self.arm_m)
    }
}

impl Model<6, 2> for DuctedFan {
    fn state_names(&self) -> [&'static str; 6] {
        ["x", "y", "theta", "vx", "vy", "dtheta"]
    }
    fn input_names(&self) -> [&'static str; 2] {
        ["F1", "F2"]
    }
    fn state_units(&self) -> [&'static str; 6] {
        ["m", "m", "rad", "m/s", "m/s", "rad/s"]
    }
    fn input_units(&self) -> [&'static str; 2] {
        ["N", "N"]
    }
    fn f<T: Scalar>(&self, x: &[T; 6], u: &[T; 2]) -> [T; 6] {
        let (s, c) = (x[2].sin(), x[2].cos());
        let m = self.mass_kg;
        [
            x[3],
            x[4],
            x[5],
            (u[0] * c - u[1] * s) / m,
            (u[0] * s + u[1] * c) / m - self.g_m_s2,
            u[0] * (self.arm_m / self.inertia_kg_m2),
        ]
    }
}

/// z = (x − ε sin θ, y + σ·ε cos θ) with σ = +1 (flat for this model's sign convention) or
/// σ = −1 (the sign printed in thesis eq. 1.6, which belongs to its own convention).
struct FanOutputs {
    epsilon_m: f64,
    sign: f64,
}

impl Outputs<6, 2> for FanOutputs {
    fn label(&self, _: &[&'static str; 6]) -> String {
        let s = if self.sign > 0.0 { '+' } else { '-' };
        format!("(x - eps sin theta, y {s} eps cos theta)")
    }
    fn h<T: Scalar>(&self, x: &[T; 6]) -> [T; 2] {
        [
            x[0] - x[2].sin() * self.epsilon_m,
            x[1] + x[2].cos() * (self.sign * self.epsilon_m),
        ]
    }
}

fn fan_region() -> Region<6, 2> {
    Region {
        x_min: [-5.0, -5.0, -0.5, -1.0, -1.0, -1.0],
        x_max: [5.0, 5.0, 0.5, 1.0, 1.0, 1.0],
        u_min: [-3.0, 10.0],
        u_max: [3.0, 20.0],
        u_rate_max: [1.0, 1.0],
    }
}

/// Levels ordered x1 > x3 > x2 > 0 everywhere in the box: one regime of the signed roots.
fn tank_region() -> Region<3, 2> {
    Region {
        x_min: [0.40, 0.05, 0.25],
        x_max: [0.55, 0.20, 0.38],
        u_min: [1e-5, 1e-5],
        u_max: [1e-4, 1e-4],
        u_rate_max: [1e-6, 1e-6],
    }
}

fn quad_region() -> Region<12, 4> {
    Region {
        x_min: [
            -5.0, -5.0, 1.0, -2.0, -2.0, -2.0, -3.0, -0.5, -0.5, -1.0, -1.0, -1.0,
        ],
        x_max: [5.0, 5.0, 10.0, 2.0, 2.0, 2.0, 3.0, 0.5, 0.5, 1.0, 1.0, 1.0],
        u_min: [2.0, -2.0, -2.0, -2.0],
        u_max: [10.0, 2.0, 2.0, 2.0],
        u_rate_max: [1.0, 1.0, 1.0, 1.0],
    }
}

#[test]
fn three_tank_finds_alpha_and_beta_and_rejects_x1_x2() {
    let model = ThreeTank(ThreeTankParams::default());
    let table =
        candidate_table(&model, &tank_region(), &FlatnessSettings::default(), &[]).expect("table");
    println!("{table}");
    let flat: Vec<&str> = table.flat().map(|r| r.label.as_str()).collect();
    assert_eq!(flat, ["(x1, x3)", "(x2, x3)"]);
    for label in ["(x1, x3)", "(x2, x3)"] {
        let r = table.row(label).expect("row");
        // x2 (resp. x1) needs ż3; the pump flows need z̈: order 2.
        assert_eq!(r.order, Some(2), "{label}");
        assert_eq!(r.fraction(), 1.0, "{label}");
        assert!(
            r.decisive().expect("checked").worst_selection_gap < 1e-8,
            "{label}: {r}"
        );
    }
    // (x1, x2): tank 3 is a zero dynamics, S·ẋ3 = Q13(x1 − x3) − Q32(x3 − x2), driven by the
    // outputs; every derivative of z brings a new input derivative, x3 is never determined.
    let r = table.row("(x1, x2)").expect("row");
    assert!(!r.is_flat());
    assert!(r.orders.iter().all(|o| o.holding == 0), "{r:?}");
}

#[test]
fn three_tank_alpha_is_singular_at_equal_levels() {
    let model = ThreeTank(ThreeTankParams::default());
    let alpha = StateSubset::<3, 2>::new([0, 2]).expect("valid");
    // x1 = x3: the derivative of √|x1 − x3| is unbounded (no verdict, counted as failing);
    // x3 = x2: ∂Q32/∂x2 is unbounded too.
    let points = [
        Sample::at_rest([0.4, 0.1, 0.4], [5e-5, 5e-5]),
        Sample::at_rest([0.5, 0.3, 0.3], [5e-5, 5e-5]),
        Sample::at_rest([0.5, 0.1, 0.3], [5e-5, 5e-5]),
    ];
    let c = check_points(&model, &alpha, 2, &points, 1e-10).expect("check");
    assert_eq!(c.holding, 1, "{c:?}");
    assert_eq!(c.failing.len(), 2);
    assert!(c.failing.iter().all(|p| p.check.is_none()));
}

#[test]
fn quadrotor_search_finds_only_position_and_yaw() {
    let model = Quadrotor(QuadrotorParams::default());
    let settings = FlatnessSettings {
        max_order: 4,
        samples: 4,
        ..FlatnessSettings::default()
    };
    let start = std::time::Instant::now();
    let table = candidate_table(&model, &quad_region(), &settings, &[]).expect("table");
    println!(
        "quadrotor: {} candidates in {:?}",
        table.rows.len(),
        start.elapsed()
    );
    assert_eq!(table.rows.len(), 495);
    let flat: Vec<&str> = table.flat().map(|r| r.label.as_str()).collect();
    assert_eq!(flat, ["(x, y, z, psi)"]);
    let r = table.row("(x, y, z, psi)").expect("row");
    // θ, φ from the accelerations, their rates from the jerk, u3 = θ̈ and u4 = φ̈ from the snap.
    assert_eq!(r.order, Some(4));
    assert_eq!(r.fraction(), 1.0);
    // A rejected one: pitch instead of yaw leaves ψ free (no equation reads ψ).
    assert!(!table.row("(x, y, z, theta)").expect("row").is_flat());
}

#[test]
fn quadrotor_is_singular_at_zero_thrust() {
    let model = Quadrotor(QuadrotorParams::default());
    let z = StateSubset::<12, 4>::new([idx::X, idx::Y, idx::Z, idx::PSI]).expect("valid");
    let mut x = [0.0; 12];
    x[idx::Z] = 5.0;
    let hover = Sample::at_rest(x, [0.52 * 9.81, 0.0, 0.0, 0.0]);
    let free_fall = Sample::at_rest(x, [0.0; 4]);
    for order in 4..=6 {
        let c = check_points(
            &model,
            &z,
            order,
            &[hover.clone(), free_fall.clone()],
            1e-10,
        )
        .expect("check");
        assert_eq!(c.holding, 1, "order {order}");
        assert_eq!(c.failing[0].sample, free_fall, "order {order}");
    }
}

#[test]
fn car_confirms_position_and_the_skewed_output_and_rejects_x_theta() {
    let car = Car { wheelbase_m: 2.5 };
    let table = candidate_table(
        &car,
        &car_region(),
        &FlatnessSettings::default(),
        &[&CarSkewed],
    )
    .expect("table");
    println!("{table}");
    let flat: Vec<&str> = table.flat().map(|r| r.label.as_str()).collect();
    assert_eq!(flat, ["(x, y)", "(y - x tan theta, theta)"]);
    for label in ["(x, y)", "(y - x tan theta, theta)"] {
        assert_eq!(table.row(label).expect("row").order, Some(2), "{label}");
    }
    // (x, θ): f does not read y, nor does h, so the jets are the same for every y: y is free.
    let r = table.row("(x, theta)").expect("row");
    assert!(!r.is_flat() && r.orders.iter().all(|o| o.holding == 0));
}

#[test]
fn car_outputs_are_singular_at_rest_and_when_driving_straight() {
    let car = Car { wheelbase_m: 2.5 };
    let xy = StateSubset::<3, 2>::new([0, 1]).expect("valid");
    let moving = Sample::at_rest([1.0, 2.0, 0.3], [2.0, 0.1]);
    let parked = Sample::at_rest([1.0, 2.0, 0.3], [0.0, 0.1]);
    let c = check_points(&car, &xy, 2, &[moving.clone(), parked.clone()], 1e-10).expect("check");
    assert_eq!(c.holding, 1);
    assert_eq!(c.failing[0].sample, parked);
    // At v = 0 but accelerating, θ is the direction of z̈ and φ shows at order 4: the singular
    // set lives in jet space.
    let starting = Sample {
        u_derivatives: vec![[0.5, 0.0]; 3],
        ..parked.clone()
    };
    let early = check_points(&car, &xy, 2, std::slice::from_ref(&starting), 1e-10).expect("check");
    assert_eq!(early.failing.len(), 1);
    assert_eq!(
        check_points(&car, &xy, 4, &[starting], 1e-10)
            .expect("check")
            .holding,
        1
    );
    // (y − x tan θ, θ) needs θ̇ ≠ 0: x = −ż₁·cos²θ/θ̇. Straight driving (φ = 0) is singular.
    let straight = Sample::at_rest([1.0, 2.0, 0.3], [2.0, 0.0]);
    let c = check_points(&car, &CarSkewed, 2, &[moving, straight], 1e-10).expect("check");
    assert_eq!(c.holding, 1);
    assert_eq!(c.failing.len(), 1);
}

#[test]
fn ducted_fan_flat_output_is_the_centre_of_oscillation() {
    let flat = FanOutputs {
        epsilon_m: FAN.epsilon_m(),
        sign: 1.0,
    };
    let printed_sign = FanOutputs {
        epsilon_m: FAN.epsilon_m(),
        sign: -1.0,
    };
    let table = candidate_table(
        &FAN,
        &fan_region(),
        &FlatnessSettings::default(),
        &[&flat, &printed_sign],
    )
    .expect("table");
    println!("{table}");
    let flat_rows: Vec<&str> = table.flat().map(|r| r.label.as_str()).collect();
    assert_eq!(flat_rows, ["(x - eps sin theta, y + eps cos theta)"]);
    // θ from the direction of (z̈₁, z̈₂ + g), θ̇ from z⃛, F₁ = J θ̈/r from z⁽⁴⁾.
    assert_eq!(table.flat().next().expect("flat").order, Some(4));
    // (x, y): θ obeys J θ̈ = r·(m ẍ cos θ + m (ÿ + g) sin θ), a zero dynamics.
    assert!(!table.row("(x, y)").expect("row").is_flat());
    assert!(
        !table
            .row("(x - eps sin theta, y - eps cos theta)")
            .expect("row")
            .is_flat()
    );
}

#[test]
fn output_count_must_equal_the_input_count() {
    let car = Car { wheelbase_m: 2.5 };
    let all = StateSubset::<3, 3>::new([0, 1, 2]).expect("valid");
    let e = test_flatness(&car, &all, &car_region(), &FlatnessSettings::default());
    assert_eq!(
        e,
        Err(AnalysisError::OutputCount {
            outputs: 3,
            inputs: 2
        })
    );
    let bad = FlatnessSettings {
        max_order: 9,
        ..FlatnessSettings::default()
    };
    let xy = StateSubset::<3, 2>::new([0, 1]).expect("valid");
    assert!(matches!(
        test_flatness(&car, &xy, &car_region(), &bad),
        Err(AnalysisError::Order { order: 9, .. })
    ));
}
