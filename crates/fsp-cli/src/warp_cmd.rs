//! make-luts, warp-image, warp-figure: random Euclidean fisheye warps (`docs/conventions.md` §4) —
//! flags → `pipeline::warp::LutJob` and `pipeline::warp::WarpInput`.

use crate::progress::Bars;
use crate::stdout::outln;
use anyhow::Result;
use clap::Args;
use pipeline::warp::{LutJob, WarpInput};
use std::path::PathBuf;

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
    let job = LutJob {
        camera: args.camera,
        size: args.size,
        train: args.train,
        test: args.test,
        seed: args.seed,
        max_rotation_deg: args.max_rotation_deg,
        max_translation: args.max_translation,
        out: args.out,
    };
    let counts = pipeline::warp::make_luts(&job, &Bars::new(args.quiet))?;
    if !args.quiet {
        outln!(
            "wrote {} (train {} warps, test {} warps, seed {})",
            job.out.display(),
            counts.train,
            counts.test,
            job.seed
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

impl WarpInputArgs {
    fn input(&self) -> WarpInput {
        WarpInput {
            camera: self.camera.clone(),
            bank: self.bank.clone(),
            index: self.index,
            image: self.image.clone(),
            size: self.size,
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
    let [w, h] = pipeline::warp::warp_image(&args.input.input(), &args.out)?;
    if !args.input.quiet {
        outln!("wrote {} ({w}×{h})", args.out.display())?;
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
    let mean = pipeline::warp::warp_figure(&args.input.input(), &args.out)?;
    if !args.input.quiet {
        outln!(
            "wrote {}; mean |original − unwarped| inside the mask: {mean:.3} grey levels",
            args.out.display()
        )?;
    }
    Ok(())
}
