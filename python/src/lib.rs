//! `fisheye_superpoint._native`, the extension module of the Python package `fisheye_superpoint`
//! (`docs/python.md`): cameras, detection, matching and both benchmarks.
//!
//! The binding converts and calls: numpy arrays (and torch tensors, through their numpy view) are
//! copied once into the library's types, the library function runs with the GIL released, and its
//! result is moved into numpy arrays without another copy. Every computation is a library call —
//! `fisheye_camera` for cameras, `pipeline::in_memory` for detection and matching, and
//! `benchmarks::run` for the benchmarks — and every library error becomes a
//! `fisheye_superpoint.Error` whose message is the CLI's (the error chain as `fsp` prints it).

use benchmarks::run::{EvalSplit, HpatchesRun, RobotcarRun, RunCommon};
use fisheye_camera::io::CameraFormat;
use fisheye_camera::{Camera as _, FisheyeCamera};
use image::{DynamicImage, ImageBuffer};
use numpy::{
    PyArray1, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pipeline::detect::DetectorOptions;
use pipeline::in_memory::{ImageDetections, ImageDetector};
use pipeline::matching::{PairRule, Verify};
use pipeline::{ComputeChoice, MaskSource};
use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use std::path::PathBuf;
use std::str::FromStr;

pyo3::create_exception!(
    fisheye_superpoint,
    Error,
    PyException,
    "An error of the library: the message is the one `fsp` prints for the same problem."
);

/// A library error as the CLI prints it: the whole chain, `outer: inner: …`.
fn library_error(e: anyhow::Error) -> PyErr {
    Error::new_err(format!("{e:#}"))
}

/// A value the library refused to parse (a device name, a format, …).
fn value_error(what: &str, e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{what}: {e}"))
}

fn shape_text(shape: &[usize]) -> String {
    let parts: Vec<String> = shape.iter().map(usize::to_string).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// `obj` as a C-contiguous float64 numpy array of shape `(N, cols)`, its rows copied out.
fn rows_f64<const C: usize>(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; C]>> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("ascontiguousarray", (obj, "float64")).map_err(|e| {
        PyTypeError::new_err(format!("{what}: expected an array of numbers of shape (N, {C}): {e}"))
    })?;
    let arr = arr.cast_into::<PyArrayDyn<f64>>().map_err(|e| PyTypeError::new_err(format!("{what}: {e}")))?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 || shape[1] != C {
        return Err(PyValueError::new_err(format!(
            "{what}: expected an array of shape (N, {C}), got shape {}",
            shape_text(&shape)
        )));
    }
    let ro = arr.readonly();
    let flat = ro.as_slice().map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?;
    Ok(flat.chunks_exact(C).map(|c| std::array::from_fn(|i| c[i])).collect())
}

/// A `Vec` of rows as an `(N, C)` numpy array, without a copy.
fn rows_to_numpy<'py, T: numpy::Element, const C: usize>(
    py: Python<'py>,
    rows: Vec<[T; C]>,
) -> PyResult<Bound<'py, PyAny>> {
    let n = rows.len();
    Ok(PyArray1::from_vec(py, rows.into_flattened()).reshape([n, C])?.into_any())
}

