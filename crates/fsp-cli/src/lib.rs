//! The `fsp` command line: argument parsing, progress display and exit codes. Every command builds
//! the typed configuration of a library function (`benchmarks`, `pipeline`, the geometry crates)
//! from its flags and calls it. The binary (`src/main.rs`) only calls [`main`].

mod adapt_cmd;
mod bench_cmd;
mod camera_cmd;
mod compute_args;
mod demo_cmd;
mod export_cmd;
mod fisheye_set_cmd;
mod mask_cmd;
mod net_cmd;
mod number;
mod progress;
mod samples_cmd;
mod shapes_cmd;
mod size;
mod stdout;
mod train_cmd;
mod warp_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "fsp",
    version,
    about = "FisheyeSuperPoint: fisheye geometry, keypoints, training and benchmarks"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Print the model, parameters, size, principal point, theta_max, field of view and validity of a camera file.
    CameraInfo(camera_cmd::CameraInfoArgs),
    /// Write a camera file in another format (OpenCV, Kalibr, Basalt, …) where the model fits it exactly.
    ConvertCamera(camera_cmd::ConvertCameraArgs),
    /// Fit the radial-polynomial model to a RobotCar SDK distortion LUT.
    FitCamera(camera_cmd::FitCameraArgs),
    /// Sample disjoint train/test warp banks and write their LUT files.
    MakeLuts(warp_cmd::MakeLutsArgs),
    /// Warp one image through one warp of a bank.
    WarpImage(warp_cmd::WarpImageArgs),
    /// Write the paper's Figure 3: original, warped, unwarped, |difference|.
    WarpFigure(warp_cmd::WarpFigureArgs),
    /// Write the keypoint mask of a frame's image circle (the lit disc, eroded) for --mask.
    MakeMask(mask_cmd::MakeMaskArgs),
    /// Detect keypoints and descriptors with SuperPoint weights.
    Detect(net_cmd::DetectArgs),
    /// Draw mutual-nearest-neighbour matches between two images.
    Match(net_cmd::MatchArgs),
    /// Export SuperPoint weights as an ONNX graph: probability map and dense descriptors.
    ExportOnnx(export_cmd::ExportOnnxArgs),
    /// Generate the synthetic-shapes dataset.
    Shapes(shapes_cmd::ShapesArgs),
    /// Repeatability and homography correctness on HPatches (the paper's Tables 1 and 2).
    BenchHpatches(bench_cmd::BenchHpatchesArgs),
    /// Repeatability, M_c and RMSE on fisheye pairs from RobotCar or any fisheye folder (Tables 1 and 2).
    EvalRobotcar(bench_cmd::EvalRobotcarArgs),
    /// Relative pose (pose AUC, errors, match precision) on rendered scenes seen from two poses and by a two-camera rig.
    EvalPose(bench_cmd::EvalPoseArgs),
    /// Fisheye or homographic adaptation: pseudo ground-truth keypoints for a folder of images.
    Adapt(adapt_cmd::AdaptArgs),
    /// Build (once, into the cache) the embedded HPatches- and RobotCar-layout sample sets.
    MakeSamples(samples_cmd::MakeSamplesArgs),
    /// Build (once, into the cache) the fisheye training set: train, validation and test splits.
    MakeFisheyeSet(fisheye_set_cmd::MakeFisheyeSetArgs),
    /// Train MagicPoint, adapt the training images, train (Fisheye)SuperPoint — or one stage alone.
    Train(train_cmd::TrainArgs),
    /// Redraw a training stage's loss and validation figure from its log (also while it trains).
    PlotRun(train_cmd::PlotRunArgs),
    /// The whole project on the sample data: train both modes, evaluate, report (the README's first command).
    Demo(demo_cmd::DemoArgs),
    /// Print a shell completion script, e.g. `fsp completions bash > ~/.local/share/bash-completion/completions/fsp`.
    Completions(CompletionsArgs),
}

#[derive(clap::Args)]
struct CompletionsArgs {
    /// The shell: bash, zsh, fish, elvish or powershell.
    shell: clap_complete::Shell,
}

/// The completion script of `shell` for the whole command line.
fn completion_script(args: &CompletionsArgs) -> String {
    let mut cmd = <Cli as clap::CommandFactory>::command();
    let mut out = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "fsp", &mut out);
    String::from_utf8_lossy(&out).into_owned()
}

