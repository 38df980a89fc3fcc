//! detect, match: SuperPoint inference on image files — flags → `pipeline::detect::DetectJob` and
//! `pipeline::matching::MatchJob`, and the one-line summaries.
//!
//! Keypoints are always reported in the pixels of the input image (`docs/conventions.md` §1), whatever
//! `--size` resized it to and however it was padded to a multiple of 8.

use crate::compute_args::ComputeArgs;
use crate::progress::Bars;
use crate::size::parse_wxh_8;
use anyhow::Result;
use clap::Args;
use pipeline::detect::{detect_images, DetectJob, DetectorOptions};
use pipeline::matching::{match_images as run_match, MatchJob};
use pipeline::{LayoutChoice, MaskSource};
use std::path::PathBuf;

/// Options shared by `detect` and `match`.
#[derive(Args, Clone, Debug)]
pub struct NetOptions {
    /// Weights file: safetensors with PyTorch state_dict names (MagicLeap or rpautrat layout).
    /// Default: the shipped FisheyeSuperPoint (`data/fisheye-superpoint/`).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Resize every image to W×H pixels (area averaging) before detection, e.g. 640x480.
    /// Keypoints are still reported in input-image pixels.
    #[arg(long, value_parser = parse_wxh_8)]
    size: Option<[u32; 2]>,
    /// Box NMS side in pixels (`docs/conventions.md` §5); with --maxpool-nms the window radius is nms/2.
    #[arg(long, default_value_t = 4, value_parser = crate::number::nms_side)]
    nms: u32,
    /// Keep at most this many keypoints, best first (`--k` is accepted too).
    #[arg(long = "top-k", visible_alias = "k", default_value_t = 1000, value_parser = crate::number::count)]
    k: usize,
    /// Weight layout: auto (from the tensor names), magicleap or rpautrat.
    #[arg(long, default_value = "auto")]
    layout: LayoutChoice,
    #[command(flatten)]
    compute: ComputeArgs,
    /// Discard probabilities below this before NMS.
    #[arg(long, default_value_t = 0.001, value_parser = crate::number::threshold_f32)]
    threshold: f32,
    /// Drop keypoints closer than this many pixels to the (network input) image border.
    #[arg(long, default_value_t = 4)]
    border: u32,
    /// Use the fast max-pool NMS instead of box NMS.
    #[arg(long)]
    maxpool_nms: bool,
    /// Crop sizes that are not multiples of 8 instead of zero-padding them.
    #[arg(long)]
    crop: bool,
    /// Sub-pixel keypoints: `true` refines each kept keypoint on the probability map (a quadratic
    /// fit on the logarithm of its 3×3 neighbourhood, at most ±0.5 px per axis) and samples its
    /// descriptor there; `false` keeps the keypoints on integer pixels.
    #[arg(
        long,
        default_value_t = benchmarks::DEFAULT_SUBPIXEL,
        action = clap::ArgAction::Set,
        value_name = "true|false"
    )]
    subpixel: bool,
    /// Keypoint mask: an image of the input frames' size whose 0 pixels (ego-vehicle, vignette, the
    /// black frame around the image circle) never yield keypoints; the top-k are chosen among the
    /// allowed points. `auto`: the lit image circle of the first image, eroded by 4 px (see
    /// make-mask).
    #[arg(long)]
    mask: Option<MaskSource>,
    /// Images read and detected together when several are given: in fp32 consecutive images of
    /// one size share a forward pass (1 turns batching off); in bf16 each image has its own pass,
    /// so that its keypoints never depend on its neighbours (docs/precision.md).
    #[arg(long, default_value_t = 8, value_parser = crate::number::count)]
    batch: usize,
    /// Memory the network may use for one batch, e.g. 4G, 1.5GB, 2GiB: batches are cut to fit,
    /// and a frame too large for it alone is detected in overlapping tiles whose stitched maps
    /// equal the whole frame's (to the precision's rounding), so any frame size runs. `auto`: half
    /// of the memory available when the run starts (MemAvailable; 4 GiB where that is unknown).
    /// The process itself (libtorch, the weights) takes about 0.5 GB more.
    #[arg(long, default_value = "auto", value_parser = |s: &str| pipeline::MemoryBudget::parse(s).map_err(|e| e.to_string()))]
    max_memory: pipeline::MemoryBudget,
    /// No progress bar and no summary line; errors still go to standard error.
    #[arg(long)]
    quiet: bool,
}

impl NetOptions {
    /// The library's detector options (`--quiet` is the CLI's: it hides the bar and the summary).
    fn detector(&self) -> DetectorOptions {
        DetectorOptions {
            weights: self.weights.clone(),
            size: self.size,
            nms: self.nms,
            k: self.k,
            layout: self.layout,
            compute: self.compute.choice(),
            threshold: self.threshold,
            border: self.border,
            maxpool_nms: self.maxpool_nms,
            subpixel: self.subpixel,
            crop: self.crop,
            mask: self.mask.clone(),
            batch: self.batch,
            max_memory: self.max_memory,
        }
    }
}

