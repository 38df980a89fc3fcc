//! Camera files (`docs/formats.md` §1): the project's own JSON, WoodScape, OpenCV (FileStorage YAML
//! or JSON), Kalibr, Basalt, camodocal and OCamCalib calibrations — read by content, whatever the
//! file's extension, or as a format named explicitly — and the RobotCar SDK `models/` folder
//! (`docs/conventions.md` §3). Every error names the file and the field or problem.
//!
//! One parser per syntax: JSON (serde_json) and YAML (yaml-rust2) both become one document tree
//! (`tree`), so OpenCV's YAML and JSON files share one reader; OCamCalib's text has its own.
//!
//! A path `FILE#cam1` or `FILE#1` picks one camera of a multi-camera file (Kalibr's `camN` entries,
//! by key or by index in N's order; Basalt's `intrinsics` list, by index); such a file with several
//! cameras and no selector is refused with the list of its cameras. A path that exists as given is
//! never split at `#`.

mod basalt;
mod camera_json;
mod camodocal;
mod convert;
mod kalibr;
mod ocamcalib;
mod opencv;
pub mod robotcar;
mod tree;
mod woodscape;

pub use camera_json::{camera_from_json, camera_to_json, read_camera_json, write_camera_json, MODEL_NAME};
pub use woodscape::{camera_from_woodscape_json, read_woodscape_json};

use crate::model::CameraModel;
use crate::FisheyeCamera;
use anyhow::{anyhow, bail, Context, Result};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use tree::At;

/// The format of a camera file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CameraFormat {
    /// The project's own JSON (has `model`).
    Project,
    /// A WoodScape calibration JSON (has `intrinsic`).
    WoodScape,
    /// An OpenCV FileStorage calibration of the `cv::fisheye` model, YAML or JSON (has
    /// `camera_matrix` or `K`).
    OpenCv,
    /// A Kalibr camchain YAML (has `cam0`, … with `camera_model`).
    Kalibr,
    /// A Basalt calibration JSON (has `value0`).
    Basalt,
    /// A camodocal (VINS-Mono, VINS-Fusion) calibration YAML (has `model_type`).
    Camodocal,
    /// OCamCalib's `calib_results.txt`.
    OCamCalib,
}

impl CameraFormat {
    /// Every format, in the order of `docs/formats.md` §1.
    pub const ALL: [CameraFormat; 7] = [
        CameraFormat::Project,
        CameraFormat::WoodScape,
        CameraFormat::OpenCv,
        CameraFormat::Kalibr,
        CameraFormat::Basalt,
        CameraFormat::Camodocal,
        CameraFormat::OCamCalib,
    ];

    /// The format's name, as [`FromStr`] reads it (`project`, `woodscape`, `opencv`, `kalibr`,
    /// `basalt`, `camodocal`, `ocamcalib`).
    pub fn name(self) -> &'static str {
        match self {
            CameraFormat::Project => "project",
            CameraFormat::WoodScape => "woodscape",
            CameraFormat::OpenCv => "opencv",
            CameraFormat::Kalibr => "kalibr",
            CameraFormat::Basalt => "basalt",
            CameraFormat::Camodocal => "camodocal",
            CameraFormat::OCamCalib => "ocamcalib",
        }
    }

    /// What a file of the format is called in messages.
    pub fn title(self) -> &'static str {
        match self {
            CameraFormat::Project => "camera file",
            CameraFormat::WoodScape => "WoodScape calibration",
            CameraFormat::OpenCv => "OpenCV calibration",
            CameraFormat::Kalibr => "Kalibr camchain",
            CameraFormat::Basalt => "Basalt calibration",
            CameraFormat::Camodocal => "camodocal calibration",
            CameraFormat::OCamCalib => "OCamCalib calibration",
        }
    }

    /// Whether one file of the format can hold several cameras (and so takes a selector).
    pub fn multi_camera(self) -> bool {
        matches!(self, CameraFormat::Kalibr | CameraFormat::Basalt)
    }

    /// `Ok` when a camera of `model` can be written in the format exactly; otherwise the reason.
    pub fn check_writable(self, model: &CameraModel) -> Result<()> {
        match self {
            CameraFormat::Project => Ok(()),
            CameraFormat::WoodScape => {
                let (c, _, _) = convert::radial_poly_form(model).map_err(|e| {
                    anyhow!("{e}: no WoodScape form (WoodScape's model is the radial polynomial)")
                })?;
                if c.len() > 4 {
                    bail!(
                        "WoodScape's calibration holds k1…k4; this camera's polynomial has {} coefficients",
                        c.len()
                    );
                }
                Ok(())
            }
            CameraFormat::OpenCv => opencv::form(model).map(|_| ()),
            CameraFormat::Kalibr => kalibr::form(model).map(|_| ()),
            CameraFormat::Basalt => basalt::form(model).map(|_| ()),
            CameraFormat::Camodocal => camodocal::form(model).map(|_| ()),
            CameraFormat::OCamCalib => match model {
                CameraModel::OCam { world2cam, affine, .. } => {
                    if world2cam.is_empty() {
                        bail!("OCamCalib's file needs the inverse polynomial (world2cam), which this camera lacks");
                    }
                    if !(affine[0][0] > 0.0) {
                        bail!(
                            "affine entry A[0][0] = {} must be positive for OCamCalib's form",
                            affine[0][0]
                        );
                    }
                    Ok(())
                }
                _ => bail!("a {} camera has no OCamCalib form", model.title()),
            },
        }
    }
}

