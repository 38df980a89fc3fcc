//! SuperPoint as a [`keypoints::Detector`]: 8-bit grey image → `[0, 1]` floats (÷255) → pad (or crop)
//! to a multiple of 8 → folded network → decoding. Keypoints come back in the input image's pixels.

use crate::decode::{sample_descriptors, select, DecodeConfig};
use crate::infer::InferenceNet;
use anyhow::{bail, Result};
use image::GrayImage;
use keypoints::{Descriptors, Detections, Detector};
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use tch::{Device, Kind, Tensor};

/// How an image whose sides are not multiples of 8 is fitted to the network.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SizeMode {
    /// Zero-pad on the right and bottom; the probability map is cut back to the input size, so
    /// no keypoint lies in the padding.
    #[default]
    Pad,
    /// Drop the last `W mod 8` columns and `H mod 8` rows; keypoints lie in the kept part.
    Crop,
}

/// Grey image as a `[1, 1, H', W']` float tensor in `[0, 1]`, fitted to a multiple of 8, and the
/// size `(w, h)` of the region whose pixels are real input pixels.
pub fn image_tensor(img: &GrayImage, mode: SizeMode, device: Device) -> Result<(Tensor, usize, usize)> {
    let (w, h) = (img.width() as i64, img.height() as i64);
    if w < 8 || h < 8 {
        bail!("image is {w}×{h} px; SuperPoint needs at least 8×8");
    }
    let t = Tensor::from_slice(img.as_raw()).view([1, 1, h, w]).to_kind(Kind::Float) / 255.0;
    let (t, vw, vh) = match mode {
        SizeMode::Pad => {
            let (pw, ph) = ((8 - w % 8) % 8, (8 - h % 8) % 8);
            (if pw + ph > 0 { t.constant_pad_nd([0, pw, 0, ph]) } else { t }, w, h)
        }
        SizeMode::Crop => {
            let (cw, ch) = (w - w % 8, h - h % 8);
            (t.narrow(2, 0, ch).narrow(3, 0, cw), cw, ch)
        }
    };
    Ok((t.to_device(device), vw as usize, vh as usize))
}

/// Dense results on one image, restricted to its real pixels.
#[derive(Debug)]
pub struct DenseResult {
    /// `[H, W]` probability map (row-major), `W × H` = the input size (pad) or the cropped size.
    pub prob: Vec<f32>,
    pub width: usize,
    pub height: usize,
    /// `[256, H'/8, W'/8]` normalised descriptors of the padded / cropped image (CPU).
    pub desc: Option<Tensor>,
}

/// A SuperPoint / MagicPoint detector for benchmarks and the CLI.
#[derive(Debug)]
pub struct SuperPointDetector {
    name: String,
    net: Mutex<InferenceNet>,
    pub decode: DecodeConfig,
    pub size_mode: SizeMode,
}

impl SuperPointDetector {
    /// `name` is what reports call the method, e.g. `fisheye-superpoint`.
    pub fn new(name: impl Into<String>, net: InferenceNet) -> Self {
        SuperPointDetector {
            name: name.into(),
            net: Mutex::new(net),
            decode: DecodeConfig::default(),
            size_mode: SizeMode::Pad,
        }
    }

    /// The precision the network computes in.
    pub fn precision(&self) -> crate::Precision {
        self.net.lock().map(|n| n.precision()).unwrap_or_default()
    }

    /// Run the network on one image.
    pub fn dense(&self, img: &GrayImage) -> Result<DenseResult> {
        Ok(self.dense_batch(&[img])?.pop().expect("one result per image"))
    }

