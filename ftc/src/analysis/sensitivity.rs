//! Steady-state sensitivities of the residuals to constant additive faults, at operating
//! points: how far each residual moves, in its own units, per unit of fault. With a threshold
//! per residual they give the smallest fault a fixed-threshold test detects once the fault's
//! transient has passed.
//!
//! A residual r = y_q − x̂_q (set s, measured quantity q; both through the same filters) reads:
//!
//! - a bias b on the sensor of state k: directly when q is state k (the measurement moves by
//!   b), and through the set's outputs z = h(y), which move by ∂h/∂x_k·b; a constant shift of
//!   z leaves its derivatives unchanged in steady state, so x̂_q moves by
//!   Σ_j ∂x̂_q/∂z_j · ∂h_j/∂x_k · b (the reverse map's partial derivatives in the outputs'
//!   values, by central differences at the point's jet). The loop's reaction to the fault
//!   moves the true state, which the measurement and the flat estimate follow alike (the flat
//!   maps are exact on the model), so to first order the residual sees only the bias;
//! - an offset f of actuator l: the FTC layer knows the command, the flat estimate follows
//!   what the plant received, so a residual of input l moves by −f and every other by 0;
//! - a plant fault (`FaultSite::Plant`): no model signal carries it, no sensitivity.
//!
//! A multiplicative fault (a fraction a of the signal) is the bias a·v, v the signal's value
//! at the point ([`Sensitivities::signal`]).

use crate::error::FlatError;
use crate::flat::FlatSet;
use crate::jet::Jet;
use crate::residuals::{FaultHypothesis, FaultSite, Measured, ResidualSpec};

/// Residual sensitivities at operating points (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivities {
    /// `additive[p][f][r]`: ∂r/∂b of residual r to a constant additive fault of hypothesis f
    /// at point p, in residual units per unit of the faulty signal; `None` for a plant fault.
    pub additive: Vec<Vec<Vec<Option<f64>>>>,
    /// `signal[p][f]`: the faulty signal's value at point p (the state or input the first
    /// set's reverse map gives), in its unit; `None` for a plant fault.
    pub signal: Vec<Vec<Option<f64>>>,
}

/// The sensitivities of `residuals` (computed by `sets`) to `faults` at the operating points
/// whose jets are `jets[s][p]` (set s, point p; every set has the same points, in the same
/// order).
pub fn sensitivities<const NX: usize, const NU: usize, const K: usize>(
    sets: &[&dyn FlatSet<NX, NU, K>],
    residuals: &[ResidualSpec],
    faults: &[FaultHypothesis],
    jets: &[Vec<Jet<NU, K>>],
) -> Result<Sensitivities, FlatError> {
    let first_jets = jets.first().map_or(&[][..], Vec::as_slice);
    let mut additive = Vec::with_capacity(first_jets.len());
    let mut signal = Vec::with_capacity(first_jets.len());
    for (p, first_jet) in first_jets.iter().enumerate() {
        // Per residual: ∂x̂_q/∂x_k for every state k, through the set's outputs.
        let through_outputs = residuals
            .iter()
            .map(|spec| {
                let set = sets[spec.set];
                let jet = &jets[spec.set][p];
                let x = set.reverse(jet)?.x;
                let jac = set.output_jacobian(&x);
                let d = value_derivatives(set, spec.measured, jet)?;
                Ok(std::array::from_fn::<f64, NX, _>(|k| {
                    (0..NU).map(|j| d[j] * jac[(j, k)]).sum()
                }))
            })
            .collect::<Result<Vec<[f64; NX]>, FlatError>>()?;
        let first = sets[0].reverse(first_jet)?;
        additive.push(
            faults
                .iter()
                .map(|h| {
                    residuals
                        .iter()
                        .zip(&through_outputs)
                        .map(|(spec, dx)| match h.site {
                            FaultSite::Sensor(k) => {
                                let direct = f64::from(spec.measured == Measured::State(k));
                                Some(direct - dx.get(k).copied().unwrap_or(0.0))
                            }
                            FaultSite::Actuator(l) => {
                                Some(if spec.measured == Measured::Input(l) {
                                    -1.0
                                } else {
                                    0.0
                                })
                            }
                            FaultSite::Plant(_) => None,
                        })
                        .collect()
                })
                .collect(),
        );
        signal.push(
            faults
                .iter()
                .map(|h| match h.site {
                    FaultSite::Sensor(k) => first.x.get(k).copied(),
                    FaultSite::Actuator(l) => first.u.get(l).copied(),
                    FaultSite::Plant(_) => None,
                })
                .collect(),
        );
    }
    Ok(Sensitivities { additive, signal })
}

