//! `src/` is in layers, one direction only: each top-level module uses only modules of its own
//! layer or of the layers before it in [`LAYERS`], and no top-level modules import each other
//! in a circle. The table is the one ARCHITECTURE.md draws; a `use crate::…` (or a
//! `crate::…` path anywhere in code) against it fails here, as CI fails a crate that depends
//! the wrong way.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers of `src/`, first to last, each with its top-level modules.
const LAYERS: [(&str, &[&str]); 8] = [
    (
        "leaves",
        &[
            "limits",
            "toml_path",
            "output",
            "mcap_log",
            "scene",
            "seeds",
            "error_text",
        ],
    ),
    ("config", &["scenario", "system_info"]),
    ("records", &["record"]),
    ("loop", &["closed_loop", "stepper"]),
    ("design", &["design"]),
    ("systems", &["systems"]),
    (
        "drivers",
        &["runner", "experiments", "campaign", "artifacts"],
    ),
    ("cli", &["cli", "prelude"]),
];

/// Files of `src/` that are no module of the layers: the crate root and the binary.
const ROOTS: [&str; 2] = ["lib.rs", "main.rs"];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, ms)| ms.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src/ is readable") {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a file of `src/` belongs to (`src/scenario/ftc.rs` → `scenario`).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("inside src/");
    let first = rel.components().next().expect("a component");
    let name = first.as_os_str().to_string_lossy();
    name.strip_suffix(".rs").unwrap_or(&name).to_string()
}

/// Code without comments (line comments, doc comments, and block comments), so that prose
/// naming a module does not count as an import. String literals are kept as they are: no
/// source here writes `crate::` inside a string.
fn code_of(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix("//") {
            rest = after.find('\n').map_or("", |i| &after[i..]);
        } else if let Some(after) = rest.strip_prefix("/*") {
            rest = after.find("*/").map_or("", |i| &after[i + 2..]);
        } else {
            let c = rest.chars().next().expect("not empty");
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// The top-level modules a piece of code names through `crate::<module>`, including those
/// inside `use crate::{a, b::…}` groups.
fn crate_modules(code: &str) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut found = BTreeSet::new();
    for (i, _) in code.match_indices("crate::") {
        let before = code[..i].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
            continue; // e.g. `flatbed_crate::` or `$crate::`
        }
        let after = &code[i + "crate::".len()..];
        if let Some(group) = after.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for part in group[..end].split(',') {
                let name = ident(part.trim());
                if !name.is_empty() && name != "self" {
                    found.insert(name);
                }
            }
        } else {
            let name = ident(after);
            if !name.is_empty() {
                found.insert(name);
            }
        }
    }
    found
}

/// Every top-level module's imports of other top-level modules, from the files of `src/`.
fn import_graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in files {
        let rel = file.strip_prefix(&src).expect("inside src/");
        if ROOTS.iter().any(|r| rel == Path::new(r)) {
            continue;
        }
        let module = module_of(&src, &file);
        let text = std::fs::read_to_string(&file).expect("readable");
        let deps = crate_modules(&code_of(&text));
        let entry = graph.entry(module.clone()).or_default();
        entry.extend(deps.into_iter().filter(|d| *d != module));
    }
    graph
}

#[test]
fn every_top_level_module_of_src_has_a_layer() {
    let graph = import_graph();
    let missing: Vec<&String> = graph.keys().filter(|m| layer_of(m).is_none()).collect();
    assert!(
        missing.is_empty(),
        "modules of src/ in no layer (add them to LAYERS and ARCHITECTURE.md): {missing:?}"
    );
}

#[test]
fn src_imports_point_down_the_layers_only() {
    let graph = import_graph();
    let mut against = Vec::new();
    for (module, deps) in &graph {
        let Some(own) = layer_of(module) else {
            continue;
        };
        for dep in deps {
            match layer_of(dep) {
                Some(l) if l <= own => {}
                Some(l) => against.push(format!(
                    "{module} ({}) uses {dep} ({})",
                    LAYERS[own].0, LAYERS[l].0
                )),
                None => against.push(format!("{module} uses {dep}, which has no layer")),
            }
        }
    }
    assert!(
        against.is_empty(),
        "imports against the layers:\n{}",
        against.join("\n")
    );
}

#[test]
fn no_top_level_modules_of_src_import_each_other_in_a_circle() {
    let graph = import_graph();
    // Depth-first search for a back edge; the circle found is printed.
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(m.to_string(), 1);
        path.push(m.to_string());
        for d in graph.get(m).into_iter().flatten() {
            match state.get(d.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = path.iter().position(|p| p == d).expect("on the path");
                    let mut circle = path[start..].to_vec();
                    circle.push(d.clone());
                    return Some(circle);
                }
                0 if graph.contains_key(d) => {
                    if let Some(c) = visit(d, graph, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in graph.keys() {
        if state.get(m.as_str()).copied().unwrap_or(0) == 0 {
            let circle = visit(m, &graph, &mut state, &mut Vec::new());
            assert!(
                circle.is_none(),
                "import circle: {}",
                circle.unwrap_or_default().join(" → ")
            );
        }
    }
}

#[test]
fn the_layer_check_sees_imports_in_groups_and_paths_but_not_in_comments() {
    let code = code_of(
        "use crate::{scenario::Scenario, limits};\n// crate::cli in prose\n\
         /// [`crate::campaign`] in a doc\nfn f() { crate::design::x(); $crate::no(); }\n",
    );
    let found = crate_modules(&code);
    let expected: BTreeSet<String> = ["scenario", "limits", "design"]
        .into_iter()
        .map(String::from)
        .collect();
    assert_eq!(found, expected);
}
