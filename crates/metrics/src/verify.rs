//! Geometric verification of descriptor matches: which matches a two-view model fitted by RANSAC
//! explains (`match --verify`).

use crate::epipolar::find_fundamental;
use crate::matching::Match;
use crate::ransac::{find_homography, RansacParams};
use serde::{Deserialize, Serialize};

/// The model matches are checked against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verify {
    /// Every match is kept (no model).
    #[default]
    None,
    /// A homography (planar scenes, pure rotations): reprojection error ≤ threshold.
    Homography,
    /// A fundamental matrix (general scenes, pinhole images): Sampson distance ≤ threshold.
    Fundamental,
}

impl std::str::FromStr for Verify {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Verify::None),
            "homography" => Ok(Verify::Homography),
            "fundamental" => Ok(Verify::Fundamental),
            _ => Err(format!("{s:?}: expected none, homography or fundamental")),
        }
    }
}

impl Verify {
    pub fn as_str(self) -> &'static str {
        match self {
            Verify::None => "none",
            Verify::Homography => "homography",
            Verify::Fundamental => "fundamental",
        }
    }
}

/// The inlier mask of `matches` (between points `a` and `b`, pixels) under `verify` with a RANSAC
/// threshold of `threshold_px`; all `true` for [`Verify::None`], all `false` when too few matches
/// (4 for a homography, 8 for a fundamental matrix) or no model is found.
pub fn inlier_mask(
    a: &[[f32; 2]],
    b: &[[f32; 2]],
    matches: &[Match],
    verify: Verify,
    threshold_px: f64,
) -> Vec<bool> {
    let src: Vec<[f64; 2]> = matches.iter().map(|m| [a[m.a][0] as f64, a[m.a][1] as f64]).collect();
    let dst: Vec<[f64; 2]> = matches.iter().map(|m| [b[m.b][0] as f64, b[m.b][1] as f64]).collect();
    let params = RansacParams::opencv(threshold_px);
    let none = vec![false; matches.len()];
    match verify {
        Verify::None => vec![true; matches.len()],
        Verify::Homography => find_homography(&src, &dst, &params).map_or(none, |e| e.inliers),
        Verify::Fundamental => find_fundamental(&src, &dst, &params).map_or(none, |e| e.inliers),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shift_with_one_wrong_match() {
        let a: Vec<[f32; 2]> = (0..12).map(|i| [(i * 37 % 200) as f32, (i * 53 % 150) as f32]).collect();
        let mut b: Vec<[f32; 2]> = a.iter().map(|p| [p[0] + 5.0, p[1] - 2.0]).collect();
        b[3] = [190.0, 7.0];
        let matches: Vec<Match> = (0..12).map(|i| Match { a: i, b: i, distance: 0.0 }).collect();
        let m = inlier_mask(&a, &b, &matches, Verify::Homography, 3.0);
        assert_eq!(m.iter().filter(|&&x| x).count(), 11);
        assert!(!m[3]);
        assert!(inlier_mask(&a, &b, &matches, Verify::None, 3.0).iter().all(|&x| x));
        assert!(inlier_mask(&a, &b, &matches[..3], Verify::Homography, 3.0).iter().all(|&x| !x));
        assert_eq!("fundamental".parse::<Verify>().unwrap(), Verify::Fundamental);
        assert!("affine".parse::<Verify>().is_err());
    }
}
