//! Bad input never passes silently, never panics, never hangs: the shipped scenario and
//! campaign files mutated by a seeded, reproducible generator (numbers replaced by NaN, ±∞, 0,
//! negatives, 1e±300 and huge integers; types changed; keys dropped; unknown keys added;
//! strings, targets, fidelities and names changed; adversarial optional keys inserted; the text
//! truncated or garbled). For every mutant:
//! - parsing and validation return, without a panic and within a time bound;
//! - a rejection names the file and a key or a line;
//! - an accepted mutant holds no value outside its documented range ([`System::ranges`]) and
//!   no non-finite number (else it is counted as *silently accepted invalid*);
//! - a bounded subset of the accepted scenario mutants is run (shortened to a few hundred
//!   ticks, FTC design included) and ends with a typed outcome — completed, a typed plant or
//!   reference failure, or an error in words — without a panic and within a time bound.
//!
//! `FLATBED_MUTATION_SEED` changes the seed; every failure prints the seed, the mutant's index,
//! its mutations and its text. The normal suite runs a few thousand mutants; the `#[ignore]`d
//! `ten_thousand_mutants` runs 12,000 and prints the counts
//! (`cargo test --release --test mutation -- --ignored --nocapture`).
//!
//! [`System::ranges`]: flatbed::systems::System::ranges

use flatbed::campaign::Campaign;
use flatbed::record::NoRecorder;
use flatbed::scenario::{KeyRange, Scenario};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use toml::Value;

/// SplitMix64: a small, good, reproducible generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }

    fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
}

/// One step of a path into a TOML document.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

