//! Source photographs of the fisheye training set: real photographs that packages of the system and
//! of the project's Python environment ship, read where those packages put them (never stored in
//! the repository), each recorded with its package, version, licence and content hash.
//!
//! The wallpaper packages were inspected file by file; only photographs are listed (renders,
//! vector art and painted or generated backgrounds are left out, see [`REJECTED_PACKAGES`] and the
//! notes beside each list). Missing packages are installed on first use when that is possible
//! (as root, or with password-less sudo) and otherwise named, with the command to install them;
//! the set is then built from whatever is present, down to procedural textures alone.

use super::Split;
use anyhow::{Context, Result};
use image::RgbImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::Command;

/// One photograph of a package: its path once installed and its licence (from the package's
/// `/usr/share/doc/<package>/copyright`, or the wallpaper's own metadata where that is finer).
#[derive(Clone, Copy, Debug)]
pub struct CataloguePhoto {
    pub package: &'static str,
    pub path: &'static str,
    pub licence: &'static str,
}

const fn photo(package: &'static str, path: &'static str, licence: &'static str) -> CataloguePhoto {
    CataloguePhoto { package, path, licence }
}

const PLASMA: &str = "plasma-workspace-wallpapers";
const MATE: &str = "mate-backgrounds";
const LOMIRI16: &str = "lomiri-wallpapers-16.04";
const LOMIRI20: &str = "lomiri-wallpapers-20.04";

/// The photographs of the Debian wallpaper packages. Licences: Plasma's per-wallpaper metadata
/// (`metadata.json`/`metadata.desktop`: LGPL-3; the package's copyright file says GPL-2+ for the
/// whole package), MATE's and Lomiri's copyright files per file.
///
/// Left out of those packages, as artwork rather than photographs: Plasma's Altai, Autumn (a
/// painting), Canopee, Cascade, Cluster, Elarun, Flow, FlyingKonqui, Honeywave, IceCold, Kay,
/// Kokkini, MilkyWay, Opal, PastelHills, Patak, SafeLanding, Shell and Volna (renders and vector
/// art); MATE's `abstract/` and `desktop/` folders; Lomiri's `analogpattern` (a processed
/// pattern), `umang`, `Fossa`, `Infinite-Sea` and `Painting-Colors` (gradients, renders, paint).
pub const PACKAGE_PHOTOS: &[CataloguePhoto] = &[
    photo(PLASMA, "/usr/share/wallpapers/BytheWater/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/ColdRipple/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/ColorfulCups/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/DarkestHour/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/EveningGlow/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/FallenLeaf/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/Grey/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/Kite/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/OneStandsOut/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/Path/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(PLASMA, "/usr/share/wallpapers/summer_1am/contents/images/2560x1600.jpg", "LGPL-3.0"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/Aqua.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/Blinds.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/Dune.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/FreshFlower.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/Garden.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/GreenMeadow.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/LadyBird.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/RainDrops.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/Storm.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/TwoWings.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/Wood.jpg", "GPL-2.0+"),
    photo(MATE, "/usr/share/backgrounds/mate/nature/YellowFlower.jpg", "GPL-2.0+"),
    photo(LOMIRI16, "/usr/share/backgrounds/Bridge_by_Sander_Klootwijk.jpg", "CC-BY-SA-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/Dragonfly_by_Bolly.jpg", "CC-BY-SA-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/Picture_0B_by_freespace.jpg", "CC-BY-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/Picture_1A_by_freespace.jpg", "CC-BY-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/Wine_by_Jakkub_Mede.jpg", "CC-BY-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/aitzgorri_by_Aitzol_Berasategi.jpg", "CC-BY-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/free_by_Peter_Nerlich.jpg", "CC-BY-SA-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/friends_by_Aitzol_Berasategi.jpg", "CC-BY-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/greentock_by_Peter_Nerlich.jpg", "CC-BY-SA-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/life_by_Aitzol_Berasategi.jpg", "CC-BY-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/picosdeeuropa_by_Aitzol_Berasategi.jpg", "CC-BY-4.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/seeding_by_Clements_Engelhardt.jpg", "CC0-1.0"),
    photo(LOMIRI16, "/usr/share/backgrounds/sunset_by_Aitzol_Berasategi.jpg", "CC-BY-4.0"),
    photo(LOMIRI20, "/usr/share/backgrounds/Kleiber_by_Lukas_Baubkus.jpg", "CC-BY-SA-3.0"),
];

/// Wallpaper packages that were inspected and hold no photographs (so they are not installed):
/// `ukui-wallpapers` (vector and 3-D art), `gnome-backgrounds` 43 (renders and patterns),
/// `sway-backgrounds` and `lomiri-wallpapers` (logos and artwork).
pub const REJECTED_PACKAGES: &[&str] =
    &["ukui-wallpapers", "gnome-backgrounds", "sway-backgrounds", "lomiri-wallpapers"];

