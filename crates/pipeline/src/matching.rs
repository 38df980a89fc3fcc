//! Matching on image files (`fsp match`): two images, or a sequence of frames whose consecutive
//! frames are matched, each frame detected once ([`crate::detect`]'s batched detection), with
//! descriptor matching, optional RANSAC verification and one JSON, npz and figure per pair.
//!
//! Keypoints are always reported in the pixels of the input image (`docs/conventions.md` §1).

use crate::detect::{detect_all, ensure_distinct_stems, expand_images, stem, with_ext, write_png};
use crate::detect::{Detected, DetectorOptions};
use anyhow::{bail, ensure, Context, Result};
use benchmarks::Progress;
use image::Rgb;
use keypoints::npz::{NpyArray, NpyData};
use serde::Serialize;
use std::path::{Path, PathBuf};
use superpoint_net::{Precision, SuperPointDetector};

/// One matching run (`fsp match`).
#[derive(Clone, Debug)]
pub struct MatchJob {
    /// The two images, A then B; or a sequence — a folder of frames, or more than two images —
    /// whose consecutive frames are matched (1–2, 2–3, …), `detector.batch` frames per forward
    /// pass, each frame detected once.
    pub images: Vec<PathBuf>,
    /// The network and its decoding.
    pub detector: DetectorOptions,
    /// Output prefix for two images: writes OUT.json (summary and every match), OUT.npz
    /// (`keypoints_a` N×2, `keypoints_b` M×2, `matches` K×2 indices into them, `distances` K,
    /// `inliers` K as 0/1) and OUT.png (A and B side by side, inliers green, outliers red, with a
    /// legend). For a sequence a folder: OUT/A--B.{json,npz,png} per consecutive pair A, B (by
    /// stem) and OUT/sequence.csv (one line per pair: keypoints, matches, inliers).
    pub out: PathBuf,
    /// Keep only cross-checked matches (each the other's nearest neighbour); `false` keeps every
    /// point of A's nearest neighbour.
    pub mutual: bool,
    /// Lowe's ratio test: keep a match only when its descriptor distance is below R times the
    /// distance to the second-nearest point of B (e.g. 0.8). `None`: no ratio test.
    pub ratio: Option<f32>,
    /// Geometric verification by RANSAC: none, homography (planar scenes, pure rotation) or
    /// fundamental (general scenes; on fisheye pixels only approximate — allow a larger `ransac_px`).
    pub verify: metrics::verify::Verify,
    /// RANSAC inlier threshold in pixels (reprojection error for a homography, Sampson distance for
    /// a fundamental matrix).
    pub ransac_px: f64,
    /// Draw at most this many match lines in OUT.png (evenly spread over the matches; all are
    /// written to OUT.json and OUT.npz).
    pub max_lines: usize,
}

/// One match in `match`'s JSON: `[index in A, index in B, descriptor distance, inlier, [x_a, y_a], [x_b, y_b]]`.
type MatchRow = (usize, usize, f32, bool, [f32; 2], [f32; 2]);

#[derive(Serialize)]
struct MatchJson {
    images: [String; 2],
    weights: String,
    precision: Precision,
    sizes: [[u32; 2]; 2],
    keypoints: [usize; 2],
    mutual: bool,
    ratio: Option<f32>,
    verify: &'static str,
    ransac_px: f64,
    inliers: usize,
    matches: Vec<MatchRow>,
}

/// What one matched pair amounted to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairSummary {
    pub images: [PathBuf; 2],
    pub keypoints: [usize; 2],
    pub matches: usize,
    pub inliers: usize,
    /// The pair's output prefix (PREFIX.{json,npz,png}).
    pub output: PathBuf,
}

/// What a matching run wrote.
#[derive(Clone, Debug)]
pub struct MatchSummary {
    /// The frames matched (two for a pair).
    pub frames: usize,
    /// A sequence (a folder, or more than two images): outputs in the `out` folder, with
    /// `sequence.csv`; else the one pair's outputs at the `out` prefix.
    pub sequence: bool,
    /// Each consecutive pair, in order.
    pub pairs: Vec<PairSummary>,
    /// The precision the network computed in (`docs/precision.md`).
    pub precision: Precision,
}

