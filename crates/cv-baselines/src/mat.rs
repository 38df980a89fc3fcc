//! Conversions between `image::GrayImage` / row-major buffers and OpenCV `Mat`s.

use anyhow::{ensure, Context, Result};
use image::GrayImage;
use opencv::core::{Mat, MatTraitConst, MatTraitConstManual, CV_32F, CV_8U};

/// An owned 8-bit single-channel `Mat` holding a copy of `image`.
pub fn gray_to_mat(image: &GrayImage) -> Result<Mat> {
    let (w, h) = image.dimensions();
    ensure!(w > 0 && h > 0, "empty image ({w}×{h})");
    let m = Mat::new_rows_cols_with_data(h as i32, w as i32, image.as_raw())
        .context("wrapping the image in a Mat")?;
    m.try_clone().context("copying the image into a Mat")
}

/// The elements of a continuous single-channel `CV_32F` `Mat`, row-major.
pub fn mat_to_f32(m: &Mat) -> Result<Vec<f32>> {
    ensure!(m.typ() == CV_32F, "expected a CV_32F matrix, got type {}", m.typ());
    let m = if m.is_continuous() { m.clone() } else { m.try_clone()? };
    Ok(m.data_typed::<f32>()?.to_vec())
}

/// Rows of a descriptor `Mat` (`n × d`, `CV_32F` or `CV_8U`) as a flat row-major buffer and `d`.
pub enum MatRows {
    F32(usize, Vec<f32>),
    U8(usize, Vec<u8>),
}

/// Descriptor matrix rows; an empty `Mat` gives zero rows of width `default_dim`.
pub fn descriptor_rows(m: &Mat, default_dim: usize, binary: bool) -> Result<MatRows> {
    if m.empty() {
        return Ok(if binary { MatRows::U8(default_dim, vec![]) } else { MatRows::F32(default_dim, vec![]) });
    }
    let m = if m.is_continuous() { m.clone() } else { m.try_clone()? };
    let d = m.cols() as usize;
    match m.typ() {
        t if t == CV_32F => Ok(MatRows::F32(d, m.data_typed::<f32>()?.to_vec())),
        t if t == CV_8U => Ok(MatRows::U8(d, m.data_typed::<u8>()?.to_vec())),
        t => anyhow::bail!("unexpected descriptor matrix type {t}"),
    }
}
