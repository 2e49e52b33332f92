//! Fault profiles as the sensor and actuator chains apply them, each against its definition:
//! step and ramp files written before profiles existed measure bit for bit as before; a drift
//! grows at `rate_per_s` up to its cap; a stuck-at channel repeats its last pre-onset output
//! exactly; an intermittent fault is on for `duty` of the time, at the full amplitude, in a
//! pattern fixed by its `pattern_seed`; and no fault changes a single noise sample.

use flatbed_physics::{ActuatorChain, FaultKind, FaultProfile, FaultShape, SensorChain};
use nalgebra::SVector;

const DT_S: f64 = 0.01;
const SIGMA: [f64; 3] = [1e-3, 2e-3, 5e-4];

/// A smooth true state of three channels.
fn truth(t: f64) -> SVector<f64, 3> {
    SVector::<f64, 3>::new(
        0.3 + 0.01 * t.sin(),
        0.2 + 0.02 * (0.3 * t).cos(),
        0.1 + 1e-3 * t,
    )
}

/// A command that swings through the limits [0, 1] of channel 0 and stays inside on channel 1.
fn command(t: f64) -> SVector<f64, 2> {
    SVector::<f64, 2>::new(0.5 + 0.8 * (0.7 * t).sin(), 0.5 + 0.2 * (0.2 * t).cos())
}

/// Tick times t_k = k·DT_S.
fn times(ticks: usize) -> impl Iterator<Item = f64> {
    (0..ticks).map(|k| k as f64 * DT_S)
}

/// Measurements over `ticks` ticks, noise seed `seed`.
fn measure(faults: [Option<FaultProfile>; 3], seed: u64, ticks: usize) -> Vec<SVector<f64, 3>> {
    let mut s = SensorChain::new(SIGMA, seed, 0);
    s.faults = faults;
    times(ticks).map(|t| s.measure(&truth(t), t)).collect()
}

/// Applied actuator values over `ticks` ticks.
fn actuate(faults: [Option<FaultProfile>; 2], ticks: usize) -> Vec<SVector<f64, 2>> {
    let mut a = ActuatorChain::new([0.0; 2], [1.0; 2]);
    a.faults = faults;
    times(ticks).map(|t| a.apply(&command(t), t)).collect()
}

fn parse(table: &str) -> FaultProfile {
    #[derive(serde::Deserialize)]
    struct One {
        fault: FaultProfile,
    }
    toml::from_str::<One>(&format!("fault = {table}"))
        .unwrap_or_else(|e| panic!("{table}: {e}"))
        .fault
}

fn on_channel<const N: usize>(i: usize, p: FaultProfile) -> [Option<FaultProfile>; N] {
    let mut f = [None; N];
    f[i] = Some(p);
    f
}

/// The fault code before profiles existed: `FaultProfile { kind, amplitude, onset_s, ramp_s }`
/// with `size_at` and `apply`, copied verbatim.
fn old_apply(kind: FaultKind, amplitude: f64, onset_s: f64, ramp_s: f64, s: f64, t_s: f64) -> f64 {
    let f = if t_s < onset_s {
        0.0
    } else if ramp_s > 0.0 && t_s < onset_s + ramp_s {
        amplitude * (t_s - onset_s) / ramp_s
    } else {
        amplitude
    };
    match kind {
        FaultKind::Additive => s + f,
        FaultKind::Multiplicative => (1.0 + f) * s,
    }
}

