//! The Python package `fisheye_superpoint` (`python/`): `cargo xtask wheel` builds its wheel with
//! maturin against the same libtorch as every other crate, into the workspace's `target/wheels`
//! (reusing the workspace's build outputs: `CARGO_TARGET_DIR` is the workspace's target), and prints
//! or runs the pip command that installs it into the venv; `cargo xtask test` builds it, installs it
//! and runs its pytest suite.

use crate::env::{self, Env};
use std::path::{Path, PathBuf};
use std::process::Command;

const USAGE: &str = "cargo xtask wheel [--install] [--dev]\n\n\
    Builds the Python package fisheye_superpoint (python/) with maturin against the venv's libtorch,\n\
    into target/wheels, and prints the pip command that installs it into the venv ($FSP_PYTHON).\n  \
    --install   also run that command\n  \
    --dev       build with the dev profile (faster to build, slower to run) instead of release\n";

/// `cargo xtask wheel [--install] [--dev]`.
pub fn run(rest: &[String]) -> Result<(), String> {
    if rest.iter().any(|a| a == "-h" || a == "--help") {
        print!("{USAGE}");
        return Ok(());
    }
    if let Some(a) = rest.iter().find(|a| !matches!(a.as_str(), "--install" | "--dev")) {
        return Err(format!("unknown argument {a:?}\n\n{USAGE}"));
    }
    let e = env::prepare()?;
    let profile = if rest.iter().any(|a| a == "--dev") { "dev" } else { "release" };
    let python = python(&e)?;
    let wheel = build(&e, &python, profile)?;
    let pip = pip_install(&python, &wheel);
    if rest.iter().any(|a| a == "--install") {
        crate::status(pip, "installing the wheel")?;
        eprintln!("[xtask] installed {} into {}", wheel.display(), python.display());
    } else {
        println!("{}", shown(&pip));
    }
    Ok(())
}

/// The venv's Python (`$FSP_PYTHON`); with a libtorch of one's own (`LIBTORCH`) the `python3` on
/// `PATH`, which then needs maturin (and torch 2.13 or that libtorch's rpath) itself.
fn python(e: &Env) -> Result<PathBuf, String> {
    Ok(PathBuf::from(e.var("FSP_PYTHON").unwrap_or("python3")))
}

/// Build the wheel with `profile`; returns its path.
fn build(e: &Env, python: &Path, profile: &str) -> Result<PathBuf, String> {
    let root = env::workspace_root();
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    let out = target.join("wheels");
    // one wheel of the package in the folder, so the pip command names the one just built
    if let Ok(entries) = std::fs::read_dir(&out) {
        for entry in entries.flatten() {
            if is_package_wheel(&entry.path()) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    let mut maturin = Command::new(python);
    maturin.args(["-m", "maturin", "build", "--quiet", "--strip", "--profile", profile]);
    maturin.arg("--manifest-path").arg(root.join("python").join("Cargo.toml"));
    maturin.arg("--out").arg(&out).arg("--interpreter").arg(python);
    // the wheel links the venv's libtorch and the system's OpenCV: no manylinux repair
    maturin.args(["--compatibility", "linux", "--auditwheel", "skip"]);
    maturin.env("CARGO_TARGET_DIR", &target);
    e.apply(&mut maturin);
    crate::status(maturin, "building the Python wheel (maturin; `pip install maturin` where it is missing)")?;
    let built = std::fs::read_dir(&out)
        .map_err(|err| format!("reading {}: {err}", out.display()))?
        .flatten()
        .map(|entry| entry.path())
        .find(|p| is_package_wheel(p));
    built.ok_or_else(|| format!("maturin wrote no fisheye_superpoint wheel into {}", out.display()))
}

fn is_package_wheel(p: &Path) -> bool {
    let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    name.starts_with("fisheye_superpoint-") && name.ends_with(".whl")
}

/// `python -m pip install --force-reinstall --no-deps WHEEL` (torch and numpy are the venv's).
fn pip_install(python: &Path, wheel: &Path) -> Command {
    let mut pip = Command::new(python);
    pip.args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "--disable-pip-version-check",
        "--force-reinstall",
        "--no-deps",
    ]);
    pip.arg(wheel);
    pip
}

fn shown(cmd: &Command) -> String {
    let mut parts = vec![cmd.get_program().to_string_lossy().into_owned()];
    parts.extend(cmd.get_args().map(|a| a.to_string_lossy().into_owned()));
    parts.join(" ")
}

/// The Python package's tests, for `cargo xtask test`: build the wheel (dev profile, reusing the
/// test build), install it into the venv and run `pytest python/tests`, whose skips go to the
/// runner's skip log like the Rust tests' (`python/tests/conftest.py`). Without the venv's Python
/// (a `LIBTORCH` of one's own) the suite is skipped, visibly — and fails under `CI=true`.
pub fn pytest(e: &Env, skip_log: &Path) -> Result<(), String> {
    let Some(python) = e.var("FSP_PYTHON").map(PathBuf::from) else {
        let why = "skipped: python/tests: $FSP_PYTHON is not set (a LIBTORCH of one's own): the Python \
                   package is not built";
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            return Err(format!("CI=true but {}", why.trim_start_matches("skipped: ")));
        }
        eprintln!("{why}");
        let line = format!("{why}\n");
        let appended = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(skip_log)
            .and_then(|mut f| std::io::Write::write_all(&mut f, line.as_bytes()));
        return appended.map_err(|err| format!("writing {}: {err}", skip_log.display()));
    };
    let wheel = build(e, &python, "dev")?;
    crate::status(pip_install(&python, &wheel), "installing the Python wheel into the venv")?;
    let root = env::workspace_root();
    let mut test = Command::new(&python);
    test.args(["-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider"]);
    test.arg(root.join("python").join("tests"));
    test.current_dir(&root);
    test.env(crate::SKIP_LOG_ENV, skip_log);
    e.apply(&mut test);
    crate::status(test, "pytest python/tests")
}
