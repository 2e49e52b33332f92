//! CLI outputs end to end, on the built binary: `flatbed run` writes the summary, the table,
//! `run.mcap` and the charts; the MCAP holds one message per tick on every per-tick topic
//! over 0 … duration and the run's seed and version; the same seed gives the same payloads;
//! `flatbed inspect` lists the topics; `flatbed render` redraws the pictures from the
//! table or from `run.mcap` alone, and the two sources agree; the car and the ducted fan get
//! their 3D picture and frames too.
//!
//! Assertions on `trajectory.png` and frames are skipped, with a message, on machines
//! without a graphics adapter.

use anyhow::{Context, Result, bail, ensure};
use flatbed::artifacts::replay;
use flatbed::mcap_log::{LogLevel, inspect};
use foxglove::messages::Log;
use prost::Message as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

mod common;
use common::{PER_TICK_TOPICS, TestDir, same_records};

const CHARTS: [&str; 3] = ["residuals.png", "states.png", "signature.png"];
/// Duration of the built-in three-tank scenario, s.
const DURATION_S: u64 = 500;

/// The three-tank scenario (the default `flatbed run` is the quadrotor).
const THREE_TANK: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/scenarios/three-tank.toml"
);

/// Runs the binary; lavapipe wants an XDG_RUNTIME_DIR, give it one if unset.
fn flatbed(args: &[&str]) -> Result<Output> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_flatbed"));
    cmd.args(args);
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let xdg = std::env::temp_dir().join(format!("flatbed-xdg-{}", std::process::id()));
        std::fs::create_dir_all(&xdg)?;
        cmd.env("XDG_RUNTIME_DIR", xdg);
    }
    let out = cmd
        .output()
        .with_context(|| format!("starting flatbed {args:?}"))?;
    Ok(out)
}

fn flatbed_ok(args: &[&str]) -> Result<Output> {
    let out = flatbed(args)?;
    ensure!(
        out.status.success(),
        "flatbed {args:?} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(out)
}

/// True (after printing why) when the output says the 3D pictures were skipped.
fn no_adapter(out: &Output) -> bool {
    let err = String::from_utf8_lossy(&out.stderr);
    if err.contains("no graphics adapter") {
        eprintln!("skipping the 3D assertions: no graphics adapter on this machine");
        true
    } else {
        false
    }
}

/// One `flatbed run` of the built-in scenario shared by the tests (read-only).
fn shared_run() -> Result<&'static (PathBuf, Output)> {
    static RUN: OnceLock<std::result::Result<(PathBuf, Output), String>> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir =
            std::env::temp_dir().join(format!("flatbed-cli-out-{}-shared", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let run = || -> Result<(PathBuf, Output)> {
            let out = flatbed_ok(&[
                "run",
                THREE_TANK,
                "--out",
                dir.to_str().context("non-UTF-8 temp dir")?,
            ])?;
            Ok((dir.clone(), out))
        };
        run().map_err(|e| format!("{e:#}"))
    })
    .as_ref()
    .map_err(|e| anyhow::anyhow!("the shared run failed: {e}"))
}

fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        let target = to.join(e.file_name());
        if e.file_type()?.is_dir() {
            copy_dir(&e.path(), &target)?;
        } else {
            std::fs::copy(e.path(), &target)?;
        }
    }
    Ok(())
}

fn csv_rows(dir: &Path) -> Result<u64> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv"))?;
    Ok(text.lines().filter(|l| !l.trim().is_empty()).count() as u64 - 1)
}

/// (topic, log time, payload) of every message, in file order.
fn messages(path: &Path) -> Result<Vec<(String, u64, Vec<u8>)>> {
    let bytes = std::fs::read(path)?;
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        out.push((m.channel.topic.clone(), m.log_time, m.data.into_owned()));
    }
    Ok(out)
}

