//! SuperPoint / MagicPoint weights as an ONNX graph (opset [`OPSET`]), encoded here from the
//! network's layer list (`superpoint_net::arch`) — no Python and no tracing.
//!
//! The graph (names are the graph's value names):
//!
//! - input [`INPUT`] `image`: `[N, 1, H, W]` float32, the grey image in `[0, 1]` (8-bit grey ÷ 255,
//!   as `fsp detect` feeds the network), `H` and `W` multiples of 8;
//! - output [`PROB`] `prob`: `[N, H, W]`, each pixel's keypoint probability before NMS — softmax over
//!   the 65 classes of its 8×8 cell, the dustbin dropped, depth-to-space with class `c = dy·8 + dx`
//!   at pixel `(8·j + dx, 8·i + dy)` of cell `(i, j)` (`superpoint_net::dense::logits_to_prob`);
//! - output [`DESC`] `desc` (SuperPoint only, not MagicPoint): `[N, 256, H/8, W/8]`, the dense
//!   descriptors L2-normalised over the channels, `raw / max(‖raw‖₂, 1e-12)`.
//!
//! Every convolution, ReLU, batch-norm (rpautrat's conv → ReLU → BatchNorm(ε = 1e-3) blocks, as
//! `BatchNormalization` nodes with the file's running statistics: nothing is folded or rounded) and
//! 2×2 max-pool of the layout is one node; the weights are the file's tensors under their
//! state_dict names, float32. The fixed-size graph ([`InputShape::Fixed`]) has every dimension
//! fixed; the dynamic one ([`InputShape::Dynamic`]) has symbols `N`, `H`, `W` and `Hc`, `Wc`
//! (= `H/8`, `W/8`) for the output grid.

pub mod proto;

#[cfg(test)]
mod eval;

use anyhow::{ensure, Context, Result};
use prost::Message;
use proto::{
    attribute_type, AttributeProto, Dimension, DimensionValue, GraphProto, ModelProto, NodeProto,
    OperatorSetIdProto, StringStringEntryProto, TensorProto, TensorShapeProto, TensorType, TypeProto,
    ValueInfoProto,
};
use std::collections::HashMap;
use std::path::Path;
use superpoint_net::arch::{Arch, LayerSpec, Layout, Part, CELL, DESC_DIM};
use superpoint_net::model::BN_EPS;
use superpoint_net::tch::{Device, Kind, Tensor};
use superpoint_net::{LayoutChoice, SuperPointNet};

/// The ONNX operator set the graph is written for (every operator used is unchanged from 13 to 17).
pub const OPSET: i64 = 17;
/// The IR version that introduced opset 17.
pub const IR_VERSION: i64 = 8;
/// Name of the graph's input.
pub const INPUT: &str = "image";
/// Name of the probability map output.
pub const PROB: &str = "prob";
/// Name of the descriptor output (SuperPoint only).
pub const DESC: &str = "desc";
/// The descriptor norm's floor, as `torch.nn.functional.normalize` and `superpoint_net::dense::l2_normalize`.
pub const NORM_EPS: f32 = 1e-12;

/// The input size a graph takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputShape {
    /// `[batch, 1, height, width]`: every dimension of the graph fixed. Sides in pixels, multiples of 8.
    Fixed { batch: u32, width: u32, height: u32 },
    /// `[N, 1, H, W]` with symbolic `N`, `H`, `W` (the caller keeps `H`, `W` multiples of 8).
    Dynamic,
}

impl InputShape {
    /// A fixed size must have sides that are positive multiples of 8 (the encoder downsamples by 8)
    /// and a batch of at least 1; the error names the value.
    pub fn validate(&self) -> Result<()> {
        let InputShape::Fixed { batch, width, height } = *self else { return Ok(()) };
        ensure!(batch >= 1, "a batch of 0 images: expected at least 1");
        for (side, v) in [("width", width), ("height", height)] {
            let c = CELL as u32;
            ensure!(
                v >= c && v % c == 0,
                "input size {width}x{height}: the {side} {v} is not a positive multiple of 8 px \
                 (the network downsamples by 8; the nearest are {}x{})",
                round_to_cell(width),
                round_to_cell(height)
            );
        }
        Ok(())
    }

