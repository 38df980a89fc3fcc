//! The one PNG encoder of the workspace: every PNG the project writes (figures, masks, generated and
//! warped images, reports) is encoded here, with the `image` crate's default compression and filter,
//! so the same pixels always give the same bytes.

use anyhow::{Context, Result};
use image::{EncodableLayout, ImageBuffer, ImageFormat, PixelWithColorType};
use std::path::Path;

/// `img` (grey or colour, 8 or 16 bits) encoded as PNG.
pub fn png_bytes<P>(img: &ImageBuffer<P, Vec<P::Subpixel>>) -> Result<Vec<u8>>
where
    P: PixelWithColorType,
    [P::Subpixel]: EncodableLayout,
{
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), ImageFormat::Png).context("encoding a PNG image")?;
    Ok(bytes)
}

/// Encode `img` as PNG ([`png_bytes`]) and write it to `path` atomically.
pub fn write_png<P>(path: &Path, img: &ImageBuffer<P, Vec<P::Subpixel>>) -> Result<()>
where
    P: PixelWithColorType,
    [P::Subpixel]: EncodableLayout,
{
    let bytes = png_bytes(img).with_context(|| format!("encoding {}", path.display()))?;
    crate::write_bytes(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pngs_decode_to_their_pixels_and_are_written_whole() {
        let d = tempfile::tempdir().unwrap();
        let grey = image::GrayImage::from_fn(7, 5, |x, y| image::Luma([(x * 30 + y) as u8]));
        let rgb = image::RgbImage::from_fn(4, 3, |x, y| image::Rgb([x as u8, y as u8, 200]));
        let (pg, pc) = (d.path().join("g.png"), d.path().join("sub/c.png"));
        write_png(&pg, &grey).unwrap();
        write_png(&pc, &rgb).unwrap();
        assert_eq!(image::load_from_memory(&std::fs::read(&pg).unwrap()).unwrap().to_luma8(), grey);
        assert_eq!(image::load_from_memory(&std::fs::read(&pc).unwrap()).unwrap().to_rgb8(), rgb);
        // the same pixels, the same bytes
        assert_eq!(std::fs::read(&pg).unwrap(), png_bytes(&grey).unwrap());
        let e = format!("{:#}", write_png(d.path(), &grey).unwrap_err());
        assert!(e.contains("is a folder"), "{e}");
    }
}
