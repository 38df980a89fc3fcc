use super::*;
use crate::eval::{depth_to_space, run};
use superpoint_net::dense::logits_to_prob;
use superpoint_net::InferenceNet;

/// Deterministic values in `[0, 1)` (libtorch's generator is shared by tests running in parallel).
fn hashed(n: usize, salt: u64) -> Vec<f32> {
    (0..n as u64)
        .map(|i| {
            let mut z = (i ^ salt.rotate_left(17))
                .wrapping_add(0x9e37_79b9_7f4a_7c15)
                .wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 31)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 29)) >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect()
}

fn salt(name: &str) -> u64 {
    name.bytes().fold(1469598103934665603u64, |h, b| (h ^ u64::from(b)).wrapping_mul(1099511628211))
}

/// Every variable of `net` set to deterministic values with real batch-norm statistics: scales of
/// both signs, shifted means, variances away from 1, so that a graph that dropped or misordered a
/// batch-norm could not match.
fn fill(net: &SuperPointNet) {
    superpoint_net::tch::no_grad(|| {
        for (name, var) in net.vs.variables() {
            let size = var.size();
            let n: i64 = size.iter().product();
            let u = Tensor::from_slice(&hashed(n as usize, salt(&name))).reshape(size.as_slice());
            let v = if name.ends_with("conv.weight") || (name.ends_with(".weight") && size.len() == 4) {
                let fan_in: i64 = size[1..].iter().product();
                (u * 2.0 - 1.0) * (6.0 / fan_in as f64).sqrt()
            } else if name.ends_with("bn.weight") {
                // a fifth of the scales negative
                let sign = u.lt(0.2).to_kind(Kind::Float) * -2.0 + 1.0;
                (u * 0.8 + 0.6) * sign
            } else if name.ends_with("running_var") {
                u * 1.5 + 0.4
            } else if name.ends_with("running_mean") {
                (u - 0.5) * 0.6
            } else {
                (u - 0.5) * 0.2
            };
            var.shallow_clone().copy_(&v);
        }
    });
}

fn image(n: i64, h: i64, w: i64, salt: u64) -> Tensor {
    Tensor::from_slice(&hashed((n * h * w) as usize, salt)).view([n, 1, h, w])
}

fn max_diff(a: &Tensor, b: &Tensor) -> f64 {
    assert_eq!(a.size(), b.size());
    (a - b).abs().max().double_value(&[])
}

fn archs() -> [Arch; 5] {
    [
        Arch::superpoint(Layout::MagicLeap),
        Arch::superpoint(Layout::Rpautrat),
        Arch { logits_bn: false, ..Arch::superpoint(Layout::Rpautrat) },
        Arch::magicpoint(Layout::MagicLeap),
        Arch::magicpoint(Layout::Rpautrat),
    ]
}

/// The decoded graph, run by the reference evaluator, computes what the project's folded network
/// computes (`InferenceNet`), in every layout, at a fixed and a dynamic size.
#[test]
fn the_graph_computes_the_project_forward_in_every_layout() {
    for arch in archs() {
        let net = SuperPointNet::new(arch, Device::Cpu);
        fill(&net);
        let x = image(2, 24, 40, 5);
        let expect = InferenceNet::new(&net, true).forward(&x);
        assert!(expect.prob.std(false).double_value(&[]) > 1e-4, "{arch:?}: the test needs a varied map");
        for shape in [InputShape::Dynamic, InputShape::Fixed { batch: 2, width: 40, height: 24 }] {
            let m = export(&net, shape).unwrap();
            let decoded = ModelProto::decode(m.bytes.as_slice()).unwrap();
            let out = run(&decoded, vec![(INPUT, x.shallow_clone())]);
            let d = max_diff(&out[PROB], &expect.prob);
            assert!(d <= 1e-5, "{arch:?} {shape:?}: prob differs by {d}");
            match &expect.desc {
                Some(desc) => {
                    let d = max_diff(&out[DESC], desc);
                    assert!(d <= 1e-5, "{arch:?} {shape:?}: desc differs by {d}");
                }
                None => assert!(!out.contains_key(DESC)),
            }
        }
    }
}

