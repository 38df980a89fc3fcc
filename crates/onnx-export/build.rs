//! Bake libtorch's library directory into this crate's binaries (tests) as an rpath so they start
//! without LD_LIBRARY_PATH. `FSP_TORCH_LIB` is set by `cargo xtask`.
fn main() {
    println!("cargo:rerun-if-env-changed=FSP_TORCH_LIB");
    if let Ok(dir) = std::env::var("FSP_TORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
