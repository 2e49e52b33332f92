//! `flatbed new NAME [DIR]`: a crate for a system of one's own that builds at once and runs every
//! command. Its system is the two-tank cascade of `examples/custom_system.rs` (built and tested
//! with flatbed, so the template cannot rot), renamed to NAME: the model with its flat map, the
//! system description on the defaults of `FlatSystem`, a scenario, a small campaign, a test
//! that runs the commands, and a README saying what to fill in. The crate depends on flatbed by
//! path and starts from flatbed's `Cargo.lock`, so it builds with the versions flatbed is
//! tested with, offline.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// The example the crate's `src/main.rs` is made from.
const EXAMPLE: &str = include_str!("../../examples/custom_system.rs");
/// The example's scenario, the crate's `scenario.toml`.
const EXAMPLE_SCENARIO: &str = include_str!("../../examples/custom_system.toml");
/// The example's id and section key, replaced by the crate's.
const EXAMPLE_ID: &str = "two-tank";

/// Names a crate cannot have (Rust keywords, names cargo or the testbed reserve).
const RESERVED: [&str; 48] = [
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub",
    "ref", "return", "self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use",
    "where", "while", "abstract", "become", "box", "do", "final", "macro", "test", "core", "std",
    "alloc", "flatbed",
];

/// Checks a crate (and system) name: 1 to 64 of lowercase ASCII letters, digits, `-` and `_`,
/// starting with a letter, not ending in `-` or `_`, and not reserved.
fn check_name(name: &str) -> Result<()> {
    let allowed = |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_';
    let why = if name.is_empty() || name.len() > 64 {
        Some("must have 1 to 64 characters")
    } else if !name.starts_with(|c: char| c.is_ascii_lowercase()) {
        Some("must start with a lowercase letter")
    } else if !name.chars().all(allowed) {
        Some("may only hold lowercase letters, digits, `-` and `_`")
    } else if name.ends_with(['-', '_']) {
        Some("must not end in `-` or `_`")
    } else if RESERVED.contains(&name) || name.starts_with("flatbed") {
        Some("is reserved (a Rust keyword, a standard crate or flatbed's own)")
    } else {
        None
    };
    match why {
        Some(why) => bail!("`{name}` is not a valid crate name: it {why}"),
        None => Ok(()),
    }
}

/// `text` with the one occurrence of `from` replaced by `to` (the template's anchors must
/// exist exactly once: an example that lost one is a bug found here, not a broken crate).
fn replace_once(text: &str, from: &str, to: &str) -> Result<String> {
    match text.matches(from).count() {
        1 => Ok(text.replacen(from, to, 1)),
        n => bail!("the template (examples/custom_system.*) holds `{from}` {n} times, not once"),
    }
}

