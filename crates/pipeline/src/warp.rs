//! The warp commands' jobs (`docs/conventions.md` §4): a LUT folder of random Euclidean fisheye
//! warps (`make-luts`), one warp of a bank applied to an image (`warp-image`) and the paper's
//! Figure 3 for it (`warp-figure`, drawn by `benchmarks::figure3`).

use anyhow::{ensure, Context, Result};
use benchmarks::Progress;
use fisheye_camera::{io::load_camera, Camera, FisheyeCamera};
use image::{DynamicImage, GrayImage};
use std::path::{Path, PathBuf};
use warp_lut::lut_set::{write_lut_set, LutSetSpec};
use warp_lut::preprocess::{grey_f32, preprocess_test_image, round_to_u8};
use warp_lut::{remap_u8, FisheyeWarp, PixelMapBuf, WarpBank, WarpSampling};

/// The LUT folder of `make-luts`: a training and a test bank of warps, their LUT files at N×N, and
/// the camera at N×N.
#[derive(Clone, Debug)]
pub struct LutJob {
    /// Camera file of any supported calibration format (`docs/formats.md` §1).
    pub camera: PathBuf,
    /// Side N of the square images the LUTs are for: the camera is centre-cropped to a square and
    /// scaled to N×N.
    pub size: u32,
    /// Number of training warps.
    pub train: usize,
    /// Number of test warps (seed derived from `seed`; checked to share no warp with the training bank).
    pub test: usize,
    /// Seed of the training bank (ChaCha8); the test bank's seed is derived from it.
    pub seed: u64,
    /// Rotation range in degrees: each of rx, ry, rz is uniform in [−R, R].
    pub max_rotation_deg: f64,
    /// Translation range in unit-sphere units: each of tx, ty, tz is uniform in [−T, T].
    pub max_translation: f64,
    /// Output folder: `train_NxN.lut`, `test_NxN.lut`, `camera_NxN.json`, then `train_bank.json`
    /// and `test_bank.json` last (`docs/formats.md` §4).
    pub out: PathBuf,
}

/// What `make-luts` wrote: the number of warps of each bank.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LutCounts {
    pub train: usize,
    pub test: usize,
}

/// Write the LUT folder of `job`; each LUT file is a `note` once written (path, warps, size in
/// MiB, build time in seconds).
pub fn make_luts(job: &LutJob, progress: &dyn Progress) -> Result<LutCounts> {
    let spec = LutSetSpec {
        size: job.size,
        train: job.train,
        test: job.test,
        seed: job.seed,
        sampling: WarpSampling {
            rotation_deg: [-job.max_rotation_deg, job.max_rotation_deg],
            translation: [-job.max_translation, job.max_translation],
        },
    };
    let n = job.size;
    let set = write_lut_set(&job.camera, &spec, &job.out, &mut |path, bank, header, time| {
        let mib = header.file_len() as f64 / (1 << 20) as f64;
        progress.note(&format!(
            "{}: {} warps at {n}×{n}, {mib:.1} MiB, {:.2} s",
            path.display(),
            bank.len(),
            time.as_secs_f64()
        ));
    })?;
    Ok(LutCounts { train: set.train.len(), test: set.test.len() })
}

/// The input of `warp-image` and `warp-figure`: an image, its camera and one warp of a bank.
#[derive(Clone, Debug)]
pub struct WarpInput {
    /// Camera file of the input image as given (any supported calibration format).
    pub camera: PathBuf,
    /// Warp bank JSON (`docs/formats.md` §4).
    pub bank: PathBuf,
    /// Index of the warp in the bank (0-based).
    pub index: usize,
    /// Input image; colour is converted to grey 0.299 R + 0.587 G + 0.114 B.
    pub image: PathBuf,
    /// Work at N×N: the image is centre-cropped to a square, area-downscaled to N×N and rounded to
    /// 8 bits (`docs/conventions.md` §8), the camera cropped and scaled with it. `None`: the image
    /// at its own size, which must be the camera's.
    pub size: Option<u32>,
}

/// The grey image, the camera that goes with it, and the warp.
fn prepare(input: &WarpInput) -> Result<(GrayImage, FisheyeWarp)> {
    let camera = load_camera(&input.camera)?;
    let bank = WarpBank::load(&input.bank)?;
    let params = bank.get(input.index).with_context(|| format!("warp bank {}", input.bank.display()))?;
    let img = datasets::image_file::open(&input.image)?;
    let (grey, cam) = prepared_image(&img, &camera, input.size, &input.image)?;
    Ok((grey, FisheyeWarp::new(cam, params)?))
}

fn prepared_image(
    img: &DynamicImage,
    camera: &FisheyeCamera,
    size: Option<u32>,
    path: &Path,
) -> Result<(GrayImage, FisheyeCamera)> {
    match size {
        Some(n) => {
            let grey = preprocess_test_image(img, n)
                .with_context(|| format!("preprocessing image {}", path.display()))?;
            let cam = camera.square_resized(n).with_context(|| format!("scaling the camera to {n}×{n}"))?;
            Ok((grey, cam))
        }
        None => {
            let dims = [img.width(), img.height()];
            let cam_size = Camera::size(camera);
            ensure!(
                dims == cam_size,
                "image {} is {}×{} but the camera is {}×{}: pass --size N, or a camera of the image's size",
                path.display(),
                dims[0],
                dims[1],
                cam_size[0],
                cam_size[1]
            );
            Ok((round_to_u8(&grey_f32(img)), camera.clone()))
        }
    }
}

