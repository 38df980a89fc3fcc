//! Typed access to JSON fields by dotted path, with errors that name the field.

use anyhow::{anyhow, bail, Context, Result};
use serde_json::Value;

/// The value at a dotted path (`"intrinsic.k1"`) of a JSON document.
pub fn field<'a>(doc: &'a Value, path: &str) -> Result<&'a Value> {
    let mut v = doc;
    for key in path.split('.') {
        let obj =
            v.as_object().ok_or_else(|| anyhow!("field `{path}`: `{key}`'s parent is not an object"))?;
        v = obj.get(key).ok_or_else(|| anyhow!("field `{path}`: missing"))?;
    }
    Ok(v)
}

/// A finite number.
pub fn number_value(v: &Value, path: &str) -> Result<f64> {
    let x = v.as_f64().ok_or_else(|| anyhow!("field `{path}`: expected a number, found {v}"))?;
    if !x.is_finite() {
        bail!("field `{path}`: {x} is not finite");
    }
    Ok(x)
}

/// The finite number at `path`.
pub fn number(doc: &Value, path: &str) -> Result<f64> {
    number_value(field(doc, path)?, path)
}

/// A positive whole number (an image dimension; `1280.0` is accepted, `1280.5` is not).
pub fn dimension_value(v: &Value, path: &str) -> Result<u32> {
    let x = number_value(v, path)?;
    if !(x >= 1.0 && x <= u32::MAX as f64 && x.fract() == 0.0) {
        bail!("field `{path}`: {x} is not a positive whole number of pixels");
    }
    Ok(x as u32)
}

/// An array of finite numbers at `path`, of a length in `len`.
pub fn numbers(doc: &Value, path: &str, len: std::ops::RangeInclusive<usize>) -> Result<Vec<f64>> {
    let arr = field(doc, path)?
        .as_array()
        .ok_or_else(|| anyhow!("field `{path}`: expected an array of numbers"))?;
    if !len.contains(&arr.len()) {
        bail!("field `{path}`: expected {}..={} numbers, found {}", len.start(), len.end(), arr.len());
    }
    arr.iter().enumerate().map(|(i, v)| number_value(v, &format!("{path}[{i}]"))).collect()
}

/// Parse a whole file as JSON. Errors name the file (and line/column for malformed JSON).
pub fn read_json(path: &std::path::Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: malformed JSON", path.display()))
}