/// A JSON value (a report, a verdict) as Python objects, through the `json` module.
fn json_to_py<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| library_error(e.into()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A camera (`fisheye_camera::FisheyeCamera`): any model of any calibration file the project reads.
#[pyclass(name = "Camera", module = "fisheye_superpoint", frozen)]
struct Camera {
    inner: FisheyeCamera,
    /// The file it was read from (as given), and the format found there.
    source: Option<(String, CameraFormat)>,
}

#[pymethods]
impl Camera {
    /// Read a camera file in any supported format, auto-detected (or `format`, one of the names
    /// `camera-info --camera-format` takes); `FILE#cam1` picks a camera of a multi-camera file.
    #[staticmethod]
    #[pyo3(signature = (path, format = None))]
    fn from_file(py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<Camera> {
        let format = format.map(CameraFormat::from_str).transpose().map_err(|e| value_error("format", e))?;
        let (inner, found) =
            py.detach(|| fisheye_camera::io::load_camera_as(&path, format)).map_err(library_error)?;
        Ok(Camera { inner, source: Some((path.display().to_string(), found)) })
    }

    /// `(width, height)` in pixels.
    #[getter]
    fn size(&self) -> (u32, u32) {
        let [w, h] = self.inner.size();
        (w, h)
    }

    /// The model's name (`radial_poly`, `kannala_brandt`, `ocam`, `double_sphere`, `ucm`, `eucm`).
    #[getter]
    fn model(&self) -> &'static str {
        self.inner.model().name()
    }

    /// The format of the file it was read from (`None` for a camera made otherwise).
    #[getter]
    fn format(&self) -> Option<&'static str> {
        self.source.as_ref().map(|(_, f)| f.name())
    }

    /// The file it was read from, as given.
    #[getter]
    fn path(&self) -> Option<&str> {
        self.source.as_ref().map(|(p, _)| p.as_str())
    }

    /// The model's parameters by name, as `camera-info` prints them.
    #[getter]
    fn parameters(&self) -> Vec<(String, f64)> {
        self.inner.model().parameters()
    }

    /// `(x, y)` of the principal point, pixels.
    #[getter]
    fn principal_point(&self) -> (f64, f64) {
        let [x, y] = self.inner.principal_point();
        (x, y)
    }

    /// The largest angle from the optical axis the model covers, radians.
    #[getter]
    fn theta_max(&self) -> f64 {
        self.inner.theta_max()
    }

    /// Pixels `(N, 2)` (x, y; pixel centres at integers) of 3-D points `(N, 3)` in the camera
    /// frame (x right, y down, z forward); NaN where a point is outside the model's range.
    fn project<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let points = rows_f64::<3>(points, "points")?;
        let pixels = py.detach(|| self.inner.project_points(&points));
        rows_to_numpy(py, pixels)
    }

    /// Unit rays `(N, 3)` in the camera frame of pixels `(N, 2)`; NaN where a pixel is outside the
    /// model's invertible range.
    fn unproject<'py>(&self, py: Python<'py>, pixels: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let pixels = rows_f64::<2>(pixels, "pixels")?;
        let rays = py.detach(|| self.inner.unproject_points(&pixels));
        rows_to_numpy(py, rays)
    }

    /// `(H, W)` bool: the pixel centres the model can unproject (its valid field, not the lit
    /// image circle of a frame: that is `make-mask`).
    fn valid_mask<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let [w, h] = self.inner.size();
        let valid: Vec<bool> =
            py.detach(|| self.inner.unproject_grid().iter().map(|r| !r[0].is_nan()).collect());
        Ok(PyArray1::from_vec(py, valid).reshape([h as usize, w as usize])?.into_any())
    }

    fn __repr__(&self) -> String {
        let [w, h] = self.inner.size();
        match &self.source {
            Some((path, format)) => {
                format!("Camera({} {w}×{h}, {} file {path})", self.inner.model().name(), format.name())
            }
            None => format!("Camera({} {w}×{h})", self.inner.model().name()),
        }
    }
}

/// An image argument: a file (read by the project's reader) or pixels.
enum ImageArg {
    File(PathBuf),
    Pixels(DynamicImage),
}

/// Whether `obj` is a `torch.Tensor`.
fn is_torch_tensor(obj: &Bound<'_, PyAny>) -> bool {
    let ty = obj.get_type();
    let module = ty.module().map(|m| m.to_string()).unwrap_or_default();
    module.starts_with("torch") && ty.name().is_ok_and(|n| n == "Tensor")
}

