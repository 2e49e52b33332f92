//! [`Records`]: a run's header and ticks in memory, in the layout of `timeseries.csv`, read by
//! typed accessors (a state by index, a residual by index) rather than by column name.

use super::{Recorder, RunHeader, Tick};
use crate::record::summary::RunSummary;
use anyhow::{Result, bail};

/// A run in memory: the header and one row per tick.
///
/// Row layout (also the CSV's column order): `t_s`, `true_<state>`…, `meas_<state>`…,
/// `used_<state>`…, `ref_<state>`…, `cmd_<input>`…, `applied_<input>`…, `ff_<input>`…, then per
/// residual `<r>`, `<r>_norm`, `<r>_threshold`, and `fired_mask`, `isolated_mask`,
/// `reconfigured`. `Records::default()` is an empty recorder whose header the run sets.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Records {
    /// What the run is.
    pub header: RunHeader,
    /// Row-major values, [`width`](Self::width) per row.
    data: Vec<f64>,
}

/// Named groups of state columns, in row order.
const STATE_GROUPS: [&str; 4] = ["true_", "meas_", "used_", "ref_"];
/// Named groups of input columns, in row order.
const INPUT_GROUPS: [&str; 3] = ["cmd_", "applied_", "ff_"];

/// When the FTC layer's decisions happened, read back from the ticks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Events {
    /// First tick with a firing residual, s.
    pub detection_t_s: Option<f64>,
    /// First tick with a non-empty isolation result, s.
    pub isolation_t_s: Option<f64>,
    /// The last isolation mask.
    pub isolated: u64,
    /// First tick with a reconfiguration in force, s.
    pub reconfiguration_t_s: Option<f64>,
    /// Residuals that fired at or after the first fault onset (bit mask).
    pub fired_after_onset: u64,
}

/// Largest |normalised residual| per residual from the decision start on, split at the first
/// fault onset (as the loop's summary accumulates them).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Peaks {
    /// Before the onset (every tick without a fault), dimensionless.
    pub before_onset: Vec<f64>,
    /// At and after the onset, dimensionless.
    pub after_onset: Vec<f64>,
}

impl Records {
    /// Empty records of a run.
    pub fn new(header: RunHeader) -> Self {
        Self {
            header,
            data: Vec::new(),
        }
    }

    /// Records from a header and row-major values; the row width must match the header.
    pub fn from_rows(header: RunHeader, data: Vec<f64>) -> Result<Self> {
        let r = Self::new(header);
        if !data.len().is_multiple_of(r.width()) {
            bail!(
                "{} values are not a whole number of rows of {} columns",
                data.len(),
                r.width()
            );
        }
        Ok(Self { data, ..r })
    }

    fn nx(&self) -> usize {
        self.header.states.len()
    }
    fn nu(&self) -> usize {
        self.header.inputs.len()
    }
    fn nr(&self) -> usize {
        self.header.residuals.len()
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        1 + 4 * self.nx() + 3 * self.nu() + 3 * self.nr() + 3
    }

    /// Number of ticks.
    pub fn rows(&self) -> usize {
        self.data.len() / self.width()
    }

    /// Column names, in row order (the CSV header).
    pub fn columns(&self) -> Vec<String> {
        let mut c = vec!["t_s".to_string()];
        for g in STATE_GROUPS {
            c.extend(self.header.states.iter().map(|s| format!("{g}{}", s.name)));
        }
        for g in INPUT_GROUPS {
            c.extend(self.header.inputs.iter().map(|s| format!("{g}{}", s.name)));
        }
        for r in &self.header.residuals {
            c.extend([
                r.name.clone(),
                format!("{}_norm", r.name),
                format!("{}_threshold", r.name),
            ]);
        }
        c.extend(["fired_mask", "isolated_mask", "reconfigured"].map(String::from));
        c
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.width();
        &self.data[i * w..(i + 1) * w]
    }

