//! Two-view geometry of a calibrated camera on unit bearing vectors (`docs/conventions.md` §9): the
//! essential matrix by RANSAC, its refinement and decomposition into a rotation and a translation
//! direction, and the two degenerate cases a sequence of frames often meets — a pure rotation and
//! a planar scene.
//!
//! Bearings are unit rays of camera frames (x right, y down, z forward; `fisheye_camera::Camera::unproject`),
//! anywhere on the sphere — a fisheye's rays beyond 90° from the axis included, as nothing here
//! divides by `z`. A point `X_a` of camera A's frame is `X_b = R·X_a + t` in camera B's (the
//! direction of `docs/conventions.md` §4's warps), so `b ∝ R·a + t/λ` and `bᵀ E a = 0` with
//! `E = [t]× R`.
//!
//! - **Minimal solver**: the five-point algorithm (Nistér 2004, in the action-matrix form of
//!   Stewénius, Engels and Nistér 2006): the 4-dimensional null space of the five epipolar
//!   constraints, the ten cubic constraints `det E = 0` and `2 E Eᵀ E − tr(E Eᵀ) E = 0`,
//!   Gauss–Jordan elimination and the real eigenvectors of a 10×10 action matrix, up to ten
//!   candidates per sample. Five points (not seven or eight) because RANSAC's iteration count grows
//!   as `w⁻ˢ`: at 30 % inliers a 99 % success needs about 1 900 samples of five, 21 000 of seven and
//!   70 000 of eight; and unlike the seven- and eight-point solvers it is not degenerate for a
//!   planar scene.
//! - **Angular error** ([`angular_error_deg`]): the angle between a bearing and the epipolar plane of
//!   its match, in each camera (`asin(|bᵀEa| / |Ea|)` in B, `asin(|bᵀEa| / |Eᵀb|)` in A), the larger
//!   of the two, in degrees; an inlier has it at most the threshold (`ransac_deg`).
//! - **Refinement** on the inliers: the linear eight-point estimate on bearings (projected to an
//!   essential matrix) or the RANSAC model, whichever fits the inliers better, then a
//!   Levenberg–Marquardt minimisation of both sines of every inlier over `E = [t]× R` (rotation and
//!   unit translation, five parameters).
//! - **Decomposition**: the four `(R, ±t)` of `E`'s SVD; the one that puts most inliers in front of
//!   both cameras wins (cheirality: both depths of the triangulated point positive along their
//!   bearings — "in front" on the sphere, whatever the angle from the axis).
//! - **Degeneracies**, checked on the essential inliers with twice the error's degrees of freedom
//!   (threshold × √2, as these models' errors are 2-D): when a rotation `b ∝ R a` explains at least
//!   90 % of them the translation is not observable ([`Degeneracy::PureRotation`]: R is the
//!   rotation's, t is `None`); otherwise when a homography between the bearings does, the scene is
//!   (nearly) a plane ([`Degeneracy::Planar`]: E is still the five-point estimate, but a plane
//!   admits two decompositions, so R and t may be the mirror solution).

use crate::ransac::{iterations_needed, ransac, Model, RansacParams};
use anyhow::{bail, ensure, Result};
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};

/// A unit ray of a camera frame.
pub type Bearing = [f64; 3];

/// A correspondence: the bearing in camera A and its match in camera B.
pub type BearingPair = (Bearing, Bearing);

/// Fraction of the essential inliers a rotation or a homography must explain for the view pair to
/// be reported degenerate.
pub const DEGENERATE_SHARE: f64 = 0.9;

/// Most candidate models one minimal sample gives (the five-point solver's ten).
pub const FIVE_POINT_MAX_SOLUTIONS: usize = 10;

fn v3(a: &Bearing) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn skew(t: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -t[2], t[1], t[2], 0.0, -t[0], -t[1], t[0], 0.0)
}

/// `max(sin² of the angle of b to the epipolar plane of a in B, of a to that of b in A)`, for unit
/// bearings; `∞` where a plane is undefined (a bearing at the epipole of an exact model).
pub fn epipolar_sin2(e: &Matrix3<f64>, a: &Bearing, b: &Bearing) -> f64 {
    let (a, b) = (v3(a), v3(b));
    let ea = e * a;
    let eb = e.tr_mul(&b);
    let r = b.dot(&ea);
    let den = ea.norm_squared().min(eb.norm_squared());
    if den > 0.0 {
        r * r / den
    } else {
        f64::INFINITY
    }
}

/// The angular error of a correspondence under `e` (module documentation): the larger of the two
/// angles between a bearing and the epipolar plane of its match, degrees.
pub fn angular_error_deg(e: &Matrix3<f64>, a: &Bearing, b: &Bearing) -> f64 {
    epipolar_sin2(e, a, b).min(1.0).sqrt().asin().to_degrees()
}

/// `sin²` of an angle in degrees, the bound of [`epipolar_sin2`].
fn sin2_deg(deg: f64) -> f64 {
    let s = deg.to_radians().min(std::f64::consts::FRAC_PI_2).sin();
    s * s
}

// ---- the five-point solver ----