impl fmt::Display for CameraFormat {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for CameraFormat {
    type Err = anyhow::Error;
    /// A format's [`CameraFormat::name`], in any case.
    fn from_str(s: &str) -> Result<Self> {
        let lower = s.to_ascii_lowercase();
        CameraFormat::ALL.into_iter().find(|f| f.name() == lower).ok_or_else(|| {
            let names: Vec<&str> = CameraFormat::ALL.iter().map(|f| f.name()).collect();
            anyhow!("unknown camera format `{s}` (expected one of {})", names.join(", "))
        })
    }
}

/// `e`, a camera's validation error, with the file's field it is about: `field(part)` for an
/// [`crate::InvalidCamera`] whose part the format names, else `default` (fields given as shown in
/// messages, e.g. "field `principal_point`").
pub(crate) fn blame(
    e: anyhow::Error,
    default: &str,
    field: impl Fn(crate::CameraPart) -> Option<String>,
) -> anyhow::Error {
    let named = e.downcast_ref::<crate::InvalidCamera>().and_then(|c| field(c.part));
    e.context(named.unwrap_or_else(|| default.to_string()))
}

/// One camera of a multi-camera file: `#cam1` (a key) or `#1` (an index).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Selector {
    Index(usize),
    Key(String),
}

impl fmt::Display for Selector {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            Selector::Index(i) => write!(f, "#{i}"),
            Selector::Key(k) => write!(f, "#{k}"),
        }
    }
}

/// The file and the selector of `FILE#SEL` (only when `FILE#SEL` itself does not exist).
fn split_selector(path: &Path) -> (PathBuf, Option<Selector>) {
    if path.exists() {
        return (path.to_path_buf(), None);
    }
    let Some((base, sel)) = path.to_str().and_then(|s| s.rsplit_once('#')) else {
        return (path.to_path_buf(), None);
    };
    if sel.is_empty() || sel.contains(['/', '\\']) || base.is_empty() {
        return (path.to_path_buf(), None);
    }
    let selector = match sel.parse::<usize>() {
        Ok(i) if sel.bytes().all(|b| b.is_ascii_digit()) => Selector::Index(i),
        _ => Selector::Key(sel.to_string()),
    };
    (PathBuf::from(base), Some(selector))
}

