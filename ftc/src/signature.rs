//! Fault signature tables and isolation by matching the fired pattern against them.

use crate::error::FlatError;
use crate::flat::{FlatSet, output_reads};
use crate::jet::Jet;
use crate::residuals::{FaultHypothesis, FaultSite, Measured, ResidualSpec};
use serde::{Deserialize, Serialize};

/// What a fault is expected to do to one residual.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Expect {
    /// The residual does not read the faulty signal: it must stay inside its band.
    Quiet,
    /// The residual reads the faulty signal: it is expected to fire (it may stay below the
    /// threshold for small faults).
    Fires,
    /// Either may happen (closed-loop effects): not used for isolation.
    Either,
}

/// Rows: fault hypotheses; columns: residuals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SignatureTable {
    /// Fault hypotheses, one per row.
    pub faults: Vec<FaultHypothesis>,
    /// Residual names, one per column.
    pub residuals: Vec<String>,
    /// `cells[fault][residual]`.
    pub cells: Vec<Vec<Expect>>,
}

/// How strongly an unexplained fired residual counts against a hypothesis, relative to one
/// expected residual that stayed quiet.
const UNEXPLAINED_WEIGHT: usize = 100;

impl SignatureTable {
    /// The structural table, derived from the flat maps: residual `r` (set s, measured q) reads
    /// the sensor of q (if q is a state) and the sensors that the flat outputs z = h(x) of s read,
    /// for those outputs its estimate depends on; it reads actuator l if q is input l. Dependence
    /// on an output is probed by central differences of the reverse map at the set's probe jets
    /// (`probe_jets[s]`, e.g. samples of the reference), so a map that ignores an output at the
    /// operating points does not count as reading it; which sensors an output reads comes from
    /// ∂h/∂x at the states of those probe points.
    pub fn structural<const NX: usize, const NU: usize, const K: usize>(
        sets: &[&dyn FlatSet<NX, NU, K>],
        residuals: &[ResidualSpec],
        faults: &[FaultHypothesis],
        probe_jets: &[Vec<Jet<NU, K>>],
    ) -> Result<Self, FlatError> {
        let mut cells = vec![vec![Expect::Quiet; residuals.len()]; faults.len()];
        for (c, spec) in residuals.iter().enumerate() {
            let set = sets[spec.set];
            let jets = &probe_jets[spec.set];
            let states = jets
                .iter()
                .map(|j| set.reverse(j).map(|p| p.x))
                .collect::<Result<Vec<_>, _>>()?;
            let output_reads = output_reads(set, &states);
            let reads_output = output_dependence(set, spec.measured, jets)?;
            for (f, hyp) in faults.iter().enumerate() {
                let reads = match (hyp.site, spec.measured) {
                    (FaultSite::Actuator(l), Measured::Input(q)) => l == q,
                    (FaultSite::Actuator(_), Measured::State(_)) => false,
                    // No flat map reads a plant fault: only an empirical table can say.
                    (FaultSite::Plant(_), _) => false,
                    (FaultSite::Sensor(k), measured) => {
                        measured == Measured::State(k)
                            || output_reads
                                .iter()
                                .zip(&reads_output)
                                .any(|(reads, &dep)| dep && reads.get(k) == Some(&true))
                    }
                };
                if reads {
                    cells[f][c] = Expect::Fires;
                }
            }
        }
        Ok(Self {
            faults: faults.to_vec(),
            residuals: residuals.iter().map(|r| r.name.clone()).collect(),
            cells,
        })
    }

    /// An empirical table from training runs: `fired[f][r]` is the fraction of runs with fault
    /// `f` in which residual `r` fired. Fractions at or above `1 − tolerance` give `Fires`, at or
    /// below `tolerance` give `Quiet`, the rest `Either`.
    pub fn empirical(
        faults: Vec<FaultHypothesis>,
        residuals: Vec<String>,
        fired: &[Vec<f64>],
        tolerance: f64,
    ) -> Self {
        let cells = fired
            .iter()
            .map(|row| {
                row.iter()
                    .map(|&p| {
                        if p >= 1.0 - tolerance {
                            Expect::Fires
                        } else if p <= tolerance {
                            Expect::Quiet
                        } else {
                            Expect::Either
                        }
                    })
                    .collect()
            })
            .collect();
        Self {
            faults,
            residuals,
            cells,
        }
    }

