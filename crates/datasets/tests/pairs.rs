//! Fisheye test pairs: generation from sample images, export round trip, malformed exports.

use datasets::pairs::{self, TestPair};
use datasets::robotcar::FisheyeFolder;
use datasets::samples::{self, SampleConfig};
use datasets::Subset;
use std::path::Path;
use std::sync::OnceLock;
use warp_lut::{WarpBank, WarpParams};

const SIDES: [u32; 2] = [64, 32];

/// Pairs from a tiny sample set (3 base images), with a test bank whose first warp is the identity.
fn test_pairs() -> &'static Vec<TestPair> {
    static PAIRS: OnceLock<Vec<TestPair>> = OnceLock::new();
    PAIRS.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        let mut cfg = SampleConfig::tiny(11);
        cfg.robotcar.frames = 3;
        let (paths, _) = samples::ensure(&d.path().join("s"), &cfg).unwrap();
        let folder =
            FisheyeFolder::robotcar(&paths.robotcar_images, &paths.robotcar_models, paths.robotcar_camera)
                .unwrap();
        let bases = folder.load(&folder.images, &SIDES).unwrap();
        let mut bank = WarpBank::sample(5, 3, &Default::default()).unwrap();
        bank.warps[0] = WarpParams::IDENTITY;
        let plans = pairs::plan(bases.len(), &bank, 21).unwrap();
        pairs::make_pairs(&bases, &SIDES, &folder.camera, folder.framing, &plans).unwrap()
    })
}

#[test]
fn pairs_follow_the_protocol() {
    let ps = test_pairs();
    assert_eq!(ps.len(), 3 * 2 * SIDES.len());
    for p in ps {
        let side = p.image_a.width();
        assert!(SIDES.contains(&side) && p.size() == [side, side]);
        assert_eq!(fisheye_camera::Camera::size(&p.camera), [side, side]);
        match p.kind {
            Subset::Illumination => {
                let g = p.gamma.unwrap();
                assert!((0.1..=2.0).contains(&g) && p.warp.is_none());
                assert_eq!(p.image_b, pairs::gamma_image(&p.image_a, g));
            }
            Subset::Viewpoint => {
                assert!(p.gamma.is_none());
                let w = p.warp.unwrap();
                if w == WarpParams::IDENTITY {
                    assert_eq!(p.image_b, p.image_a, "the identity warp leaves the image unchanged");
                } else {
                    assert_ne!(p.image_b, p.image_a);
                }
            }
        }
    }
    // The same gamma and warp for a base image at both sizes; names unique.
    let find = |base: &str, kind: Subset, side: u32| {
        ps.iter().find(|p| p.base == base && p.kind == kind && p.image_a.width() == side).unwrap()
    };
    for p in ps.iter().filter(|p| p.image_a.width() == SIDES[0]) {
        let q = find(&p.base, p.kind, SIDES[1]);
        assert_eq!((p.gamma, p.warp), (q.gamma, q.warp));
    }
    let names: std::collections::HashSet<&str> = ps.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names.len(), ps.len());
}

/// Several pairs per image: one photograph gives N pairs of each subset with N distinct warps and
/// N gammas, every name unique and the base image named in each.
#[test]
fn several_pairs_per_image_are_distinct_warps_of_one_picture() {
    let side = 32;
    let img = image::GrayImage::from_fn(side, side, |x, y| image::Luma([((x * 7 + y * 13) % 251) as u8]));
    let bases = [datasets::robotcar::BaseImage {
        name: "front".into(),
        original_size: [side, side],
        images: vec![img.clone()],
    }];
    let camera =
        fisheye_camera::FisheyeCamera::new(&[12.0, 0.0, -0.5], [15.5, 15.5], 1.0, [side, side]).unwrap();
    let bank = WarpBank::sample(5, 4, &Default::default()).unwrap();
    let plans = pairs::plan_per_image(1, 3, &bank, 21).unwrap();
    let ps = pairs::make_pairs(&bases, &[side], &camera, Default::default(), &plans).unwrap();
    assert_eq!(ps.len(), 6);
    let names: Vec<&str> = ps.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "0000_front_00_illumination_32",
            "0000_front_01_illumination_32",
            "0000_front_02_illumination_32",
            "0000_front_00_viewpoint_32",
            "0000_front_01_viewpoint_32",
            "0000_front_02_viewpoint_32"
        ]
    );
    let view: Vec<&TestPair> = ps.iter().filter(|p| p.kind == Subset::Viewpoint).collect();
    assert_eq!(view.iter().map(|p| p.warp.unwrap()).collect::<Vec<_>>(), bank.warps[..3].to_vec());
    assert!(view[0].image_b != view[1].image_b && view[1].image_b != view[2].image_b);
    let gammas: Vec<f64> = ps.iter().filter_map(|p| p.gamma).collect();
    assert!(gammas[0] != gammas[1] && gammas[1] != gammas[2], "{gammas:?}");
    assert!(ps.iter().all(|p| p.base == "front" && p.image_a == img));
    // one pair per image keeps the names it always had
    let one =
        pairs::make_pairs(&bases, &[side], &camera, Default::default(), &pairs::plan(1, &bank, 21).unwrap())
            .unwrap();
    assert_eq!(one[1].name, "0000_front_viewpoint_32");
}

