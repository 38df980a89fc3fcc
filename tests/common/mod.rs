//! Fixtures shared by the binary's tests.

use std::path::{Path, PathBuf};

/// A camera of WoodScape's 1280×966 frame (coefficients close to its front camera's), written as
/// `DIR/cam.json` in our camera format; returns the path.
pub fn write_frame_camera(dir: &Path) -> PathBuf {
    let cam =
        fisheye_camera::FisheyeCamera::new(&[330.0, -25.0, 40.0, -6.5], [640.3, 482.7], 1.0, [1280, 966])
            .unwrap();
    let path = dir.join("cam.json");
    fisheye_camera::io::write_camera_json(&path, &cam, &serde_json::Map::new()).unwrap();
    path
}
