//! Mapping lists of points (keypoints) through an [`ImageMapping`].

use crate::ImageMapping;
use fisheye_camera::inside_image;

/// `m.forward` of each point of A (pixels); `None` where undefined.
pub fn warp_points<M: ImageMapping + ?Sized>(m: &M, points: &[[f64; 2]]) -> Vec<Option<[f64; 2]>> {
    points.iter().map(|&p| m.forward(p)).collect()
}

/// `m.inverse` of each point of B (pixels); `None` where undefined.
pub fn unwarp_points<M: ImageMapping + ?Sized>(m: &M, points: &[[f64; 2]]) -> Vec<Option<[f64; 2]>> {
    points.iter().map(|&p| m.inverse(p)).collect()
}

/// `m.forward` of each point of A, `None` also where the image lands outside B (`docs/conventions.md` §1 area).
pub fn warp_points_inside<M: ImageMapping + ?Sized>(m: &M, points: &[[f64; 2]]) -> Vec<Option<[f64; 2]>> {
    let size = m.size_b();
    points.iter().map(|&p| m.forward(p).filter(|&q| inside_image(q, size))).collect()
}

/// `m.inverse` of each point of B, `None` also where the image lands outside A.
pub fn unwarp_points_inside<M: ImageMapping + ?Sized>(m: &M, points: &[[f64; 2]]) -> Vec<Option<[f64; 2]>> {
    let size = m.size_a();
    points.iter().map(|&p| m.inverse(p).filter(|&q| inside_image(q, size))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Homography;

    #[test]
    fn points_follow_the_mapping_and_inside_filters() {
        // Shift by +10 px in x.
        let h = Homography::new([[1.0, 0.0, 10.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [32, 32], [32, 32])
            .unwrap();
        let pts = [[0.0, 0.0], [25.0, 3.0]];
        let close = |a: Option<[f64; 2]>, b: [f64; 2]| {
            let a = a.expect("valid");
            (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
        };
        let w = warp_points(&h, &pts);
        assert!(close(w[0], [10.0, 0.0]) && close(w[1], [35.0, 3.0]), "{w:?}");
        let w = warp_points_inside(&h, &pts);
        assert!(close(w[0], [10.0, 0.0]) && w[1].is_none(), "{w:?}");
        assert!(close(unwarp_points(&h, &[[10.0, 1.0]])[0], [0.0, 1.0]));
        let inside: Vec<bool> =
            unwarp_points_inside(&h, &[[9.0, 1.0], [9.6, 1.0]]).iter().map(Option::is_some).collect();
        assert_eq!(inside, vec![false, true], "x = −1 is outside, x = −0.4 inside [−0.5, W − 0.5)");
    }
}