    /// `[N, 1, H, W]`, `[N, H, W]`, `[N, 256, Hc, Wc]`.
    fn dims(&self) -> [Vec<Dim>; 3] {
        use Dim::{Fixed, Symbol};
        let (n, h, w, hc, wc) = match *self {
            InputShape::Fixed { batch, width, height } => {
                let (h, w) = (i64::from(height), i64::from(width));
                (Fixed(batch.into()), Fixed(h), Fixed(w), Fixed(h / CELL), Fixed(w / CELL))
            }
            InputShape::Dynamic => (Symbol("N"), Symbol("H"), Symbol("W"), Symbol("Hc"), Symbol("Wc")),
        };
        [
            vec![n.clone(), Fixed(1), h.clone(), w.clone()],
            vec![n.clone(), h, w],
            vec![n, Fixed(DESC_DIM), hc, wc],
        ]
    }
}

/// The nearest positive multiple of 8.
fn round_to_cell(v: u32) -> u32 {
    let c = CELL as u32;
    (((v + c / 2) / c) * c).max(c)
}

/// One dimension of a value's shape.
#[derive(Clone, Debug, PartialEq)]
enum Dim {
    Fixed(i64),
    Symbol(&'static str),
}

impl std::fmt::Display for Dim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Dim::Fixed(v) => write!(f, "{v}"),
            Dim::Symbol(s) => f.write_str(s),
        }
    }
}

fn shape_text(dims: &[Dim]) -> String {
    format!("[{}]", dims.iter().map(Dim::to_string).collect::<Vec<_>>().join(", "))
}

/// An exported graph.
#[derive(Clone, Debug)]
pub struct OnnxModel {
    /// The architecture the weights hold.
    pub arch: Arch,
    pub shape: InputShape,
    /// The encoded `ModelProto`: what an `.onnx` file holds.
    pub bytes: Vec<u8>,
}

impl OnnxModel {
    /// The inputs and outputs in one line, e.g. `image [1, 1, 480, 640] → prob [1, 480, 640], desc
    /// [1, 256, 60, 80]`.
    pub fn signature(&self) -> String {
        let [input, prob, desc] = self.shape.dims();
        let mut s = format!("{INPUT} {} → {PROB} {}", shape_text(&input), shape_text(&prob));
        if self.arch.descriptor {
            s += &format!(", {DESC} {}", shape_text(&desc));
        }
        s
    }

    /// The network in words: `SuperPoint (rpautrat layout)` or `MagicPoint (magicleap layout)`.
    pub fn network(&self) -> String {
        describe(&self.arch)
    }
}

fn describe(arch: &Arch) -> String {
    let name = if arch.descriptor { "SuperPoint" } else { "MagicPoint" };
    let layout = match arch.layout {
        Layout::MagicLeap => "magicleap",
        Layout::Rpautrat => "rpautrat",
    };
    format!("{name} ({layout} layout)")
}

/// Read a weights file (safetensors, either layout: `superpoint_net::weights`, every name and shape
/// checked, pickles refused) and export it. The shape is checked before the file is read.
pub fn export_weights(path: &Path, layout: LayoutChoice, shape: InputShape) -> Result<OnnxModel> {
    shape.validate()?;
    let net = SuperPointNet::load(path, layout, Device::Cpu)?;
    export(&net, shape).with_context(|| format!("exporting {} to ONNX", path.display()))
}

/// Export a network's current weights (batch-norm with its running statistics, as in eval mode).
pub fn export(net: &SuperPointNet, shape: InputShape) -> Result<OnnxModel> {
    let bytes = model_proto(net, shape)?.encode_to_vec();
    Ok(OnnxModel { arch: net.arch, shape, bytes })
}

