//! The sample builders produce exactly the real layouts: the loaders read them back.

use datasets::hpatches;
use datasets::robotcar::FisheyeFolder;
use datasets::samples::{self, robotcar_set, Outcome, SampleConfig, SamplePaths};
use datasets::Subset;
use fisheye_camera::Camera;
use std::sync::OnceLock;
use warp_lut::{Homography, ImageMapping, PixelMapBuf};

/// One tiny sample set shared by the tests of this file (built once).
fn tiny() -> &'static (tempfile::TempDir, SamplePaths) {
    static SET: OnceLock<(tempfile::TempDir, SamplePaths)> = OnceLock::new();
    SET.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        let (paths, outcome) = samples::ensure(&d.path().join("samples"), &SampleConfig::tiny(7)).unwrap();
        assert_eq!(outcome, Outcome::Built);
        (d, paths)
    })
}

#[test]
fn hpatches_samples_load_with_six_images_and_five_homographies() {
    let (_, paths) = tiny();
    let seqs = hpatches::load_sequences(&paths.hpatches).unwrap();
    let names: Vec<&str> = seqs.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["i_sample_0", "i_sample_1", "v_sample_0", "v_sample_1"]);
    for s in &seqs {
        for n in 1..=6 {
            assert!(s.image_path(n).is_file());
        }
        assert_eq!(s.homographies.len(), 5);
        if s.subset == Subset::Illumination {
            assert!(s.homographies.iter().all(|h| (h - nalgebra::Matrix3::identity()).abs().max() < 1e-12));
        } else {
            assert!(s.homographies.iter().all(|h| (h - nalgebra::Matrix3::identity()).abs().max() > 1e-3));
        }
    }
    let pairs = hpatches::load_pairs(&seqs, [40, 30], hpatches::ResizeMode::Stretch).unwrap();
    assert_eq!(pairs.len(), 20);
    assert!(pairs.iter().all(|p| p.image_a.dimensions() == (40, 30) && p.image_b.dimensions() == (40, 30)));
}

/// Mean |image_b − image_a warped by H| over the pixels whose preimage lies inside image_a.
fn warp_error(p: &hpatches::Pair, h: &nalgebra::Matrix3<f64>) -> f64 {
    let m: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| h[(i, j)]));
    let hom =
        Homography::new(m, [p.image_a.width(), p.image_a.height()], [p.image_b.width(), p.image_b.height()])
            .unwrap();
    let map = PixelMapBuf::warp_map(&hom);
    let warped = warp_lut::remap_u8(&p.image_a, map.view());
    let (mut sum, mut n) = (0.0, 0usize);
    for (x, y, q) in p.image_b.enumerate_pixels() {
        let Some(a) = hom.inverse([x as f64, y as f64]) else { continue };
        // Stay one pixel clear of the border, where bilinear blends with the zero outside.
        if a[0] >= 1.0
            && a[1] >= 1.0
            && a[0] <= p.image_a.width() as f64 - 2.0
            && a[1] <= p.image_a.height() as f64 - 2.0
        {
            sum += (q[0] as f64 - warped[(x, y)][0] as f64).abs();
            n += 1;
        }
    }
    assert!(n > 100, "too few overlapping pixels");
    sum / n as f64
}

#[test]
fn hpatches_sample_homographies_explain_the_images_after_resizing() {
    let (_, paths) = tiny();
    let seqs = hpatches::load_sequences(&paths.hpatches).unwrap();
    for s in seqs.iter().filter(|s| s.subset == Subset::Viewpoint) {
        for n in [2, 6] {
            let p = hpatches::load_pair(s, n, [64, 48], hpatches::ResizeMode::Stretch).unwrap();
            let good = warp_error(&p, &p.h);
            let wrong = warp_error(&p, &nalgebra::Matrix3::identity());
            assert!(
                good < 6.0 && good * 2.0 < wrong,
                "{} pair 1-{n}: error {good} with H, {wrong} without",
                s.name
            );
        }
    }
}

