//! Environment preparation: libtorch (cached venv) and OpenCV (system packages).
//!
//! libtorch: unless `LIBTORCH` is set, a venv under the cache directory holds `torch==2.13.0` (the
//! version tch 0.26 is built against) plus the few Python packages the project's reference scripts
//! and sample builder use. Builds then see `LIBTORCH_USE_PYTORCH=1` with that venv's python first on
//! `PATH`, and `FSP_TORCH_LIB` (the directory holding `libtorch*.so`), which the crates that link
//! libtorch bake in as an rpath so their binaries also start when run directly.
//!
//! OpenCV: the `opencv` crate needs `libopencv-dev`, `clang` and `libclang-dev`. When they are
//! missing, the runner installs them with apt-get if it runs as root, or says exactly what to run.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The torch version tch 0.26 expects.
pub const TORCH_VERSION: &str = "2.13.0";
/// Python packages installed into the venv besides torch (reference scripts, sample photographs,
/// the Python package's build and tests: maturin, pytest; the ONNX export's check: onnx, onnxruntime).
const PY_EXTRAS: &[&str] =
    &["numpy", "safetensors", "scikit-image", "maturin", "pytest", "onnx", "onnxruntime"];
const APT_PACKAGES: &[&str] = &["libopencv-dev", "clang", "libclang-dev"];

/// Variables to set on every cargo/binary invocation.
pub struct Env {
    vars: Vec<(String, String)>,
}

impl Env {
    pub fn apply(&self, cmd: &mut Command) {
        for (k, v) in &self.vars {
            cmd.env(k, v);
        }
    }

