//! Writing output files without ever leaving a half-written file under the final name.

use anyhow::{Context, Result, bail};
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

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename. Only a
/// regular file (or nothing) at `path` is replaced: a directory, a device such as `/dev/full`
/// or a path without a file name (`/`) is an error, and the temporary file is removed after
/// any error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if !matches!(
        path.components().next_back(),
        Some(std::path::Component::Normal(_))
    ) {
        bail!("{}: not a file name to write", path.display());
    }
    if let Ok(meta) = std::fs::metadata(path)
        && !meta.is_file()
    {
        bail!(
            "{}: exists and is not a regular file; not replaced",
            path.display()
        );
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating directory {}", dir.display()))?;
    }
    let tmp = temp_path(path);
    let written = (|| {
        let mut f =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        f.write_all(bytes)
            .with_context(|| format!("writing {}", tmp.display()))?;
        f.sync_all()
            .with_context(|| format!("flushing {}", tmp.display()))?;
        std::fs::rename(&tmp, path)
            .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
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

/// The file every complete run's outputs hold: an existing directory without it is not replaced
/// (it is not a run's outputs).
pub const RUN_MARKER: &str = "summary.json";

impl OutputDir {
    /// Starts writing the outputs of `target`: a directory to create, or the outputs of an
    /// earlier run (holding [`RUN_MARKER`]) to replace. Anything else there — a file, a
    /// directory of other files, `.` or `/` — is an error before anything is written.
    pub fn begin(target: &Path) -> Result<Self> {
        if !matches!(
            target.components().next_back(),
            Some(std::path::Component::Normal(_))
        ) {
            bail!(
                "output directory `{}`: name a directory to create or replace, not `.`, `..` or \
                 `/`",
                target.display()
            );
        }
        if let Ok(meta) = std::fs::symlink_metadata(target) {
            if !meta.is_dir() {
                bail!(
                    "output directory {}: exists and is not a directory",
                    target.display()
                );
            }
            let empty = std::fs::read_dir(target)
                .with_context(|| format!("reading {}", target.display()))?
                .next()
                .is_none();
            if !empty && !target.join(RUN_MARKER).is_file() {
                bail!(
                    "output directory {}: holds files but no {RUN_MARKER}, so it is not the \
                     outputs of an earlier run and is not replaced; choose another directory \
                     or remove it",
                    target.display()
                );
            }
        }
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

/// New top-level entries for an existing directory, written whole: they go into a staging
/// directory inside it, and [`commit`](Self::commit) moves each entry over its namesake (a
/// file, or a whole directory, replaced). Dropped without a commit — an error mid-way — it
/// removes the staging directory, so the directory keeps its previous entries; a killed
/// writer's staging directory is removed by the next [`begin`](Self::begin).
#[derive(Debug)]
pub struct StagedEntries {
    target: PathBuf,
    staging: PathBuf,
    committed: bool,
}

impl StagedEntries {
    /// Starts writing new entries of the directory `target`, staged in `target/<staging>`.
    pub fn begin(target: &Path, staging: &str) -> Result<Self> {
        let staging = target.join(staging);
        remove_if_present(&staging)?;
        std::fs::create_dir(&staging)
            .with_context(|| format!("creating directory {}", staging.display()))?;
        Ok(Self {
            target: target.to_path_buf(),
            staging,
            committed: false,
        })
    }

    /// Where the entries are written until the commit.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Moves every staged entry over its namesake in the target directory.
    pub fn commit(mut self) -> Result<()> {
        let entries = std::fs::read_dir(&self.staging)
            .with_context(|| format!("reading directory {}", self.staging.display()))?;
        for entry in entries {
            let entry =
                entry.with_context(|| format!("reading directory {}", self.staging.display()))?;
            let target = self.target.join(entry.file_name());
            remove_if_present(&target)?;
            std::fs::rename(entry.path(), &target).with_context(|| {
                format!("moving {} to {}", entry.path().display(), target.display())
            })?;
        }
        std::fs::remove_dir(&self.staging)
            .with_context(|| format!("removing directory {}", self.staging.display()))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for StagedEntries {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// Removes `path` (a file or a whole directory) if it exists.
fn remove_if_present(path: &Path) -> Result<()> {
    let removed = match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => std::fs::remove_dir_all(path),
        Ok(_) => std::fs::remove_file(path),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => Err(e),
    };
    removed.with_context(|| format!("removing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch directory removed on drop.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(name: &str) -> Self {
            let d =
                std::env::temp_dir().join(format!("flatbed-output-{}-{name}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            std::fs::create_dir_all(&d).expect("scratch dir");
            Self(d)
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .expect("readable")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    fn first_run(target: &Path) {
        let dir = OutputDir::begin(target).expect("begin");
        write_atomic(&dir.path().join("summary.json"), b"seed 7").expect("write");
        write_atomic(&dir.path().join("frames/frame_000001.png"), b"old frame").expect("write");
        dir.commit().expect("commit");
    }

    #[test]
    fn staged_entries_replace_their_namesakes_whole_or_not_at_all() {
        let s = Scratch::new("staged");
        let target = s.0.join("run");
        first_run(&target);
        write_atomic(&target.join("charts/stale.png"), b"old chart").expect("write");
        // Dropped without a commit: the directory is as it was, the staging gone.
        let failed = StagedEntries::begin(&target, ".staging").expect("begin");
        write_atomic(&failed.path().join("charts/states.png"), b"half").expect("write");
        drop(failed);
        assert_eq!(names(&target), ["charts", "frames", "summary.json"]);
        assert_eq!(names(&target.join("charts")), ["stale.png"]);
        // Committed: each staged entry replaces its namesake whole, the rest stays.
        let staged = StagedEntries::begin(&target, ".staging").expect("begin");
        write_atomic(&staged.path().join("charts/states.png"), b"new").expect("write");
        write_atomic(&staged.path().join("trajectory.png"), b"new").expect("write");
        staged.commit().expect("commit");
        assert_eq!(
            names(&target),
            ["charts", "frames", "summary.json", "trajectory.png"]
        );
        assert_eq!(names(&target.join("charts")), ["states.png"]);
        assert_eq!(
            std::fs::read(target.join("summary.json")).expect("kept"),
            b"seed 7"
        );
    }

    #[test]
    fn a_committed_run_replaces_the_previous_outputs_whole() {
        let s = Scratch::new("commit");
        let target = s.0.join("run");
        first_run(&target);
        let dir = OutputDir::begin(&target).expect("begin");
        write_atomic(&dir.path().join("summary.json"), b"seed 1").expect("write");
        // Until the commit, the previous outputs are untouched.
        assert_eq!(
            std::fs::read(target.join("summary.json")).expect("old"),
            b"seed 7"
        );
        dir.commit().expect("commit");
        // The old run's frames are gone with it: nothing of two runs is mixed.
        assert_eq!(names(&target), ["summary.json"]);
        assert_eq!(
            std::fs::read(target.join("summary.json")).expect("new"),
            b"seed 1"
        );
        assert_eq!(names(&s.0), ["run"], "no .partial, .old or .tmp left");
    }

    #[test]
    fn a_run_that_fails_leaves_the_previous_outputs_and_no_partial_directory() {
        let s = Scratch::new("error");
        let target = s.0.join("run");
        first_run(&target);
        let failed = || -> Result<()> {
            let dir = OutputDir::begin(&target)?;
            write_atomic(&dir.path().join("summary.json"), b"seed 1")?;
            // A temporary file a writer had open when the error happened.
            std::fs::write(temp_path(&dir.path().join("run.mcap")), b"half")?;
            anyhow::bail!("the run failed half-way")
        };
        assert!(failed().is_err());
        assert_eq!(names(&target), ["frames", "summary.json"]);
        assert_eq!(
            std::fs::read(target.join("summary.json")).expect("old"),
            b"seed 7"
        );
        assert_eq!(names(&s.0), ["run"], "no .partial or .tmp left");
    }

    #[test]
    fn only_a_new_directory_or_an_earlier_runs_outputs_is_replaced() {
        let s = Scratch::new("refuse");
        let file = s.0.join("notes.txt");
        std::fs::write(&file, b"mine").expect("file");
        let other = s.0.join("photos");
        std::fs::create_dir_all(&other).expect("dir");
        std::fs::write(other.join("a.jpg"), b"mine").expect("file");
        for (target, expected) in [
            (file.clone(), "not a directory"),
            (other.clone(), "no summary.json"),
            (PathBuf::from("."), "not `.`"),
            (s.0.join(".."), "not `.`"),
            (PathBuf::from("/"), "not `.`"),
        ] {
            let e = OutputDir::begin(&target).expect_err("refused");
            assert!(
                e.to_string().contains(expected),
                "{}: {e}",
                target.display()
            );
        }
        assert_eq!(std::fs::read(&file).expect("kept"), b"mine");
        assert_eq!(names(&other), ["a.jpg"]);
        assert_eq!(names(&s.0), ["notes.txt", "photos"], "nothing written");
        // An empty directory is taken.
        let empty = s.0.join("empty");
        std::fs::create_dir_all(&empty).expect("dir");
        first_run(&empty);
        assert_eq!(names(&empty), ["frames", "summary.json"]);
    }

    #[test]
    fn only_a_regular_file_is_replaced_and_no_temporary_file_is_left() {
        let s = Scratch::new("atomic");
        let file = s.0.join("design.json");
        write_atomic(&file, b"one").expect("new file");
        write_atomic(&file, b"two").expect("replaced");
        assert_eq!(std::fs::read(&file).expect("read"), b"two");
        let dir = s.0.join("charts");
        std::fs::create_dir_all(&dir).expect("dir");
        for (path, expected) in [
            (dir.clone(), "not a regular file"),
            (PathBuf::from("/dev/null"), "not a regular file"),
            (PathBuf::from("/"), "not a file name"),
        ] {
            let e = write_atomic(&path, b"x").expect_err("refused");
            assert!(e.to_string().contains(expected), "{}: {e}", path.display());
        }
        assert_eq!(names(&s.0), ["charts", "design.json"]);
        assert!(!Path::new("/dev/null.tmp").exists());
    }

    #[test]
    fn a_killed_runs_partial_directory_is_removed_by_the_next_run() {
        let s = Scratch::new("stale");
        let target = s.0.join("run");
        first_run(&target);
        // What a SIGKILL leaves: a partial directory with a temporary file in it.
        let partial = sibling(&target, ".partial");
        std::fs::create_dir_all(&partial).expect("partial");
        std::fs::write(partial.join("run.mcap.tmp"), b"half").expect("tmp");
        assert_eq!(
            std::fs::read(target.join("summary.json")).expect("old"),
            b"seed 7"
        );
        let dir = OutputDir::begin(&target).expect("begin");
        assert_eq!(names(dir.path()), Vec::<String>::new(), "starts empty");
        write_atomic(&dir.path().join("summary.json"), b"seed 1").expect("write");
        dir.commit().expect("commit");
        assert_eq!(names(&s.0), ["run"]);
        assert_eq!(names(&target), ["summary.json"]);
    }
}
