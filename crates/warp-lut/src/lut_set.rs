//! A complete LUT folder, as `make-luts` writes it: disjoint train and test banks sampled from one
//! seed, their LUT files at `N×N`, and the camera at that size. Layout of `out`:
//! `train_NxN.lut`, `test_NxN.lut`, `camera_NxN.json`, then `train_bank.json` and `test_bank.json`
//! last — their presence marks a complete folder (`docs/formats.md` §4, §5).

use crate::{lut, LutFile, LutHeader, WarpBank, WarpSampling};
use anyhow::{Context, Result};
use fisheye_camera::io::{load_camera, write_camera_json};
use fisheye_camera::FisheyeCamera;
use std::path::Path;
use std::time::{Duration, Instant};

/// What to sample and build.
#[derive(Clone, Debug, PartialEq)]
pub struct LutSetSpec {
    /// Side N of the square images (the camera is centre-cropped to a square and scaled to N×N).
    pub size: u32,
    /// Training warps.
    pub train: usize,
    /// Test warps (seed derived from `seed`; disjoint from the training bank).
    pub test: usize,
    /// Seed of the training bank.
    pub seed: u64,
    pub sampling: WarpSampling,
}

/// The banks and the camera a LUT folder was built for.
pub struct LutSet {
    pub train: WarpBank,
    pub test: WarpBank,
    /// The camera at `N×N`.
    pub camera: FisheyeCamera,
}

/// Build the LUT folder `out` for the camera file `camera_file`; `built` hears of each LUT file
/// when it is written (path, bank, header, build time).
pub fn write_lut_set(
    camera_file: &Path,
    spec: &LutSetSpec,
    out: &Path,
    built: &mut dyn FnMut(&Path, &WarpBank, &LutHeader, Duration),
) -> Result<LutSet> {
    let camera = load_camera(camera_file)?;
    let cam = camera.square_resized(spec.size).with_context(|| {
        format!("scaling camera {} to {}×{}", camera_file.display(), spec.size, spec.size)
    })?;
    let (train, test) = WarpBank::sample_train_test(spec.seed, spec.train, spec.test, &spec.sampling)?;
    let size = [spec.size, spec.size];
    for (split, bank) in [("train", &train), ("test", &test)] {
        let path = lut::lut_path(out, split, size);
        let t0 = Instant::now();
        let header = LutFile::build(&path, &cam, bank)?;
        built(&path, bank, &header, t0.elapsed());
    }
    let cam_path = out.join(format!("camera_{}x{}.json", size[0], size[1]));
    let mut extra = serde_json::Map::new();
    extra.insert("source".into(), camera_file.display().to_string().into());
    write_camera_json(&cam_path, &cam, &extra)?;
    // Banks last: their presence marks a complete output directory.
    for (name, bank) in [("train_bank.json", &train), ("test_bank.json", &test)] {
        bank.save(&out.join(name))?;
    }
    Ok(LutSet { train, test, camera: cam })
}
