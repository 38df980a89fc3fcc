/// A central camera: a bijection between (part of) the unit sphere and (part of) an image.
pub trait Camera: Send + Sync {
    /// Project a 3-D point in the camera frame to pixel coordinates `[x, y]`.
    /// `None` when the point is outside the model's valid range.
    fn project(&self, p: [f64; 3]) -> Option<[f64; 2]>;
    /// Unproject a pixel `[x, y]` to a unit ray in the camera frame. `None` when the pixel is outside
    /// the model's invertible range (the pixel need not lie inside the image).
    fn unproject(&self, px: [f64; 2]) -> Option<[f64; 3]>;
    /// Image size `[width, height]` in pixels.
    fn size(&self) -> [u32; 2];
}

/// True when `px` lies in the image area `[-0.5, W-0.5) × [-0.5, H-0.5)` (SPEC §1).
pub fn inside_image(px: [f64; 2], size: [u32; 2]) -> bool {
    px[0] >= -0.5 && px[0] < size[0] as f64 - 0.5 && px[1] >= -0.5 && px[1] < size[1] as f64 - 0.5
}