/// The index among `names` (a file's cameras in order: Kalibr's keys, `camN` for Basalt's list) that
/// `selector` picks, by index or by name. `keys`: whether the names are the file's own (listed in
/// errors) or only stand for the indices.
pub(crate) fn pick(names: &[String], selector: Option<&Selector>, keys: bool) -> Result<usize> {
    let listing = || {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| if keys { format!("#{i} = {n}") } else { format!("#{i}") })
            .collect::<Vec<_>>()
            .join(", ")
    };
    match selector {
        None if names.len() == 1 => Ok(0),
        None => bail!(
            "the file holds {} cameras ({}): pick one by appending a selector to the path, `FILE#{}`{}",
            names.len(),
            listing(),
            if keys { names[1].clone() } else { "1".into() },
            if keys { " or `FILE#1`" } else { "" }
        ),
        Some(Selector::Index(i)) if *i < names.len() => Ok(*i),
        Some(Selector::Key(k)) if names.contains(k) => Ok(names.iter().position(|n| n == k).unwrap()),
        Some(s) => bail!("selector `{s}`: no such camera; the file holds {}", listing()),
    }
}

/// Read a camera from any supported file, its format found from its content (`docs/formats.md` §1).
/// `FILE#SEL` picks one camera of a multi-camera file.
pub fn load_camera(path: &Path) -> Result<FisheyeCamera> {
    Ok(load_camera_as(path, None)?.0)
}

/// [`load_camera`], also saying which format the file was in.
pub fn load_camera_with_format(path: &Path) -> Result<(FisheyeCamera, CameraFormat)> {
    load_camera_as(path, None)
}

/// Read a camera as `format`, or (`None`) in the format its content shows; returns the camera and
/// the format read. `FILE#SEL` picks one camera of a multi-camera file (Kalibr, Basalt); a
/// selector on a single-camera format is refused.
pub fn load_camera_as(path: &Path, format: Option<CameraFormat>) -> Result<(FisheyeCamera, CameraFormat)> {
    let (file, selector) = split_selector(path);
    let text = tree::read_text(&file)?;
    let shown = || match &selector {
        Some(s) => format!("{}{s}", file.display()),
        None => file.display().to_string(),
    };
    let (format, doc) = match format {
        Some(f) => (f, parse_as(f, &text).with_context(|| format!("{} {}", f.title(), shown()))?),
        None => detect(&text).with_context(shown)?,
    };
    if selector.is_some() && !format.multi_camera() {
        bail!(
            "{} {}: a selector picks one camera of a Kalibr or Basalt file; a {} holds one camera",
            format.title(),
            shown(),
            format.title()
        );
    }
    let cam = read_as(format, &doc, &text, selector.as_ref())
        .with_context(|| format!("{} {}", format.title(), shown()))?;
    Ok((cam, format))
}

/// The parsed document: a tree, or (OCamCalib) the text itself.
enum Doc {
    Tree(tree::Node),
    Text,
}

fn is_json(text: &str) -> bool {
    text.trim_start().starts_with(['{', '['])
}

fn parse_as(format: CameraFormat, text: &str) -> Result<Doc> {
    Ok(match format {
        CameraFormat::OCamCalib => Doc::Text,
        CameraFormat::Project | CameraFormat::WoodScape | CameraFormat::Basalt => {
            Doc::Tree(tree::parse_json(text)?)
        }
        CameraFormat::OpenCv if is_json(text) => Doc::Tree(tree::parse_json(text)?),
        CameraFormat::OpenCv | CameraFormat::Kalibr | CameraFormat::Camodocal => {
            Doc::Tree(tree::parse_yaml(text)?)
        }
    })
}

/// The format of a file's text, by its syntax and its fields.
fn detect(text: &str) -> Result<(CameraFormat, Doc)> {
    if text.trim().is_empty() {
        bail!("the file is empty");
    }
    if is_json(text) {
        let doc = tree::parse_json(text)?;
        let root = At::root(&doc);
        let format = if doc.has("model") {
            CameraFormat::Project
        } else if doc.has("intrinsic") {
            CameraFormat::WoodScape
        } else if basalt::detect(&root) {
            CameraFormat::Basalt
        } else if opencv::detect(&root) {
            CameraFormat::OpenCv
        } else {
            bail!(
                "neither a camera file (no field `model`) nor a WoodScape (`intrinsic`), Basalt (`value0`) or \
                 OpenCV (`camera_matrix`, `K`, `dist_coeffs`) calibration"
            );
        };
        return Ok((format, Doc::Tree(doc)));
    }
    if ocamcalib::detect(text) {
        return Ok((CameraFormat::OCamCalib, Doc::Text));
    }
    let doc = tree::parse_yaml(text).context(
        "not JSON, not an OCamCalib file (no comment naming a \"mapping function\", and a line that is not all numbers), \
         and not YAML either",
    )?;
    let root = At::root(&doc);
    let format = if camodocal::detect(&root) {
        CameraFormat::Camodocal
    } else if kalibr::detect(&root) {
        CameraFormat::Kalibr
    } else if opencv::detect(&root) {
        CameraFormat::OpenCv
    } else {
        bail!(
            "neither a camodocal calibration (no field `model_type`), a Kalibr camchain (`cam0`, …) nor an \
             OpenCV calibration (`camera_matrix`, `K`, `dist_coeffs`)"
        );
    };
    Ok((format, Doc::Tree(doc)))
}

