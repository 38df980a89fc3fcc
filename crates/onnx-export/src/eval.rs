//! A reference evaluator of the operators the exported graph uses, written from the ONNX operator
//! definitions (not from the network's own code), for the tests: it runs a decoded `ModelProto`
//! node by node on libtorch tensors. Only the attribute values the exporter writes are supported;
//! anything else panics, so a changed graph cannot pass unnoticed.

use crate::proto::{self, ModelProto, NodeProto, TensorProto};
use std::collections::HashMap;
use superpoint_net::tch::{Kind, Tensor};

fn initializer(t: &TensorProto) -> Tensor {
    let raw = t.raw_data.as_deref().expect("initializers carry raw_data");
    let dims = t.dims.clone();
    match t.data_type {
        Some(proto::FLOAT) => {
            let v: Vec<f32> =
                raw.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
            Tensor::from_slice(&v).reshape(dims)
        }
        Some(proto::INT64) => {
            let v: Vec<i64> =
                raw.chunks_exact(8).map(|b| i64::from_le_bytes(b.try_into().unwrap())).collect();
            Tensor::from_slice(&v).reshape(dims)
        }
        other => panic!("initializer {:?}: data type {other:?}", t.name),
    }
}

fn attr<'a>(node: &'a NodeProto, name: &str) -> Option<&'a proto::AttributeProto> {
    node.attribute.iter().find(|a| a.name.as_deref() == Some(name))
}

fn ints(node: &NodeProto, name: &str) -> Vec<i64> {
    attr(node, name).map(|a| a.ints.clone()).unwrap_or_else(|| panic!("{:?} has no {name}", node.name))
}

fn int(node: &NodeProto, name: &str) -> i64 {
    attr(node, name).and_then(|a| a.i).unwrap_or_else(|| panic!("{:?} has no {name}", node.name))
}

fn int64_values(t: &Tensor) -> Vec<i64> {
    Vec::try_from(t.view([-1])).unwrap()
}

/// `DepthToSpace` as the operator's definition writes it, both modes:
/// DCR: reshape `[N, b, b, C/b², H, W]`, transpose `[0, 3, 4, 1, 5, 2]`;
/// CRD: reshape `[N, C/b², b, b, H, W]`, transpose `[0, 1, 4, 2, 5, 3]`; then `[N, C/b², H·b, W·b]`.
pub fn depth_to_space(x: &Tensor, b: i64, mode: &str) -> Tensor {
    let (n, c, h, w) = x.size4().unwrap();
    let c2 = c / (b * b);
    let t = match mode {
        "DCR" => x.reshape([n, b, b, c2, h, w]).permute([0, 3, 4, 1, 5, 2]),
        "CRD" => x.reshape([n, c2, b, b, h, w]).permute([0, 1, 4, 2, 5, 3]),
        m => panic!("DepthToSpace mode {m}"),
    };
    t.reshape([n, c2, h * b, w * b])
}

/// Run the graph of `model` on `inputs`; returns every value by name (inputs, initializers and
/// node outputs).
pub fn run(model: &ModelProto, inputs: Vec<(&str, Tensor)>) -> HashMap<String, Tensor> {
    let g = model.graph.as_ref().expect("a graph");
    let mut v: HashMap<String, Tensor> = HashMap::new();
    for t in &g.initializer {
        v.insert(t.name.clone().unwrap(), initializer(t));
    }
    for (name, t) in inputs {
        v.insert(name.to_string(), t);
    }
    for node in &g.node {
        let x = |i: usize| &v[&node.input[i]];
        let op = node.op_type.as_deref().unwrap();
        let y = match op {
            "Conv" => {
                let (k, p) = (ints(node, "kernel_shape"), ints(node, "pads"));
                assert_eq!(x(1).size()[2..], k[..], "{:?}: kernel_shape", node.name);
                assert!(p[0] == p[2] && p[1] == p[3], "asymmetric pads");
                assert_eq!(int(node, "group"), 1);
                let (s, d) = (ints(node, "strides"), ints(node, "dilations"));
                x(0).conv2d(x(1), Some(x(2)), s, [p[0], p[1]], d, 1)
            }
            "Relu" => x(0).relu(),
            "BatchNormalization" => {
                let eps = f64::from(attr(node, "epsilon").and_then(|a| a.f).unwrap());
                let col = |t: &Tensor| t.view([1, -1, 1, 1]);
                (x(0) - col(x(3))) / (col(x(4)) + eps).sqrt() * col(x(1)) + col(x(2))
            }
            "MaxPool" => {
                assert!(attr(node, "pads").is_none() && attr(node, "ceil_mode").is_none());
                x(0).max_pool2d(ints(node, "kernel_shape"), ints(node, "strides"), [0, 0], [1, 1], false)
            }
            "Softmax" => x(0).softmax(int(node, "axis"), Kind::Float),
            "Slice" => {
                let [s, e, a] = [1, 2, 3].map(|i| int64_values(x(i)));
                assert!(s.len() == 1 && e.len() == 1 && a.len() == 1 && node.input.len() == 4);
                x(0).narrow(a[0], s[0], e[0] - s[0])
            }
            "DepthToSpace" => {
                let mode =
                    attr(node, "mode").and_then(|a| a.s.clone()).map(|s| String::from_utf8(s).unwrap());
                depth_to_space(x(0), int(node, "blocksize"), mode.as_deref().unwrap_or("DCR"))
            }
            "Squeeze" => {
                let axes = int64_values(x(1));
                assert_eq!(axes.len(), 1);
                assert_eq!(x(0).size()[axes[0] as usize], 1, "Squeeze of a dimension that is not 1");
                x(0).squeeze_dim(axes[0])
            }
            "ReduceL2" => {
                let keep = int(node, "keepdims") == 1;
                x(0).square().sum_dim_intlist(ints(node, "axes").as_slice(), keep, Kind::Float).sqrt()
            }
            "Max" => x(0).maximum(x(1)),
            "Div" => x(0) / x(1),
            other => panic!("operator {other} is not evaluated here"),
        };
        assert_eq!(node.output.len(), 1);
        v.insert(node.output[0].clone(), y);
    }
    v
}
