//! End to end: `eval-pose` on a few tiny pose pairs (procedural textures) with classical methods.

use serde_json::Value;
use std::process::Command;

fn fsp(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp");
    assert!(
        out.status.success(),
        "fsp {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn value(r: &Value, method: &str, subset: &str, metric: &str) -> f64 {
    r["results"]
        .as_array()
        .expect("results")
        .iter()
        .find(|x| x["method"] == method && x["subset"] == subset && x["metric"] == metric)
        .unwrap_or_else(|| panic!("no record {method} {subset} {metric}"))["value"]
        .as_f64()
        .unwrap_or(f64::NAN)
}

#[test]
fn eval_pose_on_tiny_pairs_reports_and_the_true_correspondences_recover_the_pose() {
    let tmp = tempfile::tempdir().unwrap();
    let (pairs, out) = (tmp.path().join("pairs"), tmp.path().join("report"));
    let run = |out: &std::path::Path| {
        fsp(&[
            "eval-pose",
            "--motion-pairs",
            "4",
            "--rig-pairs",
            "2",
            "--side",
            "192",
            "--procedural",
            "--pairs-dir",
            pairs.to_str().unwrap(),
            "--methods",
            "sift,orb,harris",
            "--k",
            "400",
            "--figures",
            "1",
            "--compare",
            "sift:orb",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let printed = run(&out);
    for f in ["report.json", "report.md", "pairs.csv", "timing.json", "matches_sift_motion-000.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let r: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["command"], "eval-pose");
    assert_eq!(r["sample_data"], true);
    assert_eq!(r["config"]["motion_pairs"], 4);
    assert_eq!(r["config"]["rig_pairs"], 2);
    assert_eq!(r["config"]["left_out"], serde_json::json!(["harris"]), "no descriptors, nothing to match");
    // the reference: the true correspondences give the true pose
    for subset in ["motion", "rig"] {
        let auc20 = value(&r, "ground-truth", subset, "AUC@20");
        assert!(auc20 > 0.9, "{subset}: the true correspondences give AUC@20 = {auc20}");
        assert_eq!(value(&r, "ground-truth", subset, "precision_depth"), 1.0, "{subset}");
        assert_eq!(value(&r, "ground-truth", subset, "failures"), 0.0, "{subset}");
        for method in ["sift", "orb"] {
            for m in ["AUC@5", "AUC@10", "AUC@20", "precision_epipolar", "failures"] {
                let v = value(&r, method, subset, m);
                assert!((0.0..=1.0).contains(&v), "{method} {subset} {m} = {v}");
            }
            assert!(value(&r, method, subset, "AUC@5") <= value(&r, method, subset, "AUC@20"));
        }
    }
    assert!(r["comparisons"].as_array().is_some_and(|c| !c.is_empty()), "the comparison is in the report");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.starts_with("# eval-pose — fisheye-set/test-pose-pairs\n\n**What was measured.**"), "{md}");
    assert!(
        md.contains("### Table 1 — relative pose, motion pairs")
            && md.contains("### Table 2 — relative pose, rig pairs"),
        "{md}"
    );
    assert!(md.contains("**Caution:** n = 4 < 30"), "{md}");
    assert!(md.contains("### sift − orb"), "{md}");
    assert!(String::from_utf8_lossy(&printed.stdout).contains("### Reference"), "report.md is printed");
    // the same inputs give the same report.json; the pairs are reused, not rebuilt
    let again = tmp.path().join("again");
    let second = run(&again);
    assert!(!String::from_utf8_lossy(&second.stderr).contains("pose pairs: 4 motion"), "rebuilt the pairs");
    assert_eq!(
        std::fs::read(out.join("report.json")).unwrap(),
        std::fs::read(again.join("report.json")).unwrap()
    );
}