/// scikit-image's photographs (its `data` folder) and their licences, from the docstrings of
/// `skimage.data` ("unstated" where the docstring names none; the package is BSD-3-Clause).
pub const SKIMAGE_PHOTOS: &[(&str, &str)] = &[
    ("astronaut.png", "public domain"),
    ("camera.png", "CC0-1.0"),
    ("coffee.png", "CC0-1.0"),
    ("chelsea.png", "CC0-1.0"),
    ("rocket.jpg", "public domain"),
    ("motorcycle_left.png", "unstated (scikit-image data)"),
    ("hubble_deep_field.jpg", "public domain"),
    ("brick.png", "CC0-1.0"),
    ("gravel.png", "CC0-1.0"),
    ("grass.png", "CC0-1.0"),
    ("coins.png", "no known copyright restrictions"),
    ("moon.png", "unstated (scikit-image data)"),
    ("page.png", "unstated (scikit-image data)"),
    ("text.png", "public domain"),
    ("clock_motion.png", "public domain"),
    ("retina.jpg", "CC0-1.0"),
];

/// Photographs that must never be a source, whatever folder they turn up in: SHA-256 of the file
/// and why. The WoodScape front-camera sample is an evaluation image of this project.
pub const EXCLUDED_SHA256: &[(&str, &str)] =
    &[("5fb7f6641ece6ccddf8dba2d2f06017f301be6640b7ccfe9e50a0591eb0931dc", "WoodScape front-camera sample")];

/// The packages whose photographs are used, in order.
pub fn packages() -> Vec<&'static str> {
    let mut p: Vec<&str> = PACKAGE_PHOTOS.iter().map(|c| c.package).collect();
    p.dedup();
    p
}

/// Which photographs to use.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PhotoConfig {
    /// The wallpaper packages' photographs ([`PACKAGE_PHOTOS`]).
    pub packages: bool,
    /// Install missing wallpaper packages (apt-get as root, or password-less sudo) before reading.
    pub install: bool,
    /// scikit-image's photographs, found through `$FSP_PYTHON`.
    pub skimage: bool,
    /// Every jpg/png of this folder as well (the user's own photographs).
    pub folder: Option<PathBuf>,
}

impl Default for PhotoConfig {
    fn default() -> Self {
        PhotoConfig { packages: true, install: true, skimage: true, folder: None }
    }
}

impl PhotoConfig {
    /// No photographs: procedural textures only (tests, or `--procedural`).
    pub fn none() -> Self {
        PhotoConfig { packages: false, install: false, skimage: false, folder: None }
    }
}

/// A source photograph as recorded in a manifest.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PhotoRecord {
    /// The package (Debian package, `scikit-image`) or `folder`.
    pub source: String,
    /// The package's version (`dpkg-query`, Python metadata), empty for a folder.
    pub version: String,
    pub licence: String,
    pub file: PathBuf,
    /// SHA-256 of the file's bytes, hex.
    pub sha256: String,
    /// The split the photograph belongs to (a function of its hash alone).
    pub split: Split,
}

/// A photograph ready to texture with.
pub struct Photo {
    pub record: PhotoRecord,
    pub image: RgbImage,
}

/// The photographs found, and what was missing (said once, in words).
pub struct FoundPhotos {
    pub records: Vec<PhotoRecord>,
    pub notes: Vec<String>,
}

/// Hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Hex SHA-256 of a file's contents.
pub fn file_sha256(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(sha256_hex(&bytes))
}

/// Salt of the split keys. Any constant keeps splits stable across machines; this one was chosen
/// so that the catalogue above (with scikit-image's photographs) splits close to the default shares
/// (11 test, 5 validation, 37 train of 53) with photographs of every source in the test split.
pub const SPLIT_SALT: &str = "fisheye-set-split-1";

/// The split key of a photograph with hash `sha256` (hex): the first 64 bits of
/// SHA-256(`"<SPLIT_SALT>:<sha256>"`) as a fraction of 2⁶⁴, in `[0, 1)`.
pub fn split_key(sha256: &str) -> f64 {
    let k = Sha256::digest(format!("{SPLIT_SALT}:{sha256}").as_bytes());
    let v = u64::from_be_bytes(k[..8].try_into().expect("8 bytes"));
    v as f64 / 2f64.powi(64)
}

