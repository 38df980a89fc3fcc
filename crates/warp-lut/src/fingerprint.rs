//! Stable 64-bit fingerprints (FNV-1a over little-endian bytes) of cameras and warp banks, stored in
//! LUT headers so a LUT file is never used with another camera or bank.

use crate::WarpParams;
use fisheye_camera::FisheyeCamera;

/// FNV-1a, 64 bit: stable across platforms, compilers and runs (unlike `std`'s hasher).
#[derive(Clone, Copy, Debug)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv64 {
    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Self {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.bytes(&v.to_bits().to_le_bytes())
    }
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// Fingerprint of every parameter of a camera (its model's name and parameters, the size),
/// bit-exact. A `radial_poly` camera hashes as it always has (coefficients, principal point, aspect
/// ratio, size), so existing LUT folders keep their fingerprints.
pub fn camera_fingerprint(camera: &FisheyeCamera) -> u64 {
    let mut h = Fnv64::default();
    if let fisheye_camera::CameraModel::RadialPoly { .. } = camera.model() {
        h.bytes(b"radial_poly").u64(camera.coeffs().len() as u64);
        for &k in camera.coeffs() {
            h.f64(k);
        }
        let [cx, cy] = camera.principal_point();
        h.f64(cx).f64(cy).f64(camera.aspect_ratio());
    } else {
        let params = camera.model().parameters();
        h.bytes(camera.model().name().as_bytes()).u64(params.len() as u64);
        for (_, v) in params {
            h.f64(v);
        }
    }
    let [w, hh] = fisheye_camera::Camera::size(camera);
    h.u64(w as u64).u64(hh as u64);
    h.finish()
}

/// Fingerprint of a list of warps, in order, bit-exact.
pub fn warps_fingerprint(warps: &[WarpParams]) -> u64 {
    let mut h = Fnv64::default();
    h.bytes(b"warps").u64(warps.len() as u64);
    for w in warps {
        for &v in w.rotation_deg.iter().chain(&w.translation) {
            h.f64(v);
        }
    }
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_published_test_vector() {
        // FNV-1a 64 of "a" is 0xaf63dc4c8601ec8c.
        assert_eq!(Fnv64::default().bytes(b"a").finish(), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn camera_fingerprint_sees_every_parameter() {
        let base = FisheyeCamera::new(&[80.0, -1.0], [31.5, 31.5], 1.0, [64, 64]).unwrap();
        let others = [
            FisheyeCamera::new(&[80.0, -1.0000001], [31.5, 31.5], 1.0, [64, 64]).unwrap(),
            FisheyeCamera::new(&[80.0, -1.0, 0.0], [31.5, 31.5], 1.0, [64, 64]).unwrap(),
            FisheyeCamera::new(&[80.0, -1.0], [31.5, 31.6], 1.0, [64, 64]).unwrap(),
            FisheyeCamera::new(&[80.0, -1.0], [31.5, 31.5], 1.01, [64, 64]).unwrap(),
            FisheyeCamera::new(&[80.0, -1.0], [31.5, 31.5], 1.0, [64, 65]).unwrap(),
        ];
        for o in &others {
            assert_ne!(camera_fingerprint(&base), camera_fingerprint(o), "{o:?}");
        }
        assert_eq!(camera_fingerprint(&base), camera_fingerprint(&base.clone()));
    }
}
