//! Geometric verification of descriptor matches (`match --verify`): which matches a two-view model
//! fitted by RANSAC explains, the model itself, and a verdict on whether the matches support a
//! geometry at all (`docs/conventions.md` §9).
//!
//! The verdict's rule ([`VerdictRule`], default: at least 15 inliers, an inlier ratio of at least
//! 0.25, and a number of false alarms below 0.01) judges the model RANSAC found: the **number of
//! false alarms** (NFA, the a-contrario criterion of Moisan and Stival's ORSA) is the expected count
//! of models, among all minimal samples of the `n` matches, that random matches would let explain
//! `k` or more of them:
//!
//! `NFA = m · C(n, s) · P[Binomial(n − s, p₀) ≥ k − s]`
//!
//! with `s` the minimal sample (4 homography, 8 fundamental, 5 essential), `m` the models one
//! sample yields (1, 1, 10) and `p₀` the **chance rate**: the fraction of *shuffled* pairings
//! (point `i` of A with the match of point `i + j` in B) that the model accepts — measured on the
//! very points and model, so it accounts for the threshold, the model's tolerance region and where
//! the keypoints lie.
//!
//! Only inliers that are *evidence* count for the verdict: the caller may say which matches are
//! (`match` drops those with a keypoint on a flat image region — two black frames give identical
//! keypoints with identical descriptors, "matches" that agree with the identity and show nothing).

use crate::epipolar::{find_fundamental, FundamentalModel};
use crate::matching::Match;
use crate::ransac::{find_homography, HomographyModel, Model, RansacParams};
use crate::two_view::{
    relative_pose, Bearing, BearingPair, Degeneracy, EssentialModel, RelativePose, FIVE_POINT_MAX_SOLUTIONS,
};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// The model matches are checked against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verify {
    /// Every match is kept (no model).
    #[default]
    None,
    /// A homography (planar scenes, pure rotations): reprojection error ≤ threshold (pixels).
    Homography,
    /// A fundamental matrix (general scenes, pinhole images): Sampson distance ≤ threshold (pixels).
    Fundamental,
    /// An essential matrix on the bearings of a calibrated camera (any lens, fisheyes included):
    /// angular error ≤ threshold (degrees).
    Essential,
}

impl std::str::FromStr for Verify {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Verify::None),
            "homography" => Ok(Verify::Homography),
            "fundamental" => Ok(Verify::Fundamental),
            "essential" => Ok(Verify::Essential),
            _ => Err(format!("{s:?}: expected none, homography, fundamental or essential")),
        }
    }
}

impl Verify {
    pub fn as_str(self) -> &'static str {
        match self {
            Verify::None => "none",
            Verify::Homography => "homography",
            Verify::Fundamental => "fundamental",
            Verify::Essential => "essential",
        }
    }

    /// The threshold's unit: `px` (homography, fundamental), `deg` (essential), none for `None`.
    pub fn unit(self) -> Option<&'static str> {
        match self {
            Verify::None => None,
            Verify::Homography | Verify::Fundamental => Some("px"),
            Verify::Essential => Some("deg"),
        }
    }

    /// The minimal sample and the most models one sample gives, for the verdict's NFA.
    fn sample(self) -> (usize, usize) {
        match self {
            Verify::None => (0, 0),
            Verify::Homography => (4, 1),
            Verify::Fundamental => (8, 1),
            Verify::Essential => (5, FIVE_POINT_MAX_SOLUTIONS),
        }
    }
}

/// When a verified match supports a geometry (module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VerdictRule {
    /// At least this many inliers.
    pub min_inliers: usize,
    /// At least this share of the matches inliers.
    pub min_ratio: f64,
    /// At most this many false alarms (expected models as good among random matches).
    pub max_nfa: f64,
}

impl Default for VerdictRule {
    fn default() -> Self {
        VerdictRule { min_inliers: 15, min_ratio: 0.25, max_nfa: 0.01 }
    }
}

