//! The fisheye training set: splits that never share a photograph or a scene seed, the sealed test
//! split beside it (the test split's photographs, scene seeds and textures of no other split), the
//! evaluation photograph kept out, the real loaders reading what the builder wrote, and reuse by
//! marker.

use datasets::fisheye_set::photos::{self, PhotoConfig, PhotoRecord};
use datasets::fisheye_set::{self, DataSummary, FisheyeSetConfig, Split};
use datasets::robotcar::{list_images, ImageKind};
use datasets::samples::{robotcar_set, Outcome};
use fisheye_camera::Camera;
use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The shared WoodScape photograph, or `None` after a visible skip of the WoodScape part (a failure
/// under `CI=true`).
fn woodscape_photo() -> Option<PathBuf> {
    test_support::require_fixture("woodscape/front.jpg")
}

/// A folder of `n` distinct made-up "photographs" (random blocks), plus the WoodScape photograph
/// when present (which the builder must leave out).
fn photo_folder(dir: &Path, n: usize) -> Option<String> {
    std::fs::create_dir_all(dir).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for k in 0..n {
        let c: Vec<[u8; 3]> = (0..64).map(|_| rng.random()).collect();
        let img = RgbImage::from_fn(96, 80, |x, y| Rgb(c[((y / 10) * 8 + x / 12) as usize % 64]));
        img.save(dir.join(format!("photo_{k:02}.png"))).unwrap();
    }
    let ws = woodscape_photo()?;
    std::fs::copy(&ws, dir.join("zz_front.jpg")).unwrap();
    Some(photos::file_sha256(&ws).unwrap())
}

fn manifest(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn records(m: &Value) -> Vec<PhotoRecord> {
    serde_json::from_value(m["photos"].clone()).unwrap()
}

#[test]
fn splits_share_no_photograph_and_no_scene_seed() {
    let d = tempfile::tempdir().unwrap();
    let woodscape = photo_folder(&d.path().join("photos"), 24);
    let mut cfg = FisheyeSetConfig::tiny(3);
    cfg.photos = PhotoConfig { folder: Some(d.path().join("photos")), ..PhotoConfig::none() };
    // Large shares so that every split gets photographs from 24.
    (cfg.test_fraction, cfg.validation_fraction) = (0.3, 0.3);
    let root = d.path().join("set");
    let (paths, outcome) = fisheye_set::ensure(&root, &cfg).unwrap();
    assert_eq!(outcome, Outcome::Built);

    let mut owner: BTreeMap<String, Split> = BTreeMap::new();
    let mut seeds: BTreeMap<u64, Split> = BTreeMap::new();
    let mut photos_total = 0;
    for s in Split::ALL {
        let sp = paths.split(s);
        let m = manifest(&sp.manifest);
        assert_eq!(m["split"], s.as_str());
        let recs = records(&m);
        assert!(!recs.is_empty(), "{} split got no photograph", s.as_str());
        photos_total += recs.len();
        for r in &recs {
            assert_eq!(r.split, s);
            // The recorded hash is the file's, and its split follows from it.
            assert_eq!(photos::file_sha256(&r.file).unwrap(), r.sha256);
            assert_eq!(photos::split_of(&r.sha256, 0.3, 0.3), s);
            if let Some(prev) = owner.insert(r.sha256.clone(), s) {
                panic!("photograph {} in both {prev:?} and {s:?}", r.file.display());
            }
            if let Some(ws) = &woodscape {
                assert_ne!(&r.sha256, ws, "the WoodScape photograph is in the {} split", s.as_str());
            }
        }
        let images = m["images"].as_array().unwrap();
        assert_eq!(images.len(), cfg.split(s).count);
        assert_eq!(list_images(&sp.images).unwrap().len(), cfg.split(s).count);
        for im in images {
            let seed = im["scene_seed"].as_u64().unwrap();
            if let Some(prev) = seeds.insert(seed, s) {
                panic!("scene seed {seed} in both {prev:?} and {s:?}");
            }
            // Every photograph a picture shows is one of its own split's.
            for k in im["photos"].as_array().unwrap() {
                assert!((k.as_u64().unwrap() as usize) < recs.len());
            }
            assert!(sp.images.join(im["file"].as_str().unwrap()).is_file());
        }
    }
    assert_eq!(photos_total, 24, "every made-up photograph in exactly one split");
    // Photographs really are on the pictures: some picture of the train split shows one.
    let train = manifest(&paths.train.manifest);
    assert!(train["images"]
        .as_array()
        .unwrap()
        .iter()
        .any(|im| !im["photos"].as_array().unwrap().is_empty()));

    // Summaries for reports: the count and the manifest's hash.
    let sum = paths.train.summary().unwrap();
    assert_eq!((sum.name.as_str(), sum.count), ("fisheye-set/train", 6));
    assert_eq!(
        sum.manifest_sha256.as_deref(),
        Some(photos::file_sha256(&paths.train.manifest).unwrap().as_str())
    );
    assert_eq!(DataSummary::of_folder(&paths.train.images).unwrap(), sum);
    let counts: Vec<usize> = paths.summaries().unwrap().iter().map(|s| s.count).collect();
    assert_eq!(counts, [6, 2, 3]);
    let other = DataSummary::of_folder(&d.path().join("photos")).unwrap();
    assert_eq!((other.count, other.manifest_sha256), (24 + woodscape.is_some() as usize, None));

    // Reused while nothing changed; rebuilt into another folder, byte for byte the same.
    assert_eq!(fisheye_set::ensure(&root, &cfg).unwrap().1, Outcome::Reused);
    let again = fisheye_set::build(&d.path().join("again"), &cfg).unwrap();
    for s in Split::ALL {
        let (a, b) =
            (list_images(&paths.split(s).images).unwrap(), list_images(&again.split(s).images).unwrap());
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap(), "{}", x.display());
        }
    }
    assert!(datasets::samples::is_sample_data(&paths.test.images));

    the_sealed_split_shares_nothing_but_test_photographs(&root, &cfg, &paths);
}

