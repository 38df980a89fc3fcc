//! A tiny affine [`ImageMapping`] for tests: `b = M·a + t`.

use warp_lut::ImageMapping;

pub struct Affine {
    pub m: [[f64; 2]; 2],
    pub t: [f64; 2],
    pub size_a: [u32; 2],
    pub size_b: [u32; 2],
}

impl Affine {
    pub fn translation(t: [f64; 2], size_a: [u32; 2], size_b: [u32; 2]) -> Self {
        Affine { m: [[1.0, 0.0], [0.0, 1.0]], t, size_a, size_b }
    }
}

impl ImageMapping for Affine {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        let m = &self.m;
        Some([m[0][0] * a[0] + m[0][1] * a[1] + self.t[0], m[1][0] * a[0] + m[1][1] * a[1] + self.t[1]])
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        let m = &self.m;
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let (x, y) = (b[0] - self.t[0], b[1] - self.t[1]);
        Some([(m[1][1] * x - m[0][1] * y) / det, (-m[1][0] * x + m[0][0] * y) / det])
    }
    fn size_a(&self) -> [u32; 2] {
        self.size_a
    }
    fn size_b(&self) -> [u32; 2] {
        self.size_b
    }
}

/// `inner`, but undefined (`None`) wherever the source point has `x < cut` — like a fisheye warp
/// beyond the model's invertible range.
pub struct PartlyUndefined {
    pub inner: Affine,
    pub cut: f64,
}

impl ImageMapping for PartlyUndefined {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        (a[0] >= self.cut).then(|| self.inner.forward(a)).flatten()
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        (b[0] >= self.cut).then(|| self.inner.inverse(b)).flatten()
    }
    fn size_a(&self) -> [u32; 2] {
        self.inner.size_a
    }
    fn size_b(&self) -> [u32; 2] {
        self.inner.size_b
    }
}
