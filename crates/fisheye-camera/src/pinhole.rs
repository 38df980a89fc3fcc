//! The pinhole camera (undistorted images, e.g. RobotCar's undistorted intrinsics, HPatches).

use crate::Camera;
use anyhow::{bail, Result};

/// Pinhole camera: `u = cx + fx·X/Z`, `v = cy + fy·Y/Z`, valid for `Z > 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct PinholeCamera {
    /// `[fx, fy]` in pixels.
    pub focal: [f64; 2],
    /// `[cx, cy]` in pixels (`docs/conventions.md` §1 convention).
    pub principal_point: [f64; 2],
    /// `[width, height]` in pixels.
    pub size: [u32; 2],
}

impl PinholeCamera {
    pub fn new(focal: [f64; 2], principal_point: [f64; 2], size: [u32; 2]) -> Result<Self> {
        if !focal.iter().chain(principal_point.iter()).all(|v| v.is_finite())
            || focal[0] <= 0.0
            || focal[1] <= 0.0
        {
            bail!("pinhole focal lengths {focal:?} must be finite and > 0, principal point {principal_point:?} finite");
        }
        if size[0] == 0 || size[1] == 0 {
            bail!("image size {size:?} must be positive");
        }
        Ok(PinholeCamera { focal, principal_point, size })
    }
}

impl Camera for PinholeCamera {
    fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        if p[2].is_nan() || p[2] <= 0.0 {
            return None;
        }
        Some([
            self.principal_point[0] + self.focal[0] * p[0] / p[2],
            self.principal_point[1] + self.focal[1] * p[1] / p[2],
        ])
    }

    fn unproject(&self, px: [f64; 2]) -> Option<[f64; 3]> {
        let x = (px[0] - self.principal_point[0]) / self.focal[0];
        let y = (px[1] - self.principal_point[1]) / self.focal[1];
        let n = (x * x + y * y + 1.0).sqrt();
        if !n.is_finite() {
            return None;
        }
        Some([x / n, y / n, 1.0 / n])
    }

    fn size(&self) -> [u32; 2] {
        self.size
    }
}
