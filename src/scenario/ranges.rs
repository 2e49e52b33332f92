//! Documented value ranges: [`KeyRange`] is the one place a numeric key's bounds are written,
//! read by the check ([`check_ranges`]), its error message and `flatbed systems`
//! ([`documented_ranges`] collects what a validation checked).

use super::FieldError;
use serde::Serialize;
use std::fmt;

/// The documented range of one numeric key: the one place its bounds are written, read by the
/// check (through [`check_ranges`]), its error message and `flatbed systems`. Every number is
/// also required to be finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyRange {
    /// Key path relative to what is checked (`noise.level_sigma_m`); `[*]` stands for every
    /// element of an array (`faults[*].onset_s`), and a key whose value is an array of numbers
    /// applies to each element.
    pub key: &'static str,
    /// Lower bound.
    pub min: f64,
    /// Whether the lower bound itself is excluded (a quantity that must be positive).
    pub min_open: bool,
    /// Upper bound (inclusive).
    pub max: f64,
    /// Unit, for messages (`s`, `m^3/s`; empty when dimensionless).
    pub unit: &'static str,
}

impl KeyRange {
    /// `key` ∈ [min, max].
    pub const fn closed(key: &'static str, min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            key,
            min,
            min_open: false,
            max,
            unit,
        }
    }

    /// `key` ∈ (0, max]: a positive quantity.
    pub const fn positive(key: &'static str, max: f64, unit: &'static str) -> Self {
        Self {
            key,
            min: 0.0,
            min_open: true,
            max,
            unit,
        }
    }

    /// Whether `v` is finite and in the range.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && v <= self.max
            && if self.min_open {
                v > self.min
            } else {
                v >= self.min
            }
    }

    /// Checks `v`, naming `key` (the range's own key, or one element of it) in the error.
    pub fn check_as(&self, key: &str, v: f64) -> Result<(), FieldError> {
        if self.contains(v) {
            Ok(())
        } else if self.min_open && self.min == 0.0 {
            let unit = if self.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", self.unit)
            };
            Err(FieldError::new(
                key,
                format!(
                    "must be a positive number of at most {}{unit}, got {v}",
                    self.max
                ),
            ))
        } else {
            Err(FieldError::new(
                key,
                format!("must be a number in {self}, got {v}"),
            ))
        }
    }

    /// Checks `v` at the range's own key.
    pub fn check(&self, v: f64) -> Result<(), FieldError> {
        self.check_as(self.key, v)
    }
}