#[derive(Args)]
pub struct DetectArgs {
    #[command(flatten)]
    net: NetOptions,
    /// Input image, or a folder of images (all its png/jpg files); give --image several times for
    /// several images. Several images are detected `--batch` at a time with a progress bar.
    #[arg(long, required = true)]
    image: Vec<PathBuf>,
    /// Output: for one image file a prefix — writes OUT.json and OUT.npz (`keypoints` N×2 x,y,
    /// `scores` N, `descriptors` N×256); for several images (or a folder) a folder — writes
    /// OUT/STEM.json and OUT/STEM.npz for each image STEM.EXT.
    #[arg(long)]
    out: PathBuf,
    /// Also store the dense maps in OUT.npz: `prob` H×W (after softmax and depth-to-space, before NMS,
    /// at the network input size) and `desc` 256×H/8×W/8 (of the padded / cropped input).
    #[arg(long)]
    dense: bool,
    /// Draw the keypoints on the image, with a caption (image, model, count): into this PNG for
    /// one image, into this folder as STEM.png for several.
    #[arg(long)]
    viz: Option<PathBuf>,
}

impl DetectArgs {
    fn job(&self) -> DetectJob {
        DetectJob {
            images: self.image.clone(),
            detector: self.net.detector(),
            out: self.out.clone(),
            dense: self.dense,
            viz: self.viz.clone(),
        }
    }
}

pub fn detect(args: DetectArgs) -> Result<()> {
    let done = detect_images(&args.job(), &Bars::images(args.net.quiet))?;
    if !args.net.quiet {
        let total = done.keypoints;
        let per_image = done.times.iter().map(|t| t.detect_s()).sum::<f64>() / done.times.len().max(1) as f64;
        let tiles = done.times.iter().map(|t| t.tiles).max().unwrap_or(1);
        let tiled = if tiles > 1 { format!(", up to {tiles} tiles per frame") } else { String::new() };
        if done.single {
            let o = &done.outputs[0];
            eprintln!(
                "{total} keypoints ({}, {:.0} ms{tiled}) → {} and {}",
                done.precision,
                per_image * 1e3,
                o.json.display(),
                o.npz.display()
            );
        } else {
            eprintln!(
                "{total} keypoints in {} images ({}, {:.0} ms per image{tiled}) → {}",
                done.outputs.len(),
                done.precision,
                per_image * 1e3,
                args.out.display()
            );
        }
    }
    Ok(())
}

#[derive(Args)]
pub struct MatchArgs {
    #[command(flatten)]
    net: NetOptions,
    /// The two images, A then B (give --image twice); or a sequence — a folder of frames, or more
    /// than two images — whose consecutive frames are matched (1–2, 2–3, …), `--batch` frames per
    /// forward pass, each frame detected once.
    #[arg(long, required = true)]
    image: Vec<PathBuf>,
    /// Output prefix for two images: writes OUT.json (summary and every match), OUT.npz
    /// (`keypoints_a` N×2, `keypoints_b` M×2, `matches` K×2 indices into them, `distances` K,
    /// `inliers` K as 0/1) and OUT.png (A and B side by side, inliers green, outliers red, with a
    /// legend). For a sequence a folder: OUT/A--B.{json,npz,png} per consecutive pair A, B (by
    /// stem) and OUT/sequence.csv (one line per pair: keypoints, matches, inliers).
    #[arg(long)]
    out: PathBuf,
    /// Keep only cross-checked matches (each the other's nearest neighbour); `--mutual false` keeps
    /// every point of A's nearest neighbour.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    mutual: bool,
    /// Lowe's ratio test: keep a match only when its descriptor distance is below R times the
    /// distance to the second-nearest point of B (e.g. 0.8). Default: no ratio test.
    #[arg(long, value_parser = crate::number::ratio_f32)]
    ratio: Option<f32>,
    /// Geometric verification by RANSAC: none, homography (planar scenes, pure rotation),
    /// fundamental (general scenes; on fisheye pixels only approximate — allow a larger --ransac-px)
    /// or essential (the bearings of --camera: exact for any lens; writes E, R and t). Every verified
    /// pair gets a verdict: supported when it has at least 15 inliers, an inlier ratio ≥ 0.25 and an
    /// NFA ≤ 0.01 (docs/conventions.md §9).
    #[arg(long, default_value = "none", value_parser = |s: &str| s.parse::<pipeline::matching::Verify>())]
    verify: pipeline::matching::Verify,
    /// RANSAC inlier threshold in pixels for --verify homography (reprojection error) and
    /// fundamental (Sampson distance) [default: 3].
    #[arg(long, value_parser = crate::number::positive_f64)]
    ransac_px: Option<f64>,
    /// RANSAC inlier threshold in degrees for --verify essential: the angle between a bearing and
    /// the epipolar plane of its match, the larger of the two views' [default: 0.5].
    #[arg(long, value_parser = crate::number::angle_deg)]
    ransac_deg: Option<f64>,
    /// Camera file of the images (any format camera-info reads), of the input images' size:
    /// keypoints also become bearings (`bearings_a`, `bearings_b` in OUT.npz). Needed by
    /// --verify essential.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Camera file of image B when it differs from A's (two images only).
    #[arg(long)]
    camera_b: Option<PathBuf>,
    /// Require every verified pair to support its geometry, with N as the verdict's minimum number
    /// of inliers: an unsupported pair makes the command exit with status 1 — after every output is
    /// written — naming the pair and why.
    #[arg(long, value_parser = crate::number::count)]
    min_inliers: Option<usize>,
    /// Draw at most this many match lines in OUT.png (evenly spread over the matches; all are
    /// written to OUT.json and OUT.npz).
    #[arg(long, default_value_t = 300)]
    max_lines: usize,
}

