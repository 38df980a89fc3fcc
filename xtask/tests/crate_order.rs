//! The dependency order of `docs/architecture.md`, checked against the manifests (`cargo metadata`).
//!
//! The code map lists the workspace's crates bottom-up under `### \`PATH\`` headings; a crate may
//! depend (normal and build dependencies) only on crates listed above it. A dev-dependency may point
//! anywhere except at a crate that itself depends, through normal or build dependencies, on the crate
//! under test (that cycle would build the crate twice into one test binary). A test-only crate
//! (`crates/test-support`) is only ever a dev-dependency. Every workspace crate has its heading, and
//! every `crates/…` heading names a workspace crate.

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Crates that exist for tests only: never a normal or build dependency.
const TEST_ONLY: &[&str] = &["test-support"];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The headings' paths (`crates/warp-lut`, `xtask`, `tests`), in the document's order.
fn documented_order(doc: &str) -> Vec<String> {
    doc.lines()
        .filter_map(|l| l.strip_prefix("### `")?.strip_suffix('`'))
        .map(|p| p.trim_end_matches('/').to_string())
        .collect()
}

struct Package {
    name: String,
    /// The manifest's folder relative to the workspace root.
    dir: String,
    /// `(dependency, kind)` for every dependency on a workspace crate; kind `normal`, `build` or `dev`.
    deps: Vec<(String, String)>,
}

/// `cargo metadata` of the workspace's own packages.
fn metadata(root: &Path) -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline", "--manifest-path"])
        .arg(root.join("Cargo.toml"))
        .output()
        .expect("running cargo metadata");
    assert!(out.status.success(), "cargo metadata failed:\n{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("cargo metadata's JSON")
}

fn workspace_packages(root: &Path) -> Vec<Package> {
    let meta = metadata(root);
    let root = Path::new(meta["workspace_root"].as_str().unwrap()).to_path_buf();
    let packages = meta["packages"].as_array().unwrap();
    let names: BTreeSet<&str> = packages.iter().map(|p| p["name"].as_str().unwrap()).collect();
    packages
        .iter()
        .map(|p| {
            let manifest = Path::new(p["manifest_path"].as_str().unwrap());
            let dir = manifest.parent().unwrap().strip_prefix(&root).unwrap();
            let deps = p["dependencies"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["path"].is_string() && names.contains(d["name"].as_str().unwrap()))
                .map(|d| {
                    let kind = d["kind"].as_str().unwrap_or("normal").to_string();
                    (d["name"].as_str().unwrap().to_string(), kind)
                })
                .collect();
            Package { name: p["name"].as_str().unwrap().to_string(), dir: dir.to_string_lossy().into(), deps }
        })
        .collect()
}

/// Every rule broken, one line each (empty: the order holds).
fn violations(doc: &str, packages: &[Package]) -> Vec<String> {
    let order = documented_order(doc);
    let mut errors = Vec::new();
    let mut rank: BTreeMap<&str, usize> = BTreeMap::new();
    for p in packages {
        match order.iter().position(|d| *d == p.dir) {
            Some(i) => {
                rank.insert(&p.name, i);
            }
            None => errors.push(format!(
                "crate {} ({}) is missing from docs/architecture.md's code map",
                p.name, p.dir
            )),
        }
    }
    for d in &order {
        if d.starts_with("crates/") && !packages.iter().any(|p| p.dir == *d) {
            errors.push(format!("docs/architecture.md lists {d}, which is not a workspace crate"));
        }
    }
    // What each crate reaches through normal and build dependencies.
    let lib_deps: BTreeMap<&str, Vec<&str>> = packages
        .iter()
        .map(|p| {
            (p.name.as_str(), p.deps.iter().filter(|(_, k)| k != "dev").map(|(d, _)| d.as_str()).collect())
        })
        .collect();
    let reaches = |from: &str, to: &str| {
        let (mut seen, mut stack) = (BTreeSet::new(), vec![from]);
        while let Some(c) = stack.pop() {
            if c == to {
                return true;
            }
            if seen.insert(c) {
                stack.extend(lib_deps.get(c).into_iter().flatten());
            }
        }
        false
    };
    for p in packages {
        for (dep, kind) in &p.deps {
            let edge = format!("{} → {dep} ({kind})", p.name);
            if kind == "dev" {
                if reaches(dep, &p.name) {
                    errors.push(format!("{edge}: {dep} depends on {}, a cycle", p.name));
                }
                continue;
            }
            if TEST_ONLY.contains(&dep.as_str()) {
                errors.push(format!("{edge}: {dep} is for tests only, a dev-dependency"));
            }
            if let (Some(a), Some(b)) = (rank.get(p.name.as_str()), rank.get(dep.as_str())) {
                if b > a {
                    errors.push(format!("{edge}: {dep} is listed below {} in docs/architecture.md", p.name));
                }
            }
        }
    }
    errors
}

