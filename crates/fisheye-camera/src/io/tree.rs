//! One document tree for every camera file, whatever its syntax: JSON (serde_json) and YAML
//! (yaml-rust2) both become a [`Node`], and every reader takes its fields through [`At`], whose
//! errors name the field by its path (`value0.intrinsics[0].camera_type`) and say what was expected.
//!
//! - JSON is parsed straight into the tree, so a key given twice in one object is refused (serde_json's
//!   own `Value` would keep the last one silently).
//! - YAML: OpenCV's FileStorage header `%YAML:1.0` is not YAML 1.2; it is blanked (the line numbers of
//!   parse errors stay right). Tags such as `!!opencv-matrix` are accepted and ignored: an OpenCV matrix
//!   is recognised by its fields (`rows`, `cols`, `data`). Duplicate keys are refused by the parser.
//! - Both: a UTF-8 byte-order mark is dropped before parsing.

use anyhow::{anyhow, bail, Context, Result};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;
use std::ops::RangeInclusive;
use std::path::Path;

/// A parsed document: scalars, lists and maps (keys in file order).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Node {
    Null,
    Bool(bool),
    /// Any number, as f64 (NaN and ±∞ included: YAML's `.nan`, `.inf`).
    Number(f64),
    Str(String),
    Seq(Vec<Node>),
    Map(Vec<(String, Node)>),
}

impl Node {
    /// "a string `abc`", "a list", …: what a value is, for error messages.
    pub(crate) fn describe(&self) -> String {
        match self {
            Node::Null => "null".into(),
            Node::Bool(b) => format!("`{b}`"),
            Node::Number(x) => format!("the number {x}"),
            Node::Str(s) => format!("the string `{s}`"),
            Node::Seq(s) => format!("a list of {}", s.len()),
            Node::Map(_) => "a map".into(),
        }
    }

