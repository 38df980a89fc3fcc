//! OCamCalib's `calib_results.txt` (Scaramuzza's toolbox, `docs/formats.md` §1): five blocks, each
//! after a `#` comment line, of whitespace-separated numbers:
//!
//! 1. the direct polynomial (cam2world, `ocam_model.ss`): its length `n`, then `a0 … a(n−1)`;
//! 2. the inverse polynomial (world2cam, `ocam_model.invpol`): its length, then its coefficients;
//! 3. the distortion centre as row, column (0-based: pixel centres at integers, `docs/conventions.md` §1);
//! 4. the affine parameters `c d e`;
//! 5. the image size as height, width.

use crate::model::CameraModel;
use crate::{Camera, FisheyeCamera};
use anyhow::{anyhow, bail, Context, Result};
use std::fmt::Write;

/// True when the text is an OCamCalib file: its comments name a "mapping function", or its first
/// line that is not a comment is all numbers.
pub(crate) fn detect(text: &str) -> bool {
    if text
        .lines()
        .any(|l| l.trim_start().starts_with('#') && l.to_ascii_lowercase().contains("mapping function"))
    {
        return true;
    }
    let first = text.lines().map(str::trim).find(|l| !l.is_empty() && !l.starts_with('#'));
    first.is_some_and(|l| l.split_whitespace().all(|t| t.parse::<f64>().is_ok()))
}

/// The numbers of the file with their line numbers, read block by block.
struct Tokens<'a> {
    items: Vec<(usize, &'a str)>,
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        let items = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim_start().starts_with('#'))
            .flat_map(|(i, l)| l.split_whitespace().map(move |t| (i + 1, t)))
            .collect();
        Tokens { items, pos: 0 }
    }

    fn next(&mut self) -> Option<(usize, &'a str)> {
        let t = self.items.get(self.pos).copied();
        self.pos += 1;
        t
    }

    /// `n` finite numbers of block `name`; `after` says what they follow, for messages.
    fn numbers(&mut self, name: &str, n: usize, after: &str) -> Result<Vec<f64>> {
        (0..n)
            .map(|i| {
                let (line, tok) = self.next().ok_or_else(|| {
                    anyhow!("{name}: expected {n} numbers{after}, found {i} before the end of the file")
                })?;
                let v: f64 = tok.parse().map_err(|_| {
                    anyhow!("{name} (line {line}): expected {n} numbers{after}, found token `{tok}`")
                })?;
                if !v.is_finite() {
                    bail!("{name} (line {line}): `{tok}` is not finite");
                }
                Ok(v)
            })
            .collect()
    }

    /// A block that starts with its length (at most `max`).
    fn polynomial(&mut self, name: &str, min: usize, max: usize) -> Result<Vec<f64>> {
        let (line, tok) = self.next().ok_or_else(|| {
            anyhow!("{name}: the file ends before it (expected its length, then its coefficients)")
        })?;
        let n: usize = tok.parse().map_err(|_| {
            anyhow!("{name} (line {line}): expected the number of coefficients, found token `{tok}`")
        })?;
        if !(min..=max).contains(&n) {
            bail!("{name} (line {line}): length {n} is outside {min}..={max}");
        }
        self.numbers(name, n, " after the length")
    }
}

const DIRECT: &str = "direct polynomial (cam2world)";
const INVERSE: &str = "inverse polynomial (world2cam)";
const CENTRE: &str = "centre (row, column)";
const AFFINE: &str = "affine parameters (c, d, e)";
const SIZE: &str = "image size (height, width)";

pub(crate) fn camera_from_text(text: &str) -> Result<FisheyeCamera> {
    let mut t = Tokens::new(text);
    let pol = t.polynomial(DIRECT, 1, 16)?;
    let inv = t.polynomial(INVERSE, 0, 32)?;
    let centre = t.numbers(CENTRE, 2, "")?;
    let cde = t.numbers(AFFINE, 3, "")?;
    let hw = t.numbers(SIZE, 2, "")?;
    if let Some((line, tok)) = t.next() {
        bail!("line {line}: unexpected token `{tok}` after the image size (the last block)");
    }
    let dim = |v: f64| -> Result<u32> {
        if !(v >= 1.0 && v <= u32::MAX as f64 && v.fract() == 0.0) {
            bail!("{SIZE}: {v} is not a positive whole number of pixels");
        }
        Ok(v as u32)
    };
    let size = [dim(hw[1])?, dim(hw[0])?];
    let model = CameraModel::ocam_from_file(pol, inv, [centre[0], centre[1]], [cde[0], cde[1], cde[2]]);
    FisheyeCamera::from_model(model, size).context("the OCamCalib parameters")
}

/// The file as OCamCalib writes it, every number in its shortest exact form.
pub(crate) fn text(cam: &FisheyeCamera) -> Result<String> {
    let model = cam.model();
    if !matches!(model, CameraModel::OCam { .. }) {
        bail!("a {} camera has no OCamCalib form", model.title());
    }
    let normalised = super::convert::ocam_normalised(model, (0, 0))?;
    let (pol, inv, centre, cde) = normalised.ocam_file_parameters().expect("an OCam model");
    if inv.is_empty() {
        bail!("OCamCalib's file needs the inverse polynomial (world2cam), which this camera lacks");
    }
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(" ");
    let [w, h] = cam.size();
    let mut s = String::new();
    writeln!(s, "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world\n").unwrap();
    writeln!(s, "{} {}\n", pol.len(), list(&pol)).unwrap();
    writeln!(s, "#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam\n").unwrap();
    writeln!(s, "{} {}\n", inv.len(), list(&inv)).unwrap();
    writeln!(s, "#center: \"row\" and \"column\", starting from 0 (C convention)\n").unwrap();
    writeln!(s, "{}\n", list(&centre)).unwrap();
    writeln!(s, "#affine parameters \"c\", \"d\", \"e\"\n").unwrap();
    writeln!(s, "{}\n", list(&cde)).unwrap();
    writeln!(s, "#image size: \"height\" and \"width\"\n").unwrap();
    writeln!(s, "{h} {w}").unwrap();
    Ok(s)
}
