//! `--quiet` through the binary: the command does its work and prints nothing at all.

mod common;

use std::process::Command;

/// Run `fsp args` and return (success, stdout, stderr).
fn fsp(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp");
    (o.status.success(), String::from_utf8_lossy(&o.stdout).into(), String::from_utf8_lossy(&o.stderr).into())
}

#[test]
fn quiet_commands_print_nothing_and_still_write_their_outputs() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    common::write_frame_camera(d.path());
    let frames = d.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    for k in 0..3u32 {
        let img = image::GrayImage::from_fn(64, 48, |x, y| {
            image::Luma([((x * (5 + k) + y * 11 + x * y) % 251) as u8])
        });
        img.save(frames.join(format!("{k}.png"))).unwrap();
    }
    let weights = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/magicpoint/magicpoint.safetensors");
    let runs: [(Vec<String>, String); 3] = [
        (
            ["shapes", "--count", "2", "--size", "64x48", "--out", &p("shapes"), "--quiet"]
                .map(String::from)
                .to_vec(),
            p("shapes"),
        ),
        (
            [
                "make-luts",
                "--camera",
                &p("cam.json"),
                "--size",
                "32",
                "--train",
                "2",
                "--test",
                "1",
                "--out",
                &p("luts"),
                "--quiet",
            ]
            .map(String::from)
            .to_vec(),
            p("luts/train_bank.json"),
        ),
        (
            [
                "detect",
                "--weights",
                weights,
                "--image",
                frames.to_str().unwrap(),
                "--out",
                &p("det"),
                "--quiet",
            ]
            .map(String::from)
            .to_vec(),
            p("det/2.json"),
        ),
    ];
    for (args, output) in runs {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (ok, out, err) = fsp(&args);
        assert!(ok, "{args:?} failed: {err}");
        assert!(out.is_empty() && err.is_empty(), "{}: printed {out:?} / {err:?}", args[0]);
        assert!(std::path::Path::new(&output).exists(), "{}: {output} not written", args[0]);
    }
    // without --quiet the same command says what it wrote
    let (ok, out, _) = fsp(&["shapes", "--count", "1", "--size", "64x48", "--out", &p("shapes2")]);
    assert!(ok && out.contains("64×48"), "{out}");
}