/// Whether the matches support the model's geometry, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    pub supported: bool,
    pub reason: String,
    /// Inliers that count as evidence (all of them unless the caller said otherwise).
    pub inliers: usize,
    /// Inliers that do not count (e.g. a keypoint on a flat image region).
    pub discounted_inliers: usize,
    pub matches: usize,
    /// `inliers / matches` (0 without matches).
    pub inlier_ratio: f64,
    /// The chance rate `p₀` (module documentation); `None` without a model.
    pub chance_rate: Option<f64>,
    /// log₁₀ of the number of false alarms; `None` without a model.
    pub log10_nfa: Option<f64>,
    pub rule: VerdictRule,
}

/// The model a verification fitted.
#[derive(Clone, Debug, PartialEq)]
pub enum FittedModel {
    /// Pixels of A → pixels of B, row-major, `h[2][2] = 1`.
    Homography([[f64; 3]; 3]),
    /// `x′ᵀ F x = 0`, row-major, unit norm.
    Fundamental([[f64; 3]; 3]),
    /// `bᵀ E a = 0` on bearings, with R, t and the degeneracy checks.
    Essential(RelativePose),
}

impl FittedModel {
    /// The 3×3 matrix (H, F or E), row-major.
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        match self {
            FittedModel::Homography(m) | FittedModel::Fundamental(m) => *m,
            FittedModel::Essential(p) => rows(&p.e),
        }
    }
}

/// A matrix's rows.
pub fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// What verifying matches gave.
#[derive(Clone, Debug, PartialEq)]
pub struct Verification {
    pub verify: Verify,
    /// The RANSAC threshold, in [`Verify::unit`].
    pub threshold: f64,
    /// One per match: explained by the model (all `true` for [`Verify::None`]).
    pub inliers: Vec<bool>,
    /// `None` for [`Verify::None`] or when no model was found.
    pub model: Option<FittedModel>,
    /// `None` for [`Verify::None`].
    pub verdict: Option<Verdict>,
}

impl Verification {
    pub fn inlier_count(&self) -> usize {
        self.inliers.iter().filter(|&&b| b).count()
    }
}

/// RANSAC settings of the pixel models: OpenCV's (confidence 0.995, 2000 samples).
pub fn pixel_params(threshold_px: f64) -> RansacParams {
    RansacParams::opencv(threshold_px)
}

/// RANSAC settings of the essential matrix: confidence 0.999, up to 10 000 samples (enough for 25 %
/// inliers, the verdict's lowest ratio, with five-point samples).
pub fn essential_params(threshold_deg: f64) -> RansacParams {
    RansacParams { threshold: threshold_deg, confidence: 0.999, max_iters: 10_000, seed: 0 }
}

/// The inlier mask of `matches` (between points `a` and `b`, pixels) under `verify` with a RANSAC
/// threshold of `threshold_px`; all `true` for [`Verify::None`], all `false` when too few matches
/// (4 for a homography, 8 for a fundamental matrix) or no model is found. [`Verify::Essential`]
/// needs bearings ([`verify_bearings`]): all `false` here.
pub fn inlier_mask(
    a: &[[f32; 2]],
    b: &[[f32; 2]],
    matches: &[Match],
    verify: Verify,
    threshold_px: f64,
) -> Vec<bool> {
    verify_pixels(a, b, matches, verify, threshold_px, &VerdictRule::default(), None).inliers
}

