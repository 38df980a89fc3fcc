//! `cargo xtask` — the project's runner.
//!
//! It builds with nothing but the standard library, so it works on a fresh machine. For every command it
//! first prepares the environment the real binaries need (see [`env`]): libtorch through a cached Python
//! venv holding `torch==2.13.0`, and OpenCV through the system packages. Then it either runs the test
//! suite (`cargo xtask test`) or builds the `fsp` binary in release mode and runs it with the arguments:
//! every command that is not one of the runner's own goes to `fsp`, which owns the list of commands.

mod env;
mod wheel;

use std::process::{Command, ExitCode};

fn usage() -> String {
    String::from(
        "cargo xtask <COMMAND> [ARGS...]\n\n\
         Runner commands:\n  \
         test            Format check, clippy (warnings are errors) and the whole workspace's tests\n  \
         setup           Only prepare libtorch (cached venv) and OpenCV (system packages)\n  \
         wheel           Build the Python package's wheel into target/wheels (--install: pip-install it into the venv)\n  \
         env             Print shell exports for using cargo/the binaries directly: eval \"$(cargo xtask env)\"\n\n\
         Any other command is a project command: it runs the release `fsp` binary with the arguments\n\
         (`cargo xtask <COMMAND> --help` explains each; the list follows).\n\n\
         Environment: LIBTORCH (use this libtorch instead of the cached venv), FSP_CACHE_DIR (cache root,\n\
         default $XDG_CACHE_HOME/fisheye-superpoint or ~/.cache/fisheye-superpoint), FSP_SKIP_OPENCV_INSTALL=1.\n",
    )
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(cmd) = args.first().map(String::as_str) else {
        eprint!("{}", usage());
        return ExitCode::from(2);
    };
    let rest = &args[1..];
    let result = match cmd {
        "-h" | "--help" | "help" => {
            print!("{}", usage());
            let _ = std::io::Write::flush(&mut std::io::stdout());
            // The project commands are the binary's own list, printed by the binary.
            run_fsp(&["--help".to_string()])
        }
        "setup" => env::prepare().map(|_| ()),
        "env" => env::prepare().map(|e| print!("{}", e.shell_exports())),
        "test" => run_tests(rest),
        "wheel" => wheel::run(rest),
        _ => run_fsp(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn status(mut cmd: Command, what: &str) -> Result<(), String> {
    let st = cmd.status().map_err(|e| format!("{what}: could not start: {e}"))?;
    if st.success() {
        Ok(())
    } else {
        Err(format!("{what} failed ({st})"))
    }
}

/// `cargo xtask test [--no-lint] [-- <cargo test args>]`
fn run_tests(rest: &[String]) -> Result<(), String> {
    if rest.iter().any(|a| a == "-h" || a == "--help") {
        println!(
            "cargo xtask test [--no-lint | --python] [-- ARGS]\n\n\
             Prepares libtorch and OpenCV, then runs `cargo fmt --check`, `cargo clippy --workspace\n\
             --all-targets -D warnings` and `cargo test --workspace` (ARGS go to cargo test), then\n\
             builds the Python package (dev profile), installs it into the venv and runs its pytest\n\
             suite (python/tests), and lists the tests that skipped something (a fixture, the Python\n\
             environment or bf16 hardware missing; under CI=true a missing fixture or Python fails\n\
             instead). --python runs only the Python package's step."
        );
        return Ok(());
    }
    let python_only = rest.iter().any(|a| a == "--python");
    let lint = !python_only && !rest.iter().any(|a| a == "--no-lint");
    let extra: Vec<&String> = rest.iter().skip_while(|a| *a != "--").skip(1).collect();
    let e = env::prepare()?;
    if lint {
        let mut fmt = cargo();
        fmt.args(["fmt", "--all", "--", "--check"]);
        status(fmt, "cargo fmt --check (run `cargo fmt --all` to fix)")?;
        let mut clippy = cargo();
        // The lint levels themselves are the workspace's (`[workspace.lints]` in Cargo.toml).
        clippy.args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]);
        e.apply(&mut clippy);
        status(clippy, "cargo clippy")?;
    }
    let mut test = cargo();
    test.args(["test", "--workspace"]);
    test.args(extra);
    e.apply(&mut test);
    // Every test that skips something appends a line to this file (crates/test-support); libtest
    // hides a passing test's output, so the runner lists them.
    let skips = std::env::temp_dir().join(format!("fsp-test-skips-{}.log", std::process::id()));
    let _ = std::fs::remove_file(&skips);
    test.env(SKIP_LOG_ENV, &skips);
    let mut result = if python_only { Ok(()) } else { status(test, "cargo test") };
    if result.is_ok() {
        result = wheel::pytest(&e, &skips);
    }
    match std::fs::read_to_string(&skips) {
        Ok(text) => eprint!("{}", skip_summary(&text)),
        Err(_) if result.is_ok() => eprintln!("[xtask] no test skipped"),
        Err(_) => {}
    }
    let _ = std::fs::remove_file(&skips);
    result
}

/// The variable `test_support::SKIP_LOG_ENV` names: the file each skip is appended to.
const SKIP_LOG_ENV: &str = "FSP_SKIP_LOG";

/// `N tests skipped:` and the skip lines (`skipped: <test>: <why>`), sorted; a test that skipped two
/// parts counts once.
fn skip_summary(log: &str) -> String {
    let mut lines: Vec<&str> = log.lines().filter(|l| !l.trim().is_empty()).collect();
    lines.sort_unstable();
    lines.dedup();
    let mut tests: Vec<&str> = lines
        .iter()
        .map(|l| l.strip_prefix("skipped: ").unwrap_or(l))
        .map(|l| l.split_once(": ").map_or(l, |(name, _)| name))
        .collect();
    tests.sort_unstable();
    tests.dedup();
    let mut out = match tests.len() {
        0 => return "[xtask] no test skipped\n".into(),
        1 => "[xtask] 1 test skipped:\n".to_string(),
        n => format!("[xtask] {n} tests skipped:\n"),
    };
    for l in lines {
        out += &format!("  {l}\n");
    }
    out
}

/// Build the release `fsp` binary and run it with the given arguments.
fn run_fsp(args: &[String]) -> Result<(), String> {
    let e = env::prepare()?;
    let mut build = cargo();
    build.args(["build", "--release", "--quiet", "-p", "fsp-cli", "--bin", "fsp"]);
    e.apply(&mut build);
    status(build, "building the fsp binary")?;
    let target = std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| {
        let root = env::workspace_root();
        root.join("target").to_string_lossy().into_owned()
    });
    let bin = std::path::Path::new(&target).join("release").join("fsp");
    let mut run = Command::new(&bin);
    run.args(args);
    e.apply(&mut run);
    let st = run.status().map_err(|err| format!("could not start {}: {err}", bin.display()))?;
    if st.success() {
        Ok(())
    } else {
        // The binary already printed its own error; just propagate the exit code.
        std::process::exit(st.code().unwrap_or(1));
    }
}

#[cfg(test)]
mod tests {
    use super::skip_summary;

    #[test]
    fn skips_are_listed_and_counted_by_test() {
        let log = "skipped: b::t: no bf16 hardware\nskipped: a/x::t: fixture f not found\n\
                   skipped: a/x::t: fixture g not found\n";
        assert_eq!(
            skip_summary(log),
            "[xtask] 2 tests skipped:\n  skipped: a/x::t: fixture f not found\n  \
             skipped: a/x::t: fixture g not found\n  skipped: b::t: no bf16 hardware\n"
        );
        assert_eq!(skip_summary(""), "[xtask] no test skipped\n");
    }
}