#[test]
fn old_step_and_ramp_files_measure_and_actuate_bit_for_bit_as_before() {
    let ticks = 1000;
    let reference = measure([None; 3], 42, ticks);
    let commands: Vec<_> = times(ticks).map(command).collect();
    let saturated: Vec<_> = actuate([None; 2], ticks);
    let cases = [
        ("additive", FaultKind::Additive, 0.08, 2.5, None),
        (
            "multiplicative",
            FaultKind::Multiplicative,
            -0.2,
            2.5,
            Some(0.0),
        ),
        ("additive", FaultKind::Additive, 0.08, 2.5, Some(3.3)),
        (
            "multiplicative",
            FaultKind::Multiplicative,
            -0.2,
            1.0,
            Some(4.0),
        ),
    ];
    for (kind_name, kind, amplitude, onset_s, ramp_s) in cases {
        let ramp_key = ramp_s.map_or(String::new(), |r| format!(", ramp_s = {r:?}"));
        let table = format!(
            "{{ kind = \"{kind_name}\", amplitude = {amplitude:?}, onset_s = {onset_s:?}{ramp_key} }}"
        );
        let p = parse(&table);
        let ramp_s = ramp_s.unwrap_or(0.0);
        let sensed = measure(on_channel(1, p), 42, ticks);
        let applied = actuate(on_channel(0, p), ticks);
        let mut changed = 0;
        for (k, t) in times(ticks).enumerate() {
            for i in 0..3 {
                let old = if i == 1 {
                    old_apply(kind, amplitude, onset_s, ramp_s, reference[k][i], t)
                } else {
                    reference[k][i]
                };
                assert_eq!(
                    sensed[k][i].to_bits(),
                    old.to_bits(),
                    "{table} sensor {i} at {t}"
                );
            }
            let old = old_apply(kind, amplitude, onset_s, ramp_s, saturated[k][0], t);
            assert_eq!(
                applied[k][0].to_bits(),
                old.to_bits(),
                "{table} actuator at {t}"
            );
            assert_eq!(applied[k][1].to_bits(), saturated[k][1].to_bits());
            changed += usize::from(sensed[k][1] != reference[k][1]);
        }
        // The comparison covers the fault itself, not only the fault-free start.
        assert!(changed > ticks / 2, "{table}: {changed} faulty ticks");
    }
    // The actuator comparison covers saturated commands too.
    assert!(commands.iter().zip(&saturated).any(|(u, s)| u[0] != s[0]));
}

#[test]
fn a_drift_grows_at_its_rate_until_its_cap_on_sensors_and_actuators() {
    let (onset_s, rate, cap) = (2.0, 4e-3, 0.02);
    let ticks = 1500; // the cap is reached at onset + cap/rate = 7 s, before the last tick
    let p = FaultProfile {
        onset_s,
        shape: FaultShape::Drift {
            kind: FaultKind::Additive,
            rate_per_s: rate,
            cap: Some(cap),
        },
    };
    let reference = measure([None; 3], 5, ticks);
    let sensed = measure(on_channel(2, p), 5, ticks);
    let deviation: Vec<f64> = sensed
        .iter()
        .zip(&reference)
        .map(|(s, r)| s[2] - r[2])
        .collect();
    let ts: Vec<f64> = times(ticks).collect();
    for (k, &t) in ts.iter().enumerate() {
        let expected = if t < onset_s {
            0.0
        } else {
            (rate * (t - onset_s)).min(cap)
        };
        assert!(
            (deviation[k] - expected).abs() < 1e-15,
            "t = {t}: {}",
            deviation[k]
        );
    }
    // The slope between ticks is the rate while drifting and zero once capped.
    for k in 1..ticks {
        let slope = (deviation[k] - deviation[k - 1]) / (ts[k] - ts[k - 1]);
        if ts[k - 1] >= onset_s && ts[k] <= onset_s + cap / rate {
            assert!((slope - rate).abs() < 1e-9, "t = {}: slope {slope}", ts[k]);
        } else if ts[k - 1] > onset_s + cap / rate {
            assert!(slope.abs() < 1e-9, "t = {}: slope {slope}", ts[k]);
        }
    }

    // A multiplicative loss drifting on an actuator: applied = (1 + f)·saturated command.
    let loss = FaultProfile {
        onset_s,
        shape: FaultShape::Drift {
            kind: FaultKind::Multiplicative,
            rate_per_s: -0.1,
            cap: Some(-0.5),
        },
    };
    loss.validate().expect("a valid drift");
    let saturated = actuate([None; 2], ticks);
    let applied = actuate(on_channel(1, loss), ticks);
    for (k, &t) in ts.iter().enumerate() {
        let f = if t < onset_s {
            0.0
        } else {
            (-0.1 * (t - onset_s)).max(-0.5)
        };
        let gain = applied[k][1] / saturated[k][1];
        assert!((gain - (1.0 + f)).abs() < 1e-12, "t = {t}: gain {gain}");
        assert_eq!(applied[k][0], saturated[k][0]);
    }
}

