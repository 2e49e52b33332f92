//! The delay/noise trade-off of the derivative estimator (low-pass + high-gain observer) for the
//! two systems' tunings: for several cut-offs ωc, the delay m/ωc and the standard deviation of
//! each derivative estimate caused by white measurement noise.
//!
//! Run: `cargo run --release -p flatbed-ftc --example estimator_tradeoff`

use flatbed_ftc::{DerivativeEstimator, EstimatorTuning};

fn main() -> Result<(), flatbed_ftc::DesignError> {
    println!(
        "three-tank: level noise σ = 0.5 mm, dt = 0.1 s, ε = 2 s, 2nd-order low-pass, derivatives 0..2"
    );
    println!(
        "{:>10} {:>9} {:>12} {:>14} {:>14}",
        "ωc rad/s", "delay s", "σ(x) m", "σ(ẋ) m/s", "σ(ẍ) m/s²"
    );
    for wc in [0.05, 0.1, 0.2, 0.5] {
        let e = DerivativeEstimator::<3, 5>::new(
            EstimatorTuning {
                cutoff_rad_s: wc,
                epsilon_s: 2.0,
            },
            0.1,
        )?;
        let g = e.noise_gain().map(|v| v * 5e-4);
        println!(
            "{wc:>10} {:>9.1} {:>12.2e} {:>14.2e} {:>14.2e}",
            e.delay_s(),
            g[0],
            g[1],
            g[2]
        );
    }
    println!(
        "\nquadrotor: position noise σ = 2 mm, dt = 0.01 s, ε = 0.02 s, 4th-order low-pass, derivatives 0..4"
    );
    println!(
        "{:>10} {:>9} {:>11} {:>11} {:>11} {:>11} {:>11}",
        "ωc rad/s", "delay s", "σ(x)", "σ(ẋ)", "σ(ẍ)", "σ(x⁽³⁾)", "σ(x⁽⁴⁾)"
    );
    for wc in [5.0, 10.0, 20.0, 40.0] {
        let e = DerivativeEstimator::<5, 9>::new(
            EstimatorTuning {
                cutoff_rad_s: wc,
                epsilon_s: 0.02,
            },
            0.01,
        )?;
        let g = e.noise_gain().map(|v| v * 2e-3);
        println!(
            "{wc:>10} {:>9.2} {:>11.2e} {:>11.2e} {:>11.2e} {:>11.2e} {:>11.2e}",
            e.delay_s(),
            g[0],
            g[1],
            g[2],
            g[3],
            g[4]
        );
    }
    Ok(())
}