    /// Isolates: the hypotheses that best explain the fired residuals (bit r of `fired` set when
    /// residual r fired). A hypothesis is charged heavily for each fired residual it says must be
    /// quiet, and lightly for each residual it expects that stayed quiet; the lowest charge wins,
    /// ties give an ambiguity. Returns a bit mask over the rows (0 when nothing fired).
    pub fn isolate(&self, fired: u64) -> u64 {
        if fired == 0 {
            return 0;
        }
        let mut best = usize::MAX;
        let mut mask = 0u64;
        for (f, row) in self.cells.iter().enumerate() {
            let mut score = 0;
            for (r, e) in row.iter().enumerate() {
                let on = fired & (1 << r) != 0;
                match (e, on) {
                    (Expect::Quiet, true) => score += UNEXPLAINED_WEIGHT,
                    (Expect::Fires, false) => score += 1,
                    _ => {}
                }
            }
            if score < best {
                best = score;
                mask = 1 << f;
            } else if score == best {
                mask |= 1 << f;
            }
        }
        mask
    }

    /// Isolates from graded evidence: `peaks[r]` is residual r's largest |r|/threshold since
    /// the detection. A hypothesis pays `peak − 1` for every residual it says must be quiet that
    /// exceeded its band, and `1 − peak` for every residual it expects that stayed inside; the
    /// cheapest wins, equal costs (within 1e-9) give an ambiguity. Unlike the binary rule, a
    /// residual that barely crossed its band through a closed-loop transient weighs little
    /// against one that stayed deep inside. Returns 0 when no residual exceeded its band.
    pub fn isolate_graded(&self, peaks: &[f64]) -> u64 {
        if !peaks.iter().any(|p| *p > 1.0) {
            return 0;
        }
        let cost = |row: &Vec<Expect>| -> f64 {
            row.iter()
                .zip(peaks)
                .map(|(e, &p)| match e {
                    Expect::Quiet => (p - 1.0).max(0.0),
                    Expect::Fires => (1.0 - p).max(0.0),
                    Expect::Either => 0.0,
                })
                .sum()
        };
        // Two passes instead of a vector of costs: isolation runs inside the allocation-free tick.
        let best = self.cells.iter().map(cost).fold(f64::INFINITY, f64::min);
        self.cells
            .iter()
            .enumerate()
            .filter(|(_, row)| cost(row) <= best + 1e-9)
            .fold(0u64, |m, (i, _)| m | (1 << i))
    }

    /// [`isolate_graded`](Self::isolate_graded) on `peaks`, then among the hypotheses of equal
    /// cost the one nearest to its learned profile: `profiles[f·R + r]` (R residuals,
    /// row-major) is the typical [`signed_log_evidence`] of residual r's peak under hypothesis
    /// f, and the distance is `Σ_r (signed_log_evidence(signed_peaks[r]) − profiles[f·R + r])²`
    /// (peaks inside their band all count as 0, so noise below the band does not weigh; the
    /// sign separates faults that move a residual in opposite directions). `signed_peaks[r]`
    /// is ±`peaks[r]`. Equal distances (within 1e-9) give an ambiguity. With `profiles` empty
    /// this is `isolate_graded`. Allocation-free.
    pub fn isolate_profile(&self, peaks: &[f64], signed_peaks: &[f64], profiles: &[f64]) -> u64 {
        let graded = self.isolate_graded(peaks);
        let n_res = self.residuals.len();
        if graded.count_ones() < 2 || profiles.len() != self.faults.len() * n_res {
            return graded;
        }
        let distance = |f: usize| -> f64 {
            signed_peaks
                .iter()
                .zip(&profiles[f * n_res..(f + 1) * n_res])
                .map(|(p, mu)| {
                    let d = signed_log_evidence(*p) - mu;
                    d * d
                })
                .sum()
        };
        let candidates = || (0..self.faults.len()).filter(|f| graded & (1 << f) != 0);
        let best = candidates().map(distance).fold(f64::INFINITY, f64::min);
        candidates()
            .filter(|&f| distance(f) <= best + 1e-9)
            .fold(0u64, |m, f| m | (1 << f))
    }

