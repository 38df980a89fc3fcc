//! `adapt`: fisheye or homographic adaptation of a folder of images with a detector's weights —
//! pseudo ground-truth keypoints, one label file per image, resumable and shardable.

use adaptation::{adapt, AdaptationConfig, LutMapSource, MapSource, OwnedMapSource};
use anyhow::{bail, ensure, Context, Result};
use clap::{Args, ValueEnum};
use datasets::robotcar::{list_images, read_grey, square_images, ImageKind};
use fisheye_camera::FisheyeCamera;
use indicatif::{ProgressBar, ProgressStyle};
use keypoints::Detections;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use superpoint_net::tch::{Kind, Tensor};
use superpoint_net::{DeviceChoice, InferenceNet, LayoutChoice};
use warp_lut::{lut, sample_homography, GrayF32, HomographyConfig, LutFile, WarpBank, WarpSampling};

/// How to read a folder of training images (shared by `adapt` and `train`).
#[derive(Args, Clone, Debug, Default)]
pub struct FolderOptions {
    /// The images are raw Bayer RGGB mosaics (RobotCar): demosaic first.
    #[arg(long)]
    pub bayer: bool,
    /// Use every N-th image of the sorted folder (RobotCar training: 10); `train` holds the others
    /// out for validation.
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// Camera file of the full-size images (our JSON or WoodScape's); needed for fisheye mode.
    #[arg(long)]
    pub camera: Option<PathBuf>,
}

impl FolderOptions {
    pub fn kind(&self) -> ImageKind {
        if self.bayer {
            ImageKind::BayerRggb
        } else {
            ImageKind::Plain
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Random Euclidean camera motions through the fisheye model (the training bank's LUTs).
    Fisheye,
    /// Random homographies (the SuperPoint baseline).
    Homographic,
}

/// Pseudo ground truth by adaptation. Label files are `OUT/<image stem>.npz` with `keypoints` (N×2,
/// x,y in pixels of the SIZE×SIZE centre-cropped, resized image) and `scores` (N). Finished images are
/// skipped on a rerun; every file is written atomically, so a killed run loses at most the image in
/// progress. `--shard i/n` processes the images whose index is i mod n, so n machines can share a
/// folder: a Slurm job array (`--array=0-(n-1)`) passes `--shard $SLURM_ARRAY_TASK_ID/n`, a Kubernetes
/// indexed Job (completions n) passes `--shard $JOB_COMPLETION_INDEX/n`.
#[derive(Args)]
pub struct AdaptArgs {
    /// Detector weights (safetensors; MagicPoint or SuperPoint, either layout).
    #[arg(long)]
    pub weights: PathBuf,
    /// Folder of training images (png/jpg; RobotCar raw Bayer PNGs with --bayer).
    #[arg(long)]
    pub images: PathBuf,
    #[command(flatten)]
    pub folder: FolderOptions,
    /// Label folder.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value = "fisheye")]
    pub mode: Mode,
    /// Mappings per image, the identity included.
    #[arg(long, default_value_t = 100)]
    pub num: usize,
    /// Side of the square the images are centre-cropped and resized to (a multiple of 8).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// Fisheye mode: the training warp bank (JSON). Default: 2000 warps drawn from --seed.
    #[arg(long)]
    pub bank: Option<PathBuf>,
    /// Fisheye mode: folder of LUT files from make-luts (default: built once into the cache).
    #[arg(long)]
    pub luts: Option<PathBuf>,
    /// `i/n`: process only images with index ≡ i (mod n).
    #[arg(long, default_value = "0/1")]
    pub shard: String,
    /// Images per forward pass.
    #[arg(long, default_value_t = 10)]
    pub batch: usize,
    /// Aggregated probability threshold of a label keypoint.
    #[arg(long, default_value_t = 0.015)]
    pub threshold: f32,
    /// Box-NMS side (px) of the labels.
    #[arg(long, default_value_t = 4)]
    pub nms: u32,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value = "auto")]
    pub device: DeviceChoice,
}

/// Parse `i/n` with `i < n`.
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').with_context(|| format!("--shard {s:?}: expected i/n"))?;
    let (i, n): (usize, usize) =
        (i.trim().parse().context("--shard: bad index")?, n.trim().parse().context("--shard: bad count")?);
    ensure!(n >= 1 && i < n, "--shard {s:?}: need 0 ≤ i < n");
    Ok((i, n))
}