/// Polynomials in (x, y, z) up to degree 3: linear `[x, y, z, 1]`, quadratic
/// `[x², xy, xz, y², yz, z², x, y, z, 1]`, cubic: the ten cubic monomials
/// `[x³, x²y, x²z, xy², xyz, xz², y³, y²z, yz², z³]` then the quadratic's ten.
type Lin = [f64; 4];
type Quad = [f64; 10];
type Cubic = [f64; 20];

/// Index in [`Quad`] of the product of two [`Lin`] monomials.
const LL: [[usize; 4]; 4] = [[0, 1, 2, 6], [1, 3, 4, 7], [2, 4, 5, 8], [6, 7, 8, 9]];
/// Index in [`Cubic`] of the product of a [`Quad`] monomial and a [`Lin`] one.
const QL: [[usize; 4]; 10] = [
    [0, 1, 2, 10],
    [1, 3, 4, 11],
    [2, 4, 5, 12],
    [3, 6, 7, 13],
    [4, 7, 8, 14],
    [5, 8, 9, 15],
    [10, 11, 12, 16],
    [11, 13, 14, 17],
    [12, 14, 15, 18],
    [16, 17, 18, 19],
];

fn lin_mul(a: &Lin, b: &Lin) -> Quad {
    let mut q = [0.0; 10];
    for i in 0..4 {
        for j in 0..4 {
            q[LL[i][j]] += a[i] * b[j];
        }
    }
    q
}

fn quad_add(a: &Quad, b: &Quad, sb: f64) -> Quad {
    std::array::from_fn(|k| a[k] + sb * b[k])
}

fn quad_lin_acc(q: &Quad, l: &Lin, out: &mut Cubic) {
    for i in 0..10 {
        for j in 0..4 {
            out[QL[i][j]] += q[i] * l[j];
        }
    }
}

/// Every essential matrix (unit Frobenius norm, up to ten) with `bᵀ E a = 0` for the five pairs.
pub fn five_point(pairs: &[BearingPair], out: &mut Vec<Matrix3<f64>>) {
    if pairs.len() != 5 {
        return;
    }
    // null space of the 5×9 constraint matrix: the four smallest eigenvectors of QᵀQ
    let mut qtq = SMatrix::<f64, 9, 9>::zeros();
    for (a, b) in pairs {
        let q = SVector::<f64, 9>::from_fn(|k, _| b[k / 3] * a[k % 3]);
        qtq += q * q.transpose();
    }
    let eig = qtq.symmetric_eigen();
    let mut order: [usize; 9] = std::array::from_fn(|i| i);
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let basis: [SVector<f64, 9>; 4] = std::array::from_fn(|k| eig.eigenvectors.column(order[k]).into());
    // E = x·X + y·Y + z·Z + W, each entry a linear polynomial
    let e: [[Lin; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| std::array::from_fn(|k| basis[k][3 * i + j])));
    let mut rows = [[0.0f64; 20]; 10];
    // det E
    let minor = |r0: usize, c0: usize, r1: usize, c1: usize| {
        quad_add(&lin_mul(&e[r0][c0], &e[r1][c1]), &lin_mul(&e[r0][c1], &e[r1][c0]), -1.0)
    };
    quad_lin_acc(&minor(1, 1, 2, 2), &e[0][0], &mut rows[0]);
    let m01 = minor(1, 0, 2, 2);
    quad_lin_acc(&quad_add(&[0.0; 10], &m01, -1.0), &e[0][1], &mut rows[0]);
    quad_lin_acc(&minor(1, 0, 2, 1), &e[0][2], &mut rows[0]);
    // 2 E Eᵀ E − tr(E Eᵀ) E = (2 E Eᵀ − tr·I) E
    let p: [[Quad; 3]; 3] = std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            e[i].iter().zip(&e[j]).fold([0.0; 10], |q, (a, b)| quad_add(&q, &lin_mul(a, b), 1.0))
        })
    });
    let tr = quad_add(&quad_add(&p[0][0], &p[1][1], 1.0), &p[2][2], 1.0);
    for i in 0..3 {
        for k in 0..3 {
            let mut m = quad_add(&[0.0; 10], &p[i][k], 2.0);
            if i == k {
                m = quad_add(&m, &tr, -1.0);
            }
            for j in 0..3 {
                quad_lin_acc(&m, &e[k][j], &mut rows[1 + 3 * i + j]);
            }
        }
    }
    // Gauss–Jordan on the ten cubic monomials (partial pivoting)
    let scale = rows.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return;
    }
    for col in 0..10 {
        let piv = (col..10).max_by(|&i, &j| rows[i][col].abs().total_cmp(&rows[j][col].abs())).unwrap();
        if rows[piv][col].abs() <= 1e-12 * scale {
            return; // a degenerate sample
        }
        rows.swap(col, piv);
        let inv = 1.0 / rows[col][col];
        for v in rows[col].iter_mut() {
            *v *= inv;
        }
        let pivot_row = rows[col];
        for (r, row) in rows.iter_mut().enumerate() {
            if r != col && row[col] != 0.0 {
                let f = row[col];
                for (v, pv) in row.iter_mut().zip(&pivot_row) {
                    *v -= f * pv;
                }
            }
        }
    }
    // the action matrix of multiplication by x on the basis [x², xy, xz, y², yz, z², x, y, z, 1]
    let mut act = SMatrix::<f64, 10, 10>::zeros();
    for r in 0..6 {
        for c in 0..10 {
            act[(r, c)] = -rows[r][10 + c];
        }
    }
    act[(6, 0)] = 1.0;
    act[(7, 1)] = 1.0;
    act[(8, 2)] = 1.0;
    act[(9, 6)] = 1.0;
    if !act.iter().all(|v| v.is_finite()) {
        return;
    }
    let Some(schur) = nalgebra::linalg::Schur::try_new(act, 1e-14, 1000) else { return };
    for lambda in schur.complex_eigenvalues().iter() {
        if lambda.im.abs() > 1e-8 * (1.0 + lambda.re.abs()) {
            continue;
        }
        let x = lambda.re;
        let shifted = act - SMatrix::<f64, 10, 10>::identity() * x;
        let svd = shifted.svd(false, true);
        let Some(vt) = svd.v_t else { continue };
        let k = svd.singular_values.imin();
        let v = vt.row(k);
        if v[9].abs() < 1e-12 * v.norm() {
            continue; // a solution at infinity
        }
        let (y, z) = (v[7] / v[9], v[8] / v[9]);
        let m = basis[0] * x + basis[1] * y + basis[2] * z + basis[3];
        let m = Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
        let norm = m.norm();
        if norm.is_finite() && norm > 0.0 {
            out.push(m / norm);
        }
    }
}

