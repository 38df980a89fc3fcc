//! Inference network: batch-norm folded into the convolutions, channels-last memory, no autograd.
//!
//! rpautrat's blocks are conv → ReLU → BN, so BN sits *after* the non-linearity. With
//! `a = γ/√(σ²+ε)`, `t = β − μ·a` the block output is `a·relu(z) + t`. Folding, exactly:
//! - `a > 0`: `a·relu(z) = relu(a·z)`, so the scale goes into this convolution's weights and bias;
//!   channels with `a ≤ 0` keep their scale as a remainder `r`.
//! - The remainder `r·u + t` passes through the 2×2 max-pool when `r ≥ 0` (`max(r·u + t) = r·max(u) + t`)
//!   and folds into every consumer convolution: `W' = W·r` over input channels and
//!   `b' = b + Σ W·t`. With zero padding the outside ring contributes `0`, not `t`, so a
//!   size-dependent correction is added to the output's outer `padding` rows and columns only.
//! - Layers without ReLU (the 1×1 head outputs) fold BN directly: `W' = a·W`, `b' = a·b + t`.
//! - If a remainder has a negative scale before a max-pool, it stays an explicit affine step.
//!
//! Results equal the unfolded network to float rounding (tested ≤ 1e-5).
//!
//! In bf16 ([`Precision::Bf16`]) the folding is done in fp32 and the folded weights are then
//! rounded to bf16 once; activations are bf16 from the first convolution's output to the heads,
//! whose outputs are cast back to fp32 before the softmax and the descriptor normalisation. The
//! first convolution and the detector's logits convolution compute in fp32
//! ([`Precision::for_layer`]).

use crate::arch::{Arch, LayerSpec, Part};
use crate::dense::{l2_normalize, logits_to_prob, to_channels_last as channels_last};
use crate::model::{SuperPointNet, BN_EPS};
use crate::precision::Precision;
use std::cell::RefCell;
use std::collections::HashMap;
use tch::{Device, Kind, Tensor};

/// Dense outputs of one forward pass.
#[derive(Debug)]
pub struct Dense {
    /// Keypoint probability `[N, H, W]` (softmax, dustbin dropped, depth-to-space), before NMS.
    pub prob: Tensor,
    /// L2-normalised descriptors `[N, 256, H/8, W/8]` (channels-last memory); `None` for MagicPoint.
    pub desc: Option<Tensor>,
}

#[derive(Debug)]
struct FoldedConv {
    spec: LayerSpec,
    w: Tensor,
    b: Tensor,
    /// `[O, 1, k, k]` = Σ_i W[o, i]·t_i of a shift folded in from the previous layer (for the border fix).
    /// Kept in fp32 whatever the precision (the border correction is computed from it once per size).
    shift_kernel: Option<Tensor>,
    /// Explicit `(scale, shift)` `[1, C, 1, 1]` after ReLU, for batch-norms that could not be folded.
    post: Option<(Tensor, Tensor)>,
}

/// The folded network. Not `Sync` (libtorch tensors); wrap in a `Mutex` to share.
#[derive(Debug)]
pub struct InferenceNet {
    pub arch: Arch,
    device: Device,
    precision: Precision,
    layers: Vec<FoldedConv>,
    /// The two 3×3 head convolutions (detector, descriptor) read the same features: one
    /// 128 → 512 convolution does both (outputs `[0, 256)` detector, `[256, 512)` descriptor).
    fused_heads: Option<FoldedConv>,
    /// `(layer, h, w)` → border correction `[1, O, h, w]` (zero inside the padding ring).
    border: RefCell<HashMap<(usize, i64, i64), Tensor>>,
}

/// `t` in `p`'s compute kind, consuming `t` (so a converted original is freed at once).
fn cast_owned(p: Precision, t: Tensor) -> Tensor {
    if t.kind() == p.kind() {
        t
    } else {
        t.to_kind(p.kind())
    }
}

fn col(t: &Tensor) -> Tensor {
    t.view([1, -1, 1, 1])
}

/// Indices of the layers reading layer `i`'s output.
fn consumers(specs: &[LayerSpec], i: usize) -> Vec<usize> {
    let part = specs[i].part;
    let next_same = (i + 1 < specs.len() && specs[i + 1].part == part).then_some(i + 1);
    match (part, next_same) {
        (_, Some(j)) => vec![j],
        (Part::Encoder, None) => [Part::Detector, Part::Descriptor]
            .iter()
            .filter_map(|p| specs.iter().position(|s| s.part == *p))
            .collect(),
        _ => vec![],
    }
}