impl MatchArgs {
    fn job(&self) -> MatchJob {
        let default = pipeline::matching::VerdictRule::default();
        MatchJob {
            images: self.image.clone(),
            detector: self.net.detector(),
            out: self.out.clone(),
            mutual: self.mutual,
            ratio: self.ratio,
            verify: self.verify,
            ransac_px: self.ransac_px.unwrap_or(3.0),
            ransac_deg: self.ransac_deg.unwrap_or(0.5),
            camera: self.camera.clone(),
            camera_b: self.camera_b.clone(),
            verdict: pipeline::matching::VerdictRule {
                min_inliers: self.min_inliers.unwrap_or(default.min_inliers),
                ..default
            },
            require_supported: self.min_inliers.is_some(),
            max_lines: self.max_lines,
        }
    }

    /// Flags that would be ignored are refused: a threshold without the model it belongs to.
    fn check(&self) -> Result<()> {
        use pipeline::matching::Verify;
        let v = self.verify;
        let given = |flag: &str, model: &str| {
            anyhow::anyhow!(
                "{flag} is the threshold of --verify {model}; with --verify {} it would be ignored",
                v.as_str()
            )
        };
        if self.ransac_px.is_some() && !matches!(v, Verify::Homography | Verify::Fundamental) {
            return Err(given("--ransac-px", "homography|fundamental"));
        }
        if self.ransac_deg.is_some() && v != Verify::Essential {
            return Err(given("--ransac-deg", "essential"));
        }
        anyhow::ensure!(
            self.min_inliers.is_none() || v != Verify::None,
            "--min-inliers judges a geometric check: give --verify homography|fundamental|essential"
        );
        Ok(())
    }
}

