//! Bake libtorch's library directory into binaries linking this crate (tests, benches, `fsp`) as an
//! rpath so they start without LD_LIBRARY_PATH, and keep `libtorch_cuda` in their NEEDED list:
//! nothing references its symbols directly, so the linker's `--as-needed` would drop it and CUDA
//! would never be found. `FSP_TORCH_LIB` is set by `cargo xtask`; `LIBTORCH` is the user's override.
use std::path::PathBuf;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(torch_cuda)");
    println!("cargo:rerun-if-env-changed=FSP_TORCH_LIB");
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    let dir = std::env::var_os("FSP_TORCH_LIB")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("LIBTORCH").map(|d| PathBuf::from(d).join("lib")));
    let Some(dir) = dir else { return };
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.display());
    // `cfg(torch_cuda)` makes `device::cuda_link_anchor` reference one C symbol of libtorch_cuda: a referenced
    // library survives `--as-needed` in every binary linking this crate, `fsp` included (a
    // `-Wl,--no-as-needed` link argument would only reach this crate's own tests and benches, and
    // the `-as-needed` link modifier is nightly-only).
    if dir.join("libtorch_cuda.so").exists() {
        println!("cargo:rustc-link-search=native={}", dir.display());
        println!("cargo:rustc-cfg=torch_cuda");
    }
}
