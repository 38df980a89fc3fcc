//! LUT files: the warp and unwarp maps of every warp of a bank, for one camera and image size,
//! memory-mapped with zero-copy access to each map.
//!
//! # File format (version 1, all integers and floats little-endian)
//!
//! | bytes   | field                                                                 |
//! |---------|-----------------------------------------------------------------------|
//! | 0..8    | magic `b"FSPWLUT\0"`                                                  |
//! | 8..12   | `u32` format version = 1                                              |
//! | 12..16  | `u32` header length in bytes = 64 (the data starts there)             |
//! | 16..20  | `u32` image width `W` (pixels)                                        |
//! | 20..24  | `u32` image height `H`                                                |
//! | 24..28  | `u32` warp count `N`                                                  |
//! | 28..32  | `u32` maps per warp = 2                                               |
//! | 32..36  | `u32` element type = 1 (`f32`)                                        |
//! | 36..40  | `u32` reserved, 0                                                     |
//! | 40..48  | `u64` camera fingerprint ([`camera_fingerprint`] of the camera at `W×H`) |
//! | 48..56  | `u64` bank fingerprint ([`WarpBank::fingerprint`])                    |
//! | 56..60  | `u32` CRC-32 (IEEE, as `crc32fast`) of all data bytes                 |
//! | 60..64  | `u32` CRC-32 of header bytes 0..60                                    |
//! | 64..    | data: for warp `i = 0..N`, map `k = 0` (warp map) then `k = 1` (unwarp map) |
//!
//! Each map is `W·H` pairs `[x, y]` of `f32`, row-major (entry `row·W + col` belongs to pixel
//! `(col, row)`), pixels in `docs/conventions.md` §1 convention, `NaN` where undefined. Map `k` of warp `i` starts
//! at byte `64 + (2i + k)·W·H·8`. The *warp map* holds `F⁻¹(x')` for each pixel `x'` of the
//! warped image (remap an image through it to warp the image); the *unwarp map* holds `F(x)` for
//! each pixel `x` of the original image (remap a map of the warped image through it to bring it
//! back). File size is exactly `64 + 2·N·W·H·8` bytes.
//!
//! Loading checks everything in the header, the file length and both checksums; using a file
//! with another camera, size or bank is refused ([`LutFile::ensure_matches`]).

use crate::{camera_fingerprint, FisheyeWarp, PixelMap, WarpBank};
use anyhow::{bail, ensure, Context, Result};
use fisheye_camera::{Camera, FisheyeCamera, PROJECT_BLOCK};
use memmap2::Mmap;
use rayon::prelude::*;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

#[cfg(target_endian = "big")]
compile_error!(
    "LUT files are little-endian and memory-mapped zero-copy: big-endian targets are not supported"
);

pub const MAGIC: [u8; 8] = *b"FSPWLUT\0";
pub const VERSION: u32 = 1;
pub const HEADER_LEN: usize = 64;
const MAPS_PER_WARP: u32 = 2;
const ELEM_F32: u32 = 1;
/// Warps computed per batch while building (the writer writes one batch while the next is built).
const BUILD_BATCH: usize = 32;

/// The decoded header of a LUT file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LutHeader {
    /// `[W, H]` pixels.
    pub size: [u32; 2],
    /// Number of warps `N`.
    pub count: u32,
    pub camera_fingerprint: u64,
    pub bank_fingerprint: u64,
    pub data_crc32: u32,
}

impl LutHeader {
    /// Bytes of one map (`W·H·8`).
    pub fn map_bytes(&self) -> usize {
        self.size[0] as usize * self.size[1] as usize * 8
    }
    /// The exact file length this header implies.
    pub fn file_len(&self) -> u64 {
        HEADER_LEN as u64 + 2 * self.count as u64 * self.map_bytes() as u64
    }

    fn encode(&self) -> [u8; HEADER_LEN] {
        let mut b = [0u8; HEADER_LEN];
        b[0..8].copy_from_slice(&MAGIC);
        let words =
            [VERSION, HEADER_LEN as u32, self.size[0], self.size[1], self.count, MAPS_PER_WARP, ELEM_F32, 0];
        for (i, w) in words.iter().enumerate() {
            b[8 + 4 * i..12 + 4 * i].copy_from_slice(&w.to_le_bytes());
        }
        b[40..48].copy_from_slice(&self.camera_fingerprint.to_le_bytes());
        b[48..56].copy_from_slice(&self.bank_fingerprint.to_le_bytes());
        b[56..60].copy_from_slice(&self.data_crc32.to_le_bytes());
        let crc = crc32fast::hash(&b[0..60]);
        b[60..64].copy_from_slice(&crc.to_le_bytes());
        b
    }

