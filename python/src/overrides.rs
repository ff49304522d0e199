//! Python's `overrides` dict as the scenario keys it replaces.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use vxn_engine::scenario::ScenarioOverride;

/// `{"render.rgb_resolution": 32, ...}` as overrides, in the dict's order. Keys must be strings
/// and values booleans, integers, floats, strings, or lists of those.
pub fn scenario_overrides(overrides: &Bound<'_, PyDict>) -> PyResult<Vec<ScenarioOverride>> {
    overrides
        .iter()
        .map(|(key, value)| {
            let key: String = key.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "override keys are dotted strings such as \"render.rgb_resolution\", \
                     not {}",
                    key.repr()
                        .map_or_else(|_| "?".into(), |repr| repr.to_string())
                ))
            })?;
            let value = toml_value(&value)
                .map_err(|message| PyValueError::new_err(format!("override {key}: {message}")))?;
            let text = format!("{key}={value}");
            text.parse::<ScenarioOverride>()
                .map_err(|message| PyValueError::new_err(format!("override {key}: {message}")))
        })
        .collect()
}

/// A Python value as a TOML value.
fn toml_value(value: &Bound<'_, PyAny>) -> Result<toml_edit::Value, String> {
    // `bool` is a subclass of `int`, so it is tested first.
    if value.is_instance_of::<PyBool>() {
        return Ok(toml_edit::Value::from(
            value.extract::<bool>().unwrap_or(false),
        ));
    }
    if value.is_instance_of::<PyInt>() {
        return value
            .extract::<i64>()
            .map(toml_edit::Value::from)
            .map_err(|_| "an integer beyond 64 bits".to_string());
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml_edit::Value::from(
            value.extract::<f64>().unwrap_or(f64::NAN),
        ));
    }
    if value.is_instance_of::<PyString>() {
        return value
            .extract::<String>()
            .map(toml_edit::Value::from)
            .map_err(|error| error.to_string());
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let mut array = toml_edit::Array::new();
        for item in value.try_iter().map_err(|error| error.to_string())? {
            array.push(toml_value(&item.map_err(|error| error.to_string())?)?);
        }
        return Ok(toml_edit::Value::Array(array));
    }
    Err(format!(
        "expected a bool, int, float, str or list, found {}",
        value
            .get_type()
            .name()
            .map_or_else(|_| "?".into(), |name| name.to_string())
    ))
}