/// Verify `matches` between pixels `a` and `b` by a homography or a fundamental matrix (threshold
/// in pixels), with the verdict of `rule`, counting the inliers that `evidence` marks (one per
/// match; all when `None`). [`Verify::Essential`] needs bearings: it gives no model and an
/// unsupported verdict saying so.
pub fn verify_pixels(
    a: &[[f32; 2]],
    b: &[[f32; 2]],
    matches: &[Match],
    verify: Verify,
    threshold_px: f64,
    rule: &VerdictRule,
    evidence: Option<&[bool]>,
) -> Verification {
    let src: Vec<[f64; 2]> = matches.iter().map(|m| [a[m.a][0] as f64, a[m.a][1] as f64]).collect();
    let dst: Vec<[f64; 2]> = matches.iter().map(|m| [b[m.b][0] as f64, b[m.b][1] as f64]).collect();
    let params = pixel_params(threshold_px);
    let n = matches.len();
    let (inliers, model, failure) = match verify {
        Verify::None => {
            return Verification {
                verify,
                threshold: threshold_px,
                inliers: vec![true; n],
                model: None,
                verdict: None,
            }
        }
        Verify::Homography => match find_homography(&src, &dst, &params) {
            Some(e) => (e.inliers, Some(FittedModel::Homography(e.h)), None),
            None => (vec![false; n], None, Some(no_model(verify, n, 4))),
        },
        Verify::Fundamental => match find_fundamental(&src, &dst, &params) {
            Some(e) => (e.inliers, Some(FittedModel::Fundamental(e.f)), None),
            None => (vec![false; n], None, Some(no_model(verify, n, 8))),
        },
        Verify::Essential => {
            (vec![false; n], None, Some("the essential matrix needs bearings (a camera)".into()))
        }
    };
    let pairs: Vec<([f64; 2], [f64; 2])> = src.into_iter().zip(dst).collect();
    let chance = model.as_ref().map(|m| match m {
        FittedModel::Homography(h) => chance_rate(&HomographyModel, h, &pairs, params.threshold),
        FittedModel::Fundamental(f) => {
            chance_rate(&FundamentalModel, &Matrix3::from_fn(|i, j| f[i][j]), &pairs, params.threshold)
        }
        FittedModel::Essential(_) => unreachable!("pixels give no essential matrix"),
    });
    let verdict = judge(verify, n, n, &inliers, evidence, chance, failure, None, rule);
    Verification { verify, threshold: threshold_px, inliers, model, verdict: Some(verdict) }
}

fn no_model(verify: Verify, n: usize, need: usize) -> String {
    if n < need {
        format!("{n} matches, fewer than the {need} a {} needs", verify.as_str())
    } else {
        format!("no {} explains {need} or more of the {n} matches", verify.as_str())
    }
}

/// Verify `matches` by an essential matrix on the bearings of their keypoints (`None` for a
/// keypoint outside its camera's valid field: such a match is never an inlier), angular threshold
/// in degrees, with the verdict of `rule` counting the inliers `evidence` marks (all when `None`).
pub fn verify_bearings(
    a: &[Option<Bearing>],
    b: &[Option<Bearing>],
    matches: &[Match],
    threshold_deg: f64,
    rule: &VerdictRule,
    evidence: Option<&[bool]>,
) -> Verification {
    let n = matches.len();
    let (index, pairs): (Vec<usize>, Vec<BearingPair>) =
        matches.iter().enumerate().filter_map(|(i, m)| Some((i, (a[m.a]?, b[m.b]?)))).unzip();
    let params = essential_params(threshold_deg);
    let mut inliers = vec![false; n];
    let (model, chance, failure) = match relative_pose(&pairs, &params) {
        Ok(pose) => {
            for (k, &i) in index.iter().enumerate() {
                inliers[i] = pose.inliers[k];
            }
            let chance = chance_rate(&EssentialModel, &pose.e, &pairs, threshold_deg);
            (Some(FittedModel::Essential(pose)), Some(chance), None)
        }
        Err(e) => {
            let invalid = n - pairs.len();
            let e = if invalid > 0 {
                format!("{e:#} ({invalid} of {n} matches outside the camera's field)")
            } else {
                format!("{e:#}")
            };
            (None, None, Some(e))
        }
    };
    let note = match &model {
        Some(FittedModel::Essential(p)) => match p.degeneracy {
            Degeneracy::None => None,
            Degeneracy::PureRotation => Some("pure rotation: the translation is not observable"),
            Degeneracy::Planar => Some("planar scene: R, t may be the mirror solution"),
        },
        _ => None,
    };
    let verdict = judge(Verify::Essential, n, pairs.len(), &inliers, evidence, chance, failure, note, rule);
    Verification {
        verify: Verify::Essential,
        threshold: threshold_deg,
        inliers,
        model,
        verdict: Some(verdict),
    }
}