/// A torch tensor as a numpy array in (H, W) or (H, W, C) order: detached, on the CPU, half
/// precisions widened to float32; (C, H, W) and (1, C, H, W) with C of 1 or 3 moved to channels
/// last (torch's order).
fn torch_to_numpy<'py>(t: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let mut t = t.call_method0("detach")?.call_method0("cpu")?;
    let dtype = t.getattr("dtype")?.str()?.to_string();
    if dtype == "torch.bfloat16" || dtype == "torch.float16" {
        t = t.call_method0("float")?;
    }
    let shape: Vec<usize> = t.getattr("shape")?.extract()?;
    if shape.len() == 4 && shape[0] == 1 {
        t = t.call_method1("squeeze", (0,))?;
    }
    let shape: Vec<usize> = t.getattr("shape")?.extract()?;
    if shape.len() == 3 && matches!(shape[0], 1 | 3) && !matches!(shape[2], 1 | 3) {
        t = t.call_method1("permute", (1, 2, 0))?;
    }
    t.call_method0("numpy")
}

/// What `detect` and `match` take as an image: a path (`str` or `os.PathLike`), a numpy array
/// `(H, W)`, `(H, W, 1)` or `(H, W, 3)` of uint8 (0–255) or float32/float64 (0–1), or a torch
/// tensor of those or `(C, H, W)`. The pixels are copied once.
fn image_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<ImageArg> {
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
        return Ok(ImageArg::File(obj.extract()?));
    }
    let obj = if is_torch_tensor(obj) { torch_to_numpy(obj)? } else { obj.clone() };
    let Ok(arr) = obj.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected a numpy array (H, W) or (H, W, 3), a torch tensor or a path, got {}",
            obj.get_type().name()?
        )));
    };
    let shape = arr.shape().to_vec();
    let (h, w, c) = match shape[..] {
        [h, w] => (h, w, 1),
        [h, w, c @ (1 | 3)] => (h, w, c),
        _ => {
            return Err(PyValueError::new_err(format!(
                "{what}: expected an array of shape (H, W), (H, W, 1) or (H, W, 3), got shape {}",
                shape_text(&shape)
            )))
        }
    };
    let side = |v: usize| u32::try_from(v).ok().filter(|&s| s <= fisheye_camera::MAX_IMAGE_SIDE && s > 0);
    let (Some(wu), Some(hu)) = (side(w), side(h)) else {
        return Err(PyValueError::new_err(format!(
            "{what}: a {w}×{h} image: each side must be 1 to {} px",
            fisheye_camera::MAX_IMAGE_SIDE
        )));
    };
    let py = obj.py();
    let dtype = arr.dtype();
    if dtype.is_equiv_to(&numpy::dtype::<u8>(py)) {
        let pixels = copy_out::<u8>(arr, what)?;
        return Ok(ImageArg::Pixels(match c {
            1 => DynamicImage::ImageLuma8(ImageBuffer::from_raw(wu, hu, pixels).expect("H·W values")),
            _ => DynamicImage::ImageRgb8(ImageBuffer::from_raw(wu, hu, pixels).expect("H·W·3 values")),
        }));
    }
    let values: Vec<f32> = if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
        copy_out::<f32>(arr, what)?
    } else if dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        copy_out::<f64>(arr, what)?.into_iter().map(|v| v as f32).collect()
    } else {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected dtype uint8 (0–255) or float32/float64 (0–1), got {}",
            dtype.str()?
        )));
    };
    if let Some(bad) = values.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(PyValueError::new_err(format!(
            "{what}: a floating-point image has values in [0, 1], found {bad} (pass uint8 for 0–255)"
        )));
    }
    // grey floats take the library's path of every image that is not 8-bit (16-bit PNGs too):
    // RGB in [0, 1], weighted to grey
    let rgb = if c == 1 { values.iter().flat_map(|&v| [v; 3]).collect() } else { values };
    Ok(ImageArg::Pixels(DynamicImage::ImageRgb32F(ImageBuffer::from_raw(wu, hu, rgb).expect("H·W·3 values"))))
}

/// The array's values in row-major order (one copy, whatever its strides).
fn copy_out<T: numpy::Element + Copy>(arr: &Bound<'_, PyUntypedArray>, what: &str) -> PyResult<Vec<T>> {
    let typed = arr.cast::<PyArrayDyn<T>>().map_err(|e| PyTypeError::new_err(format!("{what}: {e}")))?;
    let ro = typed.readonly();
    Ok(match ro.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => ro.as_array().iter().copied().collect(),
    })
}

