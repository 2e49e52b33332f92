//! Detectability and isolability of faults read from a signature table.

use crate::signature::{Expect, SignatureTable};
use std::fmt;

/// What a signature table says about each fault: detectable, isolable, ambiguous.
///
/// Rules, with `Either` read as "may or may not fire":
///
/// ```text
/// detectable(f)          some residual is Fires for f
/// distinguishable(f, g)  some residual is Fires for one of f, g and Quiet for the other
/// isolable(f)            detectable(f) and distinguishable(f, g) for every g ≠ f
/// ```
///
/// So an `Either` cell never helps: against `Fires` or `Quiet` it could produce the same
/// observation. A `Fires` cell is read as "fires" (a fault too small to cross the threshold is
/// outside a structural table). Without `Either` cells, "distinguishable" is "the columns of the
/// fault signatures differ", an equivalence, and the ambiguity classes are its classes; with
/// `Either` the relation is not transitive, and the classes reported are the connected
/// components of "not distinguishable" (a conservative grouping: two faults in one class may be
/// distinguishable from each other but are linked through a third).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IsolabilityReport {
    /// Fault labels, in table row order.
    pub faults: Vec<String>,
    /// `detectable[f]`: some residual fires for fault f.
    pub detectable: Vec<bool>,
    /// `distinguishable[f][g]` (symmetric, false on the diagonal).
    pub distinguishable: Vec<Vec<bool>>,
    /// `isolable[f]`: detectable and distinguishable from every other fault.
    pub isolable: Vec<bool>,
    /// Ambiguity classes: connected components of "not distinguishable", as row indices, each
    /// sorted, ordered by their first member; singletons included.
    pub classes: Vec<Vec<usize>>,
}

impl IsolabilityReport {
    /// Reads `table` with the rules above.
    pub fn of(table: &SignatureTable) -> Self {
        let n = table.faults.len();
        let detectable: Vec<bool> = table
            .cells
            .iter()
            .map(|row| row.contains(&Expect::Fires))
            .collect();
        let distinguishable: Vec<Vec<bool>> = (0..n)
            .map(|f| {
                (0..n)
                    .map(|g| {
                        f != g
                            && table.cells[f].iter().zip(&table.cells[g]).any(|pair| {
                                matches!(
                                    pair,
                                    (Expect::Fires, Expect::Quiet) | (Expect::Quiet, Expect::Fires)
                                )
                            })
                    })
                    .collect()
            })
            .collect();
        let isolable = (0..n)
            .map(|f| detectable[f] && (0..n).all(|g| g == f || distinguishable[f][g]))
            .collect();
        // Connected components of "not distinguishable".
        let mut class_of = vec![usize::MAX; n];
        let mut classes: Vec<Vec<usize>> = Vec::new();
        for start in 0..n {
            if class_of[start] != usize::MAX {
                continue;
            }
            let id = classes.len();
            let mut members = vec![start];
            class_of[start] = id;
            let mut k = 0;
            while k < members.len() {
                let f = members[k];
                for g in 0..n {
                    if g != f && !distinguishable[f][g] && class_of[g] == usize::MAX {
                        class_of[g] = id;
                        members.push(g);
                    }
                }
                k += 1;
            }
            members.sort_unstable();
            classes.push(members);
        }
        Self {
            faults: table.faults.iter().map(|f| f.label.clone()).collect(),
            detectable,
            distinguishable,
            isolable,
            classes,
        }
    }

    /// The classes as labels, `"Fx1|Fx3"`, singletons included.
    pub fn class_labels(&self) -> Vec<String> {
        self.classes
            .iter()
            .map(|c| {
                c.iter()
                    .map(|&i| self.faults[i].as_str())
                    .collect::<Vec<_>>()
                    .join("|")
            })
            .collect()
    }