/// The linear eight-point estimate on bearings (least squares of `bᵀ E a` over `|E| = 1`),
/// projected to the nearest essential matrix (singular values 1, 1, 0). `None` with fewer than 8
/// pairs or a non-finite result.
pub fn eight_point_bearings(pairs: &[BearingPair]) -> Option<Matrix3<f64>> {
    if pairs.len() < 8 {
        return None;
    }
    let mut qtq = SMatrix::<f64, 9, 9>::zeros();
    for (a, b) in pairs {
        let q = SVector::<f64, 9>::from_fn(|k, _| b[k / 3] * a[k % 3]);
        qtq += q * q.transpose();
    }
    let eig = qtq.symmetric_eigen();
    let v = eig.eigenvectors.column(eig.eigenvalues.imin());
    let e = Matrix3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
    project_essential(&e)
}

/// SVD of a 3×3 matrix with singular values in descending order.
fn svd3(m: &Matrix3<f64>) -> Option<(Matrix3<f64>, Vector3<f64>, Matrix3<f64>)> {
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
    let u = Matrix3::from_columns(&[u.column(order[0]), u.column(order[1]), u.column(order[2])]);
    let v = vt.transpose();
    let v = Matrix3::from_columns(&[v.column(order[0]), v.column(order[1]), v.column(order[2])]);
    Some((u, Vector3::new(s[order[0]], s[order[1]], s[order[2]]), v))
}

/// The essential matrix nearest `e` (Frobenius): singular values (1, 1, 0).
fn project_essential(e: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let (u, _, v) = svd3(e)?;
    let p = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0)) * v.transpose();
    p.iter().all(|x| x.is_finite()).then_some(p)
}

