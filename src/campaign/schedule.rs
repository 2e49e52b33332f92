//! The order runs are handed to workers: longest first, learned while the campaign runs.
//!
//! With the runs of a campaign spread over threads, the wall time is set by the last thread to
//! finish; handing out the longest runs first and the shortest last (LPT scheduling) keeps every
//! thread busy to the end. A run's cost is not known in advance (a Rapier quadrotor second costs
//! tens of three-tank seconds), so runs are grouped by what sets their cost — plant block,
//! fidelity and how many executions the row takes (faulty rows with reconfiguration on and off
//! run twice) — and each group's cost is measured on its first run:
//!
//! 1. while some group is unmeasured, the next run is the first run of the unmeasured group
//!    with the most ticks × executions (its *prior*), unless that group's first run is already
//!    being measured;
//! 2. then always the next run of the group with the highest mean measured cost per run.
//!
//! Within a group, runs go in index order. Workers pull runs one at a time ([`Schedule::next`]),
//! so a worker that finishes early takes the next run at once; nothing is split in advance.
//! The order only decides when a run executes, never what it computes: rows are the same in
//! any order.

use std::sync::Mutex;
use std::time::Duration;

/// One group of runs that cost about the same.
#[derive(Debug)]
struct Group {
    /// Runs not yet handed out, as positions in the caller's list, in reverse order (the next
    /// one is last).
    pending: Vec<usize>,
    /// Cost guess before any run finished: ticks × executions.
    prior: f64,
    /// Runs handed out and not yet finished.
    running: usize,
    /// Finished runs and their summed wall time.
    finished: usize,
    /// Summed wall time of the finished runs, s.
    spent_s: f64,
}

impl Group {
    /// Mean measured wall time per run, s (`None` before the first run finished).
    fn measured_s(&self) -> Option<f64> {
        (self.finished > 0).then(|| self.spent_s / self.finished as f64)
    }
}

/// A shared, thread-safe queue of runs in longest-first order (see the module doc).
#[derive(Debug)]
pub struct Schedule {
    groups: Mutex<Vec<Group>>,
    /// Group of each position in the caller's list.
    group_of: Vec<usize>,
}

impl Schedule {
    /// A schedule of `items` runs; `key(i)` is run `i`'s group and `prior(i)` its cost guess
    /// (ticks × executions). Runs with equal keys must have equal priors.
    pub fn new<K: PartialEq>(
        items: usize,
        key: impl Fn(usize) -> K,
        prior: impl Fn(usize) -> f64,
    ) -> Self {
        let mut keys: Vec<K> = Vec::new();
        let mut groups: Vec<Group> = Vec::new();
        let mut group_of = Vec::with_capacity(items);
        for i in 0..items {
            let k = key(i);
            let g = match keys.iter().position(|x| *x == k) {
                Some(g) => g,
                None => {
                    keys.push(k);
                    groups.push(Group {
                        pending: Vec::new(),
                        prior: prior(i),
                        running: 0,
                        finished: 0,
                        spent_s: 0.0,
                    });
                    groups.len() - 1
                }
            };
            groups[g].pending.push(i);
            group_of.push(g);
        }
        for g in &mut groups {
            g.pending.reverse();
        }
        Self {
            groups: Mutex::new(groups),
            group_of,
        }
    }

    /// The next run to execute (a position in the caller's list), or `None` when every run has
    /// been handed out.
    pub fn next(&self) -> Option<usize> {
        let mut groups = self.groups.lock().unwrap_or_else(|p| p.into_inner());
        let open = |g: &&Group| !g.pending.is_empty();
        // An unmeasured group nobody is measuring yet: the one with the largest prior.
        let probe = groups
            .iter()
            .enumerate()
            .filter(|(_, g)| open(g) && g.finished == 0 && g.running == 0)
            .max_by(|(_, a), (_, b)| a.prior.total_cmp(&b.prior))
            .map(|(i, _)| i);
        // Else the costliest group: measured mean, or the prior of one still being measured
        // (measured costs are seconds, priors ticks; a group being measured is taken only when
        // no measured group has runs left).
        let pick = probe.or_else(|| {
            groups
                .iter()
                .enumerate()
                .filter(|(_, g)| open(g))
                .max_by(|(_, a), (_, b)| {
                    let rank =
                        |g: &Group| (g.measured_s().is_some(), g.measured_s().unwrap_or(g.prior));
                    let (ka, va) = rank(a);
                    let (kb, vb) = rank(b);
                    ka.cmp(&kb).then(va.total_cmp(&vb))
                })
                .map(|(i, _)| i)
        })?;
        let g = &mut groups[pick];
        g.running += 1;
        g.pending.pop()
    }

    /// Records that run `item` (handed out by [`next`](Self::next)) took `spent`.
    pub fn finished(&self, item: usize, spent: Duration) {
        let mut groups = self.groups.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(g) = self.group_of.get(item).and_then(|&g| groups.get_mut(g)) {
            g.running = g.running.saturating_sub(1);
            g.finished += 1;
            g.spent_s += spent.as_secs_f64();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs 0..6 in groups a (0, 2, 4: prior 1), b (1, 3: prior 5), c (5: prior 3).
    fn abc() -> Schedule {
        let keys = ['a', 'b', 'a', 'b', 'a', 'c'];
        let prior = |i: usize| match keys[i] {
            'a' => 1.0,
            'b' => 5.0,
            _ => 3.0,
        };
        Schedule::new(keys.len(), |i| keys[i], prior)
    }

    #[test]
    fn every_run_is_handed_out_exactly_once() {
        let s = abc();
        let mut seen = Vec::new();
        while let Some(i) = s.next() {
            seen.push(i);
            s.finished(i, Duration::from_millis(1));
        }
        seen.sort_unstable();
        assert_eq!(seen, [0, 1, 2, 3, 4, 5]);
    }

    #[test]
    fn each_group_is_measured_first_then_the_costliest_group_goes_first() {
        let s = abc();
        // Probes by prior: b (5), c (3), a (1), each group's first run.
        let probes: Vec<usize> = (0..3).map(|_| s.next().expect("run")).collect();
        assert_eq!(probes, [1, 5, 0]);
        // Measured: a is the costliest per run, then b.
        s.finished(1, Duration::from_millis(20));
        s.finished(5, Duration::from_millis(5));
        s.finished(0, Duration::from_millis(50));
        let rest: Vec<usize> = std::iter::from_fn(|| s.next()).collect();
        assert_eq!(rest, [2, 4, 3]);
    }

    #[test]
    fn a_group_being_measured_is_not_probed_twice() {
        let s = Schedule::new(3, |_| 0, |_| 1.0);
        assert_eq!(s.next(), Some(0));
        // Nothing measured yet and nothing else to do: the group's next run.
        assert_eq!(s.next(), Some(1));
    }
}