#[test]
fn viewpoint_pairs_move_image_content_as_the_warp_says() {
    // A bright spot in A shows up in B where F maps it: place a spot on a black image and warp it.
    let p = test_pairs()
        .iter()
        .find(|p| p.kind == Subset::Viewpoint && p.warp != Some(WarpParams::IDENTITY))
        .unwrap();
    let m = p.mapping().unwrap();
    let side = p.image_a.width();
    let c = [side as f64 / 2.0 - 3.0, side as f64 / 2.0 + 2.0];
    let spot = image::GrayImage::from_fn(side, side, |x, y| {
        let d2 = (x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2);
        image::Luma([(250.0 * (-d2 / 4.0).exp()).round() as u8])
    });
    let warp = warp_lut::FisheyeWarp::new(p.camera.clone(), p.warp.unwrap()).unwrap();
    let out = pairs::warp_image(&spot, &warp);
    let target = m.forward(c).unwrap();
    let (mut sx, mut sy, mut s) = (0.0, 0.0, 0.0);
    for (x, y, v) in out.enumerate_pixels() {
        sx += v[0] as f64 * x as f64;
        sy += v[0] as f64 * y as f64;
        s += v[0] as f64;
    }
    let got = [sx / s, sy / s];
    assert!((got[0] - target[0]).hypot(got[1] - target[1]) < 0.5, "spot at {got:?}, F says {target:?}");
}

#[test]
fn export_round_trip() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("export");
    let ps = test_pairs();
    pairs::export(&dir, ps).unwrap();
    // Exporting again replaces the previous export.
    pairs::export(&dir, ps).unwrap();
    let listed = pairs::read_export(&dir).unwrap();
    assert_eq!(listed.len(), ps.len());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2 * ps.len() + 1);
    for (e, p) in listed.iter().zip(ps) {
        let q = e.load().unwrap();
        assert_eq!((&q.name, q.kind, &q.base), (&p.name, p.kind, &p.base));
        assert_eq!((q.gamma, q.warp), (p.gamma, p.warp));
        assert_eq!(q.camera, p.camera);
        assert_eq!(q.image_a, p.image_a);
        assert_eq!(q.image_b, p.image_b);
        assert_eq!(e.image_a.file_name().unwrap().to_string_lossy(), format!("{}_a.png", p.name));
    }
    // The index has the fields of `docs/formats.md` §6.
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("pairs.json")).unwrap()).unwrap();
    let first = &doc["pairs"][0];
    for k in ["name", "kind", "size", "image_a", "image_b", "camera", "warp", "gamma"] {
        assert!(first.get(k).is_some(), "missing field {k}");
    }
    assert_eq!(first["camera"]["model"], "radial_poly");
}

fn export_err(dir: &Path) -> String {
    format!("{:#}", pairs::read_export(dir).unwrap_err())
}

#[test]
fn malformed_exports_give_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("export");
    let ps: Vec<TestPair> = test_pairs().iter().filter(|p| p.image_a.width() == 32).cloned().collect();
    pairs::export(&dir, &ps).unwrap();
    let index = dir.join("pairs.json");
    let good = std::fs::read_to_string(&index).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&good).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut d = doc.clone();
        f(&mut d);
        std::fs::write(&index, serde_json::to_string(&d).unwrap()).unwrap();
    };

    std::fs::write(&index, "{\"pairs\": [").unwrap();
    assert!(export_err(&dir).contains("pairs.json"));

    let illum = ps.iter().position(|p| p.kind == Subset::Illumination).unwrap();
    let view = ps.iter().position(|p| p.kind == Subset::Viewpoint).unwrap();
    edit(&|d| d["pairs"][illum]["gamma"] = serde_json::Value::Null);
    let e = export_err(&dir);
    assert!(e.contains(&format!("entry {illum}")) && e.contains("gamma"), "{e}");

    edit(&|d| d["pairs"][view]["warp"] = serde_json::Value::Null);
    assert!(export_err(&dir).contains("warp"));

    edit(&|d| d["pairs"][0]["kind"] = "sideways".into());
    assert!(export_err(&dir).contains("sideways"));

    edit(&|d| d["pairs"][1]["size"] = serde_json::json!([33, 32]));
    assert!(export_err(&dir).contains("camera size"));

    edit(&|d| d["pairs"][1]["camera"]["coefficients"] = serde_json::json!([-1.0, 0.0]));
    assert!(export_err(&dir).contains("camera"));

    edit(&|d| d["pairs"][1]["image_b"] = "../elsewhere.png".into());
    assert!(export_err(&dir).contains("plain file name"));

    std::fs::write(&index, &good).unwrap();
    std::fs::remove_file(dir.join(format!("{}_b.png", ps[2].name))).unwrap();
    let e = export_err(&dir);
    assert!(e.contains("missing") && e.contains(&ps[2].name), "{e}");

    // An image of the wrong size is caught on load.
    let listed = {
        atomic_file::write_png(&dir.join(format!("{}_b.png", ps[2].name)), &image::GrayImage::new(5, 5))
            .unwrap();
        pairs::read_export(&dir).unwrap()
    };
    assert!(format!("{:#}", listed[2].load().unwrap_err()).contains("5×5"));
}

#[test]
fn export_never_replaces_a_foreign_folder() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("notes.txt"), "mine").unwrap();
    let e = pairs::export(d.path(), &test_pairs()[..1]).unwrap_err().to_string();
    assert!(e.contains("refusing"), "{e}");
    assert!(d.path().join("notes.txt").is_file());
}
