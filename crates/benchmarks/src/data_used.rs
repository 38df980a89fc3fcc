//! Which data a report is about, in words a newcomer reads without the paper: the data's own name,
//! the images used, the copies among them (identical file contents, or different files that decode
//! to identical pixels), and the opening sentences of `report.md` built from them.

use rayon::prelude::*;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The data of one report (`report.json` `data_used`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DataUsed {
    /// The data's own name — the folder's (`--images`, `--robotcar`, `--hpatches`), the fisheye set's
    /// split (`fisheye-set/test`), `HPatches` for the official release — by which `pairs.csv`, the
    /// tables and the comparisons name it (the records' `dataset` stays the benchmark's key).
    pub name: String,
    /// Images in the folder (HPatches: sequences).
    pub available: usize,
    /// The images used, by their path relative to the folder, in the order evaluated.
    pub images: Vec<String>,
    /// Groups of images that are copies of one another.
    pub duplicates: Vec<Duplicates>,
    /// [`DataUsed::duplicates`] in words; absent when there are none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
}

/// Images of one group that are the same picture.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Duplicates {
    /// `file contents` (byte-identical files) or `decoded pixels` (files that differ but decode to
    /// the same image).
    pub identical: String,
    pub images: Vec<String>,
}

impl DataUsed {
    /// The data named `name`: `files` (in the folder `folder`, `available` items in it) scanned for
    /// copies, in the current rayon pool.
    pub fn scan(name: &str, folder: &Path, available: usize, files: &[PathBuf]) -> DataUsed {
        let images: Vec<String> = files.iter().map(|f| relative_name(folder, f)).collect();
        let duplicates = find_duplicates(files, &images);
        let warning = duplicates_warning(&duplicates, images.len());
        DataUsed { name: name.to_string(), available, images, duplicates, warning }
    }
}

/// `file` relative to `folder` (`/` separated), or its file name.
fn relative_name(folder: &Path, file: &Path) -> String {
    match file.strip_prefix(folder) {
        Ok(rel) if !rel.as_os_str().is_empty() => {
            rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/")
        }
        _ => file.file_name().map_or_else(|| file.display().to_string(), |n| n.to_string_lossy().into()),
    }
}

/// Groups of identical files, then groups of files that differ but decode to identical pixels
/// (size, colour type and samples), each group in the order of `files`, groups by their first
/// member. A file that cannot be read or decoded joins no group (the benchmark reports it).
pub fn find_duplicates(files: &[PathBuf], names: &[String]) -> Vec<Duplicates> {
    /// SHA-256 of a file's bytes and of its decoded image.
    #[derive(Clone, Copy)]
    struct Hashes {
        file: [u8; 32],
        pixels: Option<[u8; 32]>,
    }
    let hashes: Vec<Option<Hashes>> = files
        .par_iter()
        .map(|f| {
            let bytes = std::fs::read(f).ok()?;
            let pixels = datasets::image_file::decode(&bytes).ok().map(|img| {
                let mut h = Sha256::new();
                h.update(img.width().to_le_bytes());
                h.update(img.height().to_le_bytes());
                h.update(format!("{:?}", img.color()).as_bytes());
                h.update(img.as_bytes());
                h.finalize().into()
            });
            Some(Hashes { file: Sha256::digest(&bytes).into(), pixels })
        })
        .collect();
    let groups = |key: &dyn Fn(usize) -> Option<[u8; 32]>| {
        let mut by: BTreeMap<[u8; 32], Vec<usize>> = BTreeMap::new();
        for i in 0..files.len() {
            if let Some(k) = key(i) {
                by.entry(k).or_default().push(i);
            }
        }
        by.into_values().filter(|g| g.len() > 1).collect::<Vec<_>>()
    };
    let same_file = groups(&|i| hashes[i].map(|h| h.file));
    let same_pixels = groups(&|i| hashes[i].and_then(|h| h.pixels));
    let mut out: Vec<(usize, Duplicates)> = Vec::new();
    let named = |g: &[usize], identical: &str| Duplicates {
        identical: identical.into(),
        images: g.iter().map(|&i| names[i].clone()).collect(),
    };
    for g in &same_file {
        out.push((g[0], named(g, "file contents")));
    }
    // pixels that merge files of different contents (a group of one file's copies is said above)
    for g in &same_pixels {
        let file_of = |i: usize| hashes[i].map(|h| h.file);
        if g.iter().any(|&i| file_of(i) != file_of(g[0])) {
            out.push((g[0], named(g, "decoded pixels")));
        }
    }
    out.sort_by_key(|(first, d)| (*first, d.identical.clone()));
    out.into_iter().map(|(_, d)| d).collect()
}

