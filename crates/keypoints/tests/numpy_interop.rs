//! npz files written by numpy itself (`np.savez`, `np.savez_compressed`) read back exactly, and ours
//! load in numpy. Runs only where `$FSP_PYTHON` (a Python with numpy) is available; otherwise it
//! says it skipped (and fails under `CI=true`).

use keypoints::npz::{read_npz, write_npz, NpyArray, NpyData};
use keypoints::{Descriptors, Detections};
use std::path::Path;
use std::process::Command;

fn run_py(py: &Path, script: &str, dir: &Path) {
    let out = Command::new(py).arg("-c").arg(script).arg(dir).output().expect("running python");
    assert!(out.status.success(), "python failed: {}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn numpy_files_read_and_ours_load_in_numpy() {
    let Some(py) = test_support::require_python(&["numpy"]) else { return };
    let dir = tempfile::tempdir().unwrap();
    let script = r#"
import sys, numpy as np
d = sys.argv[1]
kp = np.array([[1.5, 2.0], [300.0, 0.25], [7, 8]], dtype=np.float32)
sc = np.array([0.9, 0.1, 0.5], dtype=np.float32)
desc = np.arange(12, dtype=np.float32).reshape(3, 4) / 7
bits = np.array([[1, 2], [254, 255], [0, 17]], dtype=np.uint8)
np.savez(d + "/stored.npz", keypoints=kp, scores=sc, descriptors=desc)
np.savez_compressed(d + "/deflated.npz", keypoints=kp, scores=sc, descriptors=bits)
np.savez(d + "/types.npz", f8=np.array([1e-300, -2.0]), i8=np.array([[-1, 2**40]]), i4=np.array([3, -4], dtype=np.int32), s=np.float64(2.5))
np.savez(d + "/fortran.npz", keypoints=np.asfortranarray(np.ones((3, 2), np.float32)))
np.savez(d + "/big.npz", keypoints=np.ones((3, 2), dtype=">f4"))
"#;
    run_py(&py, script, dir.path());

    let kp = vec![[1.5, 2.0], [300.0, 0.25], [7.0, 8.0]];
    let sc = vec![0.9, 0.1, 0.5];
    let stored = Detections::read_npz(&dir.path().join("stored.npz")).unwrap();
    assert_eq!(stored.points, kp);
    assert_eq!(stored.scores, sc);
    let want: Vec<f32> = (0..12).map(|i| i as f32 / 7.0).collect();
    assert_eq!(stored.descriptors, Some(Descriptors::Float { dim: 4, data: want }));
    let deflated = Detections::read_npz(&dir.path().join("deflated.npz")).unwrap();
    assert_eq!(deflated.points, kp);
    assert_eq!(
        deflated.descriptors,
        Some(Descriptors::Binary { bytes: 2, data: vec![1, 2, 254, 255, 0, 17] })
    );

    let types = read_npz(&dir.path().join("types.npz")).unwrap();
    let get = |n: &str| types.iter().find(|(k, _)| k == n).unwrap().1.clone();
    assert_eq!(get("f8"), NpyArray { shape: vec![2], data: NpyData::F64(vec![1e-300, -2.0]) });
    assert_eq!(get("i8"), NpyArray { shape: vec![1, 2], data: NpyData::I64(vec![-1, 1 << 40]) });
    assert_eq!(get("i4"), NpyArray { shape: vec![2], data: NpyData::I32(vec![3, -4]) });
    assert_eq!(get("s"), NpyArray { shape: vec![], data: NpyData::F64(vec![2.5]) });

    let e = format!("{:#}", Detections::read_npz(&dir.path().join("fortran.npz")).unwrap_err());
    assert!(e.contains("fortran.npz") && e.contains("keypoints") && e.contains("Fortran"), "{e}");
    let e = format!("{:#}", Detections::read_npz(&dir.path().join("big.npz")).unwrap_err());
    assert!(e.contains("big.npz") && e.contains("keypoints") && e.contains("big-endian"), "{e}");

    // Ours, read by numpy.
    let ours = Detections {
        points: kp.clone(),
        scores: sc.clone(),
        descriptors: Some(Descriptors::Binary { bytes: 2, data: vec![1, 2, 254, 255, 0, 17] }),
    };
    ours.write_npz(&dir.path().join("ours.npz")).unwrap();
    let stored_arr = NpyArray::new(vec![2, 2], NpyData::I64(vec![5, -6, 7, 1 << 50])).unwrap();
    write_npz(&dir.path().join("ours_stored.npz"), &[("x", stored_arr)], false).unwrap();
    let check = r#"
import sys, numpy as np
d = sys.argv[1]
z = np.load(d + "/ours.npz")
assert z["keypoints"].dtype == np.float32 and z["keypoints"].shape == (3, 2)
assert np.array_equal(z["keypoints"], np.array([[1.5, 2.0], [300.0, 0.25], [7, 8]], np.float32))
assert np.array_equal(z["scores"], np.array([0.9, 0.1, 0.5], np.float32))
assert z["descriptors"].dtype == np.uint8 and z["descriptors"].tolist() == [[1, 2], [254, 255], [0, 17]]
x = np.load(d + "/ours_stored.npz")["x"]
assert x.dtype == np.int64 and x.tolist() == [[5, -6], [7, 2**50]]
"#;
    run_py(&py, check, dir.path());
}