    fn decode(b: &[u8]) -> Result<LutHeader> {
        ensure!(
            b.len() >= HEADER_LEN,
            "truncated: {} bytes, shorter than the {HEADER_LEN}-byte header",
            b.len()
        );
        ensure!(b[0..8] == MAGIC, "not a LUT file (bad magic {:?})", &b[0..8]);
        let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
        let u64_at = |o: usize| u64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"));
        ensure!(
            u32_at(8) == VERSION,
            "unsupported LUT format version {} (this build reads {VERSION})",
            u32_at(8)
        );
        ensure!(
            u32_at(60) == crc32fast::hash(&b[0..60]),
            "header checksum mismatch: the header is corrupted"
        );
        ensure!(u32_at(12) as usize == HEADER_LEN, "header length {} is not {HEADER_LEN}", u32_at(12));
        ensure!(u32_at(28) == MAPS_PER_WARP, "maps per warp {} is not {MAPS_PER_WARP}", u32_at(28));
        ensure!(u32_at(32) == ELEM_F32, "element type {} is not f32 ({ELEM_F32})", u32_at(32));
        Ok(LutHeader {
            size: [u32_at(16), u32_at(20)],
            count: u32_at(24),
            camera_fingerprint: u64_at(40),
            bank_fingerprint: u64_at(48),
            data_crc32: u32_at(56),
        })
    }
}

/// The conventional LUT file name of a bank split at a size: `DIR/<split>_<W>x<H>.lut`.
pub fn lut_path(dir: &Path, split: &str, size: [u32; 2]) -> PathBuf {
    dir.join(format!("{split}_{}x{}.lut", size[0], size[1]))
}

/// Fill the warp map (`F⁻¹` per pixel of B) and the unwarp map (`F` per pixel of A) of `warp` from
/// the camera's pixel rays (`Camera::unproject_grid_f64`, NaN where invalid); both grids are the camera's.
/// The values are those of [`FisheyeWarp::inverse_ray`] and [`FisheyeWarp::forward_ray`] (NaN for
/// `None`), computed in blocks of straight-line arithmetic that the compiler vectorises (AVX2 where
/// the CPU has it; no fused multiply-add, so every build gives the same bytes).
pub fn fill_maps(
    warp: &FisheyeWarp,
    rays: &[[f64; 3]],
    warp_map: &mut [[f32; 2]],
    unwarp_map: &mut [[f32; 2]],
) {
    assert!(rays.len() == warp_map.len() && rays.len() == unwarp_map.len(), "fill_maps: lengths differ");
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { fill_maps_avx2(warp, rays, warp_map, unwarp_map) };
    }
    fill_maps_kernel(warp, rays, warp_map, unwarp_map)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fill_maps_avx2(
    warp: &FisheyeWarp,
    rays: &[[f64; 3]],
    warp_map: &mut [[f32; 2]],
    unwarp_map: &mut [[f32; 2]],
) {
    fill_maps_kernel(warp, rays, warp_map, unwarp_map)
}

#[inline(always)]
fn fill_maps_kernel(
    warp: &FisheyeWarp,
    rays: &[[f64; 3]],
    warp_map: &mut [[f32; 2]],
    unwarp_map: &mut [[f32; 2]],
) {
    let blocks = rays
        .chunks(PROJECT_BLOCK)
        .zip(warp_map.chunks_mut(PROJECT_BLOCK))
        .zip(unwarp_map.chunks_mut(PROJECT_BLOCK));
    for ((d, wm), um) in blocks {
        project_block_into(warp.camera(), d, wm, |r| warp.inverse_point(r));
        project_block_into(warp.camera(), d, um, |r| warp.forward_point(r));
    }
}

/// `out[i] = π(point(rays[i]))` (f32, NaN where invalid) for one block of rays.
#[inline(always)]
fn project_block_into(
    cam: &FisheyeCamera,
    rays: &[[f64; 3]],
    out: &mut [[f32; 2]],
    point: impl Fn([f64; 3]) -> [f64; 3],
) {
    const B: usize = PROJECT_BLOCK;
    let n = rays.len();
    let ([mut x, mut y, mut z], [mut u, mut v]) = ([[0f64; B]; 3], [[0f64; B]; 2]);
    for i in 0..n {
        [x[i], y[i], z[i]] = point(rays[i]);
    }
    cam.project_block(&x[..n], &y[..n], &z[..n], &mut u[..n], &mut v[..n]);
    for (o, (&ui, &vi)) in out.iter_mut().zip(u.iter().zip(&v)) {
        *o = [ui as f32, vi as f32];
    }
}

