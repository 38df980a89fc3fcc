//! Cameras and images for the tests (made-up parameters, no fixture data).

use fisheye_camera::FisheyeCamera;
use image::{GrayImage, Luma};

/// A WoodScape-like 1280×966 radial-polynomial camera (θ_max = π), centre-cropped and scaled to
/// `side × side`.
pub fn test_camera(side: u32) -> FisheyeCamera {
    FisheyeCamera::new(&[330.0, -25.0, 40.0, -6.5], [640.3, 482.7], 1.0, [1280, 966])
        .unwrap()
        .square_resized(side)
        .unwrap()
}

/// An equidistant camera `ρ = f·θ` with `f = side·80/256`, centred.
pub fn test_camera_equidistant(side: u32) -> FisheyeCamera {
    let c = (side as f64 - 1.0) / 2.0;
    FisheyeCamera::new(&[side as f64 * 80.0 / 256.0], [c, c], 1.0, [side, side]).unwrap()
}

/// A smooth grey image: a sum of low-frequency sinusoids in 20..235.
pub fn smooth_image(w: u32, h: u32) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| {
        let (u, v) = (x as f64 / w as f64, y as f64 / h as f64);
        let s = (6.0 * u + 1.0).sin() * (4.0 * v).cos() + 0.5 * (9.0 * (u + v)).sin() + 0.3 * (5.0 * v).sin();
        Luma([(127.5 + 60.0 * s).round().clamp(0.0, 255.0) as u8])
    })
}
