//! `match` with a camera and a verdict, through the binary: the essential matrix on bearings of a
//! related pair is supported (exit 0, E, R, t in the JSON); an all-black pair is unsupported, and
//! with `--min-inliers` that is exit status 1 after every output is written; thresholds without
//! their model are refused.

use std::path::Path;
use std::process::{Command, Output};

fn fsp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const WEIGHTS: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../data/fisheye-superpoint/fisheye-superpoint.safetensors");

/// Random grey rectangles on a ramp.
fn texture(size: u32, seed: u32) -> image::GrayImage {
    let mut img = image::GrayImage::from_fn(size, size, |x, y| image::Luma([((x + 2 * y) % 200) as u8 + 20]));
    let mut state = seed.wrapping_mul(2_654_435_761).max(1);
    let mut next = move |m: u32| {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state % m
    };
    for _ in 0..220 {
        let (cx, cy, r, v) = (next(size), next(size), 3 + next(15), next(256) as u8);
        for y in cy.saturating_sub(r)..(cy + r).min(size) {
            for x in cx.saturating_sub(r)..(cx + r).min(size) {
                img.put_pixel(x, y, image::Luma([v]));
            }
        }
    }
    img
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

#[test]
fn match_with_a_camera_gives_an_essential_matrix_and_a_verdict() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let camera = fisheye_camera::FisheyeCamera::new(&[80.0, -2.0], [127.5, 127.5], 1.0, [256, 256]).unwrap();
    fisheye_camera::io::write_camera_json(&d.path().join("cam.json"), &camera, &serde_json::Map::new())
        .unwrap();
    let params = warp_lut::WarpParams { rotation_deg: [3.0, -6.0, 2.0], translation: [0.1, 0.03, 0.04] };
    let warp = warp_lut::FisheyeWarp::new(camera, params).unwrap();
    let a = texture(256, 7);
    a.save(p("a.png")).unwrap();
    warp_lut::remap_u8(&a, warp_lut::PixelMapBuf::warp_map(&warp).view()).save(p("b.png")).unwrap();
    image::GrayImage::new(256, 256).save(p("k1.png")).unwrap();
    image::GrayImage::new(256, 256).save(p("k2.png")).unwrap();
    let run = |x: &str, y: &str, out: &str, extra: &[&str]| {
        let (ix, iy, o, cam) = (p(x), p(y), p(out), p("cam.json"));
        let mut args = vec!["match", "--weights", WEIGHTS, "--image", &ix, "--image", &iy, "--out", &o];
        args.extend_from_slice(&["--verify", "essential", "--camera", &cam, "--device", "cpu"]);
        args.extend_from_slice(extra);
        fsp(&args)
    };
    let o = run("a.png", "b.png", "ab", &["--min-inliers", "30"]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("supported:"), "{e}");
    let json = read_json(&d.path().join("ab.json"));
    assert_eq!(json["verdict"]["supported"], true, "{}", json["verdict"]);
    assert_eq!(json["model"]["kind"], "essential");
    assert_eq!(json["ransac_deg"], 0.5);
    assert!(json["model"]["rotation"].is_array() && json["model"]["translation"].is_array());
    // black frames: unsupported; required, exit 1 after writing everything
    let o = run("k1.png", "k2.png", "black", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("unsupported"), "{}", stderr(&o));
    for ext in ["json", "npz", "png"] {
        std::fs::remove_file(d.path().join(format!("black.{ext}"))).unwrap();
    }
    let o = run("k1.png", "k2.png", "black", &["--min-inliers", "15"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("do not support") && e.contains("k1.png") && !e.contains("panicked"), "{e}");
    for ext in ["json", "npz", "png"] {
        assert!(d.path().join(format!("black.{ext}")).is_file(), "black.{ext} not written");
    }
    assert_eq!(read_json(&d.path().join("black.json"))["verdict"]["supported"], false);
}

#[test]
fn match_thresholds_without_their_model_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("m");
    let o = out.to_str().unwrap();
    for (extra, want) in [
        (vec!["--ransac-px", "3"], "--ransac-px is the threshold of --verify homography|fundamental"),
        (
            vec!["--verify", "fundamental", "--ransac-deg", "1"],
            "--ransac-deg is the threshold of --verify essential",
        ),
        (vec!["--min-inliers", "10"], "--verify"),
        (vec!["--verify", "essential"], "--camera"),
    ] {
        let mut args = vec!["match", "--image", "a.png", "--image", "b.png", "--out", o];
        args.extend(extra.iter().copied());
        let r = fsp(&args);
        let e = stderr(&r);
        assert_eq!(r.status.code(), Some(1), "{extra:?}: {e}");
        assert!(e.contains(want) && !e.contains("panicked"), "{extra:?}: {e}");
    }
    assert!(!out.with_extension("json").exists());
}