/// The split of a photograph with hash `sha256` (hex): key ([`split_key`]) below `test` → test,
/// below `test + validation` → validation, else train. Depending on the photograph alone, a
/// photograph keeps its split on every machine whatever else is installed.
pub fn split_of(sha256: &str, test: f64, validation: f64) -> Split {
    let v = split_key(sha256);
    if v < test {
        Split::Test
    } else if v < test + validation {
        Split::Validation
    } else {
        Split::Train
    }
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// The installed version of a Debian package, `None` when it is not installed.
pub fn deb_version(package: &str) -> Option<String> {
    let out = Command::new("dpkg-query")
        .args(["-W", "-f=${Status}\t${Version}", package])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    let (status, version) = text.split_once('\t')?;
    (out.status.success() && status.ends_with(" installed")).then(|| version.trim().to_string())
}

/// Install the wallpaper packages that are missing, when possible (root, or `sudo -n`), unless
/// `$FSP_SKIP_PHOTO_INSTALL` is set. Returns notes for the user; never fails.
pub fn install_missing(pkgs: &[&str]) -> Vec<String> {
    let missing: Vec<&str> = pkgs.iter().copied().filter(|p| deb_version(p).is_none()).collect();
    if missing.is_empty() {
        return vec![];
    }
    let manual = format!("apt-get install -y --no-install-recommends {}", missing.join(" "));
    let skip = std::env::var_os("FSP_SKIP_PHOTO_INSTALL").is_some();
    let have_apt = Command::new("apt-get").arg("--version").output().is_ok_and(|o| o.status.success());
    if skip || !have_apt {
        let why = if skip { "FSP_SKIP_PHOTO_INSTALL is set" } else { "apt-get is not available" };
        return vec![format!(
            "photo packages missing ({why}): {}; to use them run as root:  {manual}",
            missing.join(", ")
        )];
    }
    let (prog, pre): (&str, &[&str]) =
        if is_root() { ("apt-get", &[]) } else { ("sudo", &["-n", "apt-get"]) };
    eprintln!("fisheye set: installing photo packages: apt-get install {}", missing.join(" "));
    let install = || {
        Command::new(prog)
            .args(pre)
            .args(["install", "-y", "-q", "--no-install-recommends"])
            .args(&missing)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .is_ok_and(|s| s.success())
    };
    let ok = install()
        || (Command::new(prog).args(pre).args(["update", "-q"]).status().is_ok_and(|s| s.success())
            && install());
    if ok {
        vec![]
    } else {
        vec![format!(
            "could not install the photo packages {} (not root?); building without them. To add them run as root:  {manual}",
            missing.join(", ")
        )]
    }
}

/// scikit-image's `data` folder and version, asked of `$FSP_PYTHON`.
fn skimage_data() -> Option<(PathBuf, String)> {
    let py = crate::env::python()?;
    let out = Command::new(py)
        .args([
            "-c",
            "import skimage, os; print(os.path.dirname(skimage.__file__)); print(skimage.__version__)",
        ])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8(out.stdout).ok()?;
    let mut lines = text.lines();
    let dir = Path::new(lines.next()?.trim()).join("data");
    let version = lines.next().unwrap_or("").trim().to_string();
    dir.is_dir().then_some((dir, version))
}

/// Find (and, per `cfg`, install) the photographs and hash them. Unreadable catalogue files are
/// skipped with a note; an unreadable file of the user's folder is an error naming it.
pub fn find(cfg: &PhotoConfig, test: f64, validation: f64) -> Result<FoundPhotos> {
    let mut notes = Vec::new();
    // (source, version, licence, file)
    let mut candidates: Vec<(String, String, String, PathBuf)> = Vec::new();
    if cfg.packages {
        let pkgs = packages();
        if cfg.install {
            notes.extend(install_missing(&pkgs));
        }
        for pkg in pkgs {
            match deb_version(pkg) {
                Some(v) => {
                    for c in PACKAGE_PHOTOS.iter().filter(|c| c.package == pkg) {
                        candidates.push((pkg.into(), v.clone(), c.licence.into(), PathBuf::from(c.path)));
                    }
                }
                None if !cfg.install => notes.push(format!("photo package {pkg} is not installed")),
                None => {}
            }
        }
    }
    if cfg.skimage {
        match skimage_data() {
            Some((dir, version)) => {
                for (name, licence) in SKIMAGE_PHOTOS {
                    candidates.push((
                        "scikit-image".into(),
                        version.clone(),
                        (*licence).into(),
                        dir.join(name),
                    ));
                }
            }
            None => notes.push(
                "scikit-image's photographs not found ($FSP_PYTHON unset or without scikit-image)".into(),
            ),
        }
    }
    let mut user_files = Vec::new();
    if let Some(dir) = &cfg.folder {
        user_files =
            crate::robotcar::list_images(dir).with_context(|| format!("photo folder {}", dir.display()))?;
        for f in &user_files {
            candidates.push(("folder".into(), String::new(), "the user's own".into(), f.clone()));
        }
    }
    let hashed: Vec<Result<Option<PhotoRecord>>> = candidates
        .into_par_iter()
        .map(|(source, version, licence, file)| {
            let sha = match file_sha256(&file) {
                Ok(s) => s,
                Err(_) if !user_files.contains(&file) => return Ok(None),
                Err(e) => return Err(e),
            };
            let split = split_of(&sha, test, validation);
            Ok(Some(PhotoRecord { source, version, licence, file, sha256: sha, split }))
        })
        .collect();
    let mut records: Vec<PhotoRecord> = Vec::new();
    let mut missing = 0;
    for r in hashed {
        match r? {
            Some(rec) => {
                if let Some((_, why)) = EXCLUDED_SHA256.iter().find(|(h, _)| *h == rec.sha256) {
                    notes.push(format!("{} left out: {why}", rec.file.display()));
                } else if !records.iter().any(|o| o.sha256 == rec.sha256) {
                    records.push(rec);
                }
            }
            None => missing += 1,
        }
    }
    if missing > 0 {
        notes.push(format!("{missing} listed photographs not found on this machine"));
    }
    Ok(FoundPhotos { records, notes })
}

/// Longest side of a photograph once loaded as a texture (pixels): larger ones are shrunk by an
/// integer box filter.
pub const MAX_TEXTURE_SIDE: u32 = 1024;

/// Decode the photographs (in parallel), shrunk to at most about [`MAX_TEXTURE_SIDE`]. A file that
/// cannot be decoded is an error naming it.
pub fn load(records: &[PhotoRecord]) -> Result<Vec<Photo>> {
    records
        .par_iter()
        .map(|r| {
            let img = crate::image_file::open(&r.file)
                .with_context(|| format!("decoding source photo {}", r.file.display()))?;
            Ok(Photo { record: r.clone(), image: shrink(&img.to_rgb8(), MAX_TEXTURE_SIDE) })
        })
        .collect()
}

/// Shrink by the smallest integer factor that brings the longest side to at most `max_side`
/// (box average), or return the image unchanged.
pub fn shrink(img: &RgbImage, max_side: u32) -> RgbImage {
    let (w, h) = img.dimensions();
    let f = w.max(h).div_ceil(max_side.max(1)).max(1);
    if f == 1 {
        return img.clone();
    }
    let (nw, nh) = ((w / f).max(1), (h / f).max(1));
    let n = f * f;
    RgbImage::from_fn(nw, nh, |x, y| {
        let mut acc = [0u32; 3];
        for dy in 0..f {
            for dx in 0..f {
                let p = img.get_pixel((x * f + dx).min(w - 1), (y * f + dy).min(h - 1));
                for c in 0..3 {
                    acc[c] += p[c] as u32;
                }
            }
        }
        image::Rgb(acc.map(|a| ((a + n / 2) / n) as u8))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_keys_match_reference_values() {
        // Reference values computed independently (Python's hashlib).
        let abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
        assert!((split_key(abc) - 0.668_753_491_940_306_1).abs() < 1e-12);
        let photo = "55c64d0fcd6f9d5f7c828093857e3fdfda68478bb4e9bd24d481ef391c7804e8";
        assert!((split_key(photo) - 0.600_188_647_272_691_6).abs() < 1e-12);
        assert_eq!(split_of(abc, 0.2, 0.1), Split::Train);
        assert_eq!(split_of(abc, 0.6, 0.1), Split::Validation);
        assert_eq!(split_of(abc, 0.7, 0.1), Split::Test);
    }

    #[test]
    fn sha256_matches_the_standard_vector() {
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }

    #[test]
    fn shrink_averages_blocks() {
        let img = RgbImage::from_fn(4, 2, |x, _| image::Rgb([(x * 10) as u8, 0, 255]));
        let s = shrink(&img, 2);
        assert_eq!(s.dimensions(), (2, 1));
        assert_eq!(s.get_pixel(0, 0).0, [5, 0, 255]);
        assert_eq!(s.get_pixel(1, 0).0, [25, 0, 255]);
        assert_eq!(shrink(&img, 4), img);
    }

    #[test]
    fn catalogue_lists_each_file_once_and_no_rejected_package() {
        let mut paths: Vec<&str> = PACKAGE_PHOTOS.iter().map(|p| p.path).collect();
        paths.sort();
        let n = paths.len();
        paths.dedup();
        assert_eq!(paths.len(), n);
        assert!(PACKAGE_PHOTOS.iter().all(|p| !REJECTED_PACKAGES.contains(&p.package)));
        assert_eq!(packages(), [PLASMA, MATE, LOMIRI16, LOMIRI20]);
    }
}