/// Key of the fused head convolution in the border-correction cache.
const FUSED: usize = usize::MAX;

/// First layer of a part.
fn first(layers: &[FoldedConv], part: Part) -> Option<usize> {
    layers.iter().position(|l| l.spec.part == part)
}

/// Concatenate the detector's and descriptor's first convolutions along the output channels.
fn fuse_heads(layers: &[FoldedConv]) -> Option<FoldedConv> {
    let (a, b) = (&layers[first(layers, Part::Detector)?], &layers[first(layers, Part::Descriptor)?]);
    if a.post.is_some() || b.post.is_some() || a.spec.k != b.spec.k || a.spec.relu != b.spec.relu {
        return None;
    }
    let kernel = |l: &FoldedConv| {
        l.shift_kernel
            .as_ref()
            .map(Tensor::shallow_clone)
            .unwrap_or_else(|| l.w.sum_dim_intlist([1i64].as_slice(), true, Kind::Float).zeros_like())
    };
    let shift_kernel = (a.shift_kernel.is_some() || b.shift_kernel.is_some())
        .then(|| Tensor::cat(&[kernel(a), kernel(b)], 0));
    Some(FoldedConv {
        spec: LayerSpec { cout: a.spec.cout + b.spec.cout, ..a.spec.clone() },
        w: Tensor::cat(&[&a.w, &b.w], 0),
        b: Tensor::cat(&[&a.b, &b.b], 0),
        shift_kernel,
        post: None,
    })
}

impl InferenceNet {
    /// Fold a network's current weights (batch-norm in eval mode), in the network's precision.
    /// `fold = false` keeps every batch-norm as an explicit affine step (the reference for tests).
    pub fn new(net: &SuperPointNet, fold: bool) -> InferenceNet {
        tch::no_grad(|| Self::build(net, fold)).with_precision(net.precision())
    }

    /// Compute in `p`: the folded weights are rounded to bf16 (from fp32: call this on a network
    /// built in fp32 to round only once), or widened back to fp32.
    pub fn with_precision(mut self, p: Precision) -> InferenceNet {
        tch::no_grad(|| {
            for l in self.layers.iter_mut().chain(self.fused_heads.iter_mut()) {
                let p = p.for_layer(&l.spec);
                l.w = p.cast(&l.w);
                l.b = p.cast(&l.b);
                l.post = l.post.as_ref().map(|(s, t)| (p.cast(s), p.cast(t)));
            }
        });
        self.precision = p;
        self.border.borrow_mut().clear();
        self
    }

