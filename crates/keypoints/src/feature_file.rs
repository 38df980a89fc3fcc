//! The feature and label file format (`docs/formats.md` §2): one `.npz` per image, in the D2-Net
//! HPatches layout. Imported features of the benchmarks, adaptation's label files and `detect`'s
//! output all use it.
//!
//! Arrays: `keypoints` (N×2 `[x, y]` pixels, `docs/conventions.md` §1; extra columns such as D2-Net's scale are
//! ignored on reading), `scores` (N), and optionally `descriptors` (N×D, float32 → L2 descriptors,
//! uint8 → packed binary descriptors compared by Hamming distance). Written as float32.

use crate::npz::{read_npz, write_npz, NpyArray, NpyData};
use crate::{Descriptors, Detections};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The feature (or label) file of `image` in a folder: `dir/<image file stem>.npz`.
pub fn feature_path(dir: &Path, image: &Path) -> Result<PathBuf> {
    let stem = image.file_stem().with_context(|| format!("{}: no file name", image.display()))?;
    let mut name = stem.to_os_string();
    name.push(".npz");
    Ok(dir.join(name))
}

/// The feature file of the image named `key` (a benchmark's image key, e.g. `v_boat_3_320x240`).
pub fn key_path(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("{key}.npz"))
}

/// Read the feature file of a `size = (width, height)` image; a keypoint outside the image (beyond
/// the outer pixel edges, `docs/conventions.md` §1) is an error naming the file.
pub fn read_for_image(path: &Path, size: (u32, u32)) -> Result<Detections> {
    let det = Detections::read_npz(path)?;
    check_inside(path, &det.points, [size.0, size.1])?;
    Ok(det)
}

/// Write a label file (adaptation's pseudo ground truth: `keypoints`, `scores` and `image_size`
/// `[W, H]`, the pixels the keypoints are in), refusing non-finite keypoints and keypoints outside
/// the image.
pub fn write_labels(path: &Path, det: &Detections, image_size: [u32; 2]) -> Result<()> {
    if det.points.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        bail!("non-finite label keypoint for {}", path.display());
    }
    check_inside(path, &det.points, image_size)?;
    let size = NpyArray::new(vec![2], NpyData::I64(image_size.iter().map(|&v| v as i64).collect()))?;
    det.write_npz_with(path, vec![("image_size", size)])
}

/// Read a label file for training on `image_size = [W, H]` images: the file's recorded `image_size`
/// (files written before it was recorded have none) must be that size, and every keypoint inside it.
pub fn read_labels(path: &Path, image_size: [u32; 2]) -> Result<Detections> {
    let arrays = read_npz(path)?;
    if let Some((_, a)) = arrays.iter().find(|(n, _)| n == "image_size") {
        let recorded: Vec<i64> = match &a.data {
            NpyData::I64(v) => v.clone(),
            NpyData::I32(v) => v.iter().map(|&x| x as i64).collect(),
            _ => bail!("{}: array 'image_size' is not an integer array", path.display()),
        };
        let wanted = [image_size[0] as i64, image_size[1] as i64];
        if recorded.as_slice() != wanted {
            bail!(
                "{}: labels made for {:?} images, used with {}×{} images (adapt and train at one size)",
                path.display(),
                recorded,
                image_size[0],
                image_size[1]
            );
        }
    }
    let det = Detections::read_npz(path)?;
    check_inside(path, &det.points, image_size)?;
    Ok(det)
}

fn check_inside(path: &Path, points: &[[f32; 2]], size: [u32; 2]) -> Result<()> {
    let (w, h) = (size[0] as f32, size[1] as f32);
    if let Some(p) =
        points.iter().find(|p| !(p[0] >= -0.5 && p[1] >= -0.5 && p[0] < w - 0.5 && p[1] < h - 0.5))
    {
        bail!(
            "{}: keypoint {p:?} lies outside the {}×{} image it belongs to",
            path.display(),
            size[0],
            size[1]
        );
    }
    Ok(())
}

/// A label file that exists and reads back is finished (files are written atomically, so a killed
/// run leaves none half-written).
pub fn is_complete(path: &Path) -> bool {
    path.exists() && Detections::read_npz(path).is_ok()
}

/// Elements of a float array as `f32` (float64 input is narrowed).
fn as_f32(a: &NpyArray) -> Option<Vec<f32>> {
    match &a.data {
        NpyData::F32(v) => Some(v.clone()),
        NpyData::F64(v) => Some(v.iter().map(|&x| x as f32).collect()),
        _ => None,
    }
}

impl Detections {
    /// Write `keypoints`, `scores` and (if present) `descriptors` to `path` atomically (deflated).
    pub fn write_npz(&self, path: &Path) -> Result<()> {
        self.write_npz_with(path, Vec::new())
    }