/// The label file of an image.
pub fn label_path(out: &Path, image: &Path) -> PathBuf {
    let stem = image.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    out.join(format!("{stem}.npz"))
}

/// The training bank and its LUT file at `size` for `camera` (built once into the cache, or taken
/// from `luts`).
pub fn fisheye_luts(
    camera: &FisheyeCamera,
    bank: Option<&Path>,
    luts: Option<&Path>,
    size: u32,
    seed: u64,
) -> Result<(WarpBank, LutFile)> {
    let bank = match bank {
        Some(p) => WarpBank::load(p)?,
        None => WarpBank::sample(seed, 2000, &WarpSampling::default())?,
    };
    let cam = camera.square_resized(size)?;
    let path = match luts {
        Some(dir) => lut::lut_path(dir, "train", [size, size]),
        None => {
            let dir = datasets::samples::default_root().with_file_name("luts");
            let name = format!(
                "train_{:016x}_{:016x}_{size}.lut",
                warp_lut::camera_fingerprint(&cam),
                bank.fingerprint()
            );
            let p = dir.join(name);
            if !p.exists() {
                eprintln!("building {} LUTs at {size}×{size} into {}", bank.len(), p.display());
                LutFile::build(&p, &cam, &bank)?;
            }
            p
        }
    };
    let file = LutFile::open_for(&path, &cam, &bank)?;
    Ok((bank, file))
}

/// A batch probability function on a loaded network: `[0, 1]` grey images (sides multiples of 8) →
/// one probability map each. Adds the time spent in forward passes to `spent`.
pub fn prob_fn<'a>(
    net: &'a InferenceNet,
    spent: &'a mut Duration,
) -> impl FnMut(&[GrayF32]) -> Result<Vec<GrayF32>> + 'a {
    move |batch: &[GrayF32]| {
        let (w, h) = batch[0].dimensions();
        ensure!(
            w.is_multiple_of(8) && h.is_multiple_of(8),
            "adaptation images must have sides that are multiples of 8"
        );
        let t0 = Instant::now();
        let flat: Vec<f32> = batch.iter().flat_map(|b| b.as_raw().iter().copied()).collect();
        let x = Tensor::from_slice(&flat).view([batch.len() as i64, 1, h as i64, w as i64]);
        let prob = net
            .forward(&x)
            .prob
            .to_kind(Kind::Float)
            .to_device(superpoint_net::tch::Device::Cpu)
            .contiguous();
        let values: Vec<f32> = Vec::<f32>::try_from(prob.view([-1])).context("reading probabilities")?;
        *spent += t0.elapsed();
        let n = (w * h) as usize;
        Ok(values.chunks(n).map(|c| GrayF32::from_raw(w, h, c.to_vec()).expect("W·H values")).collect())
    }
}

pub fn run_adapt(args: AdaptArgs) -> Result<()> {
    ensure!(args.folder.every >= 1, "--every must be ≥ 1");
    let all = list_images(&args.images)?;
    let selected: Vec<PathBuf> = all.iter().step_by(args.folder.every).cloned().collect();
    adapt_images(&args, &selected).map(|_| ())
}

/// Seconds of an adaptation run: all of it, and the detector's forward passes.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct AdaptTiming {
    pub images: usize,
    pub total_s: f64,
    pub forward_s: f64,
}

