//! The Oxford RobotCar SDK `models/` folder (`docs/conventions.md` §3).
//!
//! - `<camera>.txt`: first line `fx fy cx cy` of the undistorted pinhole image (pixels), then the 4×4
//!   `G_camera_image`, which this crate does not use.
//! - `<camera>_distortion_lut.bin`: little-endian `f64`, `2·W·H` values: first the `W·H` distorted `x`,
//!   then the `W·H` distorted `y`; entry `i = row·W + col` belongs to the undistorted pixel `(col, row)`.
//!   The LUT maps undistorted → distorted pixels.
//!
//! Neither file stores the image size: it comes from the camera's name ([`default_size`]) or the caller.

use crate::{Camera, FisheyeCamera, PinholeCamera};
use anyhow::{anyhow, bail, Context, Result};
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A distortion LUT: for every undistorted pixel `(col, row)`, the distorted pixel it samples.
#[derive(Clone, Debug, PartialEq)]
pub struct DistortionLut {
    /// `[width, height]` of both images (pixels).
    pub size: [u32; 2],
    /// Distorted `x` of undistorted pixel `(col, row)` at index `row·W + col`.
    pub x: Vec<f64>,
    /// Distorted `y`, same indexing.
    pub y: Vec<f64>,
}

impl DistortionLut {
    /// The distorted pixel of undistorted pixel `(col, row)`.
    pub fn at(&self, col: u32, row: u32) -> [f64; 2] {
        let i = row as usize * self.size[0] as usize + col as usize;
        [self.x[i], self.y[i]]
    }

    /// Bilinear interpolation of the LUT at a non-integer undistorted pixel; `None` outside the grid
    /// of pixel centres or where a neighbour is not finite.
    pub fn interpolate(&self, px: [f64; 2]) -> Option<[f64; 2]> {
        let [w, h] = self.size;
        let (fx, fy) = (px[0].floor(), px[1].floor());
        if !(fx >= 0.0 && fy >= 0.0 && px[0] <= (w - 1) as f64 && px[1] <= (h - 1) as f64) {
            return None;
        }
        let (c0, r0) = (fx as u32, fy as u32);
        let (c1, r1) = ((c0 + 1).min(w - 1), (r0 + 1).min(h - 1));
        let (tx, ty) = (px[0] - fx, px[1] - fy);
        let mut out = [0.0; 2];
        for (k, o) in out.iter_mut().enumerate() {
            let v = |c, r| self.at(c, r)[k];
            *o = (1.0 - ty) * ((1.0 - tx) * v(c0, r0) + tx * v(c1, r0))
                + ty * ((1.0 - tx) * v(c0, r1) + tx * v(c1, r1));
        }
        out.iter().all(|v| v.is_finite()).then_some(out)
    }
}

/// A camera of the SDK's `models/` folder: the undistorted pinhole and the distortion LUT.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotCarModel {
    /// Camera name (`mono_left`, …).
    pub name: String,
    /// Intrinsics of the undistorted image (from `<camera>.txt`).
    pub pinhole: PinholeCamera,
    pub lut: DistortionLut,
}

/// Image size of the SDK's cameras by name: mono cameras 1024×1024, stereo (Bumblebee) 1280×960.
pub fn default_size(camera: &str) -> Option<[u32; 2]> {
    if camera.starts_with("mono_") {
        Some([1024, 1024])
    } else if camera.starts_with("stereo_") {
        Some([1280, 960])
    } else {
        None
    }
}

/// `DIR/<camera>.txt`.
pub fn intrinsics_path(dir: &Path, camera: &str) -> PathBuf {
    dir.join(format!("{camera}.txt"))
}

/// `DIR/<camera>_distortion_lut.bin`.
pub fn lut_path(dir: &Path, camera: &str) -> PathBuf {
    dir.join(format!("{camera}_distortion_lut.bin"))
}

/// Read camera `camera` of a models folder. `size` defaults to [`default_size`].
pub fn read_models(dir: &Path, camera: &str, size: Option<[u32; 2]>) -> Result<RobotCarModel> {
    let size = size.or_else(|| default_size(camera)).ok_or_else(|| {
        anyhow!("camera `{camera}`: unknown image size (not a mono_* or stereo_* camera); give it explicitly")
    })?;
    let pinhole = read_intrinsics(&intrinsics_path(dir, camera), size)?;
    let lut = read_distortion_lut(&lut_path(dir, camera), size)?;
    Ok(RobotCarModel { name: camera.to_string(), pinhole, lut })
}

