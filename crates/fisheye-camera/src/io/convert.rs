//! The two exact conversions between models that writers use (`docs/formats.md` §1): a Kannala–Brandt
//! camera without skew is the radial polynomial `fx·(θ + k1θ³ + k2θ⁵ + k3θ⁷ + k4θ⁹)` with aspect
//! ratio `fy/fx`, and a radial polynomial with only odd terms (at most nine) is a Kannala–Brandt camera.
//! Both are exact up to the rounding of one multiplication or division per coefficient.

use crate::model::CameraModel;
use anyhow::{bail, Result};

/// `(coefficients, principal point, aspect ratio)` of the radial polynomial the model is, trailing
/// zero coefficients dropped.
pub(crate) fn radial_poly_form(model: &CameraModel) -> Result<(Vec<f64>, [f64; 2], f64)> {
    match model {
        CameraModel::RadialPoly { coefficients, principal_point, aspect_ratio } => {
            Ok((coefficients.clone(), *principal_point, *aspect_ratio))
        }
        CameraModel::KannalaBrandt { focal: [fx, fy], principal_point, skew, k } => {
            if *skew != 0.0 {
                bail!("a Kannala–Brandt camera with skew ({skew}) is no radial polynomial");
            }
            let mut c = vec![*fx, 0.0, fx * k[0], 0.0, fx * k[1], 0.0, fx * k[2], 0.0, fx * k[3]];
            while c.len() > 1 && c[c.len() - 1] == 0.0 {
                c.pop();
            }
            Ok((c, *principal_point, fy / fx))
        }
        other => bail!("a {} camera is no radial polynomial", other.title()),
    }
}

/// `(focal, principal point, skew, k)` of a Kannala–Brandt camera.
pub(crate) type KannalaBrandtForm = ([f64; 2], [f64; 2], f64, [f64; 4]);

/// The Kannala–Brandt camera the model is.
pub(crate) fn kannala_brandt_form(model: &CameraModel) -> Result<KannalaBrandtForm> {
    match model {
        CameraModel::KannalaBrandt { focal, principal_point, skew, k } => {
            Ok((*focal, *principal_point, *skew, *k))
        }
        CameraModel::RadialPoly { coefficients: c, principal_point, aspect_ratio } => {
            let even: Vec<String> = c
                .iter()
                .enumerate()
                .filter(|(i, v)| i % 2 == 1 && **v != 0.0)
                .map(|(i, v)| format!("k{} = {v}", i + 1))
                .collect();
            if !even.is_empty() {
                bail!(
                    "radial_poly with non-zero even coefficients ({}) is not Kannala–Brandt",
                    even.join(", ")
                );
            }
            if c.len() > 9 {
                bail!(
                    "radial_poly with {} coefficients is not Kannala–Brandt (θ⁹ is its last term)",
                    c.len()
                );
            }
            let fx = c[0];
            let k = std::array::from_fn(|i| c.get(2 * i + 2).map_or(0.0, |v| v / fx));
            Ok(([fx, fx * aspect_ratio], *principal_point, 0.0, k))
        }
        other => bail!("a {} camera is not Kannala–Brandt", other.title()),
    }
}

/// The Kannala–Brandt form without skew (Kalibr, Basalt, camodocal have none).
pub(crate) fn kannala_brandt_no_skew(
    model: &CameraModel,
    format: &str,
) -> Result<([f64; 2], [f64; 2], [f64; 4])> {
    let (f, pp, skew, k) = kannala_brandt_form(model)?;
    if skew != 0.0 {
        bail!("{format}'s Kannala–Brandt model has no skew; this camera's is {skew}");
    }
    Ok((f, pp, k))
}

/// Drop trailing zeros of a polynomial (keeping one coefficient).
pub(crate) fn trim_zeros(mut v: Vec<f64>, keep: usize) -> Vec<f64> {
    while v.len() > keep && v[v.len() - 1] == 0.0 {
        v.pop();
    }
    v
}

/// An OCam model with the affine matrix scaled so that entry `(i, j)` is 1: the sensor unit changes,
/// `m' = k m`, `p'(ρ') = k·p(ρ'/k)` and the inverse polynomial `k·inv` (the same camera, up to
/// rounding). `k` must be positive, or the rays would flip.
pub(crate) fn ocam_normalised(model: &CameraModel, (i, j): (usize, usize)) -> Result<CameraModel> {
    let CameraModel::OCam { cam2world, world2cam, centre, affine } = model else {
        bail!("a {} camera is not an OCam camera", model.title());
    };
    let k = affine[i][j];
    if !(k > 0.0) {
        bail!("affine entry A[{i}][{j}] = {k} must be positive to be scaled to 1");
    }
    if k == 1.0 {
        return Ok(model.clone());
    }
    Ok(CameraModel::OCam {
        cam2world: cam2world.iter().enumerate().map(|(n, a)| a * k.powi(1 - n as i32)).collect(),
        world2cam: world2cam.iter().map(|b| b * k).collect(),
        centre: *centre,
        affine: affine.map(|r| r.map(|v| v / k)),
    })
}