    /// Run the network on images of one size, one result per image in order; errors when the
    /// sizes differ. In fp32 one forward pass takes the batch of `N`; in bf16 each image has its
    /// own pass, so that every image's result is exactly what [`Self::dense`] gives it alone.
    pub fn dense_batch(&self, images: &[&GrayImage]) -> Result<Vec<DenseResult>> {
        let Some(first) = images.first() else { return Ok(Vec::new()) };
        if let Some(other) = images.iter().find(|i| i.dimensions() != first.dimensions()) {
            bail!(
                "a batch holds images of one size: {}×{} and {}×{}",
                first.width(),
                first.height(),
                other.width(),
                other.height()
            );
        }
        let net = self.net.lock().map_err(|_| anyhow::anyhow!("detector lock poisoned"))?;
        let mut inputs = Vec::with_capacity(images.len());
        let (mut width, mut height) = (0, 0);
        for img in images {
            let (x, w, h) = image_tensor(img, self.size_mode, net.device())?;
            (width, height) = (w, h);
            inputs.push(x);
        }
        // bf16 rounds every activation to 8 mantissa bits, so a kernel whose summation order
        // depends on the batch size (oneDNN and cuDNN choose kernels and work splits by shape)
        // can move one rounding, and a point near the threshold comes and goes with its batch
        // neighbours. In bf16 each image therefore has a pass of its own: a batch gives each image
        // exactly what it gets alone. fp32 stacks the batch (docs/precision.md, "Batches").
        let per_pass = if net.precision() == crate::Precision::Bf16 { 1 } else { inputs.len() };
        let mut out = Vec::with_capacity(images.len());
        for pass in inputs.chunks(per_pass) {
            let d = net.forward(&Tensor::cat(pass, 0));
            let prob_all =
                d.prob.narrow(1, 0, height as i64).narrow(2, 0, width as i64).to_device(Device::Cpu);
            let desc_all = d.desc.map(|t| t.to_device(Device::Cpu));
            for i in 0..pass.len() as i64 {
                let prob: Vec<f32> = Vec::try_from(prob_all.get(i).contiguous().view([-1]))?;
                let desc = desc_all.as_ref().map(|t| t.get(i).contiguous());
                out.push(DenseResult { prob, width, height, desc });
            }
        }
        Ok(out)
    }

    /// Detections from dense results: decoding, then descriptors sampled at the kept points.
    pub fn decode(&self, dense: &DenseResult, nms: u32, k: usize) -> Result<Detections> {
        self.decode_with(dense, nms, k, &self.decode)
    }

    fn decode_with(
        &self,
        dense: &DenseResult,
        nms: u32,
        k: usize,
        config: &DecodeConfig,
    ) -> Result<Detections> {
        let mut det = select(&dense.prob, dense.width, dense.height, nms, k, config);
        if let Some(desc) = &dense.desc {
            let s = sample_descriptors(desc, &det.points);
            let dim = s.size()[1] as usize;
            det.descriptors =
                Some(Descriptors::Float { dim, data: Vec::try_from(s.contiguous().view([-1]))? });
        }
        Ok(det)
    }
}

