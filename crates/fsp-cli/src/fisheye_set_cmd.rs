//! make-fisheye-set: build the fisheye training set (train / validation / test) into the cache.

use crate::stdout::outln;
use anyhow::Result;
use clap::Args;
use datasets::fisheye_set::{self, photos::PhotoConfig, FisheyeSetConfig, Split};
use datasets::samples::Outcome;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct MakeFisheyeSetArgs {
    /// Output folder [default: $FSP_CACHE_DIR/fisheye-set, where train and eval-robotcar look].
    /// It must be absent, empty or an earlier fisheye set, replaced only once the new one is complete.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Training pictures.
    #[arg(long, default_value_t = 5000, value_parser = crate::number::count)]
    pub count: usize,
    /// Validation pictures.
    #[arg(long, default_value_t = 200)]
    pub validation: usize,
    /// Test pictures (RobotCar layout: the default data of eval-robotcar).
    #[arg(long, default_value_t = 300, value_parser = crate::number::count)]
    pub test: usize,
    /// Side of the training and validation pictures (pixels).
    #[arg(long, default_value_t = 256, value_parser = crate::size::parse_square)]
    pub side: u32,
    /// Side of the test pictures (pixels; eval-robotcar resizes to 256 and 512).
    #[arg(long, default_value_t = 512)]
    pub test_side: u32,
    /// Write the training and validation pictures as raw RGGB Bayer PNGs in RobotCar's layout too.
    #[arg(long)]
    pub bayer: bool,
    /// The rendering camera (any supported calibration format) [default: the RobotCar-layout sample camera].
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Seed of the scenes, poses, exposures and procedural textures.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Procedural textures only (no photographs).
    #[arg(long)]
    pub procedural: bool,
    /// Also use every photograph of this folder (split by content hash like the others).
    #[arg(long, conflicts_with = "procedural")]
    pub photos: Option<PathBuf>,
    /// Never install the wallpaper packages (use what is installed).
    #[arg(long)]
    pub no_install: bool,
    /// Rebuild even when a matching set is already there.
    #[arg(long)]
    pub force: bool,
    /// No summary lines; errors still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

pub fn make_fisheye_set(args: MakeFisheyeSetArgs) -> Result<()> {
    let start = Instant::now();
    let mut cfg = FisheyeSetConfig { seed: args.seed, camera: args.camera, ..FisheyeSetConfig::default() };
    cfg.train.count = args.count;
    cfg.validation.count = args.validation;
    cfg.test.count = args.test;
    (cfg.train.side, cfg.validation.side, cfg.test.side) = (args.side, args.side, args.test_side);
    (cfg.train.bayer, cfg.validation.bayer) = (args.bayer, args.bayer);
    cfg.photos =
        if args.procedural { PhotoConfig::none() } else { PhotoConfig { folder: args.photos, ..cfg.photos } };
    cfg.photos.install &= !args.no_install;
    let root = args.out.unwrap_or_else(fisheye_set::default_root);
    let (paths, outcome) = if args.force {
        (fisheye_set::build(&root, &cfg)?, Outcome::Built)
    } else {
        fisheye_set::ensure(&root, &cfg)?
    };
    if args.quiet {
        return Ok(());
    }
    let what = if outcome == Outcome::Built { "built" } else { "already up to date" };
    outln!("fisheye set {what} in {} ({:.1} s)", paths.root.display(), start.elapsed().as_secs_f64())?;
    for s in Split::ALL {
        let p = paths.split(s);
        let sum = p.summary()?;
        // the flags that read this split: RobotCar-layout splits are Bayer mosaics with SDK models
        let flags = match &p.models {
            Some(models) => format!(
                "eval-robotcar --robotcar {} --models {} --camera mono_left; train --images {} --bayer --camera {}",
                p.images.display(),
                models.display(),
                p.images.display(),
                p.camera.display()
            ),
            None => format!("--images {} --camera {}", p.images.display(), p.camera.display()),
        };
        outln!(
            "  {:<10} {} pictures  {flags}  (manifest sha256 {})",
            s.as_str(),
            sum.count,
            sum.manifest_sha256.unwrap_or_default()
        )?;
    }
    Ok(())
}
