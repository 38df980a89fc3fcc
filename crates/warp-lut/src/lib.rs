//! Known mappings between two images — the fisheye Euclidean warp `F(x) = π(R·π⁻¹(x) + t)` and the
//! homography — behind one trait, [`ImageMapping`]; warp sampling and banks; LUT files; remapping.
//!
//! Pixel convention: SPEC §1 (`[x, y]`, pixel centres at integers). Image A is the original, image B
//! the warped one: `forward` maps A → B, `inverse` maps B → A.

mod mapping;

pub use mapping::ImageMapping;