    /// Every row.
    pub fn iter_rows(&self) -> std::slice::ChunksExact<'_, f64> {
        self.data.chunks_exact(self.width())
    }

    fn column(&self, c: usize) -> Vec<f64> {
        self.iter_rows().map(|r| r[c]).collect()
    }

    /// Column of state `k` in group `g` (0 true, 1 measured, 2 used, 3 reference).
    fn state_col(&self, g: usize, k: usize) -> usize {
        1 + g * self.nx() + k
    }
    fn input_col(&self, g: usize, l: usize) -> usize {
        1 + 4 * self.nx() + g * self.nu() + l
    }
    fn residual_col(&self, i: usize, j: usize) -> usize {
        1 + 4 * self.nx() + 3 * self.nu() + 3 * i + j
    }
    fn mask_col(&self, j: usize) -> usize {
        1 + 4 * self.nx() + 3 * self.nu() + 3 * self.nr() + j
    }

    /// Time of every tick, s.
    pub fn t(&self) -> Vec<f64> {
        self.column(0)
    }
    /// True state `k` per tick.
    pub fn true_state(&self, k: usize) -> Vec<f64> {
        self.column(self.state_col(0, k))
    }
    /// Measured state `k`.
    pub fn measured(&self, k: usize) -> Vec<f64> {
        self.column(self.state_col(1, k))
    }
    /// State `k` as given to the controller.
    pub fn used(&self, k: usize) -> Vec<f64> {
        self.column(self.state_col(2, k))
    }
    /// Reference of state `k`.
    pub fn reference(&self, k: usize) -> Vec<f64> {
        self.column(self.state_col(3, k))
    }
    /// True state `k` at row `i`.
    pub fn true_at(&self, i: usize, k: usize) -> f64 {
        self.row(i)[self.state_col(0, k)]
    }
    /// Reference of state `k` at row `i`.
    pub fn reference_at(&self, i: usize, k: usize) -> f64 {
        self.row(i)[self.state_col(3, k)]
    }
    /// Commanded input `l`.
    pub fn command(&self, l: usize) -> Vec<f64> {
        self.column(self.input_col(0, l))
    }
    /// Applied input `l`.
    pub fn applied(&self, l: usize) -> Vec<f64> {
        self.column(self.input_col(1, l))
    }
    /// Feedforward input `l`.
    pub fn feedforward(&self, l: usize) -> Vec<f64> {
        self.column(self.input_col(2, l))
    }
    /// Raw residual `i`.
    pub fn residual(&self, i: usize) -> Vec<f64> {
        self.column(self.residual_col(i, 0))
    }
    /// Residual `i` divided by its threshold.
    pub fn normalised(&self, i: usize) -> Vec<f64> {
        self.column(self.residual_col(i, 1))
    }
    /// Normalised residual `i` at row `row`.
    pub fn normalised_at(&self, row: usize, i: usize) -> f64 {
        self.row(row)[self.residual_col(i, 1)]
    }
    /// Raw residual `i` at row `row`.
    pub fn residual_at(&self, row: usize, i: usize) -> f64 {
        self.row(row)[self.residual_col(i, 0)]
    }
    /// Threshold of residual `i` at row `row`.
    pub fn threshold_at(&self, row: usize, i: usize) -> f64 {
        self.row(row)[self.residual_col(i, 2)]
    }
    /// Firing residuals at row `i` (bit mask).
    pub fn fired_at(&self, i: usize) -> u64 {
        self.row(i)[self.mask_col(0)] as u64
    }
    /// Isolation mask at row `i`.
    pub fn isolated_at(&self, i: usize) -> u64 {
        self.row(i)[self.mask_col(1)] as u64
    }
    /// Whether a reconfiguration is in force at row `i`.
    pub fn reconfigured_at(&self, i: usize) -> bool {
        self.row(i)[self.mask_col(2)] != 0.0
    }

    /// The FTC layer's decisions, read back from the ticks.
    pub fn events(&self) -> Events {
        let onset = self.header.first_fault_onset_s();
        let mut e = Events::default();
        for i in 0..self.rows() {
            let t = self.row(i)[0];
            let fired = self.fired_at(i);
            if fired != 0 && e.detection_t_s.is_none() {
                e.detection_t_s = Some(t);
            }
            if onset.is_some_and(|o| t >= o) {
                e.fired_after_onset |= fired;
            }
            let iso = self.isolated_at(i);
            if iso != 0 {
                e.isolation_t_s.get_or_insert(t);
                e.isolated = iso;
            }
            if self.reconfigured_at(i) {
                e.reconfiguration_t_s.get_or_insert(t);
            }
        }
        e
    }

    /// Hands the header and every recorded tick to `recorder`, as the run did (its
    /// [`finish`](Recorder::finish) is the caller's, with the run's summary).
    pub fn replay_into(&self, recorder: &mut dyn Recorder) -> Result<()> {
        recorder.start(&self.header)?;
        let (nx, nu, nr) = (self.nx(), self.nu(), self.nr());
        let (mut res, mut norm, mut thr) = (vec![0.0; nr], vec![0.0; nr], vec![0.0; nr]);
        for i in 0..self.rows() {
            let row = self.row(i);
            let state = |g: usize| &row[self.state_col(g, 0)..self.state_col(g, 0) + nx];
            let input = |g: usize| &row[self.input_col(g, 0)..self.input_col(g, 0) + nu];
            for r in 0..nr {
                res[r] = row[self.residual_col(r, 0)];
                norm[r] = row[self.residual_col(r, 1)];
                thr[r] = row[self.residual_col(r, 2)];
            }
            recorder.tick(&Tick {
                t_s: row[0],
                x_true: state(0),
                y: state(1),
                x_used: state(2),
                x_ref: state(3),
                u_cmd: input(0),
                u_applied: input(1),
                u_ff: input(2),
                residuals: &res,
                normalised: &norm,
                thresholds: &thr,
                fired: self.fired_at(i),
                isolated: self.isolated_at(i),
                reconfigured: self.reconfigured_at(i),
            })?;
        }
        Ok(())
    }

    /// The normalised residuals' peaks, read back from the ticks.
    pub fn peaks(&self) -> Peaks {
        let nr = self.nr();
        let mut p = Peaks {
            before_onset: vec![0.0; nr],
            after_onset: vec![0.0; nr],
        };
        let onset = self.header.first_fault_onset_s();
        for row in 0..self.rows() {
            let t = self.row(row)[0];
            if t < self.header.decision_start_s {
                continue;
            }
            let peaks = if onset.is_some_and(|o| t >= o) {
                &mut p.after_onset
            } else {
                &mut p.before_onset
            };
            for (i, peak) in peaks.iter_mut().enumerate() {
                *peak = f64::max(*peak, self.normalised_at(row, i).abs());
            }
        }
        p
    }

    /// Time of the last tick, s (0 without ticks).
    pub fn t_end_s(&self) -> f64 {
        self.rows().checked_sub(1).map_or(0.0, |i| self.row(i)[0])
    }

    /// Appends one row of values (CSV reading).
    pub(super) fn push_row(&mut self, row: &[f64]) -> Result<()> {
        if row.len() != self.width() {
            bail!("row of {} values, expected {}", row.len(), self.width());
        }
        self.data.extend_from_slice(row);
        Ok(())
    }
}

impl Recorder for Records {
    fn start(&mut self, header: &RunHeader) -> Result<()> {
        self.header = header.clone();
        self.data.clear();
        Ok(())
    }

    fn tick(&mut self, k: &Tick<'_>) -> Result<()> {
        let d = &mut self.data;
        d.push(k.t_s);
        for v in k.vectors() {
            d.extend_from_slice(v);
        }
        for i in 0..k.residuals.len() {
            d.extend([k.residuals[i], k.normalised[i], k.thresholds[i]]);
        }
        d.extend([
            k.fired as f64,
            k.isolated as f64,
            if k.reconfigured { 1.0 } else { 0.0 },
        ]);
        Ok(())
    }

    fn finish(&mut self, _: &RunSummary) -> Result<()> {
        Ok(())
    }
}