#[test]
fn robotcar_samples_load_and_the_fit_recovers_the_rendering_camera() {
    let (_, paths) = tiny();
    let cfg = SampleConfig::tiny(7).robotcar;
    let folder =
        FisheyeFolder::robotcar(&paths.robotcar_images, &paths.robotcar_models, paths.robotcar_camera)
            .unwrap();
    assert_eq!(folder.images.len(), cfg.frames);
    let names: Vec<String> =
        folder.images.iter().map(|p| p.file_stem().unwrap().to_string_lossy().into()).collect();
    assert!(names.windows(2).all(|w| w[0].parse::<u64>().unwrap() < w[1].parse::<u64>().unwrap()));
    for p in &folder.images {
        let img = image::open(p).unwrap();
        assert_eq!(img.color(), image::ColorType::L8, "raw Bayer PNGs are 8-bit single-channel");
        assert_eq!((img.width(), img.height()), (cfg.side, cfg.side));
    }
    // The fitted camera agrees with the rendering camera over the LUT's field (θ ≤ 55°).
    let truth = robotcar_set::sample_camera(cfg.side).unwrap();
    assert_eq!(folder.camera.size(), truth.size());
    let fit = folder.fit.as_ref().unwrap();
    assert!(fit.rms_px < 0.05, "fit RMS {} px", fit.rms_px);
    for i in 0..=20 {
        let theta = (55.0f64 * i as f64 / 20.0).to_radians();
        for phi in [0.3f64, 2.0, 4.1] {
            let ray = [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()];
            let (a, b) = (folder.camera.project(ray).unwrap(), truth.project(ray).unwrap());
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 0.05, "θ = {theta}: fitted {a:?}, true {b:?}");
        }
    }
    // The loader reads them at the requested sizes; the lens surround is black, the centre is not.
    let bases = folder.load(&folder.images, &[64, 32]).unwrap();
    assert_eq!(bases.len(), cfg.frames);
    let img = &bases[0].images[0];
    assert_eq!(img.dimensions(), (64, 64));
    assert_eq!(img[(0, 0)][0], 0, "corner beyond the lens circle");
    let centre: f64 =
        (28..36).flat_map(|y| (28..36).map(move |x| (x, y))).map(|(x, y)| img[(x, y)][0] as f64).sum();
    assert!(centre > 64.0 * 10.0, "the scene is visible in the centre");
    // The camera file beside it is the rendering camera.
    let cam = fisheye_camera::io::load_camera(&paths.camera).unwrap();
    assert_eq!(cam, truth);
}

#[test]
fn built_once_rebuilt_when_seed_changes_and_deterministic() {
    let d = tempfile::tempdir().unwrap();
    let root = d.path().join("s");
    let mut cfg = SampleConfig::tiny(3);
    cfg.robotcar.frames = 2;
    assert_eq!(samples::ensure(&root, &cfg).unwrap().1, Outcome::Built);
    assert_eq!(samples::ensure(&root, &cfg).unwrap().1, Outcome::Reused);
    let frame = |root: &std::path::Path| {
        let p = SamplePaths::at(root);
        let first = datasets::robotcar::list_images(&p.robotcar_images).unwrap().remove(0);
        (std::fs::read(first).unwrap(), std::fs::read(p.hpatches.join("v_sample_1/H_1_4")).unwrap())
    };
    let before = frame(&root);
    // Same seed elsewhere: identical bytes.
    let other = d.path().join("t");
    samples::ensure(&other, &cfg).unwrap();
    assert_eq!(frame(&other), before);
    // Another seed: rebuilt, different content, no leftovers beside the root.
    cfg.seed = 4;
    assert_eq!(samples::ensure(&root, &cfg).unwrap().1, Outcome::Built);
    assert_ne!(frame(&root), before);
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 2);
    // A stale marker (other builder version) triggers a rebuild.
    let marker = root.join(samples::MARKER);
    let text = std::fs::read_to_string(&marker)
        .unwrap()
        .replace("\"builder_version\": ", "\"builder_version\": 1000");
    std::fs::write(&marker, text).unwrap();
    assert_eq!(samples::ensure(&root, &cfg).unwrap().1, Outcome::Built);
}

#[test]
fn sample_data_is_recognised() {
    let (d, paths) = tiny();
    assert!(samples::is_sample_data(&paths.hpatches));
    assert!(samples::is_sample_data(&paths.robotcar_images));
    assert!(samples::is_sample_data(&paths.robotcar_images.join("1.png")));
    assert!(!samples::is_sample_data(d.path()));
    assert_eq!(samples::sample_sources(&paths.hpatches).as_deref(), Some("procedural"));
    assert_eq!(samples::sample_root(&paths.camera).as_deref(), Some(paths.root.as_path()));
    // Forcing a rebuild of a set in place works (the old set is replaced only at the end).
    let e = tempfile::tempdir().unwrap();
    let mut cfg = SampleConfig::tiny(1);
    cfg.robotcar.frames = 1;
    let root = e.path().join("s");
    samples::build(&root, &cfg).unwrap();
    samples::build(&root, &cfg).unwrap();
    assert_eq!(samples::ensure(&root, &cfg).unwrap().1, Outcome::Reused);
}

