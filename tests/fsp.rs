//! The `fsp` binary, for the end-to-end tests.

fn main() -> std::process::ExitCode {
    fsp_cli::main()
}