#[test]
fn crates_depend_only_on_crates_listed_above_them() {
    let root = root();
    let doc = std::fs::read_to_string(root.join("docs/architecture.md")).unwrap();
    let packages = workspace_packages(&root);
    assert!(packages.len() > 10, "the workspace's crates, from cargo metadata");
    let errors = violations(&doc, &packages);
    assert!(
        errors.is_empty(),
        "the crate order of docs/architecture.md is broken:\n  {}",
        errors.join("\n  ")
    );
}

/// Everything `fsp-cli` may depend on (normal and build dependencies; `docs/architecture.md`,
/// `crates/fsp-cli`): the job and configuration types of `pipeline` and `benchmarks`, the camera
/// crate for the camera commands, and what a command line itself needs (flags and completions,
/// errors, progress bars, the camera commands' JSON).
const CLI_DEPENDENCIES: &[&str] = &[
    "anyhow",
    "benchmarks",
    "clap",
    "clap_complete",
    "fisheye-camera",
    "indicatif",
    "pipeline",
    "serde_json",
];

/// The only files of `crates/fsp-cli/src` that may name the camera crate: the camera commands.
const CLI_CAMERA_FILES: &[&str] = &["camera_cmd.rs"];

#[test]
fn the_cli_reaches_only_jobs_and_the_camera_crate() {
    let root = root();
    let meta = metadata(&root);
    let cli = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "fsp-cli")
        .expect("the fsp-cli package in cargo metadata");
    let extra: Vec<String> = cli["dependencies"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["kind"].as_str() != Some("dev"))
        .map(|d| d["name"].as_str().unwrap())
        .filter(|name| !CLI_DEPENDENCIES.contains(name))
        .map(|name| format!("fsp-cli → {name}"))
        .collect();
    assert!(
        extra.is_empty(),
        "the CLI reaches the libraries only through pipeline and benchmarks (and fisheye-camera for the \
         camera commands); move the logic into a job there:\n  {}",
        extra.join("\n  ")
    );
    let src = root.join("crates/fsp-cli/src");
    for f in CLI_CAMERA_FILES {
        assert!(src.join(f).is_file(), "crates/fsp-cli/src/{f}, the camera commands, is missing");
    }
    let (mut named, mut read) = (Vec::new(), 0);
    for e in std::fs::read_dir(&src).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.ends_with(".rs") || CLI_CAMERA_FILES.contains(&name.as_str()) {
            continue;
        }
        read += 1;
        let text = std::fs::read_to_string(e.path()).unwrap();
        for (n, line) in text.lines().enumerate() {
            if !line.trim_start().starts_with("//") && line.contains("fisheye_camera") {
                named.push(format!("crates/fsp-cli/src/{name}:{}", n + 1));
            }
        }
    }
    assert!(read > 5, "read only {read} files of crates/fsp-cli/src");
    assert!(
        named.is_empty(),
        "only the camera commands ({}) use fisheye-camera directly:\n  {}",
        CLI_CAMERA_FILES.join(", "),
        named.join("\n  ")
    );
}

#[test]
fn every_rule_names_its_edge() {
    let doc = "### `crates/a`\n\n### `crates/b`\n\n### `crates/gone`\n\n### `data/`\n";
    let pkg = |name: &str, dir: &str, deps: &[(&str, &str)]| Package {
        name: name.into(),
        dir: dir.into(),
        deps: deps.iter().map(|(d, k)| (d.to_string(), k.to_string())).collect(),
    };
    let packages = [
        pkg("a", "crates/a", &[("b", "normal"), ("c", "dev")]),
        pkg("b", "crates/b", &[("a", "normal"), ("test-support", "build")]),
        pkg("c", "crates/c", &[("a", "normal")]),
        pkg("test-support", "crates/test-support", &[]),
    ];
    let errors = violations(doc, &packages);
    let expected = [
        "crate c (crates/c) is missing from docs/architecture.md's code map",
        "crate test-support (crates/test-support) is missing from docs/architecture.md's code map",
        "docs/architecture.md lists crates/gone, which is not a workspace crate",
        "a → b (normal): b is listed below a in docs/architecture.md",
        "a → c (dev): c depends on a, a cycle",
        "b → test-support (build): test-support is for tests only, a dev-dependency",
    ];
    assert_eq!(errors, expected);
}