/// ∂x̂_q/∂z_j: the partial derivatives of `set`'s estimate of `measured` in the values (order
/// 0) of its outputs at `jet`, by central differences (step relative to the value, at least
/// 1e-8 of the largest output).
fn value_derivatives<const NX: usize, const NU: usize, const K: usize>(
    set: &dyn FlatSet<NX, NU, K>,
    measured: Measured,
    jet: &Jet<NU, K>,
) -> Result<[f64; NU], FlatError> {
    let pick = |jet: &Jet<NU, K>| -> Result<f64, FlatError> {
        let p = set.reverse(jet)?;
        Ok(match measured {
            Measured::State(k) => p.x[k],
            Measured::Input(l) => p.u[l],
        })
    };
    let scale = (0..NU).map(|j| jet[(j, 0)].abs()).fold(1e-8_f64, f64::max);
    let mut d = [0.0; NU];
    for (j, dj) in d.iter_mut().enumerate() {
        let h = 1e-6 * jet[(j, 0)].abs().max(1e-2 * scale);
        let (mut jp, mut jm) = (*jet, *jet);
        jp[(j, 0)] += h;
        jm[(j, 0)] -= h;
        *dj = (pick(&jp)? - pick(&jm)?) / (2.0 * h);
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flat::FlatOutputSet;
    use crate::models::three_tank::{AlphaSet, BetaSet, ThreeTankParams};

    fn hyp(label: &str, site: FaultSite) -> FaultHypothesis {
        FaultHypothesis {
            label: label.to_string(),
            site,
        }
    }

    /// At rest, x2 from z_α = (x1, x3) solves the outflow balance of tank 3; a bias on x1
    /// moves that estimate as the derivative of the balance says, and a residual of x2
    /// against it by minus that; x1's own residual against z_β moves by the bias.
    #[test]
    fn sensitivities_at_rest_match_the_balance() {
        let p = ThreeTankParams::default();
        let alpha = AlphaSet(p);
        let beta = BetaSet(p);
        let za = Jet::<2, 3>::from_row_slice(&[0.5, 0.0, 0.0, 0.4, 0.0, 0.0]);
        let x = alpha.reverse(&za).expect("feasible").x;
        let zb = Jet::<2, 3>::from_row_slice(&[x[1], 0.0, 0.0, x[2], 0.0, 0.0]);
        let sets: [&dyn FlatSet<3, 2, 3>; 2] = [&alpha, &beta];
        let residuals = [
            ResidualSpec::new("r_x2_alpha", 0, Measured::State(1)),
            ResidualSpec::new("r_x1_beta", 1, Measured::State(0)),
            ResidualSpec::new("r_u1_alpha", 0, Measured::Input(0)),
        ];
        let faults = [
            hyp("Fx1", FaultSite::Sensor(0)),
            hyp("Fu1", FaultSite::Actuator(0)),
            hyp("Fr1", FaultSite::Plant(0)),
        ];
        let s = sensitivities(&sets, &residuals, &faults, &[vec![za], vec![zb]]).expect("maps");
        // ∂x2/∂x1 of x2 = x3 + (x1 − x3)·(az1/az3)²·… found by differences of the exact map.
        let dx2 = {
            let at = |x1: f64| {
                let j = Jet::<2, 3>::from_row_slice(&[x1, 0.0, 0.0, 0.4, 0.0, 0.0]);
                alpha.reverse(&j).expect("feasible").x[1]
            };
            (at(0.5 + 1e-5) - at(0.5 - 1e-5)) / 2e-5
        };
        let fx1 = &s.additive[0][0];
        assert!(dx2.abs() > 0.1, "x2 depends on x1 at rest: {dx2}");
        assert!((fx1[0].expect("sensor") + dx2).abs() < 1e-6 * dx2.abs());
        assert!((fx1[1].expect("sensor") - 1.0).abs() < 1e-9);
        assert_eq!(s.additive[0][1], [Some(0.0), Some(0.0), Some(-1.0)]);
        assert_eq!(s.additive[0][2], [None, None, None]);
        assert_eq!(s.signal[0][0], Some(0.5));
        assert_eq!(s.signal[0][2], None);
    }
}