/// Decoding the bytes gives back the model; the weights are the network's, bit for bit, under
/// their state_dict names; one node per layer operation.
#[test]
fn decoding_returns_the_model_and_the_weights_bit_for_bit() {
    for arch in archs() {
        let net = SuperPointNet::new(arch, Device::Cpu);
        fill(&net);
        let shape = InputShape::Fixed { batch: 1, width: 64, height: 48 };
        let model = model_proto(&net, shape).unwrap();
        let bytes = export(&net, shape).unwrap().bytes;
        assert_eq!(model.encode_to_vec(), bytes);
        let back = ModelProto::decode(bytes.as_slice()).unwrap();
        assert_eq!(back, model);
        assert_eq!(back.ir_version, Some(IR_VERSION));
        assert_eq!(back.opset_import[0].version, Some(OPSET));
        let g = back.graph.unwrap();
        let vars = net.vs.variables();
        let mut named = 0;
        for t in &g.initializer {
            let name = t.name.as_deref().unwrap();
            let Some(v) = vars.get(name) else { continue };
            named += 1;
            let want: Vec<f32> = Vec::try_from(v.contiguous().view([-1])).unwrap();
            let want: Vec<u8> = want.iter().flat_map(|f| f.to_le_bytes()).collect();
            assert_eq!(t.raw_data.as_deref(), Some(want.as_slice()), "{name}");
            assert_eq!(t.dims, v.size(), "{name}");
        }
        let required = arch.tensors().into_iter().filter(|t| !t.optional).count();
        assert_eq!(named, required, "{arch:?}: every weight once");
        let count = |op: &str| g.node.iter().filter(|n| n.op_type.as_deref() == Some(op)).count();
        let layers = arch.layers();
        assert_eq!(count("Conv"), layers.len());
        assert_eq!(count("Relu"), layers.iter().filter(|l| l.relu).count());
        assert_eq!(count("BatchNormalization"), layers.iter().filter(|l| l.bn).count());
        assert_eq!(count("MaxPool"), 3);
        assert_eq!(count("DepthToSpace"), 1);
        assert_eq!(count("ReduceL2"), usize::from(arch.descriptor));
        let outputs: Vec<&str> = g.output.iter().map(|o| o.name.as_deref().unwrap()).collect();
        assert_eq!(outputs, if arch.descriptor { vec![PROB, DESC] } else { vec![PROB] });
    }
}

/// The probability-map tail on a hand-built input: a huge logit on class `c` of cell `(i, j)`
/// gives probability ≈ 1 at pixel `(8j + c % 8, 8i + c / 8)` and nowhere else; the dustbin gives
/// nothing.
#[test]
fn depth_to_space_puts_class_c_at_dy_8_plus_dx() {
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
    let logits = Tensor::from_slice(&l).view([1, 65, hc, wc]);
    let mut g = Graph { vars: HashMap::new(), nodes: Vec::new(), initializers: Vec::new() };
    g.probability_map("logits");
    let model = ModelProto {
        graph: Some(GraphProto { node: g.nodes, initializer: g.initializers, ..Default::default() }),
        ..Default::default()
    };
    let model = ModelProto::decode(model.encode_to_vec().as_slice()).unwrap();
    let p = run(&model, vec![("logits", logits.shallow_clone())])[PROB].shallow_clone();
    assert_eq!(p.size(), vec![1, 16, 24]);
    let v: Vec<f32> = Vec::try_from(p.view([-1])).unwrap();
    for y in 0..16 {
        for x in 0..24 {
            let got = v[(y * 24 + x) as usize];
            let want = expect.contains(&(y, x));
            assert!(if want { got > 0.99 } else { got < 1e-6 }, "({x}, {y}) = {got}");
        }
    }
    assert!(p.allclose(&logits_to_prob(&logits), 1e-6, 1e-7, false));
    // the two modes agree for one output channel and differ for two: the agreement is not vacuous
    let one = Tensor::from_slice(&hashed(64 * 6, 9)).view([1, 64, 2, 3]);
    assert!(depth_to_space(&one, 8, "CRD").equal(&depth_to_space(&one, 8, "DCR")));
    let two = Tensor::from_slice(&hashed(128 * 6, 9)).view([1, 128, 2, 3]);
    assert!(!depth_to_space(&two, 8, "CRD").equal(&depth_to_space(&two, 8, "DCR")));
}

