//! The one way the project opens an image file: the `image` crate's decoders, plus the completeness
//! checks they skip. A JPEG cut short decodes without error (the missing rows come out grey), so a
//! JPEG must end with its end-of-image marker; PNG decoders already refuse truncated data.

use anyhow::{bail, Context, Result};
use image::{DynamicImage, ImageFormat};
use std::path::Path;

/// Decode the image at `path`. Errors name the file: unreadable, not an image, truncated, corrupt.
pub fn open(path: &Path) -> Result<DynamicImage> {
    let bytes = std::fs::read(path).with_context(|| format!("reading image {}", path.display()))?;
    decode(&bytes).with_context(|| format!("reading image {}", path.display()))
}

/// Read a keypoint mask for frames of `size = [W, H]`: any image file of that size, read as grey
/// ([`mask_pixels`]); pixels of value 0 never yield keypoints, all others may. Errors name the file.
pub fn open_mask(path: &Path, size: [u32; 2]) -> Result<image::GrayImage> {
    let mask = read_mask(path)?;
    if [mask.width(), mask.height()] != size {
        bail!(
            "keypoint mask {} is {}×{}, the images are {}×{}: a mask is drawn on the camera's full frame",
            path.display(),
            mask.width(),
            mask.height(),
            size[0],
            size[1]
        );
    }
    Ok(mask)
}

/// Read a keypoint mask file of any size ([`mask_pixels`]). Errors name the file.
pub fn read_mask(path: &Path) -> Result<image::GrayImage> {
    let img = open(path).with_context(|| format!("reading the keypoint mask {}", path.display()))?;
    Ok(mask_pixels(&img))
}

/// A mask image as 8-bit grey: 8-bit images keep their grey levels (a colour image its luma); an
/// image of more bits per sample (16-bit PNG, float) becomes 255 wherever its grey value at its own
/// depth is nonzero and 0 elsewhere — a 16-bit 0/1 mask would otherwise scale to all zero.
pub fn mask_pixels(img: &DynamicImage) -> image::GrayImage {
    use image::DynamicImage as D;
    match img {
        D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => img.to_luma8(),
        deeper => {
            let grey = deeper.to_luma32f();
            image::GrayImage::from_fn(grey.width(), grey.height(), |x, y| {
                image::Luma([if grey.get_pixel(x, y)[0] != 0.0 { 255 } else { 0 }])
            })
        }
    }
}

/// Decode an image held in memory (format from its magic bytes), checking that it is complete.
pub fn decode(bytes: &[u8]) -> Result<DynamicImage> {
    let format = image::guess_format(bytes).context("not an image file of a known format")?;
    if format == ImageFormat::Jpeg {
        check_jpeg_complete(bytes)?;
    }
    Ok(image::load_from_memory_with_format(bytes, format)?)
}

/// A complete JPEG ends with the EOI marker `FF D9` (writers may pad after it with zero bytes).
fn check_jpeg_complete(bytes: &[u8]) -> Result<()> {
    let end = bytes.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
    if end < 4 || bytes[end - 2..end] != [0xFF, 0xD9] {
        bail!("truncated JPEG: {} bytes and no end-of-image marker", bytes.len());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg() -> Vec<u8> {
        let img = image::GrayImage::from_fn(64, 48, |x, y| image::Luma([((x * 5 + y * 3) % 256) as u8]));
        let mut out = std::io::Cursor::new(Vec::new());
        DynamicImage::ImageLuma8(img).write_to(&mut out, ImageFormat::Jpeg).unwrap();
        out.into_inner()
    }

    #[test]
    fn complete_jpeg_and_png_decode() {
        let j = jpeg();
        assert_eq!(decode(&j).unwrap().width(), 64);
        let mut padded = j.clone();
        padded.extend([0, 0, 0]);
        assert_eq!(decode(&padded).unwrap().height(), 48);
        let mut png = std::io::Cursor::new(Vec::new());
        DynamicImage::ImageLuma8(image::GrayImage::new(9, 7)).write_to(&mut png, ImageFormat::Png).unwrap();
        assert_eq!(decode(png.get_ref()).unwrap().width(), 9);
    }

    #[test]
    fn a_16_bit_mask_allows_its_nonzero_pixels() {
        // 0/1 in 16 bits: to_luma8 would scale 1 to 0 and the mask would forbid everything
        let m16 = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(6, 4, |x, _| {
            image::Luma([if x < 2 {
                0
            } else if x < 4 {
                1
            } else {
                65535
            }])
        });
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("m16.png");
        DynamicImage::ImageLuma16(m16).save(&p).unwrap();
        let m = open_mask(&p, [6, 4]).unwrap();
        let row: Vec<u8> = (0..6).map(|x| m.get_pixel(x, 2)[0]).collect();
        assert_eq!(row, [0, 0, 255, 255, 255, 255]);
        // 8-bit masks keep their levels
        let m8 = image::GrayImage::from_fn(6, 4, |x, _| image::Luma([x as u8 * 10]));
        assert_eq!(mask_pixels(&DynamicImage::ImageLuma8(m8.clone())), m8);
    }

    #[test]
    fn truncated_images_are_refused_at_every_cut() {
        let j = jpeg();
        for cut in [j.len() / 50, j.len() / 4, j.len() / 2, j.len() - 1, j.len() - 2] {
            let e = format!("{:#}", decode(&j[..cut]).unwrap_err());
            assert!(e.contains("truncated") || e.contains("not an image"), "cut {cut}: {e}");
        }
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("cut.jpg");
        std::fs::write(&p, &j[..j.len() / 50]).unwrap();
        let e = format!("{:#}", open(&p).unwrap_err());
        assert!(e.contains("cut.jpg") && e.contains("truncated JPEG"), "{e}");
        std::fs::write(&p, b"hello").unwrap();
        assert!(format!("{:#}", open(&p).unwrap_err()).contains("not an image"));
    }
}
