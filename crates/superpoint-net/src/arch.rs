//! The network's layer list for each weight layout: the one place that knows every state_dict name
//! and tensor shape. Model building, weight validation and checkpoint saving all read it.

use serde::{Deserialize, Serialize};

/// Side of a descriptor cell: the encoder downsamples by 8 (three 2×2 max-pools).
pub const CELL: i64 = 8;
/// Detector classes per cell: 64 pixel positions (`c = dy·8 + dx`) plus the "no keypoint" dustbin.
pub const DET_CHANNELS: i64 = CELL * CELL + 1;
/// Descriptor length.
pub const DESC_DIM: i64 = 256;

/// Public weight layouts (PyTorch state_dict naming).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// MagicLeap `superpoint_v1.pth`: no batch-norm, `conv1a.weight` … `convDb.bias`, ReLU after every
    /// convolution except the two 1×1 head outputs.
    MagicLeap,
    /// rpautrat/SuperPoint PyTorch port: every block is conv → ReLU → BatchNorm(eps 1e-3), names
    /// `backbone.S.J.conv.weight`, `backbone.S.J.bn.running_var`, `detector.I.…`, `descriptor.I.…`.
    Rpautrat,
}

/// Full architecture choice: layout, heads, and the optional BN-free logits layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Arch {
    pub layout: Layout,
    /// `false` = MagicPoint (detector head only).
    pub descriptor: bool,
    /// rpautrat layout only: batch-norm after the 65-channel logits convolution (`detector.1.bn.*`).
    /// `false` is a training option (plain logits converge faster from scratch); MagicLeap has none.
    pub logits_bn: bool,
}

impl Arch {
    /// Full SuperPoint in a layout, with the reference's logits batch-norm for rpautrat.
    pub fn superpoint(layout: Layout) -> Arch {
        Arch { layout, descriptor: true, logits_bn: layout == Layout::Rpautrat }
    }
    /// MagicPoint: detector head only.
    pub fn magicpoint(layout: Layout) -> Arch {
        Arch { descriptor: false, ..Arch::superpoint(layout) }
    }
}

/// Which part of the network a layer belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    Encoder,
    Detector,
    Descriptor,
}

/// One convolution block: `conv(k×k, padding k/2) → [ReLU] → [BatchNorm]` (rpautrat order), then an
/// optional 2×2 max-pool.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerSpec {
    /// Dotted state_dict prefix, e.g. `conv1a` or `backbone.0.1`.
    pub prefix: String,
    pub part: Part,
    pub cin: i64,
    pub cout: i64,
    pub k: i64,
    pub relu: bool,
    pub bn: bool,
    pub pool_after: bool,
}

impl LayerSpec {
    /// Name prefix of the convolution's `weight`/`bias`.
    pub fn conv_prefix(&self, layout: Layout) -> String {
        match layout {
            Layout::MagicLeap => self.prefix.clone(),
            Layout::Rpautrat => format!("{}.conv", self.prefix),
        }
    }
    /// Name prefix of the batch-norm tensors.
    pub fn bn_prefix(&self) -> String {
        format!("{}.bn", self.prefix)
    }
}

/// An expected tensor: name, shape, and whether it may be absent.
#[derive(Clone, Debug, PartialEq)]
pub struct TensorSpec {
    pub name: String,
    pub shape: Vec<i64>,
    /// `num_batches_tracked` counters: PyTorch writes them, nothing reads them.
    pub optional: bool,
}

const ENC: [(i64, i64); 8] =
    [(1, 64), (64, 64), (64, 64), (64, 64), (64, 128), (128, 128), (128, 128), (128, 128)];

impl Arch {
    /// All layers in execution order: 8 encoder blocks, 2 detector blocks, then 2 descriptor blocks.
    pub fn layers(&self) -> Vec<LayerSpec> {
        let ml = self.layout == Layout::MagicLeap;
        let bn = !ml;
        let mut v = Vec::new();
        for (i, &(cin, cout)) in ENC.iter().enumerate() {
            let (stage, j) = (i / 2, i % 2);
            let prefix = if ml {
                format!("conv{}{}", stage + 1, ['a', 'b'][j])
            } else {
                format!("backbone.{stage}.{j}")
            };
            let pool_after = j == 1 && stage < 3;
            v.push(LayerSpec { prefix, part: Part::Encoder, cin, cout, k: 3, relu: true, bn, pool_after });
        }
        let head = |name_ml: &str, name_rp: &str, part, i: usize, cout: i64, bn: bool| {
            let prefix =
                if ml { format!("conv{name_ml}{}", ['a', 'b'][i]) } else { format!("{name_rp}.{i}") };
            let (cin, k, relu) = if i == 0 { (128, 3, true) } else { (256, 1, false) };
            LayerSpec { prefix, part, cin, cout, k, relu, bn, pool_after: false }
        };
        v.push(head("P", "detector", Part::Detector, 0, 256, bn));
        v.push(head("P", "detector", Part::Detector, 1, DET_CHANNELS, bn && self.logits_bn));
        if self.descriptor {
            v.push(head("D", "descriptor", Part::Descriptor, 0, 256, bn));
            v.push(head("D", "descriptor", Part::Descriptor, 1, DESC_DIM, bn));
        }
        v
    }