/// The wire format of a few messages, written out by hand from `onnx.proto`'s field numbers and
/// protobuf's encoding (key = field << 3 | wire type): a zero attribute value is written, repeated
/// integers are unpacked, a symbolic dimension is field 2.
#[test]
fn wire_format_follows_onnx_proto() {
    let a = int("a", 0);
    assert_eq!(a.encode_to_vec(), [0x0a, 1, b'a', 0x18, 0, 0xa0, 0x01, 2]);
    let t = TensorProto {
        dims: vec![3, 4],
        data_type: Some(proto::FLOAT),
        name: Some("t".into()),
        raw_data: Some(vec![1, 2]),
    };
    assert_eq!(t.encode_to_vec(), [0x08, 3, 0x08, 4, 0x10, 1, 0x42, 1, b't', 0x4a, 2, 1, 2]);
    let d = Dimension { value: Some(DimensionValue::DimParam("N".into())) };
    assert_eq!(d.encode_to_vec(), [0x12, 1, b'N']);
    let d = Dimension { value: Some(DimensionValue::DimValue(0)) };
    assert_eq!(d.encode_to_vec(), [0x08, 0]);
    let m = ModelProto {
        ir_version: Some(8),
        opset_import: vec![OperatorSetIdProto { domain: Some(String::new()), version: Some(17) }],
        ..Default::default()
    };
    assert_eq!(m.encode_to_vec(), [0x08, 8, 0x42, 4, 0x0a, 0, 0x10, 17]);
    let k = ints("k", &[2, 2]);
    assert_eq!(k.encode_to_vec(), [0x0a, 1, b'k', 0x40, 2, 0x40, 2, 0xa0, 0x01, 7]);
    // a field this crate does not declare (ValueInfoProto.metadata_props, 4) is skipped on decoding
    let mut bytes = value_info("x", &[Dim::Fixed(1)], "").encode_to_vec();
    bytes.extend([0x22, 2, 0x0a, 0]);
    assert_eq!(ValueInfoProto::decode(bytes.as_slice()).unwrap().name.as_deref(), Some("x"));
}

#[test]
fn signatures_and_declared_shapes() {
    let net = SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu);
    let fixed = export(&net, InputShape::Fixed { batch: 1, width: 40, height: 24 }).unwrap();
    assert_eq!(fixed.signature(), "image [1, 1, 24, 40] → prob [1, 24, 40], desc [1, 256, 3, 5]");
    assert_eq!(fixed.network(), "SuperPoint (rpautrat layout)");
    let dynamic = export(&net, InputShape::Dynamic).unwrap();
    assert_eq!(dynamic.signature(), "image [N, 1, H, W] → prob [N, H, W], desc [N, 256, Hc, Wc]");
    let g = ModelProto::decode(dynamic.bytes.as_slice()).unwrap().graph.unwrap();
    let dims = |v: &ValueInfoProto| -> Vec<DimensionValue> {
        let t = v.r#type.as_ref().unwrap().tensor_type.as_ref().unwrap();
        t.shape.as_ref().unwrap().dim.iter().map(|d| d.value.clone().unwrap()).collect()
    };
    let p = |s: &str| DimensionValue::DimParam(s.into());
    assert_eq!(dims(&g.input[0]), [p("N"), DimensionValue::DimValue(1), p("H"), p("W")]);
    assert_eq!(dims(&g.output[1]), [p("N"), DimensionValue::DimValue(256), p("Hc"), p("Wc")]);
    let mp = SuperPointNet::new(Arch::magicpoint(Layout::MagicLeap), Device::Cpu);
    let mp = export(&mp, InputShape::Fixed { batch: 3, width: 16, height: 8 }).unwrap();
    assert_eq!(mp.signature(), "image [3, 1, 8, 16] → prob [3, 8, 16]");
    assert_eq!(mp.network(), "MagicPoint (magicleap layout)");
}

