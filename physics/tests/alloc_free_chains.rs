//! Invariant: measuring through a sensor chain and applying through an actuator chain perform no
//! heap allocation, whatever the fault profiles (step, ramp, drift, stuck-at, intermittent).

use flatbed_physics::{ActuatorChain, FaultKind, FaultProfile, FaultShape, SensorChain};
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

/// One fault of every profile, all with onset `onset_s`.
fn every_profile(onset_s: f64) -> [Option<FaultProfile>; 5] {
    let kind = FaultKind::Additive;
    [
        FaultShape::Step {
            kind,
            amplitude: 0.1,
        },
        FaultShape::Ramp {
            kind,
            amplitude: 0.1,
            ramp_s: 1.0,
        },
        FaultShape::Drift {
            kind,
            rate_per_s: 0.01,
            cap: None,
        },
        FaultShape::StuckAt,
        FaultShape::Intermittent {
            kind: FaultKind::Multiplicative,
            amplitude: -0.5,
            period_s: 0.7,
            duty: 0.4,
            pattern_seed: 1,
        },
    ]
    .map(|shape| Some(FaultProfile { onset_s, shape }))
}

#[test]
fn measuring_and_actuating_do_not_allocate() {
    let mut sensors = SensorChain::<5>::new([1e-3; 5], 3, 0);
    let mut actuators = ActuatorChain::<5>::new([-1.0; 5], [1.0; 5]);
    sensors.faults = every_profile(0.5);
    actuators.faults = every_profile(0.5);
    let x = SVector::<f64, 5>::from_fn(|i, _| 0.1 * i as f64 + 0.3);
    let mut effect_seen = [0.0_f64; 5];
    COUNTING.with(|c| c.set(true));
    for k in 0..5000 {
        let t = k as f64 * 1e-3;
        let y = sensors.measure(&x, t);
        let u = actuators.apply(&(0.5 * y), t);
        let effects = sensors.fault_effect().iter().zip(actuators.fault_effect());
        for (seen, (s, a)) in effect_seen.iter_mut().zip(effects) {
            *seen += s.abs() + a.abs();
        }
        std::hint::black_box(u);
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(ALLOCATIONS.load(Ordering::Relaxed), 0);
    // Every profile acted during the counted calls.
    assert!(effect_seen.iter().all(|&e| e > 0.0), "{effect_seen:?}");
}
