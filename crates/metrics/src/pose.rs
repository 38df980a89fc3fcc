//! Relative-pose accuracy as the feature-matching literature reports it (SuperGlue, LoFTR and their
//! successors): the angular errors of an estimated `(R, t)` against the truth, the area under the
//! recall curve of the pose error up to a threshold (pose AUC), and the precision of matches by
//! their distance to the true epipolar geometry on the sphere (`docs/protocol.md`, eval-pose).
//!
//! Conventions as [`crate::two_view`]: `X_b = R·X_a + t`, `t` a direction, angles in degrees.

use crate::two_view::{angular_error_deg, rotation_angle_deg, BearingPair};
use nalgebra::{Matrix3, Vector3};

/// The errors of one estimated relative pose, degrees; `∞` where the estimate gave none (a failed
/// estimation, or no translation for a pure rotation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseError {
    /// Angle of the rotation `R_est · R_trueᵀ`.
    pub rotation_deg: f64,
    /// Angle between the estimated and the true translation directions, folded to `[0°, 90°]` as
    /// SuperGlue's and LoFTR's `compute_pose_error` do (`min(θ, 180° − θ)`).
    pub translation_deg: f64,
}

impl PoseError {
    /// The error of an estimation that failed: both infinite.
    pub const FAILED: PoseError = PoseError { rotation_deg: f64::INFINITY, translation_deg: f64::INFINITY };

    /// The errors of `rotation` and `translation` (any length; `None`: not estimated) against the
    /// true `r` and `t` (any nonzero length).
    pub fn of(
        rotation: &Matrix3<f64>,
        translation: Option<&Vector3<f64>>,
        r: &Matrix3<f64>,
        t: &Vector3<f64>,
    ) -> PoseError {
        PoseError {
            rotation_deg: rotation_angle_deg(rotation, r),
            translation_deg: translation.map_or(f64::INFINITY, |e| translation_angle_deg(e, t)),
        }
    }

    /// The pose error of the AUC: the larger of the two.
    pub fn max_deg(&self) -> f64 {
        self.rotation_deg.max(self.translation_deg)
    }
}

/// The angle between two translation directions, folded: `min(θ, 180° − θ)` degrees (the
/// literature's, since an essential matrix fixes `t` up to sign); `∞` when either is zero or not
/// finite.
pub fn translation_angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let n = a.norm() * b.norm();
    if !(n.is_finite() && n > 0.0) {
        return f64::INFINITY;
    }
    let theta = (a.dot(b) / n).clamp(-1.0, 1.0).acos().to_degrees();
    theta.min(180.0 - theta)
}

/// The area under the recall curve of `errors` (degrees, `∞` for failures) up to each threshold,
/// over the threshold — SuperGlue's `pose_auc` and LoFTR's `error_auc` exactly: the errors sorted,
/// recall `i/n` at the `i`-th, the curve from `(0, 0)` through `(e_i, i/n)` by straight lines
/// (`np.trapz`), closed at the threshold by the last recall below it. In `[0, 1]`; 0 for no errors.
pub fn pose_auc(errors: &[f64], thresholds: &[f64]) -> Vec<f64> {
    let mut e: Vec<f64> = errors.iter().map(|&x| if x.is_nan() { f64::INFINITY } else { x }).collect();
    e.sort_by(f64::total_cmp);
    let n = e.len();
    thresholds
        .iter()
        .map(|&t| {
            if n == 0 || t <= 0.0 {
                return 0.0;
            }
            // the points (0, 0), (e_1, 1/n), …, (e_k, k/n) with e_k < t, then (t, k/n)
            let (mut area, mut x0, mut r0) = (0.0, 0.0, 0.0);
            for (i, &x) in e.iter().enumerate().take_while(|(_, &x)| x < t) {
                let r1 = (i + 1) as f64 / n as f64;
                area += (x - x0) * (r0 + r1) / 2.0;
                (x0, r0) = (x, r1);
            }
            area += (t - x0) * r0;
            area / t
        })
        .collect()
}

/// One pair's share of the pose AUC at `threshold`: `max(0, 1 − error/threshold)` (0 for a
/// failure). The mean over pairs is the area under the *step* recall curve over the threshold; the
/// literature's [`pose_auc`] joins the steps by straight lines instead, which adds at most
/// `1/(2n)`. Per-pair values for paired comparisons.
pub fn auc_share(error_deg: f64, threshold: f64) -> f64 {
    if error_deg.is_finite() && threshold > 0.0 {
        (1.0 - error_deg / threshold).max(0.0)
    } else {
        0.0
    }
}

