//! End to end: the sealed test split is built beside a set, and every evaluation of it is logged;
//! weights evaluated there once are refused unless the re-use is deliberate.

use std::path::Path;
use std::process::{Command, Output};

fn fsp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp")
}

fn ok(args: &[&str]) -> Output {
    let out = fsp(args);
    assert!(
        out.status.success(),
        "fsp {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn every_evaluation_of_the_sealed_split_is_logged_and_weights_are_evaluated_once() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    ok(&[
        "make-fisheye-set",
        "--sealed",
        "--procedural",
        "--no-install",
        "--sealed-count",
        "2",
        "--test-side",
        "96",
        "--out",
        s(&set),
        "--quiet",
    ]);
    assert!(!set.exists(), "building the sealed split made the set's own folder");
    let split = tmp.path().join("set-sealed/sealed");
    let (images, models) = (split.join("mono_left"), split.join("models"));
    let log = tmp.path().join("SEALED.md");
    std::fs::write(&log, format!("{}\n\nThe rule.\n", benchmarks_title())).unwrap();
    let eval = |out: &Path, extra: &[&str]| -> Output {
        let base =
            ["eval-robotcar", "--robotcar", s(&images), "--models", s(&models), "--camera", "mono_left"];
        let rest = ["--methods", "harris,fisheye-superpoint", "--rep-side", "64", "--match-side", "96"];
        let tail = ["--sealed-log", s(&log), "--figures", "0", "--quiet", "--out", s(out)];
        fsp(&[&base[..], &rest[..], extra, &tail[..]].concat())
    };

    // The first evaluation runs and is logged: command, output, data hash, each method's weights.
    let first = tmp.path().join("r1");
    let o = eval(&first, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(first.join("report.json").is_file());
    let text = std::fs::read_to_string(&log).unwrap();
    let weights =
        std::env::current_dir().unwrap().join("../data/fisheye-superpoint/fisheye-superpoint.safetensors");
    let sha = datasets::fisheye_set::photos::file_sha256(&weights).unwrap();
    let manifest = datasets::fisheye_set::photos::file_sha256(&split.join("manifest.json")).unwrap();
    assert!(text.contains("- command: `fsp-e2e eval-robotcar --robotcar "), "{text}");
    assert!(text.contains(&format!("- output: `{}`", s(&first))), "{text}");
    assert!(
        text.contains(&format!("`fisheye-set/sealed`, 2 pictures, manifest SHA-256 `{manifest}`")),
        "{text}"
    );
    assert!(text.contains("- method `harris`: classical (no weights)"), "{text}");
    assert!(text.contains("- method `fisheye-superpoint`: weights `"), "{text}");
    assert!(text.contains(&format!("SHA-256 `{sha}`")), "{text}");
    assert_eq!(text.matches("\n## ").count(), 1, "{text}");
    let report = std::fs::read_to_string(first.join("report.md")).unwrap();
    assert!(report.contains("the sealed test split of the project's generated fisheye set"), "{report}");

    // The same weights again: refused before anything is evaluated, the log unchanged.
    let second = tmp.path().join("r2");
    let o = eval(&second, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("refusing") && err.contains("fisheye-superpoint"), "{err}");
    assert!(err.contains("--sealed-reuse"), "{err}");
    assert!(!second.exists());
    assert_eq!(std::fs::read_to_string(&log).unwrap(), text);

    // A deliberate re-use runs and says so.
    let third = tmp.path().join("r3");
    let o = eval(&third, &["--sealed-reuse"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(text.matches("\n## ").count(), 2, "{text}");
    assert!(text.contains("— deliberate re-use\n") && text.contains("--sealed-reuse"), "{text}");

    // Without its log the sealed split is not evaluated.
    let o = fsp(&[
        "eval-robotcar",
        "--robotcar",
        s(&images),
        "--models",
        s(&models),
        "--methods",
        "harris",
        "--rep-side",
        "64",
        "--match-side",
        "96",
        "--sealed-log",
        s(&tmp.path().join("nowhere/SEALED.md")),
        "--out",
        s(&tmp.path().join("r4")),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("nowhere") && err.contains("does not exist"), "{err}");
    assert!(!tmp.path().join("r4").exists());
}

/// The first line every sealed log starts with.
fn benchmarks_title() -> &'static str {
    "# Sealed test split: every use"
}
