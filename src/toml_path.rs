//! Key paths into TOML documents (`three_tank.noise.level_sigma_m`, `faults[0].onset_s`): where
//! a key is written (its line, for error messages) and how to read or replace its value (for
//! campaign sweeps and calibration variations, which change a scenario by key path).

use std::fmt;
use toml::Value;

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Step {
    /// A key of a table.
    Key(String),
    /// An element of an array (0-based).
    Index(usize),
}

/// A dotted key path with optional array indices: `a.b[2].c`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct KeyPath(pub Vec<Step>);

impl KeyPath {
    /// Parses `a.b[2].c`; `None` for an empty path, an empty key or a bad index.
    pub fn parse(s: &str) -> Option<Self> {
        let mut steps = Vec::new();
        for part in s.split('.') {
            let (key, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            if key.is_empty() || key.contains(']') {
                return None;
            }
            steps.push(Step::Key(key.to_string()));
            while let Some(r) = rest.strip_prefix('[') {
                let end = r.find(']')?;
                steps.push(Step::Index(r[..end].parse().ok()?));
                rest = &r[end + 1..];
            }
            if !rest.is_empty() {
                return None;
            }
        }
        if steps.is_empty() {
            None
        } else {
            Some(Self(steps))
        }
    }

    /// This path with `prefix` in front.
    pub fn under(&self, prefix: &str) -> Self {
        let mut steps = vec![Step::Key(prefix.to_string())];
        steps.extend(self.0.iter().cloned());
        Self(steps)
    }

    /// The value at this path, if present.
    pub fn get<'a>(&self, root: &'a toml::Table) -> Option<&'a Value> {
        let (first, rest) = self.0.split_first()?;
        let Step::Key(k) = first else { return None };
        let mut v = root.get(k)?;
        for step in rest {
            v = match step {
                Step::Key(k) => v.as_table()?.get(k)?,
                Step::Index(i) => v.as_array()?.get(*i)?,
            };
        }
        Some(v)
    }

    /// Replaces (or inserts, for a missing last key of an existing table, creating missing
    /// intermediate tables) the value at this path. Errors say which step does not exist.
    pub fn set(&self, root: &mut toml::Table, value: Value) -> Result<(), String> {
        let Some((Step::Key(first), rest)) = self.0.split_first() else {
            return Err(format!("`{self}` does not start with a key"));
        };
        if rest.is_empty() {
            root.insert(first.clone(), value);
            return Ok(());
        }
        let mut cur = root
            .entry(first.clone())
            .or_insert_with(|| Value::Table(toml::Table::new()));
        for (i, step) in rest.iter().enumerate() {
            let last = i + 1 == rest.len();
            cur = match step {
                Step::Key(k) => {
                    let table = cur.as_table_mut().ok_or_else(|| {
                        format!("`{self}`: `{k}` is inside a value that is not a table")
                    })?;
                    if last {
                        table.insert(k.clone(), value);
                        return Ok(());
                    }
                    table
                        .entry(k.clone())
                        .or_insert_with(|| Value::Table(toml::Table::new()))
                }
                Step::Index(ix) => {
                    let array = cur.as_array_mut().ok_or_else(|| {
                        format!("`{self}`: [{ix}] indexes a value that is not an array")
                    })?;
                    let len = array.len();
                    let slot = array.get_mut(*ix).ok_or_else(|| {
                        format!("`{self}`: index {ix} is past the end ({len} entries)")
                    })?;
                    if last {
                        *slot = value;
                        return Ok(());
                    }
                    slot
                }
            };
        }
        Ok(())
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Step::Key(k) if i == 0 => write!(f, "{k}")?,
                Step::Key(k) => write!(f, ".{k}")?,
                Step::Index(ix) => write!(f, "[{ix}]")?,
            }
        }
        Ok(())
    }
}

