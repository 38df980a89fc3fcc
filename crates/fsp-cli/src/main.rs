//! `fsp`: every command of the project. Normally started through `cargo xtask <command>`, which
//! prepares libtorch and OpenCV first; the binary also runs directly (libtorch's path is baked in).

fn main() -> std::process::ExitCode {
    fsp_cli::main()
}