    /// [`Self::write_npz`] followed by further named arrays (e.g. `detect --dense`'s maps).
    pub fn write_npz_with(&self, path: &Path, extra: Vec<(&str, NpyArray)>) -> Result<()> {
        let n = self.len();
        if self.scores.len() != n {
            bail!("{}: {} points but {} scores", path.display(), n, self.scores.len());
        }
        let mut arrays = vec![
            (
                "keypoints",
                NpyArray::new(vec![n, 2], NpyData::F32(self.points.iter().flatten().copied().collect()))?,
            ),
            ("scores", NpyArray::new(vec![n], NpyData::F32(self.scores.clone()))?),
        ];
        if let Some(d) = &self.descriptors {
            if d.len() != n {
                bail!("{}: {} points but {} descriptor rows", path.display(), n, d.len());
            }
            let arr = match d {
                Descriptors::Float { dim, data } => NpyArray::new(vec![n, *dim], NpyData::F32(data.clone()))?,
                Descriptors::Binary { bytes, data } => {
                    NpyArray::new(vec![n, *bytes], NpyData::U8(data.clone()))?
                }
            };
            arrays.push(("descriptors", arr));
        }
        arrays.extend(extra);
        write_npz(path, &arrays, true)
    }

    /// Read a feature file; errors name the file and the offending array.
    pub fn read_npz(path: &Path) -> Result<Detections> {
        let arrays = read_npz(path)?;
        let get = |name: &str| arrays.iter().find(|(n, _)| n == name).map(|(_, a)| a);
        let ctx = |name: &str| format!("{}: array '{name}'", path.display());

        let kp =
            get("keypoints").with_context(|| format!("{}: missing array 'keypoints'", path.display()))?;
        if kp.shape.len() != 2 || kp.shape[1] < 2 {
            bail!("{}: expected shape N×2, got {:?}", ctx("keypoints"), kp.shape);
        }
        let (n, cols) = (kp.shape[0], kp.shape[1]);
        let kv = as_f32(kp)
            .with_context(|| format!("{}: expected float, got {}", ctx("keypoints"), kp.data.dtype_name()))?;
        let points: Vec<[f32; 2]> = kv.chunks_exact(cols).map(|r| [r[0], r[1]]).collect();
        if points.iter().flatten().any(|v| !v.is_finite()) {
            bail!("{}: non-finite coordinate", ctx("keypoints"));
        }

        let sc = get("scores").with_context(|| format!("{}: missing array 'scores'", path.display()))?;
        let scores = as_f32(sc)
            .with_context(|| format!("{}: expected float, got {}", ctx("scores"), sc.data.dtype_name()))?;
        if scores.len() != n || sc.shape.len() > 2 || (sc.shape.len() == 2 && sc.shape[1] != 1) {
            bail!("{}: expected shape ({n},) to match keypoints, got {:?}", ctx("scores"), sc.shape);
        }
        if let Some(i) = scores.iter().position(|v| !v.is_finite()) {
            bail!("{}: score {i} is {}; expected finite numbers", ctx("scores"), scores[i]);
        }

        let descriptors = match get("descriptors") {
            None => None,
            Some(d) => {
                if d.shape.len() != 2 || d.shape[0] != n {
                    bail!(
                        "{}: expected shape {n}×D to match keypoints, got {:?}",
                        ctx("descriptors"),
                        d.shape
                    );
                }
                let dim = d.shape[1];
                if dim == 0 {
                    // N×0: every point would have the same empty descriptor, so no match means anything
                    bail!(
                        "{}: shape {:?} has zero columns; expected N×D with D ≥ 1 (or no \
                         'descriptors' array for features without descriptors)",
                        ctx("descriptors"),
                        d.shape
                    );
                }
                Some(match &d.data {
                    NpyData::U8(v) => Descriptors::Binary { bytes: dim, data: v.clone() },
                    NpyData::F32(_) | NpyData::F64(_) => {
                        let v = as_f32(d).unwrap();
                        if v.iter().any(|x| !x.is_finite()) {
                            bail!("{}: non-finite value", ctx("descriptors"));
                        }
                        Descriptors::Float { dim, data: v }
                    }
                    other => bail!(
                        "{}: expected float32 or uint8, got {}",
                        ctx("descriptors"),
                        NpyData::dtype_name(other)
                    ),
                })
            }
        };
        Ok(Detections { points, scores, descriptors })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_record_their_image_size_and_refuse_another() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.npz");
        let det = Detections {
            points: vec![[10.0, 20.0], [200.0, 5.0]],
            scores: vec![0.9, 0.5],
            descriptors: None,
        };
        write_labels(&p, &det, [256, 256]).unwrap();
        assert_eq!(read_labels(&p, [256, 256]).unwrap(), det);
        let e = format!("{:#}", read_labels(&p, [128, 128]).unwrap_err());
        assert!(e.contains("x.npz") && e.contains("[256, 256]") && e.contains("128×128"), "{e}");
        // a keypoint outside the image is refused when writing and, for older files, when reading
        assert!(write_labels(&p, &det, [128, 128]).is_err());
        let old = dir.path().join("old.npz");
        det.write_npz(&old).unwrap();
        assert!(read_labels(&old, [256, 256]).is_ok());
        assert!(format!("{:#}", read_labels(&old, [128, 128]).unwrap_err()).contains("outside"));
    }