fn read_as(
    format: CameraFormat,
    doc: &Doc,
    text: &str,
    selector: Option<&Selector>,
) -> Result<FisheyeCamera> {
    let tree = match doc {
        Doc::Text => return ocamcalib::camera_from_text(text),
        Doc::Tree(t) => t,
    };
    let root = At::root(tree);
    match format {
        CameraFormat::Project => camera_json::camera_from_tree(&root),
        CameraFormat::WoodScape => woodscape::camera_from_tree(&root),
        CameraFormat::OpenCv => opencv::camera_from_tree(&root),
        CameraFormat::Kalibr => kalibr::camera_from_tree(&root, selector),
        CameraFormat::Basalt => basalt::camera_from_tree(&root, selector),
        CameraFormat::Camodocal => camodocal::camera_from_tree(&root),
        CameraFormat::OCamCalib => ocamcalib::camera_from_text(text),
    }
}

/// The file text of `cam` in `format`; OpenCV's is JSON when `json`, else YAML. Errors say why
/// the camera's model has no exact form in the format.
pub fn camera_file_text(cam: &FisheyeCamera, format: CameraFormat, json: bool) -> Result<String> {
    format.check_writable(cam.model())?;
    match format {
        CameraFormat::Project => camera_json::camera_json_text(cam, &Default::default()),
        CameraFormat::WoodScape => woodscape::woodscape_text(cam),
        CameraFormat::OpenCv if json => opencv::json_text(cam),
        CameraFormat::OpenCv => opencv::yaml_text(cam),
        CameraFormat::Kalibr => kalibr::text(cam),
        CameraFormat::Basalt => basalt::text(cam),
        CameraFormat::Camodocal => camodocal::text(cam),
        CameraFormat::OCamCalib => ocamcalib::text(cam),
    }
}

/// Write `cam` as a `format` file, atomically; nothing is written when the model has no exact form
/// in the format (the error says why). OpenCV files are JSON when the path ends in `.json`, YAML
/// otherwise.
pub fn write_camera_as(path: &Path, cam: &FisheyeCamera, format: CameraFormat) -> Result<()> {
    let json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let text = camera_file_text(cam, format, json).with_context(|| {
        format!("writing {} in the `{}` format ({})", path.display(), format.name(), format.title())
    })?;
    atomic_file::write_bytes(path, text.as_bytes())
}

/// Read the camera of `src` (as `src_format`, or detected) and write it to `dst` in `dst_format`,
/// then read `dst` back and check it is the same camera ([`FisheyeCamera::check_same_rays`]): a
/// file that does not read back as its source is removed and the error says why. Returns the
/// camera and the format `src` was read as.
pub fn convert_camera_file(
    src: &Path,
    src_format: Option<CameraFormat>,
    dst: &Path,
    dst_format: CameraFormat,
) -> Result<(FisheyeCamera, CameraFormat)> {
    let (cam, from) = load_camera_as(src, src_format)?;
    write_camera_as(dst, &cam, dst_format)?;
    let check = load_camera_as(dst, Some(dst_format)).and_then(|(back, _)| cam.check_same_rays(&back));
    if let Err(e) = check {
        let _ = std::fs::remove_file(dst);
        return Err(e.context(format!(
            "{} did not read back as the camera of {}, so it was removed",
            dst.display(),
            src.display()
        )));
    }
    Ok((cam, from))
}
