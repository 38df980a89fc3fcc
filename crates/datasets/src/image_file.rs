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

/// Read a keypoint mask for frames of `size = [W, H]`: any image file of that size, read as grey;
/// pixels of value 0 never yield keypoints, all others may. Errors name the file.
pub fn open_mask(path: &Path, size: [u32; 2]) -> Result<image::GrayImage> {
    let mask =
        open(path).with_context(|| format!("reading the keypoint mask {}", path.display()))?.to_luma8();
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