#[test]
fn sizes_that_are_not_multiples_of_8_are_refused_naming_the_value() {
    let bad = |batch, width, height| {
        format!("{:#}", InputShape::Fixed { batch, width, height }.validate().unwrap_err())
    };
    let e = bad(1, 641, 480);
    assert!(e.contains("641x480") && e.contains("width 641") && e.contains("640x480"), "{e}");
    let e = bad(1, 640, 4);
    assert!(e.contains("height 4") && e.contains("640x8"), "{e}");
    assert!(bad(0, 640, 480).contains("batch of 0"));
    InputShape::Fixed { batch: 4, width: 8, height: 16 }.validate().unwrap();
    InputShape::Dynamic.validate().unwrap();
    let net = SuperPointNet::new(Arch::magicpoint(Layout::Rpautrat), Device::Cpu);
    assert!(export(&net, InputShape::Fixed { batch: 1, width: 12, height: 16 }).is_err());
}

/// A safetensors file by hand: `(name, shape)` of float32 zeros.
fn safetensors_file(path: &Path, tensors: &[(&str, &[usize])]) {
    let mut header = Vec::new();
    let mut offset = 0;
    for (name, shape) in tensors {
        let n = 4 * shape.iter().product::<usize>();
        let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
        header.push(format!(
            "\"{name}\":{{\"dtype\":\"F32\",\"shape\":[{}],\"data_offsets\":[{offset},{}]}}",
            dims.join(","),
            offset + n
        ));
        offset += n;
    }
    let header = format!("{{{}}}", header.join(","));
    let mut bytes = (header.len() as u64).to_le_bytes().to_vec();
    bytes.extend(header.as_bytes());
    bytes.extend(vec![0u8; offset]);
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn bad_weights_are_refused_naming_the_file_and_the_problem() {
    let d = tempfile::tempdir().unwrap();
    let shape = InputShape::Fixed { batch: 1, width: 64, height: 48 };
    let err = |p: &Path, shape| format!("{:#}", export_weights(p, LayoutChoice::Auto, shape).unwrap_err());
    let missing = d.path().join("missing.safetensors");
    let e = err(&missing, shape);
    assert!(e.contains("missing.safetensors") && e.contains("reading weights"), "{e}");
    // the size is checked before the file is read
    let e = err(&missing, InputShape::Fixed { batch: 1, width: 63, height: 48 });
    assert!(e.contains("width 63") && !e.contains("missing.safetensors"), "{e}");
    let pickle = d.path().join("superpoint_v1.pth");
    std::fs::write(&pickle, b"PK\x03\x04rest-of-a-torch-zip").unwrap();
    let e = err(&pickle, shape);
    assert!(e.contains("superpoint_v1.pth") && e.contains("pickle"), "{e}");
    let names = d.path().join("other.safetensors");
    safetensors_file(&names, &[("encoder.weight", &[4, 1, 3, 3])]);
    let e = err(&names, shape);
    assert!(e.contains("other.safetensors") && e.contains("conv1a.weight"), "{e}");
    let partial = d.path().join("partial.safetensors");
    safetensors_file(&partial, &[("conv1a.weight", &[64, 1, 3, 3]), ("conv1a.bias", &[64])]);
    let e = err(&partial, shape);
    assert!(e.contains("partial.safetensors") && e.contains("missing") && e.contains("convPb.weight"), "{e}");
    // a good file exports, and its architecture comes from the names
    let good = d.path().join("mp.safetensors");
    SuperPointNet::new(Arch::magicpoint(Layout::Rpautrat), Device::Cpu).save(&good).unwrap();
    let m = export_weights(&good, LayoutChoice::Auto, shape).unwrap();
    assert_eq!(m.arch, Arch::magicpoint(Layout::Rpautrat));
}