/// A compute choice from the `device` and `precision` names (`auto`, `cpu`, `cuda`; `auto`,
/// `fp32`, `bf16`).
fn compute_choice(device: &str, precision: &str) -> PyResult<ComputeChoice> {
    Ok(ComputeChoice {
        device: device.parse().map_err(|e| value_error("device", e))?,
        precision: precision.parse().map_err(|e| value_error("precision", e))?,
    })
}

/// A `(width, height)` tuple, or `N` for N×N.
fn size_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[u32; 2]> {
    if let Ok(n) = obj.extract::<u32>() {
        return Ok([n, n]);
    }
    let (w, h): (u32, u32) = obj
        .extract()
        .map_err(|_| PyTypeError::new_err(format!("{what}: expected (width, height) or N for N×N")))?;
    Ok([w, h])
}

/// The network with its decoding options (`pipeline::detect::DetectorOptions`), loaded once.
#[pyclass(name = "Detector", module = "fisheye_superpoint", frozen)]
struct Detector {
    inner: ImageDetector,
}

#[pymethods]
impl Detector {
    /// `weights`: a safetensors file (`None`: the shipped FisheyeSuperPoint). The keyword options
    /// are `fsp detect`'s flags; `None` keeps the CLI's default.
    #[new]
    #[pyo3(signature = (
        weights = None, device = "auto", precision = "auto", *, size = None, nms = None, top_k = None,
        layout = None, threshold = None, border = None, maxpool_nms = None, subpixel = None,
        crop = None, mask = None, max_memory = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        weights: Option<PathBuf>,
        device: &str,
        precision: &str,
        size: Option<&Bound<'_, PyAny>>,
        nms: Option<u32>,
        top_k: Option<usize>,
        layout: Option<&str>,
        threshold: Option<f32>,
        border: Option<u32>,
        maxpool_nms: Option<bool>,
        subpixel: Option<bool>,
        crop: Option<bool>,
        mask: Option<&str>,
        max_memory: Option<&str>,
    ) -> PyResult<Detector> {
        let d = DetectorOptions::default();
        let options = DetectorOptions {
            weights,
            size: size.map(|s| size_arg(s, "size")).transpose()?,
            nms: nms.unwrap_or(d.nms),
            k: top_k.unwrap_or(d.k),
            layout: layout
                .map(str::parse)
                .transpose()
                .map_err(|e| value_error("layout", e))?
                .unwrap_or(d.layout),
            compute: compute_choice(device, precision)?,
            threshold: threshold.unwrap_or(d.threshold),
            border: border.unwrap_or(d.border),
            maxpool_nms: maxpool_nms.unwrap_or(d.maxpool_nms),
            subpixel: subpixel.unwrap_or(d.subpixel),
            crop: crop.unwrap_or(d.crop),
            mask: mask.map(MaskSource::from_str).transpose().map_err(|e| value_error("mask", e))?,
            max_memory: max_memory
                .map(pipeline::MemoryBudget::parse)
                .transpose()
                .map_err(|e| value_error("max_memory", e))?
                .unwrap_or(d.max_memory),
            ..d
        };
        let inner = py.detach(|| ImageDetector::new(options)).map_err(library_error)?;
        Ok(Detector { inner })
    }

    /// The weights file the network was loaded from.
    #[getter]
    fn weights(&self) -> String {
        self.inner.weights().display().to_string()
    }

    /// The precision the network computes in (`fp32` or `bf16`).
    #[getter]
    fn precision(&self) -> String {
        self.inner.precision().to_string()
    }

    /// Keypoints of one image as `fsp detect` finds them: a dict of `keypoints` float32 (N, 2)
    /// (x, y in the image's pixels), `scores` float32 (N,), `descriptors` float32 (N, 256)
    /// (`None` for MagicPoint).
    fn detect<'py>(&self, py: Python<'py>, image: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let found = self.run(py, image, "image")?;
        detections_dict(py, found)
    }

    fn __repr__(&self) -> String {
        format!("Detector({}, {})", self.inner.weights().display(), self.inner.precision())
    }
}