    #[test]
    fn feature_path_uses_the_stem() {
        let p = feature_path(Path::new("feats"), Path::new("data/v_boat/1.ppm")).unwrap();
        assert_eq!(p, Path::new("feats/1.npz"));
        assert!(feature_path(Path::new("feats"), Path::new("..")).is_err());
    }

    #[test]
    fn round_trip_float_binary_none() {
        let dir = tempfile::tempdir().unwrap();
        let base =
            Detections { points: vec![[1.5, 2.0], [300.0, 0.25]], scores: vec![0.9, 0.1], descriptors: None };
        let variants = [
            base.clone(),
            Detections {
                descriptors: Some(Descriptors::Float { dim: 3, data: vec![1., 2., 3., 4., 5., 6.] }),
                ..base.clone()
            },
            Detections {
                descriptors: Some(Descriptors::Binary { bytes: 2, data: vec![1, 2, 255, 0] }),
                ..base.clone()
            },
            Detections::default(),
        ];
        for (i, d) in variants.iter().enumerate() {
            let p = dir.path().join(format!("{i}.npz"));
            d.write_npz(&p).unwrap();
            assert_eq!(&Detections::read_npz(&p).unwrap(), d);
        }
    }

    #[test]
    fn infinite_scores_and_zero_width_descriptors_are_refused_and_no_points_is_fine() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.npz");
        let kp = NpyArray::new(vec![2, 2], NpyData::F32(vec![1.0; 4])).unwrap();
        for bad in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
            let sc = NpyArray::new(vec![2], NpyData::F32(vec![0.5, bad])).unwrap();
            write_npz(&p, &[("keypoints", kp.clone()), ("scores", sc)], false).unwrap();
            let e = format!("{:#}", Detections::read_npz(&p).unwrap_err());
            assert!(e.contains("f.npz") && e.contains("'scores'") && e.contains("score 1"), "{e}");
        }
        let sc = NpyArray::new(vec![2], NpyData::F32(vec![0.5, 0.4])).unwrap();
        let de = NpyArray::new(vec![2, 0], NpyData::F32(vec![])).unwrap();
        write_npz(&p, &[("keypoints", kp), ("scores", sc), ("descriptors", de)], false).unwrap();
        let e = format!("{:#}", Detections::read_npz(&p).unwrap_err());
        assert!(e.contains("'descriptors'") && e.contains("zero columns"), "{e}");
        // an image with no keypoint (0×2, 0 scores, 0×D descriptors) is a legitimate file
        let kp = NpyArray::new(vec![0, 2], NpyData::F32(vec![])).unwrap();
        let sc = NpyArray::new(vec![0], NpyData::F32(vec![])).unwrap();
        let de = NpyArray::new(vec![0, 128], NpyData::F32(vec![])).unwrap();
        write_npz(&p, &[("keypoints", kp), ("scores", sc), ("descriptors", de)], false).unwrap();
        assert!(Detections::read_npz(&p).unwrap().is_empty());
    }

    #[test]
    fn wrong_shapes_name_the_array() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.npz");
        let kp = NpyArray::new(vec![2, 2], NpyData::F32(vec![0.0; 4])).unwrap();
        let sc = NpyArray::new(vec![3], NpyData::F32(vec![0.0; 3])).unwrap();
        write_npz(&p, &[("keypoints", kp.clone()), ("scores", sc)], false).unwrap();
        let e = format!("{:#}", Detections::read_npz(&p).unwrap_err());
        assert!(e.contains("f.npz") && e.contains("'scores'"), "{e}");
        write_npz(&p, &[("keypoints", kp.clone())], false).unwrap();
        let e = format!("{:#}", Detections::read_npz(&p).unwrap_err());
        assert!(e.contains("missing array 'scores'"), "{e}");
        let sc = NpyArray::new(vec![2], NpyData::F32(vec![0.0; 2])).unwrap();
        let de = NpyArray::new(vec![2, 2], NpyData::I32(vec![0; 4])).unwrap();
        write_npz(&p, &[("keypoints", kp), ("scores", sc), ("descriptors", de)], false).unwrap();
        let e = format!("{:#}", Detections::read_npz(&p).unwrap_err());
        assert!(e.contains("'descriptors'") && e.contains("int32"), "{e}");
    }
}