/// The chance rate `p₀` of `fit`: the share of shuffled pairings `(a_i, b_{i+j})` within the
/// threshold, over up to 20 000 pairings, as `(accepted + 1) / (tried + 2)`.
pub fn chance_rate<M: Model>(model: &M, fit: &M::Fit, data: &[M::Datum], threshold: f64) -> f64
where
    M::Datum: Shuffle,
{
    let n = data.len();
    if n < 2 {
        return 1.0;
    }
    let bound = model.bound(threshold);
    let shifts = (20_000usize.div_ceil(n)).min(n - 1);
    let (mut tried, mut accepted) = (0usize, 0usize);
    for j in 1..=shifts {
        for i in 0..n {
            let d = M::Datum::pair(&data[i], &data[(i + j) % n]);
            accepted += (model.residual(fit, &d) <= bound) as usize;
            tried += 1;
        }
    }
    (accepted as f64 + 1.0) / (tried as f64 + 2.0)
}

/// A correspondence made of the first half of one and the second half of another.
pub trait Shuffle {
    fn pair(first: &Self, second: &Self) -> Self;
}

impl<A: Copy, B: Copy> Shuffle for (A, B) {
    fn pair(first: &Self, second: &Self) -> Self {
        (first.0, second.1)
    }
}

/// `ln n!` (exact sums below 256, Stirling's series beyond: error below 1e-12).
fn ln_factorial(n: usize) -> f64 {
    if n < 256 {
        (2..=n).map(|i| (i as f64).ln()).sum()
    } else {
        let x = n as f64;
        x * x.ln() - x + 0.5 * (std::f64::consts::TAU * x).ln() + 1.0 / (12.0 * x) - 1.0 / (360.0 * x * x * x)
    }
}

fn ln_choose(n: usize, k: usize) -> f64 {
    ln_factorial(n) - ln_factorial(k) - ln_factorial(n - k)
}

/// `ln P[Binomial(m, p) ≥ j]`.
fn ln_binomial_tail(m: usize, j: usize, p: f64) -> f64 {
    if j == 0 {
        return 0.0;
    }
    if j > m {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return 0.0;
    }
    let (lp, lq) = (p.ln(), (1.0 - p).ln());
    let mut term = ln_choose(m, j) + j as f64 * lp + (m - j) as f64 * lq;
    let mut terms = vec![term];
    for i in j..m {
        term += ((m - i) as f64).ln() - ((i + 1) as f64).ln() + lp - lq;
        terms.push(term);
        if i as f64 > m as f64 * p && term < terms[0] - 50.0 {
            break;
        }
    }
    let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (max + terms.iter().map(|t| (t - max).exp()).sum::<f64>().ln()).min(0.0)
}

/// log₁₀ of the number of false alarms of a model with `k` inliers among `n` correspondences.
pub fn log10_nfa(verify: Verify, n: usize, k: usize, chance_rate: f64) -> f64 {
    let (s, m) = verify.sample();
    if n < s || k < s {
        return f64::INFINITY;
    }
    let ln = (m as f64).ln() + ln_choose(n, s) + ln_binomial_tail(n - s, k - s, chance_rate);
    ln / std::f64::consts::LN_10
}