    /// The ambiguities: classes of two or more faults, as labels.
    pub fn ambiguities(&self) -> Vec<String> {
        self.class_labels()
            .into_iter()
            .zip(&self.classes)
            .filter(|(_, c)| c.len() > 1)
            .map(|(l, _)| l)
            .collect()
    }

    /// Labels of the isolable faults.
    pub fn isolable_faults(&self) -> Vec<String> {
        self.labels(&self.isolable)
    }

    /// Labels of the faults no residual is sure to detect.
    pub fn undetectable_faults(&self) -> Vec<String> {
        let missed: Vec<bool> = self.detectable.iter().map(|d| !d).collect();
        self.labels(&missed)
    }

    /// Labels of the faults with `flag` set.
    fn labels(&self, flag: &[bool]) -> Vec<String> {
        self.faults
            .iter()
            .zip(flag)
            .filter(|(_, on)| **on)
            .map(|(l, _)| l.clone())
            .collect()
    }

    /// What changes from `self` to `after` (e.g. adding a second flat-output set), by fault
    /// label; faults present in only one report are listed as added or removed.
    pub fn diff(&self, after: &Self) -> IsolabilityDiff {
        let lookup = |r: &Self, flag: fn(&Self) -> &Vec<bool>, label: &str| {
            r.faults.iter().position(|l| l == label).map(|i| flag(r)[i])
        };
        let mut d = IsolabilityDiff {
            ambiguities_before: self.ambiguities(),
            ambiguities_after: after.ambiguities(),
            ..IsolabilityDiff::default()
        };
        for label in &after.faults {
            let (Some(was_det), Some(is_det)) = (
                lookup(self, |r| &r.detectable, label),
                lookup(after, |r| &r.detectable, label),
            ) else {
                d.added.push(label.clone());
                continue;
            };
            let was_iso = lookup(self, |r| &r.isolable, label).unwrap_or(false);
            let is_iso = lookup(after, |r| &r.isolable, label).unwrap_or(false);
            match (was_det, is_det) {
                (false, true) => d.now_detectable.push(label.clone()),
                (true, false) => d.no_longer_detectable.push(label.clone()),
                _ => {}
            }
            match (was_iso, is_iso) {
                (false, true) => d.now_isolable.push(label.clone()),
                (true, false) => d.no_longer_isolable.push(label.clone()),
                _ => {}
            }
        }
        d.removed = self
            .faults
            .iter()
            .filter(|l| !after.faults.contains(l))
            .cloned()
            .collect();
        d
    }
}

/// The change between two isolability reports, by fault label.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct IsolabilityDiff {
    /// Faults that became detectable.
    pub now_detectable: Vec<String>,
    /// Faults that are no longer detectable.
    pub no_longer_detectable: Vec<String>,
    /// Faults that became isolable.
    pub now_isolable: Vec<String>,
    /// Faults that are no longer isolable.
    pub no_longer_isolable: Vec<String>,
    /// Ambiguities (classes of ≥ 2 faults) before.
    pub ambiguities_before: Vec<String>,
    /// Ambiguities after.
    pub ambiguities_after: Vec<String>,
    /// Faults only in the second report.
    pub added: Vec<String>,
    /// Faults only in the first report.
    pub removed: Vec<String>,
}

impl IsolabilityDiff {
    /// Whether nothing changed.
    pub fn is_empty(&self) -> bool {
        [
            &self.now_detectable,
            &self.no_longer_detectable,
            &self.now_isolable,
            &self.no_longer_isolable,
            &self.added,
            &self.removed,
        ]
        .iter()
        .all(|v| v.is_empty())
            && self.ambiguities_before == self.ambiguities_after
    }
}

fn list(v: &[String]) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.join(", ")
    }
}

