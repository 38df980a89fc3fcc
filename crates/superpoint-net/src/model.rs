//! The trainable network on a [`tch::nn::VarStore`], with variables named exactly as the PyTorch
//! state_dict of the chosen layout (so checkpoints load in PyTorch too). Inference goes through
//! [`crate::InferenceNet`], which folds batch-norm; this module is the reference (unfolded) path.

use crate::arch::{Arch, LayerSpec, Layout, Part};
use crate::precision::Precision;
use tch::nn::{self, ModuleT};
use tch::{Device, Kind, Tensor};

/// rpautrat's `BatchNorm2d(eps=0.001)`.
pub const BN_EPS: f64 = 1e-3;

/// One block: conv → [ReLU] → [BatchNorm] → [2×2 max-pool].
#[derive(Debug)]
pub(crate) struct Block {
    pub(crate) spec: LayerSpec,
    pub(crate) conv: nn::Conv2D,
    pub(crate) bn: Option<nn::BatchNorm>,
}

impl Block {
    fn new(root: &nn::Path, layout: Layout, spec: &LayerSpec) -> Block {
        let sub = |prefix: &str| prefix.split('.').fold(root.clone(), |p, c| p.sub(c));
        let cfg = nn::ConvConfig { padding: spec.k / 2, ..Default::default() };
        let conv = nn::conv2d(sub(&spec.conv_prefix(layout)), spec.cin, spec.cout, spec.k, cfg);
        let bn = spec.bn.then(|| {
            let cfg = nn::BatchNormConfig { eps: BN_EPS, ..Default::default() };
            nn::batch_norm2d(sub(&spec.bn_prefix()), spec.cout, cfg)
        });
        Block { spec: spec.clone(), conv, bn }
    }

    /// The block computes in `p.for_training_layer(spec)` in training mode and in `p.for_layer(spec)`
    /// otherwise (input cast when needed). In bf16 the convolution runs on bf16 copies of the
    /// fp32 master weights (the cast is differentiable, so gradients reach the fp32 variables);
    /// batch-norm takes the bf16 activations with its fp32 parameters and statistics (libtorch
    /// accumulates in fp32) and returns bf16.
    fn forward_t(&self, x: &Tensor, train: bool, p: Precision) -> Tensor {
        let p = if train { p.for_training_layer(&self.spec) } else { p.for_layer(&self.spec) };
        let x = &p.cast(x);
        let pad = self.spec.k / 2;
        let bias = self.conv.bs.as_ref().map(|b| p.cast(b));
        let mut y = x.conv2d(&p.cast(&self.conv.ws), bias.as_ref(), [1, 1], [pad, pad], [1, 1], 1);
        if self.spec.relu {
            y = y.relu_();
        }
        if let Some(bn) = &self.bn {
            y = bn.forward_t(&y, train);
        }
        if self.spec.pool_after {
            y = y.max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], false);
        }
        y
    }
}

/// Raw network outputs on the 1/8 grid (`Hc = H/8`, `Wc = W/8`).
#[derive(Debug)]
pub struct NetOutput {
    /// Detector logits `[N, 65, Hc, Wc]`, channel `c < 64` = pixel `(8·j + c % 8, 8·i + c / 8)` of
    /// cell `(i, j)`, channel 64 = dustbin.
    pub logits: Tensor,
    /// Descriptors `[N, 256, Hc, Wc]` before L2 normalisation; `None` for MagicPoint.
    pub desc_raw: Option<Tensor>,
}

/// SuperPoint / MagicPoint with its variables.
#[derive(Debug)]
pub struct SuperPointNet {
    pub arch: Arch,
    pub vs: nn::VarStore,
    pub(crate) blocks: Vec<Block>,
    /// Compute precision of [`SuperPointNet::forward_t`] (the variables are always fp32).
    precision: Precision,
}

impl SuperPointNet {
    /// A freshly initialised network (PyTorch-like Kaiming-uniform convolutions, unit batch-norm).
    pub fn new(arch: Arch, device: Device) -> SuperPointNet {
        crate::device::cuda_link_anchor();
        crate::alloc::keep_freed_memory();
        let vs = nn::VarStore::new(device);
        let blocks = arch.layers().iter().map(|s| Block::new(&vs.root(), arch.layout, s)).collect();
        SuperPointNet { arch, vs, blocks, precision: Precision::Fp32 }
    }

    /// Compute in `p` from now on (mixed precision for bf16: fp32 master weights, bf16
    /// convolutions, fp32 outputs). Inference networks built from this one inherit it.
    pub fn set_precision(&mut self, p: Precision) {
        self.precision = p;
    }

    pub fn precision(&self) -> Precision {
        self.precision
    }

    pub fn device(&self) -> Device {
        self.vs.device()
    }

    fn run(&self, part: Part, x: &Tensor, train: bool) -> Tensor {
        self.blocks
            .iter()
            .filter(|b| b.spec.part == part)
            .fold(x.shallow_clone(), |y, b| b.forward_t(&y, train, self.precision))
    }

    /// Forward pass on `[N, 1, H, W]` grey images in `[0, 1]`, `H` and `W` multiples of 8.
    /// `train` selects batch statistics (and updates the running ones) for batch-norm layers.
    /// Outputs are fp32 whatever the compute precision.
    pub fn forward_t(&self, x: &Tensor, train: bool) -> NetOutput {
        // each block casts its input to its own precision (the first one reads the image in fp32)
        let f = self.run(Part::Encoder, x, train);
        let fp32 = |t: Tensor| if t.kind() == Kind::Float { t } else { t.to_kind(Kind::Float) };
        let logits = fp32(self.run(Part::Detector, &f, train));
        let desc_raw = self.arch.descriptor.then(|| fp32(self.run(Part::Descriptor, &f, train)));
        NetOutput { logits, desc_raw }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::Layout;

    #[test]
    fn variables_have_state_dict_names_and_shapes() {
        for arch in [
            Arch::superpoint(Layout::MagicLeap),
            Arch::superpoint(Layout::Rpautrat),
            Arch { logits_bn: false, ..Arch::magicpoint(Layout::Rpautrat) },
        ] {
            let net = SuperPointNet::new(arch, Device::Cpu);
            let vars = net.vs.variables();
            let expected: Vec<_> = arch.tensors().into_iter().filter(|t| !t.optional).collect();
            assert_eq!(vars.len(), expected.len(), "{arch:?}");
            for t in expected {
                let v = vars.get(&t.name).unwrap_or_else(|| panic!("{} missing", t.name));
                assert_eq!(v.size(), t.shape, "{}", t.name);
            }
        }
    }

    #[test]
    fn output_shapes() {
        let net = SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu);
        let x = Tensor::rand([2, 1, 24, 40], (tch::Kind::Float, Device::Cpu));
        let out = net.forward_t(&x, false);
        assert_eq!(out.logits.size(), vec![2, 65, 3, 5]);
        assert_eq!(out.desc_raw.unwrap().size(), vec![2, 256, 3, 5]);
    }
}