/// The procedural texture seeds of a split's manifest.
fn texture_seeds(m: &Value) -> BTreeSet<u64> {
    m["procedural_textures"].as_array().unwrap().iter().map(|t| t["seed"].as_u64().unwrap()).collect()
}

/// Every file under `dir` with its contents.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// The sealed test split of the set at `root`: built beside it without touching it, from the test
/// split's photographs only, with no scene seed or procedural texture of any other split.
fn the_sealed_split_shares_nothing_but_test_photographs(
    root: &Path,
    cfg: &FisheyeSetConfig,
    paths: &fisheye_set::FisheyeSetPaths,
) {
    let before = tree(root);
    let (sealed, outcome) = fisheye_set::ensure_sealed(root, cfg).unwrap();
    assert_eq!(outcome, Outcome::Built);
    assert_eq!(sealed, paths.sealed);
    assert!(sealed.dir.starts_with(fisheye_set::sealed_root(root)) && !sealed.dir.starts_with(root));
    assert_eq!(tree(root), before, "building the sealed split changed the set's folder");
    assert_eq!(fisheye_set::ensure(root, cfg).unwrap().1, Outcome::Reused, "the set is still current");
    assert_eq!(fisheye_set::ensure_sealed(root, cfg).unwrap().1, Outcome::Reused);

    let m = manifest(&sealed.manifest);
    assert_eq!((m["split"].as_str(), m["name"].as_str()), (Some("sealed"), Some("fisheye-set/sealed")));
    let split_manifest = |s: Split| manifest(&paths.split(s).manifest);
    // Photographs: the test split's, every one of them, and none of training or validation.
    let hashes = |m: &Value| -> BTreeSet<String> { records(m).into_iter().map(|r| r.sha256).collect() };
    let mine = hashes(&m);
    assert!(!mine.is_empty(), "the sealed split got no photograph");
    assert!(records(&m).iter().all(|r| r.split == Split::Test));
    assert_eq!(mine, hashes(&split_manifest(Split::Test)));
    for s in [Split::Train, Split::Validation] {
        assert!(mine.is_disjoint(&hashes(&split_manifest(s))), "a {} photograph is sealed", s.as_str());
    }
    // Scene seeds and procedural textures: shared with no split at all.
    let seeds = |m: &Value| -> BTreeSet<u64> {
        m["images"].as_array().unwrap().iter().map(|im| im["scene_seed"].as_u64().unwrap()).collect()
    };
    assert_eq!(seeds(&m).len(), cfg.sealed.count);
    assert_eq!(texture_seeds(&m).len(), cfg.procedural_textures);
    for s in Split::ALL {
        let other = split_manifest(s);
        assert!(seeds(&m).is_disjoint(&seeds(&other)), "a scene seed of the {} split is sealed", s.as_str());
        assert!(
            texture_seeds(&m).is_disjoint(&texture_seeds(&other)),
            "a procedural texture of the {} split is sealed",
            s.as_str()
        );
    }
    // Its pictures differ from the development split's, and it reads back as RobotCar data.
    let (a, b) = (list_images(&sealed.images).unwrap(), list_images(&paths.test.images).unwrap());
    assert_eq!(a.len(), cfg.sealed.count);
    assert!(a.iter().all(|x| b.iter().all(|y| std::fs::read(x).unwrap() != std::fs::read(y).unwrap())));
    assert_eq!(sealed.folder().unwrap().images.len(), cfg.sealed.count);
    // Which split a folder is, whatever path it was given by.
    assert_eq!(fisheye_set::split_of_folder(&sealed.images), Some(Split::Sealed));
    assert_eq!(fisheye_set::split_of_folder(&paths.test.images), Some(Split::Test));
    assert_eq!(fisheye_set::split_of_folder(&paths.train.images), Some(Split::Train));
    assert_eq!(fisheye_set::split_of_folder(root), None);
    let sum = sealed.summary().unwrap();
    assert_eq!((sum.name.as_str(), sum.count), ("fisheye-set/sealed", cfg.sealed.count));
    assert!(datasets::samples::is_sample_data(&sealed.images));
}

