//! Operating regions and the points of jet space the flatness test samples.

use crate::error::AnalysisError;

/// A box of states and inputs, plus a symmetric box for the input derivatives, where the
/// flatness test samples (uniformly, from a seeded generator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region<const NX: usize, const NU: usize> {
    /// Lower bounds of the states, in the states' units.
    pub x_min: [f64; NX],
    /// Upper bounds of the states.
    pub x_max: [f64; NX],
    /// Lower bounds of the inputs, in the inputs' units.
    pub u_min: [f64; NU],
    /// Upper bounds of the inputs.
    pub u_max: [f64; NU],
    /// Bound on every derivative of each input: |u_j⁽ᵏ⁾| ≤ `u_rate_max[j]` for k ≥ 1, in the
    /// input's units per s^k (the same number for every order).
    pub u_rate_max: [f64; NU],
}

impl<const NX: usize, const NU: usize> Region<NX, NU> {
    /// Checks that every box is finite and non-empty.
    pub fn validate(&self) -> Result<(), AnalysisError> {
        let check = |quantity, index, min: f64, max: f64| {
            if min.is_finite() && max.is_finite() && min <= max {
                Ok(())
            } else {
                Err(AnalysisError::BadRegion {
                    quantity,
                    index,
                    min,
                    max,
                })
            }
        };
        for i in 0..NX {
            check("x", i, self.x_min[i], self.x_max[i])?;
        }
        for j in 0..NU {
            check("u", j, self.u_min[j], self.u_max[j])?;
            check("u rate", j, -self.u_rate_max[j], self.u_rate_max[j])?;
        }
        Ok(())
    }

    /// `count` points drawn uniformly from the region with input derivatives up to
    /// u⁽ᵒʳᵈᵉʳ⁻¹⁾, from a SplitMix64 generator seeded with `seed` (same seed, same points).
    pub fn samples(&self, count: usize, order: usize, seed: u64) -> Vec<Sample<NX, NU>> {
        let mut rng = SplitMix64(seed);
        let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_unit();
        (0..count)
            .map(|_| {
                let x = std::array::from_fn(|i| uniform(self.x_min[i], self.x_max[i]));
                let u = std::array::from_fn(|j| uniform(self.u_min[j], self.u_max[j]));
                let u_derivatives = (1..order)
                    .map(|_| {
                        std::array::from_fn(|j| uniform(-self.u_rate_max[j], self.u_rate_max[j]))
                    })
                    .collect();
                Sample {
                    x,
                    u,
                    u_derivatives,
                }
            })
            .collect()
    }
}

/// A point of jet space: states, inputs and input derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample<const NX: usize, const NU: usize> {
    /// States, in their units.
    pub x: [f64; NX],
    /// Inputs, in their units.
    pub u: [f64; NU],
    /// `u_derivatives[k − 1]` = u⁽ᵏ⁾, in the inputs' units per s^k; missing orders are zero.
    pub u_derivatives: Vec<[f64; NU]>,
}

impl<const NX: usize, const NU: usize> Sample<NX, NU> {
    /// A point with all input derivatives zero.
    pub fn at_rest(x: [f64; NX], u: [f64; NU]) -> Self {
        Self {
            x,
            u,
            u_derivatives: Vec::new(),
        }
    }

    /// The unknowns w = (x, u, u̇, …, u⁽ʳ⁻¹⁾) of the jet map of order r, into `w`
    /// (length NX + NU·r).
    pub(crate) fn prolonged(&self, w: &mut [f64]) {
        w[..NX].copy_from_slice(&self.x);
        w[NX..NX + NU].copy_from_slice(&self.u);
        for (k, block) in w[NX + NU..].chunks_mut(NU).enumerate() {
            match self.u_derivatives.get(k) {
                Some(d) => block.copy_from_slice(&d[..block.len()]),
                None => block.fill(0.0),
            }
        }
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a small, fast, seeded generator; enough for spreading
/// sample points, not for statistics.
struct SplitMix64(u64);

impl SplitMix64 {
    /// Uniform in [0, 1) with 53 random bits.
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region() -> Region<2, 1> {
        Region {
            x_min: [0.0, -1.0],
            x_max: [1.0, 1.0],
            u_min: [2.0],
            u_max: [3.0],
            u_rate_max: [0.5],
        }
    }

    #[test]
    fn samples_stay_in_the_box_and_repeat_with_the_seed() {
        let r = region();
        let a = r.samples(200, 3, 7);
        assert_eq!(a, r.samples(200, 3, 7));
        assert_ne!(a, r.samples(200, 3, 8));
        for s in &a {
            assert!((0.0..=1.0).contains(&s.x[0]) && (-1.0..=1.0).contains(&s.x[1]));
            assert!((2.0..=3.0).contains(&s.u[0]));
            assert_eq!(s.u_derivatives.len(), 2);
            assert!(s.u_derivatives.iter().all(|d| d[0].abs() <= 0.5));
        }
        // Spread: both halves of the first state's range are hit.
        assert!(a.iter().any(|s| s.x[0] < 0.5) && a.iter().any(|s| s.x[0] > 0.5));
    }

    #[test]
    fn empty_boxes_are_rejected() {
        let mut r = region();
        r.x_max[1] = -2.0;
        assert!(matches!(
            r.validate(),
            Err(AnalysisError::BadRegion { index: 1, .. })
        ));
        let mut r = region();
        r.u_rate_max[0] = f64::NAN;
        assert!(r.validate().is_err());
        assert!(region().validate().is_ok());
    }

    #[test]
    fn missing_derivatives_are_zero_in_the_prolonged_point() {
        let s = Sample::<2, 1>::at_rest([1.0, 2.0], [3.0]);
        let mut w = [9.0; 5];
        s.prolonged(&mut w);
        assert_eq!(w, [1.0, 2.0, 3.0, 0.0, 0.0]);
    }
}