fn as_bytes(v: &[[f32; 2]]) -> &[u8] {
    // SAFETY: [f32; 2] has no padding and every byte pattern is a valid u8; the length is exact.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) }
}

/// CRC-32 of `data`, computed on rayon chunks and combined (same value as a sequential pass).
fn parallel_crc(data: &[u8]) -> u32 {
    const CHUNK: usize = 32 << 20;
    let parts: Vec<crc32fast::Hasher> = data
        .par_chunks(CHUNK)
        .map(|c| {
            let mut h = crc32fast::Hasher::new();
            h.update(c);
            h
        })
        .collect();
    let mut total = crc32fast::Hasher::new();
    for p in &parts {
        total.combine(p);
    }
    total.finalize()
}

/// A memory-mapped, verified LUT file.
pub struct LutFile {
    path: PathBuf,
    header: LutHeader,
    mmap: Mmap,
}

impl LutFile {
    /// Build the maps of every warp of `bank` for `camera` (its size is the image size) and write
    /// them atomically to `path` (rayon across warps; writing overlaps computing).
    pub fn build(path: &Path, camera: &FisheyeCamera, bank: &WarpBank) -> Result<LutHeader> {
        let ctx = || format!("building LUT file {}", path.display());
        let warps: Vec<FisheyeWarp> = bank
            .warps
            .iter()
            .enumerate()
            .map(|(i, &p)| FisheyeWarp::new(camera.clone(), p).with_context(|| format!("warps[{i}]")))
            .collect::<Result<_>>()
            .with_context(ctx)?;
        let count = u32::try_from(warps.len()).context("more than 2³² warps").with_context(ctx)?;
        let rays = camera.unproject_grid_f64();
        let n = rays.len();
        let mut header = LutHeader {
            size: camera.size(),
            count,
            camera_fingerprint: camera_fingerprint(camera),
            bank_fingerprint: bank.fingerprint(),
            data_crc32: 0,
        };
        // a killed writer of a LUT leaves a temporary as large as the file: clear those first
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            atomic_file::remove_stale_temps(dir)?;
        }
        atomic_file::write_with(path, |w| {
            w.write_all(&header.encode())?;
            let mut crc = crc32fast::Hasher::new();
            let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Vec<[f32; 2]>>>(1);
            let (warps, rays) = (&warps, &rays);
            std::thread::scope(|s| -> Result<()> {
                // The sender moves into the producer, so the receiver ends when it finishes.
                s.spawn(move || {
                    for batch in warps.chunks(BUILD_BATCH) {
                        let maps: Vec<Vec<[f32; 2]>> = batch
                            .par_iter()
                            .map(|warp| {
                                let mut both = vec![[0f32; 2]; 2 * n];
                                let (wm, um) = both.split_at_mut(n);
                                fill_maps(warp, rays, wm, um);
                                both
                            })
                            .collect();
                        if tx.send(maps).is_err() {
                            return; // the writer failed; its error is reported
                        }
                    }
                });
                for maps in rx {
                    for m in &maps {
                        let bytes = as_bytes(m);
                        crc.update(bytes);
                        w.write_all(bytes)?;
                    }
                    // Hand each batch to the disk now, while the next one is computed, instead of
                    // leaving gigabytes for the final sync.
                    w.flush()?;
                    w.get_ref().sync_data()?;
                }
                Ok(())
            })?;
            header.data_crc32 = crc.finalize();
            w.seek(SeekFrom::Start(0))?;
            w.write_all(&header.encode())?;
            Ok(())
        })
        .with_context(ctx)?;
        Ok(header)
    }

    /// Map a LUT file and verify its header, length and checksums.
    pub fn open(path: &Path) -> Result<LutFile> {
        let ctx = || format!("LUT file {}", path.display());
        let file = std::fs::File::open(path).with_context(ctx)?;
        // SAFETY: the file is only read; files are written atomically (rename), so a mapped file
        // is never modified in place by this project.
        let mmap = unsafe { Mmap::map(&file) }.with_context(ctx)?;
        let header = LutHeader::decode(&mmap).with_context(ctx)?;
        let len = mmap.len() as u64;
        if len != header.file_len() {
            let what = if len < header.file_len() { "truncated" } else { "has trailing bytes" };
            bail!(
                "{}: {what}: {len} bytes, the header ({} warps of {}×{}) needs {}",
                ctx(),
                header.count,
                header.size[0],
                header.size[1],
                header.file_len()
            );
        }
        let crc = parallel_crc(&mmap[HEADER_LEN..]);
        ensure!(
            crc == header.data_crc32,
            "{}: data checksum mismatch (stored {:08x}, computed {crc:08x}): the file is corrupted",
            ctx(),
            header.data_crc32
        );
        Ok(LutFile { path: path.to_path_buf(), header, mmap })
    }

    /// [`LutFile::open`], then [`LutFile::ensure_matches`].
    pub fn open_for(path: &Path, camera: &FisheyeCamera, bank: &WarpBank) -> Result<LutFile> {
        let f = LutFile::open(path)?;
        f.ensure_matches(camera, bank)?;
        Ok(f)
    }

    /// Errors (naming the file) unless the file was built for this camera, at its size, and for
    /// this bank.
    pub fn ensure_matches(&self, camera: &FisheyeCamera, bank: &WarpBank) -> Result<()> {
        let h = &self.header;
        let p = self.path.display();
        ensure!(
            h.size == camera.size(),
            "LUT file {p} is for {}×{} images, the camera is {}×{}",
            h.size[0],
            h.size[1],
            camera.size()[0],
            camera.size()[1]
        );
        ensure!(
            h.camera_fingerprint == camera_fingerprint(camera),
            "LUT file {p} was built for another camera (fingerprint {:016x}, this camera {:016x})",
            h.camera_fingerprint,
            camera_fingerprint(camera)
        );
        ensure!(
            h.count as usize == bank.len() && h.bank_fingerprint == bank.fingerprint(),
            "LUT file {p} was built for another warp bank ({} warps, fingerprint {:016x}; this bank: {} warps, {:016x})",
            h.count,
            h.bank_fingerprint,
            bank.len(),
            bank.fingerprint()
        );
        Ok(())
    }

    pub fn header(&self) -> &LutHeader {
        &self.header
    }
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// Number of warps.
    pub fn len(&self) -> usize {
        self.header.count as usize
    }
    pub fn is_empty(&self) -> bool {
        self.header.count == 0
    }

    fn map(&self, i: usize, k: usize) -> PixelMap<'_> {
        assert!(
            i < self.len(),
            "warp index {i} out of range: LUT file {} has {} warps",
            self.path.display(),
            self.len()
        );
        let mb = self.header.map_bytes();
        let start = HEADER_LEN + (2 * i + k) * mb;
        let bytes = &self.mmap[start..start + mb];
        // SAFETY: every bit pattern is a valid f32; alignment is checked below.
        let (pre, xy, post) = unsafe { bytes.align_to::<[f32; 2]>() };
        assert!(pre.is_empty() && post.is_empty(), "mapped LUT data is not 4-byte aligned");
        PixelMap::new(self.header.size, xy)
    }

    /// Warp map of warp `i` (zero-copy): `F⁻¹(x')` per pixel of the warped image. Panics when
    /// `i ≥ len()`.
    pub fn warp_map(&self, i: usize) -> PixelMap<'_> {
        self.map(i, 0)
    }

    /// Unwarp map of warp `i` (zero-copy): `F(x)` per pixel of the original image. Panics when
    /// `i ≥ len()`.
    pub fn unwarp_map(&self, i: usize) -> PixelMap<'_> {
        self.map(i, 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::test_camera;
    use crate::{ImageMapping, PixelMapBuf, WarpSampling};

    fn setup(side: u32, n: usize, seed: u64) -> (FisheyeCamera, WarpBank) {
        (test_camera(side), WarpBank::sample(seed, n, &WarpSampling::default()).unwrap())
    }

    #[test]
    fn maps_equal_the_mapping_and_files_are_deterministic() {
        // 50² = 39 blocks of 64 rays and 4 more: the block remainder is covered
        let (cam, bank) = setup(50, 5, 1);
        let dir = tempfile::tempdir().unwrap();
        let (p1, p2) = (dir.path().join("a.lut"), dir.path().join("b.lut"));
        let h = LutFile::build(&p1, &cam, &bank).unwrap();
        LutFile::build(&p2, &cam, &bank).unwrap();
        let bytes = std::fs::read(&p1).unwrap();
        assert_eq!(bytes, std::fs::read(&p2).unwrap(), "same bank → byte-identical LUT files");
        assert_eq!(bytes.len() as u64, h.file_len());
        assert_eq!(bytes.len(), 64 + 5 * 2 * 50 * 50 * 8);
        let lut = LutFile::open_for(&p1, &cam, &bank).unwrap();
        assert_eq!(*lut.header(), h);
        for (i, &params) in bank.warps.iter().enumerate() {
            let warp = FisheyeWarp::new(cam.clone(), params).unwrap();
            let expected_w = PixelMapBuf::warp_map(&warp);
            let expected_u = PixelMapBuf::unwarp_map(&warp);
            let same = |a: &[[f32; 2]], b: &[[f32; 2]]| {
                a.iter().zip(b).all(|(p, q)| (p[0].is_nan() && q[0].is_nan()) || p == q)
            };
            assert!(same(lut.warp_map(i).as_slice(), expected_w.view().as_slice()), "warp map {i}");
            assert!(same(lut.unwarp_map(i).as_slice(), expected_u.view().as_slice()), "unwarp map {i}");
            // Spot check against the mapping itself.
            let v = lut.warp_map(i).get(20, 30).unwrap();
            let e = warp.inverse([20.0, 30.0]).unwrap();
            assert!((v[0] as f64 - e[0]).abs() < 1e-4 && (v[1] as f64 - e[1]).abs() < 1e-4);
        }
        // Another bank gives another file.
        let (_, other) = setup(50, 5, 2);
        LutFile::build(&p2, &cam, &other).unwrap();
        assert_ne!(bytes, std::fs::read(&p2).unwrap());
    }

    #[test]
    fn corrupted_truncated_and_mismatched_files_are_clear_errors() {
        let (cam, bank) = setup(32, 3, 4);
        let dir = tempfile::tempdir().unwrap();
        let good = dir.path().join("good.lut");
        LutFile::build(&good, &cam, &bank).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        let err = |name: &str, data: &[u8]| -> String {
            let p = dir.path().join(name);
            std::fs::write(&p, data).unwrap();
            let e = format!("{:#}", LutFile::open(&p).err().expect("must fail"));
            assert!(e.contains(name), "error does not name the file: {e}");
            e
        };
        assert!(err("short.lut", &bytes[..bytes.len() - 8]).contains("truncated"));
        assert!(err("tiny.lut", &bytes[..10]).contains("truncated"));
        let mut flipped = bytes.clone();
        flipped[64 + 1000] ^= 0x10;
        assert!(err("flip.lut", &flipped).contains("checksum"));
        let mut hdr = bytes.clone();
        hdr[17] ^= 1; // width
        assert!(err("hdr.lut", &hdr).contains("header checksum"));
        let mut magic = bytes.clone();
        magic[0] = b'X';
        assert!(err("magic.lut", &magic).contains("magic"));
        let mut long = bytes.clone();
        long.extend_from_slice(&[0; 8]);
        assert!(err("long.lut", &long).contains("trailing"));

        let lut = LutFile::open(&good).unwrap();
        let other_size = test_camera(40);
        let e = format!("{:#}", lut.ensure_matches(&other_size, &bank).unwrap_err());
        assert!(e.contains("good.lut") && e.contains("32×32"), "{e}");
        let other_cam = FisheyeCamera::new(&[11.0], [15.5, 15.5], 1.0, [32, 32]).unwrap();
        let e = format!("{:#}", lut.ensure_matches(&other_cam, &bank).unwrap_err());
        assert!(e.contains("another camera"), "{e}");
        let (_, other_bank) = setup(32, 3, 5);
        let e = format!("{:#}", lut.ensure_matches(&cam, &other_bank).unwrap_err());
        assert!(e.contains("another warp bank"), "{e}");
        assert!(
            format!("{:#}", LutFile::open(&dir.path().join("none.lut")).err().unwrap()).contains("none.lut")
        );
    }

    #[test]
    fn parallel_crc_equals_sequential() {
        let data: Vec<u8> = (0..(70u32 << 20) / 7).map(|i| (i * 31 % 251) as u8).collect();
        assert_eq!(parallel_crc(&data), crc32fast::hash(&data));
    }

    #[test]
    fn identity_bank_maps_pixels_to_themselves() {
        let cam = test_camera(24);
        let bank = WarpBank { seed: 0, warps: vec![crate::WarpParams::IDENTITY] };
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("id.lut");
        LutFile::build(&p, &cam, &bank).unwrap();
        let lut = LutFile::open_for(&p, &cam, &bank).unwrap();
        let m = lut.warp_map(0);
        for row in 0..24 {
            for col in 0..24 {
                let v = m.get(col, row).unwrap();
                assert!((v[0] - col as f32).abs() < 1e-3 && (v[1] - row as f32).abs() < 1e-3);
            }
        }
        let _ = lut.unwarp_map(0).size();
        assert_eq!(crate::Identity { size: [24, 24] }.size_a(), lut.header().size);
    }
}
