//! Minimal `.npz` (numpy `np.savez` / `np.savez_compressed`) reading and writing.
//!
//! Supported: `.npy` format versions 1–3, little-endian (or byte-order-free) `float32`, `float64`,
//! `uint8`, `int64`, `int32`, C order. Fortran order and big-endian arrays are rejected with a clear
//! error. Archive members are named `<name>.npy`; [`read_npz`] returns names without the suffix.

use anyhow::{anyhow, bail, Context, Result};
use std::io::{Read, Seek, Write};
use std::path::Path;

/// Element data of an [`NpyArray`], row-major (C order).
#[derive(Clone, Debug, PartialEq)]
pub enum NpyData {
    F32(Vec<f32>),
    F64(Vec<f64>),
    U8(Vec<u8>),
    I64(Vec<i64>),
    I32(Vec<i32>),
}

impl NpyData {
    pub fn len(&self) -> usize {
        match self {
            NpyData::F32(v) => v.len(),
            NpyData::F64(v) => v.len(),
            NpyData::U8(v) => v.len(),
            NpyData::I64(v) => v.len(),
            NpyData::I32(v) => v.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// numpy dtype string as written in the header.
    fn descr(&self) -> &'static str {
        match self {
            NpyData::F32(_) => "<f4",
            NpyData::F64(_) => "<f8",
            NpyData::U8(_) => "|u1",
            NpyData::I64(_) => "<i8",
            NpyData::I32(_) => "<i4",
        }
    }
    /// Human-readable dtype name, for error messages.
    pub fn dtype_name(&self) -> &'static str {
        match self {
            NpyData::F32(_) => "float32",
            NpyData::F64(_) => "float64",
            NpyData::U8(_) => "uint8",
            NpyData::I64(_) => "int64",
            NpyData::I32(_) => "int32",
        }
    }
    fn to_le_bytes(&self) -> Vec<u8> {
        match self {
            NpyData::F32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            NpyData::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            NpyData::U8(v) => v.clone(),
            NpyData::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            NpyData::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
}

/// An n-dimensional array: `shape` (empty for a scalar) and its elements in C order.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    pub shape: Vec<usize>,
    pub data: NpyData,
}

impl NpyArray {
    /// An array; fails when `shape` does not hold exactly `data.len()` elements.
    pub fn new(shape: Vec<usize>, data: NpyData) -> Result<Self> {
        let n: usize = shape.iter().product();
        if n != data.len() {
            bail!("shape {shape:?} holds {n} elements but {} were given", data.len());
        }
        Ok(NpyArray { shape, data })
    }
}

const MAGIC: &[u8] = b"\x93NUMPY";

/// Serialise one array as a version-1.0 `.npy` (header padded to a multiple of 64 bytes).
pub fn encode_npy(a: &NpyArray) -> Vec<u8> {
    let shape = match a.shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", a.shape[0]),
        _ => format!("({})", a.shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let mut header =
        format!("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", a.data.descr(), shape);
    let total = MAGIC.len() + 2 + 2 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + a.data.len() * 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(&a.data.to_le_bytes());
    out
}

/// Value text following `'key':` in a numpy header dict (up to the next top-level comma or `}`).
fn header_value<'a>(header: &'a str, key: &str) -> Result<&'a str> {
    let pat_single = format!("'{key}'");
    let pat_double = format!("\"{key}\"");
    let start = header
        .find(&pat_single)
        .map(|i| i + pat_single.len())
        .or_else(|| header.find(&pat_double).map(|i| i + pat_double.len()))
        .ok_or_else(|| anyhow!("header has no '{key}'"))?;
    let rest = header[start..].trim_start();
    let rest = rest.strip_prefix(':').ok_or_else(|| anyhow!("malformed header near '{key}'"))?.trim_start();
    let end = if rest.starts_with('(') { rest.find(')').map(|i| i + 1) } else { rest.find([',', '}']) }
        .ok_or_else(|| anyhow!("malformed header value of '{key}'"))?;
    Ok(rest[..end].trim())
}

