//! Fault signature tables and isolation by matching the fired pattern against them.

use crate::error::FlatError;
use crate::flat::{FlatSet, output_reads};
use crate::jet::Jet;
use crate::residuals::{FaultHypothesis, FaultSite, Measured, ResidualSpec};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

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

    /// The hypotheses the fired residuals (bit r of `fired`: residual r fired) are consistent
    /// with: the rows that say no fired residual must stay quiet; when no row is, those that
    /// say so of the fewest. Unlike [`isolate`](Self::isolate) a row is not charged for the
    /// residuals it expects that have not fired (yet): this is what the pattern can still
    /// become, from the first firing on. Returns a bit mask over the rows (0 when nothing
    /// fired). Allocation-free.
    pub fn consistent(&self, fired: u64) -> u64 {
        if fired == 0 {
            return 0;
        }
        let mut fewest = usize::MAX;
        let mut mask = 0u64;
        for (f, row) in self.cells.iter().enumerate() {
            let unexplained = row
                .iter()
                .enumerate()
                .filter(|&(r, e)| *e == Expect::Quiet && fired & (1 << r) != 0)
                .count();
            if unexplained < fewest {
                fewest = unexplained;
                mask = 1 << f;
            } else if unexplained == fewest {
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
        cheapest(0..self.cells.len(), |f| cost(&self.cells[f]))
    }

    /// [`isolate_graded`](Self::isolate_graded) on `peaks`, then among the hypotheses of equal
    /// cost the one nearest to its learned profile: `profiles[f·R + r]` (R residuals,
    /// row-major) is the typical [`signed_log_evidence`] of residual r's peak under hypothesis
    /// f, and the distance is `Σ_r (signed_log_evidence(signed_peaks[r]) − profiles[f·R + r])²`
    /// (peaks inside their band all count as 0, so noise below the band does not weigh; the
    /// sign separates faults that move a residual in opposite directions). A sensor or actuator
    /// fault may have either sign, so each hypothesis is also compared with `opposite[f·R + r]`,
    /// its profile learned at the other sign of its training fault, and the nearer counts (a
    /// plant fault, a rotor's loss, has one direction: its opposite row is its own profile).
    /// With `opposite` empty a sensor or actuator hypothesis is compared with its mirror image
    /// (the profile negated) instead, which is right for residuals odd in the fault. Equal
    /// distances (within 1e-9) give an ambiguity. `signed_peaks[r]` is ±`peaks[r]`. With
    /// `profiles` empty this is `isolate_graded`. Allocation-free.
    pub fn isolate_profile(
        &self,
        peaks: &[f64],
        signed_peaks: &[f64],
        profiles: &[f64],
        opposite: &[f64],
    ) -> u64 {
        let graded = self.isolate_graded(peaks);
        let n_res = self.residuals.len();
        if graded.count_ones() < 2 || profiles.len() != self.faults.len() * n_res {
            return graded;
        }
        cheapest(
            (0..self.faults.len()).filter(|f| graded & (1 << f) != 0),
            |f| self.profile_distance(f, signed_peaks, profiles, opposite),
        )
    }

    /// Isolates by the nearest learned profile among all hypotheses (a nearest-centroid rule on
    /// the signed ln-evidence; `profiles` and the distance as in
    /// [`isolate_profile`](Self::isolate_profile), opposite profiles included). The table's cells
    /// enter only through the training runs that learned the
    /// profiles, so a residual that crosses its band through the loop's reaction to the fault
    /// costs its ln-evidence, not a broken cell: under a plant that is not the model the
    /// reaction can push a residual the row says is quiet just past its band, and the graded
    /// rule then prefers a row that expects that residual at full strength. Returns 0 when no
    /// residual exceeded its band; with `profiles` empty this is `isolate_graded`.
    /// Allocation-free.
    pub fn isolate_nearest_profile(
        &self,
        peaks: &[f64],
        signed_peaks: &[f64],
        profiles: &[f64],
        opposite: &[f64],
    ) -> u64 {
        let n_res = self.residuals.len();
        if profiles.len() != self.faults.len() * n_res {
            return self.isolate_graded(peaks);
        }
        if !peaks.iter().any(|p| *p > 1.0) {
            return 0;
        }
        cheapest(0..self.faults.len(), |f| {
            self.profile_distance(f, signed_peaks, profiles, opposite)
        })
    }

    /// Hypothesis `f`'s [`profile_distance`] from `signed_peaks`: to the nearer of its learned
    /// profile and its opposite-sign profile (`opposite`, or without it for a sensor or
    /// actuator fault the mirror image; a plant fault has one direction).
    fn profile_distance(
        &self,
        f: usize,
        signed_peaks: &[f64],
        profiles: &[f64],
        opposite: &[f64],
    ) -> f64 {
        let n_res = self.residuals.len();
        let profile = &profiles[f * n_res..][..n_res];
        let as_learned = profile_distance(signed_peaks, profile, 1.0);
        if opposite.len() == profiles.len() {
            return as_learned.min(profile_distance(
                signed_peaks,
                &opposite[f * n_res..][..n_res],
                1.0,
            ));
        }
        match self.faults[f].site {
            FaultSite::Sensor(_) | FaultSite::Actuator(_) => {
                as_learned.min(profile_distance(signed_peaks, profile, -1.0))
            }
            FaultSite::Plant(_) => as_learned,
        }
    }

    /// The hypotheses an isolation mask names (bit f: hypothesis f), in table order.
    pub fn isolation(&self, mask: u64) -> Isolation {
        Isolation::of(
            self.faults
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, f)| f.label.as_str()),
        )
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

/// The hypotheses among `candidates` of least `cost`, as a mask; costs within 1e-9 of the
/// least are equal (an ambiguity). Two passes instead of a vector of costs: isolation runs
/// inside the allocation-free tick.
fn cheapest(candidates: impl Iterator<Item = usize> + Clone, cost: impl Fn(usize) -> f64) -> u64 {
    let best = candidates.clone().map(&cost).fold(f64::INFINITY, f64::min);
    candidates
        .filter(|&f| cost(f) <= best + 1e-9)
        .fold(0u64, |m, f| m | (1 << f))
}

/// Σ_r (signed_log_evidence(signed_peaks[r]) − sign·profile[r])²: how far the signed peaks
/// since a detection are from one hypothesis' learned profile (`sign` −1: its mirror image).
fn profile_distance(signed_peaks: &[f64], profile: &[f64], sign: f64) -> f64 {
    signed_peaks
        .iter()
        .zip(profile)
        .map(|(p, mu)| {
            let d = signed_log_evidence(*p) - sign * mu;
            d * d
        })
        .sum()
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

/// What an isolation names: no fault, one fault, or an ambiguity class of several (labels of
/// [`FaultHypothesis::label`](crate::FaultHypothesis), in table order). Written in files and
/// printed as `none`, `Fx1` or `Fx1|Fx3`; parsed back from the same text.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct Isolation(Vec<String>);

impl Isolation {
    /// Names no fault.
    pub fn none() -> Self {
        Self::default()
    }

    /// Names `labels` (none if empty).
    pub fn of<S: Into<String>>(labels: impl IntoIterator<Item = S>) -> Self {
        Self(labels.into_iter().map(Into::into).collect())
    }

    /// The labels named, in table order (empty: none).
    pub fn labels(&self) -> &[String] {
        &self.0
    }

    /// Whether no fault is named.
    pub fn is_none(&self) -> bool {
        self.0.is_empty()
    }

    /// Whether exactly the fault `label` is named (not an ambiguity class holding it).
    pub fn is_exactly(&self, label: &str) -> bool {
        matches!(self.0.as_slice(), [only] if only == label)
    }
}

impl fmt::Display for Isolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            f.write_str("none")
        } else {
            f.write_str(&self.0.join("|"))
        }
    }
}