/// The `ModelProto` of a network (what [`export`] encodes).
pub fn model_proto(net: &SuperPointNet, shape: InputShape) -> Result<ModelProto> {
    shape.validate()?;
    let arch = net.arch;
    let mut g = Graph { vars: net.vs.variables(), nodes: Vec::new(), initializers: Vec::new() };
    let layers = arch.layers();
    let part = |p: Part| layers.iter().filter(move |l| l.part == p);
    let mut x = INPUT.to_string();
    for l in part(Part::Encoder) {
        x = g.block(l, arch.layout, &x)?;
    }
    let features = x;
    let mut logits = features.clone();
    for l in part(Part::Detector) {
        logits = g.block(l, arch.layout, &logits)?;
    }
    g.probability_map(&logits);
    let [input_dims, prob_dims, desc_dims] = shape.dims();
    let mut outputs = vec![value_info(
        PROB,
        &prob_dims,
        "keypoint probability per pixel before NMS: softmax over the 65 classes of each 8x8 cell, \
         dustbin dropped, class c = dy*8 + dx at pixel (8j + dx, 8i + dy) of cell (i, j)",
    )];
    if arch.descriptor {
        let mut raw = features;
        for l in part(Part::Descriptor) {
            raw = g.block(l, arch.layout, &raw)?;
        }
        g.normalise(&raw);
        outputs.push(value_info(
            DESC,
            &desc_dims,
            "dense descriptors on the 1/8 grid, L2-normalised over the 256 channels; cell (i, j) \
             is centred on pixel (8j + 3.5, 8i + 3.5)",
        ));
    }
    let graph = GraphProto {
        node: g.nodes,
        name: Some(if arch.descriptor { "superpoint" } else { "magicpoint" }.into()),
        initializer: g.initializers,
        doc_string: Some(format!(
            "{} from safetensors weights, inference (batch-norm running statistics)",
            describe(&arch)
        )),
        input: vec![value_info(
            INPUT,
            &input_dims,
            "grey image in [0, 1] (8-bit grey / 255); H and W multiples of 8",
        )],
        output: outputs,
    };
    let layout = match arch.layout {
        Layout::MagicLeap => "magicleap",
        Layout::Rpautrat => "rpautrat",
    };
    let meta = |k: &str, v: &str| StringStringEntryProto { key: Some(k.into()), value: Some(v.into()) };
    Ok(ModelProto {
        ir_version: Some(IR_VERSION),
        producer_name: Some("fisheye-superpoint".into()),
        producer_version: Some(env!("CARGO_PKG_VERSION").into()),
        domain: None,
        model_version: Some(1),
        doc_string: Some(format!(
            "{}: image [N,1,H,W] in [0,1] -> prob [N,H,W]{}",
            describe(&arch),
            if arch.descriptor { ", desc [N,256,H/8,W/8] (L2-normalised)" } else { "" }
        )),
        graph: Some(graph),
        opset_import: vec![OperatorSetIdProto { domain: Some(String::new()), version: Some(OPSET) }],
        metadata_props: vec![
            meta("layout", layout),
            meta("descriptor", if arch.descriptor { "true" } else { "false" }),
            meta("cell", &CELL.to_string()),
        ],
    })
}

fn value_info(name: &str, dims: &[Dim], doc: &str) -> ValueInfoProto {
    let dim = dims
        .iter()
        .map(|d| Dimension {
            value: Some(match d {
                Dim::Fixed(v) => DimensionValue::DimValue(*v),
                Dim::Symbol(s) => DimensionValue::DimParam((*s).into()),
            }),
        })
        .collect();
    ValueInfoProto {
        name: Some(name.into()),
        r#type: Some(TypeProto {
            tensor_type: Some(TensorType {
                elem_type: Some(proto::FLOAT),
                shape: Some(TensorShapeProto { dim }),
            }),
        }),
        doc_string: Some(doc.into()),
    }
}

fn attr(name: &str) -> AttributeProto {
    AttributeProto { name: Some(name.into()), ..Default::default() }
}