#[test]
fn the_test_split_reads_back_as_robotcar_data_and_train_as_plain_images() {
    let d = tempfile::tempdir().unwrap();
    let cfg = FisheyeSetConfig::tiny(1);
    let paths = fisheye_set::build(&d.path().join("set"), &cfg).unwrap();
    assert_eq!(paths.test.kind, ImageKind::BayerRggb);
    let folder = paths.test.folder().unwrap();
    assert_eq!(folder.images.len(), 3);
    // The camera fitted to the written LUT is the rendering camera.
    let truth = robotcar_set::sample_camera(96).unwrap();
    let fit = &folder.camera;
    assert_eq!(fit.size(), [96, 96]);
    for px in [[48.0, 48.0], [70.0, 30.0], [10.0, 50.0]] {
        let (a, b) = (truth.unproject(px).unwrap(), fit.unproject(px).unwrap());
        let ang = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0).acos();
        assert!(ang < 0.01, "ray at {px:?} off by {ang} rad");
    }
    let bases = folder.load(&folder.images, &[64]).unwrap();
    assert!(bases.iter().all(|b| b.images[0].dimensions() == (64, 64)));
    // Pictures differ from one another and have content inside the lens circle.
    assert_ne!(bases[0].images[0], bases[1].images[0]);
    let train = paths.train.folder().unwrap();
    assert_eq!(train.kind, ImageKind::Plain);
    assert_eq!(train.camera.size(), [64, 64]);
    let img = image::open(&train.images[0]).unwrap().to_luma8();
    assert_eq!(img.get_pixel(0, 0)[0], 0, "outside the image circle is dark");
    let centre = img.get_pixel(32, 32)[0];
    assert!(centre > 0, "inside the image circle is lit");
}