    /// The label of an isolation result: `"Fx2"`, `"Fx1|Fx3"`, or `"none"`.
    pub fn label(&self, mask: u64) -> String {
        let names: Vec<&str> = self
            .faults
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & (1 << i) != 0)
            .map(|(_, f)| f.label.as_str())
            .collect();
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join("|")
        }
    }

    /// The cells as 0/1/· strings, for printing.
    pub fn symbol(e: Expect) -> &'static str {
        match e {
            Expect::Quiet => "0",
            Expect::Fires => "1",
            Expect::Either => "·",
        }
    }
}

/// ±ln(max(|e|, 1)) with the sign of `e`: a signed evidence (see
/// [`Detector::signed_evidence`](crate::decision::Detector::signed_evidence)) on the scale the
/// profile rule compares, 0 inside the band (|e| ≤ 1).
pub fn signed_log_evidence(e: f64) -> f64 {
    e.abs().max(1.0).ln().copysign(e)
}

/// For each flat output of `set`, whether the estimate of `measured` depends on it (any
/// derivative order) at any of the probe jets.
fn output_dependence<const NX: usize, const NU: usize, const K: usize>(
    set: &dyn FlatSet<NX, NU, K>,
    measured: Measured,
    probe_jets: &[Jet<NU, K>],
) -> Result<[bool; NU], FlatError> {
    let pick = |jet: &Jet<NU, K>| -> Result<f64, FlatError> {
        let p = set.reverse(jet)?;
        Ok(match measured {
            Measured::State(k) => p.x[k],
            Measured::Input(l) => p.u[l],
        })
    };
    // Step per jet entry: relative to the entry, or to the largest entry of that derivative
    // order over the probes (derivatives are zero at rest).
    let mut col_scale = [[1e-8f64; K]; NU];
    for jet in probe_jets {
        for (row, scales) in col_scale.iter_mut().enumerate() {
            for (col, s) in scales.iter_mut().enumerate() {
                *s = s.max(jet[(row, col)].abs());
            }
        }
    }
    let mut deps = [false; NU];
    for jet in probe_jets {
        let base = pick(jet)?;
        for (row, dep) in deps.iter_mut().enumerate() {
            for col in 0..K {
                let h = 1e-6 * jet[(row, col)].abs().max(col_scale[row][col]);
                let (mut jp, mut jm) = (*jet, *jet);
                jp[(row, col)] += h;
                jm[(row, col)] -= h;
                let d = (pick(&jp)? - pick(&jm)?) / (2.0 * h);
                // Sensitivity relative to the size of the estimate: a change in the 10th digit
                // for a relative step of 1e-6 is rounding, not dependence.
                if d.abs() * h > 1e-10 * base.abs().max(1e-12) {
                    *dep = true;
                }
            }
        }
    }
    Ok(deps)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotor(i: usize) -> FaultHypothesis {
        FaultHypothesis {
            label: format!("Fr{i}"),
            site: FaultSite::Plant(i),
        }
    }

    #[test]
    fn profiles_tell_apart_rows_that_fire_the_same_residuals_in_opposite_directions() {
        // Two rotors on one arm: both fire both residuals, the second one's opposite way.
        let table = SignatureTable {
            faults: vec![rotor(1), rotor(3)],
            residuals: vec!["r_thrust".into(), "r_pitch".into()],
            cells: vec![vec![Expect::Fires; 2]; 2],
        };
        let profiles = [
            signed_log_evidence(4.0),
            signed_log_evidence(3.0),
            signed_log_evidence(4.0),
            signed_log_evidence(-3.0),
        ];
        let peaks = [3.5, 2.5];
        assert_eq!(
            table.isolate_graded(&peaks),
            0b11,
            "graded cannot separate them"
        );
        assert_eq!(table.isolate_profile(&peaks, &[3.5, 2.5], &profiles), 0b01);
        assert_eq!(table.isolate_profile(&peaks, &[3.5, -2.5], &profiles), 0b10);
        // Inside the band the sign does not count.
        assert_eq!(signed_log_evidence(-0.7), 0.0);
        assert_eq!(signed_log_evidence(0.7), 0.0);
        assert_eq!(signed_log_evidence(-std::f64::consts::E), -1.0);
    }
}
