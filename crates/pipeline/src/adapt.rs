//! The adaptation driver: pseudo ground truth for a list of images with a detector's weights, one
//! label file per image (`docs/formats.md` §2), resumable (finished images are skipped) and
//! shardable (`Shard`), with the training bank's LUT file built once into the cache.

use crate::config::{AdaptStageConfig, WarpMode};
use adaptation::{adapt, LutMapSource, MapSource, OwnedMapSource};
use anyhow::{ensure, Context, Result};
use benchmarks::Progress;
use datasets::mask_source::MaskSource;
use datasets::robotcar::{list_keyed_images, read_grey, square_images, ImageKind};
use fisheye_camera::{FisheyeCamera, SquareFraming};
use keypoints::feature_file::{feature_path, is_complete, write_labels};
use keypoints::KeypointMask;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use superpoint_net::tch::{Kind, Tensor};
use superpoint_net::{ComputeChoice, DeviceChoice, InferenceNet, LayoutChoice};
use warp_lut::{lut, sample_homography, GrayF32, HomographyConfig, LutFile, WarpBank, WarpSampling};

/// `index/count`: the images whose index is `index` mod `count` (so `count` machines share a folder).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Every image.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parse `i/n` with `i < n`.
    pub fn parse(s: &str) -> Result<Shard> {
        let (i, n) = s.split_once('/').with_context(|| format!("--shard {s:?}: expected i/n"))?;
        let (index, count): (usize, usize) = (
            i.trim().parse().context("--shard: bad index")?,
            n.trim().parse().context("--shard: bad count")?,
        );
        ensure!(count >= 1 && index < count, "--shard {s:?}: need 0 ≤ i < n");
        Ok(Shard { index, count })
    }
}

/// Every `every`-th image of the folder `folder`, sorted (`datasets::robotcar::list_keyed_images`:
/// png/jpg files, two images with one stem refused): the images of an [`AdaptJob`].
pub fn every_nth_image(folder: &Path, every: usize) -> Result<Vec<PathBuf>> {
    ensure!(every >= 1, "--every must be ≥ 1");
    let all = list_keyed_images(folder)?;
    Ok(all.iter().step_by(every).cloned().collect())
}

/// One adaptation run.
#[derive(Clone, Debug)]
pub struct AdaptJob {
    /// Detector weights (safetensors; MagicPoint or SuperPoint, either layout).
    pub weights: PathBuf,
    /// The images, in order (a shard takes every `count`-th of them).
    pub images: Vec<PathBuf>,
    pub kind: ImageKind,
    /// Camera file of the full-size images (fisheye mode).
    pub camera: Option<PathBuf>,
    /// Label folder.
    pub out: PathBuf,
    /// Keypoint mask of the full-size frames (0 = no keypoints: ego-vehicle, vignette); labels are
    /// kept only where it allows them, at the label size (`datasets::robotcar::square_mask`).
    /// `MaskSource::Auto`: the image circle of the first image of `images` (every shard the same),
    /// within the camera's valid pixels when there is a camera.
    pub mask: Option<MaskSource>,
    /// How the frames become squares: centre-cropped (the paper), or padded (nothing lost; no
    /// labels on the padding).
    pub framing: SquareFraming,
    pub mode: WarpMode,
    /// Side of the square the images are framed and resized to (a multiple of 8).
    pub size: u32,
    /// Fisheye mode: the training warp bank (JSON); `None`: 2000 warps drawn from the seed.
    pub bank: Option<PathBuf>,
    /// Fisheye mode: a folder of LUT files from make-luts; `None`: built once into the cache.
    pub luts: Option<PathBuf>,
    pub shard: Shard,
    /// Adaptation's configuration (mappings per image, batch, threshold, label NMS, seed,
    /// homographies, view weighting) and the detector's precision.
    pub params: AdaptStageConfig,
    /// The detector's device; its precision is `params.precision`.
    pub device: DeviceChoice,
}

/// The file in a label folder that records how its labels were made (weights, mode, N, seed,
/// device, precision).
pub const ADAPTATION_RECORD: &str = "adaptation.json";

/// Seconds of an adaptation run: all of it, and the detector's forward passes.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct AdaptTiming {
    pub images: usize,
    pub total_s: f64,
    pub forward_s: f64,
}

