//! The adaptation loop: warp, detect in batches, mask, unwarp, aggregate, NMS.

use crate::sources::{select_indices, MapPair, MapSource};
use crate::ViewWeight;
use anyhow::{bail, ensure, Context, Result};
use keypoints::{select_from_score_map, Detections};
use serde::{Deserialize, Serialize};
use warp_lut::{remap_f32, GrayF32, HomographyConfig, Mask};

/// Adaptation settings — the one adaptation configuration: the pipeline's `adaptation` section
/// (`config.json` of a training run) is this, beside the compute precision of the detector.
/// Defaults follow SuperPoint/rpautrat label export (N = 100, erosion 3 px, threshold 0.015, NMS 4,
/// no top-k, rpautrat's export homographies). Every field is optional in JSON; unknown fields are
/// refused by the configuration that holds this one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AdaptationConfig {
    /// Number of mappings per image, the identity included.
    pub num: usize,
    /// Images per detector call.
    pub batch: usize,
    /// Aggregated probabilities below this are no keypoint.
    pub threshold: f32,
    /// Box-NMS side (px) for the pseudo ground truth.
    pub nms: u32,
    /// Seed of the per-image choice of mappings from a larger bank, and of the homographies of
    /// homographic adaptation.
    pub seed: u64,
    /// Homographic adaptation: the random homographies (default: rpautrat's label-export settings,
    /// [`rpautrat_export_homographies`]). Fisheye adaptation takes its warps from a bank instead.
    pub homography: HomographyConfig,
    /// How much each mapping's detections count where it saw a pixel (`equal`, the paper's, or
    /// `resolution`: by how much of a view a pixel covers, at most 1; `docs/conventions.md` §7).
    pub view_weight: ViewWeight,
    /// Radius (px) by which each mapping's validity masks are eroded before aggregation.
    pub erosion_radius: u32,
    /// Pixels seen by fewer than this many mappings are set to 0 (`0` disables the filter).
    pub min_count: u32,
    /// Keep at most this many keypoints (`0`: all).
    pub top_k: usize,
}

impl Default for AdaptationConfig {
    fn default() -> Self {
        AdaptationConfig {
            num: 100,
            batch: 10,
            threshold: 0.015,
            nms: 4,
            seed: 0,
            homography: rpautrat_export_homographies(),
            view_weight: ViewWeight::Equal,
            erosion_radius: 3,
            min_count: 0,
            top_k: 0,
        }
    }
}

impl AdaptationConfig {
    /// Ranges: at least one mapping and one image per batch, a finite threshold, valid homographies.
    pub fn validate(&self) -> Result<()> {
        ensure!(self.num >= 1 && self.batch >= 1, "num and batch must be ≥ 1");
        ensure!(self.threshold.is_finite(), "threshold = {} must be finite", self.threshold);
        self.homography.validate().context("homography")
    }
}

/// rpautrat `magic-point_coco_export.yaml` `homography_adaptation.homographies`: translation,
/// rotation, scaling and perspective on, scaling amplitude 0.2, perspective amplitudes 0.2 / 0.2,
/// patch ratio 0.85, artifacts allowed; the sampler's other parameters (5 scales, 25 angles within
/// ±π/2, no translation overflow) at their defaults, as there.
pub fn rpautrat_export_homographies() -> HomographyConfig {
    HomographyConfig {
        perspective: true,
        scaling: true,
        rotation: true,
        translation: true,
        scaling_amplitude: 0.2,
        perspective_amplitude_x: 0.2,
        perspective_amplitude_y: 0.2,
        patch_ratio: 0.85,
        allow_artifacts: true,
        ..HomographyConfig::default()
    }
}

/// What adaptation produced for one image (all on A's grid).
#[derive(Clone, Debug)]
pub struct AdaptationResult {
    /// Aggregated probability `P(x)` (0 where no mapping saw the pixel).
    pub prob: GrayF32,
    /// Number of mappings that saw each pixel (after erosion).
    pub counts: GrayF32,
    /// Pseudo ground-truth keypoints: threshold, box NMS, top-k on `prob`, best first.
    pub keypoints: Detections,
    /// Indices (in the map source) of the non-identity mappings used.
    pub mapping_indices: Vec<usize>,
}