fn path_string(path: &[Step]) -> String {
    let mut s = String::new();
    for step in path {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Every value's path (tables, arrays and their elements, leaves), depth first.
fn all_paths(v: &Value, path: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                path.push(Step::Key(k.clone()));
                out.push(path.clone());
                all_paths(child, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                path.push(Step::Index(i));
                out.push(path.clone());
                all_paths(child, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'a>(root: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    let mut v = root;
    for step in path {
        v = match step {
            Step::Key(k) => v.as_table_mut()?.get_mut(k)?,
            Step::Index(i) => v.as_array_mut()?.get_mut(*i)?,
        };
    }
    Some(v)
}

/// Sets `value` at a dotted path of keys, creating tables on the way (replacing non-tables).
fn insert(root: &mut Value, dotted: &str, value: Value) {
    let mut v = root;
    let keys: Vec<&str> = dotted.split('.').collect();
    for (i, k) in keys.iter().enumerate() {
        if !v.is_table() {
            *v = Value::Table(toml::Table::new());
        }
        let Some(t) = v.as_table_mut() else { return };
        if i + 1 == keys.len() {
            t.insert((*k).to_string(), value);
            return;
        }
        v = t
            .entry((*k).to_string())
            .or_insert_with(|| Value::Table(toml::Table::new()));
    }
}

/// What was changed, for the report and the range classification.
#[derive(Debug, Clone)]
struct Change {
    path: String,
    what: String,
    /// The new number, when a number was written.
    number: Option<f64>,
}

const SPECIAL_FLOATS: [f64; 9] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    1e300,
    -1e300,
    1e-300,
    -1.0,
    -0.0,
];
const SPECIAL_INTS: [i64; 6] = [
    0,
    -1,
    i64::MAX,
    i64::MIN,
    1_000_000_000,
    9_007_199_254_740_993,
];

fn string_pool(key: &str) -> &'static [&'static str] {
    match key {
        "target" => &[
            "x1", "x2", "x3", "u1", "u2", "x", "y", "z", "psi", "theta", "phi", "u4", "rotor1",
            "rotor4", "rotor5", "x9", "",
        ],
        "fidelity" => &["analytical", "fluid-column", "rapier", "bogus", ""],
        "plant" | "builtin" => &["three-tank", "quadrotor", "car", ""],
        "name" => &[
            "../../escape",
            "",
            ".hidden",
            "a/b",
            "ok-name",
            "tab\there",
            "a\\b",
        ],
        "kind" => &["additive", "multiplicative", "stuck-at", "bogus"],
        "profile" => &["step", "ramp", "drift", "stuck-at", "intermittent", "bogus"],
        "case" => &["a", "b", "c", ""],
        "reconfiguration" => &["off", "flat-estimate", "measurement-minus-fault", "on"],
        "isolation_rule" => &["graded", "binary", "fuzzy"],
        "rule" => &["fixed", "cusum", "glr", "adaptive", "bogus"],
        "calibrate" => &["base", "training", "file", "bogus"],
        "scenario" | "file" | "thresholds" => &[
            "/dev/zero",
            "/dev/urandom",
            "missing.json",
            "../scenarios/three-tank.toml",
            "../scenarios/quadrotor.toml",
            "",
        ],
        _ => &["", "x", "bogus value", "1.0"],
    }
}

/// Key paths (dotted) with adversarial values that a file may leave out.
fn insertions(kind: FileKind) -> Vec<(&'static str, Value)> {
    let t = |s: &str| -> Value {
        toml::from_str::<toml::Table>(s).map_or(Value::Boolean(false), |t| t["v"].clone())
    };
    let mut v = vec![
        ("ftc.decision", t("v = { rule = \"glr\", window_s = 1e9 }")),
        (
            "ftc.decision",
            t("v = { rule = \"glr\", window_s = 1e-300 }"),
        ),
        ("ftc.decision", t("v = { rule = \"glr\", window_s = 60.0 }")),
        (
            "ftc.decision",
            t("v = { rule = \"cusum\", drift_sigma = nan }"),
        ),
        (
            "ftc.decision",
            t("v = { rule = \"cusum\", drift_sigma = 1e300 }"),
        ),
        (
            "ftc.decision",
            t("v = { rule = \"adaptive\", tau_s = 1e-300 }"),
        ),
        (
            "ftc.decision",
            t("v = { rule = \"fixed\", threshold = 1.0 }"),
        ),
        ("ftc.thresholds", Value::String("/dev/urandom".into())),
        ("ftc.thresholds", Value::String("/dev/zero".into())),
        ("ftc.thresholds", Value::String("missing.json".into())),
        ("ftc.sets", t("v = [\"alpha\", \"gamma\"]")),
        ("ftc.sets", t("v = []")),
        ("three_tank.fluid_column.max_step_s", Value::Float(1e-300)),
        (
            "three_tank.fluid_column.pipes",
            t("v = [{ length_m = 1e-12 }, {}, {}]"),
        ),
        ("three_tank.fluid_column.tank", t("v = { az1 = 0.5 }")),
        ("three_tank.fluid_column.tank_height_m", Value::Float(0.3)),
        ("three_tank.model.pump_max_m3_s", Value::Float(-1e-4)),
        ("three_tank.plant_step_s", Value::Float(1e-300)),
        ("quadrotor.rapier.physics_dt_s", Value::Float(1e-300)),
        ("quadrotor.rapier.mass_kg", Value::Float(1.0)),
        (
            "quadrotor.limits.angular_accel_max_rad_s2",
            Value::Float(-30.0),
        ),
        (
            "quadrotor.limits.angular_accel_max_rad_s2",
            Value::Float(f64::NAN),
        ),
        ("quadrotor.plant_step_s", Value::Float(-0.001)),
        ("duration_s", Value::Float(1e9)),
        ("dt_s", Value::Float(1e-7)),
        ("seed", Value::Integer(-1)),
    ];
    if kind == FileKind::Campaign {
        v.extend([
            ("thresholds.seeds", Value::Integer(0)),
            ("thresholds.seeds", Value::Integer(1_000_000_000_000)),
            ("thresholds.calibrate", Value::String("file".into())),
            ("thresholds.file", Value::String("/dev/urandom".into())),
            ("name", Value::String("../../escape".into())),
            ("seed", Value::Integer(-5)),
        ]);
    }
    v
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FileKind {
    Scenario,
    Campaign,
}

/// A mutated file: its text and what was changed.
struct Mutant {
    text: String,
    changes: Vec<Change>,
}

/// One to three mutations of `base`, or (one time in ten) a mutation of its text.
fn mutate(base: &toml::Table, base_text: &str, kind: FileKind, rng: &mut Rng) -> Mutant {
    if rng.chance(8) {
        let mut cut = rng.below(base_text.len());
        while !base_text.is_char_boundary(cut) {
            cut -= 1;
        }
        let text = match rng.below(3) {
            0 => base_text[..cut].to_string(),
            1 => format!(
                "{}\n= = garbage ]]\n{}",
                &base_text[..cut],
                &base_text[cut..]
            ),
            _ => format!("{}\"{}", &base_text[..cut], &base_text[cut..]),
        };
        return Mutant {
            text,
            changes: vec![Change {
                path: String::new(),
                what: format!("text garbled at byte {cut}"),
                number: None,
            }],
        };
    }
    let mut doc = Value::Table(base.clone());
    let mut changes = Vec::new();
    for _ in 0..1 + rng.below(3) {
        let mut paths = Vec::new();
        all_paths(&doc, &mut Vec::new(), &mut paths);
        if paths.is_empty() {
            break;
        }
        let op = rng.below(100);
        if op < 8 {
            let ins = insertions(kind);
            let (at, v) = rng.pick(&ins).clone();
            let at = match (kind, at) {
                (FileKind::Campaign, a)
                    if a.starts_with("ftc.")
                        || a.starts_with("three_tank.")
                        || a.starts_with("quadrotor.")
                        || a == "duration_s"
                        || a == "dt_s" =>
                {
                    // A campaign sweeps scenario values by key path instead.
                    let n = base
                        .get("plant")
                        .and_then(Value::as_array)
                        .map_or(1, Vec::len);
                    let block = rng.below(n);
                    let number = v.as_float().or(v.as_integer().map(|i| i as f64));
                    let Some(x) = number else { continue };
                    let mut sweep = toml::Table::new();
                    sweep.insert(a.to_string(), Value::Array(vec![Value::Float(x)]));
                    if let Some(p) =
                        get_mut(&mut doc, &[Step::Key("plant".into()), Step::Index(block)])
                            .and_then(Value::as_table_mut)
                    {
                        p.insert("sweep".into(), Value::Table(sweep));
                    }
                    changes.push(Change {
                        path: format!("plant[{block}].sweep.\"{a}\""),
                        what: format!("swept to [{x}]"),
                        number: None,
                    });
                    continue;
                }
                (_, a) => a,
            };
            changes.push(Change {
                path: at.to_string(),
                what: format!("inserted {v}"),
                number: v.as_float().or(v.as_integer().map(|i| i as f64)),
            });
            insert(&mut doc, at, v);
            continue;
        }
        let path = rng.pick(&paths).clone();
        let key = path.iter().rev().find_map(|s| match s {
            Step::Key(k) => Some(k.clone()),
            Step::Index(_) => None,
        });
        let key = key.unwrap_or_default();
        let p = path_string(&path);
        if op < 16 {
            // Drop the key or array element.
            let (last, parent) = path.split_last().expect("non-empty path");
            if let Some(parent) = get_mut(&mut doc, parent) {
                match (last, parent) {
                    (Step::Key(k), Value::Table(t)) => {
                        t.remove(k);
                    }
                    (Step::Index(i), Value::Array(a)) => {
                        a.remove(*i);
                    }
                    _ => {}
                }
            }
            changes.push(Change {
                path: p,
                what: "dropped".into(),
                number: None,
            });
            continue;
        }
        if op < 22 {
            // An unknown key beside it.
            let (_, parent) = path.split_last().expect("non-empty path");
            if let Some(Value::Table(t)) = get_mut(&mut doc, parent) {
                t.insert("bogus_key".into(), Value::Float(1.0));
                let mut at = parent.to_vec();
                at.push(Step::Key("bogus_key".into()));
                changes.push(Change {
                    path: path_string(&at),
                    what: "unknown key added".into(),
                    number: None,
                });
            }
            continue;
        }
        let Some(v) = get_mut(&mut doc, &path) else {
            continue;
        };
        let (new, number) = match v {
            Value::Float(x) => {
                let x = *x;
                let n = match rng.below(4) {
                    0 => -x,
                    1 => x * 1001.0,
                    _ => *rng.pick(&SPECIAL_FLOATS),
                };
                if rng.chance(10) {
                    (Value::String("NaN".into()), None)
                } else {
                    (Value::Float(n), Some(n))
                }
            }
            Value::Integer(i) => {
                let i = *i;
                match rng.below(5) {
                    0 => {
                        let n = *rng.pick(&SPECIAL_FLOATS);
                        (Value::Float(n), Some(n))
                    }
                    1 => (Value::Integer(i.wrapping_neg()), Some(-(i as f64))),
                    2 => (Value::String("3".into()), None),
                    _ => {
                        let n = *rng.pick(&SPECIAL_INTS);
                        (Value::Integer(n), Some(n as f64))
                    }
                }
            }
            Value::String(_) => {
                if rng.chance(15) {
                    (Value::Float(f64::NAN), None)
                } else if key == "name" && rng.chance(20) {
                    (Value::String("n".repeat(250)), None)
                } else {
                    (
                        Value::String((*rng.pick(string_pool(&key))).to_string()),
                        None,
                    )
                }
            }
            Value::Boolean(b) => {
                if rng.chance(30) {
                    (Value::Integer(1), None)
                } else {
                    (Value::Boolean(!*b), None)
                }
            }
            Value::Array(a) => {
                let mut a = a.clone();
                match rng.below(4) {
                    0 => {
                        a.pop();
                    }
                    1 => {
                        if let Some(x) = a.first().cloned() {
                            a.push(x);
                        }
                    }
                    2 => a.clear(),
                    _ => {
                        if !a.is_empty() {
                            let i = rng.below(a.len());
                            a[i] = Value::Float(f64::NAN);
                        }
                    }
                }
                (Value::Array(a), None)
            }
            Value::Table(_) => {
                if rng.chance(50) {
                    (Value::Float(1.0), None)
                } else {
                    (Value::Table(toml::Table::new()), None)
                }
            }
            Value::Datetime(_) => (Value::Float(0.0), None),
        };
        changes.push(Change {
            path: p,
            what: format!("set to {new}"),
            number,
        });
        *v = new;
    }
    let text = match doc {
        Value::Table(t) => toml::to_string(&t).unwrap_or_default(),
        _ => String::new(),
    };
    Mutant { text, changes }
}

/// Whether concrete path `p` (`faults[0].onset_s`, `three_tank.trajectory.x1_m[1]`) is covered
/// by range key `pattern` (`faults[*].onset_s`, `three_tank.trajectory.x1_m`).
fn covers(pattern: &str, p: &str) -> bool {
    let mut generic = String::new();
    let mut chars = p.chars().peekable();
    while let Some(c) = chars.next() {
        generic.push(c);
        if c == '[' {
            while chars.peek().is_some_and(char::is_ascii_digit) {
                chars.next();
            }
            generic.push('*');
        }
    }
    generic == pattern || generic.strip_suffix("[*]") == Some(pattern)
}

/// The counts of one campaign of mutants.
#[derive(Debug, Default)]
struct Counts {
    mutants: usize,
    rejected: usize,
    accepted: usize,
    panics: usize,
    slow: usize,
    unlocated: usize,
    silently_invalid: usize,
    run: usize,
    run_completed: usize,
    run_plant_failed: usize,
    run_other_exit: usize,
    run_error: usize,
    run_panics: usize,
    run_slow: usize,
    run_debug_text: usize,
    /// The first few run errors, to read (they are allowed: words, no panic).
    run_error_examples: Vec<String>,
    failures: Vec<String>,
}

impl Counts {
    fn fail(&mut self, seed: u64, index: usize, m: &Mutant, why: &str) {
        if self.failures.len() < 8 {
            let changes: Vec<String> = m
                .changes
                .iter()
                .map(|c| format!("{}: {}", c.path, c.what))
                .collect();
            self.failures.push(format!(
                "seed {seed}, mutant {index}: {why}\n  changes: {}\n--- mutant ---\n{}\n---",
                changes.join("; "),
                m.text
            ));
        }
    }
}

/// Text that looks like Rust's `{:?}` of a value rather than words: `Some(`, `Err(`, or a
/// struct such as `Overflowed { tank: 1, …`.
fn looks_like_debug(s: &str) -> bool {
    if ["Some(", "Err(", "Ok(", "None)"]
        .iter()
        .any(|p| s.contains(p))
    {
        return true;
    }
    s.match_indices(" { ").any(|(i, _)| {
        let before = s[..i]
            .rsplit(|c: char| !c.is_alphanumeric())
            .next()
            .unwrap_or("");
        let after = &s[i + 3..];
        let field = after.split(':').next().unwrap_or("");
        before.starts_with(char::is_uppercase)
            && !field.is_empty()
            && field.chars().all(|c| c.is_ascii_lowercase() || c == '_')
            && after[field.len()..].starts_with(": ")
    })
}

const PARSE_BOUND: Duration = Duration::from_secs(10);
const RUN_BOUND: Duration = Duration::from_secs(60);

/// A run that stops 250 control ticks after `ftc.decision_start_s` (or sooner) stands for the mutant.
fn shortened(sc: &Scenario) -> Option<Scenario> {
    // 250 ticks of decisions: a run must go on after `ftc.decision_start_s`.
    let ticks = 250.0;
    let mut s = sc.clone();
    s.duration_s = s.duration_s.min(s.ftc.decision_start_s + s.dt_s * ticks);
    let system = flatbed::systems::builtin(&s.plant)?;
    Scenario::from_table(s.to_table(), &s.name, None, system).ok()
}

fn run_one(sc: &Scenario, scenario_path: &Path) -> Result<flatbed::summary::RunSummary, String> {
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(sc).expect("built-in system"),
        sc,
        Some(scenario_path),
    )
    .map_err(|e| format!("{e:#}"))?;
    flatbed::systems::builtin_of(sc)
        .expect("built-in system")
        .run(sc, &design, &mut NoRecorder)
        .map_err(|e| format!("{e:#}"))
}

fn assets(dir: &str) -> Vec<(PathBuf, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(dir);
    let mut files: Vec<(PathBuf, String)> = std::fs::read_dir(&dir)
        .expect("assets directory")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("asset text");
            (p, text)
        })
        .collect();
    files.sort();
    files
}

