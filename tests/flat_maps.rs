//! The systems' flat maps over plain slices (`System::flat_maps`, what the Python package
//! hands to python-control): one per set in the system's order, at rest they give back their
//! flag (hover thrust equals weight on the quadrotor, the pumps balance the Torricelli outflows
//! on the three tanks), and wrong shapes are refused with the lengths named.

use flatbed::scenario::Scenario;
use flatbed::systems::{Registry, System, scenario_of};

fn maps_of(id: &str) -> (&'static dyn System, Scenario) {
    let system = Registry::builtin_ref().get(id).expect("built-in system");
    let sc = scenario_of(system).expect("built-in scenario");
    (system, sc)
}

/// A flag at rest: the values, every derivative zero.
fn at_rest(values: &[f64], len: usize) -> Vec<Vec<f64>> {
    values
        .iter()
        .map(|v| {
            let mut row = vec![0.0; len];
            row[0] = *v;
            row
        })
        .collect()
}

#[test]
fn every_system_has_one_map_per_set_in_its_order() {
    for system in Registry::builtin_ref().iter() {
        let sc = scenario_of(system).expect("scenario");
        let maps = system.flat_maps(&sc).expect("maps");
        let info = system.info();
        let names: Vec<&str> = maps.iter().map(|m| m.set()).collect();
        let expected: Vec<&str> = info.sets.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, expected, "{}", info.id);
        for m in &maps {
            assert_eq!(m.states(), info.states.len(), "{}", info.id);
            assert_eq!(m.inputs(), info.inputs.len(), "{}", info.id);
            assert_eq!(m.output_units().len(), m.inputs(), "{}", info.id);
        }
    }
}

#[test]
fn quadrotor_at_rest_hovers_on_its_weight() {
    let (system, sc) = maps_of("quadrotor");
    let maps = system.flat_maps(&sc).expect("maps");
    let m = &maps[0];
    let flag = at_rest(&[0.2, -0.3, 1.5, 0.1], m.flag_len());
    let (x, u) = m.reverse(&flag).expect("regular");
    let weight = 0.52 * 9.81; // quadrotor.model.mass_kg · g_m_s2 of the built-in scenario
    assert!(
        (u[0] - weight).abs() < 1e-12,
        "thrust {} N, weight {weight} N",
        u[0]
    );
    assert!(
        u[1..].iter().all(|t| t.abs() < 1e-12),
        "torques {:?}",
        &u[1..]
    );
    assert_eq!(&x[..3], &[0.2, -0.3, 1.5]);
    let back = m.forward(&x, &u, &[]).expect("forward");
    for (a, b) in back.iter().flatten().zip(flag.iter().flatten()) {
        assert!((a - b).abs() < 1e-12, "{back:?} against {flag:?}");
    }
}

#[test]
fn three_tank_levels_at_rest_are_held() {
    let (system, sc) = maps_of("three-tank");
    // Levels x1 > x3 > x2 (tank 3 between the others), so every pipe flows and both pumps
    // fill: α reads (x1, x3), β reads (x2, x3).
    for (m, levels) in system
        .flat_maps(&sc)
        .expect("maps")
        .iter()
        .zip([[0.5, 0.4], [0.3, 0.4]])
    {
        let flag = at_rest(&levels, m.flag_len());
        let (x, u) = m.reverse(&flag).expect("regular");
        assert!(u.iter().all(|q| *q > 0.0), "{}: pump flows {u:?}", m.set());
        let back = m.forward(&x, &u, &[]).expect("forward");
        for (a, b) in back.iter().flatten().zip(flag.iter().flatten()) {
            assert!(
                (a - b).abs() < 1e-12,
                "{}: {back:?} against {flag:?}",
                m.set()
            );
        }
    }
}

#[test]
fn wrong_shapes_are_refused_with_their_lengths() {
    let (system, sc) = maps_of("three-tank");
    let maps = system.flat_maps(&sc).expect("maps");
    let m = &maps[0];
    let e = m
        .forward(&[0.5, 0.4], &[1e-5, 1e-5], &[])
        .expect_err("a shape error");
    assert_eq!(e.to_string(), "the state x has 2 entries, the system has 3");
    let e = m.reverse(&[vec![0.5, 0.0]]).expect_err("a shape error");
    assert_eq!(
        e.to_string(),
        "the flag has 1 rows, the set has 2 flat outputs"
    );
    let e = m
        .reverse(&[vec![0.5, 0.0], vec![0.4, 0.0, 0.0]])
        .expect_err("a shape error");
    assert_eq!(
        e.to_string(),
        "row 0 of the flag has 2 entries, the set's flag has 3 (the output and 2 derivatives)"
    );
    let e = m
        .forward(
            &[0.5, 0.45, 0.4],
            &[1e-5, 1e-5],
            &[vec![0.0; 2], vec![0.0; 2]],
        )
        .expect_err("a shape error");
    assert!(e.to_string().contains("2 input derivatives given"), "{e}");
}
