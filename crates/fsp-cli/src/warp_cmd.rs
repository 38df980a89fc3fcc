//! make-luts, warp-image, warp-figure: random Euclidean fisheye warps (`docs/conventions.md` §4).

use crate::stdout::outln;
use anyhow::{ensure, Context, Result};
use clap::Args;
use fisheye_camera::{io::load_camera, FisheyeCamera};
use image::GrayImage;
use std::path::{Path, PathBuf};
use warp_lut::lut_set::{write_lut_set, LutSetSpec};
use warp_lut::preprocess::{grey_f32, preprocess_test_image, round_to_u8};
use warp_lut::{remap_u8, FisheyeWarp, PixelMapBuf, WarpBank, WarpSampling};

#[derive(Args)]
pub struct MakeLutsArgs {
    /// Camera file of any supported calibration format, auto-detected (docs/formats.md §1).
    #[arg(long)]
    pub camera: PathBuf,
    /// Side N of the square images the LUTs are for (16 to 2048): the camera is centre-cropped to a
    /// square (offset floor((W−H)/2) along the longer side) and scaled to N×N.
    #[arg(long, default_value_t = 256, value_parser = crate::number::lut_side)]
    pub size: u32,
    /// Number of training warps (1 to 20 000). Each warp takes N²·16 bytes of LUT file: 1 MiB at
    /// 256², so the default 2000 warps write a 2 GiB file.
    #[arg(long, default_value_t = 2000, value_parser = crate::number::warp_count)]
    pub train: usize,
    /// Number of test warps (1 to 20 000; seed derived from --seed; checked to share no warp with
    /// the training bank).
    #[arg(long, default_value_t = 300, value_parser = crate::number::warp_count)]
    pub test: usize,
    /// Seed of the training bank (ChaCha8); the test bank's seed is derived from it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Rotation range in degrees: each of rx, ry, rz is uniform in [−R, R].
    #[arg(long, default_value_t = 30.0, value_parser = crate::number::rotation_deg)]
    pub max_rotation_deg: f64,
    /// Translation range in unit-sphere units: each of tx, ty, tz is uniform in [−T, T] (T < 1/√3).
    #[arg(long, default_value_t = 0.3, value_parser = crate::number::non_negative_f64)]
    pub max_translation: f64,
    /// Output directory. Writes train_NxN.lut and test_NxN.lut (binary LUT files, format in the
    /// warp-lut crate's `lut` module), camera_NxN.json (the camera at N×N), then train_bank.json
    /// and test_bank.json (docs/formats.md §4) last.
    #[arg(long)]
    pub out: PathBuf,
    /// No summary lines; errors still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

pub fn make_luts(args: MakeLutsArgs) -> Result<()> {
    let spec = LutSetSpec {
        size: args.size,
        train: args.train,
        test: args.test,
        seed: args.seed,
        sampling: WarpSampling {
            rotation_deg: [-args.max_rotation_deg, args.max_rotation_deg],
            translation: [-args.max_translation, args.max_translation],
        },
    };
    let set = write_lut_set(&args.camera, &spec, &args.out, &mut |path, bank, header, time| {
        if args.quiet {
            return;
        }
        let mib = header.file_len() as f64 / (1 << 20) as f64;
        let n = args.size;
        eprintln!(
            "{}: {} warps at {n}×{n}, {mib:.1} MiB, {:.2} s",
            path.display(),
            bank.len(),
            time.as_secs_f64()
        );
    })?;
    if !args.quiet {
        outln!(
            "wrote {} (train {} warps, test {} warps, seed {})",
            args.out.display(),
            set.train.len(),
            set.test.len(),
            args.seed
        )?;
    }
    Ok(())
}

/// The options shared by warp-image and warp-figure.
#[derive(Args)]
pub struct WarpInputArgs {
    /// Camera file of the input image as given (any supported calibration format, docs/formats.md §1).
    #[arg(long)]
    pub camera: PathBuf,
    /// Warp bank JSON (docs/formats.md §4), e.g. the train_bank.json or test_bank.json of make-luts.
    #[arg(long)]
    pub bank: PathBuf,
    /// Index of the warp in the bank (0-based).
    #[arg(long)]
    pub index: usize,
    /// Input image (PNG, JPEG, PPM/PGM); colour is converted to grey 0.299 R + 0.587 G + 0.114 B.
    #[arg(long)]
    pub image: PathBuf,
    /// Work at N×N: the image is centre-cropped to a square (offset floor((W−H)/2) along the longer
    /// side), area-downscaled to N×N and rounded to 8 bits (`docs/conventions.md` §8), and the camera is cropped and
    /// scaled with it. Without --size the image is used at its own size, which must be the camera's.
    #[arg(long, value_parser = crate::size::parse_square)]
    pub size: Option<u32>,
    /// No summary lines; errors still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

/// The grey image, the camera that goes with it, and the warp.
fn prepare(args: &WarpInputArgs) -> Result<(GrayImage, FisheyeWarp)> {
    let camera = load_camera(&args.camera)?;
    let bank = WarpBank::load(&args.bank)?;
    let params = bank.get(args.index).with_context(|| format!("warp bank {}", args.bank.display()))?;
    let img = datasets::image_file::open(&args.image)?;
    let (grey, cam) = prepared_image(&img, &camera, args.size, &args.image)?;
    Ok((grey, FisheyeWarp::new(cam, params)?))
}

fn prepared_image(
    img: &image::DynamicImage,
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
            let cam_size = fisheye_camera::Camera::size(camera);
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

#[derive(Args)]
pub struct WarpImageArgs {
    #[command(flatten)]
    pub input: WarpInputArgs,
    /// Output PNG: the warped grey image I'(x') = round(bilinear(I, F⁻¹(x'))), zero where F⁻¹ is
    /// undefined or outside the image (not multiplied by the mask, `docs/conventions.md` §8).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn warp_image(args: WarpImageArgs) -> Result<()> {
    let (grey, warp) = prepare(&args.input)?;
    let warped = remap_u8(&grey, PixelMapBuf::warp_map(&warp).view());
    atomic_file::write_png(&args.out, &warped)?;
    if !args.input.quiet {
        outln!("wrote {} ({}×{})", args.out.display(), warped.width(), warped.height())?;
    }
    Ok(())
}

#[derive(Args)]
pub struct WarpFigureArgs {
    #[command(flatten)]
    pub input: WarpInputArgs,
    /// Output PNG, four titled panels left to right: the original I, the warped I', the unwarped
    /// bilinear(I', F(x)), and |I − unwarped| inside the mask M (F(x) valid and inside I') in
    /// colour scaled to its maximum, with a colour bar in grey levels (mid grey outside M).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn warp_figure(args: WarpFigureArgs) -> Result<()> {
    let (grey, warp) = prepare(&args.input)?;
    let (figure, mean) = benchmarks::figure3(&grey, &warp)?;
    atomic_file::write_png(&args.out, &figure)?;
    if !args.input.quiet {
        outln!(
            "wrote {}; mean |original − unwarped| inside the mask: {mean:.3} grey levels",
            args.out.display()
        )?;
    }
    Ok(())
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

    fn input(dir: &Path, bank: &Path, index: usize, size: Option<u32>) -> WarpInputArgs {
        let img = image::RgbImage::from_fn(160, 120, |x, y| {
            let v = (128.0 + 60.0 * ((x as f64 / 13.0).sin() + (y as f64 / 17.0).cos())) as u8;
            image::Rgb([v, v / 2, 255 - v])
        });
        let image = dir.join("in.png");
        img.save(&image).unwrap();
        WarpInputArgs { camera: camera_file(dir), bank: bank.to_path_buf(), index, image, size, quiet: true }
    }

    #[test]
    fn make_luts_then_warp_image_and_figure() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("luts");
        let args = MakeLutsArgs {
            camera: camera_file(dir.path()),
            size: 32,
            train: 6,
            test: 3,
            seed: 5,
            max_rotation_deg: 30.0,
            max_translation: 0.3,
            out: out.clone(),
            quiet: true,
        };
        make_luts(args).unwrap();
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
        warp_image(WarpImageArgs { input: input(dir.path(), &bank, 2, Some(32)), out: warped.clone() })
            .unwrap();
        let w = datasets::image_file::open(&warped).unwrap().to_luma8();
        assert_eq!(w.dimensions(), (32, 32));
        // The file equals remapping the preprocessed image through the LUT's warp map.
        let src = preprocess_test_image(&datasets::image_file::open(&dir.path().join("in.png")).unwrap(), 32)
            .unwrap();
        assert_eq!(w, remap_u8(&src, lut.warp_map(2)));

        let fig = dir.path().join("fig.png");
        warp_figure(WarpFigureArgs { input: input(dir.path(), &bank, 0, Some(32)), out: fig.clone() })
            .unwrap();
        let (w, h) = datasets::image_file::open(&fig).unwrap().to_rgb8().dimensions();
        assert!(w > 4 * 32 && h > 32, "four titled panels and a colour bar: {w}×{h}");
    }

    #[test]
    fn bad_inputs_are_clear_errors() {
        let dir = tempfile::tempdir().unwrap();
        let bank = dir.path().join("bank.json");
        WarpBank::sample(1, 2, &WarpSampling::default()).unwrap().save(&bank).unwrap();
        let out = dir.path().join("w.png");
        let e = format!(
            "{:#}",
            warp_image(WarpImageArgs { input: input(dir.path(), &bank, 2, Some(32)), out: out.clone() })
                .unwrap_err()
        );
        assert!(e.contains("bank.json") && e.contains("2 warps"), "{e}");
        let e = format!(
            "{:#}",
            warp_image(WarpImageArgs { input: input(dir.path(), &bank, 0, None), out: out.clone() })
                .unwrap_err()
        );
        assert!(e.contains("160×120") && e.contains("--size"), "{e}");
        assert!(!out.exists(), "no output on error");
        let mut args = input(dir.path(), &bank, 0, Some(32));
        args.image = dir.path().join("missing.png");
        let e = format!("{:#}", warp_image(WarpImageArgs { input: args, out }).unwrap_err());
        assert!(e.contains("missing.png"), "{e}");
    }
}
