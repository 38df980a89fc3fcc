//! Image sizes on the command line: one syntax for every flag — `WxH` (width first; `x` or `X`,
//! spaces allowed) or a single `N` for an `N×N` square — and one parser; each flag adds only its
//! bounds (and, for square-only flags, that both sides agree).

/// Largest side any size flag accepts (pixels): beyond it allocations run to gigabytes.
pub const MAX_SIDE: u32 = 16_384;

/// `WxH` or `N` → `[W, H]`, both sides in `min..=MAX_SIDE`.
fn parse(s: &str, min: u32) -> Result<[u32; 2], String> {
    let number = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("size {s:?}: {:?} is not a whole number of pixels", v.trim()))
    };
    let [w, h] = match s.split_once(['x', 'X']) {
        Some((w, h)) => [number(w)?, number(h)?],
        None => {
            let n = number(s)?;
            [n, n]
        }
    };
    if w < min || h < min || w > MAX_SIDE || h > MAX_SIDE {
        return Err(format!(
            "size {s:?}: each side must be {min} to {MAX_SIDE} px (WxH, width first, or N for N×N)"
        ));
    }
    Ok([w, h])
}

/// `WxH` or `N`, sides ≥ 16 (the benchmarks' `--rep-size`, `--hc-size`).
pub fn parse_wxh_16(s: &str) -> Result<[u32; 2], String> {
    parse(s, 16)
}

/// `WxH` or `N`, sides ≥ 8 (`detect`/`match --size`, `shapes --size`).
pub fn parse_wxh_8(s: &str) -> Result<[u32; 2], String> {
    parse(s, 8)
}

/// `WxH` or `N`, sides ≥ 1 (`fit-camera --size`: the calibrated image).
pub fn parse_camera_size(s: &str) -> Result<[u32; 2], String> {
    parse(s, 1)
}

/// A square side: `N` or `NxN`, `N ≥ 16` (`adapt --size`, `make-fisheye-set --side`).
pub fn parse_square(s: &str) -> Result<u32, String> {
    let [w, h] = parse(s, 16)?;
    if w != h {
        return Err(format!("size {s:?}: this flag takes a square, N or NxN"));
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_syntax_for_every_flag() {
        assert_eq!(parse_wxh_16("320x240").unwrap(), [320, 240]);
        assert_eq!(parse_wxh_16(" 64 X 48").unwrap(), [64, 48]);
        assert_eq!(parse_wxh_16("480X640").unwrap(), [480, 640], "width first, whatever the case of x");
        assert_eq!(parse_wxh_16("256").unwrap(), [256, 256]);
        assert!(parse_wxh_16("8x8").is_err() && parse_wxh_16("100000x100000").is_err());
        assert_eq!(parse_wxh_8("640x480").unwrap(), [640, 480]);
        assert!(parse_wxh_8("4x4").is_err() && parse_wxh_8("ax3").is_err() && parse_wxh_8("").is_err());
        assert_eq!(parse_camera_size("1280x960").unwrap(), [1280, 960]);
        assert!(parse_camera_size("0x5").is_err() && parse_camera_size("4294967295x4294967295").is_err());
        assert_eq!(parse_square("256").unwrap(), 256);
        assert_eq!(parse_square("512x512").unwrap(), 512);
        assert!(parse_square("512x256").unwrap_err().contains("square"));
        assert!(parse_wxh_8("ax160").unwrap_err().contains("not a whole number"));
    }
}