#[test]
fn a_stuck_sensor_repeats_its_last_pre_onset_reading_while_noise_goes_on() {
    let ticks = 600;
    let onset_s = 2.5;
    let stuck = FaultProfile {
        onset_s,
        shape: FaultShape::StuckAt,
    };
    let reference = measure([None; 3], 9, ticks);
    let mut chain = SensorChain::new(SIGMA, 9, 0);
    chain.faults[1] = Some(stuck);
    let last_before = times(ticks).filter(|&t| t < onset_s).count() - 1;
    for (k, t) in times(ticks).enumerate() {
        let y = chain.measure(&truth(t), t);
        // Noise on the other channels is drawn as without the fault, sample for sample.
        assert_eq!(y[0].to_bits(), reference[k][0].to_bits());
        assert_eq!(y[2].to_bits(), reference[k][2].to_bits());
        let expected = if t < onset_s {
            reference[k][1]
        } else {
            reference[last_before][1]
        };
        assert_eq!(y[1].to_bits(), expected.to_bits(), "t = {t}");
        // The fault truth: the held reading minus what the sensor would have read.
        assert_eq!(chain.fault_effect()[1], expected - reference[k][1]);
    }

    // Stuck from the first tick: the first reading is held.
    let from_start = measure(
        on_channel(
            1,
            FaultProfile {
                onset_s: 0.0,
                ..stuck
            },
        ),
        9,
        ticks,
    );
    assert!(
        from_start
            .iter()
            .all(|y| y[1].to_bits() == reference[0][1].to_bits())
    );
}

#[test]
fn a_stuck_actuator_holds_the_value_it_last_applied() {
    let ticks = 2000;
    let saturated = actuate([None; 2], ticks);
    let ts: Vec<f64> = times(ticks).collect();
    // One onset while channel 0 is saturated at its upper limit, one while it is inside.
    let at_limit = (0..ticks).find(|&k| ts[k] > 1.0 && saturated[k][0] == 1.0);
    let inside = (0..ticks).find(|&k| ts[k] > 8.0 && saturated[k][0] < 0.9);
    for onset_k in [at_limit, inside].map(|k| k.expect("the command crosses both regions")) {
        let onset_s = ts[onset_k];
        let p = FaultProfile {
            onset_s,
            shape: FaultShape::StuckAt,
        };
        let applied = actuate(on_channel(0, p), ticks);
        for (k, &t) in ts.iter().enumerate() {
            let expected = if t < onset_s {
                saturated[k][0]
            } else {
                saturated[onset_k - 1][0]
            };
            assert_eq!(
                applied[k][0].to_bits(),
                expected.to_bits(),
                "onset {onset_s}, t = {t}"
            );
            assert_eq!(applied[k][1], saturated[k][1]);
        }
    }
}

fn intermittent(kind: FaultKind, amplitude: f64, pattern_seed: u64) -> FaultProfile {
    FaultProfile {
        onset_s: 1.0,
        shape: FaultShape::Intermittent {
            kind,
            amplitude,
            period_s: 2.0,
            duty: 0.3,
            pattern_seed,
        },
    }
}

#[test]
fn an_intermittent_fault_is_on_for_its_duty_at_full_amplitude() {
    // Sampled at DT_S, each period's pulse is duty·T/DT_S samples ± 1, so over whole periods the
    // fraction of samples on is within DT_S/T of the duty.
    let (period_s, duty, periods) = (2.0, 0.3, 1000);
    let ticks = (1.0 / DT_S) as usize + periods * (period_s / DT_S) as usize;
    let p = intermittent(FaultKind::Additive, 0.05, 3);
    let reference = measure([None; 3], 1, ticks);
    let mut chain = SensorChain::new(SIGMA, 1, 0);
    chain.faults[0] = Some(p);
    let mut on = 0usize;
    let mut after_onset = 0usize;
    for (k, t) in times(ticks).enumerate() {
        let y = chain.measure(&truth(t), t);
        let r = reference[k];
        let expected = if p.active_at(t) { r[0] + 0.05 } else { r[0] };
        assert_eq!(y[0].to_bits(), expected.to_bits(), "t = {t}");
        assert_eq!(
            (y[1].to_bits(), y[2].to_bits()),
            (r[1].to_bits(), r[2].to_bits())
        );
        // The fault truth from a copy of the profile is what the chain injected.
        assert_eq!(Some(chain.fault_effect()[0]), p.value_at(t).size());
        if t >= 1.0 {
            after_onset += 1;
            on += usize::from(p.active_at(t));
        }
    }
    let measured = on as f64 / after_onset as f64;
    assert!(
        (measured - duty).abs() <= DT_S / period_s,
        "duty {measured}"
    );

    // On an actuator, multiplicative: the same pattern, as a gain.
    let loss = intermittent(FaultKind::Multiplicative, -0.4, 3);
    let saturated = actuate([None; 2], ticks);
    let applied = actuate(on_channel(1, loss), ticks);
    let mut on = 0usize;
    for (k, t) in times(ticks).enumerate() {
        let expected = if loss.active_at(t) {
            0.6 * saturated[k][1]
        } else {
            saturated[k][1]
        };
        assert_eq!(applied[k][1].to_bits(), expected.to_bits(), "t = {t}");
        on += usize::from(loss.active_at(t));
    }
    assert!((on as f64 / after_onset as f64 - duty).abs() <= DT_S / period_s);
}

