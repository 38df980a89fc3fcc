//! Dense decoding shared by training and inference: logits → probability map (softmax over the 65
//! classes, dustbin dropped, depth-to-space) and L2 normalisation of descriptor maps.

use crate::arch::CELL;
use tch::{Kind, Tensor};

/// `[N, 65, Hc, Wc]` logits → `[N, 8·Hc, 8·Wc]` keypoint probabilities. Class `c < 64` of cell
/// `(i, j)` is pixel `(x, y) = (8·j + c % 8, 8·i + c / 8)`, i.e. `c = dy·8 + dx` (the reference order,
/// TensorFlow's `depth_to_space`, PyTorch's `pixel_shuffle`).
pub fn logits_to_prob(logits: &Tensor) -> Tensor {
    let (n, _, hc, wc) = logits.size4().expect("logits must be [N, 65, Hc, Wc]");
    // NHWC view: contiguous when the logits are channels-last, so the softmax runs on the last dim.
    let p = logits.permute([0, 2, 3, 1]).softmax(-1, Kind::Float);
    depth_to_space(&p.narrow(3, 0, CELL * CELL), n, hc, wc)
}

/// `[N, Hc, Wc, 64]` (cell-major, `c = dy·8 + dx`) → `[N, 8·Hc, 8·Wc]`.
fn depth_to_space(p: &Tensor, n: i64, hc: i64, wc: i64) -> Tensor {
    p.reshape([n, hc, wc, CELL, CELL]).permute([0, 1, 3, 2, 4]).reshape([n, hc * CELL, wc * CELL])
}

/// The same values in channels-last memory (NHWC strides, NCHW sizes): what oneDNN convolutions
/// run fastest on (PyTorch measures 0.73× the NCHW time for this network).
///
/// The strides are always PyTorch's canonical channels-last ones, `[C·H·W, 1, W·C, C]`, also for
/// size-1 dimensions. (A permute–contiguous–permute round trip leaves a 1-channel kernel with
/// NCHW-looking strides `[9, 9, 3, 1]`; libtorch then does not treat it as channels-last, and the
/// first convolution of a training step fell back to a slow path: the whole MagicPoint step took
/// about 1.3× PyTorch's instead of 0.9×.)
pub fn to_channels_last(t: &Tensor) -> Tensor {
    let size = t.size();
    let [_, c, h, w] = size[..] else { panic!("to_channels_last needs a 4-D tensor, got {size:?}") };
    t.permute([0, 2, 3, 1]).contiguous().as_strided(size.as_slice(), [c * h * w, 1, w * c, c], None)
}

/// L2-normalise along dim 1 (`x / max(‖x‖, 1e-12)`, as `torch.nn.functional.normalize`).
pub fn l2_normalize(x: &Tensor, dim: i64) -> Tensor {
    x / x.norm_scalaropt_dim(2, [dim], true).clamp_min(1e-12)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    #[test]
    fn depth_to_space_order_matches_hand_built_input() {
        // Cell (i, j) of a 2×3 grid puts a huge logit on class c = (i·3 + j) % 64 … except one cell
        // on the dustbin: the probability map must be ~1 exactly at (8j + c%8, 8i + c/8).
        let (hc, wc) = (2i64, 3i64);
        let mut l = vec![0f32; (65 * hc * wc) as usize];
        let mut expect = Vec::new();
        for i in 0..hc {
            for j in 0..wc {
                let c = if (i, j) == (1, 2) { 64 } else { (i * 29 + j * 11 + 5) % 64 };
                l[((c * hc + i) * wc + j) as usize] = 50.0;
                if c < 64 {
                    expect.push((8 * i + c / 8, 8 * j + c % 8));
                }
            }
        }
        let t = Tensor::from_slice(&l).view([1, 65, hc, wc]);
        let p = logits_to_prob(&t);
        assert_eq!(p.size(), vec![1, 16, 24]);
        let v: Vec<f32> = Vec::try_from(p.view([-1])).unwrap();
        for y in 0..16 {
            for x in 0..24 {
                let want = expect.contains(&(y, x));
                let got = v[(y * 24 + x) as usize];
                assert!(if want { got > 0.99 } else { got < 1e-6 }, "({x},{y}) = {got}");
            }
        }
        // pixel_shuffle is an independent implementation of the same order
        let ps = t.softmax(1, Kind::Float).narrow(1, 0, 64).pixel_shuffle(8).squeeze_dim(1);
        assert!(ps.allclose(&p, 1e-6, 1e-7, false));
        // channels-last input gives the same map
        let cl = to_channels_last(&t);
        assert!(logits_to_prob(&cl).equal(&p));
    }

    #[test]
    fn channels_last_has_canonical_strides_and_same_values() {
        for size in [[2i64, 3, 4, 5], [64, 1, 3, 3], [3, 7, 1, 1], [1, 1, 5, 6]] {
            let t = Tensor::randn(size, (Kind::Float, Device::Cpu));
            let cl = to_channels_last(&t);
            let [_, c, h, w] = size;
            assert_eq!(cl.stride(), vec![c * h * w, 1, w * c, c], "{size:?}");
            assert_eq!(cl.size(), t.size());
            assert!(cl.equal(&t));
            // idempotent, also on a tensor that already is channels-last
            assert_eq!(to_channels_last(&cl).stride(), cl.stride());
            assert!(to_channels_last(&cl).equal(&t));
        }
    }

    #[test]
    fn normalize_gives_unit_rows() {
        let x = Tensor::randn([2, 7, 3, 4], (Kind::Float, Device::Cpu));
        let n = l2_normalize(&x, 1).norm_scalaropt_dim(2, [1], false);
        assert!(n.allclose(&Tensor::ones([2, 3, 4], (Kind::Float, Device::Cpu)), 1e-5, 1e-6, false));
    }
}