fn ints(name: &str, v: &[i64]) -> AttributeProto {
    AttributeProto { ints: v.to_vec(), r#type: Some(attribute_type::INTS), ..attr(name) }
}

fn int(name: &str, v: i64) -> AttributeProto {
    AttributeProto { i: Some(v), r#type: Some(attribute_type::INT), ..attr(name) }
}

fn float(name: &str, v: f32) -> AttributeProto {
    AttributeProto { f: Some(v), r#type: Some(attribute_type::FLOAT), ..attr(name) }
}

fn string(name: &str, v: &str) -> AttributeProto {
    AttributeProto { s: Some(v.as_bytes().to_vec()), r#type: Some(attribute_type::STRING), ..attr(name) }
}

/// The graph under construction: nodes in execution order and the constants they read.
struct Graph {
    /// The network's variables by state_dict name.
    vars: HashMap<String, Tensor>,
    nodes: Vec<NodeProto>,
    initializers: Vec<TensorProto>,
}

impl Graph {
    /// Append one node; returns its output's name.
    fn op(
        &mut self,
        op: &str,
        name: &str,
        inputs: &[&str],
        output: &str,
        attribute: Vec<AttributeProto>,
    ) -> String {
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.into()],
            name: Some(name.into()),
            op_type: Some(op.into()),
            attribute,
            domain: None,
        });
        output.into()
    }

    fn constant(&mut self, name: &str, dims: &[i64], data_type: i32, raw: Vec<u8>) {
        self.initializers.push(TensorProto {
            dims: dims.to_vec(),
            data_type: Some(data_type),
            name: Some(name.into()),
            raw_data: Some(raw),
        });
    }

    fn int64s(&mut self, name: &str, values: &[i64]) {
        let raw = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.constant(name, &[values.len() as i64], proto::INT64, raw);
    }

    /// The network's variable `name` as a float32 initializer of the same name.
    fn weight(&mut self, name: &str) -> Result<()> {
        let t = self.vars.get(name).with_context(|| format!("the network has no tensor {name}"))?;
        let t = t.detach().to_device(Device::Cpu).to_kind(Kind::Float).contiguous();
        let values: Vec<f32> =
            Vec::try_from(t.view([-1])).with_context(|| format!("reading tensor {name}"))?;
        let raw = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.constant(name, &t.size(), proto::FLOAT, raw);
        Ok(())
    }

    /// One block `conv → [ReLU] → [BatchNorm] → [2×2 max-pool]` reading `x`; returns its output.
    fn block(&mut self, l: &LayerSpec, layout: Layout, x: &str) -> Result<String> {
        let conv = l.conv_prefix(layout);
        let (w, b) = (format!("{conv}.weight"), format!("{conv}.bias"));
        self.weight(&w)?;
        self.weight(&b)?;
        let p = l.k / 2;
        let conv_attrs = vec![
            ints("kernel_shape", &[l.k, l.k]),
            ints("pads", &[p, p, p, p]),
            ints("strides", &[1, 1]),
            ints("dilations", &[1, 1]),
            int("group", 1),
        ];
        let name = |what: &str| format!("{}/{what}", l.prefix);
        let out = |what: &str| format!("{}.{what}", l.prefix);
        let mut y = self.op("Conv", &name("conv"), &[x, &w, &b], &out("conv"), conv_attrs);
        if l.relu {
            y = self.op("Relu", &name("relu"), &[&y], &out("relu"), vec![]);
        }
        if l.bn {
            let bn = l.bn_prefix();
            let params: Vec<String> = ["weight", "bias", "running_mean", "running_var"]
                .iter()
                .map(|s| format!("{bn}.{s}"))
                .collect();
            for p in &params {
                self.weight(p)?;
            }
            let inputs = [y.as_str(), &params[0], &params[1], &params[2], &params[3]];
            y = self.op(
                "BatchNormalization",
                &name("bn"),
                &inputs,
                &out("bn"),
                vec![float("epsilon", BN_EPS as f32)],
            );
        }
        if l.pool_after {
            let attrs = vec![ints("kernel_shape", &[2, 2]), ints("strides", &[2, 2])];
            y = self.op("MaxPool", &name("pool"), &[&y], &out("pool"), attrs);
        }
        Ok(y)
    }

    /// `[N, 65, Hc, Wc]` logits → [`PROB`] `[N, 8·Hc, 8·Wc]`: softmax over the classes, the dustbin
    /// dropped, depth-to-space. With one output channel DepthToSpace's two modes agree (`CRD` is
    /// PyTorch's `pixel_shuffle`): channel `c = dy·8 + dx` goes to offset `(dx, dy)` in its cell.
    fn probability_map(&mut self, logits: &str) {
        let s = self.op("Softmax", "detector/softmax", &[logits], "detector.softmax", vec![int("axis", 1)]);
        let cells = CELL * CELL;
        self.int64s("detector.keep.starts", &[0]);
        self.int64s("detector.keep.ends", &[cells]);
        self.int64s("detector.keep.axes", &[1]);
        let kept = self.op(
            "Slice",
            "detector/drop_dustbin",
            &[&s, "detector.keep.starts", "detector.keep.ends", "detector.keep.axes"],
            "detector.cells",
            vec![],
        );
        let attrs = vec![int("blocksize", CELL), string("mode", "CRD")];
        let map = self.op("DepthToSpace", "detector/depth_to_space", &[&kept], "detector.map", attrs);
        self.int64s("detector.squeeze.axes", &[1]);
        self.op("Squeeze", "detector/squeeze", &[&map, "detector.squeeze.axes"], PROB, vec![]);
    }

    /// Raw descriptors → [`DESC`]: `raw / max(‖raw‖₂ over channels, NORM_EPS)`.
    fn normalise(&mut self, raw: &str) {
        let attrs = vec![ints("axes", &[1]), int("keepdims", 1)];
        let norm = self.op("ReduceL2", "descriptor/norm", &[raw], "descriptor.norm", attrs);
        self.constant("descriptor.norm_eps", &[], proto::FLOAT, NORM_EPS.to_le_bytes().to_vec());
        let floor = self.op(
            "Max",
            "descriptor/norm_floor",
            &[&norm, "descriptor.norm_eps"],
            "descriptor.norm_floor",
            vec![],
        );
        self.op("Div", "descriptor/normalise", &[raw, &floor], DESC, vec![]);
    }
}

#[cfg(test)]
mod tests;