    /// The value this environment gives `name`, if any.
    pub fn var(&self, name: &str) -> Option<&str> {
        self.vars.iter().rev().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    pub fn shell_exports(&self) -> String {
        self.vars.iter().map(|(k, v)| format!("export {k}='{}'\n", v.replace('\'', "'\\''"))).collect()
    }
}

pub fn workspace_root() -> PathBuf {
    // xtask lives in <root>/xtask.
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask has a parent directory").to_path_buf()
}

pub fn cache_dir() -> PathBuf {
    if let Ok(d) = std::env::var("FSP_CACHE_DIR") {
        return PathBuf::from(d);
    }
    let base = std::env::var("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|_| std::env::var("HOME").map(|h| Path::new(&h).join(".cache")))
        .unwrap_or_else(|_| std::env::temp_dir());
    base.join("fisheye-superpoint")
}

pub fn prepare() -> Result<Env, String> {
    let mut vars = Vec::new();
    let torch_lib = prepare_torch(&mut vars)?;
    prepend_path_var(&mut vars, "LD_LIBRARY_PATH", &torch_lib);
    vars.push(("FSP_TORCH_LIB".into(), torch_lib.to_string_lossy().into_owned()));
    vars.push(("FSP_CACHE_DIR".into(), cache_dir().to_string_lossy().into_owned()));
    prepare_opencv()?;
    Ok(Env { vars })
}

fn prepend_path_var(vars: &mut Vec<(String, String)>, name: &str, dir: &Path) {
    let old = std::env::var(name).unwrap_or_default();
    let dir = dir.to_string_lossy();
    let new = if old.is_empty() {
        dir.into_owned()
    } else if old.split(':').any(|p| p == dir) {
        old
    } else {
        format!("{dir}:{old}")
    };
    vars.push((name.into(), new));
}

/// Returns the directory holding libtorch's shared libraries.
fn prepare_torch(vars: &mut Vec<(String, String)>) -> Result<PathBuf, String> {
    if let Ok(lt) = std::env::var("LIBTORCH") {
        let lib = Path::new(&lt).join("lib");
        if !lib.is_dir() {
            return Err(format!("LIBTORCH={lt} has no lib/ directory"));
        }
        return Ok(lib);
    }
    let venv = cache_dir().join(format!("torch-{TORCH_VERSION}"));
    let python = venv.join("bin").join("python");
    let ready = venv.join(".fsp-ready");
    let wanted = format!("torch=={TORCH_VERSION} {}", PY_EXTRAS.join(" "));
    let is_ready = std::fs::read_to_string(&ready).map(|s| s.trim() == wanted).unwrap_or(false);
    if !is_ready {
        install_venv(&venv, &python, &wanted)?;
        std::fs::write(&ready, &wanted).map_err(|e| format!("writing {}: {e}", ready.display()))?;
    }
    let lib = torch_lib_dir(&venv).ok_or_else(|| {
        format!("no torch/lib directory under {}; delete the venv and retry", venv.display())
    })?;
    vars.push(("LIBTORCH_USE_PYTORCH".into(), "1".into()));
    vars.push(("PYTHON_SYS_EXECUTABLE".into(), python.to_string_lossy().into_owned()));
    vars.push(("FSP_PYTHON".into(), python.to_string_lossy().into_owned()));
    prepend_path_var(vars, "PATH", &venv.join("bin"));
    Ok(lib)
}

fn torch_lib_dir(venv: &Path) -> Option<PathBuf> {
    let libdir = venv.join("lib");
    for entry in std::fs::read_dir(&libdir).ok()?.flatten() {
        let cand = entry.path().join("site-packages").join("torch").join("lib");
        if cand.join("libtorch_cpu.so").exists() {
            return Some(cand);
        }
    }
    None
}

fn install_venv(venv: &Path, python: &Path, wanted: &str) -> Result<(), String> {
    let manual = format!("python3 -m venv {v} && {v}/bin/pip install {wanted}", v = venv.display());
    eprintln!(
        "[xtask] preparing libtorch: installing {wanted} into {} (once; a few minutes)",
        venv.display()
    );
    if !python.exists() {
        std::fs::create_dir_all(venv.parent().unwrap_or(venv))
            .map_err(|e| format!("creating {}: {e}", venv.display()))?;
        let py = std::env::var("FSP_BASE_PYTHON").unwrap_or_else(|_| "python3".into());
        let st = Command::new(&py).args(["-m", "venv"]).arg(venv).status();
        if !matches!(st, Ok(s) if s.success()) {
            return Err(format!("creating the torch venv failed. Run by hand:\n  {manual}"));
        }
    }
    let mut pip = Command::new(python);
    pip.args(["-m", "pip", "install", "--disable-pip-version-check", "-q"]);
    pip.args(wanted.split(' '));
    let st = pip.status();
    if !matches!(st, Ok(s) if s.success()) {
        return Err(format!("installing torch into the venv failed. Run by hand:\n  {manual}"));
    }
    Ok(())
}

fn have_opencv() -> bool {
    let pc = Command::new("pkg-config").args(["--exists", "opencv4"]).status();
    let clang = Path::new("/usr/bin/clang").exists() || which("clang");
    let libclang =
        ["/usr/lib/llvm-14/lib", "/usr/lib/llvm-15/lib", "/usr/lib/llvm-16/lib", "/usr/lib/x86_64-linux-gnu"]
            .iter()
            .any(|d| has_libclang(Path::new(d)))
            || std::env::var("LIBCLANG_PATH").is_ok();
    matches!(pc, Ok(s) if s.success()) && clang && libclang
}

fn has_libclang(dir: &Path) -> bool {
    std::fs::read_dir(dir)
        .map(|rd| rd.flatten().any(|e| e.file_name().to_string_lossy().starts_with("libclang")))
        .unwrap_or(false)
}

fn which(prog: &str) -> bool {
    std::env::var("PATH").unwrap_or_default().split(':').any(|d| Path::new(d).join(prog).exists())
}

fn prepare_opencv() -> Result<(), String> {
    if have_opencv() {
        return Ok(());
    }
    let manual = format!("apt-get update && apt-get install -y {}", APT_PACKAGES.join(" "));
    if std::env::var("FSP_SKIP_OPENCV_INSTALL").is_ok() {
        return Err(format!("OpenCV development files are missing. Install them with:\n  {manual}"));
    }
    let is_root = Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false);
    let (prog, pre): (&str, Vec<&str>) =
        if is_root { ("apt-get", vec![]) } else { ("sudo", vec!["-n", "apt-get"]) };
    eprintln!("[xtask] preparing OpenCV: apt-get install {}", APT_PACKAGES.join(" "));
    let ok_update = Command::new(prog).args(&pre).args(["update", "-q"]).status();
    let ok_install = Command::new(prog)
        .args(&pre)
        .args(["install", "-y", "-q"])
        .args(APT_PACKAGES)
        .env("DEBIAN_FRONTEND", "noninteractive")
        .status();
    if matches!(ok_update, Ok(s) if s.success())
        && matches!(ok_install, Ok(s) if s.success())
        && have_opencv()
    {
        Ok(())
    } else {
        Err(format!("installing OpenCV's system packages failed. Run as root:\n  {manual}"))
    }
}