impl Detector {
    fn run(&self, py: Python<'_>, image: &Bound<'_, PyAny>, what: &str) -> PyResult<ImageDetections> {
        let arg = image_arg(image, what)?;
        let name = format!("<{what} array>");
        py.detach(|| match arg {
            ImageArg::File(path) => self.inner.detect_file(&path),
            ImageArg::Pixels(img) => self.inner.detect(&img, &name),
        })
        .map_err(library_error)
    }
}

fn points_array<'py>(py: Python<'py>, points: Vec<[f32; 2]>) -> PyResult<Bound<'py, PyAny>> {
    rows_to_numpy(py, points)
}

fn detections_dict(py: Python<'_>, found: ImageDetections) -> PyResult<Bound<'_, PyDict>> {
    let d = found.detections;
    let n = d.points.len();
    let out = PyDict::new(py);
    out.set_item("keypoints", points_array(py, d.points)?)?;
    out.set_item("scores", PyArray1::from_vec(py, d.scores))?;
    match d.descriptors {
        Some(descriptors) => out.set_item("descriptors", descriptors_array(py, n, descriptors)?)?,
        None => out.set_item("descriptors", py.None())?,
    }
    Ok(out)
}

fn descriptors_array(
    py: Python<'_>,
    n: usize,
    descriptors: pipeline::in_memory::Descriptors,
) -> PyResult<Bound<'_, PyAny>> {
    match descriptors {
        pipeline::in_memory::Descriptors::Float { dim, data } => {
            Ok(PyArray1::from_vec(py, data).reshape([n, dim])?.into_any())
        }
        pipeline::in_memory::Descriptors::Binary { bytes, data } => {
            Ok(PyArray1::from_vec(py, data).reshape([n, bytes])?.into_any())
        }
    }
}