/// Adapt one image (A, grey `f32`, values as the detector expects them, e.g. `[0, 1]`).
///
/// `detector` maps a batch of images to one probability map each (same size as its input).
/// `image_index` seeds which mappings of a larger source are used for this image.
pub fn adapt<S, D>(
    image: &GrayF32,
    source: &S,
    detector: &mut D,
    config: &AdaptationConfig,
    image_index: u64,
) -> Result<AdaptationResult>
where
    S: MapSource + ?Sized,
    D: FnMut(&[GrayF32]) -> Result<Vec<GrayF32>>,
{
    ensure!(config.num >= 1, "adaptation needs num ≥ 1 mapping (the identity)");
    ensure!(config.batch >= 1, "adaptation batch must be ≥ 1");
    let size_a = [image.width(), image.height()];
    if !source.is_empty() && source.size_a() != size_a {
        bail!("image is {:?} but the mappings are for {:?} images", size_a, source.size_a());
    }
    ensure!(
        source.len() >= config.num - 1,
        "num = {} mappings (the identity and {} more) but the source holds only {}: use a larger bank or a smaller num",
        config.num,
        config.num - 1,
        source.len()
    );
    let indices = select_indices(source.len(), config.num, config.seed, image_index);
    let n_pixels = image.as_raw().len();
    let mut sum = vec![0f32; n_pixels];
    let mut count = vec![0f32; n_pixels];
    // Σ w_i M_i (the count itself with equal weights)
    let mut weight = (config.view_weight != ViewWeight::Equal).then(|| vec![0f32; n_pixels]);

    // Slot 0 is the identity; slots 1.. are source mappings.
    let slots: Vec<Option<usize>> = std::iter::once(None).chain(indices.iter().copied().map(Some)).collect();
    for chunk in slots.chunks(config.batch) {
        let pairs: Vec<Option<MapPair<'_>>> = chunk.iter().map(|s| s.map(|i| source.pair(i))).collect();
        let inputs: Vec<GrayF32> = pairs
            .iter()
            .map(|p| match p {
                None => image.clone(),
                Some(p) => remap_f32(image, p.warp),
            })
            .collect();
        let probs = detector(&inputs)?;
        ensure!(
            probs.len() == inputs.len(),
            "detector returned {} maps for {} images",
            probs.len(),
            inputs.len()
        );
        for ((pair, input), prob) in pairs.iter().zip(&inputs).zip(probs) {
            ensure!(
                prob.dimensions() == input.dimensions(),
                "detector returned a {:?} map for a {:?} image",
                prob.dimensions(),
                input.dimensions()
            );
            match pair {
                None => {
                    for ((s, c), &p) in sum.iter_mut().zip(count.iter_mut()).zip(prob.as_raw()) {
                        *s += p;
                        *c += 1.0;
                    }
                    if let Some(wsum) = weight.as_mut() {
                        wsum.iter_mut().for_each(|w| *w += 1.0);
                    }
                }
                Some(pair) => accumulate(
                    Sums { sum: &mut sum, count: &mut count, weight: weight.as_deref_mut() },
                    prob,
                    pair,
                    size_a,
                    config.erosion_radius,
                    config.view_weight,
                ),
            }
        }
    }

    let mut prob = vec![0f32; n_pixels];
    let denominator = weight.as_deref().unwrap_or(&count);
    for i in 0..n_pixels {
        if count[i] > 0.0 && count[i] >= config.min_count as f32 && denominator[i] > 0.0 {
            prob[i] = sum[i] / denominator[i];
        }
    }
    let thresholded: Vec<f32> = prob.iter().map(|&p| if p >= config.threshold { p } else { 0.0 }).collect();
    let k = if config.top_k == 0 { usize::MAX } else { config.top_k };
    let keypoints =
        select_from_score_map(&thresholded, size_a[0] as usize, size_a[1] as usize, config.nms, k, 0);
    let to_image = |v: Vec<f32>| GrayF32::from_raw(size_a[0], size_a[1], v).expect("W·H values");
    Ok(AdaptationResult {
        prob: to_image(prob),
        counts: to_image(count),
        keypoints,
        mapping_indices: indices,
    })
}

/// The running sums of the average: `Σ w·M·p`, `Σ M` and, with unequal weights, `Σ w·M`.
struct Sums<'s> {
    sum: &'s mut [f32],
    count: &'s mut [f32],
    weight: Option<&'s mut [f32]>,
}

/// Add one mapping's contribution: `sum += w·M·unwarp(M'·p)`, `count += M`, `weight += w·M`
/// (`w` from the unwarp map by `view_weight` when weights are kept).
fn accumulate(
    sums: Sums<'_>,
    mut prob: GrayF32,
    pair: &MapPair<'_>,
    size_a: [u32; 2],
    erosion: u32,
    view_weight: ViewWeight,
) {
    let size_b = pair.warp.size();
    let mask_b = Mask::from_map(pair.warp, size_a).eroded(erosion);
    for (p, &m) in prob.iter_mut().zip(mask_b.as_slice()) {
        if !m {
            *p = 0.0;
        }
    }
    let back = remap_f32(&prob, pair.unwarp);
    let mask_a = Mask::from_map(pair.unwarp, size_b).eroded(erosion);
    let Sums { sum, count, weight } = sums;
    match weight {
        None => {
            for (((s, c), &p), &m) in
                sum.iter_mut().zip(count.iter_mut()).zip(back.as_raw()).zip(mask_a.as_slice())
            {
                if m {
                    *s += p;
                    *c += 1.0;
                }
            }
        }
        Some(weight) => {
            let w_view = view_weight.weights(pair.unwarp);
            for (i, &m) in mask_a.as_slice().iter().enumerate() {
                if m {
                    let w = w_view.as_ref().map_or(1.0, |w| w[i]);
                    sum[i] += w * back.as_raw()[i];
                    count[i] += 1.0;
                    weight[i] += w;
                }
            }
        }
    }
}
