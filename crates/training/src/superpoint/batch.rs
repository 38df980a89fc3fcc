//! Pairs → the tensors of one SuperPoint step ([`TrainBatch`]), and the background thread that
//! prepares the batches of steps `start..end` ahead of the training step.

use super::pairs::Pair;
use superpoint_net::loss::{
    cell_labels, cell_valid, keypoint_map, pair_mask, stack_correspondences, LabelTies,
};
use superpoint_net::tch::{Device, Kind, Tensor};
use superpoint_net::train::DetTargets;
use superpoint_net::TrainBatch;
use warp_lut::Mask;

/// Detector targets of `N` images: `[N, 1, H, W]` images, cell labels (several keypoints in a cell:
/// `ties`) and cell validity from per-pixel validity (`None` = all valid).
fn targets(
    images: &[&[f32]],
    points: &[&[[f32; 2]]],
    valid: &[Option<Vec<f32>>],
    side: usize,
    ties: LabelTies,
) -> DetTargets {
    let (n, s) = (images.len() as i64, side as i64);
    let flat: Vec<f32> = images.iter().flat_map(|i| i.iter().copied()).collect();
    let maps: Vec<Tensor> = points.iter().map(|p| keypoint_map(p, side, side)).collect();
    let v: Vec<f32> =
        valid.iter().flat_map(|m| m.clone().unwrap_or_else(|| vec![1.0; side * side])).collect();
    DetTargets {
        image: Tensor::from_slice(&flat).view([n, 1, s, s]),
        labels: cell_labels(&Tensor::stack(&maps, 0), ties),
        valid: cell_valid(&Tensor::from_slice(&v).view([n, s, s])),
    }
}

/// The batch of `pairs` (all `side × side`): detector targets of `I` (all valid) and `I′` (eroded
/// `M′`), positive cell pairs, and the pair mask = A cells whose centre maps × valid B cells
/// (rpautrat's normalisation, see `superpoint_net::loss::descriptor_loss`). `ties` labels the A
/// images; the B images draw from the next seed. Without `descriptor` (detector-only training) the
/// batch has no cell pairs.
pub fn batch_tensors(pairs: &[Pair], side: u32, ties: LabelTies, descriptor: bool) -> TrainBatch {
    let side = side as usize;
    let ties_b = match ties {
        LabelTies::Random { seed } => LabelTies::Random { seed: seed.wrapping_add(1) },
        first => first,
    };
    let a = targets(
        &pairs.iter().map(|p| p.image_a.as_slice()).collect::<Vec<_>>(),
        &pairs.iter().map(|p| p.keypoints_a.as_slice()).collect::<Vec<_>>(),
        &pairs.iter().map(|p| p.valid_a.as_ref().map(Mask::to_f32)).collect::<Vec<_>>(),
        side,
        ties,
    );
    let b = targets(
        &pairs.iter().map(|p| p.image_b.as_slice()).collect::<Vec<_>>(),
        &pairs.iter().map(|p| p.keypoints_b.as_slice()).collect::<Vec<_>>(),
        &pairs.iter().map(|p| Some(p.valid_b.to_f32())).collect::<Vec<_>>(),
        side,
        ties_b,
    );
    if !descriptor {
        return TrainBatch { a, b: Some(b), positive: None, pair_mask: None };
    }
    let corr: Vec<_> = pairs.iter().map(|p| p.correspondence.shallow_copy()).collect();
    let (positive, mut valid_a) = stack_correspondences(&corr, Device::Cpu);
    if pairs.iter().any(|p| p.valid_a.is_some()) {
        // padded frames: A cells off the camera frame pair with nothing either
        valid_a = valid_a.to_kind(Kind::Float) * a.valid.flatten(1, 2).to_kind(Kind::Float);
    }
    let valid_cells_b = b.valid.flatten(1, 2).to_kind(Kind::Float);
    let mask = pair_mask(&valid_a, &valid_cells_b);
    TrainBatch { a, b: Some(b), positive: Some(positive), pair_mask: Some(mask) }
}

/// Shallow copies of a correspondence's tensors (for stacking).
trait ShallowCopy {
    fn shallow_copy(&self) -> Self;
}

impl ShallowCopy for superpoint_net::loss::CellCorrespondence {
    fn shallow_copy(&self) -> Self {
        superpoint_net::loss::CellCorrespondence {
            positive: self.positive.shallow_clone(),
            valid_a: self.valid_a.shallow_clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::superpoint::images::TrainImage;
    use crate::superpoint::pairs::make_pair;
    use image::GrayImage;
    use rand::SeedableRng;
    use synthetic_shapes::PhotometricConfig;
    use warp_lut::Homography;

    #[test]
    fn batch_of_a_shift_pair() {
        let img = TrainImage {
            name: "t".into(),
            image: GrayImage::from_pixel(32, 32, image::Luma([100])),
            keypoints: vec![[9.0, 2.0]],
        };
        let h =
            Homography::new([[1.0, 0.0, 8.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [32, 32], [32, 32]).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let pairs: Vec<Pair> =
            (0..2).map(|_| make_pair(&img, &h, &PhotometricConfig::disabled(), 3, &mut rng)).collect();
        let only_detector = batch_tensors(&pairs, 32, LabelTies::First, false);
        assert!(only_detector.positive.is_none() && only_detector.pair_mask.is_none());
        assert!(only_detector.b.is_some());
        let b = batch_tensors(&pairs, 32, LabelTies::First, true);
        assert_eq!(b.a.image.size(), vec![2, 1, 32, 32]);
        // label of I: (9, 2) is cell (0, 1), in-cell index 2·8 + 1 = 17; of I′: (17, 2) → cell (0, 2)
        assert_eq!(b.a.labels.int64_value(&[0, 0, 1]), 17);
        assert_eq!(b.a.labels.int64_value(&[0, 0, 0]), 64);
        let bb = b.b.as_ref().unwrap();
        assert_eq!(bb.labels.int64_value(&[1, 0, 2]), 17);
        // B cells of column 0 and 1 (pixels < 11 invalid after erosion) are invalid, the rest valid
        assert_eq!(bb.valid.double_value(&[0, 2, 0]), 0.0);
        assert_eq!(bb.valid.double_value(&[0, 2, 1]), 0.0);
        assert_eq!(bb.valid.double_value(&[0, 2, 2]), 1.0);
        assert_eq!(b.a.valid.sum(Kind::Float).double_value(&[]), 32.0);
        let (pos, mask) = (b.positive.unwrap(), b.pair_mask.unwrap());
        assert_eq!(pos.size(), vec![2, 16, 16]);
        // pair mask = every A cell × valid B cells: 16 × 8
        assert_eq!(mask.get(0).sum(Kind::Float).double_value(&[]), 16.0 * 8.0);
    }
}