#[test]
fn run_writes_every_output_and_the_mcap_has_one_message_per_tick() -> Result<()> {
    let (dir, out) = shared_run()?;
    for f in [
        "summary.json",
        "timeseries.csv",
        "thresholds.json",
        "run.mcap",
    ] {
        ensure!(dir.join(f).is_file(), "{f} missing");
    }
    for c in CHARTS {
        ensure!(dir.join("charts").join(c).is_file(), "charts/{c} missing");
    }
    ensure!(
        !dir.join("run.mcap.tmp").exists(),
        "the temporary MCAP was left behind"
    );
    if !no_adapter(out) {
        ensure!(
            dir.join("trajectory.png").is_file(),
            "trajectory.png missing"
        );
    }

    let ticks = csv_rows(dir)?;
    ensure!(
        ticks == 5001,
        "expected 5001 ticks (500 s at 0.1 s), got {ticks}"
    );
    let report = inspect(&dir.join("run.mcap"))?;
    for t in PER_TICK_TOPICS {
        let info = report
            .topic(t)
            .with_context(|| format!("topic {t} missing"))?;
        ensure!(
            info.message_count == ticks,
            "{t}: {} messages for {ticks} ticks",
            info.message_count
        );
        ensure!(info.first_log_time_ns == Some(0), "{t} does not start at 0");
        ensure!(
            info.last_log_time_ns == Some(DURATION_S * 1_000_000_000),
            "{t} does not end at the duration"
        );
    }
    for t in ["/scene", "/log", "/exit_status"] {
        let info = report
            .topic(t)
            .with_context(|| format!("topic {t} missing"))?;
        ensure!(info.message_count > 0, "{t} is empty");
    }
    ensure!(report.topic("/scene").map(|t| t.schema_name.as_str()) == Some("foxglove.SceneUpdate"));
    ensure!(report.topic("/log").map(|t| t.schema_name.as_str()) == Some("foxglove.Log"));
    ensure!(report.start_time_ns == Some(0));
    ensure!(report.end_time_ns == Some(DURATION_S * 1_000_000_000));
    let run = report
        .metadata
        .iter()
        .find(|m| m.name == "run")
        .context("no `run` metadata")?;
    ensure!(run.entries.get("seed").map(String::as_str) == Some("1"));
    ensure!(
        run.entries.get("flatbed_version").map(String::as_str) == Some(env!("CARGO_PKG_VERSION"))
    );
    for name in ["scenario", "thresholds", "summary"] {
        ensure!(
            report.metadata.iter().any(|m| m.name == name),
            "no `{name}` metadata"
        );
    }

    // The events of the built-in scenario: +8 cm on sensor x1 at 250 s, detected, isolated
    // as Fx1, reconfigured; the last message is the exit status.
    let msgs = messages(&dir.join("run.mcap"))?;
    let log: Vec<String> = msgs
        .iter()
        .filter(|(t, _, _)| t == "/log")
        .map(|(_, _, d)| Ok(Log::decode(d.as_slice())?.message))
        .collect::<Result<_>>()?;
    for needle in [
        "fault injected",
        "fault detected",
        "isolated",
        "Fx1",
        "reconfigured",
    ] {
        ensure!(
            log.iter().any(|l| l.contains(needle)),
            "no /log message mentions `{needle}`: {log:?}"
        );
    }
    let last = msgs
        .iter()
        .max_by_key(|(_, t, _)| *t)
        .context("no messages")?;
    ensure!(msgs.iter().any(|(t, _, _)| t == "/exit_status"));
    ensure!(last.1 == DURATION_S * 1_000_000_000);
    Ok(())
}

