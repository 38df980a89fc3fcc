//! Bake libtorch's library directory into the extension module as an rpath, as the other crates
//! that link libtorch do for their binaries (`FSP_TORCH_LIB`, set by `cargo xtask`; `LIBTORCH` is
//! the user's override). The package's `__init__.py` also imports torch first, which loads the same
//! libraries into the process, so a wheel copied into another venv with torch 2.13 imports too.
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-env-changed=FSP_TORCH_LIB");
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    let dir = std::env::var_os("FSP_TORCH_LIB")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("LIBTORCH").map(|d| PathBuf::from(d).join("lib")));
    if let Some(dir) = dir {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.display());
    }
}
