//! `timeseries.csv`: the ticks as a table, written as the run goes (under a temporary name,
//! renamed when the run ends) and read back with the run's header.

use super::{Recorder, Records, RunHeader, Tick};
use crate::output::temp_path;
use crate::record::summary::RunSummary;
use anyhow::{Context, Result, bail};
use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes `timeseries.csv` one row per tick: the columns of [`Records`], numbers in Rust's
/// shortest round-trip form.
pub struct CsvRecorder {
    path: PathBuf,
    out: Option<BufWriter<std::fs::File>>,
    line: String,
}

impl CsvRecorder {
    /// A recorder that will write `path` (through `<path>.tmp`).
    pub fn new(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            out: None,
            line: String::new(),
        }
    }

    fn writer(&mut self) -> Result<&mut BufWriter<std::fs::File>> {
        self.out
            .as_mut()
            .with_context(|| format!("{}: written before the run started", self.path.display()))
    }
}

impl Recorder for CsvRecorder {
    fn start(&mut self, header: &RunHeader) -> Result<()> {
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating directory {}", dir.display()))?;
        }
        let tmp = temp_path(&self.path);
        let f =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut out = BufWriter::new(f);
        let columns = Records::new(header.clone()).columns();
        writeln!(out, "{}", columns.join(","))
            .with_context(|| format!("writing {}", tmp.display()))?;
        self.out = Some(out);
        Ok(())
    }

    fn tick(&mut self, k: &Tick<'_>) -> Result<()> {
        let mut line = std::mem::take(&mut self.line);
        line.clear();
        let _ = write!(line, "{}", k.t_s);
        for v in k.vectors() {
            for x in v {
                let _ = write!(line, ",{x}");
            }
        }
        for i in 0..k.residuals.len() {
            let _ = write!(
                line,
                ",{},{},{}",
                k.residuals[i], k.normalised[i], k.thresholds[i]
            );
        }
        let _ = writeln!(
            line,
            ",{},{},{}",
            k.fired as f64,
            k.isolated as f64,
            if k.reconfigured { 1.0 } else { 0.0 }
        );
        let path = self.path.clone();
        self.writer()?
            .write_all(line.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        self.line = line;
        Ok(())
    }

    fn finish(&mut self, _: &RunSummary) -> Result<()> {
        let tmp = temp_path(&self.path);
        let out = self
            .out
            .take()
            .with_context(|| format!("{}: finished before it started", self.path.display()))?;
        let f = out
            .into_inner()
            .map_err(std::io::IntoInnerError::into_error)
            .with_context(|| format!("flushing {}", tmp.display()))?;
        f.sync_all()
            .with_context(|| format!("flushing {}", tmp.display()))?;
        std::fs::rename(&tmp, &self.path)
            .with_context(|| format!("renaming {} to {}", tmp.display(), self.path.display()))
    }
}

impl Drop for CsvRecorder {
    /// A recorder dropped before [`finish`](Recorder::finish) (an error mid-run) removes its
    /// temporary file, so no partial table is left behind.
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(temp_path(&self.path));
        }
    }
}

/// Reads `timeseries.csv` written for `header`; its columns must be the header's.
pub fn read_csv(path: &Path, header: RunHeader) -> Result<Records> {
    let text = crate::limits::read_text(path, u64::MAX)?;
    let mut records = Records::new(header);
    let mut lines = text.lines();
    let expected = records.columns();
    let first = lines.next().unwrap_or_default();
    let got: Vec<&str> = first.split(',').collect();
    if got != expected {
        bail!(
            "{}: the columns do not match the run's header (expected {} columns starting {:?}, \
             got {} starting {:?})",
            path.display(),
            expected.len(),
            expected.iter().take(3).collect::<Vec<_>>(),
            got.len(),
            got.iter().take(3).collect::<Vec<_>>()
        );
    }
    let mut row = Vec::with_capacity(expected.len());
    for (i, line) in lines.enumerate() {
        row.clear();
        for v in line.split(',') {
            row.push(
                v.trim().parse::<f64>().with_context(|| {
                    format!("{}:{}: `{v}` is not a number", path.display(), i + 2)
                })?,
            );
        }
        records
            .push_row(&row)
            .with_context(|| format!("{}:{}", path.display(), i + 2))?;
    }
    Ok(records)
}