    /// The precision this network computes in.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    fn build(net: &SuperPointNet, fold: bool) -> InferenceNet {
        let specs: Vec<LayerSpec> = net.blocks.iter().map(|b| b.spec.clone()).collect();
        let mut layers: Vec<FoldedConv> = net
            .blocks
            .iter()
            .map(|b| FoldedConv {
                spec: b.spec.clone(),
                w: b.conv.ws.detach().copy(),
                b: b.conv.bs.as_ref().expect("conv bias").detach().copy(),
                shift_kernel: None,
                post: None,
            })
            .collect();
        for (i, block) in net.blocks.iter().enumerate() {
            let Some(bn) = &block.bn else { continue };
            let a = bn.ws.as_ref().expect("bn weight") / (&bn.running_var + BN_EPS).sqrt();
            let t = bn.bs.as_ref().expect("bn bias") - &bn.running_mean * &a;
            let l = &mut layers[i];
            if !fold {
                l.post = Some((col(&a), col(&t)));
                continue;
            }
            if !l.spec.relu {
                l.w = &l.w * a.view([-1, 1, 1, 1]);
                l.b = &l.b * &a + &t;
                l.shift_kernel = l.shift_kernel.as_ref().map(|k| k * a.view([-1, 1, 1, 1]));
                continue;
            }
            let pos = a.gt(0.0);
            let f = a.where_self(&pos, &a.ones_like());
            let r = a.ones_like().where_self(&pos, &a);
            l.w = &l.w * f.view([-1, 1, 1, 1]);
            l.b = &l.b * &f;
            l.shift_kernel = l.shift_kernel.as_ref().map(|k| k * f.view([-1, 1, 1, 1]));
            let r_negative = r.lt(0.0).any().int64_value(&[]) != 0;
            if l.spec.pool_after && r_negative {
                l.post = Some((col(&r), col(&t)));
                continue;
            }
            for c in consumers(&specs, i) {
                let lc = &mut layers[c];
                let k = (&lc.w * col(&t)).sum_dim_intlist([1i64].as_slice(), true, Kind::Float);
                lc.b = &lc.b + k.sum_dim_intlist([1i64, 2, 3].as_slice(), false, Kind::Float);
                lc.w = &lc.w * col(&r);
                if lc.spec.k > 1 {
                    lc.shift_kernel = Some(k);
                }
            }
        }
        let mut fused_heads = if fold { fuse_heads(&layers) } else { None };
        for l in layers.iter_mut().chain(fused_heads.iter_mut()) {
            l.w = channels_last(&l.w);
        }
        InferenceNet {
            arch: net.arch,
            device: net.device(),
            precision: Precision::Fp32,
            layers,
            fused_heads,
            border: RefCell::new(HashMap::new()),
        }
    }

    /// Load a weights file and fold it.
    pub fn load(
        path: &std::path::Path,
        choice: crate::LayoutChoice,
        device: Device,
    ) -> anyhow::Result<InferenceNet> {
        Ok(InferenceNet::new(&SuperPointNet::load(path, choice, device)?, true))
    }

    /// [`InferenceNet::load`] onto `compute`'s device, computing in its precision.
    pub fn load_for(
        path: &std::path::Path,
        choice: crate::LayoutChoice,
        compute: crate::Compute,
    ) -> anyhow::Result<InferenceNet> {
        Ok(Self::load(path, choice, compute.device)?.with_precision(compute.precision))
    }

    pub fn device(&self) -> Device {
        self.device
    }

    /// Add the zero-padding correction of layer `i` to the outer ring of `y` `[N, O, h, w]`.
    ///
    /// The correction at a pixel is `conv(ones, k) − Σk` there: zero inside, set by which of the
    /// kernel's taps fall outside on the ring. The ring of an `h × w` output is that of a
    /// `(2p+1) × w` one (`p` the padding): its rows `[0, p)` are the top rows, its rows
    /// `[p+1, 2p+1)` the bottom rows, and its middle row `p` holds the left and right columns of
    /// every row in between. Only that strip is computed and cached, not an `[O, h, w]` map.
    fn fix_border(&self, l: &FoldedConv, i: usize, y: &mut Tensor) {
        let Some(k) = &l.shift_kernel else { return };
        let p = l.spec.k / 2;
        let (_, _, h, w) = y.size4().unwrap();
        let whole = h <= 2 * p || w <= 2 * p;
        let mut cache = self.border.borrow_mut();
        let corr = cache.entry((i, h, w)).or_insert_with(|| {
            let ones = Tensor::ones([1, 1, if whole { h } else { 2 * p + 1 }, w], (Kind::Float, self.device));
            let c = ones.conv2d(k, None::<Tensor>, [1, 1], [p, p], [1, 1], 1)
                - k.sum_dim_intlist([1i64, 2, 3].as_slice(), false, Kind::Float).view([1, -1, 1, 1]);
            self.precision.for_layer(&l.spec).cast(&c)
        });
        if whole {
            *y += &*corr;
            return;
        }
        for (r0, c0) in [(0, 0), (h - p, p + 1)] {
            let mut v = y.narrow(2, r0, p);
            v += corr.narrow(2, c0, p);
        }
        for c0 in [0, w - p] {
            let mut v = y.narrow(2, p, h - 2 * p).narrow(3, c0, p);
            v += corr.narrow(2, p, 1).narrow(3, c0, p);
        }
    }

    fn layer(&self, i: usize, x: Tensor) -> Tensor {
        self.apply(&self.layers[i], i, x)
    }

    /// One folded convolution; `key` names it in the border-correction cache. Takes its input by
    /// value so that the input is freed as soon as the convolution has read it.
    fn apply(&self, l: &FoldedConv, key: usize, x: Tensor) -> Tensor {
        let x = cast_owned(self.precision.for_layer(&l.spec), x);
        let p = l.spec.k / 2;
        let mut y = x.conv2d(&l.w, Some(&l.b), [1, 1], [p, p], [1, 1], 1);
        drop(x);
        self.fix_border(l, key, &mut y);
        if l.spec.relu {
            y = y.relu_();
        }
        if let Some((s, t)) = &l.post {
            y = y * s + t;
        }
        if l.spec.pool_after {
            y = y.max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], false);
        }
        if l.spec.part == Part::Encoder {
            // every reader of an encoder layer computes in the network's precision: the fp32
            // output of the first convolution becomes bf16 here (its reader's own cast would then be
            // a no-op), so the two copies are never alive beside the next layer's output
            y = cast_owned(self.precision, y);
        }
        y
    }

    fn run(&self, part: Part, x: Tensor) -> Tensor {
        (0..self.layers.len()).filter(|&i| self.layers[i].spec.part == part).fold(x, |y, i| self.layer(i, y))
    }

    /// Raw outputs `(logits [N,65,Hc,Wc], descriptors before normalisation)` for `[N, 1, H, W]`
    /// images in `[0, 1]` with `H`, `W` multiples of 8; fp32 in every precision.
    pub fn forward_raw(&self, x: &Tensor) -> (Tensor, Option<Tensor>) {
        let fp32 = |t: Tensor| if t.kind() == Kind::Float { t } else { t.to_kind(Kind::Float) };
        let (logits, desc) = self.forward_compute(x);
        (fp32(logits), desc.map(fp32))
    }

    /// The head outputs in the compute precision.
    fn forward_compute(&self, x: &Tensor) -> (Tensor, Option<Tensor>) {
        tch::no_grad(|| {
            // each layer casts its input to its own precision (the first one reads the image in fp32)
            let x = channels_last(&x.to_device(self.device).to_kind(Kind::Float));
            let f = self.run(Part::Encoder, x);
            if let Some(h) = &self.fused_heads {
                let y = self.apply(h, FUSED, f);
                let (det, desc) =
                    (self.layers[first(&self.layers, Part::Detector).unwrap()].spec.cout, h.spec.cout);
                let logits =
                    self.layer(first(&self.layers, Part::Detector).unwrap() + 1, y.narrow(1, 0, det));
                let d = self
                    .layer(first(&self.layers, Part::Descriptor).unwrap() + 1, y.narrow(1, det, desc - det));
                return (logits, Some(d));
            }
            let logits = self.run(Part::Detector, f.shallow_clone());
            let desc = self.arch.descriptor.then(|| self.run(Part::Descriptor, f.shallow_clone()));
            (logits, desc)
        })
    }

    /// Probability map and normalised descriptors for `[N, 1, H, W]` images in `[0, 1]`, `H` and
    /// `W` multiples of 8.
    pub fn forward(&self, x: &Tensor) -> Dense {
        let (logits, desc) = self.forward_raw(x);
        tch::no_grad(|| Dense { prob: logits_to_prob(&logits), desc: desc.map(|d| l2_normalize(&d, 1)) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::Layout;

    /// Deterministic pseudo-random values in `[0, 1)` (tests run in parallel and share libtorch's
    /// generator, so it is not used here).
    fn hashed(n: i64, salt: u64) -> Tensor {
        let v: Vec<f32> = (0..n as u64)
            .map(|i| {
                ((i.wrapping_add(salt).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f32)
                    / (1u64 << 24) as f32
            })
            .collect();
        Tensor::from_slice(&v)
    }

    /// Fill every variable: He-uniform convolutions, random batch-norm statistics and affine
    /// parameters (with `negative`, some scales below zero).
    fn fill(net: &SuperPointNet, negative: bool) {
        tch::no_grad(|| {
            let mut vars: Vec<_> = net.vs.variables().into_iter().collect();
            vars.sort_by(|a, b| a.0.cmp(&b.0));
            for (salt, (name, mut v)) in vars.into_iter().enumerate() {
                let size = v.size();
                let r = hashed(v.numel() as i64, salt as u64 * 7919).view(size.as_slice());
                let new = if size.len() == 4 {
                    let bound = (6.0 / (size[1] * size[2] * size[3]) as f64).sqrt();
                    (r * 2.0 - 1.0) * bound
                } else if name.ends_with("bn.running_var") {
                    r + 0.5
                } else if name.ends_with("bn.running_mean") || name.ends_with("bn.bias") {
                    r - 0.5
                } else if name.ends_with("bn.weight") {
                    let lo = if negative { -0.8 } else { 0.5 };
                    r * (1.5 - lo) + lo
                } else {
                    (r - 0.5) * 0.2
                };
                v.copy_(&new);
            }
        });
    }

    fn max_diff(a: &Tensor, b: &Tensor) -> f64 {
        (a - b).abs().max().double_value(&[])
    }

    #[test]
    fn folded_equals_unfolded() {
        // 16×40: the 1/8 maps are 2×5, thinner than a 3×3 kernel's ring (the whole-map correction)
        for (negative, [n, h, w]) in [(false, [2, 40, 48]), (true, [2, 40, 48]), (false, [1, 16, 40])] {
            let net = SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu);
            fill(&net, negative);
            let x = hashed(n * h * w, 1).view([n, 1, h, w]);
            let folded = InferenceNet::new(&net, true).forward(&x);
            let plain = InferenceNet::new(&net, false).forward(&x);
            // the trainable module in eval mode is a third, independent implementation
            let reference = tch::no_grad(|| net.forward_t(&x, false));
            let ref_prob = logits_to_prob(&reference.logits);
            let ref_desc = l2_normalize(&reference.desc_raw.unwrap(), 1);
            for (name, d) in [
                ("prob folded", max_diff(&folded.prob, &ref_prob)),
                ("prob plain", max_diff(&plain.prob, &ref_prob)),
                ("desc folded", max_diff(folded.desc.as_ref().unwrap(), &ref_desc)),
                ("desc plain", max_diff(plain.desc.as_ref().unwrap(), &ref_desc)),
            ] {
                eprintln!("{name} (negative scales {negative}): max difference {d:.2e}");
                assert!(d <= 1e-5, "{name} (negative scales {negative}): {d}");
            }
            // the border ring is where a naive fold would go wrong: the test must see real shifts
            assert!(ref_prob.std(false).double_value(&[]) > 1e-4);
        }
    }

    /// The cached border correction is a strip of `2p + 1` rows, and adding it changes exactly what
    /// adding the whole-map correction `conv(ones, k) − Σk` (zero inside the ring) changes.
    #[test]
    fn border_correction_is_a_strip_equal_to_the_whole_map() {
        let net = SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu);
        fill(&net, false);
        let inf = InferenceNet::new(&net, true);
        let (h, w) = (37i64, 52i64);
        let mut checked = 0;
        for (i, l) in inf.layers.iter().enumerate() {
            let Some(k) = &l.shift_kernel else { continue };
            let p = l.spec.k / 2;
            let o = l.spec.cout;
            let y0 = hashed(o * h * w, i as u64).view([1, o, h, w]);
            let mut y = y0.copy();
            inf.fix_border(l, i, &mut y);
            let ones = Tensor::ones([1, 1, h, w], (Kind::Float, Device::Cpu));
            let full = ones.conv2d(k, None::<Tensor>, [1, 1], [p, p], [1, 1], 1)
                - k.sum_dim_intlist([1i64, 2, 3].as_slice(), false, Kind::Float).view([1, -1, 1, 1]);
            let inside = full.narrow(2, p, h - 2 * p).narrow(3, p, w - 2 * p);
            assert!(inside.abs().max().double_value(&[]) < 1e-5, "layer {i}: nonzero inside the ring");
            assert!(full.abs().max().double_value(&[]) > 1e-3, "layer {i}: the test needs real shifts");
            let d = max_diff(&y, &(&y0 + &full));
            assert!(d < 1e-5, "layer {i}: strip correction differs from the whole-map one by {d}");
            let cached = inf.border.borrow()[&(i, h, w)].size();
            assert_eq!(cached, vec![1, o, 2 * p + 1, w], "layer {i}");
            checked += 1;
        }
        assert!(checked >= 5, "only {checked} layers have a border correction");
    }

    #[test]
    fn outputs_shapes_and_ranges() {
        let net = SuperPointNet::new(Arch::superpoint(Layout::MagicLeap), Device::Cpu);
        let inf = InferenceNet::new(&net, true);
        let d = inf.forward(&Tensor::rand([1, 1, 32, 56], (Kind::Float, Device::Cpu)));
        assert_eq!(d.prob.size(), vec![1, 32, 56]);
        let (lo, hi) = (d.prob.min().double_value(&[]), d.prob.max().double_value(&[]));
        assert!((0.0..=1.0).contains(&lo) && hi <= 1.0 && hi > 0.0);
        // per cell, 64 probabilities + dustbin sum to 1 → the 64 sum to less than 1
        let cell = d.prob.view([1, 4, 8, 7, 8]).sum_dim_intlist([2i64, 4].as_slice(), false, Kind::Float);
        assert!(cell.max().double_value(&[]) < 1.0);
        let desc = d.desc.unwrap();
        assert_eq!(desc.size(), vec![1, 256, 4, 7]);
        let norms = desc.norm_scalaropt_dim(2, [1], false);
        assert!((norms - 1.0).abs().max().double_value(&[]) < 1e-5);
        let mp =
            InferenceNet::new(&SuperPointNet::new(Arch::magicpoint(Layout::Rpautrat), Device::Cpu), true);
        assert!(mp.forward(&Tensor::zeros([1, 1, 16, 16], (Kind::Float, Device::Cpu))).desc.is_none());
    }
}