#[test]
fn no_pictures_writes_the_same_files_without_the_pictures() -> Result<()> {
    let (dir, _) = shared_run()?;
    let bare = TestDir::new("bare")?;
    let out = bare.path().join("run");
    flatbed_ok(&[
        "run",
        THREE_TANK,
        "--no-pictures",
        "--out",
        out.to_str().context("temp dir")?,
    ])?;
    for f in [
        "summary.json",
        "timeseries.csv",
        "thresholds.json",
        "design.json",
    ] {
        ensure!(
            std::fs::read(dir.join(f))? == std::fs::read(out.join(f))?,
            "{f} differs from the run with pictures"
        );
    }
    ensure!(out.join("run.mcap").is_file(), "run.mcap missing");
    ensure!(
        !out.join("trajectory.png").exists(),
        "trajectory.png written"
    );
    ensure!(!out.join("charts").exists(), "charts/ written");
    let refused = flatbed(&["run", THREE_TANK, "--no-pictures", "--frames"])?;
    ensure!(
        !refused.status.success(),
        "--no-pictures --frames was accepted"
    );
    ensure!(
        String::from_utf8_lossy(&refused.stderr).contains("cannot be used with"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
    Ok(())
}

#[test]
fn the_same_seed_gives_the_same_mcap_payloads() -> Result<()> {
    let (dir, _) = shared_run()?;
    let other = TestDir::new("again")?;
    flatbed_ok(&[
        "run",
        THREE_TANK,
        "--out",
        other.path().to_str().context("temp dir")?,
    ])?;
    let a = messages(&dir.join("run.mcap"))?;
    let b = messages(&other.path().join("run.mcap"))?;
    ensure!(a.len() == b.len(), "{} vs {} messages", a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        if x != y {
            bail!(
                "message {i} differs: {} at {} ns vs {} at {} ns",
                x.0,
                x.1,
                y.0,
                y.1
            );
        }
    }
    Ok(())
}

#[test]
fn inspect_lists_the_topics() -> Result<()> {
    let (dir, _) = shared_run()?;
    let out = flatbed_ok(&["inspect", dir.join("run.mcap").to_str().context("path")?])?;
    let text = String::from_utf8(out.stdout)?;
    for t in PER_TICK_TOPICS
        .iter()
        .chain(&["/scene", "/log", "/exit_status"])
    {
        ensure!(text.contains(t), "inspect output lacks {t}:\n{text}");
    }
    ensure!(
        text.contains("seed = 1"),
        "inspect output lacks the seed:\n{text}"
    );
    let missing = flatbed(&["inspect", "/nonexistent/run.mcap"])?;
    ensure!(!missing.status.success());
    ensure!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/run.mcap"));
    Ok(())
}

#[test]
fn render_redraws_from_the_table_and_from_the_mcap_alone() -> Result<()> {
    let (shared, _) = shared_run()?;
    let tmp = TestDir::new("render")?;
    let dir = tmp.path().join("run");
    copy_dir(shared, &dir)?;
    let d = dir.to_str().context("temp dir")?;
    let pictures: Vec<PathBuf> = CHARTS.iter().map(|c| dir.join("charts").join(c)).collect();
    let remove = || -> Result<()> {
        for p in &pictures {
            std::fs::remove_file(p)?;
        }
        let _ = std::fs::remove_file(dir.join("trajectory.png"));
        Ok(())
    };

    remove()?;
    // A picture the render does not draw goes with the old `charts/` it sat in, which the
    // new one replaces whole; nothing is left of the staging directory.
    let stale = dir.join("charts").join("stale.png");
    std::fs::write(&stale, b"old")?;
    let out = flatbed_ok(&["render", d])?;
    for p in &pictures {
        ensure!(p.is_file(), "{} not redrawn from the table", p.display());
    }
    ensure!(!stale.exists(), "a stale chart survived the render");
    ensure!(!dir.join(".render.partial").exists());
    let with_3d = !no_adapter(&out);
    if with_3d {
        ensure!(dir.join("trajectory.png").is_file());
    }

    // The MCAP holds the same typed records as the table.
    let from_csv = replay::load_dir(&dir)?;
    let from_mcap = replay::read_mcap(&dir.join("run.mcap"))?;
    same_records(&from_csv, &from_mcap)?;

    std::fs::remove_file(dir.join("timeseries.csv"))?;
    std::fs::remove_file(dir.join("summary.json"))?;
    remove()?;
    flatbed_ok(&["render", d])?;
    for p in &pictures {
        ensure!(p.is_file(), "{} not redrawn from run.mcap", p.display());
    }
    if with_3d {
        ensure!(dir.join("trajectory.png").is_file());
        // Frames: the 500 s run fits 30 s of video; at 1 frame/s that is 31 frames.
        let out = flatbed_ok(&["render", d, "--frames", "--fps", "1", "--size", "320x180"])?;
        let frames = dir.join("frames");
        let n = std::fs::read_dir(&frames)?.count();
        ensure!(
            n == 31,
            "expected 31 frames, found {n}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        ensure!(frames.join("frame_000001.png").is_file());
        ensure!(frames.join("frame_000031.png").is_file());
    }

    let empty = TestDir::new("empty")?;
    let bad = flatbed(&["render", empty.path().to_str().context("temp dir")?])?;
    ensure!(
        !bad.status.success(),
        "render of an empty directory succeeded"
    );
    ensure!(String::from_utf8_lossy(&bad.stderr).contains("run.mcap"));
    Ok(())
}

/// Width, height and RGBA bytes of a PNG file.
fn decode_png(path: &Path) -> Result<(u32, u32, Vec<u8>)> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info()?;
    let mut buf = vec![0; reader.output_buffer_size().context("PNG size")?];
    let info = reader.next_frame(&mut buf)?;
    ensure!(
        info.color_type == png::ColorType::Rgba,
        "{}: not RGBA",
        path.display()
    );
    buf.truncate(info.buffer_size());
    Ok((info.width, info.height, buf))
}

/// Share of pixels (0..=1) that differ by more than 30 in some channel.
fn changed_share(a: &[u8], b: &[u8]) -> f64 {
    let n = a
        .chunks_exact(4)
        .zip(b.chunks_exact(4))
        .filter(|(p, q)| (0..3).any(|i| p[i].abs_diff(q[i]) > 30))
        .count();
    n as f64 / (a.len() / 4) as f64
}

#[test]
fn car_and_ducted_fan_runs_write_trajectory_png_and_frames_that_follow_the_vehicle() -> Result<()> {
    for (scenario, duration_s) in [("car", 10), ("ducted-fan", 20)] {
        let tmp = TestDir::new(scenario)?;
        let file = format!(
            "{}/assets/scenarios/{scenario}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let dir = tmp.path().join("run");
        let d = dir.to_str().context("temp dir")?;
        let out = flatbed_ok(&[
            "run", &file, "--out", d, "--frames", "--fps", "1", "--size", "480x270",
        ])?;
        if no_adapter(&out) {
            continue;
        }
        let err = String::from_utf8_lossy(&out.stderr);
        ensure!(
            !err.contains("skipping trajectory.png") && !err.contains("skipping frames"),
            "{scenario}: {err}"
        );
        // The frames are named where they end up, not in the run's temporary directory.
        let frames_dir = dir.join("frames");
        ensure!(
            err.contains(&format!("frames in {}", frames_dir.display()))
                && !err.contains(".partial"),
            "{scenario}: {err}"
        );
        let (w, h, rgba) = decode_png(&dir.join("trajectory.png"))?;
        ensure!(
            (w, h) == (480, 270),
            "{scenario}: trajectory.png is {w}×{h}"
        );
        // Not blank: the grid, paths and vehicle cover a good part of the picture.
        let background = rgba
            .chunks_exact(4)
            .filter(|p| p[0] > 240 && p[1] > 240 && p[2] > 240)
            .count();
        ensure!(
            background < rgba.len() / 4 * 4 / 5,
            "{scenario}: {background} of {} pixels are background",
            rgba.len() / 4
        );
        // One frame per simulated second, and the vehicle moves between the first and last.
        let frames = dir.join("frames");
        let n = std::fs::read_dir(&frames)?.count();
        ensure!(n == duration_s + 1, "{scenario}: {n} frames");
        let (_, _, first) = decode_png(&frames.join("frame_000001.png"))?;
        let (_, _, last) = decode_png(&frames.join(format!("frame_{:06}.png", duration_s + 1)))?;
        let share = changed_share(&first, &last);
        ensure!(
            share > 0.005,
            "{scenario}: first and last frames differ in only {:.2} % of the pixels",
            100.0 * share
        );
    }
    Ok(())
}

#[test]
fn bad_sizes_are_rejected_with_the_value() -> Result<()> {
    let out = flatbed(&["render", ".", "--size", "1280by720"])?;
    ensure!(!out.status.success());
    ensure!(String::from_utf8_lossy(&out.stderr).contains("1280by720"));
    Ok(())
}

#[test]
fn a_failed_run_still_ends_its_mcap_with_the_exit_status() -> Result<()> {
    // A −30 cm sensor fault without reconfiguration overfills tank 1 (level out of range).
    let text = flatbed::systems::builtin("three-tank")
        .expect("built in")
        .builtin_scenario()
        .replace("amplitude = 0.08", "amplitude = -0.3")
        .replace(
            "reconfiguration = \"flat-estimate\"",
            "reconfiguration = \"off\"",
        )
        .replace("duration_s = 500.0", "duration_s = 1500.0");
    ensure!(text.contains("amplitude = -0.3") && text.contains("\"off\""));
    let tmp = TestDir::new("failed")?;
    let scenario = tmp.path().join("overfill.toml");
    std::fs::write(&scenario, text)?;
    let out_dir = tmp.path().join("out");
    let out = flatbed(&[
        "run",
        scenario.to_str().context("temp dir")?,
        "--out",
        out_dir.to_str().context("temp dir")?,
    ])?;
    ensure!(
        out.status.code() == Some(2),
        "a failed run exits with 2, got {}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let msgs = messages(&out_dir.join("run.mcap"))?;
    let (topic, _, data) = msgs.last().context("no messages")?;
    ensure!(topic == "/exit_status", "last message is on {topic}");
    let status: serde_json::Value = serde_json::from_slice(data)?;
    ensure!(status["success"] == false);
    ensure!(status["status"] == "level_out_of_range", "{status}");
    let errors = msgs
        .iter()
        .filter(|(t, _, _)| t == "/log")
        .map(|(_, _, d)| Log::decode(d.as_slice()))
        .collect::<Result<Vec<_>, _>>()?
        .iter()
        .filter(|l| l.level == LogLevel::Error as i32)
        .count();
    ensure!(errors == 1, "expected one ERROR log line, got {errors}");
    // The failed run's log is complete: the records it holds are the table's, to the last tick.
    let from_mcap = replay::read_mcap(&out_dir.join("run.mcap"))?;
    let from_csv = replay::load_dir(&out_dir)?;
    same_records(&from_csv, &from_mcap)?;
    ensure!(!out_dir.join("run.mcap.tmp").exists());
    for c in CHARTS {
        ensure!(
            out_dir.join("charts").join(c).is_file(),
            "charts/{c} missing"
        );
    }
    Ok(())
}
