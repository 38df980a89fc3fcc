//! The on-disk dataset: files, npz content, index.

use keypoints::npz::{read_npz, NpyData};
use synthetic_shapes::export::write_dataset;
use synthetic_shapes::{generate, GeneratorConfig};

#[test]
fn writes_pngs_npz_preview_and_index_matching_the_generator() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = GeneratorConfig::default();
    let index = write_dataset(&cfg, 3, 10, dir.path(), 8).unwrap();
    assert_eq!(index.images.len(), 10);
    if let Ok(keep) = std::env::var("SHAPES_KEEP_PREVIEW") {
        std::fs::copy(dir.path().join("preview.png"), keep).unwrap();
    }
    for i in [0u64, 9] {
        let s = generate(&cfg, 3, i).unwrap();
        let png = image::open(dir.path().join(format!("images/{i:06}.png"))).unwrap().to_luma8();
        assert_eq!(png, s.to_gray8());
        let arrays = read_npz(&dir.path().join(format!("points/{i:06}.npz"))).unwrap();
        let (name, kp) = &arrays[0];
        assert_eq!(name, "keypoints");
        assert_eq!(kp.shape, vec![s.keypoints.len(), 2]);
        let NpyData::F32(v) = &kp.data else { panic!("keypoints are not float32") };
        assert_eq!(v, &s.keypoints.iter().flatten().copied().collect::<Vec<f32>>());
        assert_eq!(index.images[i as usize].keypoints, s.keypoints.len());
    }
    let preview = image::open(dir.path().join("preview.png")).unwrap();
    assert_eq!((preview.width(), preview.height()), (8 * 161 - 1, 120));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("dataset.json")).unwrap()).unwrap();
    assert_eq!(json["seed"], 3);
    assert_eq!(json["config"]["width"], 160);
    // Nothing but the outputs (no temporary files left behind).
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["dataset.json", "images", "points", "preview.png"]);
}
