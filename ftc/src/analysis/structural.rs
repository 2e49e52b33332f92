//! Structural analysis: equations × unknowns, MSO sets, their fault signatures.

use crate::analysis::isolability::IsolabilityReport;
use crate::analysis::region::Region;
use crate::error::AnalysisError;
use crate::flat::Model;
use crate::residuals::{FaultHypothesis, FaultSite};
use crate::signature::{Expect, SignatureTable};
use num_dual::Dual64;
use std::fmt;

/// Largest number of equations or unknowns of a structural model (bit sets in a `u64`).
pub const MAX_STRUCTURE: usize = 64;

/// What an equation of the structural model is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EquationKind {
    /// ẋᵢ = fᵢ(x, u) for state i.
    Dynamic(usize),
    /// ẋᵢ = d/dt xᵢ for state i.
    Differential(usize),
    /// The sensor of state k: yₖ = xₖ + f_xₖ.
    Sensor(usize),
    /// The measured (commanded) input j: u_mⱼ = uⱼ + f_uⱼ.
    MeasuredInput(usize),
}

/// One equation of the structural model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Equation {
    /// Name, e.g. `"f:x1"`, `"d:x1"`, `"y:x1"`, `"m:u1"`.
    pub name: String,
    /// What it is.
    pub kind: EquationKind,
    /// The fault it carries (sensors and measured inputs), labelled `"F" + name`.
    pub fault: Option<FaultHypothesis>,
}

/// A bipartite structural model (equations × unknowns), its minimal structurally
/// overdetermined (MSO) sets, their fault signatures and the isolability they give.
///
/// The structural model of ẋ = f(x, u) with sensors and measured inputs:
///
/// ```text
/// f:xᵢ   ẋᵢ = fᵢ(x, u)        unknowns ẋᵢ and the xₖ, uⱼ with ∂fᵢ/∂xₖ, ∂fᵢ/∂uⱼ ≠ 0
/// d:xᵢ   ẋᵢ = d/dt xᵢ          unknowns xᵢ, ẋᵢ (differential constraint)
/// y:xₖ   yₖ = xₖ + f_xₖ        unknown xₖ; fault Fxₖ (sensor)
/// m:uⱼ   u_mⱼ = uⱼ + f_uⱼ      unknown uⱼ (the applied input); fault Fuⱼ (actuator)
/// ```
///
/// The sparsity of f comes from its AD Jacobian, the union of the non-zeros over sample points
/// of an operating region (a derivative that vanishes at one point only is still seen).
///
/// A set of equations is structurally overdetermined when its Dulmage–Mendelsohn
/// overdetermined part M⁺ (the equations reachable by alternating paths from the equations a
/// maximum matching leaves unmatched) is non-empty; its redundancy is φ(M) = |M⁺| − |var(M⁺)|.
/// An MSO set is a proper structurally overdetermined (PSO, M = M⁺) set with φ = 1. They are
/// found with the algorithm of Krysander, Åslund and Nyberg (IEEE SMC-A 38(1), 2008): in a PSO
/// set S with φ(S) > 1, removing any equation e leaves the PSO set (S \ {e})⁺ = S \ E(e) of
/// redundancy φ(S) − 1, where E(e) is e's equivalence class; every MSO set in S is a union of
/// classes and misses at least one. Removing the removable classes C₁, C₂, … in turn, the branch
/// of Cᵢ may no longer remove C₁ … Cᵢ₋₁, so every MSO set is found exactly once. Cost: per
/// visited PSO set of s equations, s maximum matchings of O(s·|X|) each; the number of visited
/// sets is at most the number of PSO sets (exponential in the redundancy in the worst case) and
/// in practice close to the number of MSO sets. Equations and unknowns are bit sets of at most 64.
///
/// Each MSO set is a candidate residual (a parity relation): fault f can fire it when f's
/// equation belongs to it. The resulting signature table is read with the same rules as any
/// other ([`IsolabilityReport`]); [`StructuralAnalysis::isolable_from`] gives the stricter
/// reading without exoneration (f isolable from g when some MSO set contains f's equation and not
/// g's).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StructuralModel {
    /// The equations: dynamics, differential constraints, sensors, measured inputs.
    pub equations: Vec<Equation>,
    /// The unknowns: states x, their derivatives ẋ (named `"d" + name`), applied inputs u.
    pub unknowns: Vec<String>,
    /// `incidence[e]`: bit v set when equation e reads unknown v.
    incidence: Vec<u64>,
}

fn bit(i: usize) -> u64 {
    1u64 << i
}

/// Indices of the set bits, lowest first.
fn members(mut set: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        if set == 0 {
            None
        } else {
            let i = set.trailing_zeros() as usize;
            set &= set - 1;
            Some(i)
        }
    })
}