#[allow(clippy::too_many_arguments)]
fn judge(
    verify: Verify,
    matches: usize,
    usable: usize,
    inliers: &[bool],
    evidence: Option<&[bool]>,
    chance: Option<f64>,
    failure: Option<String>,
    note: Option<&str>,
    rule: &VerdictRule,
) -> Verdict {
    let all = inliers.iter().filter(|&&b| b).count();
    let k = match evidence {
        Some(e) => inliers.iter().zip(e).filter(|(&i, &e)| i && e).count(),
        None => all,
    };
    let discounted = all - k;
    let inlier_ratio = if matches > 0 { k as f64 / matches as f64 } else { 0.0 };
    let nfa = chance.map(|p| log10_nfa(verify, usable, k, p));
    let share = if discounted > 0 {
        format!(
            "{k} inliers of {matches} matches ({:.0} %; {discounted} more on flat image regions do not count)",
            100.0 * inlier_ratio
        )
    } else {
        format!("{k} inliers of {matches} matches ({:.0} %)", 100.0 * inlier_ratio)
    };
    let nfa_text = nfa
        .map(|l| if l.is_finite() { format!("NFA 10^{l:.1}") } else { "NFA ∞".into() })
        .unwrap_or_default();
    let (supported, mut reason) = if let Some(f) = failure {
        (false, format!("unsupported: {f}"))
    } else if k < rule.min_inliers {
        (false, format!("unsupported: {share}, fewer than {} inliers ({nfa_text})", rule.min_inliers))
    } else if inlier_ratio < rule.min_ratio {
        (false, format!("unsupported: {share}, an inlier ratio below {} ({nfa_text})", rule.min_ratio))
    } else if nfa.is_none_or(|l| l > rule.max_nfa.log10()) {
        (
            false,
            format!("unsupported: {share} could arise among random matches ({nfa_text} > {})", rule.max_nfa),
        )
    } else {
        (true, format!("supported: {share}, {nfa_text}"))
    };
    if let Some(n) = note.filter(|_| supported) {
        reason.push_str("; ");
        reason.push_str(n);
    }
    Verdict {
        supported,
        reason,
        inliers: k,
        discounted_inliers: discounted,
        matches,
        inlier_ratio,
        chance_rate: chance,
        log10_nfa: nfa.filter(|l| l.is_finite()),
        rule: *rule,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn all_matches(n: usize) -> Vec<Match> {
        (0..n).map(|i| Match { a: i, b: i, distance: 0.0 }).collect()
    }

    #[test]
    fn a_shift_with_one_wrong_match() {
        let a: Vec<[f32; 2]> = (0..12).map(|i| [(i * 37 % 200) as f32, (i * 53 % 150) as f32]).collect();
        let mut b: Vec<[f32; 2]> = a.iter().map(|p| [p[0] + 5.0, p[1] - 2.0]).collect();
        b[3] = [190.0, 7.0];
        let matches = all_matches(12);
        let m = inlier_mask(&a, &b, &matches, Verify::Homography, 3.0);
        assert_eq!(m.iter().filter(|&&x| x).count(), 11);
        assert!(!m[3]);
        assert!(inlier_mask(&a, &b, &matches, Verify::None, 3.0).iter().all(|&x| x));
        assert!(inlier_mask(&a, &b, &matches[..3], Verify::Homography, 3.0).iter().all(|&x| !x));
        assert_eq!("fundamental".parse::<Verify>().unwrap(), Verify::Fundamental);
        assert_eq!("essential".parse::<Verify>().unwrap(), Verify::Essential);
        assert!("affine".parse::<Verify>().is_err());
        // 11 inliers: a model, but fewer than 15 inliers
        let v = verify_pixels(&a, &b, &matches, Verify::Homography, 3.0, &VerdictRule::default(), None);
        let verdict = v.verdict.unwrap();
        assert!(!verdict.supported && verdict.reason.contains("fewer than 15"), "{verdict:?}");
        assert!(matches!(v.model, Some(FittedModel::Homography(_))));
        let lax = VerdictRule { min_inliers: 5, ..Default::default() };
        let verdict = verify_pixels(&a, &b, &matches, Verify::Homography, 3.0, &lax, None).verdict.unwrap();
        assert!(verdict.supported, "{verdict:?}");
        assert!(verify_pixels(&a, &b, &matches, Verify::None, 3.0, &lax, None).verdict.is_none());
        // the same inliers, none of them evidence
        let flat = vec![false; 12];
        let verdict =
            verify_pixels(&a, &b, &matches, Verify::Homography, 3.0, &lax, Some(&flat)).verdict.unwrap();
        assert!(
            !verdict.supported && verdict.inliers == 0 && verdict.discounted_inliers == 11,
            "{verdict:?}"
        );
        assert!(verdict.reason.contains("flat image regions"), "{verdict:?}");
        let few = verify_pixels(&a, &b, &matches[..3], Verify::Homography, 3.0, &lax, None).verdict.unwrap();
        assert!(!few.supported && few.reason.contains("3 matches, fewer than the 4"), "{few:?}");
    }

    #[test]
    fn binomial_tail_and_nfa() {
        // P[Bin(10, 0.5) ≥ 8] = 56/1024
        assert!((ln_binomial_tail(10, 8, 0.5).exp() - 56.0 / 1024.0).abs() < 1e-12);
        assert_eq!(ln_binomial_tail(10, 0, 0.3), 0.0);
        assert_eq!(ln_binomial_tail(10, 11, 0.3), f64::NEG_INFINITY);
        assert!((ln_factorial(300) - (2..=300).map(|i| (i as f64).ln()).sum::<f64>()).abs() < 1e-9);
        // many inliers at a small chance rate: astronomically significant; few: not at all
        assert!(log10_nfa(Verify::Essential, 300, 150, 0.01) < -100.0);
        assert!(log10_nfa(Verify::Essential, 300, 15, 0.01) > 0.0);
        assert_eq!(log10_nfa(Verify::Homography, 3, 3, 0.01), f64::INFINITY);
    }

    /// Random matches between unrelated point sets: RANSAC finds its best model, the verdict
    /// rejects it.
    #[test]
    fn random_matches_are_unsupported_and_a_true_geometry_is_supported() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let n = 300;
        let a: Vec<[f32; 2]> =
            (0..n).map(|_| [rng.random_range(0.0..640.0), rng.random_range(0.0..480.0)]).collect();
        let b: Vec<[f32; 2]> =
            (0..n).map(|_| [rng.random_range(0.0..640.0), rng.random_range(0.0..480.0)]).collect();
        for verify in [Verify::Homography, Verify::Fundamental] {
            let v = verify_pixels(&a, &b, &all_matches(n), verify, 3.0, &VerdictRule::default(), None);
            let verdict = v.verdict.unwrap();
            assert!(!verdict.supported, "{verify:?}: {verdict:?}");
        }
        // a shifted copy with a third of the matches wrong
        let mut b2: Vec<[f32; 2]> = a.iter().map(|p| [p[0] * 0.9 + 20.0, p[1] * 0.9 + 5.0]).collect();
        for q in b2.iter_mut().step_by(3) {
            *q = [rng.random_range(0.0..640.0), rng.random_range(0.0..480.0)];
        }
        for verify in [Verify::Homography, Verify::Fundamental] {
            let verdict = verify_pixels(&a, &b2, &all_matches(n), verify, 3.0, &VerdictRule::default(), None)
                .verdict
                .unwrap();
            assert!(verdict.supported, "{verify:?}: {verdict:?}");
            assert!(verdict.log10_nfa.unwrap() < -50.0 && verdict.chance_rate.unwrap() < 0.05, "{verdict:?}");
        }
        // bearings: random directions on the sphere
        let unit = |rng: &mut ChaCha8Rng| {
            let v = nalgebra::Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0f64),
            )
            .normalize();
            Some([v[0], v[1], v[2]])
        };
        let ba: Vec<Option<Bearing>> = (0..n).map(|_| unit(&mut rng)).collect();
        let bb: Vec<Option<Bearing>> = (0..n).map(|_| unit(&mut rng)).collect();
        let v = verify_bearings(&ba, &bb, &all_matches(n), 0.5, &VerdictRule::default(), None);
        let verdict = v.verdict.unwrap();
        assert!(!verdict.supported, "{verdict:?}");
        // too few bearings, and bearings outside the field
        let mut few = ba.clone();
        for v in few.iter_mut().skip(3) {
            *v = None;
        }
        let verdict =
            verify_bearings(&few, &bb, &all_matches(n), 0.5, &VerdictRule::default(), None).verdict.unwrap();
        assert!(
            !verdict.supported && verdict.reason.contains("at least 5") && verdict.reason.contains("outside"),
            "{verdict:?}"
        );
        let verdict = verify_bearings(&[], &[], &[], 0.5, &VerdictRule::default(), None).verdict.unwrap();
        assert!(!verdict.supported && verdict.matches == 0, "{verdict:?}");
    }
}