    /// Every tensor a weights file of this architecture holds, in layer order.
    pub fn tensors(&self) -> Vec<TensorSpec> {
        let mut v = Vec::new();
        let t = |name: String, shape: Vec<i64>, optional| TensorSpec { name, shape, optional };
        for l in self.layers() {
            let c = l.conv_prefix(self.layout);
            v.push(t(format!("{c}.weight"), vec![l.cout, l.cin, l.k, l.k], false));
            v.push(t(format!("{c}.bias"), vec![l.cout], false));
            if l.bn {
                let b = l.bn_prefix();
                for s in ["weight", "bias", "running_mean", "running_var"] {
                    v.push(t(format!("{b}.{s}"), vec![l.cout], false));
                }
                v.push(t(format!("{b}.num_batches_tracked"), vec![], true));
            }
        }
        v
    }

    /// Guess the architecture from the tensor names of a file: layout from the first layer's name,
    /// MagicPoint when no descriptor tensor is present, logits batch-norm when `detector.1.bn.*` is.
    pub fn infer<'a>(names: impl IntoIterator<Item = &'a str> + Clone) -> Option<Arch> {
        let has = |n: &str| names.clone().into_iter().any(|x| x == n);
        let has_prefix = |p: &str| names.clone().into_iter().any(|x| x.starts_with(p));
        let layout = if has("conv1a.weight") {
            Layout::MagicLeap
        } else if has("backbone.0.0.conv.weight") {
            Layout::Rpautrat
        } else {
            return None;
        };
        let descriptor = match layout {
            Layout::MagicLeap => has_prefix("convD"),
            Layout::Rpautrat => has_prefix("descriptor."),
        };
        let logits_bn = layout == Layout::Rpautrat && has_prefix("detector.1.bn.");
        Some(Arch { layout, descriptor, logits_bn })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magicleap_names_and_count() {
        let t = Arch::superpoint(Layout::MagicLeap).tensors();
        assert_eq!(t.len(), 24);
        assert_eq!(t[0].name, "conv1a.weight");
        assert_eq!(t[0].shape, vec![64, 1, 3, 3]);
        assert_eq!(t[19].name, "convPb.bias");
        assert_eq!(t[19].shape, vec![65]);
        assert_eq!(t[23].name, "convDb.bias");
        assert_eq!(Arch::magicpoint(Layout::MagicLeap).tensors().len(), 20);
    }

    #[test]
    fn rpautrat_names_and_count() {
        let a = Arch::superpoint(Layout::Rpautrat);
        let t = a.tensors();
        // 12 layers × (2 conv + 4 bn + counter)
        assert_eq!(t.len(), 12 * 7);
        let names: Vec<&str> = t.iter().map(|s| s.name.as_str()).collect();
        for n in [
            "backbone.0.0.conv.weight",
            "backbone.2.1.bn.running_var",
            "backbone.3.1.conv.bias",
            "detector.1.bn.running_mean",
            "descriptor.1.bn.running_var",
            "descriptor.0.conv.weight",
        ] {
            assert!(names.contains(&n), "{n}");
        }
        let l = a.layers();
        assert!(l[1].pool_after && l[3].pool_after && l[5].pool_after && !l[7].pool_after);
        assert_eq!(Arch::infer(names.iter().copied()), Some(a));
        let no_bn = Arch { logits_bn: false, ..a };
        let t2 = no_bn.tensors();
        assert!(!t2.iter().any(|s| s.name.starts_with("detector.1.bn")));
        assert_eq!(Arch::infer(t2.iter().map(|s| s.name.as_str())), Some(no_bn));
        let mp = Arch::magicpoint(Layout::MagicLeap);
        assert_eq!(Arch::infer(mp.tensors().iter().map(|s| s.name.as_str())), Some(mp));
    }
}