impl From<&serde_path_to_error::Path> for KeyPath {
    fn from(p: &serde_path_to_error::Path) -> Self {
        use serde_path_to_error::Segment;
        Self(
            p.iter()
                .filter_map(|s| match s {
                    Segment::Map { key } => Some(Step::Key(key.clone())),
                    Segment::Seq { index } => Some(Step::Index(*index)),
                    Segment::Enum { .. } | Segment::Unknown => None,
                })
                .collect(),
        )
    }
}

/// The 1-based line of byte `offset` in `text`.
pub fn line_of_offset(text: &str, offset: usize) -> usize {
    text.as_bytes()
        .iter()
        .take(offset.min(text.len()))
        .filter(|b| **b == b'\n')
        .count()
        + 1
}

/// The line (1-based) where the deepest existing prefix of `path` is written in `text`: the
/// key's own line when it exists, else its nearest enclosing table's. `None` when the text does
/// not parse or no step of the path exists.
pub fn line_of(text: &str, path: &KeyPath) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut value: Option<&DeValue<'_>> = None;
    let mut found: Option<std::ops::Range<usize>> = None;
    for step in &path.0 {
        let next = match (step, value) {
            (Step::Key(k), None) => table
                .get_key_value(k.as_str())
                .map(|(key, v)| (key.span(), v)),
            (Step::Key(k), Some(DeValue::Table(t))) => {
                table = t;
                table
                    .get_key_value(k.as_str())
                    .map(|(key, v)| (key.span(), v))
            }
            (Step::Index(i), Some(DeValue::Array(a))) => a.get(*i).map(|v| (v.span(), v)),
            _ => None,
        };
        let Some((span, v)) = next else { break };
        found = Some(span);
        value = Some(v.get_ref());
    }
    found.map(|s| line_of_offset(text, s.start))
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "name = \"a\"\n\n[sec]\nx = 1.0\n\n[sec.inner]\ny = 2\n\n[[faults]]\nt = 1\n\n[[faults]]\nt = 2\n";

    #[test]
    fn paths_parse_and_print_back() {
        for s in ["a", "a.b", "faults[1].t", "a.b[0][2].c"] {
            assert_eq!(KeyPath::parse(s).map(|p| p.to_string()).as_deref(), Some(s));
        }
        for bad in ["", ".a", "a..b", "a[x]", "a[1", "a]"] {
            assert_eq!(KeyPath::parse(bad), None, "{bad}");
        }
    }

    #[test]
    fn lines_are_found_for_keys_tables_and_array_entries() {
        let line = |p: &str| KeyPath::parse(p).and_then(|k| line_of(DOC, &k));
        assert_eq!(line("name"), Some(1));
        assert_eq!(line("sec.x"), Some(4));
        assert_eq!(line("sec.inner.y"), Some(7));
        assert_eq!(line("faults[1].t"), Some(13));
        // A missing key reports its nearest enclosing table.
        assert_eq!(line("sec.inner.missing"), line("sec.inner"));
        assert_eq!(line("nowhere"), None);
    }

    #[test]
    fn values_are_replaced_in_place() -> Result<(), String> {
        let mut t: toml::Table = toml::from_str(DOC).map_err(|e| e.to_string())?;
        let p = KeyPath::parse("sec.inner.y").ok_or("path")?;
        p.set(&mut t, Value::Float(0.5))?;
        assert_eq!(p.get(&t), Some(&Value::Float(0.5)));
        let q = KeyPath::parse("faults[1].t").ok_or("path")?;
        q.set(&mut t, Value::Integer(9))?;
        assert_eq!(q.get(&t), Some(&Value::Integer(9)));
        assert!(
            KeyPath::parse("faults[5].t")
                .ok_or("path")?
                .set(&mut t, Value::Integer(1))
                .is_err()
        );
        assert!(
            KeyPath::parse("name.x")
                .ok_or("path")?
                .set(&mut t, Value::Integer(1))
                .is_err()
        );
        Ok(())
    }
}
