//! One optimisation step: forward on both images, both detector losses, the descriptor loss,
//! backward, Adam ([`crate::adam::Adam`], whose state a checkpoint saves and restores). A network
//! without descriptor head (MagicPoint) uses the detector loss of image A, plus that of image B
//! when the batch has one. [`Trainer`] is the one trainer of every stage: MagicPoint on synthetic
//! shapes (image A only), the detector rounds and SuperPoint on pairs.

use crate::adam::Adam;
use crate::dense::to_channels_last;
use crate::loss::{descriptor_loss_in, detector_loss, LossConfig};
use crate::model::SuperPointNet;
use anyhow::{ensure, Result};
use tch::{Kind, Tensor};

/// One image batch with its detector targets.
#[derive(Debug)]
pub struct DetTargets {
    /// `[N, 1, H, W]` grey images in `[0, 1]`.
    pub image: Tensor,
    /// `[N, Hc, Wc]` int64 cell classes ([`crate::loss::cell_labels`]).
    pub labels: Tensor,
    /// `[N, Hc, Wc]` cell validity ([`crate::loss::cell_valid`]).
    pub valid: Tensor,
}

/// A training batch: image A, and for SuperPoint the warped image B with its correspondences.
#[derive(Debug)]
pub struct TrainBatch {
    pub a: DetTargets,
    pub b: Option<DetTargets>,
    /// `[N, P, Q]` positive cell pairs ([`crate::loss::cell_correspondence`]).
    pub positive: Option<Tensor>,
    /// `[N, P, Q]` pair mask ([`crate::loss::pair_mask`]).
    pub pair_mask: Option<Tensor>,
}

/// Loss values of one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepLosses {
    pub total: f64,
    pub det_a: f64,
    pub det_b: f64,
    /// Descriptor loss before the weight `λ`.
    pub desc: f64,
}

/// A network with its losses and its restorable Adam optimiser.
pub struct Trainer {
    pub net: SuperPointNet,
    /// The optimiser (its learning rate may change between steps: `adam.lr`).
    pub adam: Adam,
    pub loss: LossConfig,
    channels_last: bool,
}

impl Trainer {
    /// A fresh Adam (β = 0.9, 0.999, ε = 1e-8, no weight decay) with learning rate `lr` (rpautrat:
    /// 1e-3 MagicPoint, 1e-4 SuperPoint).
    pub fn new(net: SuperPointNet, lr: f64, loss: LossConfig) -> Trainer {
        let adam = Adam::new(&net, lr);
        Trainer::with_adam(net, adam, loss)
    }

    /// `net` with the optimiser `adam` of its variables (restored from a checkpoint).
    pub fn with_adam(net: SuperPointNet, adam: Adam, loss: LossConfig) -> Trainer {
        Trainer { net, adam, loss, channels_last: false }
    }

    /// Train in channels-last memory (weights and inputs), oneDNN's fast layout on CPU. Off unless
    /// asked for here; the training crate's runs turn it on by default.
    pub fn with_channels_last(mut self) -> Trainer {
        tch::no_grad(|| {
            for mut v in self.net.vs.trainable_variables() {
                if v.dim() == 4 {
                    let cl = to_channels_last(&v);
                    v.set_data(&cl);
                }
            }
        });
        self.channels_last = true;
        self
    }

    /// Mixed-precision training in `p` (fp32 master weights and optimiser state, bf16
    /// convolutions, fp32 losses); see [`crate::precision`].
    pub fn with_precision(mut self, p: crate::Precision) -> Trainer {
        self.net.set_precision(p);
        self
    }