/// Adapt `selected` (images of `args.images` after `--every`, which is not applied again), sharded
/// by `--shard`.
pub fn adapt_images(args: &AdaptArgs, selected: &[PathBuf]) -> Result<AdaptTiming> {
    ensure!(
        args.size.is_multiple_of(8) && args.size >= 16,
        "--size {} must be a multiple of 8 (≥ 16)",
        args.size
    );
    let (shard, shards) = parse_shard(&args.shard)?;
    let images: Vec<PathBuf> =
        selected.iter().enumerate().filter(|(i, _)| i % shards == shard).map(|(_, p)| p.clone()).collect();
    let kind = args.folder.kind();
    let net = InferenceNet::load(&args.weights, LayoutChoice::Auto, args.device.resolve()?)?;
    let config = AdaptationConfig {
        num: args.num,
        batch: args.batch,
        threshold: args.threshold,
        nms: args.nms,
        seed: args.seed,
        ..Default::default()
    };
    let fisheye = match args.mode {
        Mode::Fisheye => {
            let cam_path = args.folder.camera.as_ref().context("--mode fisheye needs --camera")?;
            let camera = fisheye_camera::io::load_camera(cam_path)?;
            Some(fisheye_luts(&camera, args.bank.as_deref(), args.luts.as_deref(), args.size, args.seed)?)
        }
        Mode::Homographic => None,
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let todo: Vec<(usize, &PathBuf)> =
        images.iter().enumerate().filter(|(_, p)| !label_done(&label_path(&args.out, p))).collect();
    eprintln!(
        "adaptation ({:?}, N = {}): {} images in shard {shard}/{shards}, {} already labelled",
        args.mode,
        args.num,
        images.len(),
        images.len() - todo.len()
    );
    let bar = ProgressBar::new(todo.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("adapt [{bar:30}] {pos}/{len} {elapsed}/{eta} {msg}").expect("template"),
    );
    let (mut forward, start) = (Duration::ZERO, Instant::now());
    let homographic = fisheye.is_none();
    // A loader thread reads, crops and scales the next image (and samples its homographies) while
    // the current one is adapted, so only the network's passes remain on the critical path.
    let prepare = |i: usize, path: &PathBuf| -> Result<Prepared> {
        let grey = read_grey(path, kind)?;
        let img = &square_images(&grey, &[args.size])?[0];
        let img = GrayF32::from_raw(
            img.width(),
            img.height(),
            img.as_raw().iter().map(|&v| v as f32 / 255.0).collect(),
        )
        .expect("same size");
        // Image index in the whole (unsharded) list: the choice of mappings does not depend on sharding.
        let global = (i * shards + shard) as u64;
        let source = if homographic { Some(homographies(&img, args.num, args.seed, global)?) } else { None };
        Ok(Prepared { img, global, source })
    };
    std::thread::scope(|scope| -> Result<()> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(&PathBuf, Result<Prepared>)>(1);
        let todo = &todo;
        scope.spawn(move || {
            for &(i, path) in todo {
                let prepared = prepare(i, path);
                let failed = prepared.is_err();
                if tx.send((path, prepared)).is_err() || failed {
                    return;
                }
            }
        });
        for (path, prepared) in rx {
            let Prepared { img, global, source } = prepared?;
            let mut detect = prob_fn(&net, &mut forward);
            let result = match (&fisheye, &source) {
                (Some((_, lut)), _) => adapt(&img, &LutMapSource::new(lut), &mut detect, &config, global)?,
                (None, Some(source)) => adapt(&img, source, &mut detect, &config, global)?,
                (None, None) => unreachable!("homographic images come with their homographies"),
            };
            write_labels(&label_path(&args.out, path), &result.keypoints)?;
            bar.inc(1);
            bar.set_message(format!("{} keypoints", result.keypoints.len()));
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    let total = start.elapsed().as_secs_f64();
    eprintln!(
        "done: {:.1} s in all, {:.1} s in forward passes (total / forward = {:.3})",
        total,
        forward.as_secs_f64(),
        if forward.as_secs_f64() > 0.0 { total / forward.as_secs_f64() } else { f64::NAN }
    );
    Ok(AdaptTiming { images: images.len(), total_s: total, forward_s: forward.as_secs_f64() })
}

/// One image ready for adaptation.
struct Prepared {
    img: GrayF32,
    /// Index in the whole (unsharded) list.
    global: u64,
    /// Its homographies' maps (homographic mode).
    source: Option<OwnedMapSource>,
}

fn homographies(img: &GrayF32, num: usize, seed: u64, index: u64) -> Result<OwnedMapSource> {
    let size = [img.width(), img.height()];
    let mut rng = ChaCha8Rng::seed_from_u64(warp_lut::derive_seed(seed, index));
    let cfg = HomographyConfig::default();
    let hs = (1..num.max(2)).map(|_| sample_homography(&cfg, size, &mut rng)).collect::<Result<Vec<_>>>()?;
    let source = OwnedMapSource::from_mappings(&hs)?;
    debug_assert_eq!(source.size_a(), size);
    Ok(source)
}

/// A label file that exists and reads back is finished.
fn label_done(path: &Path) -> bool {
    path.exists() && Detections::read_npz(path).is_ok()
}

fn write_labels(path: &Path, det: &Detections) -> Result<()> {
    if det.points.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        bail!("non-finite label keypoint for {}", path.display());
    }
    det.write_npz(path)
}