/// The median of `values` (`∞` counts as a value, so more than half failures give `∞`); `None` for
/// no values. The mean of the two middle values for an even count.
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().map(|&x| if x.is_nan() { f64::INFINITY } else { x }).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    // two equal middle values (two infinities among them) are the median, not their NaN average
    Some(if n % 2 == 1 || v[n / 2 - 1] == v[n / 2] { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 })
}

/// The essential matrix of a true relative pose, `E = [t]× R` (`t` normalised).
pub fn essential_of(r: &Matrix3<f64>, t: &Vector3<f64>) -> Matrix3<f64> {
    let t = t.normalize();
    Matrix3::new(0.0, -t[2], t[1], t[2], 0.0, -t[0], -t[1], t[0], 0.0) * r
}

/// Which matches agree with the true epipolar geometry `(r, t)` on the sphere: the angle of each
/// bearing to the epipolar plane of its match, in both cameras, at most `threshold_deg`
/// ([`angular_error_deg`], the larger of the two).
pub fn epipolar_correct(
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    pairs: &[BearingPair],
    threshold_deg: f64,
) -> Vec<bool> {
    let e = essential_of(r, t);
    pairs.iter().map(|(a, b)| angular_error_deg(&e, a, b) <= threshold_deg).collect()
}

/// Correct matches by their true counterpart: for each match the true position in B of its point
/// of A (`None` where A's point has no ground truth: it shows the sky, or lies outside the lens) —
/// `Some(None)` where B does not see it (occluded, outside B's view) — and the matched point of B.
/// A match with a visible counterpart is correct when it lies within `eps` px of it; one whose
/// counterpart B does not see is wrong. Returns `(correct, counted)`.
pub fn counterpart_correct(
    truth: &[Option<Option<[f64; 2]>>],
    matched: &[[f64; 2]],
    eps: f64,
) -> (usize, usize) {
    assert_eq!(truth.len(), matched.len(), "one true counterpart per match");
    let (mut correct, mut counted) = (0, 0);
    for (t, m) in truth.iter().zip(matched) {
        let Some(seen) = t else { continue };
        counted += 1;
        if let Some(q) = seen {
            correct += (((q[0] - m[0]).powi(2) + (q[1] - m[1]).powi(2)).sqrt() < eps) as usize;
        }
    }
    (correct, counted)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// The literature's `error_auc` written out in numpy terms, for a reference:
    /// `errors = r_[0, sorted]`, `recall = r_[0, (arange(n)+1)/n]`, `i = searchsorted(errors, t)`,
    /// `trapz(r_[recall[:i], recall[i-1]], x=r_[errors[:i], t]) / t`.
    fn numpy_auc(errors: &[f64], t: f64) -> f64 {
        let mut e = errors.to_vec();
        e.sort_by(f64::total_cmp);
        let n = e.len();
        let xs: Vec<f64> = std::iter::once(0.0).chain(e.iter().copied()).collect();
        let rs: Vec<f64> = std::iter::once(0.0).chain((1..=n).map(|i| i as f64 / n as f64)).collect();
        let i = xs.iter().position(|&x| x >= t).unwrap_or(xs.len());
        let mut x: Vec<f64> = xs[..i].to_vec();
        let mut r: Vec<f64> = rs[..i].to_vec();
        r.push(rs[i - 1]);
        x.push(t);
        (1..x.len()).map(|k| (x[k] - x[k - 1]) * (r[k] + r[k - 1]) / 2.0).sum::<f64>() / t
    }

    #[test]
    fn auc_by_hand() {
        // errors 1°, 3°, ∞, ∞ at 5°: the curve (0,0)→(1,¼)→(3,½)→(5,½):
        // ⅛ + 2·⅜ + 2·½ = 1.875, over 5 = 0.375
        let e = [3.0, f64::INFINITY, 1.0, f64::INFINITY];
        let auc = pose_auc(&e, &[5.0, 2.0, 0.5]);
        assert!((auc[0] - 0.375).abs() < 1e-12, "{auc:?}");
        // at 2°: (0,0)→(1,¼)→(2,¼): ⅛ + ¼ = 0.375, over 2
        assert!((auc[1] - 0.1875).abs() < 1e-12, "{auc:?}");
        // at 0.5°: nothing below it
        assert_eq!(auc[2], 0.0);
        // every pair exact: 1 at any threshold (the curve jumps to 1 at 0)
        assert_eq!(pose_auc(&[0.0, 0.0], &[5.0]), vec![1.0]);
        assert_eq!(pose_auc(&[], &[5.0]), vec![0.0]);
        // an error equal to the threshold does not count (searchsorted left)
        assert!((pose_auc(&[5.0], &[5.0])[0]).abs() < 1e-12);
    }

    #[test]
    fn auc_agrees_with_the_numpy_recipe_and_the_step_shares() {
        let e: Vec<f64> = (0..40).map(|i| ((i * 37 % 41) as f64) * 0.7).chain([f64::INFINITY; 5]).collect();
        for t in [5.0, 10.0, 20.0] {
            let ours = pose_auc(&e, &[t])[0];
            assert!((ours - numpy_auc(&e, t)).abs() < 1e-12, "{t}: {ours}");
            // the mean of the shares is the step curve's area: below, by at most 1/(2n)
            let step = e.iter().map(|&x| auc_share(x, t)).sum::<f64>() / e.len() as f64;
            assert!(
                step <= ours + 1e-12 && ours - step <= 0.5 / e.len() as f64 + 1e-12,
                "{t}: {step} {ours}"
            );
        }
        assert_eq!(auc_share(2.0, 5.0), 0.6);
        assert_eq!(auc_share(7.0, 5.0), 0.0);
        assert_eq!(auc_share(f64::INFINITY, 5.0), 0.0);
    }

    #[test]
    fn pose_errors_by_hand() {
        let r = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.3).into_inner();
        let t = Vector3::new(1.0, 0.0, 0.0);
        // 4° more about z; t turned by 10° in the xz plane, and its opposite (folded: also 10°)
        let est = Rotation3::from_axis_angle(&Vector3::z_axis(), 4f64.to_radians()).into_inner() * r;
        let tt = Vector3::new(10f64.to_radians().cos(), 0.0, 10f64.to_radians().sin()) * 3.0;
        let err = PoseError::of(&est, Some(&tt), &r, &t);
        assert!(
            (err.rotation_deg - 4.0).abs() < 1e-9 && (err.translation_deg - 10.0).abs() < 1e-9,
            "{err:?}"
        );
        assert!((err.max_deg() - 10.0).abs() < 1e-9);
        let flipped = PoseError::of(&est, Some(&-tt), &r, &t);
        assert!((flipped.translation_deg - 10.0).abs() < 1e-9, "folded: {flipped:?}");
        // no translation (a pure rotation's): the pose error is infinite, the rotation's is not
        let rot_only = PoseError::of(&est, None, &r, &t);
        assert!((rot_only.rotation_deg - 4.0).abs() < 1e-9 && rot_only.max_deg().is_infinite());
        assert!(PoseError::FAILED.max_deg().is_infinite());
        assert!(translation_angle_deg(&Vector3::zeros(), &t).is_infinite());
    }

    #[test]
    fn medians_count_failures() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[1.0, f64::INFINITY, f64::INFINITY]), Some(f64::INFINITY));
        assert_eq!(median(&[1.0, 2.0, f64::INFINITY, f64::INFINITY]), Some(f64::INFINITY));
        assert_eq!(median(&[]), None);
    }

    #[test]
    fn epipolar_and_counterpart_correctness() {
        // B one unit to the right of A, no rotation: a match is correct when both bearings lie in
        // one plane through the x axis
        let (r, t) = (Matrix3::identity(), Vector3::new(-1.0, 0.0, 0.0));
        let up = |deg: f64| [0.0, -deg.to_radians().sin(), deg.to_radians().cos()];
        let pairs = [(up(0.0), [0.6, 0.0, 0.8]), (up(0.0), up(0.5)), (up(0.0), up(2.0))];
        assert_eq!(epipolar_correct(&r, &t, &pairs, 1.0), vec![true, true, false]);
        let truth = [Some(Some([10.0, 10.0])), Some(None), None, Some(Some([0.0, 0.0]))];
        let matched = [[11.0, 12.0], [5.0, 5.0], [0.0, 0.0], [3.0, 0.0]];
        // 1st: √5 < 3 correct; 2nd: B does not see it, wrong; 3rd: no truth; 4th: 3 px, not < 3
        assert_eq!(counterpart_correct(&truth, &matched, 3.0), (1, 3));
    }
}