    /// Losses of a batch in training mode (batch-norm uses batch statistics), with gradients.
    pub fn losses(&self, batch: &TrainBatch) -> Result<(Tensor, StepLosses)> {
        let dev = self.net.device();
        let input = |t: &Tensor| {
            let t = t.to_device(dev).to_kind(Kind::Float);
            if self.channels_last {
                to_channels_last(&t)
            } else {
                t
            }
        };
        let out_a = self.net.forward_t(&input(&batch.a.image), true);
        let det_a =
            detector_loss(&out_a.logits, &batch.a.labels.to_device(dev), &batch.a.valid.to_device(dev));
        let mut total = det_a.shallow_clone();
        let mut v = StepLosses { det_a: det_a.double_value(&[]), ..Default::default() };
        if self.net.arch.descriptor {
            let b = batch
                .b
                .as_ref()
                .map(Ok)
                .unwrap_or_else(|| Err(anyhow::anyhow!("SuperPoint step needs image B")))?;
            let (Some(pos), Some(mask)) = (&batch.positive, &batch.pair_mask) else {
                anyhow::bail!("SuperPoint step needs positive pairs and a pair mask")
            };
            let out_b = self.net.forward_t(&input(&b.image), true);
            let det_b = detector_loss(&out_b.logits, &b.labels.to_device(dev), &b.valid.to_device(dev));
            let (da, db) = (out_a.desc_raw.as_ref().unwrap(), out_b.desc_raw.as_ref().unwrap());
            let p = da.size()[2] * da.size()[3];
            let q = db.size()[2] * db.size()[3];
            ensure!(
                pos.size()[1..] == [p, q] && mask.size() == pos.size(),
                "positive/mask shapes {:?}/{:?} do not match the {p}×{q} cell pairs",
                pos.size(),
                mask.size()
            );
            let (pos, mask) = (pos.to_device(dev), mask.to_device(dev));
            let desc = descriptor_loss_in(da, db, &pos, &mask, &self.loss, self.net.precision());
            v.det_b = det_b.double_value(&[]);
            v.desc = desc.double_value(&[]);
            total = total + det_b + desc * self.loss.lambda;
        } else if let Some(b) = &batch.b {
            // detector-only training on pairs: both images are labelled samples
            let out_b = self.net.forward_t(&input(&b.image), true);
            let det_b = detector_loss(&out_b.logits, &b.labels.to_device(dev), &b.valid.to_device(dev));
            v.det_b = det_b.double_value(&[]);
            total += det_b;
        }
        v.total = total.double_value(&[]);
        Ok((total, v))
    }

    /// Forward, losses, backward and one Adam step (at `adam.lr`); a non-finite loss is an error
    /// and changes nothing.
    pub fn step(&mut self, batch: &TrainBatch) -> Result<StepLosses> {
        let (total, v) = self.losses(batch)?;
        ensure!(v.total.is_finite(), "non-finite loss {v:?}");
        self.adam.zero_grad();
        total.backward();
        self.adam.step();
        Ok(v)
    }
}

/// A synthetic batch of `n` random `h × w` image pairs related by the identity (keypoints at random,
/// everything valid) — for benchmarks and smoke tests.
pub fn synthetic_batch(n: i64, h: i64, w: i64, device: tch::Device) -> TrainBatch {
    let opts = (Kind::Float, device);
    let (hc, wc) = (h / 8, w / 8);
    let det = || DetTargets {
        image: Tensor::rand([n, 1, h, w], opts),
        labels: Tensor::randint(65, [n, hc, wc], (Kind::Int64, device)),
        valid: Tensor::ones([n, hc, wc], opts),
    };
    let p = hc * wc;
    let positive = Tensor::eye(p, opts).unsqueeze(0).repeat([n, 1, 1]);
    TrainBatch { a: det(), b: Some(det()), pair_mask: Some(positive.ones_like()), positive: Some(positive) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::{Arch, Layout};
    use tch::Device;

    #[test]
    fn steps_reduce_the_loss_on_a_fixed_batch() {
        tch::manual_seed(0);
        for arch in [Arch::superpoint(Layout::Rpautrat), Arch::magicpoint(Layout::MagicLeap)] {
            let mut t = Trainer::new(SuperPointNet::new(arch, Device::Cpu), 1e-3, LossConfig::default());
            let batch = synthetic_batch(2, 16, 24, Device::Cpu);
            let first = t.step(&batch).unwrap();
            let mut last = first;
            for _ in 0..5 {
                last = t.step(&batch).unwrap();
            }
            assert!(last.total < first.total, "{arch:?}: {first:?} → {last:?}");
            assert_eq!(first.desc > 0.0, arch.descriptor);
        }
    }
}