impl fmt::Display for IsolabilityDiff {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return write!(f, "no change");
        }
        let mut parts = Vec::new();
        if !self.now_isolable.is_empty() {
            parts.push(format!("makes {} isolable", list(&self.now_isolable)));
        }
        if !self.no_longer_isolable.is_empty() {
            parts.push(format!(
                "makes {} no longer isolable",
                list(&self.no_longer_isolable)
            ));
        }
        if !self.now_detectable.is_empty() {
            parts.push(format!("makes {} detectable", list(&self.now_detectable)));
        }
        if !self.no_longer_detectable.is_empty() {
            parts.push(format!(
                "makes {} undetectable",
                list(&self.no_longer_detectable)
            ));
        }
        if self.ambiguities_before != self.ambiguities_after {
            parts.push(format!(
                "ambiguities {} → {}",
                list(&self.ambiguities_before),
                list(&self.ambiguities_after)
            ));
        }
        if !self.added.is_empty() {
            parts.push(format!("adds faults {}", list(&self.added)));
        }
        if !self.removed.is_empty() {
            parts.push(format!("removes faults {}", list(&self.removed)));
        }
        write!(f, "{}", parts.join("; "))
    }
}

impl fmt::Display for IsolabilityReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{:<8} {:<10} {:<8}", "fault", "detectable", "isolable")?;
        for (i, l) in self.faults.iter().enumerate() {
            let yn = |b: bool| if b { "yes" } else { "no" };
            writeln!(
                f,
                "{:<8} {:<10} {:<8}",
                l,
                yn(self.detectable[i]),
                yn(self.isolable[i])
            )?;
        }
        write!(f, "ambiguities: {}", list(&self.ambiguities()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::residuals::{FaultHypothesis, FaultSite};
    use Expect::{Either, Fires, Quiet};

    fn table(cells: Vec<Vec<Expect>>) -> SignatureTable {
        let n = cells.len();
        SignatureTable {
            faults: (0..n)
                .map(|i| FaultHypothesis {
                    label: format!("F{i}"),
                    site: FaultSite::Sensor(i),
                })
                .collect(),
            residuals: (0..cells[0].len()).map(|r| format!("r{r}")).collect(),
            cells,
        }
    }

    #[test]
    fn equal_columns_are_ambiguous_and_either_never_distinguishes() {
        let t = table(vec![
            vec![Fires, Fires, Quiet],
            vec![Fires, Fires, Quiet],
            vec![Quiet, Either, Fires],
            vec![Quiet, Either, Quiet],
            vec![Either, Quiet, Quiet],
        ]);
        let r = IsolabilityReport::of(&t);
        assert_eq!(r.detectable, [true, true, true, false, false]);
        assert_eq!(r.isolable, [false, false, true, false, false]);
        // F3 and F4 differ only where an Either sits: not distinguishable.
        assert!(!r.distinguishable[3][4]);
        assert_eq!(r.class_labels(), ["F0|F1", "F2", "F3|F4"]);
        assert_eq!(r.ambiguities(), ["F0|F1", "F3|F4"]);
        assert_eq!(r.isolable_faults(), ["F2"]);
        assert_eq!(r.undetectable_faults(), ["F3", "F4"]);
    }

    #[test]
    fn diff_names_what_a_new_residual_changes() {
        let before = IsolabilityReport::of(&table(vec![vec![Fires], vec![Fires], vec![Quiet]]));
        let after = IsolabilityReport::of(&table(vec![
            vec![Fires, Fires],
            vec![Fires, Quiet],
            vec![Quiet, Fires],
        ]));
        let d = before.diff(&after);
        assert_eq!(d.now_isolable, ["F0", "F1", "F2"]);
        assert_eq!(d.now_detectable, ["F2"]);
        assert_eq!(d.ambiguities_before, ["F0|F1"]);
        assert!(d.ambiguities_after.is_empty());
        assert!(!d.is_empty());
        assert!(before.diff(&before).is_empty());
        assert_eq!(before.diff(&before).to_string(), "no change");
        assert!(d.to_string().contains("makes F0, F1, F2 isolable"), "{d}");
    }
}