    fn get(&self, key: &str) -> Option<&Node> {
        match self {
            Node::Map(m) => m.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// The keys of a map (empty for anything else).
    pub(crate) fn keys(&self) -> Vec<&str> {
        match self {
            Node::Map(m) => m.iter().map(|(k, _)| k.as_str()).collect(),
            _ => Vec::new(),
        }
    }

    pub(crate) fn has(&self, key: &str) -> bool {
        self.get(key).is_some()
    }

    /// The tree of a serde_json value (which cannot hold duplicate keys any more).
    pub(crate) fn from_json_value(v: &serde_json::Value) -> Node {
        use serde_json::Value;
        match v {
            Value::Null => Node::Null,
            Value::Bool(b) => Node::Bool(*b),
            Value::Number(n) => Node::Number(n.as_f64().unwrap_or(f64::NAN)),
            Value::String(s) => Node::Str(s.clone()),
            Value::Array(a) => Node::Seq(a.iter().map(Node::from_json_value).collect()),
            Value::Object(o) => {
                Node::Map(o.iter().map(|(k, v)| (k.clone(), Node::from_json_value(v))).collect())
            }
        }
    }

    fn from_yaml(y: &yaml_rust2::Yaml) -> Node {
        use yaml_rust2::Yaml;
        match y {
            Yaml::Real(_) => {
                y.as_f64().map_or_else(|| Node::Str(y.as_str().unwrap_or("").into()), Node::Number)
            }
            Yaml::Integer(i) => Node::Number(*i as f64),
            Yaml::String(s) => Node::Str(s.clone()),
            Yaml::Boolean(b) => Node::Bool(*b),
            Yaml::Array(a) => Node::Seq(a.iter().map(Node::from_yaml).collect()),
            Yaml::Hash(h) => Node::Map(h.iter().map(|(k, v)| (yaml_key(k), Node::from_yaml(v))).collect()),
            Yaml::Alias(_) | Yaml::Null | Yaml::BadValue => Node::Null,
        }
    }
}

fn yaml_key(k: &yaml_rust2::Yaml) -> String {
    use yaml_rust2::Yaml;
    match k {
        Yaml::String(s) | Yaml::Real(s) => s.clone(),
        Yaml::Integer(i) => i.to_string(),
        Yaml::Boolean(b) => b.to_string(),
        _ => format!("{k:?}"),
    }
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Node, D::Error> {
        d.deserialize_any(NodeVisitor)
    }
}

struct NodeVisitor;

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> std::result::Result<Node, E> {
        Ok(Node::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> std::result::Result<Node, E> {
        Ok(Node::Number(v as f64))
    }
    fn visit_u64<E>(self, v: u64) -> std::result::Result<Node, E> {
        Ok(Node::Number(v as f64))
    }
    fn visit_f64<E>(self, v: f64) -> std::result::Result<Node, E> {
        Ok(Node::Number(v))
    }
    fn visit_str<E>(self, v: &str) -> std::result::Result<Node, E> {
        Ok(Node::Str(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> std::result::Result<Node, E> {
        Ok(Node::Str(v))
    }
    fn visit_unit<E>(self) -> std::result::Result<Node, E> {
        Ok(Node::Null)
    }
    fn visit_none<E>(self) -> std::result::Result<Node, E> {
        Ok(Node::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Node, A::Error> {
        let mut v = Vec::new();
        while let Some(x) = seq.next_element()? {
            v.push(x);
        }
        Ok(Node::Seq(v))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Node, A::Error> {
        let mut m: Vec<(String, Node)> = Vec::new();
        while let Some(k) = map.next_key::<String>()? {
            if m.iter().any(|(key, _)| *key == k) {
                return Err(de::Error::custom(format!("key `{k}` appears twice in one object")));
            }
            let v = map.next_value()?;
            m.push((k, v));
        }
        Ok(Node::Map(m))
    }
}

/// The text of a camera file: UTF-8, without a byte-order mark. Errors name the file.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        anyhow!(
            "{}: not UTF-8 text (invalid byte at offset {})",
            path.display(),
            e.utf8_error().valid_up_to()
        )
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// Parse JSON text into a tree; duplicate keys are refused. The error gives line and column, and
/// says so when the offending token is a NaN or an infinity (which JSON cannot write).
pub(crate) fn parse_json(text: &str) -> Result<Node> {
    let mut de = serde_json::Deserializer::from_str(text);
    let node = Node::deserialize(&mut de).and_then(|n| de.end().map(|_| n));
    node.map_err(|e| {
        let at =
            text.lines().nth(e.line().saturating_sub(1)).and_then(|l| l.get(e.column().saturating_sub(1)..));
        let hint = match at {
            Some(rest)
                if ["NaN", "-NaN", "Infinity", "-Infinity", "nan", "inf", "-inf"]
                    .iter()
                    .any(|t| rest.starts_with(t)) =>
            {
                " (JSON has no NaN or infinity: every number must be finite)"
            }
            _ => "",
        };
        anyhow!("malformed JSON: {e}{hint}")
    })
}

/// Parse YAML text (its first document) into a tree. A first line `%YAML:1.0` (OpenCV's
/// FileStorage header, not valid YAML 1.2) is blanked first.
pub(crate) fn parse_yaml(text: &str) -> Result<Node> {
    let body: std::borrow::Cow<str> = if text.starts_with("%YAML") {
        let rest = text.find('\n').map_or("", |i| &text[i..]);
        format!("#{rest}").into()
    } else {
        text.into()
    };
    let docs = yaml_rust2::YamlLoader::load_from_str(&body).map_err(|e| anyhow!("malformed YAML: {e}"))?;
    let doc = docs.first().ok_or_else(|| anyhow!("the YAML file holds no document"))?;
    Ok(Node::from_yaml(doc))
}

/// A node with the path it was reached by (`value0.intrinsics[0].camera_type`), for errors that name
/// the field.
#[derive(Clone)]
pub(crate) struct At<'a> {
    pub node: &'a Node,
    pub path: String,
}

impl<'a> At<'a> {
    pub fn root(node: &'a Node) -> At<'a> {
        At { node, path: String::new() }
    }

    fn child_path(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// `field `path`` for messages.
    pub fn name(&self) -> String {
        if self.path.is_empty() {
            "the document".into()
        } else {
            format!("field `{}`", self.path)
        }
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    /// The map's entry `key`; an error naming the path when it is missing or this is not a map.
    pub fn get(&self, key: &str) -> Result<At<'a>> {
        let path = self.child_path(key);
        match self.node {
            Node::Map(_) => match self.node.get(key) {
                Some(n) => Ok(At { node: n, path }),
                None => bail!("field `{path}`: missing"),
            },
            other => bail!("field `{path}`: {} should be a map, found {}", self.name(), other.describe()),
        }
    }

    /// The entry `key` when present (an error when this is not a map).
    pub fn opt(&self, key: &str) -> Result<Option<At<'a>>> {
        match self.node {
            Node::Map(_) => Ok(self.node.get(key).map(|n| At { node: n, path: self.child_path(key) })),
            other => bail!("{}: expected a map, found {}", self.name(), other.describe()),
        }
    }

    /// The first of `keys` that is present, or an error naming them all.
    pub fn first_of(&self, keys: &[&str]) -> Result<At<'a>> {
        for k in keys {
            if let Some(a) = self.opt(k)? {
                return Ok(a);
            }
        }
        let names: Vec<String> = keys.iter().map(|k| format!("`{}`", self.child_path(k))).collect();
        bail!("missing: none of the fields {} is present", names.join(", "))
    }

    /// The list's elements with their paths.
    pub fn items(&self) -> Result<Vec<At<'a>>> {
        match self.node {
            Node::Seq(s) => Ok(s
                .iter()
                .enumerate()
                .map(|(i, n)| At { node: n, path: format!("{}[{i}]", self.path) })
                .collect()),
            other => bail!("{}: expected a list, found {}", self.name(), other.describe()),
        }
    }

    /// Element `i` of a list.
    pub fn index(&self, i: usize) -> Result<At<'a>> {
        let items = self.items()?;
        let n = items.len();
        items.into_iter().nth(i).ok_or_else(|| anyhow!("{}: has {n} entries, no entry {i}", self.name()))
    }

    /// The number of entries of a map; `None` for anything else.
    pub fn entries_len(&self) -> Option<usize> {
        match self.node {
            Node::Map(m) => Some(m.len()),
            _ => None,
        }
    }

    pub fn str(&self) -> Result<&'a str> {
        match self.node {
            Node::Str(s) => Ok(s),
            other => bail!("{}: expected a string, found {}", self.name(), other.describe()),
        }
    }

    /// A finite number. YAML's spellings of NaN and infinity (`.nan`, `.Inf`, OpenCV's `.Nan`) are
    /// reported as not finite rather than as strings.
    pub fn number(&self) -> Result<f64> {
        let x = match self.node {
            Node::Number(x) => *x,
            Node::Str(s) if is_non_finite_spelling(s) => bail!("{}: `{s}` is not finite", self.name()),
            other => bail!("{}: expected a number, found {}", self.name(), other.describe()),
        };
        if !x.is_finite() {
            bail!("{}: {x} is not finite", self.name());
        }
        Ok(x)
    }

    /// A whole, positive number of pixels (`1280.0` is accepted, `1280.5` is not).
    pub fn dimension(&self) -> Result<u32> {
        let x = self.number()?;
        if !(x >= 1.0 && x <= u32::MAX as f64 && x.fract() == 0.0) {
            bail!("{}: {x} is not a positive whole number of pixels", self.name());
        }
        Ok(x as u32)
    }

    /// A list of finite numbers, of a length in `len`.
    pub fn numbers(&self, len: RangeInclusive<usize>) -> Result<Vec<f64>> {
        let items = self.items().map_err(|_| {
            anyhow!("{}: expected a list of numbers, found {}", self.name(), self.node.describe())
        })?;
        if !len.contains(&items.len()) {
            let want = if len.start() == len.end() {
                format!("{}", len.start())
            } else {
                format!("{}..={}", len.start(), len.end())
            };
            bail!("{}: expected {want} numbers, found {}", self.name(), items.len());
        }
        items.iter().map(|a| a.number()).collect()
    }

    /// Exactly `N` finite numbers.
    pub fn array<const N: usize>(&self) -> Result<[f64; N]> {
        let v = self.numbers(N..=N)?;
        Ok(std::array::from_fn(|i| v[i]))
    }

    /// `[width, height]`.
    pub fn size(&self) -> Result<[u32; 2]> {
        let items = self.items()?;
        if items.len() != 2 {
            bail!("{}: expected [width, height], found {} entries", self.name(), items.len());
        }
        Ok([items[0].dimension()?, items[1].dimension()?])
    }

    /// A matrix: an OpenCV matrix (`{rows, cols, dt, data}`, in YAML with the `!!opencv-matrix` tag,
    /// in JSON with `"type_id": "opencv-matrix"`), a list of rows, or a flat list (one row).
    /// Returns `(rows, cols, row-major data)`.
    pub fn matrix(&self) -> Result<(usize, usize, Vec<f64>)> {
        match self.node {
            Node::Map(_) => {
                if let Some(t) = self.opt("type_id")? {
                    let t = t.str()?;
                    if t != "opencv-matrix" {
                        bail!("{}: `type_id` is `{t}`, expected `opencv-matrix`", self.name());
                    }
                }
                let dim = |k: &str| -> Result<usize> {
                    let a = self.get(k)?;
                    let x = a.number()?;
                    if !((1.0..=1e6).contains(&x) && x.fract() == 0.0) {
                        bail!("{}: {x} is not a positive whole number", a.name());
                    }
                    Ok(x as usize)
                };
                let (rows, cols) = (dim("rows")?, dim("cols")?);
                let data = self
                    .get("data")?
                    .numbers(rows * cols..=rows * cols)
                    .map_err(|e| anyhow!("{e} ({}: a {rows}×{cols} matrix)", self.name()))?;
                Ok((rows, cols, data))
            }
            Node::Seq(s) if s.iter().all(|n| matches!(n, Node::Seq(_))) && !s.is_empty() => {
                let rows = self.items()?;
                let cols = rows[0].items()?.len();
                let mut data = Vec::with_capacity(rows.len() * cols);
                for r in &rows {
                    data.extend(r.numbers(cols..=cols)?);
                }
                Ok((rows.len(), cols, data))
            }
            Node::Seq(s) => Ok((1, s.len(), self.numbers(0..=usize::MAX)?)),
            other => bail!("{}: expected a matrix, found {}", self.name(), other.describe()),
        }
    }
}

/// NaN and infinity as YAML writers spell them when the YAML parser keeps them as strings.
fn is_non_finite_spelling(s: &str) -> bool {
    let t = s.trim_start_matches(['+', '-']).trim_start_matches('.').to_ascii_lowercase();
    matches!(t.as_str(), "nan" | "inf" | "infinity")
}

/// A number as YAML text that reads back to the same f64 in YAML 1.1 and 1.2 parsers alike (PyYAML
/// needs a `.` in the mantissa and a signed exponent): `302.45`, `1.0e-07` style.
pub(crate) fn yaml_number(v: f64) -> String {
    let s = format!("{v:?}");
    match s.split_once('e') {
        Some((m, e)) => {
            let m = if m.contains('.') { m.to_string() } else { format!("{m}.0") };
            let e = if e.starts_with('-') { e.to_string() } else { format!("+{e}") };
            format!("{m}e{e}")
        }
        None => s,
    }
}

/// `[a, b, c]` with [`yaml_number`]s.
pub(crate) fn yaml_list(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| yaml_number(*x)).collect::<Vec<_>>().join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_numbers_read_back_exactly() {
        for v in [0.0, -1.0, 302.453_059_832_293, 1e-7, -2.5e-300, 1.5e16, 8.412_312_660_570_232e-3, f64::MAX]
        {
            let s = yaml_number(v);
            assert!(s.contains('.'), "{s}");
            let back = parse_yaml(&format!("x: {s}\n")).unwrap();
            assert_eq!(back, Node::Map(vec![("x".into(), Node::Number(v))]), "{s}");
        }
    }

    #[test]
    fn json_duplicates_and_nan_are_named() {
        let e = parse_json("{\"a\": 1,\n \"a\": 2}").unwrap_err().to_string();
        assert!(e.contains("`a` appears twice") && e.contains("line 2"), "{e}");
        let e = parse_json("{\"a\": NaN}").unwrap_err().to_string();
        assert!(e.contains("no NaN"), "{e}");
    }

    #[test]
    fn opencv_header_and_matrices() {
        let t = "%YAML:1.0\n---\nK: !!opencv-matrix\n   rows: 2\n   cols: 1\n   dt: d\n   data: [ 1., .5 ]\nn: .Nan\n";
        let doc = parse_yaml(t).unwrap();
        let root = At::root(&doc);
        assert_eq!(root.get("K").unwrap().matrix().unwrap(), (2, 1, vec![1.0, 0.5]));
        let e = root.get("n").unwrap().number().unwrap_err().to_string();
        assert!(e.contains("`n`") && e.contains("not finite"), "{e}");
        let e = parse_yaml("a: 1\na: 2\n").unwrap_err().to_string();
        assert!(e.contains("duplicated key"), "{e}");
    }
}
