//! Mutation fuzzing of every file format the project reads (`docs/reliability.md`): valid files are
//! truncated at many offsets and have random bytes flipped (seeded), and every loader must return a
//! value or an error for each mutant — never panic, never hang (each load is time-boxed). Prints how
//! many mutants each loader saw and how many it refused.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Longest a single load of a small mutant may take.
const TIME_BOX: Duration = Duration::from_secs(20);

type Loader = fn(&Path) -> anyhow::Result<()>;

/// Truncations at `cuts` offsets spread over the file (the first bytes densely) and `flips` copies
/// with 1–4 random bytes replaced.
fn mutants(bytes: &[u8], cuts: usize, flips: usize, seed: u64) -> Vec<Vec<u8>> {
    let n = bytes.len();
    let mut out = Vec::new();
    let mut offsets: Vec<usize> = (0..16.min(n)).collect();
    offsets.extend((0..cuts).map(|i| i * n / cuts));
    offsets.push(n.saturating_sub(1));
    offsets.sort_unstable();
    offsets.dedup();
    out.extend(offsets.into_iter().filter(|&c| c < n).map(|c| bytes[..c].to_vec()));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..flips {
        let mut m = bytes.to_vec();
        for _ in 0..rng.random_range(1..=4) {
            // half the flips in the first 256 bytes, where headers are
            let at =
                if rng.random_bool(0.5) { rng.random_range(0..n.min(256)) } else { rng.random_range(0..n) };
            m[at] = rng.random();
        }
        out.push(m);
    }
    out
}

/// Run `load` on every mutant of `original` (written to `path`'s folder under `path`'s name).
fn fuzz(name: &str, path: &Path, load: Loader, cuts: usize, flips: usize) -> (usize, usize) {
    let original = std::fs::read(path).unwrap();
    load(path).unwrap_or_else(|e| panic!("{name}: the valid file does not load: {e:#}"));
    let (mut seen, mut refused) = (0, 0);
    for (i, m) in mutants(&original, cuts, flips, 7).into_iter().enumerate() {
        std::fs::write(path, &m).unwrap();
        let (tx, rx) = mpsc::channel();
        let p: PathBuf = path.to_path_buf();
        std::thread::spawn(move || {
            let r = std::panic::catch_unwind(|| load(&p).map_err(|e| format!("{e:#}")));
            let _ = tx.send(r);
        });
        match rx.recv_timeout(TIME_BOX) {
            Ok(Ok(Ok(()))) => {}
            Ok(Ok(Err(e))) => {
                assert!(!e.is_empty(), "{name} mutant {i}: empty error message");
                refused += 1;
            }
            Ok(Err(_)) => panic!("{name}: mutant {i} ({} bytes) made the loader panic", m.len()),
            Err(_) => panic!("{name}: mutant {i} ({} bytes) did not load within {TIME_BOX:?}", m.len()),
        }
        seen += 1;
    }
    std::fs::write(path, &original).unwrap();
    println!("{name}: {seen} mutants, {refused} refused, {} loaded", seen - refused);
    (seen, refused)
}

fn camera() -> fisheye_camera::FisheyeCamera {
    fisheye_camera::FisheyeCamera::new(&[66.0, -5.0, 8.0, -1.3], [31.7, 32.2], 1.0, [64, 64]).unwrap()
}

