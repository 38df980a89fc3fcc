//! Real-valued options on the command line: one parser for every flag, which refuses NaN, infinities
//! and values outside the flag's range with one message naming the value and the range (clap adds
//! the flag's name).

use std::ops::RangeInclusive;

/// A finite number of type `T` in `range` (with `open_low`, the lower end excluded).
fn parse_in<T>(s: &str, range: RangeInclusive<f64>, open_low: bool, what: &str) -> Result<T, String>
where
    T: std::str::FromStr + Copy + Into<f64>,
{
    let v: T = s.trim().parse().map_err(|_| format!("{s:?} is not a number; expected {what}"))?;
    let x: f64 = v.into();
    let low_ok = if open_low { x > *range.start() } else { x >= *range.start() };
    if !x.is_finite() || !low_ok || x > *range.end() {
        return Err(format!("{s:?} is out of range; expected {what}"));
    }
    Ok(v)
}

/// A finite number > 0 (distances such as `--eps`).
pub fn positive_f64(s: &str) -> Result<f64, String> {
    parse_in(s, 0.0..=f64::MAX, true, "a finite number > 0")
}

/// A finite number ≥ 0 (ranges of random draws).
pub fn non_negative_f64(s: &str) -> Result<f64, String> {
    parse_in(s, 0.0..=f64::MAX, false, "a finite number ≥ 0")
}

/// A probability in [0, 1] (detection thresholds).
pub fn probability_f32(s: &str) -> Result<f32, String> {
    parse_in(s, 0.0..=1.0, false, "a probability in [0, 1]")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_and_out_of_range_values_are_refused() {
        for bad in ["NaN", "nan", "inf", "-inf", "-1", "0", "abc", "", "1e999"] {
            assert!(positive_f64(bad).is_err(), "--eps {bad:?} accepted");
        }
        assert_eq!(positive_f64("3").unwrap(), 3.0);
        assert_eq!(positive_f64(" 1e-3 ").unwrap(), 1e-3);
        assert_eq!(non_negative_f64("0").unwrap(), 0.0);
        assert!(non_negative_f64("-0.5").is_err() && non_negative_f64("NaN").is_err());
        assert_eq!(probability_f32("0").unwrap(), 0.0);
        assert_eq!(probability_f32("1").unwrap(), 1.0);
        for bad in ["1.5", "-0.01", "NaN", "inf"] {
            assert!(probability_f32(bad).is_err(), "--threshold {bad:?} accepted");
        }
        let e = positive_f64("NaN").unwrap_err();
        assert!(e.contains("\"NaN\"") && e.contains("> 0"), "{e}");
    }
}
