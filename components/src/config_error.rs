//! Configuration errors shared by every crate: a dotted key, what was expected there, and — once a
//! reader attaches them — the file and the line and column where the key is written.

use std::fmt;
use std::path::PathBuf;

/// A configuration value that cannot be used.
///
/// Each configuration type's `validate` returns one with the key relative to its own table
/// (`rgb_resolution`); the table that holds it prefixes its name with [`ConfigError::within`]
/// (`render.rgb_resolution`), and the reader of the file adds the file and place with
/// [`ConfigError::in_file`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigError {
    /// The file the configuration was read from, when known.
    pub file: Option<PathBuf>,
    /// 1-based line and column in that file, when known.
    pub location: Option<(usize, usize)>,
    /// Dotted key path, when known.
    pub key: Option<String>,
    /// What was expected and what was found.
    pub message: String,
}

impl ConfigError {
    /// An error at `key` (relative to the table being validated).
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: None,
            location: None,
            key: Some(key.into()),
            message: message.into(),
        }
    }

    /// An error about the file or document as a whole, not one key.
    pub fn whole(message: impl Into<String>) -> Self {
        Self {
            file: None,
            location: None,
            key: None,
            message: message.into(),
        }
    }

    /// The same error seen from the table that holds the validated one under `table`.
    pub fn within(mut self, table: &str) -> Self {
        self.key = Some(match self.key {
            Some(key) => format!("{table}.{key}"),
            None => table.to_string(),
        });
        self
    }

    /// The same error located in `file`, at `location` when known.
    pub fn in_file(mut self, file: impl Into<PathBuf>, location: Option<(usize, usize)>) -> Self {
        self.file = Some(file.into());
        self.location = location.or(self.location);
        self
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, formatter: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut separator = "";
        if let Some(file) = &self.file {
            write!(formatter, "{}", file.display())?;
            separator = ", ";
        }
        if let Some((line, column)) = self.location {
            write!(formatter, "{separator}line {line}, column {column}")?;
            separator = ", ";
        }
        if let Some(key) = &self.key {
            write!(formatter, "{separator}key `{key}`")?;
            separator = ": ";
        } else if !separator.is_empty() {
            separator = ": ";
        }
        write!(formatter, "{separator}{}", self.message.trim_end())
    }
}

impl std::error::Error for ConfigError {}

/// Range checks with the messages every configuration table uses; the first failure is kept.
#[derive(Debug, Default)]
pub struct ConfigChecks {
    failure: Option<ConfigError>,
}

impl ConfigChecks {
    /// Records a failure at `key` unless one was recorded already.
    pub fn fail(&mut self, key: impl Into<String>, message: impl Into<String>) {
        if self.failure.is_none() {
            self.failure = Some(ConfigError::new(key, message));
        }
    }

    /// Records a failure from a nested table's own `validate`, its key under `table`.
    pub fn nested(&mut self, table: &str, result: Result<(), ConfigError>) {
        if let (None, Err(error)) = (&self.failure, result) {
            self.failure = Some(error.within(table));
        }
    }

    /// `ok`, or "expected {expected}".
    pub fn require(&mut self, key: &str, ok: bool, expected: &str) {
        if !ok {
            self.fail(key, format!("expected {expected}"));
        }
    }

    /// An integer within `min..=max`.
    pub fn count(&mut self, key: &str, value: u64, min: u64, max: u64) {
        if !(min..=max).contains(&value) {
            self.fail(
                key,
                format!("expected an integer from {min} to {max}, found {value}"),
            );
        }
    }

    /// A finite number within `min..=max`. A value that an `f32` holds exactly (most settings
    /// are `f32`) is compared with the bounds rounded to `f32` too, so that a setting written as
    /// a bound (`cell_size = 0.01`, stored as the `f32` just below 0.01) is within it.
    pub fn number(&mut self, key: &str, value: f64, min: f64, max: f64) {
        let (min, max) = if f64::from(value as f32) == value {
            (f64::from(min as f32), f64::from(max as f32))
        } else {
            (min, max)
        };
        if !(value.is_finite() && value >= min && value <= max) {
            self.fail(
                key,
                format!(
                    "expected a number from {} to {}, found {}",
                    Short(min),
                    Short(max),
                    Short(value)
                ),
            );
        }
    }

    /// A finite number above zero.
    pub fn positive(&mut self, key: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(
                key,
                format!("expected a positive number, found {}", Short(value)),
            );
        }
    }

    /// Any finite number.
    pub fn finite(&mut self, key: &str, value: f64) {
        if !value.is_finite() {
            self.fail(
                key,
                format!("expected a finite number, found {}", Short(value)),
            );
        }
    }

    /// A non-empty list without repeated entries.
    pub fn distinct<T: PartialEq + fmt::Debug>(&mut self, key: &str, values: &[T]) {
        if values.is_empty() {
            self.fail(key, "expected at least one entry, found an empty list");
        }
        for (index, value) in values.iter().enumerate() {
            if values[..index].contains(value) {
                self.fail(
                    key,
                    format!("expected each entry once, found {value:?} twice"),
                );
            }
        }
    }

    /// The first failure, if any.
    pub fn finish(self) -> Result<(), ConfigError> {
        self.failure.map_or(Ok(()), Err)
    }
}

/// A number printed as the f32 it came from was written (`0.3`, not `0.30000001192092896`).
struct Short(f64);

impl fmt::Display for Short {
    fn fmt(&self, formatter: &mut fmt::Formatter<'_>) -> fmt::Result {
        let narrow = self.0 as f32;
        if f64::from(narrow) == self.0 || self.0.is_nan() {
            write!(formatter, "{narrow}")
        } else {
            write!(formatter, "{}", self.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_names_its_file_place_and_full_key() {
        let error = ConfigError::new("rgb_resolution", "expected an integer from 8 to 1024")
            .within("render")
            .in_file("scenarios/x.toml", Some((4, 1)));
        assert_eq!(
            error.to_string(),
            "scenarios/x.toml, line 4, column 1, key `render.rgb_resolution`: expected an \
             integer from 8 to 1024"
        );
        assert_eq!(
            ConfigError::new("a", "expected b").to_string(),
            "key `a`: expected b"
        );
        assert_eq!(
            ConfigError::whole("cannot be read")
                .in_file("x.toml", None)
                .to_string(),
            "x.toml: cannot be read"
        );
    }

    #[test]
    fn checks_keep_the_first_failure_and_print_f32_values_as_written() {
        let mut checks = ConfigChecks::default();
        // A setting at a bound is within it, though its f32 lies below the bound's f64.
        checks.number("cell_size", f64::from(0.01f32), 0.01, 1.0);
        checks.number("cell_size", f64::from(0.3f32), 0.5, 1.0);
        checks.count("steps", 0, 1, 10);
        let error = checks.finish().unwrap_err();
        assert_eq!(error.key.as_deref(), Some("cell_size"));
        assert_eq!(error.message, "expected a number from 0.5 to 1, found 0.3");
        let mut checks = ConfigChecks::default();
        checks.distinct("tasks", &[1, 2, 1]);
        assert!(
            checks
                .finish()
                .unwrap_err()
                .message
                .contains("found 1 twice")
        );
        let mut checks = ConfigChecks::default();
        checks.nested("episodes", Err(ConfigError::new("min", "expected more")));
        assert_eq!(
            checks.finish().unwrap_err().key.as_deref(),
            Some("episodes.min")
        );
    }
}