impl fmt::Display for KeyRange {
    /// `[0, 1e7] s`, `(0, 1e6] kg`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.min_open { '(' } else { '[' };
        write!(f, "{open}{}, {}]", Short(self.min), Short(self.max))?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// A bound as people write it: `1e7`, `0.05`, `1e-6`.
struct Short(f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && !(1e-3..1e5).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Checks that `v` is finite and inside `range` (inclusive), naming `key`: for bounds that
/// depend on other values (a level under the tank's height); fixed ones are [`KeyRange`]s.
pub fn check_range(
    key: &str,
    v: f64,
    range: std::ops::RangeInclusive<f64>,
    unit: &str,
) -> Result<(), FieldError> {
    if v.is_finite() && range.contains(&v) {
        Ok(())
    } else {
        Err(FieldError::new(
            key,
            format!(
                "must be a number in [{}, {}] {unit}, got {v}",
                range.start(),
                range.end()
            ),
        ))
    }
}

/// Checks that `v` is finite and positive (> 0) and at most `max`, naming `key`: for bounds
/// that depend on other values (a step of at most `dt_s`); fixed ones are [`KeyRange`]s.
pub fn check_positive(key: &str, v: f64, max: f64, unit: &str) -> Result<(), FieldError> {
    if v.is_finite() && v > 0.0 && v <= max {
        Ok(())
    } else {
        Err(FieldError::new(
            key,
            format!("must be a positive number of at most {max} {unit}, got {v}"),
        ))
    }
}

/// The key prefix in force and the ranges checked so far, while [`documented_ranges`] runs.
type Collected = (String, Vec<(String, KeyRange)>);

thread_local! {
    /// While [`documented_ranges`] runs: the key prefix in force and the ranges checked so far.
    static COLLECTED: std::cell::RefCell<Option<Collected>> =
        const { std::cell::RefCell::new(None) };
}

/// Runs `f` with `prefix` (a system's section key) in front of the keys of the ranges
/// [`check_ranges`] applies inside it, for [`documented_ranges`].
pub(crate) fn with_range_prefix<T>(prefix: &str, f: impl FnOnce() -> T) -> T {
    let old = COLLECTED.with(|c| {
        c.borrow_mut()
            .as_mut()
            .map(|(p, _)| std::mem::replace(p, prefix.to_string()))
    });
    let out = f();
    if let Some(old) = old {
        COLLECTED.with(|c| {
            if let Some((p, _)) = c.borrow_mut().as_mut() {
                *p = old;
            }
        });
    }
    out
}

/// Whether [`documented_ranges`] is collecting on this thread.
pub(super) fn collecting_ranges() -> bool {
    COLLECTED.with(|c| c.borrow().is_some())
}

/// The ranges [`check_ranges`] applied while `f` ran, with full key paths: what a check
/// documents is exactly what it checks. `System::ranges` (in `systems`) runs a system's built-in scenario
/// through validation this way.
pub fn documented_ranges(f: impl FnOnce()) -> Vec<(String, KeyRange)> {
    COLLECTED.with(|c| *c.borrow_mut() = Some((String::new(), Vec::new())));
    f();
    let mut all = COLLECTED
        .with(|c| c.borrow_mut().take())
        .map(|(_, v)| v)
        .unwrap_or_default();
    // A table checked twice (as written, then typed with its defaults) is listed once.
    let mut seen = std::collections::HashSet::new();
    all.retain(|(k, _)| seen.insert(k.clone()));
    all
}

/// Checks every range of `ranges` on the serialized form of `value` (a typed section, so
/// defaults are checked too): each number at a range's key must be finite and inside it; keys
/// that are absent (optional values) are skipped. Errors name the key (with the element's
/// index for arrays).
pub fn check_ranges<T: Serialize>(ranges: &[KeyRange], value: &T) -> Result<(), FieldError> {
    COLLECTED.with(|c| {
        if let Some((prefix, seen)) = c.borrow_mut().as_mut() {
            for r in ranges {
                let key = if prefix.is_empty() {
                    r.key.to_string()
                } else {
                    format!("{prefix}.{}", r.key)
                };
                seen.push((key, *r));
            }
        }
    });
    let value = toml::Value::try_from(value)
        .map_err(|e| FieldError::new("", format!("cannot be checked: {e}")))?;
    for r in ranges {
        let mut found = Vec::new();
        visit(&value, r.key, String::new(), &mut found);
        for (key, v) in found {
            match v {
                toml::Value::Float(x) => r.check_as(&key, *x)?,
                toml::Value::Integer(i) => r.check_as(&key, *i as f64)?,
                toml::Value::Array(items) => {
                    for (i, item) in items.iter().enumerate() {
                        let x = item.as_float().or(item.as_integer().map(|i| i as f64));
                        r.check_as(&format!("{key}[{i}]"), x.unwrap_or(f64::NAN))?;
                    }
                }
                other => {
                    return Err(FieldError::new(
                        &key,
                        format!("must be a number, got a {}", other.type_str()),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The values at `pattern` (dotted keys, `[*]` for every element) under `v`, with their paths.
fn visit<'a>(
    v: &'a toml::Value,
    pattern: &str,
    path: String,
    out: &mut Vec<(String, &'a toml::Value)>,
) {
    let (head, rest) = match pattern.split_once('.') {
        Some((h, r)) => (h, Some(r)),
        None => (pattern, None),
    };
    let (key, every) = match head.strip_suffix("[*]") {
        Some(k) => (k, true),
        None => (head, false),
    };
    let Some(child) = v.as_table().and_then(|t| t.get(key)) else {
        return;
    };
    let here = if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    };
    let mut next = |value: &'a toml::Value, at: String| match rest {
        Some(r) => visit(value, r, at, out),
        None => out.push((at, value)),
    };
    if every {
        for (i, item) in child.as_array().into_iter().flatten().enumerate() {
            next(item, format!("{here}[{i}]"));
        }
    } else {
        next(child, here);
    }
}