/// Match `job.images` — two images, or consecutive frames of a sequence — and write each pair's
/// outputs (and a sequence's `sequence.csv`). Every destination is checked before the first image
/// is read; `progress` gets one phase `match` over the frames.
pub fn match_images(job: &MatchJob, progress: &dyn Progress) -> Result<MatchSummary> {
    let paths = expand_images(&job.images)?;
    ensure!(
        paths.len() >= 2,
        "match needs two images (give --image twice) or a sequence (a folder of frames); got {} image",
        paths.len()
    );
    let sequence = paths.len() > 2 || job.images.iter().any(|p| p.is_dir());
    let d = job.detector.build_detector()?;
    let weights = job.detector.weights()?;
    ensure!(
        keypoints::Detector::has_descriptors(&d),
        "{} has no descriptor head (MagicPoint): cannot match",
        weights.display()
    );
    let prefixes: Vec<PathBuf> = if sequence {
        ensure_distinct_stems(&paths)?;
        std::fs::create_dir_all(&job.out)
            .with_context(|| format!("creating output folder {}", job.out.display()))?;
        paths.windows(2).map(|w| job.out.join(format!("{}--{}", stem(&w[0]), stem(&w[1])))).collect()
    } else {
        vec![job.out.clone()]
    };
    let csv_path = job.out.join("sequence.csv");
    for prefix in &prefixes {
        for ext in ["json", "npz", "png"] {
            atomic_file::check_destination(&with_ext(prefix, ext))?;
        }
    }
    if sequence {
        atomic_file::check_destination(&csv_path)?;
    }
    let (mut prev, mut rows): (Option<Detected>, Vec<PairSummary>) = (None, Vec::new());
    detect_all(&d, &paths, &job.detector, progress, "match", |cur| {
        if let Some(p) = prev.take() {
            rows.push(match_pair(&d, job, &weights, &p, &cur, &prefixes[rows.len()])?);
        }
        prev = Some(cur);
        Ok(())
    })?;
    if sequence {
        let mut csv = String::from("image_a,image_b,keypoints_a,keypoints_b,matches,inliers,output\n");
        for r in &rows {
            csv.push_str(&format!(
                "{},{},{},{},{},{},{}\n",
                r.images[0].display(),
                r.images[1].display(),
                r.keypoints[0],
                r.keypoints[1],
                r.matches,
                r.inliers,
                r.output.display()
            ));
        }
        atomic_file::write_bytes(&csv_path, csv.as_bytes())?;
    }
    Ok(MatchSummary { frames: paths.len(), sequence, pairs: rows, precision: d.precision() })
}