/// The four `(R, t)` with `[t]× R ∝ ±E` (`|t| = 1`): `R = U W Vᵀ` or `U Wᵀ Vᵀ`, `t = ±u₃`.
pub fn decompose_essential(e: &Matrix3<f64>) -> Option<[(Matrix3<f64>, Vector3<f64>); 4]> {
    let (mut u, _, mut v) = svd3(e)?;
    if u.determinant() < 0.0 {
        u = -u;
    }
    if v.determinant() < 0.0 {
        v = -v;
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let r1 = u * w * v.transpose();
    let r2 = u * w.transpose() * v.transpose();
    let t: Vector3<f64> = u.column(2).into();
    Some([(r1, t), (r1, -t), (r2, t), (r2, -t)])
}

/// The depths `(λ_a, λ_b)` of the point closest to both rays, `λ_b·b ≈ R·(λ_a·a) + t` (least
/// squares); `None` for (nearly) parallel rays, whose depths are not determined.
pub fn triangulate_depths(r: &Matrix3<f64>, t: &Vector3<f64>, a: &Bearing, b: &Bearing) -> Option<[f64; 2]> {
    let u = r * v3(a);
    let v = v3(b);
    let c = u.dot(&v);
    let det = 1.0 - c * c;
    if det < 1e-12 {
        return None;
    }
    let (p, q) = (-u.dot(t), v.dot(t));
    Some([(p + c * q) / det, (c * p + q) / det])
}

/// Among `(R, t)` candidates, the one with most `pairs` in front of both cameras, with that count
/// and the number of pairs whose depths are determined.
fn cheirality(
    candidates: &[(Matrix3<f64>, Vector3<f64>)],
    pairs: &[BearingPair],
) -> (Matrix3<f64>, Vector3<f64>, usize, usize) {
    let mut best = (candidates[0].0, candidates[0].1, 0, 0);
    for (k, (r, t)) in candidates.iter().enumerate() {
        let (mut front, mut determined) = (0, 0);
        for (a, b) in pairs {
            if let Some([la, lb]) = triangulate_depths(r, t, a, b) {
                determined += 1;
                front += (la > 0.0 && lb > 0.0) as usize;
            }
        }
        if k == 0 || front > best.2 {
            best = (*r, *t, front, determined);
        }
    }
    best
}

/// The residuals of the refinement: both signed sines of every pair.
fn sines(e: &Matrix3<f64>, pairs: &[BearingPair], out: &mut Vec<f64>) {
    out.clear();
    for (a, b) in pairs {
        let (a, b) = (v3(a), v3(b));
        let ea = e * a;
        let eb = e.tr_mul(&b);
        let r = b.dot(&ea);
        let (na, nb) = (ea.norm(), eb.norm());
        out.push(if na > 0.0 { r / na } else { 0.0 });
        out.push(if nb > 0.0 { r / nb } else { 0.0 });
    }
}

/// Levenberg–Marquardt on `E = [t]× R` (three rotation and two translation-direction parameters)
/// minimising the sum of both squared sines over `pairs`, from `e`.
fn refine_essential(pairs: &[BearingPair], e: &Matrix3<f64>, iters: usize) -> Option<Matrix3<f64>> {
    let (r0, t0) = decompose_essential(e)?[0];
    let compose = |r: &Matrix3<f64>, t: &Vector3<f64>, d: &SVector<f64, 5>| {
        let rot = Rotation3::new(Vector3::new(d[0], d[1], d[2])).into_inner() * r;
        let (b1, b2) = tangent_basis(t);
        let t = (t + b1 * d[3] + b2 * d[4]).normalize();
        (rot, t)
    };
    let cost = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
    let (mut r, mut t) = (r0, t0);
    let mut res = Vec::new();
    let mut probe = Vec::new();
    sines(&(skew(&t) * r), pairs, &mut res);
    let mut err = cost(&res);
    let mut lambda = 1e-3;
    const H: f64 = 1e-7;
    for _ in 0..iters {
        let mut jtj = SMatrix::<f64, 5, 5>::zeros();
        let mut jtr = SVector::<f64, 5>::zeros();
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(5);
        for k in 0..5 {
            let mut d = SVector::<f64, 5>::zeros();
            d[k] = H;
            let (rk, tk) = compose(&r, &t, &d);
            sines(&(skew(&tk) * rk), pairs, &mut probe);
            cols.push(probe.iter().zip(&res).map(|(p, q)| (p - q) / H).collect());
        }
        for i in 0..5 {
            for j in 0..5 {
                jtj[(i, j)] = cols[i].iter().zip(&cols[j]).map(|(x, y)| x * y).sum();
            }
            jtr[i] = cols[i].iter().zip(&res).map(|(x, y)| x * y).sum();
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj;
            for k in 0..5 {
                a[(k, k)] *= 1.0 + lambda;
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let (rc, tc) = compose(&r, &t, &(-step));
            sines(&(skew(&tc) * rc), pairs, &mut probe);
            let e2 = cost(&probe);
            if e2.is_finite() && e2 < err {
                let done = err - e2 <= 1e-12 * err;
                (r, t, err) = (rc, tc, e2);
                std::mem::swap(&mut res, &mut probe);
                lambda = (lambda / 10.0).max(1e-12);
                improved = !done;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let e = skew(&t) * r;
    e.iter().all(|x| x.is_finite()).then_some(e)
}

/// Two unit vectors orthogonal to `t` and to each other.
fn tangent_basis(t: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let n = t.normalize();
    let helper = if n[0].abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let b1 = n.cross(&helper).normalize();
    (b1, n.cross(&b1))
}

/// The essential matrix as a RANSAC [`Model`] (module documentation): five-point samples, the
/// angular error (as `sin²`, bound `sin²(threshold°)`), refit by eight-point and
/// Levenberg–Marquardt.
#[derive(Clone, Copy, Debug, Default)]
pub struct EssentialModel;

impl Model for EssentialModel {
    type Datum = BearingPair;
    type Fit = Matrix3<f64>;
    fn sample_size(&self) -> usize {
        5
    }
    fn fit_sample(&self, sample: &[BearingPair], out: &mut Vec<Matrix3<f64>>) {
        five_point(sample, out);
    }
    fn residual(&self, e: &Matrix3<f64>, (a, b): &BearingPair) -> f64 {
        epipolar_sin2(e, a, b)
    }
    fn bound(&self, threshold_deg: f64) -> f64 {
        sin2_deg(threshold_deg)
    }
    fn refit(&self, inliers: &[BearingPair], e: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        let cost = |m: &Matrix3<f64>| {
            let mut v = Vec::new();
            sines(m, inliers, &mut v);
            v.iter().map(|x| x * x).sum::<f64>()
        };
        let start = match eight_point_bearings(inliers) {
            Some(lin) if cost(&lin) < cost(e) => lin,
            _ => *e,
        };
        refine_essential(inliers, &start, 20)
    }
}

/// A rotation between the cameras, `b ∝ R a`, as a RANSAC [`Model`]: two-point samples, the
/// residual `|b − R a|²` (bound: the chord of the threshold angle), refit by Kabsch's least squares.
#[derive(Clone, Copy, Debug, Default)]
pub struct RotationModel;

/// The rotation `R` maximising `Σ bᵀ R a` (Kabsch / orthogonal Procrustes).
pub fn kabsch(pairs: &[BearingPair]) -> Option<Matrix3<f64>> {
    let mut m = Matrix3::zeros();
    for (a, b) in pairs {
        m += v3(b) * v3(a).transpose();
    }
    let (u, _, v) = svd3(&m)?;
    let d = (u * v.transpose()).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v.transpose();
    r.iter().all(|x| x.is_finite()).then_some(r)
}

impl Model for RotationModel {
    type Datum = BearingPair;
    type Fit = Matrix3<f64>;
    fn sample_size(&self) -> usize {
        2
    }
    fn sample_ok(&self, s: &[BearingPair]) -> bool {
        let apart = |p: &Bearing, q: &Bearing| v3(p).cross(&v3(q)).norm() > 1e-6;
        apart(&s[0].0, &s[1].0) && apart(&s[0].1, &s[1].1)
    }
    fn fit_sample(&self, sample: &[BearingPair], out: &mut Vec<Matrix3<f64>>) {
        out.extend(kabsch(sample));
    }
    fn residual(&self, r: &Matrix3<f64>, (a, b): &BearingPair) -> f64 {
        (v3(b) - r * v3(a)).norm_squared()
    }
    fn bound(&self, threshold_deg: f64) -> f64 {
        2.0 - 2.0 * threshold_deg.to_radians().min(std::f64::consts::PI).cos()
    }
    fn refit(&self, inliers: &[BearingPair], _r: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        kabsch(inliers)
    }
}

/// A homography between bearings, `b ∝ H a` (a plane seen from two centres, or a rotation), as a
/// RANSAC [`Model`]: four-ray samples by [`warp_lut::homography_dlt_rays`] (the one DLT solver's
/// kernel), the residual `sin²` of the angle between `b` and the line of `H a`.
#[derive(Clone, Copy, Debug, Default)]
pub struct BearingHomographyModel;

impl Model for BearingHomographyModel {
    type Datum = BearingPair;
    type Fit = Matrix3<f64>;
    fn sample_size(&self) -> usize {
        4
    }
    fn sample_ok(&self, s: &[BearingPair]) -> bool {
        // no three rays in one plane through the centre (three collinear image points)
        const TRIPLES: [[usize; 3]; 4] = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
        let spread = |f: &dyn Fn(&BearingPair) -> Bearing| {
            TRIPLES.iter().all(|&[i, j, k]| {
                Matrix3::from_columns(&[v3(&f(&s[i])), v3(&f(&s[j])), v3(&f(&s[k]))]).determinant().abs()
                    > 1e-9
            })
        };
        spread(&|p| p.0) && spread(&|p| p.1)
    }
    fn fit_sample(&self, sample: &[BearingPair], out: &mut Vec<Matrix3<f64>>) {
        out.extend(self.refit(sample, &Matrix3::identity()));
    }
    fn residual(&self, h: &Matrix3<f64>, (a, b): &BearingPair) -> f64 {
        let ha = h * v3(a);
        let n = ha.norm_squared();
        if n > 0.0 {
            v3(b).cross(&ha).norm_squared() / n
        } else {
            f64::INFINITY
        }
    }
    fn bound(&self, threshold_deg: f64) -> f64 {
        sin2_deg(threshold_deg)
    }
    fn refit(&self, inliers: &[BearingPair], _h: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        let (a, b): (Vec<Bearing>, Vec<Bearing>) = inliers.iter().copied().unzip();
        warp_lut::homography_dlt_rays(&a, &b)
    }
}

/// An essential-matrix estimate: `e` (unit Frobenius norm) and which correspondences are inliers.
#[derive(Clone, Debug, PartialEq)]
pub struct EssentialEstimate {
    pub e: Matrix3<f64>,
    pub inliers: Vec<bool>,
    /// RANSAC samples drawn.
    pub iterations: usize,
}

/// The essential matrix of bearing correspondences by RANSAC (module documentation); inliers have
/// an angular error `≤ params.threshold` degrees. `None` with fewer than 5 correspondences or no
/// model with at least 5 inliers.
pub fn find_essential(pairs: &[BearingPair], params: &RansacParams) -> Option<EssentialEstimate> {
    let est = ransac(&EssentialModel, pairs, params)?;
    let e = est.model / est.model.norm();
    Some(EssentialEstimate { e, inliers: est.inliers, iterations: est.iterations })
}

/// Whether the two views are degenerate for an essential matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Degeneracy {
    /// A general two-view geometry: R and t (up to scale) are determined.
    None,
    /// A rotation explains the matches: the translation is not observable (zero, or negligible
    /// against the scene's depth).
    PureRotation,
    /// A homography explains the matches: a (nearly) planar scene; E is determined but its
    /// decomposition is two-fold ambiguous.
    Planar,
}

/// The relative pose of two calibrated views ([`relative_pose`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RelativePose {
    /// `E = [t]× R` with `|t| = 1` (for a pure rotation, the RANSAC model: its `t` is arbitrary).
    pub e: Matrix3<f64>,
    /// `X_b = R·X_a + t`: the rotation's least-squares fit for a pure rotation, else from `E`.
    pub rotation: Matrix3<f64>,
    /// The unit translation direction; `None` for a pure rotation.
    pub translation: Option<Vector3<f64>>,
    /// Inliers of `E` (angular error ≤ threshold).
    pub inliers: Vec<bool>,
    /// Fraction of the inliers (with determined depths) triangulated in front of both cameras under
    /// `(R, t)`; `None` for a pure rotation.
    pub in_front: Option<f64>,
    pub degeneracy: Degeneracy,
    /// Fractions of `E`'s inliers that a rotation and a homography between the bearings explain
    /// (with the threshold × √2; their RANSAC draws only the samples that find a model explaining
    /// 80 % with 99.9 % confidence, so a small share is a lower bound).
    pub rotation_share: f64,
    pub homography_share: f64,
    /// RANSAC samples drawn for `E`.
    pub iterations: usize,
}

impl RelativePose {
    pub fn inlier_count(&self) -> usize {
        self.inliers.iter().filter(|&&b| b).count()
    }
}

/// The relative pose of two calibrated views from bearing correspondences (module documentation):
/// E by RANSAC with `params.threshold` in degrees, refined; the degeneracy checks; R and t by
/// decomposition and cheirality. Errors with fewer than 5 correspondences, a bearing that is not a
/// finite unit vector, or when no model explains at least 5 of them.
pub fn relative_pose(pairs: &[BearingPair], params: &RansacParams) -> Result<RelativePose> {
    ensure!(
        pairs.len() >= 5,
        "{} correspondence{}: the essential matrix needs at least 5 (the five-point solver's sample)",
        pairs.len(),
        if pairs.len() == 1 { "" } else { "s" }
    );
    for (i, (a, b)) in pairs.iter().enumerate() {
        for v in [a, b] {
            let n = v3(v).norm();
            ensure!(
                n.is_finite() && (n - 1.0).abs() < 1e-6,
                "bearing {v:?} of correspondence {i} is not a unit vector"
            );
        }
    }
    ensure!(
        params.threshold.is_finite() && params.threshold > 0.0 && params.threshold < 90.0,
        "angular threshold {}° must be in (0°, 90°)",
        params.threshold
    );
    let loose = RansacParams { threshold: params.threshold * std::f64::consts::SQRT_2, ..*params };
    let Some(est) = find_essential(pairs, params) else {
        // an exact pure rotation can leave the five-point solver without a solution
        if let Some(rot) = ransac(&RotationModel, pairs, &loose) {
            if rot.inlier_count() >= 5 {
                return Ok(RelativePose {
                    e: Matrix3::zeros(),
                    rotation: rot.model,
                    translation: None,
                    iterations: rot.iterations,
                    inliers: rot.inliers,
                    in_front: None,
                    degeneracy: Degeneracy::PureRotation,
                    rotation_share: 1.0,
                    homography_share: 1.0,
                });
            }
        }
        bail!(
            "no essential matrix explains 5 or more of the {} correspondences within {}°",
            pairs.len(),
            params.threshold
        );
    };
    let inl: Vec<BearingPair> = pairs.iter().zip(&est.inliers).filter(|(_, &m)| m).map(|(p, _)| *p).collect();
    let share = |count: Option<usize>| count.map_or(0.0, |c| c as f64 / inl.len() as f64);
    // only a model explaining most inliers matters: enough samples to find one explaining 80 %
    let probe = |s: usize| RansacParams {
        max_iters: iterations_needed(0.999, 0.8, s, params.max_iters).max(1),
        ..loose
    };
    let rot = ransac(&RotationModel, &inl, &probe(2));
    let rotation_share = share(rot.as_ref().map(|r| r.inlier_count()));
    let hom = ransac(&BearingHomographyModel, &inl, &probe(4));
    let homography_share = share(hom.as_ref().map(|h| h.inlier_count()));
    if let Some(rot) = rot.filter(|_| rotation_share >= DEGENERATE_SHARE) {
        return Ok(RelativePose {
            e: est.e,
            rotation: rot.model,
            translation: None,
            inliers: est.inliers,
            in_front: None,
            degeneracy: Degeneracy::PureRotation,
            rotation_share,
            homography_share,
            iterations: est.iterations,
        });
    }
    let candidates = decompose_essential(&est.e).ok_or_else(|| anyhow::anyhow!("E has no SVD"))?;
    let (r, t, front, determined) = cheirality(&candidates, &inl);
    let degeneracy = if homography_share >= DEGENERATE_SHARE { Degeneracy::Planar } else { Degeneracy::None };
    Ok(RelativePose {
        e: skew(&t) * r,
        rotation: r,
        translation: Some(t),
        inliers: est.inliers,
        in_front: (determined > 0).then(|| front as f64 / determined as f64),
        degeneracy,
        rotation_share,
        homography_share,
        iterations: est.iterations,
    })
}

/// Angle of the rotation `a·bᵀ` between two rotations, degrees.
pub fn rotation_angle_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let c = ((a * b.transpose()).trace() - 1.0) / 2.0;
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }

    fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
        let (u, v): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }

    /// `v` turned by a random angle of standard deviation `sigma_deg` per tangent axis.
    fn jitter(v: Vector3<f64>, sigma_deg: f64, rng: &mut ChaCha8Rng) -> Vector3<f64> {
        let (b1, b2) = tangent_basis(&v);
        let s = sigma_deg.to_radians();
        (v + b1 * (s * gaussian(rng)) + b2 * (s * gaussian(rng))).normalize()
    }

    fn arr(v: Vector3<f64>) -> Bearing {
        [v[0], v[1], v[2]]
    }

    struct Scene {
        pairs: Vec<BearingPair>,
        truth: Vec<bool>,
        r: Matrix3<f64>,
        t: Vector3<f64>,
    }

    /// Points in every direction around camera A (depth 2–10), seen from B = (R, t) with `|t| = 1`
    /// (`t = 0` for a pure rotation; `plane` puts the points on one plane instead), bearing noise
    /// `sigma_deg`, a share of the matches replaced by random bearings.
    fn scene(n: usize, outliers: f64, sigma_deg: f64, pure_rotation: bool, plane: bool, seed: u64) -> Scene {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let r = *Rotation3::from_euler_angles(0.15, -0.35, 0.25).matrix();
        let t = if pure_rotation { Vector3::zeros() } else { Vector3::new(0.6, -0.3, 0.74).normalize() };
        let (mut pairs, mut truth) = (Vec::new(), Vec::new());
        while pairs.len() < n {
            let x = if plane {
                // the plane x + 0.3 y − 0.2 z = 4 of A's frame, points within 8 of its foot
                let normal = Vector3::new(1.0, 0.3, -0.2).normalize();
                let foot = normal * 4.0;
                let (b1, b2) = tangent_basis(&normal);
                foot + b1 * rng.random_range(-8.0..8.0) + b2 * rng.random_range(-8.0..8.0)
            } else {
                unit(&mut rng) * rng.random_range(2.0..10.0)
            };
            let xb = r * x + t;
            if xb.norm() < 0.5 {
                continue;
            }
            let a = jitter(x.normalize(), sigma_deg, &mut rng);
            let outlier = rng.random_bool(outliers);
            let b = if outlier { unit(&mut rng) } else { jitter(xb.normalize(), sigma_deg, &mut rng) };
            pairs.push((arr(a), arr(b)));
            truth.push(!outlier);
        }
        Scene { pairs, truth, r, t }
    }

    fn params(deg: f64) -> RansacParams {
        RansacParams { threshold: deg, confidence: 0.999, max_iters: 10_000, seed: 7 }
    }

    #[test]
    fn five_point_recovers_the_essential_matrix_of_five_exact_pairs() {
        for seed in 0..20 {
            let s = scene(5, 0.0, 0.0, false, false, seed);
            let truth = skew(&s.t) * s.r;
            let truth = truth / truth.norm();
            let mut sols = Vec::new();
            five_point(&s.pairs, &mut sols);
            assert!(!sols.is_empty() && sols.len() <= 10, "seed {seed}: {} solutions", sols.len());
            let best =
                sols.iter().map(|e| (e - truth).norm().min((e + truth).norm())).fold(f64::INFINITY, f64::min);
            assert!(best < 1e-6, "seed {seed}: closest solution {best:e} away");
            for e in &sols {
                for (a, b) in &s.pairs {
                    assert!(angular_error_deg(e, a, b) < 1e-6);
                }
            }
        }
    }

    #[test]
    fn angular_error_is_the_angle_to_the_epipolar_plane() {
        // B one unit along x, no rotation: every epipolar plane contains the x axis
        let e = skew(&Vector3::x());
        let angle_to_plane =
            |v: Vector3<f64>, n: Vector3<f64>| v.dot(&n.normalize()).abs().asin().to_degrees();
        let a = [0.0, 0.0, 1.0];
        for deg in [0.0f64, 0.3, 1.0, 10.0] {
            let r = deg.to_radians();
            let b = [r.cos() * 0.6, r.sin(), r.cos() * 0.8];
            // in B: b against the plane through x and a (normal y); in A: a against the plane
            // through x and b — the larger of the two
            let in_b = angle_to_plane(v3(&b), Vector3::y());
            let in_a = angle_to_plane(v3(&a), Vector3::x().cross(&v3(&b)));
            assert!((in_b - deg).abs() < 1e-9 && in_a >= in_b);
            assert!((angular_error_deg(&e, &a, &b) - in_a.max(in_b)).abs() < 1e-9, "{deg}°");
        }
        // both bearings perpendicular to the baseline: the two angles agree
        let r = 2f64.to_radians();
        let (a, b) = ([0.0, r.sin(), r.cos()], [0.0, 0.0, 1.0]);
        assert!((angular_error_deg(&e, &a, &b) - 2.0).abs() < 1e-9);
        assert!((angular_error_deg(&e, &b, &a) - 2.0).abs() < 1e-9);
        // beyond 90° from the axis nothing changes: a point behind both cameras
        let (a, b) = ([0.0, r.sin(), -r.cos()], [0.0, 0.0, -1.0]);
        assert!((angular_error_deg(&e, &a, &b) - 2.0).abs() < 1e-9);
    }

    #[test]
    fn decomposition_and_cheirality_pick_the_true_pose() {
        let s = scene(50, 0.0, 0.0, false, false, 3);
        let e = skew(&s.t) * s.r;
        let cands = decompose_essential(&e).unwrap();
        let (r, t, front, determined) = cheirality(&cands, &s.pairs);
        assert_eq!(front, determined);
        assert!(rotation_angle_deg(&r, &s.r) < 1e-9);
        assert!((t - s.t).norm() < 1e-9);
    }

    /// The brief's case: points all around the sphere (many beyond 90° from either axis), 0.1°
    /// noise, half the matches wrong.
    #[test]
    fn relative_pose_on_the_whole_sphere_with_noise_and_half_outliers() {
        for seed in [1, 2, 3] {
            let s = scene(400, 0.5, 0.1, false, false, seed);
            let behind = s.pairs.iter().filter(|(a, b)| a[2] < 0.0 && b[2] < 0.0).count();
            assert!(behind > 50, "{behind} pairs beyond 90° in both views");
            let pose = relative_pose(&s.pairs, &params(0.5)).unwrap();
            assert_eq!(pose.degeneracy, Degeneracy::None, "{pose:?}");
            let rot_err = rotation_angle_deg(&pose.rotation, &s.r);
            let t = pose.translation.unwrap();
            let t_err = t.dot(&s.t).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(rot_err < 0.1, "seed {seed}: rotation error {rot_err}°");
            assert!(t_err < 1.0, "seed {seed}: translation direction error {t_err}°");
            let found = (0..s.pairs.len()).filter(|&i| s.truth[i] && pose.inliers[i]).count();
            let true_in = s.truth.iter().filter(|&&x| x).count();
            let false_in = (0..s.pairs.len()).filter(|&i| !s.truth[i] && pose.inliers[i]).count();
            assert!(found as f64 >= 0.97 * true_in as f64, "seed {seed}: {found} of {true_in} inliers found");
            // a random bearing lies within 0.5° of a given plane with probability sin 0.5° ≈ 0.9 %
            assert!(false_in <= 10, "seed {seed}: {false_in} outliers accepted");
            assert!(pose.in_front.unwrap() > 0.95, "{:?}", pose.in_front);
            assert!(pose.rotation_share < 0.5 && pose.homography_share < 0.9, "{pose:?}");
            // E = [t]× R
            assert!((pose.e - skew(&t) * pose.rotation).norm() < 1e-12);
        }
    }

    #[test]
    fn a_pure_rotation_is_reported_with_its_rotation_and_no_translation() {
        let s = scene(300, 0.3, 0.1, true, false, 11);
        let pose = relative_pose(&s.pairs, &params(0.5)).unwrap();
        assert_eq!(pose.degeneracy, Degeneracy::PureRotation, "{pose:?}");
        assert!(pose.translation.is_none() && pose.in_front.is_none());
        assert!(rotation_angle_deg(&pose.rotation, &s.r) < 0.1);
        // exact, noise-free: the five-point solver may fail outright, the rotation does not
        let s = scene(100, 0.0, 0.0, true, false, 12);
        let pose = relative_pose(&s.pairs, &params(0.5)).unwrap();
        assert_eq!(pose.degeneracy, Degeneracy::PureRotation);
        assert!(rotation_angle_deg(&pose.rotation, &s.r) < 1e-6);
    }

    #[test]
    fn a_planar_scene_is_reported() {
        let s = scene(300, 0.3, 0.05, false, true, 5);
        let pose = relative_pose(&s.pairs, &params(0.5)).unwrap();
        assert_eq!(pose.degeneracy, Degeneracy::Planar, "{pose:?}");
        assert!(pose.homography_share >= DEGENERATE_SHARE);
        // E itself still explains the true matches
        let found = (0..s.pairs.len()).filter(|&i| s.truth[i] && pose.inliers[i]).count();
        assert!(found as f64 >= 0.95 * s.truth.iter().filter(|&&x| x).count() as f64);
    }

    #[test]
    fn too_few_or_bad_correspondences_are_clear_errors() {
        let s = scene(4, 0.0, 0.0, false, false, 1);
        let e = relative_pose(&s.pairs, &params(0.5)).unwrap_err().to_string();
        assert!(e.contains("4 correspondences") && e.contains("at least 5"), "{e}");
        assert!(relative_pose(&[], &params(0.5)).unwrap_err().to_string().contains("0 correspondences"));
        let mut s = scene(20, 0.0, 0.0, false, false, 1);
        s.pairs[3].0 = [0.0, 0.0, 2.0];
        assert!(relative_pose(&s.pairs, &params(0.5)).unwrap_err().to_string().contains("unit vector"));
        assert!(find_essential(&s.pairs[..4], &params(0.5)).is_none());
        // random bearings: nothing to explain
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let noise: Vec<BearingPair> = (0..6).map(|_| (arr(unit(&mut rng)), arr(unit(&mut rng)))).collect();
        let e = relative_pose(&noise[..6], &params(0.5));
        if let Err(e) = e {
            assert!(e.to_string().contains("no essential matrix"), "{e}");
        }
    }

    #[test]
    fn eight_point_and_refinement_fit_exact_pairs() {
        let s = scene(30, 0.0, 0.0, false, false, 4);
        let truth = skew(&s.t) * s.r;
        let lin = eight_point_bearings(&s.pairs).unwrap();
        let lin = lin / lin.norm();
        let tn = truth / truth.norm();
        assert!((lin - tn).norm().min((lin + tn).norm()) < 1e-9);
        // refinement from a perturbed start converges back
        let start = skew(&(s.t + Vector3::new(0.02, -0.01, 0.0)))
            * Rotation3::new(Vector3::new(0.01, 0.0, -0.01)).into_inner()
            * s.r;
        let refined = refine_essential(&s.pairs, &start, 30).unwrap();
        for (a, b) in &s.pairs {
            assert!(angular_error_deg(&refined, a, b) < 1e-6);
        }
    }
}