/// The training bank and its LUT file at `size` for `camera` framed by `framing` (built once into
/// the cache, or taken from `luts`).
pub fn fisheye_luts(
    camera: &FisheyeCamera,
    framing: SquareFraming,
    bank: Option<&Path>,
    luts: Option<&Path>,
    size: u32,
    seed: u64,
    progress: &dyn Progress,
) -> Result<(WarpBank, LutFile)> {
    let bank = match bank {
        Some(p) => WarpBank::load(p)?,
        None => WarpBank::sample(seed, 2000, &WarpSampling::default())?,
    };
    let cam = camera.square_framed(size, framing)?;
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
                progress.note(&format!("building {} LUTs at {size}×{size} into {}", bank.len(), p.display()));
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

/// Adapt the job's images of its shard, skipping those already labelled.
pub fn adapt_images(job: &AdaptJob, progress: &dyn Progress) -> Result<AdaptTiming> {
    ensure!(
        job.size.is_multiple_of(8) && job.size >= 16,
        "--size {} must be a multiple of 8 (≥ 16)",
        job.size
    );
    let Shard { index: shard, count: shards } = job.shard;
    let images: Vec<PathBuf> =
        job.images.iter().enumerate().filter(|(i, _)| i % shards == shard).map(|(_, p)| p.clone()).collect();
    // before any LUT is built or any network runs: every image reaches the label size by shrinking
    datasets::robotcar::check_square_sizes(&images, job.framing, job.size, "the labels' size (--size)")?;
    let (kind, config) = (job.kind, &job.params.params);
    let compute = ComputeChoice { device: job.device, precision: job.params.precision }.resolve()?;
    let net = InferenceNet::load_for(&job.weights, LayoutChoice::Auto, compute)?;
    // the camera: for fisheye mode, and for an automatic mask when one is given
    let camera = match (&job.camera, job.mode, &job.mask) {
        (Some(path), WarpMode::Fisheye, _) | (Some(path), _, Some(MaskSource::Auto)) => {
            Some(fisheye_camera::io::load_camera(path)?)
        }
        _ => None,
    };
    let fisheye = match job.mode {
        WarpMode::Fisheye => {
            let camera = camera.as_ref().context("--mode fisheye needs --camera")?;
            Some(fisheye_luts(
                camera,
                job.framing,
                job.bank.as_deref(),
                job.luts.as_deref(),
                job.size,
                config.seed,
                progress,
            )?)
        }
        WarpMode::Homographic => None,
    };
    // the frame size every image must have (the mask's, or the first image's when padding), and
    // the mask at the label size (the user's, and the padding)
    let mask = match (&job.mask, job.framing) {
        (None, SquareFraming::Crop) => None,
        (user, framing) => {
            let full = match user {
                Some(source) => {
                    let cam = camera.as_ref().map(|c| c as &dyn fisheye_camera::Camera);
                    let loaded = source.load(None, job.images.first().map(PathBuf::as_path), kind, cam)?;
                    if let Some(note) = loaded.note() {
                        progress.note(&note);
                    }
                    Some(loaded)
                }
                None => None,
            };
            // the first image's size: the frame of padded images, and checked against a mask up front
            let first = match images.first() {
                Some(path) => Some((path, read_grey(path, kind)?.dimensions())),
                None => None,
            };
            let frame = match (&full, first) {
                (Some(m), _) => [m.image.width(), m.image.height()],
                (None, Some((_, (w, h)))) => [w, h],
                (None, None) => [job.size, job.size],
            };
            let what = match &full {
                Some(m) => format!("keypoint mask {}", m.name),
                None => "padded frames: the first image".to_string(),
            };
            if let Some((path, (w, h))) = first {
                check_frame_size(&what, frame, path, [w, h])?;
            }
            let small =
                datasets::robotcar::square_mask(full.as_ref().map(|m| &m.image), frame, framing, job.size)?
                    .expect("a mask or padding");
            Some((what, frame, KeypointMask::new(small)))
        }
    };
    atomic_file::create_folder(&job.out)?;
    atomic_file::remove_stale_temps(&job.out)?;
    let mut todo: Vec<(usize, &PathBuf, PathBuf)> = Vec::new();
    for (i, path) in images.iter().enumerate() {
        let label = feature_path(&job.out, path)?;
        if !is_complete(&label) {
            todo.push((i, path, label));
        }
    }
    // what made the labels, beside them (the same for every shard: written atomically by each)
    let record = serde_json::json!({
        "weights": job.weights,
        "mode": job.mode,
        "size": job.size,
        "num": config.num,
        "threshold": config.threshold,
        "nms": config.nms,
        "seed": config.seed,
        "view_weight": config.view_weight,
        "mask": job.mask,
        "framing": job.framing,
        "homography": (job.mode == WarpMode::Homographic).then_some(&config.homography),
        "device": format!("{:?}", compute.device).to_lowercase(),
        "precision": compute.precision,
    });
    atomic_file::write_bytes(&job.out.join(ADAPTATION_RECORD), &serde_json::to_vec_pretty(&record)?)?;
    progress.note(&format!(
        "adaptation ({:?}, N = {}, {}): {} images in shard {shard}/{shards}, {} already labelled",
        job.mode,
        config.num,
        compute.precision,
        images.len(),
        images.len() - todo.len()
    ));
    progress.start("adapt", todo.len() as u64);
    let (mut forward, start) = (Duration::ZERO, Instant::now());
    let homographic = fisheye.is_none();
    // A loader thread reads, crops and scales the next image (and samples its homographies) while
    // the current one is adapted, so only the network's passes remain on the critical path.
    let prepare = |i: usize, path: &PathBuf| -> Result<Prepared> {
        let grey = read_grey(path, kind)?;
        if let Some((what, size, _)) = &mask {
            check_frame_size(what, *size, path, [grey.width(), grey.height()])?;
        }
        let img = &square_images(&grey, &[job.size], job.framing)?[0];
        let img = GrayF32::from_raw(
            img.width(),
            img.height(),
            img.as_raw().iter().map(|&v| v as f32 / 255.0).collect(),
        )
        .expect("same size");
        // Image index in the whole (unsharded) list: the choice of mappings does not depend on sharding.
        let global = (i * shards + shard) as u64;
        let source = if homographic {
            Some(homographies(&img, config.num, &config.homography, config.seed, global)?)
        } else {
            None
        };
        Ok(Prepared { img, global, source })
    };
    std::thread::scope(|scope| -> Result<()> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(&PathBuf, Result<Prepared>)>(1);
        let todo = &todo;
        scope.spawn(move || {
            for (i, path, label) in todo {
                let prepared = prepare(*i, path);
                let failed = prepared.is_err();
                if tx.send((label, prepared)).is_err() || failed {
                    return;
                }
            }
        });
        for (label, prepared) in rx {
            let Prepared { img, global, source } = prepared?;
            let mut detect = prob_fn(&net, &mut forward);
            let result = match (&fisheye, &source) {
                (Some((_, lut)), _) => adapt(&img, &LutMapSource::new(lut), &mut detect, config, global)?,
                (None, Some(source)) => adapt(&img, source, &mut detect, config, global)?,
                (None, None) => unreachable!("homographic images come with their homographies"),
            };
            let keypoints = match &mask {
                Some((_, _, m)) => m.keep(&result.keypoints, usize::MAX),
                None => result.keypoints,
            };
            write_labels(label, &keypoints, [img.width(), img.height()])?;
            progress.advance();
        }
        Ok(())
    })?;
    progress.finish();
    let total = start.elapsed().as_secs_f64();
    let f = forward.as_secs_f64();
    progress.note(&if f > 0.0 {
        format!("done: {total:.1} s in all, {f:.1} s in forward passes (total / forward = {:.3})", total / f)
    } else {
        format!("done: nothing left to label ({total:.1} s)")
    });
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

fn homographies(
    img: &GrayF32,
    num: usize,
    cfg: &HomographyConfig,
    seed: u64,
    index: u64,
) -> Result<OwnedMapSource> {
    let size = [img.width(), img.height()];
    let mut rng = ChaCha8Rng::seed_from_u64(warp_lut::derive_seed(seed, index));
    let hs = (1..num.max(2)).map(|_| sample_homography(cfg, size, &mut rng)).collect::<Result<Vec<_>>>()?;
    let source = OwnedMapSource::from_mappings(&hs)?;
    debug_assert_eq!(source.size_a(), size);
    Ok(source)
}

/// A keypoint mask is drawn on the full frame, and padding is the same for every frame: each image
/// must have the frame size of `what` (the mask, or the first image).
fn check_frame_size(what: &str, mask_size: [u32; 2], image: &Path, size: [u32; 2]) -> Result<()> {
    ensure!(
        mask_size == size,
        "{what} is {}×{}, the image {} is {}×{}",
        mask_size[0],
        mask_size[1],
        image.display(),
        size[0],
        size[1]
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse() {
        assert_eq!(Shard::parse("2/5").unwrap(), Shard { index: 2, count: 5 });
        assert_eq!(Shard::parse("0/1").unwrap(), Shard::ALL);
        for bad in ["3/3", "1", "a/2", "0/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_mask_keeps_labels_out_of_its_zero_pixels_and_must_fit_the_frames() {
        let dir = tempfile::tempdir().unwrap();
        let image = dir.path().join("0.png");
        // a checkerboard over a 96×80 frame: corners everywhere
        image::GrayImage::from_fn(96, 80, |x, y| image::Luma([(((x / 12 + y / 10) % 2) * 180 + 30) as u8]))
            .save(&image)
            .unwrap();
        let mask = dir.path().join("mask.png");
        // the lower half is the ego-vehicle
        image::GrayImage::from_fn(96, 80, |_, y| image::Luma([if y < 40 { 255 } else { 0 }]))
            .save(&mask)
            .unwrap();
        let job = |mask: Option<PathBuf>, out: &str| AdaptJob {
            framing: if out.starts_with("pad") { SquareFraming::Pad } else { SquareFraming::Crop },
            weights: concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/magicpoint/magicpoint.safetensors")
                .into(),
            images: vec![image.clone()],
            kind: ImageKind::Plain,
            camera: None,
            out: dir.path().join(out),
            mask: mask.map(MaskSource::File),
            mode: WarpMode::Homographic,
            size: 64,
            bank: None,
            luts: None,
            shard: Shard::ALL,
            params: AdaptStageConfig {
                params: adaptation::AdaptationConfig { num: 2, ..Default::default() },
                ..Default::default()
            },
            device: DeviceChoice::Cpu,
        };
        let labels =
            |out: &str| keypoints::Detections::read_npz(&dir.path().join(out).join("0.npz")).unwrap();
        adapt_images(&job(None, "plain"), &benchmarks::Quiet).unwrap();
        adapt_images(&job(Some(mask.clone()), "masked"), &benchmarks::Quiet).unwrap();
        let (plain, masked) = (labels("plain"), labels("masked"));
        // the 96×80 frame is cropped to its centred 80×80 square, then scaled to 64²: row 40 of
        // the frame is row 32 of the labels
        assert!(plain.points.iter().any(|p| p[1] > 33.0), "the unmasked labels reach the lower half");
        assert!(
            !masked.is_empty() && masked.points.iter().all(|p| p[1].round() < 32.0),
            "{:?}",
            masked.points
        );
        let upper = plain.points.iter().filter(|p| p[1].round() < 32.0).count();
        assert_eq!(masked.len(), upper, "the upper half keeps every label it had");
        // --crop none: the 96×80 frame padded to 96² (8 black rows above and below), at 64²: the frame
        // covers rows 5.33..58.67, labels lie 4 px inside it, and the mask still applies (row 40 of
        // the frame is row 32 of the labels again)
        adapt_images(&job(None, "pad"), &benchmarks::Quiet).unwrap();
        adapt_images(&job(Some(mask.clone()), "pad-masked"), &benchmarks::Quiet).unwrap();
        let (pad, pad_masked) = (labels("pad"), labels("pad-masked"));
        assert!(
            !pad.is_empty() && pad.points.iter().all(|p| (9.0..55.0).contains(&p[1].round())),
            "{:?}",
            pad.points
        );
        assert!(pad.points.iter().any(|p| p[1] > 45.0), "labels reach the lower part of the frame");
        assert!(
            !pad_masked.is_empty() && pad_masked.points.iter().all(|p| p[1].round() < 32.0),
            "{:?}",
            pad_masked.points
        );
        let record: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("pad").join(ADAPTATION_RECORD)).unwrap())
                .unwrap();
        assert_eq!(record["framing"], "pad");
        // --mask auto on a frame without a dark border (lit corners): the full frame, so the labels
        // of no mask, and the record says "auto"
        adapt_images(&AdaptJob { mask: Some(MaskSource::Auto), ..job(None, "auto") }, &benchmarks::Quiet)
            .unwrap();
        assert_eq!(labels("auto").points, plain.points);
        let record: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("auto").join(ADAPTATION_RECORD)).unwrap())
                .unwrap();
        assert_eq!(record["mask"], "auto");
        let record: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.path().join("masked").join(ADAPTATION_RECORD)).unwrap(),
        )
        .unwrap();
        assert_eq!(record["mask"], mask.to_str().unwrap(), "a file is recorded by its path, as before");
        let small = dir.path().join("small.png");
        image::GrayImage::from_pixel(40, 40, image::Luma([255])).save(&small).unwrap();
        let e = format!("{:#}", adapt_images(&job(Some(small), "bad"), &benchmarks::Quiet).unwrap_err());
        assert!(e.contains("small.png") && e.contains("40×40") && e.contains("96×80"), "{e}");
    }
}