#[test]
fn robotcar_folder_errors_name_the_missing_file() {
    let (d, paths) = tiny();
    let e =
        format!("{:#}", FisheyeFolder::robotcar(&paths.robotcar_images, d.path(), "mono_left").unwrap_err());
    assert!(e.contains("mono_left.txt"), "{e}");
    let empty = tempfile::tempdir().unwrap();
    let e = format!(
        "{:#}",
        FisheyeFolder::robotcar(empty.path(), &paths.robotcar_models, "mono_left").unwrap_err()
    );
    assert!(e.contains("no images"), "{e}");
    // A plain folder whose images do not have the camera's size: every image named.
    let e = FisheyeFolder::plain(&paths.robotcar_images, &paths.camera).unwrap();
    let mut small = e.clone();
    small.camera = robotcar_set::sample_camera(64).unwrap();
    let err = format!("{:#}", small.load(&small.images, &[32]).unwrap_err());
    assert!(err.contains("4 of 4") && err.contains(".png: image is 128×128, the camera is 64×64"), "{err}");
}

#[test]
fn only_the_test_split_photographs_of_a_folder_are_used_and_recorded() {
    use datasets::fisheye_set::{photos, Split};
    let d = tempfile::tempdir().unwrap();
    // Made-up photographs, sorted by their split (a salted hash of the file): two of the test split
    // large enough, one too small, and two of the other splits.
    let pool = d.path().join("pool");
    std::fs::create_dir(&pool).unwrap();
    let (mut test, mut other) = (Vec::new(), Vec::new());
    for seed in 0..200 {
        let p = pool.join(format!("p{seed:03}.png"));
        samples::sources::procedural_scene(170, 130, seed).save(&p).unwrap();
        let sha = photos::file_sha256(&p).unwrap();
        match photos::split_of(&sha, 0.2, 0.1) {
            Split::Test if test.len() < 2 => test.push((p, sha)),
            Split::Test => {}
            _ if other.len() < 2 => other.push((p, sha)),
            _ => {}
        }
        if test.len() == 2 && other.len() == 2 {
            break;
        }
    }
    assert_eq!((test.len(), other.len()), (2, 2));
    let photos_dir = d.path().join("photos");
    std::fs::create_dir(&photos_dir).unwrap();
    let put = |p: &std::path::Path| std::fs::copy(p, photos_dir.join(p.file_name().unwrap())).unwrap();
    let mut cfg = SampleConfig::tiny(2);
    cfg.robotcar.frames = 1;
    cfg.sources = samples::Sources::PhotoDir(photos_dir.clone());
    // No test-split photograph: refused, naming the folder, whatever the others are.
    for (p, _) in &other {
        put(p);
    }
    let e = format!("{:#}", samples::ensure(&d.path().join("s"), &cfg).unwrap_err());
    assert!(e.contains("photos") && e.contains("no test-split photograph of at least 120 px"), "{e}");
    assert!(!d.path().join("s").exists());
    // A test-split photograph under twice the images' height is left out too.
    let small = (0..)
        .map(|seed| {
            let p = d.path().join(format!("small{seed}.png"));
            samples::sources::procedural_scene(150, 100, 1000 + seed).save(&p).unwrap();
            p
        })
        .find(|p| photos::split_of(&photos::file_sha256(p).unwrap(), 0.2, 0.1) == Split::Test)
        .unwrap();
    put(&small);
    assert!(samples::ensure(&d.path().join("s"), &cfg).is_err());
    for (p, _) in &test {
        put(p);
    }
    let (paths, _) = samples::ensure(&d.path().join("s"), &cfg).unwrap();
    let marker: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(paths.root.join(samples::MARKER)).unwrap()).unwrap();
    let used: Vec<&str> =
        marker["photographs"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let want: Vec<&str> = test.iter().map(|(_, sha)| sha.as_str()).collect();
    assert_eq!(used, want, "exactly the large test-split photographs, in order");
    assert!(samples::sample_sources(&paths.root).unwrap().starts_with("test-split photographs in "));
    assert_eq!(
        samples::hpatches_sample_name(&paths.hpatches).unwrap(),
        format!("HPatches-layout sample from 2 test-split photographs in {}", photos_dir.display())
    );
    // The photographs are what the sequences show: not the procedural scenes of the same seed.
    let mut procedural = cfg.clone();
    procedural.sources = samples::Sources::Procedural;
    let (proc_paths, _) = samples::ensure(&d.path().join("p"), &procedural).unwrap();
    let first = |p: &SamplePaths| image::open(p.hpatches.join("v_sample_0/1.ppm")).unwrap().to_rgb8();
    assert_ne!(first(&paths), first(&proc_paths));
    assert_eq!(
        samples::hpatches_sample_name(&proc_paths.hpatches).as_deref(),
        Some("HPatches-layout sample from procedural scenes")
    );
}