#[test]
fn an_intermittent_pattern_is_fixed_by_its_seed_not_by_the_noise() {
    let ticks = 20_000;
    let pattern = |seed: u64| -> Vec<bool> {
        let p = intermittent(FaultKind::Additive, 0.05, seed);
        times(ticks).map(|t| p.active_at(t)).collect()
    };
    // Same seeds, same bits.
    let a = measure(
        on_channel(0, intermittent(FaultKind::Additive, 0.05, 3)),
        1,
        ticks,
    );
    let b = measure(
        on_channel(0, intermittent(FaultKind::Additive, 0.05, 3)),
        1,
        ticks,
    );
    assert!(
        a.iter()
            .zip(&b)
            .all(|(x, y)| x.map(f64::to_bits) == y.map(f64::to_bits))
    );
    // Another noise seed: other noise, the same on/off pattern.
    let reference = measure([None; 3], 2, ticks);
    let c = measure(
        on_channel(0, intermittent(FaultKind::Additive, 0.05, 3)),
        2,
        ticks,
    );
    let seen: Vec<bool> = c
        .iter()
        .zip(&reference)
        .map(|(y, r)| y[0] != r[0])
        .collect();
    assert_eq!(seen, pattern(3));
    assert!(a.iter().zip(&c).any(|(x, y)| x[1] != y[1]));
    // Another pattern seed: pulses elsewhere in most periods.
    let (p3, p4) = (pattern(3), pattern(4));
    let differ = p3.iter().zip(&p4).filter(|(x, y)| x != y).count();
    assert!(differ > ticks / 10, "{differ} of {ticks} ticks differ");
}

#[test]
fn no_profile_changes_the_noise_on_other_channels() {
    let ticks = 3000;
    let reference = measure([None; 3], 77, ticks);
    let profiles = [
        parse(r#"{ kind = "additive", amplitude = 0.08, onset_s = 5 }"#),
        parse(r#"{ kind = "multiplicative", amplitude = -0.2, onset_s = 5, ramp_s = 10 }"#),
        parse(r#"{ kind = "additive", onset_s = 5, profile = "drift", rate_per_s = 1e-3 }"#),
        parse(r#"{ onset_s = 5, profile = "stuck-at" }"#),
        parse(
            r#"{ kind = "additive", amplitude = 0.08, onset_s = 5, profile = "intermittent", period_s = 3, duty = 0.5 }"#,
        ),
    ];
    for p in profiles {
        let y = measure(on_channel(1, p), 77, ticks);
        for (a, r) in y.iter().zip(&reference) {
            assert_eq!(
                (a[0].to_bits(), a[2].to_bits()),
                (r[0].to_bits(), r[2].to_bits()),
                "{p:?}"
            );
        }
        // Before the onset the faulty channel itself reads as the healthy one.
        for (k, t) in times(ticks).enumerate().take_while(|&(_, t)| t < 5.0) {
            assert_eq!(y[k][1].to_bits(), reference[k][1].to_bits(), "{p:?} at {t}");
        }
        assert!(
            y.iter().zip(&reference).any(|(a, r)| a[1] != r[1]),
            "{p:?} never acts"
        );
    }
}
