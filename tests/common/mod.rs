//! Helpers shared by the integration tests; each test binary uses the part it needs.
#![allow(dead_code)]

use anyhow::{Result, ensure};
use flatbed::record::Records;
use std::path::{Path, PathBuf};

/// The topics a run's MCAP log has one message per tick on, by the names users' tools read.
pub const PER_TICK_TOPICS: [&str; 9] = [
    "/state/true",
    "/measurements",
    "/state/used",
    "/reference",
    "/inputs",
    "/residuals",
    "/decision",
    "/reconfiguration",
    "/fault_truth",
];

/// A scratch directory removed on drop, named after the test binary, the process and `name`.
pub struct TestDir(PathBuf);

impl TestDir {
    /// An empty scratch directory (a leftover of the same name is removed first).
    pub fn new(name: &str) -> Result<Self> {
        let dir = std::env::temp_dir().join(format!(
            "flatbed-{}-{}-{name}",
            env!("CARGO_CRATE_NAME"),
            std::process::id()
        ));
        if dir.exists() {
            std::fs::remove_dir_all(&dir)?;
        }
        std::fs::create_dir_all(&dir)?;
        Ok(Self(dir))
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.0
    }

    /// `file` inside the directory.
    pub fn join(&self, file: &str) -> PathBuf {
        self.0.join(file)
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The same header and the same values in every row, bit for bit. Non-finite values count as
/// equal: JSON has no NaN or ∞, so a log writes them as null and reads them back as NaN.
pub fn same_records(a: &Records, b: &Records) -> Result<()> {
    ensure!(a.header == b.header, "the headers differ");
    ensure!(a.rows() == b.rows(), "{} vs {} rows", a.rows(), b.rows());
    for i in 0..a.rows() {
        for (j, (x, y)) in a.row(i).iter().zip(b.row(i)).enumerate() {
            let same = x.to_bits() == y.to_bits() || (!x.is_finite() && !y.is_finite());
            ensure!(same, "row {i}, value {j}: {x} vs {y}");
        }
    }
    Ok(())
}

/// A shipped scenario (`assets/scenarios/NAME`) and its design (from its `ftc.thresholds` file
/// when it names one, else made now).
pub fn shipped(name: &str) -> (flatbed::scenario::Scenario, flatbed::design::FtcDesign) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenarios")
        .join(name);
    let sc = flatbed::scenario::Scenario::load(&path, &flatbed::systems::Registry::builtin())
        .expect("shipped scenario loads");
    let system = flatbed::systems::builtin_of(&sc).expect("built-in system");
    let design = flatbed::runner::design_for(system, &sc, Some(&path)).expect("design");
    (sc, design)
}