/// Match `a` to `b` under `job`'s rule and verification and write PREFIX.{json,npz,png}; every
/// output is computed before the first is written.
fn match_pair(
    d: &SuperPointDetector,
    job: &MatchJob,
    weights: &Path,
    a: &Detected,
    b: &Detected,
    prefix: &Path,
) -> Result<PairSummary> {
    let (ia, ib, da, db) = (&a.input, &b.input, &a.det, &b.det);
    let (Some(qa), Some(qb)) = (&da.descriptors, &db.descriptors) else { bail!("no descriptors") };
    let rule = metrics::matching::MatchRule { mutual: job.mutual, ratio: job.ratio };
    let matches = metrics::matching::match_descriptors(qa, qb, &rule)?;
    let inliers = metrics::verify::inlier_mask(&da.points, &db.points, &matches, job.verify, job.ransac_px);
    let n_in = inliers.iter().filter(|&&x| x).count();
    // everything is computed before the first file is written
    let name = stem(weights);
    let json = MatchJson {
        images: [a.path.display().to_string(), b.path.display().to_string()],
        weights: weights.display().to_string(),
        precision: d.precision(),
        sizes: [ia.grey.dimensions().into(), ib.grey.dimensions().into()],
        keypoints: [da.len(), db.len()],
        mutual: job.mutual,
        ratio: job.ratio,
        verify: job.verify.as_str(),
        ransac_px: job.ransac_px,
        inliers: n_in,
        matches: matches
            .iter()
            .zip(&inliers)
            .map(|(m, &ok)| (m.a, m.b, m.distance, ok, da.points[m.a], db.points[m.b]))
            .collect(),
    };
    let json = serde_json::to_vec(&json)?;
    let flat = |p: &[[f32; 2]]| NpyData::F32(p.iter().flatten().copied().collect());
    let arrays = vec![
        ("keypoints_a", NpyArray::new(vec![da.len(), 2], flat(&da.points))?),
        ("keypoints_b", NpyArray::new(vec![db.len(), 2], flat(&db.points))?),
        (
            "matches",
            NpyArray::new(
                vec![matches.len(), 2],
                NpyData::I64(matches.iter().flat_map(|m| [m.a as i64, m.b as i64]).collect()),
            )?,
        ),
        (
            "distances",
            NpyArray::new(vec![matches.len()], NpyData::F32(matches.iter().map(|m| m.distance).collect()))?,
        ),
        (
            "inliers",
            NpyArray::new(vec![matches.len()], NpyData::U8(inliers.iter().map(|&x| x as u8).collect()))?,
        ),
    ];
    let step = matches.len().div_ceil(job.max_lines.max(1)).max(1);
    let drawn: Vec<([f32; 2], [f32; 2], bool)> = matches
        .iter()
        .zip(&inliers)
        .step_by(step)
        .take(job.max_lines)
        .map(|(m, &ok)| (da.points[m.a], db.points[m.b], ok))
        .collect();
    let figure = keypoints::draw::match_figure(&ia.grey, &ib.grey, &drawn);
    let ratio_text = job.ratio.map(|r| format!(", ratio < {r}")).unwrap_or_default();
    let mutual_text = if job.mutual { "mutual" } else { "one-way" };
    let verify_text = match job.verify {
        metrics::verify::Verify::None => "no geometric check".to_string(),
        v => format!("{} RANSAC {} px", v.as_str(), job.ransac_px),
    };
    let share = if matches.is_empty() { 0.0 } else { 100.0 * n_in as f64 / matches.len() as f64 };
    let caption = vec![
        (
            format!(
                "{name}: {} / {} keypoints, {} {mutual_text} matches{ratio_text}",
                da.len(),
                db.len(),
                matches.len()
            ),
            Rgb([230, 230, 230]),
        ),
        (format!("green: {n_in} inliers ({share:.0} %), {verify_text}"), keypoints::draw::GREEN),
        (
            format!(
                "red: {} outliers; {} of {} matches drawn",
                matches.len() - n_in,
                drawn.len(),
                matches.len()
            ),
            keypoints::draw::RED,
        ),
    ];
    let figure = figures::with_caption(&figure, &caption)?;
    let (json_path, npz_path, png_path) =
        (with_ext(prefix, "json"), with_ext(prefix, "npz"), with_ext(prefix, "png"));
    keypoints::npz::write_npz(&npz_path, &arrays, true)?;
    atomic_file::write_bytes(&json_path, &json)
        .with_context(|| format!("writing {}", json_path.display()))?;
    write_png(&png_path, &figure)?;
    Ok(PairSummary {
        images: [a.path.clone(), b.path.clone()],
        keypoints: [da.len(), db.len()],
        matches: matches.len(),
        inliers: n_in,
        output: prefix.to_path_buf(),
    })
}

#[cfg(test)]
mod tests {
    use crate::detect::{detect_images, with_ext, DetectJob, DetectorOptions};
    use crate::matching::{match_images, MatchJob};
    use benchmarks::Quiet;
    use image::GrayImage;
    use std::path::{Path, PathBuf};
    use superpoint_net::{ComputeChoice, DeviceChoice, LayoutChoice};

    fn options(weights: PathBuf, size: Option<[u32; 2]>) -> DetectorOptions {
        DetectorOptions {
            weights: Some(weights),
            size,
            nms: 4,
            k: 30,
            layout: LayoutChoice::Auto,
            compute: ComputeChoice { device: DeviceChoice::Cpu, precision: Default::default() },
            threshold: 0.0,
            border: 4,
            maxpool_nms: false,
            crop: false,
            mask: None,
            batch: 2,
        }
    }

