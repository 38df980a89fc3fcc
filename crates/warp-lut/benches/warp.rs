//! `cargo bench -p warp-lut --bench warp`
//!
//! - `remap/{u8,f32}_{256,1024}`: bilinear warp of a full image through a fisheye warp map.
//!   The maps are also written to `target/remap-peer/` and, when `FSP_PYTHON` is set, the peer script
//!   `benches/cv2_remap_peer.py` times `cv2.remap` on the same maps and images in the same run.
//! - `lut/build_2000_256`: the 2000-warp bank at 256×256 built and written to a LUT file.
//! - `lut/load_2000_256`: opening (mmap) and fully verifying that file.
//! - `lut/compute_2000_256`: the maps of the same bank computed in memory only (no file), to
//!   separate computing from writing.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fisheye_camera::{Camera, FisheyeCamera};
use image::{GrayImage, Luma};
use rayon::prelude::*;
use std::path::PathBuf;
use warp_lut::lut::fill_maps;
use warp_lut::{
    remap_f32, remap_u8, FisheyeWarp, GrayF32, LutFile, PixelMapBuf, WarpBank, WarpParams, WarpSampling,
};

/// A WoodScape-like camera (made-up coefficients), centre-cropped and scaled to `side`.
fn camera(side: u32) -> FisheyeCamera {
    FisheyeCamera::new(&[330.0, -25.0, 40.0, -6.5], [640.3, 482.7], 1.0, [1280, 966])
        .unwrap()
        .square_resized(side)
        .unwrap()
}

fn image(side: u32) -> GrayImage {
    GrayImage::from_fn(side, side, |x, y| Luma([((x * 7 + y * 13 + (x * y) % 17) % 256) as u8]))
}

fn warp_map(side: u32) -> PixelMapBuf {
    let params = WarpParams { rotation_deg: [12.0, -20.0, 25.0], translation: [0.15, -0.1, 0.2] };
    PixelMapBuf::warp_map(&FisheyeWarp::new(camera(side), params).unwrap())
}

fn peer_dir() -> PathBuf {
    let target =
        std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| "../../target".into());
    target.join("remap-peer")
}

fn remap(c: &mut Criterion) {
    let dir = peer_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let mut g = c.benchmark_group("remap");
    for side in [256u32, 1024] {
        let map = warp_map(side);
        let img = image(side);
        let imgf = GrayF32::from_fn(side, side, |x, y| Luma([img.get_pixel(x, y)[0] as f32 / 255.0]));
        let bytes: Vec<u8> = map.view().as_slice().iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        atomic_file::write_bytes(&dir.join(format!("map_{side}.f32")), &bytes).unwrap();
        atomic_file::write_bytes(&dir.join(format!("image_{side}.u8")), img.as_raw()).unwrap();
        g.bench_function(format!("u8_{side}"), |b| b.iter(|| remap_u8(black_box(&img), map.view())));
        g.bench_function(format!("f32_{side}"), |b| b.iter(|| remap_f32(black_box(&imgf), map.view())));
    }
    g.finish();
    if let Some(py) = std::env::var_os("FSP_PYTHON") {
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/cv2_remap_peer.py");
        match std::process::Command::new(py).arg(&script).arg(&dir).output() {
            Ok(o) => {
                println!("{}", String::from_utf8_lossy(&o.stdout));
                eprint!("{}", String::from_utf8_lossy(&o.stderr));
            }
            Err(e) => eprintln!("cv2 peer not run: {e}"),
        }
    } else {
        eprintln!("FSP_PYTHON not set: cv2.remap peer not run");
    }
}

fn lut(c: &mut Criterion) {
    let cam = camera(256);
    let bank = WarpBank::sample(1, 2000, &WarpSampling::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("train_256x256.lut");
    let mut g = c.benchmark_group("lut");
    g.sample_size(10);
    g.bench_function("build_2000_256", |b| b.iter(|| LutFile::build(&path, &cam, &bank).unwrap()));
    g.bench_function("load_2000_256", |b| b.iter(|| LutFile::open_for(&path, &cam, &bank).unwrap().len()));
    let rays = cam.unproject_grid_f64();
    let warps: Vec<FisheyeWarp> =
        bank.warps.iter().map(|&p| FisheyeWarp::new(cam.clone(), p).unwrap()).collect();
    g.bench_function("compute_2000_256", |b| {
        b.iter(|| {
            warps.par_iter().for_each_init(
                || vec![[0f32; 2]; 2 * rays.len()],
                |buf, w| {
                    let (wm, um) = buf.split_at_mut(rays.len());
                    fill_maps(w, &rays, wm, um);
                    black_box(&buf[0]);
                },
            )
        })
    });
    g.finish();
}

criterion_group!(benches, remap, lut);
criterion_main!(benches);