pub fn match_images(args: MatchArgs) -> Result<()> {
    args.check()?;
    let done = run_match(&args.job(), &Bars::images(args.net.quiet))?;
    if !args.net.quiet {
        let rows = &done.pairs;
        match rows.as_slice() {
            [r] => {
                let [ta, tb] = r.time.detect;
                eprintln!(
                    "{} / {} keypoints, {} matches, {} inliers ({}, {:.0} + {:.0} ms detection, {:.0} ms \
                     matching) → {}.{{json,npz,png}}",
                    r.keypoints[0],
                    r.keypoints[1],
                    r.matches,
                    r.inliers,
                    done.precision,
                    ta.detect_s() * 1e3,
                    tb.detect_s() * 1e3,
                    r.time.match_s * 1e3,
                    args.out.display()
                );
                if let Some(v) = &r.verdict {
                    eprintln!("{v}");
                }
            }
            _ => {
                let judged = rows.iter().filter(|r| r.supported.is_some()).count();
                let supported = rows.iter().filter(|r| r.supported == Some(true)).count();
                let verdicts =
                    if judged > 0 { format!(", {supported} of {judged} supported") } else { String::new() };
                // every frame but the first is image B of one pair
                let frames: Vec<f64> = rows
                    .first()
                    .map(|r| r.time.detect[0].detect_s())
                    .into_iter()
                    .chain(rows.iter().map(|r| r.time.detect[1].detect_s()))
                    .collect();
                let per_frame = frames.iter().sum::<f64>() / frames.len().max(1) as f64;
                let per_pair = rows.iter().map(|r| r.time.match_s).sum::<f64>() / rows.len().max(1) as f64;
                eprintln!(
                    "{} frames, {} pairs, {} matches, {} inliers{verdicts} ({}, {:.0} ms detection per \
                     frame, {:.0} ms matching per pair) → {}",
                    done.frames,
                    rows.len(),
                    rows.iter().map(|r| r.matches).sum::<usize>(),
                    rows.iter().map(|r| r.inliers).sum::<usize>(),
                    done.precision,
                    per_frame * 1e3,
                    per_pair * 1e3,
                    args.out.display()
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use pipeline::{ComputeChoice, DeviceChoice};

    #[derive(Parser)]
    struct Detect {
        #[command(flatten)]
        args: DetectArgs,
    }

    #[derive(Parser)]
    struct Match {
        #[command(flatten)]
        args: MatchArgs,
    }

    #[test]
    fn flags_become_the_library_jobs() {
        let d = Detect::try_parse_from(["detect", "--image", "a.png", "--image", "frames", "--out", "o"])
            .unwrap()
            .args
            .job();
        assert_eq!(d.images, [PathBuf::from("a.png"), PathBuf::from("frames")]);
        assert_eq!((d.out, d.dense, d.viz), (PathBuf::from("o"), false, None));
        let o = d.detector;
        assert_eq!((o.weights, o.size, o.mask), (None, None, None));
        assert_eq!((o.nms, o.k, o.border, o.batch), (4, 1000, 4, 8));
        assert_eq!(o.threshold, 0.001);
        assert!(!o.maxpool_nms && !o.crop);
        assert_eq!(o.layout, LayoutChoice::Auto);
        assert_eq!(o.compute, ComputeChoice { device: DeviceChoice::Auto, precision: Default::default() });

        let m = Match::try_parse_from([
            "match",
            "--image",
            "a.png",
            "--image",
            "b.png",
            "--out",
            "m",
            "--k",
            "5",
            "--size",
            "640x480",
            "--mask",
            "mask.png",
            "--batch",
            "1",
            "--crop",
            "--mutual",
            "false",
            "--ratio",
            "0.8",
            "--verify",
            "homography",
            "--ransac-px",
            "2.5",
            "--max-lines",
            "7",
            "--device",
            "cpu",
        ])
        .unwrap()
        .args
        .job();
        assert_eq!(m.images, [PathBuf::from("a.png"), PathBuf::from("b.png")]);
        assert_eq!(m.out, PathBuf::from("m"));
        assert_eq!((m.mutual, m.ratio, m.verify), (false, Some(0.8), pipeline::matching::Verify::Homography));
        assert_eq!((m.ransac_px, m.max_lines), (2.5, 7));
        let o = m.detector;
        assert_eq!((o.k, o.size, o.batch, o.crop), (5, Some([640, 480]), 1, true));
        assert_eq!(o.mask, Some(MaskSource::File("mask.png".into())));
        let auto =
            Detect::try_parse_from(["detect", "--image", "a.png", "--out", "o", "--mask", "auto"]).unwrap();
        assert_eq!(auto.args.job().detector.mask, Some(MaskSource::Auto));
        assert_eq!(o.compute.device, DeviceChoice::Cpu);
    }

    #[test]
    fn match_thresholds_belong_to_their_model_and_the_verdict_can_be_required() {
        let parse = |extra: &[&str]| {
            let mut args = vec!["match", "--image", "a.png", "--image", "b.png", "--out", "m"];
            args.extend_from_slice(extra);
            Match::try_parse_from(args).map(|m| m.args)
        };
        let err = |extra: &[&str]| parse(extra).unwrap().check().unwrap_err().to_string();
        assert!(err(&["--ransac-px", "2"]).contains("--ransac-px is the threshold of --verify homography"));
        assert!(err(&["--ransac-deg", "1"]).contains("--verify none it would be ignored"));
        assert!(err(&["--verify", "homography", "--ransac-deg", "1"]).contains("--ransac-deg"));
        assert!(err(&["--verify", "essential", "--ransac-px", "2"]).contains("--ransac-px"));
        assert!(err(&["--min-inliers", "20"]).contains("--verify"));
        assert!(parse(&["--verify", "essential", "--ransac-deg", "90"]).is_err(), "(0, 89]");
        let m = parse(&[
            "--verify",
            "essential",
            "--camera",
            "c.json",
            "--ransac-deg",
            "0.3",
            "--min-inliers",
            "40",
        ])
        .unwrap();
        m.check().unwrap();
        let j = m.job();
        assert_eq!(
            (j.verify, j.ransac_deg, j.camera),
            (pipeline::matching::Verify::Essential, 0.3, Some("c.json".into()))
        );
        assert_eq!((j.verdict.min_inliers, j.require_supported, j.camera_b), (40, true, None));
        // defaults: 3 px, 0.5°, the default rule, nothing required
        let j = parse(&["--verify", "fundamental"]).unwrap().job();
        assert_eq!((j.ransac_px, j.ransac_deg, j.require_supported), (3.0, 0.5, false));
        assert_eq!(j.verdict, pipeline::matching::VerdictRule::default());
    }
}
