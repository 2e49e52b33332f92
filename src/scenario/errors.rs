//! Errors of scenario and campaign files: [`ScenarioError`] (located in a file: file, key, line)
//! and [`FieldError`] (a key path and a message, before it is located), and [`typed`], which
//! deserializes a value naming the key of the first failure.

use crate::toml_path::{KeyPath, line_of};
use serde::de::DeserializeOwned;
use std::fmt;

/// A scenario (or campaign) file that cannot be used, located as precisely as possible.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file (or `built-in …` for embedded text).
    pub file: String,
    /// The offending key path (`three_tank.noise.level_sigma_m`), when one is to blame.
    pub key: Option<String>,
    /// The 1-based line of that key in the file, when it is written there.
    pub line: Option<usize>,
    /// What is wrong, in words.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ": line {l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": key `{k}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// A problem found in one value, before it is located in a file: the key path (relative to
/// what was being checked) and the message.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Key path of the value.
    pub key: KeyPath,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for FieldError {
    /// ``key `ftc.margin`: must be …`` (just the message when no key is to blame).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.0.is_empty() {
            f.write_str(&self.message)
        } else {
            write!(f, "key `{}`: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for FieldError {}

impl FieldError {
    /// An error at key path `key` (dotted, e.g. `noise.level_sigma_m`).
    pub fn new(key: &str, message: impl Into<String>) -> Self {
        Self {
            key: KeyPath::parse(key).unwrap_or_default(),
            message: message.into(),
        }
    }

    /// The same error with `prefix` in front of its key.
    pub fn under(mut self, prefix: &str) -> Self {
        self.key = self.key.under(prefix);
        self
    }

    /// Locates the error in a file's text.
    pub fn locate(&self, file: &str, text: Option<&str>) -> ScenarioError {
        let key = (!self.key.0.is_empty()).then(|| self.key.to_string());
        ScenarioError {
            file: file.to_string(),
            line: text.and_then(|t| line_of(t, &self.key)),
            key,
            message: self.message.clone(),
        }
    }
}

/// Deserializes `value` as `T`, reporting the key path of the first failure.
/// A missing required key is reported at its own path (serde names only its table).
pub fn typed<T: DeserializeOwned>(value: toml::Value) -> Result<T, FieldError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let message = e.inner().message().to_string();
        let mut key = KeyPath::from(e.path());
        if let Some(field) = message
            .strip_prefix("missing field `")
            .and_then(|m| m.strip_suffix('`'))
        {
            key.0.push(crate::toml_path::Step::Key(field.to_string()));
        }
        FieldError { key, message }
    })
}
