//! Keypoint masks through the binary: `make-mask` on a constructed fisheye frame, and `--mask auto`
//! on `detect`, which must keep the same keypoints as the mask `make-mask` writes.

use std::path::Path;
use std::process::{Command, Output};

fn fsp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

const W: u32 = 160;
const H: u32 = 128;
const CENTRE: [f64; 2] = [80.0, 64.0];
const RADIUS: f64 = 56.0;

/// A fisheye-like frame: a checkerboard (corners to detect) inside a lit disc, black around it.
fn write_frame(path: &Path) {
    image::GrayImage::from_fn(W, H, |x, y| {
        let d = (x as f64 - CENTRE[0]).hypot(y as f64 - CENTRE[1]);
        let v = if d < RADIUS { (((x / 10 + y / 10) % 2) * 150 + 60) as u8 } else { ((x * 3 + y) % 4) as u8 };
        image::Luma([v])
    })
    .save(path)
    .unwrap();
}

#[test]
fn make_mask_writes_the_eroded_image_circle_and_says_what_it_found() {
    let d = tempfile::tempdir().unwrap();
    let frame = d.path().join("frame.png");
    write_frame(&frame);
    let out = d.path().join("mask.png");
    let o = fsp(&["make-mask", "--image", frame.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let stdout = text(&o.stdout);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    assert!(stdout.contains("lit fraction") && stdout.contains("eroded 4 px"), "{stdout}");
    assert!(stdout.contains("radius 5"), "a radius of 56 − 4 px: {stdout}");
    let mask = image::open(&out).unwrap();
    assert!(matches!(mask, image::DynamicImage::ImageLuma8(_)), "{:?}", mask.color());
    let mask = mask.to_luma8();
    assert_eq!(mask.dimensions(), (W, H));
    assert!(mask.pixels().all(|p| p[0] == 0 || p[0] == 255), "0 / 255 only");
    for (x, y) in [(0, 0), (W - 1, 0), (0, H - 1), (W - 1, H - 1), (80, 64 - 54)] {
        assert_eq!(mask.get_pixel(x, y)[0], 0, "({x}, {y})");
    }
    assert_eq!(mask.get_pixel(80, 64)[0], 255);
    assert_eq!(mask.get_pixel(80, 64 - 50)[0], 255, "4 px inside a rim at 56 px");
    // --erode 0 keeps the whole lit disc; a camera whose valid disc is smaller limits it
    let o = fsp(&[
        "make-mask",
        "--image",
        frame.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--erode",
        "0",
    ]);
    assert!(o.status.success() && text(&o.stdout).contains("eroded 0 px"), "{}", text(&o.stderr));
    assert_eq!(image::open(&out).unwrap().to_luma8().get_pixel(80, 64 - 54)[0], 255);
    // p(θ) = 40θ − 10θ² stops increasing at θ = 2, ρ = 40 px: pixels beyond 40 px are invalid
    let cam = fisheye_camera::FisheyeCamera::new(&[40.0, -10.0], CENTRE, 1.0, [W, H]).unwrap();
    let cam_path = d.path().join("cam.json");
    fisheye_camera::io::write_camera_json(&cam_path, &cam, &serde_json::Map::new()).unwrap();
    let o = fsp(&[
        "make-mask",
        "--camera",
        cam_path.to_str().unwrap(),
        "--image",
        frame.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success() && o.stdout.is_empty() && o.stderr.is_empty(), "{}", text(&o.stderr));
    let mask = image::open(&out).unwrap().to_luma8();
    assert_eq!(mask.get_pixel(80, 64 - 38)[0], 0, "4 px inside the camera's 40 px");
    assert_eq!(mask.get_pixel(80, 64 - 34)[0], 255);
    // a camera of another size is refused, naming both sizes, and nothing is written
    let small = fisheye_camera::FisheyeCamera::new(&[40.0], [40.0, 30.0], 1.0, [80, 60]).unwrap();
    fisheye_camera::io::write_camera_json(&cam_path, &small, &serde_json::Map::new()).unwrap();
    let other = d.path().join("other.png");
    let o = fsp(&[
        "make-mask",
        "--camera",
        cam_path.to_str().unwrap(),
        "--image",
        frame.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
    ]);
    let e = text(&o.stderr);
    assert!(!o.status.success() && e.contains("80×60") && e.contains("160×128"), "{e}");
    assert!(!other.exists());
}

#[test]
fn detect_with_mask_auto_keeps_the_keypoints_of_the_make_mask_file() {
    let d = tempfile::tempdir().unwrap();
    let frame = d.path().join("frame.png");
    write_frame(&frame);
    let weights = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/magicpoint/magicpoint.safetensors");
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let detect = |mask: &str, out: &str| {
        let o = fsp(&[
            "detect",
            "--weights",
            weights,
            "--image",
            frame.to_str().unwrap(),
            "--out",
            &p(out),
            "--mask",
            mask,
            "--device",
            "cpu",
        ]);
        assert!(o.status.success(), "--mask {mask}: {}", text(&o.stderr));
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(p(&format!("{out}.json"))).unwrap()).unwrap();
        (text(&o.stderr), json["keypoints"].clone())
    };
    let (said, auto) = detect("auto", "auto");
    let notes: Vec<&str> = said.lines().filter(|l| l.contains("keypoint mask")).collect();
    assert_eq!(notes.len(), 1, "{said}");
    assert!(
        notes[0].contains("auto, from") && notes[0].contains("frame.png") && notes[0].contains("eroded 4 px"),
        "{said}"
    );
    let points = auto.as_array().unwrap();
    assert!(!points.is_empty(), "the checkerboard has corners");
    for q in points {
        let (x, y) = (q[0].as_f64().unwrap(), q[1].as_f64().unwrap());
        let r = (x.round() - CENTRE[0]).hypot(y.round() - CENTRE[1]);
        assert!(
            r <= RADIUS - 4.0 + 0.5,
            "({x}, {y}) lies {r:.1} px from the centre: outside the eroded circle"
        );
    }
    // the same mask as a file gives the same keypoints (and nothing is said about a file)
    let o = fsp(&["make-mask", "--image", frame.to_str().unwrap(), "--out", &p("mask.png"), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let (said, from_file) = detect(&p("mask.png"), "file");
    assert!(!said.contains("keypoint mask"), "{said}");
    assert_eq!(auto, from_file);
    // without a mask the black frame around the circle may hold points: the mask is what removes them
    let o = fsp(&[
        "detect",
        "--weights",
        weights,
        "--image",
        frame.to_str().unwrap(),
        "--out",
        &p("plain"),
        "--device",
        "cpu",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}