impl StructuralModel {
    /// The structural model of `model` with the states in `sensors` measured and the inputs in
    /// `measured_inputs` known, the sparsity of f taken at `samples` points of `region` (seeded
    /// with `seed`).
    pub fn from_model<M: Model<NX, NU>, const NX: usize, const NU: usize>(
        model: &M,
        region: &Region<NX, NU>,
        samples: usize,
        seed: u64,
        sensors: &[usize],
        measured_inputs: &[usize],
    ) -> Result<Self, AnalysisError> {
        region.validate()?;
        for (what, list, count) in [("states", sensors, NX), ("inputs", measured_inputs, NU)] {
            for (i, &k) in list.iter().enumerate() {
                if k >= count || list[..i].contains(&k) {
                    return Err(AnalysisError::BadIndex {
                        what,
                        index: k,
                        count,
                    });
                }
            }
        }
        let n_unknowns = 2 * NX + NU;
        let n_equations = 2 * NX + sensors.len() + measured_inputs.len();
        for (what, size) in [("unknowns", n_unknowns), ("equations", n_equations)] {
            if size > MAX_STRUCTURE {
                return Err(AnalysisError::TooLarge {
                    what,
                    size,
                    max: MAX_STRUCTURE,
                });
            }
        }
        // Unknowns: x (0..NX), ẋ (NX..2NX), u (2NX..2NX + NU).
        let dx_of = |i| NX + i;
        // Column `col` of ∂f/∂(x, u) as an unknown.
        let unknown_of = |col: usize| if col < NX { col } else { 2 * NX + col - NX };
        // Sparsity of f: ∂fᵢ/∂(x, u) non-zero (or not a number) at any sample.
        let mut dynamic = [0u64; NX];
        for (i, inc) in dynamic.iter_mut().enumerate() {
            *inc = bit(dx_of(i));
        }
        for s in region.samples(samples.max(1), 1, seed) {
            for col in 0..NX + NU {
                let seed_of = |k: usize, v: f64| Dual64::new(v, f64::from(k == col));
                let x: [Dual64; NX] = std::array::from_fn(|i| seed_of(i, s.x[i]));
                let u: [Dual64; NU] = std::array::from_fn(|j| seed_of(NX + j, s.u[j]));
                for (inc, fi) in dynamic.iter_mut().zip(model.f(&x, &u)) {
                    if fi.eps != 0.0 || fi.eps.is_nan() {
                        *inc |= bit(unknown_of(col));
                    }
                }
            }
        }
        let states = model.state_names();
        let inputs = model.input_names();
        let mut unknowns: Vec<String> = states.iter().map(|s| s.to_string()).collect();
        unknowns.extend(states.iter().map(|s| format!("d{s}")));
        unknowns.extend(inputs.iter().map(|s| s.to_string()));
        let mut equations = Vec::new();
        let mut incidence = Vec::new();
        for (i, (name, inc)) in states.iter().zip(dynamic).enumerate() {
            equations.push(Equation {
                name: format!("f:{name}"),
                kind: EquationKind::Dynamic(i),
                fault: None,
            });
            incidence.push(inc);
        }
        for (i, name) in states.iter().enumerate() {
            equations.push(Equation {
                name: format!("d:{name}"),
                kind: EquationKind::Differential(i),
                fault: None,
            });
            incidence.push(bit(i) | bit(dx_of(i)));
        }
        for &k in sensors {
            equations.push(Equation {
                name: format!("y:{}", states[k]),
                kind: EquationKind::Sensor(k),
                fault: Some(FaultHypothesis {
                    label: format!("F{}", states[k]),
                    site: FaultSite::Sensor(k),
                }),
            });
            incidence.push(bit(k));
        }
        for &j in measured_inputs {
            equations.push(Equation {
                name: format!("m:{}", inputs[j]),
                kind: EquationKind::MeasuredInput(j),
                fault: Some(FaultHypothesis {
                    label: format!("F{}", inputs[j]),
                    site: FaultSite::Actuator(j),
                }),
            });
            incidence.push(bit(2 * NX + j));
        }
        Ok(Self {
            equations,
            unknowns,
            incidence,
        })
    }

    /// Every equation, as a bit set.
    pub fn all(&self) -> u64 {
        match self.equations.len() {
            MAX_STRUCTURE => u64::MAX,
            n => bit(n) - 1,
        }
    }

    /// Names of the unknowns equation `e` reads.
    pub fn reads(&self, e: usize) -> Vec<&str> {
        members(self.incidence[e])
            .map(|v| self.unknowns[v].as_str())
            .collect()
    }