/// Runs `scenarios` scenario mutants (running every `run_every`-th accepted one, at most
/// `max_runs`) and `campaigns` campaign mutants.
fn mutation_campaign(
    seed: u64,
    scenarios: usize,
    campaigns: usize,
    run_every: usize,
    max_runs: usize,
) -> Counts {
    let mut c = Counts::default();
    let origin = "mutant.toml";
    let scenario_files = assets("scenarios");
    for i in 0..scenarios {
        let mut rng = Rng(seed ^ (i as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
        let (path, base_text) = rng.pick(&scenario_files);
        let base: toml::Table = toml::from_str(base_text).expect("shipped scenario parses");
        let m = mutate(&base, base_text, FileKind::Scenario, &mut rng);
        c.mutants += 1;
        let t0 = Instant::now();
        let parsed = catch_unwind(AssertUnwindSafe(|| {
            Scenario::from_toml(&m.text, origin, &flatbed::systems::Registry::builtin())
        }));
        if t0.elapsed() > PARSE_BOUND {
            c.slow += 1;
            c.fail(seed, i, &m, &format!("validation took {:?}", t0.elapsed()));
        }
        let sc = match parsed {
            Err(_) => {
                c.panics += 1;
                c.fail(seed, i, &m, "validation panicked");
                continue;
            }
            Ok(Err(e)) => {
                c.rejected += 1;
                if e.file != origin || (e.key.is_none() && e.line.is_none()) {
                    c.unlocated += 1;
                    c.fail(
                        seed,
                        i,
                        &m,
                        &format!("rejection names no file, key or line: {e}"),
                    );
                }
                if looks_like_debug(&e.message) {
                    c.run_debug_text += 1;
                    c.fail(seed, i, &m, &format!("rejection in Rust debug text: {e}"));
                }
                continue;
            }
            Ok(Ok(sc)) => sc,
        };
        c.accepted += 1;
        let ranges = flatbed::systems::builtin(&sc.plant)
            .map(|s| s.ranges())
            .unwrap_or_default();
        let final_doc: toml::Table = toml::from_str(&m.text).unwrap_or_default();
        for ch in &m.changes {
            let Some(x) = ch.number else { continue };
            // Only a value that is still there (no later change dropped or replaced it).
            let now = flatbed::toml_path::KeyPath::parse(&ch.path)
                .and_then(|p| p.get(&final_doc).cloned())
                .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)));
            if now.is_none_or(|v| v.to_bits() != x.to_bits()) {
                continue;
            }
            let documented: Vec<&(String, KeyRange)> =
                ranges.iter().filter(|(k, _)| covers(k, &ch.path)).collect();
            let outside = documented.iter().any(|(_, r)| !r.contains(x));
            // A number that must be a count or a seed is not in a float range; every float
            // must at least be finite.
            if !x.is_finite() || outside {
                c.silently_invalid += 1;
                c.fail(
                    seed,
                    i,
                    &m,
                    &format!(
                        "accepted {} = {x} outside its documented range {documented:?}",
                        ch.path
                    ),
                );
            }
        }
        if c.accepted % run_every != 0 || c.run >= max_runs {
            continue;
        }
        let Some(short) = shortened(&sc) else {
            continue;
        };
        c.run += 1;
        let t0 = Instant::now();
        let out = catch_unwind(AssertUnwindSafe(|| run_one(&short, path)));
        if t0.elapsed() > RUN_BOUND {
            c.run_slow += 1;
            c.fail(seed, i, &m, &format!("the run took {:?}", t0.elapsed()));
        }
        match out {
            Err(_) => {
                c.run_panics += 1;
                c.fail(seed, i, &m, "the run panicked");
            }
            Ok(Ok(summary)) => match summary.exit {
                flatbed::summary::ExitStatus::Completed => c.run_completed += 1,
                flatbed::summary::ExitStatus::PlantFailed(_) => c.run_plant_failed += 1,
                flatbed::summary::ExitStatus::ReferenceFailed { .. } => c.run_other_exit += 1,
            },
            Ok(Err(e)) => {
                c.run_error += 1;
                if c.run_error_examples.len() < 6 {
                    c.run_error_examples.push(e.clone());
                }
                if looks_like_debug(&e) {
                    c.run_debug_text += 1;
                    c.fail(seed, i, &m, &format!("run error in Rust debug text: {e}"));
                }
            }
        }
    }
    let campaign_files = assets("campaigns");
    for i in 0..campaigns {
        let mut rng = Rng(seed ^ 0xC0FF_EE00 ^ (i as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
        let (path, base_text) = rng.pick(&campaign_files);
        let base: toml::Table = toml::from_str(base_text).expect("shipped campaign parses");
        let m = mutate(&base, base_text, FileKind::Campaign, &mut rng);
        c.mutants += 1;
        let t0 = Instant::now();
        let origin = "mutant-campaign.toml";
        let parsed = catch_unwind(AssertUnwindSafe(|| {
            Campaign::from_toml(
                &m.text,
                origin,
                Some(path),
                &flatbed::systems::Registry::builtin(),
            )
        }));
        if t0.elapsed() > PARSE_BOUND {
            c.slow += 1;
            c.fail(
                seed,
                i,
                &m,
                &format!("campaign validation took {:?}", t0.elapsed()),
            );
        }
        match parsed {
            Err(_) => {
                c.panics += 1;
                c.fail(seed, i, &m, "campaign validation panicked");
            }
            Ok(Err(e)) => {
                c.rejected += 1;
                let msg = format!("{e:#}");
                if !msg.contains(origin) || !(msg.contains("key `") || msg.contains("line ")) {
                    c.unlocated += 1;
                    c.fail(
                        seed,
                        i,
                        &m,
                        &format!("campaign rejection names no file, key or line: {msg}"),
                    );
                }
                if looks_like_debug(&msg) {
                    c.run_debug_text += 1;
                    c.fail(
                        seed,
                        i,
                        &m,
                        &format!("campaign rejection in Rust debug text: {msg}"),
                    );
                }
            }
            Ok(Ok(_)) => {
                c.accepted += 1;
                for ch in m
                    .changes
                    .iter()
                    .filter(|ch| ch.number.is_some_and(|x| !x.is_finite()))
                {
                    c.silently_invalid += 1;
                    c.fail(
                        seed,
                        i,
                        &m,
                        &format!("campaign accepted {} = {:?}", ch.path, ch.number),
                    );
                }
            }
        }
    }
    c
}

/// One mutation of a JSON design file: a number made negative, zero, huge or a string; an array
/// shortened, lengthened or emptied; a string replaced; a key dropped or an unknown key added;
/// an object replaced by a number. Returns what was changed.
fn mutate_json(doc: &mut serde_json::Value, rng: &mut Rng) -> String {
    use serde_json::Value as J;
    fn paths(v: &J, at: String, out: &mut Vec<String>) {
        match v {
            J::Object(o) => {
                for (k, c) in o {
                    let p = format!("{at}/{k}");
                    out.push(p.clone());
                    paths(c, p, out);
                }
            }
            J::Array(a) => {
                for (i, c) in a.iter().enumerate() {
                    let p = format!("{at}/{i}");
                    out.push(p.clone());
                    paths(c, p, out);
                }
            }
            _ => {}
        }
    }
    let mut all = Vec::new();
    paths(doc, String::new(), &mut all);
    let at = rng.pick(&all).clone();
    let (parent, last) = at.rsplit_once('/').expect("a JSON pointer");
    if rng.chance(10) {
        if let Some(J::Object(o)) = doc.pointer_mut(parent) {
            o.remove(last);
        } else if let (Some(J::Array(a)), Ok(i)) = (doc.pointer_mut(parent), last.parse::<usize>())
        {
            a.remove(i);
        }
        return format!("{at}: dropped");
    }
    if rng.chance(5) {
        if let Some(J::Object(o)) = doc.pointer_mut(parent) {
            o.insert("bogus_key".into(), J::from(1.0));
        }
        return format!("{parent}/bogus_key: added");
    }
    let Some(v) = doc.pointer_mut(&at) else {
        return String::new();
    };
    let new = match v {
        J::Number(n) => {
            let x = n.as_f64().unwrap_or(0.0);
            match rng.below(6) {
                0 => J::from(-x),
                1 => J::from(0.0),
                2 => J::from(x * 1e300),
                3 => J::from(99),
                4 => J::from(u64::MAX),
                _ => J::from("1.0"),
            }
        }
        J::String(_) => J::from(*rng.pick(&[
            "",
            "Fx9",
            "r1x_gamma",
            "three-tank",
            "quadrotor",
            "Fires",
            "Quiet",
            "Either",
            "Maybe",
            "sensor",
            "structural",
            "empirical",
        ])),
        J::Array(a) => {
            let mut a = a.clone();
            match rng.below(3) {
                0 => {
                    a.pop();
                }
                1 => {
                    if let Some(x) = a.first().cloned() {
                        a.push(x);
                    }
                }
                _ => a.clear(),
            }
            J::Array(a)
        }
        J::Object(_) => {
            if rng.chance(50) {
                J::from(1.0)
            } else {
                serde_json::json!({ "sensor": 99 })
            }
        }
        J::Bool(b) => J::from(!*b),
        J::Null => J::from(0),
    };
    let what = format!("{at}: set to {new}");
    *v = new;
    what
}

/// Mutants of a design file (and of its thresholds alone, the older form) made for the
/// three-tank scenario, each used by that scenario through `ftc.thresholds`: a rejection names
/// the design file and the key; an accepted design runs (shortened) without a panic.
fn design_mutants(seed: u64, mutants: usize, max_runs: usize, c: &mut Counts) {
    let dir = std::env::temp_dir().join(format!("flatbed-mutation-design-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let base_text = flatbed::systems::builtin("three-tank")
        .expect("built in")
        .builtin_scenario()
        .replacen("duration_s = 500.0", "duration_s = 300.0", 1);
    let base = Scenario::from_toml(
        &base_text,
        "three-tank.toml",
        &flatbed::systems::Registry::builtin(),
    )
    .expect("valid");
    let design = flatbed::systems::builtin_of(&base)
        .expect("system")
        .design(
            &base,
            &flatbed::design::DesignOptions {
                calibration_seeds: 1,
                training_seeds: 1,
            },
        )
        .expect("design");
    let full = serde_json::to_value(&design).expect("json");
    let scenario_path = dir.join("three-tank.toml");
    std::fs::write(
        &scenario_path,
        base_text.replacen(
            "margin = 1.25",
            "margin = 1.25\nthresholds = \"mutant.design.json\"",
            1,
        ),
    )
    .expect("write");
    let sc = Scenario::load(&scenario_path, &flatbed::systems::Registry::builtin()).expect("valid");
    let short = shortened(&sc).expect("shortened");
    let file = dir.join("mutant.design.json");
    let mut runs = 0;
    for i in 0..mutants {
        let mut rng = Rng(seed ^ 0xDE51_6E00 ^ (i as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
        let mut doc = if rng.chance(20) {
            full["thresholds"].clone()
        } else {
            full.clone()
        };
        let changes: Vec<String> = (0..1 + rng.below(2))
            .map(|_| mutate_json(&mut doc, &mut rng))
            .collect();
        let m = Mutant {
            text: doc.to_string(),
            changes: vec![Change {
                path: "design".into(),
                what: changes.join("; "),
                number: None,
            }],
        };
        std::fs::write(&file, &m.text).expect("write");
        c.mutants += 1;
        let t0 = Instant::now();
        let out = catch_unwind(AssertUnwindSafe(|| {
            flatbed::runner::design_for(
                flatbed::systems::builtin_of(&short).expect("built-in system"),
                &short,
                Some(&scenario_path),
            )
        }));
        if t0.elapsed() > PARSE_BOUND {
            c.slow += 1;
            c.fail(
                seed,
                i,
                &m,
                &format!("reading the design took {:?}", t0.elapsed()),
            );
        }
        let d = match out {
            Err(_) => {
                c.panics += 1;
                c.fail(seed, i, &m, "reading the design panicked");
                continue;
            }
            Ok(Err(e)) => {
                c.rejected += 1;
                let msg = format!("{e:#}");
                if !msg.contains("mutant.design.json") || !msg.contains("key `ftc.thresholds`") {
                    c.unlocated += 1;
                    c.fail(
                        seed,
                        i,
                        &m,
                        &format!("design rejection names no file or key: {msg}"),
                    );
                }
                if looks_like_debug(&msg) {
                    c.run_debug_text += 1;
                    c.fail(
                        seed,
                        i,
                        &m,
                        &format!("design rejection in Rust debug text: {msg}"),
                    );
                }
                continue;
            }
            Ok(Ok(d)) => d,
        };
        c.accepted += 1;
        if d.thresholds
            .values
            .iter()
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            c.silently_invalid += 1;
            c.fail(
                seed,
                i,
                &m,
                "accepted a threshold that is not a positive number",
            );
        }
        if runs >= max_runs {
            continue;
        }
        runs += 1;
        c.run += 1;
        let t0 = Instant::now();
        let out = catch_unwind(AssertUnwindSafe(|| {
            flatbed::systems::builtin_of(&short)
                .expect("built-in system")
                .run(&short, &d, &mut NoRecorder)
                .map_err(|e| format!("{e:#}"))
        }));
        if t0.elapsed() > RUN_BOUND {
            c.run_slow += 1;
            c.fail(seed, i, &m, &format!("the run took {:?}", t0.elapsed()));
        }
        match out {
            Err(_) => {
                c.run_panics += 1;
                c.fail(seed, i, &m, "the run with the design panicked");
            }
            Ok(Ok(_)) => c.run_completed += 1,
            Ok(Err(e)) => {
                c.run_error += 1;
                if looks_like_debug(&e) {
                    c.run_debug_text += 1;
                    c.fail(seed, i, &m, &format!("run error in Rust debug text: {e}"));
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn seed() -> u64 {
    std::env::var("FLATBED_MUTATION_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5EED_2026)
}

fn assert_clean(c: &Counts, seed: u64) {
    println!("seed {seed}: {c:#?}");
    assert!(
        c.failures.is_empty(),
        "seed {seed}: {} panics, {} slow, {} unlocated rejections, {} silently accepted invalid, \
         {} run panics, {} slow runs, {} debug texts\n{}",
        c.panics,
        c.slow,
        c.unlocated,
        c.silently_invalid,
        c.run_panics,
        c.run_slow,
        c.run_debug_text,
        c.failures.join("\n")
    );
    assert!(
        c.rejected > 0 && c.accepted > 0,
        "the generator must produce both kinds: {c:?}"
    );
}

#[test]
fn mutated_shipped_files_are_rejected_with_a_location_or_run_to_a_typed_end() {
    let seed = seed();
    let mut c = mutation_campaign(seed, 3000, 200, 3, 120);
    design_mutants(seed, 300, 60, &mut c);
    assert_clean(&c, seed);
    assert!(c.run > 20, "too few accepted mutants ran: {c:?}");
}

#[test]
#[ignore = "12,000 mutants: minutes on 2 cores; run with --ignored --nocapture for the counts"]
fn ten_thousand_mutants() {
    let seed = seed() ^ 0x1000;
    let mut c = mutation_campaign(seed, 11_500, 500, 5, 2000);
    design_mutants(seed, 1000, 200, &mut c);
    assert_clean(&c, seed);
}