/// Write the warped grey image I'(x') = round(bilinear(I, F⁻¹(x'))) to the PNG `out` (zero where
/// F⁻¹ is undefined or outside the image; not multiplied by the mask, `docs/conventions.md` §8).
/// Returns its size `[width, height]` in pixels.
pub fn warp_image(input: &WarpInput, out: &Path) -> Result<[u32; 2]> {
    let (grey, warp) = prepare(input)?;
    let warped = remap_u8(&grey, PixelMapBuf::warp_map(&warp).view());
    atomic_file::write_png(out, &warped)?;
    Ok([warped.width(), warped.height()])
}

/// Write Figure 3 of the input's warp to the PNG `out` (`benchmarks::figure3`: original, warped,
/// unwarped, |difference| inside the mask). Returns the mean |original − unwarped| inside the mask,
/// in grey levels.
pub fn warp_figure(input: &WarpInput, out: &Path) -> Result<f64> {
    let (grey, warp) = prepare(input)?;
    let (figure, mean) = benchmarks::figure3(&grey, &warp)?;
    atomic_file::write_png(out, &figure)?;
    Ok(mean)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fisheye_camera::io::write_camera_json;
    use warp_lut::LutFile;

    fn camera_file(dir: &Path) -> PathBuf {
        let cam = FisheyeCamera::new(&[330.0, -25.0, 40.0, -6.5], [640.3, 482.7], 1.0, [1280, 966]).unwrap();
        let p = dir.join("cam.json");
        write_camera_json(&p, &cam, &serde_json::Map::new()).unwrap();
        p
    }

    fn input(dir: &Path, bank: &Path, index: usize, size: Option<u32>) -> WarpInput {
        let img = image::RgbImage::from_fn(160, 120, |x, y| {
            let v = (128.0 + 60.0 * ((x as f64 / 13.0).sin() + (y as f64 / 17.0).cos())) as u8;
            image::Rgb([v, v / 2, 255 - v])
        });
        let image = dir.join("in.png");
        img.save(&image).unwrap();
        WarpInput { camera: camera_file(dir), bank: bank.to_path_buf(), index, image, size }
    }

    #[test]
    fn make_luts_then_warp_image_and_figure() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("luts");
        let job = LutJob {
            camera: camera_file(dir.path()),
            size: 32,
            train: 6,
            test: 3,
            seed: 5,
            max_rotation_deg: 30.0,
            max_translation: 0.3,
            out: out.clone(),
        };
        assert_eq!(make_luts(&job, &benchmarks::Hidden).unwrap(), LutCounts { train: 6, test: 3 });
        let train = WarpBank::load(&out.join("train_bank.json")).unwrap();
        let test = WarpBank::load(&out.join("test_bank.json")).unwrap();
        assert_eq!((train.len(), test.len(), train.seed), (6, 3, 5));
        test.ensure_disjoint(&train).unwrap();
        let cam = load_camera(&out.join("camera_32x32.json")).unwrap();
        let lut = LutFile::open_for(&out.join("train_32x32.lut"), &cam, &train).unwrap();
        assert_eq!(lut.len(), 6);
        LutFile::open_for(&out.join("test_32x32.lut"), &cam, &test).unwrap();

        let bank = out.join("train_bank.json");
        let warped = dir.path().join("w.png");
        assert_eq!(warp_image(&input(dir.path(), &bank, 2, Some(32)), &warped).unwrap(), [32, 32]);
        let w = datasets::image_file::open(&warped).unwrap().to_luma8();
        assert_eq!(w.dimensions(), (32, 32));
        // The file equals remapping the preprocessed image through the LUT's warp map.
        let src = preprocess_test_image(&datasets::image_file::open(&dir.path().join("in.png")).unwrap(), 32)
            .unwrap();
        assert_eq!(w, remap_u8(&src, lut.warp_map(2)));

        let fig = dir.path().join("fig.png");
        let mean = warp_figure(&input(dir.path(), &bank, 0, Some(32)), &fig).unwrap();
        assert!(mean.is_finite() && mean >= 0.0, "{mean}");
        let (w, h) = datasets::image_file::open(&fig).unwrap().to_rgb8().dimensions();
        assert!(w > 4 * 32 && h > 32, "four titled panels and a colour bar: {w}×{h}");
    }

    #[test]
    fn bad_inputs_are_clear_errors() {
        let dir = tempfile::tempdir().unwrap();
        let bank = dir.path().join("bank.json");
        WarpBank::sample(1, 2, &WarpSampling::default()).unwrap().save(&bank).unwrap();
        let out = dir.path().join("w.png");
        let e = format!("{:#}", warp_image(&input(dir.path(), &bank, 2, Some(32)), &out).unwrap_err());
        assert!(e.contains("bank.json") && e.contains("2 warps"), "{e}");
        let e = format!("{:#}", warp_image(&input(dir.path(), &bank, 0, None), &out).unwrap_err());
        assert!(e.contains("160×120") && e.contains("--size"), "{e}");
        assert!(!out.exists(), "no output on error");
        let mut args = input(dir.path(), &bank, 0, Some(32));
        args.image = dir.path().join("missing.png");
        let e = format!("{:#}", warp_image(&args, &out).unwrap_err());
        assert!(e.contains("missing.png"), "{e}");
    }
}