    /// Names of the equations in `set`.
    pub fn names(&self, set: u64) -> Vec<&str> {
        members(set)
            .map(|e| self.equations[e].name.as_str())
            .collect()
    }

    /// The unknowns the equations of `set` read, as a bit set.
    pub fn variables(&self, set: u64) -> u64 {
        members(set).fold(0, |acc, e| acc | self.incidence[e])
    }

    /// The overdetermined part M⁺ of the equations `set`: those reachable by alternating paths
    /// from the equations a maximum matching leaves unmatched.
    pub fn overdetermined(&self, set: u64) -> u64 {
        let mut eq_of_var = [usize::MAX; MAX_STRUCTURE];
        let mut unmatched = 0u64;
        for e in members(set) {
            let mut seen = 0u64;
            if !self.augment(e, &mut seen, &mut eq_of_var) {
                unmatched |= bit(e);
            }
        }
        let mut reached = unmatched;
        let mut stack: Vec<usize> = members(unmatched).collect();
        while let Some(e) = stack.pop() {
            for v in members(self.incidence[e]) {
                let e2 = eq_of_var[v];
                if e2 != usize::MAX && reached & bit(e2) == 0 {
                    reached |= bit(e2);
                    stack.push(e2);
                }
            }
        }
        reached
    }

    /// Kuhn's augmenting path from equation `e`.
    fn augment(&self, e: usize, seen: &mut u64, eq_of_var: &mut [usize; MAX_STRUCTURE]) -> bool {
        for v in members(self.incidence[e]) {
            if *seen & bit(v) != 0 {
                continue;
            }
            *seen |= bit(v);
            if eq_of_var[v] == usize::MAX || self.augment(eq_of_var[v], seen, eq_of_var) {
                eq_of_var[v] = e;
                return true;
            }
        }
        false
    }

    /// Structural redundancy φ(M) = |M⁺| − |var(M⁺)| of the equations `set`.
    pub fn redundancy(&self, set: u64) -> usize {
        let plus = self.overdetermined(set);
        (plus.count_ones() - self.variables(plus).count_ones()) as usize
    }

    /// The MSO sets, as bit sets of equations, in increasing order of their bit patterns.
    pub fn mso_sets(&self) -> Vec<u64> {
        let mut out = Vec::new();
        let start = self.overdetermined(self.all());
        if start != 0 {
            self.find_mso(start, start, &mut out);
        }
        out.sort_unstable();
        out
    }

    /// The MSO sets M ⊆ `s` (a PSO set) with s \ M ⊆ `removable`.
    fn find_mso(&self, s: u64, removable: u64, out: &mut Vec<u64>) {
        if self.redundancy(s) == 1 {
            out.push(s);
            return;
        }
        let mut rest = s;
        let mut allowed = removable;
        while rest != 0 {
            let e = rest.trailing_zeros() as usize;
            let class = s & !self.overdetermined(s & !bit(e));
            rest &= !class;
            if class & !removable != 0 {
                continue;
            }
            allowed &= !class;
            self.find_mso(s & !class, allowed & !class, out);
        }
    }

    /// MSO sets, their fault signatures and the isolability they give.
    pub fn analyse(&self) -> StructuralAnalysis {
        let msos = self.mso_sets();
        let faulty: Vec<(usize, &FaultHypothesis)> = self
            .equations
            .iter()
            .enumerate()
            .filter_map(|(e, eq)| eq.fault.as_ref().map(|f| (e, f)))
            .collect();
        let table = SignatureTable {
            faults: faulty.iter().map(|(_, f)| (*f).clone()).collect(),
            residuals: (1..=msos.len()).map(|i| format!("MSO{i}")).collect(),
            cells: faulty
                .iter()
                .map(|&(e, _)| {
                    msos.iter()
                        .map(|m| {
                            if m & bit(e) != 0 {
                                Expect::Fires
                            } else {
                                Expect::Quiet
                            }
                        })
                        .collect()
                })
                .collect(),
        };
        let isolable_from = faulty
            .iter()
            .map(|&(e, _)| {
                faulty
                    .iter()
                    .map(|&(g, _)| {
                        g != e && msos.iter().any(|m| m & bit(e) != 0 && m & bit(g) == 0)
                    })
                    .collect()
            })
            .collect();
        let report = IsolabilityReport::of(&table);
        StructuralAnalysis {
            msos: msos
                .iter()
                .map(|&m| self.names(m).into_iter().map(str::to_string).collect())
                .collect(),
            table,
            report,
            isolable_from,
        }
    }
}

