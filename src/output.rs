//! Writing output files without ever leaving a half-written file under the final name.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary name a file is written under before it is renamed into place.
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating directory {}", dir.display()))?;
    }
    let tmp = temp_path(path);
    let mut f =
        std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    f.write_all(bytes)
        .with_context(|| format!("writing {}", tmp.display()))?;
    f.sync_all()
        .with_context(|| format!("flushing {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// A run's output directory, written whole: everything goes into a sibling `<dir>.partial`,
/// which [`commit`](Self::commit) renames over `<dir>` (the previous outputs are moved aside to
/// `<dir>.old` and removed after the rename). Dropped without a commit — an error mid-run — it
/// removes the partial directory, so the previous complete outputs stay as they were; a killed
/// run leaves them too (its `.partial` is removed by the next run).
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    partial: PathBuf,
    committed: bool,
}

fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_else(|| "out".into());
    name.push(suffix);
    path.with_file_name(name)
}

impl OutputDir {
    /// Starts writing the outputs of `target`.
    pub fn begin(target: &Path) -> Result<Self> {
        let partial = sibling(target, ".partial");
        if partial.exists() {
            std::fs::remove_dir_all(&partial)
                .with_context(|| format!("removing the stale {}", partial.display()))?;
        }
        std::fs::create_dir_all(&partial)
            .with_context(|| format!("creating directory {}", partial.display()))?;
        Ok(Self {
            target: target.to_path_buf(),
            partial,
            committed: false,
        })
    }

    /// Where the outputs are written until the commit.
    pub fn path(&self) -> &Path {
        &self.partial
    }

    /// Puts the outputs in place of the previous ones.
    pub fn commit(mut self) -> Result<()> {
        let old = sibling(&self.target, ".old");
        if old.exists() {
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("removing the stale {}", old.display()))?;
        }
        if self.target.exists() {
            std::fs::rename(&self.target, &old).with_context(|| {
                format!(
                    "moving the previous outputs {} aside",
                    self.target.display()
                )
            })?;
        }
        std::fs::rename(&self.partial, &self.target).with_context(|| {
            format!(
                "renaming {} to {}",
                self.partial.display(),
                self.target.display()
            )
        })?;
        self.committed = true;
        if old.exists() {
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("removing the previous outputs {}", old.display()))?;
        }
        Ok(())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.partial);
        }
    }
}
