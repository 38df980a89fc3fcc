//! make-samples: build the embedded HPatches- and RobotCar-layout sample sets — flags →
//! `pipeline::data::SamplesJob`.

use crate::stdout::outln;
use anyhow::Result;
use clap::Args;
use pipeline::data::{Outcome, SamplesJob};
use std::path::PathBuf;

#[derive(Args)]
pub struct MakeSamplesArgs {
    /// Output folder [default: $FSP_CACHE_DIR/samples, where the benchmarks look for them]. It must be
    /// absent, empty or an earlier sample set, which is replaced only once the new set is complete.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of the photometric changes, homographies, camera path and exposure changes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Use procedural scenes even when test-split photographs of the fisheye set exist.
    #[arg(long)]
    pub procedural: bool,
    /// Take the source photographs from this folder instead: its jpg/png files of the test split
    /// (split by content hash as the fisheye set splits them; the others are never used).
    #[arg(long, conflicts_with = "procedural")]
    pub photos: Option<PathBuf>,
    /// Rebuild even when a set built by this version with this seed is already there.
    #[arg(long)]
    pub force: bool,
    /// A tiny set (2 + 2 HPatches sequences at 80×60, 4 RobotCar frames at 128², procedural pictures)
    /// for smoke tests.
    #[arg(long, conflicts_with = "photos")]
    pub tiny: bool,
    /// No summary lines; errors still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

/// Build (or reuse) the sample sets and print where they are.
pub fn make_samples(args: MakeSamplesArgs) -> Result<()> {
    let job = SamplesJob {
        out: args.out,
        seed: args.seed,
        procedural: args.procedural,
        photos: args.photos,
        force: args.force,
        tiny: args.tiny,
    };
    let sets = pipeline::data::make_samples(&job)?;
    let what = match sets.outcome {
        Outcome::Built => "built",
        Outcome::Reused => "already up to date",
    };
    if args.quiet {
        return Ok(());
    }
    let paths = &sets.paths;
    outln!("sample data {what} in {} (seed {}, pictures: {})", paths.root.display(), job.seed, sets.sources)?;
    outln!("  HPatches layout:  --hpatches {}  ({})", paths.hpatches.display(), sets.hpatches_name)?;
    outln!(
        "  RobotCar layout:  --robotcar {} --models {} --camera {}",
        paths.robotcar_images.display(),
        paths.robotcar_models.display(),
        paths.robotcar_camera
    )?;
    outln!("  rendering camera: {}", paths.camera.display())?;
    Ok(())
}