#[test]
fn every_loader_survives_truncations_and_byte_flips() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let mut total = 0;

    // camera JSON, ours and WoodScape's
    let ours = dir.join("camera.json");
    fisheye_camera::io::write_camera_json(&ours, &camera(), &Default::default()).unwrap();
    total += fuzz("camera JSON", &ours, |p| fisheye_camera::io::load_camera(p).map(drop), 60, 120).0;
    let ws = dir.join("woodscape.json");
    std::fs::write(
        &ws,
        r#"{"intrinsic": {"model": "radial_poly", "k1": 339.7, "k2": -31.7, "k3": 48.3, "k4": -7.4,
            "width": 1280, "height": 966, "aspect_ratio": 1.0, "cx_offset": 3.9, "cy_offset": -7.0}}"#,
    )
    .unwrap();
    total += fuzz("WoodScape JSON", &ws, |p| fisheye_camera::io::load_camera(p).map(drop), 60, 120).0;

    // every other calibration format, each written by the project's own writer from a camera of
    // the models that format holds
    use fisheye_camera::io::{write_camera_as, CameraFormat};
    use fisheye_camera::{CameraModel, FisheyeCamera};
    let kb = FisheyeCamera::from_model(
        CameraModel::KannalaBrandt {
            focal: [30.2, 32.1],
            principal_point: [31.6, 33.1],
            skew: 0.0,
            k: [-0.0437, 0.0217, -0.0264, 0.0084],
        },
        [64, 48],
    )
    .unwrap();
    let ds = FisheyeCamera::from_model(
        CameraModel::DoubleSphere {
            focal: [12.3, 12.2],
            principal_point: [31.9, 23.6],
            xi: -0.022,
            alpha: 0.56,
        },
        [64, 48],
    )
    .unwrap();
    let ocam = FisheyeCamera::from_model(
        CameraModel::ocam_from_file(
            vec![-47.1, 0.0, 7.4e-3, -3.8e-5, 5.8e-7],
            vec![77.2, 50.5, 0.7, 4.5, 5.5],
            [31.4, 31.8],
            [1.0003, -0.0003, -0.0009],
        ),
        [64, 64],
    )
    .unwrap();
    for (format, cam, file) in [
        (CameraFormat::OpenCv, &kb, "opencv.yaml"),
        (CameraFormat::OpenCv, &kb, "opencv.json"),
        (CameraFormat::Kalibr, &ds, "camchain.yaml"),
        (CameraFormat::Basalt, &ds, "basalt.json"),
        (CameraFormat::Camodocal, &kb, "camodocal.yaml"),
        (CameraFormat::OCamCalib, &ocam, "calib_results.txt"),
        (CameraFormat::Project, &ocam, "ocam.json"),
    ] {
        let path = dir.join(file);
        write_camera_as(&path, cam, format).unwrap();
        let name = format!("{} ({file})", format.title());
        total += fuzz(&name, &path, |p| fisheye_camera::io::load_camera(p).map(drop), 40, 80).0;
    }

    // RobotCar SDK models: intrinsics text and distortion LUT
    let models = dir.join("models");
    std::fs::create_dir(&models).unwrap();
    let pinhole = fisheye_camera::PinholeCamera::new([20.0, 20.0], [31.5, 31.5], [64, 64]).unwrap();
    fisheye_camera::io::robotcar::write_models(&models, "mono_left", &camera(), &pinhole).unwrap();
    fn load_models(p: &Path) -> anyhow::Result<()> {
        fisheye_camera::io::robotcar::read_models(p.parent().unwrap(), "mono_left", Some([64, 64])).map(drop)
    }
    total += fuzz("RobotCar intrinsics", &models.join("mono_left.txt"), load_models, 40, 60).0;
    total += fuzz("RobotCar LUT", &models.join("mono_left_distortion_lut.bin"), load_models, 40, 40).0;

    // warp bank JSON and LUT file
    let bank = warp_lut::WarpBank::sample(3, 3, &warp_lut::WarpSampling::default()).unwrap();
    let bank_path = dir.join("bank.json");
    bank.save(&bank_path).unwrap();
    total += fuzz("bank JSON", &bank_path, |p| warp_lut::WarpBank::load(p).map(drop), 60, 120).0;
    let lut = dir.join("train.lut");
    warp_lut::LutFile::build(&lut, &camera(), &bank).unwrap();
    total += fuzz("LUT file", &lut, |p| warp_lut::LutFile::open(p).map(drop), 60, 60).0;

    // feature and label npz
    let det = keypoints::Detections {
        points: vec![[3.0, 4.0], [10.5, 20.0], [40.0, 41.0]],
        scores: vec![0.9, 0.5, 0.2],
        descriptors: Some(keypoints::Descriptors::Float {
            dim: 4,
            data: (0..12).map(|v| v as f32).collect(),
        }),
    };
    let feat = dir.join("features.npz");
    det.write_npz(&feat).unwrap();
    total += fuzz(
        "feature npz",
        &feat,
        |p| keypoints::feature_file::read_for_image(p, (64, 64)).map(drop),
        60,
        120,
    )
    .0;
    let label = dir.join("label.npz");
    keypoints::feature_file::write_labels(
        &label,
        &keypoints::Detections { descriptors: None, ..det.clone() },
        [64, 64],
    )
    .unwrap();
    total +=
        fuzz("label npz", &label, |p| keypoints::feature_file::read_labels(p, [64, 64]).map(drop), 60, 120).0;

    // safetensors weights (header and data)
    let weights = dir.join("net.safetensors");
    let net = superpoint_net::SuperPointNet::new(
        superpoint_net::Arch::magicpoint(superpoint_net::Layout::Rpautrat),
        superpoint_net::tch::Device::Cpu,
    );
    net.save(&weights).unwrap();
    fn load_weights(p: &Path) -> anyhow::Result<()> {
        superpoint_net::SuperPointNet::load(
            p,
            superpoint_net::LayoutChoice::Auto,
            superpoint_net::tch::Device::Cpu,
        )
        .map(drop)
    }
    total += fuzz("safetensors", &weights, load_weights, 40, 40).0;

    // HPatches homography
    let h = dir.join("H_1_2");
    datasets::hpatches::write_homography(
        &h,
        &nalgebra::Matrix3::new(1.1, 0.01, 5.0, -0.02, 0.95, 3.0, 1e-4, 0.0, 1.0),
    )
    .unwrap();
    total += fuzz("HPatches H_1_n", &h, |p| datasets::hpatches::read_homography(p).map(drop), 60, 120).0;

    // images: PNG and JPEG
    let img = image::GrayImage::from_fn(48, 32, |x, y| image::Luma([((x * 7 + y * 13) % 251) as u8]));
    for ext in ["png", "jpg"] {
        let p = dir.join(format!("image.{ext}"));
        img.save(&p).unwrap();
        total += fuzz(&format!("{ext} image"), &p, |p| datasets::image_file::open(p).map(drop), 60, 60).0;
    }

    // training configuration (overrides of a preset)
    let cfg = dir.join("train.json");
    std::fs::write(
        &cfg,
        r#"{"images": 200, "detector": {"steps": 1000}, "superpoint": {"steps": 4000, "zoom": [1.0, 2.0]}}"#,
    )
    .unwrap();
    fn load_config(p: &Path) -> anyhow::Result<()> {
        pipeline::config::PipelineConfig::load(pipeline::config::Preset::Cpu, p).map(drop)
    }
    total += fuzz("training config", &cfg, load_config, 60, 120).0;

    assert!(total > 1000, "{total} mutants in all");
    // no mutant made a loader allocate for a huge declared size: the process's peak resident memory
    // stays far below what the documented limits would allow one load to take
    if let Some(peak) = peak_resident_mib() {
        println!("peak resident memory of the fuzz run: {peak} MiB");
        assert!(peak < 3072, "a mutant drove the peak resident memory to {peak} MiB");
    }
}

/// The process's peak resident set size (`VmHWM`), MiB; `None` where `/proc` does not say.
fn peak_resident_mib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024)
}
