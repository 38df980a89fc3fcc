//! make-fisheye-set: build the fisheye training set (train / validation / test) into the cache, or
//! its sealed test split beside it — flags → `pipeline::data::FisheyeSetJob`.

use crate::stdout::outln;
use anyhow::Result;
use clap::Args;
use pipeline::data::{FisheyeSetJob, Outcome};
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
    /// Test pictures of the development split (the former test split; RobotCar layout: the default
    /// data of eval-robotcar).
    #[arg(long, default_value_t = 300, value_parser = crate::number::count)]
    pub test: usize,
    /// Build only the sealed test split, into OUT-sealed beside the set (default
    /// $FSP_CACHE_DIR/fisheye-set-sealed, where `eval-robotcar --split sealed` looks): pictures of the
    /// test split's photographs at --test-side in RobotCar layout, scene seeds and procedural textures
    /// from a seed stream no other split uses. The set's own folder is not read or written.
    #[arg(long)]
    pub sealed: bool,
    /// Pictures of the sealed test split (with --sealed).
    #[arg(long, default_value_t = 300, value_parser = crate::number::count, requires = "sealed")]
    pub sealed_count: usize,
    /// Side of the training and validation pictures (pixels).
    #[arg(long, default_value_t = 256, value_parser = crate::size::parse_square)]
    pub side: u32,
    /// Side of the test pictures (pixels; eval-robotcar resizes to 256 and 512).
    #[arg(long, default_value_t = 512, value_parser = crate::size::parse_square)]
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
    let job = FisheyeSetJob {
        out: args.out,
        count: args.count,
        validation: args.validation,
        test: args.test,
        sealed: args.sealed,
        sealed_count: args.sealed_count,
        side: args.side,
        test_side: args.test_side,
        bayer: args.bayer,
        camera: args.camera,
        seed: args.seed,
        procedural: args.procedural,
        photos: args.photos,
        install: !args.no_install,
        force: args.force,
    };
    let built = pipeline::data::make_fisheye_set(&job)?;
    if args.quiet {
        return Ok(());
    }
    let what = if built.outcome == Outcome::Built { "built" } else { "already up to date" };
    if args.sealed {
        let (p, sum) = &built.splits[0];
        outln!(
            "sealed test split {what} in {} ({:.1} s): {} pictures  (manifest sha256 {})",
            built.root.display(),
            start.elapsed().as_secs_f64(),
            sum.count,
            sum.manifest_sha256.as_deref().unwrap_or_default()
        )?;
        let models = p.models.as_ref().map(|m| m.display().to_string()).unwrap_or_default();
        outln!(
            "  eval-robotcar --split sealed (the default set's), or --robotcar {} --models {models} --camera \
             mono_left: once per shipped model, every use logged",
            p.images.display()
        )?;
        return Ok(());
    }
    outln!("fisheye set {what} in {} ({:.1} s)", built.root.display(), start.elapsed().as_secs_f64())?;
    for (p, sum) in &built.splits {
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
            p.split.as_str(),
            sum.count,
            sum.manifest_sha256.as_deref().unwrap_or_default()
        )?;
    }
    Ok(())
}