/// The result of [`StructuralModel::analyse`].
#[derive(Debug, Clone, PartialEq)]
pub struct StructuralAnalysis {
    /// The MSO sets, by equation names.
    pub msos: Vec<Vec<String>>,
    /// Rows: the faults (sensors, then measured inputs); columns: `MSO1`, `MSO2`, …; `Fires`
    /// where the fault's equation is in the MSO set.
    pub table: SignatureTable,
    /// The table read with [`IsolabilityReport::of`] (matching of signatures, i.e. with
    /// exoneration).
    pub report: IsolabilityReport,
    /// `isolable_from[f][g]`: some MSO set contains f's equation and not g's (isolability
    /// without exoneration); rows and columns in `table.faults` order.
    pub isolable_from: Vec<Vec<bool>>,
}

impl StructuralAnalysis {
    /// Faults isolable from every other fault without exoneration.
    pub fn strongly_isolable(&self) -> Vec<bool> {
        self.isolable_from
            .iter()
            .enumerate()
            .map(|(f, row)| {
                self.report.detectable[f] && row.iter().enumerate().all(|(g, &i)| g == f || i)
            })
            .collect()
    }
}

impl fmt::Display for StructuralAnalysis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} MSO sets:", self.msos.len())?;
        for (i, m) in self.msos.iter().enumerate() {
            writeln!(f, "  MSO{:<3} {{{}}}", i + 1, m.join(", "))?;
        }
        writeln!(
            f,
            "fault signatures (1: the fault's equation is in the MSO set):"
        )?;
        for (fault, row) in self.table.faults.iter().zip(&self.table.cells) {
            let cells: String = row.iter().map(|&e| SignatureTable::symbol(e)).collect();
            writeln!(f, "  {:<6} {cells}", fault.label)?;
        }
        write!(f, "{}", self.report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flat::Scalar;

    /// Two tanks in series, ẋ1 = u − √x1, ẋ2 = √x1 − √x2, both levels measured.
    struct TwoTanks;
    impl Model<2, 1> for TwoTanks {
        fn state_names(&self) -> [&'static str; 2] {
            ["x1", "x2"]
        }
        fn input_names(&self) -> [&'static str; 1] {
            ["u"]
        }
        fn state_units(&self) -> [&'static str; 2] {
            ["m", "m"]
        }
        fn input_units(&self) -> [&'static str; 1] {
            ["m/s"]
        }
        fn f<T: Scalar>(&self, x: &[T; 2], u: &[T; 1]) -> [T; 2] {
            [u[0] - x[0].sqrt(), x[0].sqrt() - x[1].sqrt()]
        }
    }

    fn region() -> Region<2, 1> {
        Region {
            x_min: [0.2, 0.1],
            x_max: [0.6, 0.5],
            u_min: [0.1],
            u_max: [0.9],
            u_rate_max: [0.0],
        }
    }

    #[test]
    fn sparsity_and_overdetermined_part() {
        let m =
            StructuralModel::from_model(&TwoTanks, &region(), 3, 1, &[0, 1], &[0]).expect("model");
        assert_eq!(m.reads(0), ["x1", "dx1", "u"]);
        assert_eq!(m.reads(1), ["x1", "x2", "dx2"]);
        // 7 equations, 5 unknowns: redundancy 2 overall.
        assert_eq!(m.redundancy(m.all()), 2);
        assert_eq!(m.overdetermined(m.all()), m.all());
        // Sensor of x2 alone with its differential constraint: just determined, not overdetermined.
        let set = bit(3) | bit(5);
        assert_eq!(m.overdetermined(set), 0);
    }

    #[test]
    fn two_tanks_have_three_mso_sets_and_isolable_faults() {
        let m =
            StructuralModel::from_model(&TwoTanks, &region(), 3, 1, &[0, 1], &[0]).expect("model");
        let a = m.analyse();
        // {f:x1, d:x1, y:x1, m:u}, {f:x2, d:x2, y:x1, y:x2} and their combination without y:x1
        // is impossible (x1 needed), so the third is {f:x1, f:x2, d:x1, d:x2, y:x2, m:u}.
        let mut sets: Vec<Vec<String>> = a.msos.clone();
        sets.sort();
        assert_eq!(sets.len(), 3, "{a}");
        for s in &a.msos {
            let eqs: u64 = s
                .iter()
                .map(|n| bit(m.equations.iter().position(|e| &e.name == n).expect("name")))
                .fold(0, |x, b| x | b);
            assert_eq!(m.redundancy(eqs), 1);
            assert_eq!(m.overdetermined(eqs), eqs);
        }
        assert!(a.report.isolable.iter().all(|&i| i), "{a}");
        assert!(a.strongly_isolable().iter().all(|&i| i), "{a}");
    }
}