impl FromStr for Isolation {
    type Err = String;

    /// `none`, or labels joined by `|`; an empty label is an error.
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "none" {
            return Ok(Self::none());
        }
        let labels: Vec<&str> = s.split('|').collect();
        if labels.iter().any(|l| l.trim().is_empty()) {
            return Err(format!(
                "`{s}` is no isolation (expected `none`, a fault label like `Fx1`, or labels \
                 joined by `|`)"
            ));
        }
        Ok(Self::of(labels))
    }
}

serde_plain::derive_serialize_from_display!(Isolation);
serde_plain::derive_deserialize_from_fromstr!(Isolation, "an isolation: none, Fx1 or Fx1|Fx3");

impl PartialEq<str> for Isolation {
    /// Compares with the written form (`"Fx1|Fx3"`, `"none"`).
    fn eq(&self, other: &str) -> bool {
        other.parse::<Isolation>().is_ok_and(|o| o == *self)
    }
}

impl PartialEq<&str> for Isolation {
    fn eq(&self, other: &&str) -> bool {
        *self == **other
    }
}

impl PartialEq<String> for Isolation {
    fn eq(&self, other: &String) -> bool {
        *self == *other.as_str()
    }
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
        assert_eq!(
            table.isolate_profile(&peaks, &[3.5, 2.5], &profiles, &[]),
            0b01
        );
        assert_eq!(
            table.isolate_profile(&peaks, &[3.5, -2.5], &profiles, &[]),
            0b10
        );
        // Inside the band the sign does not count.
        assert_eq!(signed_log_evidence(-0.7), 0.0);
        assert_eq!(signed_log_evidence(0.7), 0.0);
        assert_eq!(signed_log_evidence(-std::f64::consts::E), -1.0);
    }

    fn sensor(k: usize) -> FaultHypothesis {
        FaultHypothesis {
            label: format!("Fx{}", k + 1),
            site: FaultSite::Sensor(k),
        }
    }

    /// The three-tank's x1 and x3 rows: x3's also expects r3 and r4, which x1's says are quiet.
    fn x1_x3_table() -> SignatureTable {
        let (q, f) = (Expect::Quiet, Expect::Fires);
        SignatureTable {
            faults: vec![sensor(0), sensor(2)],
            residuals: ["r1", "r2", "r3", "r4"].map(String::from).to_vec(),
            cells: vec![vec![f, f, q, q], vec![f, f, f, f]],
        }
    }

    #[test]
    fn the_consistent_rows_are_those_no_fired_residual_contradicts() {
        let table = x1_x3_table();
        assert_eq!(table.consistent(0), 0, "nothing fired, nothing suspected");
        // r1 alone: both rows may still become the pattern (isolate charges x3 for r3, r4).
        assert_eq!(table.consistent(0b0001), 0b11);
        assert_eq!(table.isolate(0b0001), 0b01);
        // r3 fired: only x3 explains it.
        assert_eq!(table.consistent(0b0101), 0b10);
        // A residual no row explains, r5: the rows that leave the fewest unexplained.
        let mut wider = table.clone();
        wider.residuals.push("r5".into());
        for row in &mut wider.cells {
            row.push(Expect::Quiet);
        }
        assert_eq!(wider.consistent(0b10001), 0b11);
        assert_eq!(wider.consistent(0b10100), 0b10);
    }

    #[test]
    fn the_nearest_profile_forgives_a_quiet_cell_just_past_its_band() {
        let table = x1_x3_table();
        // Learned: x1 leaves r3, r4 inside their bands; x3 drives them far out.
        let profiles = [
            [6.0, 4.0, 0.5, 0.5].map(signed_log_evidence),
            [6.0, 4.0, 8.0, -8.0].map(signed_log_evidence),
        ]
        .concat();
        // An x1 fault on a mismatched plant: r3 just past its band, r4 just inside.
        let peaks = [6.0, 4.0, 1.4, 0.7];
        let signed = [6.0, 4.0, 1.4, -0.7];
        assert_eq!(table.isolate_graded(&peaks), 0b10, "graded names x3");
        assert_eq!(
            table.isolate_nearest_profile(&peaks, &signed, &profiles, &[]),
            0b01
        );
        // A real x3 fault stays x3.
        let x3 = [6.0, 4.0, 7.0, -9.0];
        assert_eq!(
            table.isolate_nearest_profile(&x3.map(f64::abs), &x3, &profiles, &[]),
            0b10
        );
        // Nothing past a band, nothing isolated; no profiles, the graded rule.
        assert_eq!(
            table.isolate_nearest_profile(&[0.9; 4], &[0.9; 4], &profiles, &[]),
            0
        );
        assert_eq!(
            table.isolate_nearest_profile(&peaks, &signed, &[], &[]),
            0b10
        );
    }

    #[test]
    fn a_sensor_fault_of_the_other_sign_matches_its_mirror_image_a_rotor_loss_does_not() {
        // Two rows that fire both residuals, the second the other way in r2 (opposite rotors).
        let profiles = [4.0, 3.0, 4.0, -3.0].map(signed_log_evidence);
        let both = vec![vec![Expect::Fires; 2]; 2];
        let residuals = vec!["r1".to_string(), "r2".to_string()];
        let sensors = SignatureTable {
            faults: vec![sensor(0), sensor(1)],
            residuals: residuals.clone(),
            cells: both.clone(),
        };
        let rotors = SignatureTable {
            faults: vec![rotor(1), rotor(3)],
            residuals,
            cells: both,
        };
        // The first row's fault at the opposite sign of its training fault.
        let (peaks, signed) = ([4.0, 3.0], [-4.0, -3.0]);
        assert_eq!(
            sensors.isolate_nearest_profile(&peaks, &signed, &profiles, &[]),
            0b01
        );
        assert_eq!(
            sensors.isolate_profile(&peaks, &signed, &profiles, &[]),
            0b01
        );
        // A rotor only loses thrust: its mirror is no candidate, and the row nearer the
        // pattern as it is wins.
        assert_eq!(
            rotors.isolate_nearest_profile(&peaks, &signed, &profiles, &[]),
            0b10
        );
        assert_eq!(
            rotors.isolate_profile(&peaks, &signed, &profiles, &[]),
            0b10
        );
        // A residual even in the fault (the thrust a tilt needs) does not flip with its sign:
        // the learned opposite profile says so, and the mirror would not.
        let opposite = [-4.0, 3.0, -4.0, -3.0].map(signed_log_evidence);
        let signed = [-4.0, 3.0];
        assert_eq!(
            sensors.isolate_nearest_profile(&peaks, &signed, &profiles, &[]),
            0b10
        );
        assert_eq!(
            sensors.isolate_nearest_profile(&peaks, &signed, &profiles, &opposite),
            0b01
        );
    }

    #[test]
    fn an_isolation_reads_back_what_it_writes() {
        for text in ["none", "Fx1", "Fx1|Fx3", "Fu1|Fx5|Fx6"] {
            let iso: Isolation = text.parse().expect("a written isolation");
            assert_eq!(iso.to_string(), text);
            let json = serde_json_free(&iso);
            assert_eq!(json, text);
        }
        assert!(Isolation::none().is_none());
        assert!(Isolation::of(["Fx1"]).is_exactly("Fx1"));
        assert!(!Isolation::of(["Fx1", "Fx3"]).is_exactly("Fx1"));
        assert_eq!(Isolation::of(["Fx1", "Fx3"]), "Fx1|Fx3");
        assert!("Fx1||Fx3".parse::<Isolation>().is_err());
        assert!("".parse::<Isolation>().is_err());
    }

    /// The serde form, through serde_plain (ftc has no JSON dependency).
    fn serde_json_free(iso: &Isolation) -> String {
        serde_plain::to_string(iso).expect("a plain string")
    }
}