/// Parse the process's arguments; `--help` and `--version` are printed through [`stdout::print`]
/// (a closed or full standard output is then a clean exit, not a panic) and end the program with
/// status 0, a refused command line is printed to standard error and ends it with status 2.
fn parse() -> Result<Cli, ExitCode> {
    let e = match Cli::try_parse() {
        Ok(cli) => return Ok(cli),
        Err(e) => e,
    };
    let code = ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
    if e.use_stderr() {
        // clap ignores a failing write to standard error itself
        let _ = e.print();
        return Err(code);
    }
    let text = if std::io::IsTerminal::is_terminal(&std::io::stdout()) {
        e.render().ansi().to_string()
    } else {
        e.render().to_string()
    };
    match stdout::print(&text) {
        Ok(()) => Err(code),
        Err(err) => {
            eprintln!("error: {err:#}");
            Err(ExitCode::FAILURE)
        }
    }
}

/// Parse the process's arguments, run the command, and turn its result into the exit code.
pub fn main() -> ExitCode {
    let cli = match parse() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    let result = match cli.cmd {
        Cmd::CameraInfo(a) => camera_cmd::camera_info(a),
        Cmd::ConvertCamera(a) => camera_cmd::convert_camera(a),
        Cmd::FitCamera(a) => camera_cmd::fit_camera(a),
        Cmd::MakeLuts(a) => warp_cmd::make_luts(a),
        Cmd::WarpImage(a) => warp_cmd::warp_image(a),
        Cmd::WarpFigure(a) => warp_cmd::warp_figure(a),
        Cmd::MakeMask(a) => mask_cmd::make_mask(a),
        Cmd::Detect(a) => net_cmd::detect(a),
        Cmd::Match(a) => net_cmd::match_images(a),
        Cmd::ExportOnnx(a) => export_cmd::export_onnx(a),
        Cmd::Shapes(a) => shapes_cmd::shapes(a),
        Cmd::BenchHpatches(a) => bench_cmd::bench_hpatches(a),
        Cmd::EvalRobotcar(a) => bench_cmd::eval_robotcar(a),
        Cmd::EvalPose(a) => bench_cmd::eval_pose(a),
        Cmd::Adapt(a) => adapt_cmd::run_adapt(a),
        Cmd::MakeSamples(a) => samples_cmd::make_samples(a),
        Cmd::MakeFisheyeSet(a) => fisheye_set_cmd::make_fisheye_set(a),
        Cmd::Train(a) => train_cmd::train(a),
        Cmd::PlotRun(a) => train_cmd::plot_run(a),
        Cmd::Demo(a) => demo_cmd::demo(a),
        Cmd::Completions(a) => stdout::print(&completion_script(&a)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parse error of a command line, or `None` when it parses.
    fn parse_error(args: &[&str]) -> Option<String> {
        Cli::try_parse_from(std::iter::once("fsp").chain(args.iter().copied())).err().map(|e| e.to_string())
    }

    #[test]
    fn empty_work_and_oversized_requests_are_refused_by_the_parser() {
        let cases: [(&[&str], &str); 7] = [
            (&["eval-robotcar", "--out", "o", "--count", "0"], "nothing to do"),
            (&["bench-hpatches", "--out", "o", "--max-sequences", "0"], "nothing to do"),
            (&["make-luts", "--camera", "c.json", "--out", "o", "--train", "0"], "nothing to do"),
            (&["make-luts", "--camera", "c.json", "--out", "o", "--train", "100000000"], "above the limit"),
            (&["make-luts", "--camera", "c.json", "--out", "o", "--size", "100000"], "must be 16 to"),
            (&["adapt", "--weights", "w", "--images", "i", "--out", "o", "--num", "0"], "nothing to do"),
            (&["make-fisheye-set", "--count", "0"], "nothing to do"),
        ];
        for (args, want) in cases {
            let e = parse_error(args).unwrap_or_else(|| panic!("{args:?} parsed"));
            assert!(e.contains(want), "{args:?}: {e}");
        }
    }

    #[test]
    fn every_command_and_every_flag_is_described_in_one_layout() {
        let cmd = <Cli as clap::CommandFactory>::command();
        let mut missing = Vec::new();
        for sub in cmd.get_subcommands() {
            if sub.get_about().is_none() {
                missing.push(format!("{}: no description", sub.get_name()));
            }
            for arg in sub.get_arguments() {
                let id = arg.get_id().as_str();
                if id == "help" || id == "version" {
                    continue;
                }
                match arg.get_help().map(|h| h.to_string()) {
                    None => missing.push(format!("{} --{id}: no help", sub.get_name())),
                    // one layout: a sentence that starts with a capital letter (or a flag, a
                    // symbol or a number); clap drops the full stop of a one-line help
                    Some(h) => {
                        let h = h.trim();
                        let starts = h.chars().next().is_some_and(|c| !c.is_lowercase());
                        if !starts || h.len() < 12 {
                            missing.push(format!("{} --{id}: {h:?}", sub.get_name()));
                        }
                    }
                }
            }
        }
        assert!(missing.is_empty(), "flags without a help sentence:\n{}", missing.join("\n"));
    }

    #[test]
    fn every_command_that_reports_progress_or_writes_files_has_quiet() {
        let cmd = <Cli as clap::CommandFactory>::command();
        // camera-info's and completions' output is their result
        let without: Vec<&str> = cmd
            .get_subcommands()
            .filter(|s| !["camera-info", "completions"].contains(&s.get_name()))
            .filter(|s| !s.get_arguments().any(|a| a.get_id() == "quiet"))
            .map(|s| s.get_name())
            .collect();
        assert!(without.is_empty(), "commands without --quiet: {without:?}");
    }

    #[test]
    fn completions_cover_every_command_and_top_k_replaces_k() {
        let script = completion_script(&CompletionsArgs { shell: clap_complete::Shell::Bash });
        for c in ["eval-robotcar", "bench-hpatches", "detect", "train", "completions", "--top-k"] {
            assert!(script.contains(c), "{c} missing from the bash completions");
        }
        assert!(parse_error(&["detect", "--image", "a.png", "--out", "o", "--top-k", "5"]).is_none());
        assert!(parse_error(&["detect", "--image", "a.png", "--out", "o", "--k", "5"]).is_none());
        assert!(parse_error(&["completions", "tcsh"]).is_some());
    }

    #[test]
    fn every_command_with_a_mask_takes_auto() {
        for args in [
            &["detect", "--image", "a.png", "--out", "o", "--mask", "auto"][..],
            &["match", "--image", "a.png", "--image", "b.png", "--out", "m", "--mask", "auto"],
            &["adapt", "--weights", "w", "--images", "d", "--out", "o", "--mask", "auto"],
            &["train", "--out", "r", "--mask", "auto"],
            &["eval-robotcar", "--out", "o", "--mask", "auto"],
            &["make-mask", "--image", "a.png", "--out", "m.png", "--erode", "0"],
        ] {
            assert_eq!(parse_error(args), None, "{args:?}");
        }
        let e = parse_error(&["detect", "--image", "a.png", "--out", "o", "--mask", ""]).unwrap();
        assert!(e.contains("auto"), "{e}");
        assert!(
            parse_error(&["make-mask", "--image", "a.png", "--out", "m.png", "--erode", "9999"]).is_some()
        );
    }

    #[test]
    fn every_real_valued_flag_refuses_nan_and_out_of_range_values() {
        let cases: [(&[&str], &str); 6] = [
            (&["eval-robotcar", "--out", "o", "--eps", "NaN"], "--eps"),
            (&["bench-hpatches", "--out", "o", "--eps=-1"], "--eps"),
            (&["detect", "--image", "i.png", "--out", "o", "--threshold", "NaN"], "--threshold"),
            (&["adapt", "--weights", "w", "--images", "d", "--out", "o", "--threshold", "2"], "--threshold"),
            (
                &["make-luts", "--camera", "c", "--out", "o", "--max-rotation-deg", "inf"],
                "--max-rotation-deg",
            ),
            (&["make-luts", "--camera", "c", "--out", "o", "--max-translation=-0.1"], "--max-translation"),
        ];
        for (args, flag) in cases {
            let e = parse_error(args).unwrap_or_else(|| panic!("{args:?} parsed"));
            assert!(e.contains(flag) && e.contains("expected"), "{args:?}: {e}");
        }
        // the defaults and ordinary values still parse
        assert_eq!(parse_error(&["eval-robotcar", "--out", "o", "--eps", "2.5"]), None);
        assert_eq!(parse_error(&["detect", "--image", "i.png", "--out", "o", "--threshold", "0"]), None);
    }
}