/// Parse the first line `fx fy cx cy` of an intrinsics file into a pinhole camera of `size`.
pub fn read_intrinsics(path: &Path, size: [u32; 2]) -> Result<PinholeCamera> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let ctx = || format!("intrinsics file {}", path.display());
    let line = text
        .lines()
        .next()
        .ok_or_else(|| anyhow!("line 1 (`fx fy cx cy`): file is empty"))
        .with_context(ctx)?;
    let vals = line
        .split_whitespace()
        .zip(["fx", "fy", "cx", "cy"])
        .map(|(tok, name)| {
            let v: f64 =
                tok.parse().map_err(|_| anyhow!("line 1, field `{name}`: `{tok}` is not a number"))?;
            if !v.is_finite() {
                bail!("line 1, field `{name}`: {v} is not finite");
            }
            Ok(v)
        })
        .collect::<Result<Vec<f64>>>()
        .with_context(ctx)?;
    if vals.len() != 4 || line.split_whitespace().count() != 4 {
        return Err(anyhow!("line 1: expected 4 numbers `fx fy cx cy`, found `{line}`")).with_context(ctx);
    }
    PinholeCamera::new([vals[0], vals[1]], [vals[2], vals[3]], size).with_context(ctx)
}

/// Read a distortion LUT of a `size[0]×size[1]` camera. Errors on a wrong file size and on any
/// non-finite value (naming the entry and its pixel).
pub fn read_distortion_lut(path: &Path, size: [u32; 2]) -> Result<DistortionLut> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let n = size[0] as usize * size[1] as usize;
    let ctx = || format!("distortion LUT {}", path.display());
    if bytes.len() != 16 * n {
        return Err(anyhow!(
            "file size: expected 2·{}·{} f64 values ({} bytes), found {} bytes",
            size[0],
            size[1],
            16 * n,
            bytes.len()
        ))
        .with_context(ctx);
    }
    let vals: Vec<f64> = bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect();
    if let Some(i) = vals.iter().position(|v| !v.is_finite()) {
        let (half, j) = if i < n { ("x", i) } else { ("y", i - n) };
        let (col, row) = (j % size[0] as usize, j / size[0] as usize);
        return Err(anyhow!(
            "value {i} (distorted {half} of undistorted pixel ({col}, {row})) is {}, not finite",
            vals[i]
        ))
        .with_context(ctx);
    }
    let (x, y) = vals.split_at(n);
    Ok(DistortionLut { size, x: x.to_vec(), y: y.to_vec() })
}

/// The LUT that `fisheye` and `pinhole` imply: each undistorted pixel centre `(col, row)` is unprojected
/// with the pinhole and projected with the fisheye. Both cameras must have the same size. Errors when
/// some undistorted pixel lies beyond the fisheye's θ_max (the LUT could not hold it).
pub fn synthesize_lut(fisheye: &FisheyeCamera, pinhole: &PinholeCamera) -> Result<DistortionLut> {
    let size = pinhole.size();
    if fisheye.size() != size {
        bail!("fisheye size {:?} differs from pinhole size {size:?}", fisheye.size());
    }
    let rays = pinhole.unproject_grid_f64();
    let distorted = fisheye.project_points(&rays);
    if let Some(i) = distorted.iter().position(|d| !d[0].is_finite()) {
        let w = size[0] as usize;
        bail!("undistorted pixel ({}, {}) is beyond the fisheye model's θ_max", i % w, i / w);
    }
    Ok(DistortionLut {
        size,
        x: distorted.iter().map(|d| d[0]).collect(),
        y: distorted.iter().map(|d| d[1]).collect(),
    })
}

/// Write a LUT in the SDK's binary format, atomically.
pub fn write_distortion_lut(path: &Path, lut: &DistortionLut) -> Result<()> {
    let mut bytes = vec![0u8; 8 * (lut.x.len() + lut.y.len())];
    bytes.par_chunks_mut(8).zip(lut.x.par_iter().chain(lut.y.par_iter())).for_each(|(b, v)| {
        b.copy_from_slice(&v.to_le_bytes());
    });
    atomic_file::write_bytes(path, &bytes)
}

/// Write an intrinsics file: `fx fy cx cy` (shortest exact decimal form) and an identity
/// `G_camera_image` (this crate does not use it).
pub fn write_intrinsics(path: &Path, pinhole: &PinholeCamera) -> Result<()> {
    atomic_file::write_with(path, |w| {
        let [fx, fy] = pinhole.focal;
        let [cx, cy] = pinhole.principal_point;
        writeln!(w, "{fx:?} {fy:?} {cx:?} {cy:?}")?;
        for r in 0..4 {
            let row: Vec<&str> = (0..4).map(|c| if r == c { "1.000000" } else { "0.000000" }).collect();
            writeln!(w, "{}", row.join(" "))?;
        }
        Ok(())
    })
}

/// Write `DIR/<camera>.txt` and `DIR/<camera>_distortion_lut.bin` for a known fisheye model seen
/// through `pinhole`'s undistorted image (see [`synthesize_lut`]).
pub fn write_models(
    dir: &Path,
    camera: &str,
    fisheye: &FisheyeCamera,
    pinhole: &PinholeCamera,
) -> Result<()> {
    let lut =
        synthesize_lut(fisheye, pinhole).with_context(|| format!("synthesising the LUT of `{camera}`"))?;
    write_intrinsics(&intrinsics_path(dir, camera), pinhole)?;
    write_distortion_lut(&lut_path(dir, camera), &lut)
}