/// The crate's files, path relative to its directory and content.
fn files(name: &str, flatbed: &Path) -> Result<Vec<(&'static str, String)>> {
    let section = crate::scenario::section_key(name);
    let example_section = crate::scenario::section_key(EXAMPLE_ID);
    let mut main = EXAMPLE.to_string();
    for (from, to) in [
        (format!("\"{EXAMPLE_ID}\""), format!("\"{name}\"")),
        (format!("`[{example_section}]`"), format!("`[{section}]`")),
        (
            "include_str!(\"custom_system.toml\")".to_string(),
            "include_str!(\"../scenario.toml\")".to_string(),
        ),
        (
            format!("--example custom_system -- run` (or `flatness {EXAMPLE_ID}`"),
            format!("-- run scenario.toml` (or `flatness {name}`"),
        ),
    ] {
        main = replace_once(&main, &from, &to)?;
    }
    let body = EXAMPLE_SCENARIO
        .lines()
        .skip_while(|l| l.starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n");
    let mut scenario = format!(
        "# The scenario of system `{name}` (its built-in scenario, src/main.rs includes it).\n\
         # Units: SI.\n{body}\n"
    );
    for (from, to) in [
        (
            format!("name = \"{EXAMPLE_ID}\""),
            format!("name = \"{name}\""),
        ),
        (
            format!("plant = \"{EXAMPLE_ID}\""),
            format!("plant = \"{name}\""),
        ),
        (format!("[{example_section}]"), format!("[{section}]")),
    ] {
        scenario = replace_once(&scenario, &from, &to)?;
    }
    let path = toml::Value::String(flatbed.display().to_string());
    let cargo = format!(
        "[package]\nname = \"{name}\"\nversion = \"0.1.0\"\nedition = \"2024\"\npublish = false\n\n\
         [dependencies]\nflatbed = {{ path = {path} }}\nserde = {{ version = \"1\", features = \
         [\"derive\"] }}\n\n# As flatbed's own, so that a shared CARGO_TARGET_DIR reuses its build.\n\
         [profile.release]\ndebug = \"line-tables-only\"\n\n# A workspace of its own, wherever it \
         is written.\n[workspace]\n"
    );
    let campaign = format!(
        "# A small campaign: the tank section ±10 %, two noise seeds, fault-free runs and a fault\n\
         # on the upper level's sensor and on the pump. `cargo run --release -- campaign \
         campaign.toml --out out/grid`\n# (add `--shard 0/2` … for shards, then `merge`).\n\
         name = \"{name}-grid\"\nseed = 3\n\n[[plant]]\nbuiltin = \"{name}\"\n\
         mismatch = {{ area = [-0.1, 0.1] }}\nnoise_seeds = 2\nfault_free = true\nfaults = [\n  \
         {{ target = \"h1\", kind = \"additive\", amplitude = 0.05, onset_s = 250.0 }},\n  \
         {{ target = \"q\", kind = \"additive\", amplitude = 1e-5, onset_s = 250.0 }},\n]\n"
    );
    let test = TEST.replace("{name}", name);
    let readme = README
        .replace("{name}", name)
        .replace("{section}", &section);
    Ok(vec![
        ("Cargo.toml", cargo),
        ("src/main.rs", main),
        ("scenario.toml", scenario),
        ("campaign.toml", campaign),
        ("tests/commands.rs", test),
        ("README.md", readme),
        (".gitignore", "/target\n/out\n".to_string()),
    ])
}

/// The crate's test: every command on its system, through the built binary.
const TEST: &str = r#"//! The system through the whole command line: a run, its design, the flatness and isolability
//! analyses, and a campaign in two shards merged into one.

use std::path::Path;
use std::process::Command;

/// Runs the crate's program with `args` in the crate's directory; fails on a non-zero exit.
fn flatbed(args: &[&str]) {
    let status = Command::new(env!("CARGO_BIN_EXE_{name}"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status()
        .expect("the program starts");
    assert!(status.success(), "{args:?}: {status}");
}

#[test]
fn every_command_runs_on_the_system() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("{name}-commands");
    let _ = std::fs::remove_dir_all(&out);
    let at = |p: &str| out.join(p).to_str().expect("utf-8").to_string();
    flatbed(&["run", "scenario.toml", "--out", &at("run")]);
    assert!(out.join("run/summary.json").is_file());
    flatbed(&["thresholds", "scenario.toml", "--out", &at("design.json")]);
    flatbed(&["flatness", "{name}"]);
    flatbed(&["isolability", "{name}"]);
    for shard in ["0/2", "1/2"] {
        flatbed(&["campaign", "campaign.toml", "--out", &at("shards"), "--shard", shard]);
    }
    flatbed(&["merge", &at("shards"), "--out", &at("merged")]);
    let rows = std::fs::read_to_string(out.join("merged/summary.csv")).expect("merged");
    // 2 mismatch points × 2 seeds × (fault-free + 2 faults), and the header.
    assert_eq!(rows.lines().count(), 1 + 12, "{rows}");
}
"#;

/// The crate's README: what to fill in, and the commands.
const README: &str = r#"# {name}

A system of your own for the flatbed testbed, with every `flatbed` command (`run`, `thresholds`,
`flatness`, `isolability`, `campaign` with shards, Slurm and `merge`, `systems`, …). It starts as
the two-tank cascade of flatbed's `examples/custom_system.rs` (levels h1, h2, one pump q, flat
output h2): build it, run it, then make it yours.

```sh
cargo run --release -- run scenario.toml          # writes out/{name}/: summary, CSV, MCAP, charts
cargo run --release -- flatness {name}            # which outputs are flat
cargo run --release -- isolability {name}         # what the sets detect and isolate
cargo run --release -- campaign campaign.toml --out out/grid
cargo test --release                              # every command, as above
```

## What to fill in (src/main.rs)

1. **The model** (`impl Model<NX, NU>`): state and input names and units, and ẋ = f(x, u)
   written once, generic over the scalar `T: Scalar` (automatic differentiation gives the
   Jacobians; `num_dual` is re-exported by `flatbed::prelude`).
2. **The flat-output sets** (`impl FlatOutputSet<NX, NU, K>`): z = h(x) and the reverse map from
   a jet of z (value and K − 1 derivatives) to x and u. Return a `FlatError` where the map is
   undefined (`FlatError::positive` for a root or a division).
3. **The section `[{section}]`** (`Config`): its keys with units in their docs; `value_ranges`
   for the documented ranges (key paths relative to the section).
4. **The system** (`impl FlatSystem<NX, NU, K, N, NI>`): the sizes are states, inputs, jet
   entries, estimator states (K + 2 for a 2nd-order filter) and LQR integrators. Required: `id`,
   `builtin_scenario`, `model`, `flat_sets`, `reference_polynomials` (or `reference_jets`),
   `input_limits`, `sensor_noise`, and `lqr_weights` (or your own `controller`). Everything
   else has a default for the common case, each documented on the trait: one analytical plant
   from `plant_model` (the model with the mismatch applied), every sensor and input monitored,
   probe times over the reference, calibration at ±10 % of each `mismatch` key, faults sized by
   `fault_sizes`, the LQR about the reference's final point with integrators on the first set's
   outputs, a state check that every state stays finite.
5. **The scenario** (`scenario.toml`) and **the campaign** (`campaign.toml`): the fault targets
   are your state and input names; mismatch keys are the short names of `mismatch`.
"#;

/// Writes the crate `name` into `dir` (default `./name`), depending on the flatbed source at
/// `flatbed` (default: the one this program was built from).
pub(super) fn new_crate(name: &str, dir: Option<&Path>, flatbed: Option<&Path>) -> Result<()> {
    check_name(name)?;
    let dir = dir.map_or_else(|| PathBuf::from(name), Path::to_path_buf);
    if dir.exists() {
        let mut entries = std::fs::read_dir(&dir)
            .with_context(|| format!("{}: not a directory one can write into", dir.display()))?;
        if entries.next().is_some() {
            bail!(
                "{} exists and is not empty: give a new or empty directory",
                dir.display()
            );
        }
    }
    let flatbed = flatbed.map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")),
        Path::to_path_buf,
    );
    let flatbed = flatbed.canonicalize().with_context(|| {
        format!(
            "{}: no flatbed source there (give --flatbed-path)",
            flatbed.display()
        )
    })?;
    if !flatbed.join("Cargo.toml").is_file() || !flatbed.join("src/lib.rs").is_file() {
        bail!(
            "{}: no flatbed source there (give --flatbed-path)",
            flatbed.display()
        );
    }
    let mut written = files(name, &flatbed)?;
    if let Ok(lock) = std::fs::read_to_string(flatbed.join("Cargo.lock")) {
        written.push(("Cargo.lock", lock));
    }
    for (rel, text) in &written {
        let path = dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
        }
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    println!(
        "wrote crate `{name}` into {} (flatbed at {}):",
        dir.display(),
        flatbed.display()
    );
    for (rel, _) in &written {
        println!("  {rel}");
    }
    println!(
        "next: cd {} && cargo run --release -- run scenario.toml (README.md: what to fill in)",
        dir.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{check_name, files};
    use std::path::Path;

    #[test]
    fn crate_names_are_checked_with_the_reason() {
        for ok in ["tanks", "my-tanks", "cascade_2", "a"] {
            assert!(check_name(ok).is_ok(), "{ok}");
        }
        for (bad, why) in [
            ("", "1 to 64"),
            ("2tanks", "start with"),
            ("My-Tanks", "start with"),
            ("my tanks", "may only"),
            ("tanks-", "end in"),
            ("fn", "reserved"),
            ("flatbed-x", "reserved"),
        ] {
            let e = check_name(bad).expect_err(bad).to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn the_template_is_renamed_everywhere_it_names_the_example() {
        let files = files("my-tanks", Path::new("/src/flatbed")).expect("template");
        for (path, text) in &files {
            assert!(
                !text.contains("two-tank\""),
                "{path} still names the example"
            );
            assert!(
                !text.contains("[two_tank]"),
                "{path} still names the section"
            );
        }
        let main = &files
            .iter()
            .find(|(p, _)| *p == "src/main.rs")
            .expect("main")
            .1;
        assert!(main.contains("\"my-tanks\"") && main.contains("../scenario.toml"));
        let cargo = &files
            .iter()
            .find(|(p, _)| *p == "Cargo.toml")
            .expect("manifest")
            .1;
        assert!(cargo.contains("path = \"/src/flatbed\""), "{cargo}");
    }
}
