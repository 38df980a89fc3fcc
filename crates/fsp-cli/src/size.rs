//! Image sizes on the command line: one parser for every flag. Each flag keeps the syntax it has
//! always accepted — `WxH` for most, `HxW` for `shapes --size`, `x` or `X` as the separator except
//! for `fit-camera --size` (lower-case `x` only) — and its own lower bound and error message.

use anyhow::{bail, Context, Result};

/// How one flag writes a size.
struct Syntax {
    /// Separators between the two numbers.
    separators: &'static [char],
    /// Whether spaces around the numbers are allowed.
    trim: bool,
}

const EITHER_X: Syntax = Syntax { separators: &['x', 'X'], trim: true };
const LOWER_X: Syntax = Syntax { separators: &['x'], trim: false };

/// The two fields of `AxB`, or `None` without a separator.
fn fields<'a>(s: &'a str, syntax: &Syntax) -> Option<(&'a str, &'a str)> {
    let (a, b) = s.split_once(syntax.separators)?;
    Some(if syntax.trim { (a.trim(), b.trim()) } else { (a, b) })
}

/// `WxH` → `[W, H]`, both sides ≥ 16 (the benchmarks' `--rep-size`, `--hc-size`).
pub fn parse_wxh_16(s: &str) -> Result<[u32; 2]> {
    let (w, h) = fields(s, &EITHER_X).with_context(|| format!("size {s:?}: expected WxH"))?;
    let (w, h): (u32, u32) = (w.parse().context("size width")?, h.parse().context("size height")?);
    anyhow::ensure!(w >= 16 && h >= 16, "size {s:?}: sides must be ≥ 16 px");
    Ok([w, h])
}

/// `WxH` → `[W, H]`, both sides ≥ 8 (`detect`/`match --size`).
pub fn parse_wxh_8(s: &str) -> Result<[u32; 2]> {
    let (w, h) = fields(s, &EITHER_X).with_context(|| format!("--size {s:?}: expected WxH, e.g. 640x480"))?;
    let p = |v: &str| v.parse::<u32>().with_context(|| format!("--size {s:?}: {v:?} is not a size"));
    let (w, h) = (p(w)?, p(h)?);
    anyhow::ensure!(w >= 8 && h >= 8, "--size {s:?}: both sides must be at least 8 px");
    Ok([w, h])
}

/// `WIDTHxHEIGHT` (lower-case `x`, no spaces) → `[W, H]`, both positive (`fit-camera --size`).
pub fn parse_camera_size(s: &str) -> Result<[u32; 2]> {
    let parsed = fields(s, &LOWER_X).and_then(|(a, b)| Some([a.parse().ok()?, b.parse().ok()?]));
    match parsed {
        Some([w, h]) if w > 0 && h > 0 => Ok([w, h]),
        _ => bail!("expected WIDTHxHEIGHT with positive integers, e.g. 1024x1024, found `{s}`"),
    }
}

/// `HEIGHTxWIDTH` → `(height, width)` (`shapes --size`, the SuperPoint paper's order).
pub fn parse_hxw(s: &str) -> Result<(usize, usize)> {
    let parsed = fields(s, &EITHER_X).and_then(|(h, w)| Some((h.parse().ok()?, w.parse().ok()?)));
    parsed.with_context(|| format!("--size '{s}': expected HEIGHTxWIDTH, e.g. 120x160"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_flag_keeps_its_syntax() {
        assert_eq!(parse_wxh_16("320x240").unwrap(), [320, 240]);
        assert_eq!(parse_wxh_16(" 64 X 48").unwrap(), [64, 48]);
        assert!(parse_wxh_16("8x8").is_err() && parse_wxh_16("320").is_err());
        assert_eq!(parse_wxh_8("640x480").unwrap(), [640, 480]);
        assert!(parse_wxh_8("640").is_err() && parse_wxh_8("4x4").is_err() && parse_wxh_8("ax3").is_err());
        assert_eq!(parse_camera_size("1280x960").unwrap(), [1280, 960]);
        for bad in ["1280", "0x5", "ax5", "12X5", " 12x5"] {
            assert!(parse_camera_size(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_hxw("120x160").unwrap(), (120, 160));
        assert_eq!(parse_hxw("64X48").unwrap(), (64, 48));
        assert!(parse_hxw("120").is_err());
        assert!(parse_hxw("ax160").unwrap_err().to_string().contains("HEIGHTxWIDTH"));
    }
}
