//! An image of independent uniform noise (the reference's "gaussian_noise" type, which draws
//! uniform values); no interest points.

use crate::canvas::Canvas;
use crate::geometry::Pt;
use rand::Rng;

pub(super) fn draw_noise<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas) -> Vec<Pt> {
    for v in &mut c.data {
        *v = rng.random();
    }
    Vec::new()
}