/// A camera argument: a `Camera`, or a camera file's path.
fn camera_arg(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<(FisheyeCamera, String)> {
    if let Ok(c) = obj.cast::<Camera>() {
        let c = c.get();
        let name = c.source.as_ref().map_or_else(|| "<camera>".to_string(), |(p, _)| p.clone());
        return Ok((c.inner.clone(), name));
    }
    let path: PathBuf = obj
        .extract()
        .map_err(|_| PyTypeError::new_err("camera: expected a Camera or a camera file's path"))?;
    let camera = py
        .detach(|| {
            fisheye_camera::load_camera(&path).map_err(|e| e.context(format!("camera {}", path.display())))
        })
        .map_err(library_error)?;
    Ok((camera, path.display().to_string()))
}

/// Match two images as `fsp match` matches a pair; the dict holds `match`'s npz arrays and, with a
/// verification, its verdict and model (with a camera and `verify="essential"` the relative pose).
#[pyfunction(name = "match")]
#[pyo3(signature = (
    a, b, camera = None, verify = "none", *, camera_b = None, detector = None, mutual = true,
    ratio = None, ransac_px = None, ransac_deg = None, min_inliers = None
))]
#[allow(clippy::too_many_arguments)]
fn match_images<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    camera: Option<&Bound<'py, PyAny>>,
    verify: &str,
    camera_b: Option<&Bound<'py, PyAny>>,
    detector: Option<&Bound<'py, Detector>>,
    mutual: bool,
    ratio: Option<f32>,
    ransac_px: Option<f64>,
    ransac_deg: Option<f64>,
    min_inliers: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PairRule::default();
    let mut rule = PairRule {
        mutual,
        ratio,
        verify: verify.parse::<Verify>().map_err(|e| value_error("verify", e))?,
        ransac_px: ransac_px.unwrap_or(d.ransac_px),
        ransac_deg: ransac_deg.unwrap_or(d.ransac_deg),
        verdict: d.verdict,
    };
    if let Some(n) = min_inliers {
        rule.verdict.min_inliers = n;
    }
    let cameras = match (camera, camera_b) {
        (Some(ca), cb) => {
            let ca = camera_arg(py, ca)?;
            let cb = match cb {
                Some(cb) => camera_arg(py, cb)?,
                None => ca.clone(),
            };
            Some([ca, cb])
        }
        (None, Some(_)) => {
            return Err(library_error(anyhow::anyhow!("--camera-b needs --camera (the camera of image A)")))
        }
        (None, None) => None,
    };
    let default;
    let detector = match detector {
        Some(d) => d.get(),
        None => {
            default = Detector {
                inner: py.detach(|| ImageDetector::new(DetectorOptions::default())).map_err(library_error)?,
            };
            &default
        }
    };
    let (fa, fb) = (detector.run(py, a, "image A")?, detector.run(py, b, "image B")?);
    let pair = py
        .detach(|| {
            let cams = cameras.as_ref().map(|[a, b]| [(&a.0, a.1.as_str()), (&b.0, b.1.as_str())]);
            detector.inner.match_pair(&rule, &fa, &fb, cams)
        })
        .map_err(library_error)?;
    let out = PyDict::new(py);
    let matches = &pair.matches;
    out.set_item("verify", rule.verify.as_str())?;
    out.set_item("keypoints_a", points_array(py, fa.detections.points)?)?;
    out.set_item("keypoints_b", points_array(py, fb.detections.points)?)?;
    out.set_item("scores_a", PyArray1::from_vec(py, fa.detections.scores))?;
    out.set_item("scores_b", PyArray1::from_vec(py, fb.detections.scores))?;
    let indices: Vec<[i64; 2]> = matches.iter().map(|m| [m.a as i64, m.b as i64]).collect();
    out.set_item("matches", rows_to_numpy(py, indices)?)?;
    out.set_item("distances", PyArray1::from_vec(py, matches.iter().map(|m| m.distance).collect()))?;
    let v = pair.verification;
    out.set_item("inliers", PyArray1::from_vec(py, v.inliers.clone()))?;
    if rule.verify != Verify::None {
        out.set_item("threshold", v.threshold)?;
        out.set_item("supported", v.verdict.as_ref().is_some_and(|x| x.supported))?;
        out.set_item("verdict", json_to_py(py, &v.verdict)?)?;
        out.set_item("model", py.None())?;
    }
    if let Some(m) = &v.model {
        out.set_item("model", rows_to_numpy(py, m.matrix().to_vec())?)?;
        if let pipeline::in_memory::FittedModel::Essential(p) = m {
            let rotation = pipeline::in_memory::rows(&p.rotation);
            out.set_item("rotation", rows_to_numpy(py, rotation.to_vec())?)?;
            let t = p.translation.map(|t| PyArray1::from_vec(py, vec![t[0], t[1], t[2]]));
            out.set_item("translation", t)?;
            out.set_item("degeneracy", json_to_py(py, &p.degeneracy)?)?;
        }
    }
    if let Some([ra, rb]) = pair.bearings {
        let nan =
            |r: Vec<Option<[f64; 3]>>| r.into_iter().map(|v| v.unwrap_or([f64::NAN; 3])).collect::<Vec<_>>();
        out.set_item("bearings_a", rows_to_numpy(py, nan(ra))?)?;
        out.set_item("bearings_b", rows_to_numpy(py, nan(rb))?)?;
    }
    Ok(out)
}

/// The keyword options of a benchmark function, taken one by one; what is left is an error.
struct Options<'py> {
    dict: Bound<'py, PyDict>,
    function: &'static str,
}

impl<'py> Options<'py> {
    fn new(config: Option<&Bound<'py, PyDict>>, function: &'static str, py: Python<'py>) -> PyResult<Self> {
        let dict = match config {
            Some(c) => c.copy()?,
            None => PyDict::new(py),
        };
        Ok(Options { dict, function })
    }

    /// The option `name`, removed (`None` when absent or None).
    fn value(&self, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        let v = self.dict.get_item(name)?;
        if v.is_some() {
            self.dict.del_item(name)?;
        }
        Ok(v.filter(|v| !v.is_none()))
    }

