//! Where the `N` mappings of one adaptation come from.

use anyhow::{bail, Result};
use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use warp_lut::{ImageMapping, LutFile, PixelMap, PixelMapBuf};

/// The two maps of one mapping `F` (A → B): `warp` on B's grid holds `F⁻¹(x')` (warps images A → B),
/// `unwarp` on A's grid holds `F(x)` (brings maps of B back to A). `None` is the identity.
#[derive(Clone, Copy, Debug)]
pub struct MapPair<'a> {
    pub warp: PixelMap<'a>,
    pub unwarp: PixelMap<'a>,
}

/// A list of mappings, all from images of one size A to images of one size B.
pub trait MapSource {
    /// Number of mappings available.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The maps of mapping `i < len()`.
    fn pair(&self, i: usize) -> MapPair<'_>;
    /// `[width, height]` of image A.
    fn size_a(&self) -> [u32; 2];
}

/// The maps of a fisheye warp bank, zero-copy from its LUT file.
pub struct LutMapSource<'a> {
    lut: &'a LutFile,
}

impl<'a> LutMapSource<'a> {
    pub fn new(lut: &'a LutFile) -> Self {
        LutMapSource { lut }
    }
}

impl MapSource for LutMapSource<'_> {
    fn len(&self) -> usize {
        self.lut.len()
    }
    fn pair(&self, i: usize) -> MapPair<'_> {
        MapPair { warp: self.lut.warp_map(i), unwarp: self.lut.unwarp_map(i) }
    }
    fn size_a(&self) -> [u32; 2] {
        self.lut.unwarp_map(0).size()
    }
}

/// Maps computed from any [`ImageMapping`]s (e.g. freshly sampled homographies).
pub struct OwnedMapSource {
    size_a: [u32; 2],
    maps: Vec<(PixelMapBuf, PixelMapBuf)>,
}

impl OwnedMapSource {
    /// Errors when the mappings do not all share one A size.
    pub fn from_mappings<M: ImageMapping>(mappings: &[M]) -> Result<Self> {
        let Some(first) = mappings.first() else { bail!("no mappings given") };
        let size_a = first.size_a();
        if let Some(m) = mappings.iter().find(|m| m.size_a() != size_a) {
            bail!("mappings disagree on the source image size: {:?} vs {:?}", size_a, m.size_a());
        }
        let maps = mappings.iter().map(|m| (PixelMapBuf::warp_map(m), PixelMapBuf::unwarp_map(m))).collect();
        Ok(OwnedMapSource { size_a, maps })
    }
}

impl MapSource for OwnedMapSource {
    fn len(&self) -> usize {
        self.maps.len()
    }
    fn pair(&self, i: usize) -> MapPair<'_> {
        MapPair { warp: self.maps[i].0.view(), unwarp: self.maps[i].1.view() }
    }
    fn size_a(&self) -> [u32; 2] {
        self.size_a
    }
}

/// The indices of the `n − 1` non-identity mappings used for one image: all of them when the source
/// has at most `n − 1`, else a random subset seeded by `(seed, image_index)` (sorted).
pub fn select_indices(available: usize, n: usize, seed: u64, image_index: u64) -> Vec<usize> {
    let want = n.saturating_sub(1);
    if want >= available {
        return (0..available).collect();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(warp_lut::derive_seed(seed, image_index));
    let mut idx = sample(&mut rng, available, want).into_vec();
    idx.sort_unstable();
    idx
}
