//! How much one view's detections count where it saw a pixel, in an average over views.

use serde::{Deserialize, Serialize};
use warp_lut::PixelMap;

/// The weight `w_i(x)` of mapping `i`'s detection at pixel `x` of A in the adaptation average
/// `P(x) = Σ_i w_i(x)·M_i(x)·p_i(F_i(x)) / Σ_i w_i(x)·M_i(x)` (`docs/conventions.md` §7).
///
/// Serialised as `"equal"` / `"resolution"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViewWeight {
    /// Every mapping that saw the pixel counts once (the paper; SuperPoint's plain mean).
    #[default]
    Equal,
    /// A mapping counts `min(1, s_i(x))`, `s_i(x) = |det J_{F_i}(x)|` the area in B_i of A's pixel
    /// `x` ([`PixelMap::area_scale`] of the unwarp map): a view that shows the neighbourhood of `x`
    /// smaller than A does (a fisheye rotation that moves the centre towards the rim) localises its
    /// points there less precisely once brought back, and counts in proportion; views at A's scale
    /// or magnified count fully (the identity always counts 1).
    Resolution,
}

impl ViewWeight {
    /// The weight of a view whose unwarp map has local area scale `s` (B pixels per A pixel).
    pub fn of_area_scale(self, s: f32) -> f32 {
        match self {
            ViewWeight::Equal => 1.0,
            ViewWeight::Resolution => s.min(1.0),
        }
    }

    /// The weight at every pixel of A (row-major) of the view whose unwarp map (`F(x)` on A's grid)
    /// is `unwarp`; `None` for [`ViewWeight::Equal`], where every weight is 1 and none is computed.
    /// Where the map is undefined the weight is 0.
    pub fn weights(self, unwarp: PixelMap<'_>) -> Option<Vec<f32>> {
        match self {
            ViewWeight::Equal => None,
            ViewWeight::Resolution => {
                Some(unwarp.area_scale().into_iter().map(|s| self.of_area_scale(s)).collect())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use warp_lut::{Homography, PixelMapBuf};

    #[test]
    fn resolution_counts_a_shrinking_view_by_its_area_and_caps_a_magnified_one_at_one() {
        let w = ViewWeight::Resolution;
        assert_eq!((w.of_area_scale(0.25), w.of_area_scale(1.0), w.of_area_scale(3.0)), (0.25, 1.0, 1.0));
        assert_eq!(w.of_area_scale(0.0), 0.0);
        assert_eq!(ViewWeight::Equal.of_area_scale(0.25), 1.0);
        // B shows A at half its side (area ¼) and at twice its side (area 4, capped at 1)
        for (k, want) in [(0.5, 0.25), (2.0, 1.0)] {
            let m =
                Homography::new([[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, 1.0]], [32, 32], [64, 64]).unwrap();
            let unwarp = PixelMapBuf::unwarp_map(&m);
            let weights = w.weights(unwarp.view()).unwrap();
            // interior pixels (the map is affine, so central differences are exact)
            for row in 1..31 {
                for col in 1..31 {
                    let v = weights[row * 32 + col];
                    assert!((v - want).abs() < 1e-5, "({col}, {row}) at scale {k}: {v} vs {want}");
                }
            }
        }
        let id =
            Homography::new([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [8, 8], [8, 8]).unwrap();
        assert!(ViewWeight::Equal.weights(PixelMapBuf::unwarp_map(&id).view()).is_none());
    }

    #[test]
    fn names_round_trip_through_json() {
        for (w, s) in [(ViewWeight::Equal, "\"equal\""), (ViewWeight::Resolution, "\"resolution\"")] {
            assert_eq!(serde_json::to_string(&w).unwrap(), s);
            assert_eq!(serde_json::from_str::<ViewWeight>(s).unwrap(), w);
        }
        assert!(serde_json::from_str::<ViewWeight>("\"area\"").is_err());
    }
}