#[test]
fn a_user_camera_sets_the_size_and_bad_camera_files_are_named() {
    let d = tempfile::tempdir().unwrap();
    let cam =
        fisheye_camera::FisheyeCamera::new(&[331.5, -24.0, 41.0, -6.5], [642.25, 478.375], 1.0, [1280, 966])
            .unwrap();
    let cam_file = d.path().join("cam.json");
    fisheye_camera::io::write_camera_json(&cam_file, &cam, &Default::default()).unwrap();
    let mut cfg = FisheyeSetConfig::tiny(2);
    cfg.camera = Some(cam_file);
    cfg.train.count = 2;
    let paths = fisheye_set::build(&d.path().join("set"), &cfg).unwrap();
    let img = image::open(&list_images(&paths.train.images).unwrap()[0]).unwrap();
    assert_eq!((img.width(), img.height()), (85, 64));
    let written = fisheye_camera::io::load_camera(&paths.train.camera).unwrap();
    assert_eq!(written.size(), [85, 64]);
    // The Bayer test split of a user camera still reads back through the LUT fit.
    assert_eq!(paths.test.folder().unwrap().images.len(), 3);

    let bad = d.path().join("bad.json");
    std::fs::write(&bad, "{\"model\": \"radial_poly\"}").unwrap();
    cfg.camera = Some(bad.clone());
    let e = fisheye_set::build(&d.path().join("set2"), &cfg).unwrap_err();
    assert!(format!("{e:#}").contains("bad.json"), "{e:#}");
    assert!(!d.path().join("set2").exists());
}

/// The photographs this machine would use (packages installed here, scikit-image through
/// `$FSP_PYTHON`), hashed: no photograph in two splits, the WoodScape photograph in none.
#[test]
fn the_machines_photographs_split_by_hash_without_the_woodscape_photo() {
    let cfg = PhotoConfig { install: false, ..PhotoConfig::default() };
    let found = photos::find(&cfg, 0.2, 0.1).unwrap();
    eprintln!("{} photographs found; {:?}", found.records.len(), found.notes);
    let mut by_split: BTreeMap<Split, BTreeSet<&str>> = BTreeMap::new();
    for r in &found.records {
        assert_eq!(photos::split_of(&r.sha256, 0.2, 0.1), r.split);
        by_split.entry(r.split).or_default().insert(&r.sha256);
    }
    let all: BTreeSet<&str> = found.records.iter().map(|r| r.sha256.as_str()).collect();
    assert_eq!(all.len(), found.records.len(), "a photograph listed twice");
    assert_eq!(by_split.values().map(BTreeSet::len).sum::<usize>(), all.len());
    if let Some(ws) = woodscape_photo() {
        let h = photos::file_sha256(&ws).unwrap();
        assert!(
            photos::EXCLUDED_SHA256.iter().any(|(x, _)| *x == h),
            "the exclusion list lacks the WoodScape photo"
        );
        assert!(!all.contains(h.as_str()));
    }
}

#[test]
fn an_undecodable_photograph_is_named_and_nothing_is_left_behind() {
    let d = tempfile::tempdir().unwrap();
    let photos_dir = d.path().join("photos");
    photo_folder(&photos_dir, 2);
    std::fs::write(photos_dir.join("broken.png"), b"not a png at all").unwrap();
    let mut cfg = FisheyeSetConfig::tiny(4);
    cfg.photos = PhotoConfig { folder: Some(photos_dir), ..PhotoConfig::none() };
    let root = d.path().join("set");
    let e = fisheye_set::ensure(&root, &cfg).unwrap_err();
    assert!(format!("{e:#}").contains("broken.png"), "{e:#}");
    assert!(!root.exists());
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1, "a temporary folder was left behind");
}