    fn take<T: for<'a> FromPyObject<'a, 'py>>(&self, name: &str) -> PyResult<Option<T>> {
        match self.value(name)? {
            Some(v) => v.extract().map(Some).map_err(|_| {
                PyTypeError::new_err(format!(
                    "{}(): option {name}={}: wrong type",
                    self.function,
                    v.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            }),
            None => Ok(None),
        }
    }

    /// A string option parsed by the library's own parser.
    fn parsed<T: FromStr>(&self, name: &str) -> PyResult<Option<T>>
    where
        T::Err: std::fmt::Display,
    {
        self.take::<String>(name)?.map(|s| s.parse::<T>().map_err(|e| value_error(name, e))).transpose()
    }

    /// A list of names, or one comma-separated string.
    fn names(&self, name: &str) -> PyResult<Option<Vec<String>>> {
        match self.value(name)? {
            Some(v) if v.is_instance_of::<PyString>() => {
                Ok(Some(v.extract::<String>()?.split(',').map(|s| s.trim().to_string()).collect()))
            }
            Some(v) => v.extract().map(Some).map_err(|_| {
                PyTypeError::new_err(format!("{}(): {name}: expected a list of names", self.function))
            }),
            None => Ok(None),
        }
    }

    /// Method pairs: `("A", "B")` or `"A:B"`.
    fn pairs(&self, list: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<(String, String)>> {
        let bad = || {
            PyTypeError::new_err(format!("{}(): {name}: expected A:B pairs of method names", self.function))
        };
        let mut out = Vec::new();
        let items: Vec<Bound<'py, PyAny>> = if list.is_instance_of::<PyString>() {
            list.extract::<String>()?.split(',').map(|s| PyString::new(list.py(), s).into_any()).collect()
        } else {
            list.cast::<PyList>().map_err(|_| bad())?.iter().collect()
        };
        for item in items {
            if let Ok(s) = item.extract::<String>() {
                match s.split_once(':') {
                    Some((a, b)) if !a.is_empty() && !b.is_empty() => {
                        out.push((a.to_string(), b.to_string()))
                    }
                    _ => {
                        return Err(value_error(
                            name,
                            format!("{s:?}: expected A:B, two method names of methods"),
                        ))
                    }
                }
            } else {
                out.push(item.extract().map_err(|_| bad())?);
            }
        }
        Ok(out)
    }

    fn common(&self) -> PyResult<RunCommon> {
        let d = RunCommon::default();
        let compare = match self.value("compare")? {
            Some(v) => self.pairs(&v, "compare")?,
            None => Vec::new(),
        };
        let compare_seeds = match self.value("compare_seeds")? {
            Some(v) => {
                let studies = v.cast::<PyList>().map_err(|_| {
                    PyTypeError::new_err(format!(
                        "{}(): compare_seeds: expected a list of seed studies",
                        self.function
                    ))
                })?;
                studies.iter().map(|s| self.pairs(&s, "compare_seeds")).collect::<PyResult<_>>()?
            }
            None => Vec::new(),
        };
        let device = self.take::<String>("device")?.unwrap_or_else(|| "auto".into());
        let precision = self.take::<String>("precision")?.unwrap_or_else(|| "auto".into());
        Ok(RunCommon {
            methods: self.names("methods")?.unwrap_or(d.methods),
            eps: self.take("eps")?.unwrap_or(d.eps),
            border: self.take("border")?.unwrap_or(d.border),
            out: self.take::<PathBuf>("out")?.ok_or_else(|| {
                PyTypeError::new_err(format!(
                    "{}(): missing the option out (the report folder)",
                    self.function
                ))
            })?,
            compute: compute_choice(&device, &precision)?,
            subpixel: self.take("subpixel")?.unwrap_or(d.subpixel),
            jobs: self.take("jobs")?,
            seed: self.take("seed")?.unwrap_or(d.seed),
            figures: self.take("figures")?.unwrap_or(d.figures),
            compare,
            compare_seeds,
        })
    }

    fn size(&self, name: &str) -> PyResult<Option<[u32; 2]>> {
        self.value(name)?.map(|v| size_arg(&v, name)).transpose()
    }

    /// Every option was used: the first one left is an unknown option.
    fn finish(self) -> PyResult<()> {
        match self.dict.keys().iter().next() {
            Some(k) => Err(PyTypeError::new_err(format!(
                "{}() got an unexpected keyword argument {}",
                self.function,
                k.repr()?
            ))),
            None => Ok(()),
        }
    }
}

/// `fsp bench-hpatches` with its flags as keyword options (`out` required); returns the report
/// (`report.json`'s content) after writing the report folder.
#[pyfunction]
#[pyo3(signature = (**config))]
fn bench_hpatches<'py>(py: Python<'py>, config: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>> {
    let o = Options::new(config, "bench_hpatches", py)?;
    let d = HpatchesRun::default();
    let run = HpatchesRun {
        hpatches: o.take("hpatches")?,
        max_sequences: o.take("max_sequences")?,
        rep_size: o.size("rep_size")?.unwrap_or(d.rep_size),
        hc_size: o.size("hc_size")?.unwrap_or(d.hc_size),
        resize: o.parsed("resize")?.unwrap_or(d.resize),
        common: o.common()?,
    };
    o.finish()?;
    let done =
        py.detach(|| benchmarks::run::run_hpatches(&run, &benchmarks::Quiet)).map_err(library_error)?;
    json_to_py(py, &done.report.report)
}

/// `fsp eval-robotcar` with its flags as keyword options (`out` required); returns the report
/// (`report.json`'s content) after writing the report folder.
#[pyfunction]
#[pyo3(signature = (**config))]
fn eval_robotcar<'py>(py: Python<'py>, config: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>> {
    let command = format!(
        "fisheye_superpoint.eval_robotcar(**{})",
        config.map_or(Ok("{}".to_string()), |c| c.repr().map(|r| r.to_string()))?
    );
    let o = Options::new(config, "eval_robotcar", py)?;
    let d = RobotcarRun::default();
    let split = match o.take::<String>("split")?.as_deref() {
        None => None,
        Some("development") => Some(EvalSplit::Development),
        Some("sealed") => Some(EvalSplit::Sealed),
        Some(s) => return Err(value_error("split", format!("{s:?}: expected development or sealed"))),
    };
    let framing = match o.take::<String>("crop")?.as_deref() {
        None => d.framing,
        Some("square") => benchmarks::SquareFraming::Crop,
        Some("none") => benchmarks::SquareFraming::Pad,
        Some(s) => return Err(value_error("crop", format!("{s:?}: expected square or none"))),
    };
    let square = |name: &str| -> PyResult<Option<u32>> {
        match o.size(name)? {
            Some([w, h]) if w == h => Ok(Some(w)),
            Some(_) => Err(value_error(name, "this option takes a square, N or (N, N)")),
            None => Ok(None),
        }
    };
    let run = RobotcarRun {
        robotcar: o.take("robotcar")?,
        models: o.take("models")?,
        camera: o.take::<PathBuf>("camera")?.map(|p| p.display().to_string()),
        images: o.take("images")?,
        split,
        sealed_log: o.take("sealed_log")?.unwrap_or(d.sealed_log),
        sealed_reuse: o.take("sealed_reuse")?.unwrap_or(d.sealed_reuse),
        command,
        count: o.take("count")?.unwrap_or(d.count),
        pairs_per_image: o.take("pairs_per_image")?.unwrap_or(d.pairs_per_image),
        test_bank: o.take("test_bank")?,
        train_bank: o.take("train_bank")?,
        export_pairs: o.take("export_pairs")?,
        mask: o.parsed("mask")?,
        framing,
        rep_side: square("rep_side")?.unwrap_or(d.rep_side),
        match_side: square("match_side")?.unwrap_or(d.match_side),
        common: o.common()?,
    };
    o.finish()?;
    let done =
        py.detach(|| benchmarks::run::run_robotcar(&run, &benchmarks::Quiet)).map_err(library_error)?;
    json_to_py(py, &done.report.report)
}

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add_class::<Camera>()?;
    m.add_class::<Detector>()?;
    m.add_function(wrap_pyfunction!(match_images, m)?)?;
    m.add_function(wrap_pyfunction!(bench_hpatches, m)?)?;
    m.add_function(wrap_pyfunction!(eval_robotcar, m)?)?;
    Ok(())
}