/// Parse one `.npy` byte buffer.
pub fn decode_npy(bytes: &[u8]) -> Result<NpyArray> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        bail!("not an .npy array (bad magic)");
    }
    let major = bytes[6];
    let (hlen, hstart) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                bail!("truncated .npy header");
            }
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
        v => bail!("unsupported .npy format version {v}"),
    };
    let header = bytes
        .get(hstart..hstart + hlen)
        .ok_or_else(|| anyhow!("truncated .npy header ({hlen} bytes announced)"))?;
    let header = std::str::from_utf8(header).context("non-UTF-8 .npy header")?;
    let descr = header_value(header, "descr")?.trim_matches(|c| c == '\'' || c == '"');
    let fortran = header_value(header, "fortran_order")?;
    if fortran == "True" {
        bail!("Fortran-order arrays are not supported (save with np.ascontiguousarray)");
    }
    if fortran != "False" {
        bail!("malformed fortran_order value {fortran:?}");
    }
    let shape_txt = header_value(header, "shape")?;
    let inner = shape_txt
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or_else(|| anyhow!("malformed shape {shape_txt:?}"))?;
    let shape = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.trim_end_matches('L').parse::<usize>().map_err(|_| anyhow!("malformed shape {shape_txt:?}"))
        })
        .collect::<Result<Vec<usize>>>()?;
    let n =
        shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or_else(|| anyhow!("shape too large"))?;
    if let Some(kind) = descr.strip_prefix('>') {
        bail!("big-endian dtype {descr:?} is not supported (convert with .astype('<{kind}'))");
    }
    let kind = descr.trim_start_matches(['<', '|', '=']);
    let body = &bytes[hstart + hlen..];
    let elem = match kind {
        "f4" | "i4" => 4,
        "f8" | "i8" => 8,
        "u1" => 1,
        other => bail!("unsupported dtype {other:?} (float32, float64, uint8, int32, int64 are supported)"),
    };
    let need = n.checked_mul(elem).ok_or_else(|| anyhow!("shape too large"))?;
    if body.len() < need {
        bail!("truncated data: shape {shape:?} needs {need} bytes, {} present", body.len());
    }
    let body = &body[..need];
    let data = match kind {
        "f4" => {
            NpyData::F32(body.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "i4" => {
            NpyData::I32(body.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "f8" => {
            NpyData::F64(body.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "i8" => {
            NpyData::I64(body.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect())
        }
        _ => NpyData::U8(body.to_vec()),
    };
    Ok(NpyArray { shape, data })
}

/// Write `arrays` as an `.npz` archive at `path`, atomically (a failure leaves no partial file).
/// `compress = true` deflates the members like `np.savez_compressed`; otherwise they are stored
/// like `np.savez`.
pub fn write_npz(path: &Path, arrays: &[(&str, NpyArray)], compress: bool) -> Result<()> {
    let method = if compress { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
    let opts = zip::write::SimpleFileOptions::default().compression_method(method);
    atomic_file::write_with(path, |w| {
        write_zip(w, arrays, opts).with_context(|| format!("writing {}", path.display()))
    })
}

fn write_zip<W: Write + Seek>(
    w: W,
    arrays: &[(&str, NpyArray)],
    opts: zip::write::SimpleFileOptions,
) -> Result<()> {
    let mut zw = zip::ZipWriter::new(w);
    for (name, a) in arrays {
        let n: usize = a.shape.iter().product();
        if n != a.data.len() {
            bail!("array '{name}': shape {:?} does not match {} elements", a.shape, a.data.len());
        }
        zw.start_file(format!("{name}.npy"), opts)?;
        zw.write_all(&encode_npy(a))?;
    }
    zw.finish()?;
    Ok(())
}

/// Read every array of an `.npz` archive, in archive order, names without `.npy`.
/// Errors name the file and the member.
pub fn read_npz(path: &Path) -> Result<Vec<(String, NpyArray)>> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file))
        .with_context(|| format!("{}: not a readable .npz (zip) archive", path.display()))?;
    let mut out = Vec::with_capacity(zip.len());
    for i in 0..zip.len() {
        let mut member = zip.by_index(i).with_context(|| format!("{}: member #{i}", path.display()))?;
        let name = member.name().to_string();
        let mut bytes = Vec::with_capacity(member.size() as usize);
        member
            .read_to_end(&mut bytes)
            .with_context(|| format!("{}: reading array '{name}'", path.display()))?;
        let arr = decode_npy(&bytes).with_context(|| format!("{}: array '{name}'", path.display()))?;
        out.push((name.strip_suffix(".npy").unwrap_or(&name).to_string(), arr));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<(&'static str, NpyArray)> {
        vec![
            ("a", NpyArray::new(vec![2, 3], NpyData::F32(vec![1.0, -2.5, 3.0, 4.0, 5.0, f32::MAX])).unwrap()),
            ("b", NpyArray::new(vec![4], NpyData::F64(vec![0.1, 0.2, 1e300, -0.0])).unwrap()),
            ("c", NpyArray::new(vec![2, 2], NpyData::U8(vec![0, 1, 254, 255])).unwrap()),
            ("d", NpyArray::new(vec![], NpyData::I64(vec![-7])).unwrap()),
            ("e", NpyArray::new(vec![0, 5], NpyData::I32(vec![])).unwrap()),
        ]
    }

    #[test]
    fn round_trip_stored_and_deflated() {
        let dir = tempfile::tempdir().unwrap();
        for compress in [false, true] {
            let p = dir.path().join(format!("x{compress}.npz"));
            write_npz(&p, &sample(), compress).unwrap();
            let back = read_npz(&p).unwrap();
            let want: Vec<(String, NpyArray)> =
                sample().into_iter().map(|(n, a)| (n.to_string(), a)).collect();
            assert_eq!(back, want);
        }
    }

    #[test]
    fn header_is_64_aligned_and_parsable() {
        for (_, a) in sample() {
            let b = encode_npy(&a);
            let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
            assert_eq!((10 + hlen) % 64, 0);
            assert_eq!(b[10 + hlen - 1], b'\n');
            assert_eq!(decode_npy(&b).unwrap(), a);
        }
    }

    #[test]
    fn rejects_fortran_big_endian_and_truncation() {
        let a = NpyArray::new(vec![2], NpyData::F32(vec![1.0, 2.0])).unwrap();
        let good = encode_npy(&a);
        let find = |pat: &[u8]| good.windows(pat.len()).position(|w| w == pat).unwrap();
        let mut fortran = good.clone();
        let pos = find(b"False");
        fortran[pos..pos + 5].copy_from_slice(b"True ");
        let e = decode_npy(&fortran).unwrap_err().to_string();
        assert!(e.contains("Fortran"), "{e}");
        let mut big = good.clone();
        big[find(b"<f4")] = b'>';
        let e = decode_npy(&big).unwrap_err().to_string();
        assert!(e.contains("big-endian"), "{e}");
        let e = decode_npy(&good[..good.len() - 1]).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
    }

    #[test]
    fn errors_name_file_and_array() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.npz");
        std::fs::write(&p, b"not a zip").unwrap();
        let e = format!("{:#}", read_npz(&p).unwrap_err());
        assert!(e.contains("bad.npz"), "{e}");
        // A zip whose member is not an .npy.
        let p2 = dir.path().join("bad2.npz");
        atomic_file::write_with(&p2, |w| {
            let mut zw = zip::ZipWriter::new(w);
            zw.start_file("keypoints.npy", zip::write::SimpleFileOptions::default())?;
            zw.write_all(b"garbage")?;
            zw.finish()?;
            Ok(())
        })
        .unwrap();
        let e = format!("{:#}", read_npz(&p2).unwrap_err());
        assert!(e.contains("bad2.npz") && e.contains("keypoints"), "{e}");
        let e = format!("{:#}", read_npz(&dir.path().join("missing.npz")).unwrap_err());
        assert!(e.contains("missing.npz"), "{e}");
    }
}
