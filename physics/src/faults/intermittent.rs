//! The on/off pattern of an intermittent fault: one pulse of `duty`·T per period T, at a seeded
//! uniform offset; a pure function of time (see [`super::FaultShape::Intermittent`]).

/// SplitMix64's increment (the golden ratio · 2⁶⁴).
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// Whether the pattern is on `since_onset_s` seconds after the onset (off before it).
pub(super) fn is_on(since_onset_s: f64, period_s: f64, duty: f64, seed: u64) -> bool {
    if since_onset_s.is_nan() || since_onset_s < 0.0 {
        return false;
    }
    if duty >= 1.0 {
        return true;
    }
    let k = (since_onset_s / period_s).floor();
    // Rounding may put τ a hair below 0 at a period's start; it belongs to period k.
    let tau = (since_onset_s - k * period_s).max(0.0);
    // `as` saturates; periods past 2⁶⁴ are not reached by any simulation.
    let start = unit_uniform(seed, k as u64) * (1.0 - duty) * period_s;
    tau >= start && tau < start + duty * period_s
}

/// u_k in [0, 1): the (k + 1)-th output of SplitMix64 started at `seed`, top 53 bits.
fn unit_uniform(seed: u64, k: u64) -> f64 {
    let mut z = seed.wrapping_add(GOLDEN_GAMMA.wrapping_mul(k.wrapping_add(1)));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1_u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 as a sequential generator, the way it is usually written.
    struct SplitMix64(u64);
    impl SplitMix64 {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(GOLDEN_GAMMA);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
    }

    #[test]
    fn offsets_are_the_splitmix64_sequence_read_at_random() {
        for seed in [0, 7, u64::MAX] {
            let mut g = SplitMix64(seed);
            for k in 0..1000 {
                let u = unit_uniform(seed, k);
                assert_eq!(u, (g.next() >> 11) as f64 / (1_u64 << 53) as f64);
                assert!((0.0..1.0).contains(&u));
            }
        }
    }

    #[test]
    fn each_period_holds_one_pulse_of_duty_times_period() {
        // Sampled at dt, each pulse covers duty·T/dt samples up to one at either end.
        let (period_s, duty, dt): (f64, f64, f64) = (2.0, 0.3, 1e-3);
        let per_period = (period_s / dt).round() as usize;
        for k in 0..200 {
            let on: Vec<bool> = (0..per_period)
                .map(|j| is_on((k * per_period + j) as f64 * dt, period_s, duty, 11))
                .collect();
            let rises = on.windows(2).filter(|w| !w[0] && w[1]).count();
            let count = on.iter().filter(|&&b| b).count() as f64;
            assert!(rises <= 1, "period {k}: {rises} pulses");
            assert!(
                (count * dt - duty * period_s).abs() <= 2.0 * dt,
                "period {k}: {count}"
            );
        }
    }

    #[test]
    fn full_duty_is_always_on_and_nothing_is_on_before_the_onset() {
        assert!((0..10_000).all(|j| is_on(j as f64 * 0.0137, 0.5, 1.0, 3)));
        assert!(!is_on(-1e-9, 0.5, 1.0, 3));
        assert!(!is_on(f64::NAN, 0.5, 0.5, 3));
    }
}
