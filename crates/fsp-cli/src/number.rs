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

/// An angle in degrees in (0, 89] (angular RANSAC thresholds such as `--ransac-deg`).
pub fn angle_deg(s: &str) -> Result<f64, String> {
    parse_in(s, 0.0..=89.0, true, "an angle in degrees in (0, 89]")
}

/// A detection threshold: a probability in [0, 1) (no probability reaches 1, so 1 would keep
/// nothing).
pub fn threshold_f32(s: &str) -> Result<f32, String> {
    let v: f32 = parse_in(s, 0.0..=1.0, false, "a probability in [0, 1)")?;
    if v >= 1.0 {
        return Err(format!(
            "{s:?} keeps no point (no probability reaches 1); expected a probability in [0, 1)"
        ));
    }
    Ok(v)
}

/// Lowe's ratio in (0, 1] (`match --ratio`: 0 keeps no match).
pub fn ratio_f32(s: &str) -> Result<f32, String> {
    parse_in(s, 0.0..=1.0, true, "a ratio in (0, 1] (0 keeps no match)")
}

/// An angle range's bound in degrees, [0, 180] (`make-luts --max-rotation-deg`: an angle about one
/// axis needs no more).
pub fn rotation_deg(s: &str) -> Result<f64, String> {
    parse_in(s, 0.0..=180.0, false, "an angle in degrees in [0, 180]")
}

/// Most pixels one NMS side may span (far beyond any useful box; the images are at most 16 384 px).
pub const MAX_NMS: u32 = 1024;

/// A box NMS side in pixels, `1..=MAX_NMS`.
pub fn nms_side(s: &str) -> Result<u32, String> {
    let v: u32 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number of pixels; expected 1 to {MAX_NMS}"))?;
    if !(1..=MAX_NMS).contains(&v) {
        return Err(format!("{v} px is outside 1 to {MAX_NMS} px"));
    }
    Ok(v)
}

/// Most warps one `make-luts` bank may hold (each warp is `N²·16` bytes of LUT file).
pub const MAX_WARPS: usize = 20_000;
/// Largest square side `make-luts` builds LUTs for (one warp at 2048² is 64 MiB).
pub const MAX_LUT_SIDE: u32 = 2048;

/// An integer count in `1..=max`: zero would make the command succeed having done nothing.
fn count_in(s: &str, max: usize) -> Result<usize, String> {
    let v: usize =
        s.trim().parse().map_err(|_| format!("{s:?} is not a whole number; expected 1 to {max}"))?;
    if v == 0 {
        return Err("0 leaves nothing to do; expected at least 1".into());
    }
    if v > max {
        return Err(format!("{v} is above the limit of {max}"));
    }
    Ok(v)
}

/// A count ≥ 1 (images, pairs, sequences, warps per image).
pub fn count(s: &str) -> Result<usize, String> {
    count_in(s, 100_000_000)
}

/// A warp count for a LUT bank, `1..=MAX_WARPS`.
pub fn warp_count(s: &str) -> Result<usize, String> {
    count_in(s, MAX_WARPS)
}

/// A square LUT side (`N` or `NxN`) in `16..=MAX_LUT_SIDE` pixels.
pub fn lut_side(s: &str) -> Result<u32, String> {
    let v = crate::size::parse_square(s)?;
    if !(16..=MAX_LUT_SIDE).contains(&v) {
        return Err(format!("{v} px is outside 16 to {MAX_LUT_SIDE} px"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_refuse_zero_and_sizes_beyond_their_limits() {
        assert_eq!(count("3").unwrap(), 3);
        for bad in ["0", "-1", "x", "1.5", ""] {
            assert!(count(bad).is_err(), "{bad:?}");
        }
        assert!(
            warp_count("20000").is_ok() && warp_count("20001").is_err() && warp_count("100000000").is_err()
        );
        assert!(lut_side("256").is_ok() && lut_side("100000").is_err() && lut_side("8").is_err());
        assert!(lut_side("4096").unwrap_err().contains("2048"));
    }

    #[test]
    fn non_finite_and_out_of_range_values_are_refused() {
        for bad in ["NaN", "nan", "inf", "-inf", "-1", "0", "abc", "", "1e999"] {
            assert!(positive_f64(bad).is_err(), "--eps {bad:?} accepted");
        }
        assert_eq!(positive_f64("3").unwrap(), 3.0);
        assert_eq!(positive_f64(" 1e-3 ").unwrap(), 1e-3);
        assert_eq!(non_negative_f64("0").unwrap(), 0.0);
        assert!(non_negative_f64("-0.5").is_err() && non_negative_f64("NaN").is_err());
        assert_eq!(threshold_f32("0").unwrap(), 0.0);
        assert_eq!(threshold_f32("0.015").unwrap(), 0.015);
        for bad in ["1", "1.5", "-0.01", "NaN", "inf"] {
            assert!(threshold_f32(bad).is_err(), "--threshold {bad:?} accepted");
        }
        assert_eq!(ratio_f32("1").unwrap(), 1.0);
        assert_eq!(ratio_f32("0.8").unwrap(), 0.8);
        for bad in ["0", "-0.5", "1.01", "NaN"] {
            assert!(ratio_f32(bad).is_err(), "--ratio {bad:?} accepted");
        }
        assert!(rotation_deg("180").is_ok() && rotation_deg("1e300").is_err() && rotation_deg("-1").is_err());
        assert_eq!(nms_side("4").unwrap(), 4);
        for bad in ["0", "-1", "1025", "x"] {
            assert!(nms_side(bad).is_err(), "--nms {bad:?} accepted");
        }
        let e = positive_f64("NaN").unwrap_err();
        assert!(e.contains("\"NaN\"") && e.contains("> 0"), "{e}");
    }
}