/// The warning of `report.md` and `report.json` about copies among `used` images.
pub fn duplicates_warning(duplicates: &[Duplicates], used: usize) -> Option<String> {
    if duplicates.is_empty() {
        return None;
    }
    let groups: Vec<String> =
        duplicates.iter().map(|d| format!("{} (identical {})", d.images.join(" = "), d.identical)).collect();
    let copies: usize = {
        // images beyond the first of each set of identical pictures
        let mut seen = std::collections::BTreeSet::new();
        duplicates.iter().flat_map(|d| d.images.iter().skip(1)).filter(|n| seen.insert(n.as_str())).count()
    };
    Some(format!(
        "{copies} of the {used} images used {}: {}. Every copy adds pairs that are not independent of \
         its original's, so n overstates the evidence; remove the copies from the folder for a fair count.",
        if copies == 1 { "is a copy of another" } else { "are copies of others" },
        groups.join("; ")
    ))
}

/// The images used, in one line: all of them up to 20, else the first 10 and the last 3.
pub fn image_list(images: &[String]) -> String {
    let quoted = |s: &[String]| s.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
    if images.len() <= 20 {
        quoted(images)
    } else {
        format!(
            "{}, … ({} more), {} — the full list is `data_used.images` in report.json",
            quoted(&images[..10]),
            images.len() - 13,
            quoted(&images[images.len() - 3..])
        )
    }
}

/// The warning paragraph of `report.md`, when there are copies.
pub fn warning_markdown(data: &DataUsed) -> String {
    data.warning.as_ref().map(|w| format!("**Warning — duplicate images.** {w}\n\n")).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_by_contents_and_by_pixels_are_found_and_said() {
        let dir = tempfile::tempdir().unwrap();
        let img =
            |v: u8| image::GrayImage::from_fn(8, 6, |x, y| image::Luma([v.wrapping_add((x * y) as u8)]));
        let path = |n: &str| dir.path().join(n);
        img(10).save(path("000.png")).unwrap();
        img(50).save(path("001.png")).unwrap();
        std::fs::copy(path("000.png"), path("002.png")).unwrap();
        // the same pixels, other bytes: another PNG compression
        let mut other = Vec::new();
        let enc = image::codecs::png::PngEncoder::new_with_quality(
            &mut other,
            image::codecs::png::CompressionType::Best,
            image::codecs::png::FilterType::Paeth,
        );
        image::ImageEncoder::write_image(enc, img(50).as_raw(), 8, 6, image::ExtendedColorType::L8).unwrap();
        std::fs::write(path("003.png"), &other).unwrap();
        assert_ne!(std::fs::read(path("001.png")).unwrap(), other, "the test needs different bytes");
        img(90).save(path("004.png")).unwrap();
        let files: Vec<PathBuf> = ["000.png", "001.png", "002.png", "003.png", "004.png"].map(path).into();
        let data = DataUsed::scan("frames", dir.path(), 5, &files);
        assert_eq!(data.images, ["000.png", "001.png", "002.png", "003.png", "004.png"]);
        assert_eq!(
            data.duplicates,
            [
                Duplicates {
                    identical: "file contents".into(),
                    images: vec!["000.png".into(), "002.png".into()]
                },
                Duplicates {
                    identical: "decoded pixels".into(),
                    images: vec!["001.png".into(), "003.png".into()]
                },
            ]
        );
        let w = data.warning.unwrap();
        assert!(w.starts_with("2 of the 5 images used are copies of others: "), "{w}");
        assert!(w.contains("000.png = 002.png (identical file contents)"), "{w}");
        assert!(w.contains("001.png = 003.png (identical decoded pixels)"), "{w}");
        let none = DataUsed::scan("frames", dir.path(), 5, &files[..2]);
        assert!(none.duplicates.is_empty() && none.warning.is_none());
    }

    #[test]
    fn long_lists_are_shortened_and_point_to_the_json() {
        let names: Vec<String> = (0..25).map(|i| format!("{i:03}.png")).collect();
        assert_eq!(image_list(&names[..2]), "`000.png`, `001.png`");
        let long = image_list(&names);
        assert!(
            long.starts_with("`000.png`, `001.png`") && long.contains("… (12 more), `022.png`"),
            "{long}"
        );
        assert!(long.contains("data_used.images"), "{long}");
    }
}
