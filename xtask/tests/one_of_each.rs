//! One of each, checked in the sources: the jobs that have one home are not done a second time
//! elsewhere. Each rule names the home and what must not appear outside it, in the library and
//! binary code of `crates/*/src` (a file's `#[cfg(test)]` module and everything after it are tests,
//! which may build unusual inputs).

use std::path::{Path, PathBuf};

/// `(what, home file, patterns that do that job)`.
const RULES: &[(&str, &str, &[&str])] = &[
    ("open an image file", "crates/datasets/src/image_file.rs", &["image::open(", "ImageReader::open("]),
    ("encode a PNG", "crates/atomic-file/src/png.rs", &["ImageFormat::Png", "PngEncoder::new"]),
    ("build a folder atomically", "crates/atomic-file/src/folder.rs", &["fn replace_dir"]),
    (
        "check that outputs named by stem cannot collide",
        "crates/datasets/src/robotcar.rs",
        &["fn ensure_distinct_stems"],
    ),
    ("optimise with Adam", "crates/superpoint-net/src/adam.rs", &["nn::Adam", "struct Adam"]),
    ("define the progress trait", "crates/progress/src/lib.rs", &["trait Progress"]),
];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn each_job_has_one_home() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut files = Vec::new();
    for krate in std::fs::read_dir(root.join("crates")).unwrap().flatten() {
        sources(&krate.path().join("src"), &mut files);
    }
    assert!(files.len() > 50, "found only {} source files under crates/*/src", files.len());
    let mut found = Vec::new();
    for (what, home, patterns) in RULES {
        assert!(root.join(home).is_file(), "the home of \"{what}\", {home}, is missing");
        for f in &files {
            let rel = f.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
            if rel == *home {
                continue;
            }
            let text = std::fs::read_to_string(f).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap_or_default();
            for (n, line) in code.lines().enumerate() {
                let line = line.trim_start();
                if line.starts_with("//") {
                    continue;
                }
                if let Some(p) = patterns.iter().find(|p| line.contains(*p)) {
                    found.push(format!("{rel}:{}: `{p}` — only {home} may {what}", n + 1));
                }
            }
        }
    }
    assert!(found.is_empty(), "done outside its home:\n{}", found.join("\n"));
}
