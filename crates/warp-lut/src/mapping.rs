//! The one abstraction for "a known mapping between two images", and the trivial mapping.

/// A known mapping between image A (original) and image B (warped), both in pixels (`docs/conventions.md` §1).
///
/// Adaptation, losses and metrics use only this trait, so they never branch on the kind of mapping.
pub trait ImageMapping: Send + Sync {
    /// Map a pixel of A to B; `None` where the mapping is undefined (e.g. beyond the fisheye model's
    /// invertible range, or behind the camera).
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]>;
    /// Map a pixel of B back to A; `None` where undefined.
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]>;
    /// `[width, height]` of image A.
    fn size_a(&self) -> [u32; 2];
    /// `[width, height]` of image B.
    fn size_b(&self) -> [u32; 2];
}

/// The identity mapping between two images of the same size (e.g. illumination pairs, or the
/// identity member of an adaptation set).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Identity {
    /// `[width, height]` of both images, pixels.
    pub size: [u32; 2],
}

impl ImageMapping for Identity {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        Some(a)
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        Some(b)
    }
    fn size_a(&self) -> [u32; 2] {
        self.size
    }
    fn size_b(&self) -> [u32; 2] {
        self.size
    }
}