impl Detector for SuperPointDetector {
    fn name(&self) -> &str {
        &self.name
    }
    fn has_descriptors(&self) -> bool {
        self.net.lock().map(|n| n.arch.descriptor).unwrap_or(false)
    }
    fn subpixel(&self) -> &str {
        if self.decode.subpixel {
            "2-D quadratic fit on the logarithm of the probability map's 3×3 neighbourhood, offset \
             clamped to ±0.5 px"
        } else {
            "none"
        }
    }
    fn detect(&self, image: &GrayImage, nms: u32, k: usize) -> Result<Detections> {
        let dense = self.dense(image)?;
        self.decode(&dense, nms, k)
    }
    fn detect_inside(&self, image: &GrayImage, nms: u32, k: usize, border: u32) -> Result<Detections> {
        let dense = self.dense(image)?;
        self.decode_with(&dense, nms, k, &DecodeConfig { border, ..self.decode })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::{Arch, Layout};
    use crate::SuperPointNet;

    fn detector() -> SuperPointDetector {
        tch::manual_seed(3);
        let net = SuperPointNet::new(Arch::superpoint(Layout::MagicLeap), Device::Cpu);
        let mut d = SuperPointDetector::new("fisheye-superpoint", InferenceNet::new(&net, true));
        d.decode.threshold = 0.0;
        d
    }

    fn noise(w: u32, h: u32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 37 + y * 91 + x * y * 13) % 251) as u8]))
    }

    /// In bf16 a batch gives each image bit for bit what it gets alone (each image has its own
    /// pass), on images whose content differs from their neighbours'.
    #[test]
    fn in_bf16_a_batch_gives_each_image_exactly_what_it_gets_alone() {
        if !test_support::require_bf16_hardware(crate::PrecisionChoice::Bf16.resolve(Device::Cpu)) {
            return;
        }
        tch::manual_seed(5);
        let net = SuperPointNet::new(Arch::superpoint(Layout::MagicLeap), Device::Cpu);
        let mut det = SuperPointDetector::new(
            "bf16",
            InferenceNet::new(&net, true).with_precision(crate::Precision::Bf16),
        );
        det.decode.threshold = 0.0;
        let imgs: Vec<GrayImage> = (0..5u32)
            .map(|k| {
                GrayImage::from_fn(77, 53, |x, y| {
                    image::Luma([((x * (5 + k) + y * (11 + k) + x * y * k) % 253) as u8])
                })
            })
            .collect();
        let refs: Vec<&GrayImage> = imgs.iter().collect();
        for (img, b) in imgs.iter().zip(det.dense_batch(&refs).unwrap()) {
            let alone = det.dense(img).unwrap();
            assert_eq!(b.prob, alone.prob, "bf16 probabilities depend on the batch");
            assert!(b.desc.as_ref().unwrap().equal(alone.desc.as_ref().unwrap()), "bf16 descriptors differ");
            assert_eq!(det.decode(&b, 4, 300).unwrap(), det.decode(&alone, 4, 300).unwrap());
        }
    }

    #[test]
    fn a_batch_gives_each_image_what_it_gets_alone() {
        let det = detector();
        // 61×43 is padded to 64×48: the batch crops each result back to the real pixels
        let imgs: Vec<GrayImage> = (0..3u32)
            .map(|k| {
                GrayImage::from_fn(61, 43, |x, y| {
                    image::Luma([((x * (7 + k) + y * 13 + x * y * k) % 251) as u8])
                })
            })
            .collect();
        let refs: Vec<&GrayImage> = imgs.iter().collect();
        let batch = det.dense_batch(&refs).unwrap();
        assert_eq!(batch.len(), 3);
        for (img, b) in imgs.iter().zip(&batch) {
            let alone = det.dense(img).unwrap();
            assert_eq!((b.width, b.height), (61, 43));
            let d = b.prob.iter().zip(&alone.prob).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max);
            assert!(d < 1e-5, "probabilities differ by {d}");
            let dd = (b.desc.as_ref().unwrap() - alone.desc.as_ref().unwrap()).abs().max().double_value(&[]);
            assert!(dd < 1e-5, "descriptors differ by {dd}");
        }
        assert_ne!(batch[0].prob, batch[1].prob, "the images are different");
        let other = noise(64, 48);
        let e = det.dense_batch(&[&imgs[0], &other]).unwrap_err().to_string();
        assert!(e.contains("61×43") && e.contains("64×48"), "{e}");
        assert!(det.dense_batch(&[]).unwrap().is_empty());
    }

    #[test]
    fn the_benchmark_border_rule_replaces_the_decoders_own() {
        let det = detector();
        let img = noise(64, 48);
        // the default decoder drops a 4 px frame: the 4 px rule gives the very same detections
        assert_eq!(det.detect_inside(&img, 4, 50, 4).unwrap(), det.detect(&img, 4, 50).unwrap());
        // border 0 keeps frame points the default drops; a wider border keeps none within 10 px
        let all = det.detect_inside(&img, 4, usize::MAX, 0).unwrap();
        assert!(all.points.iter().any(|p| p[0] < 4.0 || p[1] < 4.0 || p[0] >= 60.0 || p[1] >= 44.0));
        let wide = det.detect_inside(&img, 4, usize::MAX, 10).unwrap();
        assert!(!wide.is_empty());
        assert!(wide.points.iter().all(|p| p[0] >= 10.0 && p[1] >= 10.0 && p[0] < 54.0 && p[1] < 38.0));
    }

    #[test]
    fn subpixel_points_stay_in_their_pixels_and_carry_descriptors_sampled_there() {
        let mut det = detector();
        let img = noise(64, 48);
        let dense = det.dense(&img).unwrap();
        let plain = det.decode(&dense, 4, 40).unwrap();
        det.decode.subpixel = true;
        let refined = det.decode(&dense, 4, 40).unwrap();
        assert!(det.subpixel().contains("quadratic fit") && det.subpixel().contains("±0.5 px"));
        // the same points, order and scores; each moved within its own pixel, some off the integers
        assert_eq!((refined.len(), &refined.scores), (plain.len(), &plain.scores));
        for (r, p) in refined.points.iter().zip(&plain.points) {
            assert!((r[0] - p[0]).abs() <= 0.5 && (r[1] - p[1]).abs() <= 0.5, "{r:?} from {p:?}");
        }
        let moved = refined.points.iter().filter(|r| r[0].fract() != 0.0 || r[1].fract() != 0.0).count();
        assert!(moved > refined.len() / 2, "only {moved} of {} points moved", refined.len());
        // each descriptor is the bilinear sample at the refined position, not at the pixel
        let desc = dense.desc.as_ref().unwrap();
        let at = |pts: &[[f32; 2]]| {
            Vec::<f32>::try_from(sample_descriptors(desc, pts).contiguous().view([-1])).unwrap()
        };
        let Some(Descriptors::Float { data, .. }) = &refined.descriptors else { panic!("descriptors") };
        let want = at(&refined.points);
        assert!(data.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-6));
        let Some(Descriptors::Float { data: at_pixels, .. }) = &plain.descriptors else { panic!() };
        assert_eq!(at_pixels, &at(&plain.points));
        assert_ne!(data, at_pixels, "descriptors follow the points");
        // off: bit-identical to the decoder without the setting
        det.decode.subpixel = false;
        assert_eq!(det.decode(&dense, 4, 40).unwrap(), plain);
        assert!(plain.points.iter().all(|p| p[0].fract() == 0.0 && p[1].fract() == 0.0));
    }

    #[test]
    fn non_multiple_of_8_keeps_input_pixels() {
        let det = detector();
        let img = noise(45, 29);
        let dense = det.dense(&img).unwrap();
        assert_eq!((dense.width, dense.height, dense.prob.len()), (45, 29, 45 * 29));
        assert_eq!(dense.desc.as_ref().unwrap().size(), vec![256, 4, 6]);
        let d = det.detect(&img, 4, 50).unwrap();
        assert!(!d.is_empty());
        assert_eq!(det.name(), "fisheye-superpoint");
        assert!(det.has_descriptors());
        // every point is inside the input image (and off the 4-px border), scores equal the map
        for (p, s) in d.points.iter().zip(&d.scores) {
            assert!(p[0] >= 4.0 && p[0] < 41.0 && p[1] >= 4.0 && p[1] < 25.0, "{p:?}");
            assert_eq!(dense.prob[p[1] as usize * 45 + p[0] as usize], *s);
        }
        let Descriptors::Float { dim, data } = d.descriptors.as_ref().unwrap() else { panic!() };
        assert_eq!((*dim, data.len()), (256, 256 * d.len()));
        // crop mode keeps the first 40×24 pixels
        let mut c = detector();
        c.size_mode = SizeMode::Crop;
        let dc = c.dense(&img).unwrap();
        assert_eq!((dc.width, dc.height), (40, 24));
        assert!(c.detect(&img, 4, 50).unwrap().points.iter().all(|p| p[0] < 36.0 && p[1] < 20.0));
        assert!(det.detect(&noise(7, 30), 4, 5).unwrap_err().to_string().contains("7×30"));
    }

    #[test]
    fn padded_prob_map_matches_unpadded_where_padding_is_invisible() {
        // an image that is already a multiple of 8 padded by zeros to the right equals a zero
        // image region → compare the map of a 48×32 image with the map of its 44×32 crop + zero pad
        let det = detector();
        let mut img = noise(48, 32);
        for y in 0..32 {
            for x in 44..48 {
                img.put_pixel(x, y, image::Luma([0]));
            }
        }
        let full = det.dense(&img).unwrap();
        let cut = image::imageops::crop_imm(&img, 0, 0, 44, 32).to_image();
        let part = det.dense(&cut).unwrap();
        for y in 0..32 {
            for x in 0..44 {
                assert_eq!(full.prob[y * 48 + x], part.prob[y * 44 + x]);
            }
        }
    }
}