    #[test]
    fn detect_and_match_end_to_end() {
        let dir = tempfile::tempdir().unwrap();
        let weights = dir.path().join("w.safetensors");
        superpoint_net::tch::manual_seed(5);
        let net = superpoint_net::SuperPointNet::new(
            superpoint_net::Arch::superpoint(superpoint_net::Layout::Rpautrat),
            superpoint_net::tch::Device::Cpu,
        );
        net.save(&weights).unwrap();
        let img = GrayImage::from_fn(61, 43, |x, y| image::Luma([((x * 7 + y * 13 + x * y) % 256) as u8]));
        let img_path = dir.path().join("a.png");
        img.save(&img_path).unwrap();
        let out = dir.path().join("res");
        for size in [None, Some([40, 32])] {
            let job = DetectJob {
                detector: options(weights.clone(), size),
                images: vec![img_path.clone()],
                out: out.clone(),
                dense: true,
                viz: Some(dir.path().join("viz.png")),
            };
            let summary = detect_images(&job, &Quiet).unwrap();
            assert!(summary.single);
            assert_eq!(summary.outputs[0].npz, dir.path().join("res.npz"));
            let arrays = keypoints::npz::read_npz(&dir.path().join("res.npz")).unwrap();
            let get = |n: &str| &arrays.iter().find(|(k, _)| k == n).unwrap().1;
            let n = get("scores").shape[0];
            assert!(n > 0 && n <= 30);
            assert_eq!(summary.keypoints, n);
            assert_eq!(get("keypoints").shape, vec![n, 2]);
            assert_eq!(get("descriptors").shape, vec![n, 256]);
            let [w, h] = size.unwrap_or([61, 43]);
            assert_eq!(get("prob").shape, vec![h as usize, w as usize]);
            assert_eq!(get("desc").shape, vec![256, h.div_ceil(8) as usize, w.div_ceil(8) as usize]);
            let json: serde_json::Value =
                serde_json::from_slice(&std::fs::read(dir.path().join("res.json")).unwrap()).unwrap();
            assert_eq!(json["keypoints"].as_array().unwrap().len(), n);
            assert_eq!(json["size"], serde_json::json!([61, 43]));
            // keypoints are in input pixels even when the network saw 40×32
            for p in json["keypoints"].as_array().unwrap() {
                let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
                assert!((-0.5..60.5).contains(&x) && (-0.5..42.5).contains(&y));
            }
            let viz = image::open(dir.path().join("viz.png")).unwrap().to_rgb8();
            // the image, then a caption strip of two lines (image and model, keypoint count)
            assert_eq!(viz.dimensions(), (61, 43 + 2 * figures::caption_line_height() + 6));
            let caption_ink = (43..viz.height()).flat_map(|y| (0..61).map(move |x| (x, y)));
            assert!(
                caption_ink.filter(|&(x, y)| viz.get_pixel(x, y)[1] > 150).count() > 20,
                "the caption is written"
            );
        }
        // a mask over the right half: every keypoint in the left half, still the top k of those
        let mask_path = dir.path().join("mask.png");
        GrayImage::from_fn(61, 43, |x, _| image::Luma([if x < 30 { 255 } else { 0 }]))
            .save(&mask_path)
            .unwrap();
        let masked = |mask: &Path, out: &str| DetectJob {
            detector: DetectorOptions { mask: Some(mask.to_path_buf()), ..options(weights.clone(), None) },
            images: vec![img_path.clone()],
            out: dir.path().join(out),
            dense: false,
            viz: None,
        };
        detect_images(&masked(&mask_path, "masked"), &Quiet).unwrap();
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("masked.json")).unwrap()).unwrap();
        let pts = json["keypoints"].as_array().unwrap();
        assert_eq!(pts.len(), 30, "the mask leaves more than k candidates: k are kept");
        assert!(pts.iter().all(|p| p[0].as_f64().unwrap().round() < 30.0), "{pts:?}");
        let small = dir.path().join("small.png");
        GrayImage::new(20, 20).save(&small).unwrap();
        let e = format!("{:#}", detect_images(&masked(&small, "bad"), &Quiet).unwrap_err());
        assert!(e.contains("small.png") && e.contains("20×20") && e.contains("61×43"), "{e}");
        assert!(!dir.path().join("bad.json").exists());
        let job = |images: Vec<PathBuf>, out: &str, verify: metrics::verify::Verify| MatchJob {
            detector: options(weights.clone(), None),
            images,
            out: dir.path().join(out),
            mutual: true,
            ratio: None,
            verify,
            ransac_px: 3.0,
            max_lines: 300,
        };
        // an image matched with itself: every keypoint with itself, all inliers of the identity
        let summary = match_images(
            &job(vec![img_path.clone(), img_path.clone()], "m.png", metrics::verify::Verify::Homography),
            &Quiet,
        )
        .unwrap();
        assert!(!summary.sequence && summary.frames == 2 && summary.pairs.len() == 1);
        let fig = image::open(dir.path().join("m.png")).unwrap();
        assert_eq!(fig.width(), 122);
        assert!(fig.height() > 43, "the legend strip is below the pair");
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("m.json")).unwrap()).unwrap();
        let matches = json["matches"].as_array().unwrap();
        assert!(!matches.is_empty());
        assert_eq!(json["inliers"].as_u64().unwrap() as usize, matches.len());
        assert_eq!(summary.pairs[0].matches, matches.len());
        assert!(matches.iter().all(|m| m[0] == m[1] && m[3] == true));
        let arrays = keypoints::npz::read_npz(&dir.path().join("m.npz")).unwrap();
        let names: Vec<&str> = arrays.iter().map(|(n, _)| n.as_str()).collect();
        for n in ["keypoints_a", "keypoints_b", "matches", "distances", "inliers"] {
            assert!(names.contains(&n), "{n} missing from m.npz: {names:?}");
        }
        let bad = job(vec![img_path.clone()], "x.png", metrics::verify::Verify::None);
        let e = match_images(&bad, &Quiet).unwrap_err().to_string();
        assert!(e.contains("two images") && e.contains("got 1"), "{e}");

        // a folder of frames: detected in batches (two sizes: the batch splits), one output per
        // image; matched as a sequence of consecutive pairs with a summary table
        let frames = dir.path().join("frames");
        std::fs::create_dir(&frames).unwrap();
        for (k, (w, h)) in [(61, 43), (61, 43), (48, 40)].into_iter().enumerate() {
            let f = GrayImage::from_fn(w, h, |x, y| {
                image::Luma([((x * (7 + k as u32) + y * 13 + x * y) % 256) as u8])
            });
            f.save(frames.join(format!("{k}.png"))).unwrap();
        }
        let many = dir.path().join("many");
        let viz = dir.path().join("many-viz");
        let job_many = DetectJob {
            detector: options(weights.clone(), None),
            images: vec![frames.clone()],
            out: many.clone(),
            dense: false,
            viz: Some(viz.clone()),
        };
        let summary = detect_images(&job_many, &Quiet).unwrap();
        assert!(!summary.single && summary.outputs.len() == 3);
        for k in 0..3 {
            let alone = dir.path().join(format!("alone{k}"));
            let one = DetectJob {
                detector: options(weights.clone(), None),
                images: vec![frames.join(format!("{k}.png"))],
                out: alone.clone(),
                dense: false,
                viz: None,
            };
            detect_images(&one, &Quiet).unwrap();
            let read =
                |p: PathBuf| serde_json::from_slice::<serde_json::Value>(&std::fs::read(p).unwrap()).unwrap();
            let (batched, single) = (read(many.join(format!("{k}.json"))), read(with_ext(&alone, "json")));
            // batched convolutions may differ from single ones in the last bits: near-ties can
            // swap places, the keypoints found are the same
            let points = |v: &serde_json::Value| -> std::collections::BTreeSet<String> {
                v["keypoints"].as_array().unwrap().iter().map(|p| p.to_string()).collect()
            };
            let (pb, ps) = (points(&batched), points(&single));
            assert!(
                pb.intersection(&ps).count() + 2 >= ps.len().max(pb.len()),
                "frame {k}: batched {pb:?} alone {ps:?}"
            );
            assert!(viz.join(format!("{k}.png")).is_file());
        }
        let seq = dir.path().join("seq");
        let summary =
            match_images(&job(vec![frames.clone()], "seq", metrics::verify::Verify::None), &Quiet).unwrap();
        assert!(summary.sequence && summary.frames == 3 && summary.pairs.len() == 2);
        for pair in ["0--1", "1--2"] {
            for ext in ["json", "npz", "png"] {
                assert!(seq.join(format!("{pair}.{ext}")).is_file(), "{pair}.{ext}");
            }
        }
        let csv = std::fs::read_to_string(seq.join("sequence.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        assert!(
            csv.lines().nth(1).unwrap().contains("0.png") && csv.lines().nth(1).unwrap().contains("1.png")
        );

        // two images of one name would write one output: refused before anything is written
        let other = dir.path().join("other");
        std::fs::create_dir(&other).unwrap();
        std::fs::copy(frames.join("0.png"), other.join("0.png")).unwrap();
        let clash = dir.path().join("clash");
        let e = format!(
            "{:#}",
            match_images(
                &job(vec![frames.clone(), other.clone()], "clash", metrics::verify::Verify::None),
                &Quiet
            )
            .unwrap_err()
        );
        assert!(e.contains("share the name"), "{e}");
        assert!(!clash.exists());
    }
}
