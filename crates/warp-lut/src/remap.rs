//! Bilinear remapping of grey images through a [`PixelMap`], as `cv2.remap(src, map, INTER_LINEAR,
//! BORDER_CONSTANT, 0)`: `out(p) = bilinear(src, map(p))`, taps outside the source count as 0 (so the
//! half-pixel fringe blends with the zero border), undefined (NaN) entries give 0. `u8` output is
//! `floor(v + 0.5)` of the exact bilinear value (`docs/conventions.md` §8). Output size = the map's size.

use crate::par_blocks::for_each_chunk_mut;
use crate::PixelMap;
use image::{GrayImage, ImageBuffer, Luma};
use std::mem::MaybeUninit;

/// A grey `f32` image (any value range).
pub type GrayF32 = ImageBuffer<Luma<f32>, Vec<f32>>;

/// Outputs with at least this many pixels are remapped on several threads.
const PARALLEL_MIN_PIXELS: usize = 1 << 13;
/// Map entries per parallel block (a few microseconds of work).
const ENTRIES_PER_BLOCK: usize = 1 << 12;

/// A pixel type that can be interpolated.
pub trait Sample: Copy + Send + Sync + Default + 'static {
    fn to_f32(self) -> f32;
    /// From an interpolated value (for `u8`: `floor(v + 0.5)`, saturating).
    fn from_f32(v: f32) -> Self;
    /// [`Sample::from_f32`] of a bilinear blend of four finite samples (the interior fast path).
    #[inline(always)]
    fn from_blend(v: f32) -> Self {
        Self::from_f32(v)
    }
    /// Remap a prefix of `map` into `out` with this type's explicit SIMD kernel (AVX-512 where the
    /// CPU has it, else AVX2); returns the prefix's length (0 where there is none). Bit-identical to
    /// the scalar kernel.
    ///
    /// # Safety
    /// The CPU must support AVX2; `src.len() = sw·sh < 2³¹`, `sw, sh ≥ 2`.
    #[doc(hidden)]
    #[cfg(target_arch = "x86_64")]
    unsafe fn remap_simd_prefix(
        src: &[Self],
        sw: usize,
        sh: usize,
        map: &[[f32; 2]],
        out: &mut [MaybeUninit<Self>],
    ) -> usize {
        let _ = (src, sw, sh, map, out);
        0
    }
}

impl Sample for u8 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self as f32
    }
    #[inline(always)]
    fn from_f32(v: f32) -> Self {
        let r = v + 0.5;
        if (0.0..256.0).contains(&r) {
            // SAFETY: 0 ≤ r < 256 is finite and fits in i32; truncation = floor for r ≥ 0.
            unsafe { r.to_int_unchecked::<i32>() as u8 }
        } else {
            r as u8 // saturating
        }
    }
    #[inline(always)]
    fn from_blend(v: f32) -> Self {
        // A convex blend of values in [0, 255] lies in [0, 255] up to rounding, so 0.5 ≤ r < 256.
        let r = v + 0.5;
        debug_assert!((0.0..256.0).contains(&r));
        // SAFETY: r is finite and in [0, 256) (see above); truncation = floor for r ≥ 0.
        unsafe { r.to_int_unchecked::<i32>() as u8 }
    }
    #[cfg(target_arch = "x86_64")]
    unsafe fn remap_simd_prefix(
        src: &[u8],
        sw: usize,
        sh: usize,
        map: &[[f32; 2]],
        out: &mut [MaybeUninit<u8>],
    ) -> usize {
        if std::arch::is_x86_feature_detected!("avx512f") {
            crate::remap_simd::avx512::remap_u8(src, sw, sh, map, out)
        } else {
            crate::remap_simd::remap_u8(src, sw, sh, map, out)
        }
    }
}

impl Sample for f32 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self
    }
    #[inline(always)]
    fn from_f32(v: f32) -> Self {
        v
    }
    #[cfg(target_arch = "x86_64")]
    unsafe fn remap_simd_prefix(
        src: &[f32],
        sw: usize,
        sh: usize,
        map: &[[f32; 2]],
        out: &mut [MaybeUninit<f32>],
    ) -> usize {
        if std::arch::is_x86_feature_detected!("avx512f") {
            crate::remap_simd::avx512::remap_f32(src, sw, sh, map, out)
        } else {
            crate::remap_simd::remap_f32(src, sw, sh, map, out)
        }
    }
}

/// Remap a `u8` image. See the module doc for the exact semantics.
pub fn remap_u8(src: &GrayImage, map: PixelMap<'_>) -> GrayImage {
    let [w, h] = map.size();
    let out = remap_new(src.as_raw(), [src.width(), src.height()], map);
    GrayImage::from_raw(w, h, out).expect("the map's size")
}

/// Remap an `f32` image. See the module doc for the exact semantics.
pub fn remap_f32(src: &GrayF32, map: PixelMap<'_>) -> GrayF32 {
    let [w, h] = map.size();
    let out = remap_new(src.as_raw(), [src.width(), src.height()], map);
    GrayF32::from_raw(w, h, out).expect("the map's size")
}

/// The remapped image in a new buffer, which is not zeroed first: the kernels write every entry.
fn remap_new<T: Sample>(src: &[T], src_size: [u32; 2], map: PixelMap<'_>) -> Vec<T> {
    let n = map.as_slice().len();
    let mut out = Vec::with_capacity(n);
    remap_uninit(src, src_size, map, &mut out.spare_capacity_mut()[..n]);
    // SAFETY: `remap_uninit` wrote all n entries.
    unsafe { out.set_len(n) };
    out
}

/// Remap the row-major `src` (`src_size = [W, H]`) into `out` (length = the map's W·H).
/// All but tiny outputs run in blocks on this thread and the rayon pool's (see `par_blocks`).
pub fn remap_into<T: Sample>(src: &[T], src_size: [u32; 2], map: PixelMap<'_>, out: &mut [T]) {
    remap_uninit(src, src_size, map, as_uninit(out))
}

/// A slice of values viewed as slots to overwrite (writing valid `T`s keeps it initialised).
fn as_uninit<T>(s: &mut [T]) -> &mut [MaybeUninit<T>] {
    // SAFETY: same layout; callers only store valid values of T through the view.
    unsafe { &mut *(s as *mut [T] as *mut [MaybeUninit<T>]) }
}

/// [`remap_into`] into slots that need not be initialised; writes every one of them.
fn remap_uninit<T: Sample>(src: &[T], src_size: [u32; 2], map: PixelMap<'_>, out: &mut [MaybeUninit<T>]) {
    let [sw, sh] = src_size;
    assert_eq!(src.len(), sw as usize * sh as usize, "remap: source length is not W·H");
    let xy = map.as_slice();
    assert_eq!(out.len(), xy.len(), "remap: output length differs from the map's");
    if xy.len() >= PARALLEL_MIN_PIXELS {
        for_each_chunk_mut(out, ENTRIES_PER_BLOCK, |start, o| {
            remap_run(src, sw as usize, sh as usize, &xy[start..start + o.len()], o)
        });
    } else {
        remap_run(src, sw as usize, sh as usize, xy, out);
    }
}

/// Map entries per block of the kernel's passes.
const BLOCK: usize = 256;

/// The single-threaded kernel over a run of map entries: where the CPU has AVX2, the explicit AVX2
/// kernel of `T` for the bulk and the AVX2 build of [`remap_kernel`] for the rest; the baseline build
/// of [`remap_kernel`] otherwise (same operations, no fused multiply-add: same results).
fn remap_run<T: Sample>(src: &[T], sw: usize, sh: usize, map: &[[f32; 2]], out: &mut [MaybeUninit<T>]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { remap_run_avx2(src, sw, sh, map, out) };
    }
    remap_kernel(src, sw, sh, map, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn remap_run_avx2<T: Sample>(
    src: &[T],
    sw: usize,
    sh: usize,
    map: &[[f32; 2]],
    out: &mut [MaybeUninit<T>],
) {
    let done = if sw >= 2 && sh >= 2 && src.len() < i32::MAX as usize {
        T::remap_simd_prefix(src, sw, sh, map, out)
    } else {
        0
    };
    remap_kernel(src, sw, sh, &map[done..], &mut out[done..])
}

/// The kernel, in blocks of three passes: the first (branch-free, vectorisable) computes the
/// top-left tap index and the weights of every entry whose four taps are inside the source
/// (`0 ≤ x < W−1`, `0 ≤ y < H−1`; NaN fails; other entries get tap 0 and are flagged), the second
/// (branch-free) gathers and interpolates every entry, the third redoes the flagged ones with
/// [`border_sample`].
#[inline(always)]
fn remap_kernel<T: Sample>(src: &[T], sw: usize, sh: usize, map: &[[f32; 2]], out: &mut [MaybeUninit<T>]) {
    if sw < 2 || sh < 2 {
        // No entry has four taps inside.
        for (o, &[x, y]) in out.iter_mut().zip(map) {
            o.write(border_sample(src, sw, sh, x, y));
        }
        return;
    }
    assert!(sw * sh < u32::MAX as usize, "source image too large for 32-bit tap indices");
    let (xmax, ymax) = ((sw - 1) as f32, (sh - 1) as f32);
    let mut idx = [0u32; BLOCK];
    let mut slow = [false; BLOCK];
    let mut wx = [0f32; BLOCK];
    let mut wy = [0f32; BLOCK];
    for (m, o) in map.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
        let mut any_slow = false;
        for ((((&[x, y], k), fx), fy), sl) in
            m.iter().zip(idx.iter_mut()).zip(wx.iter_mut()).zip(wy.iter_mut()).zip(slow.iter_mut())
        {
            let fast = (x >= 0.0) & (y >= 0.0) & (x < xmax) & (y < ymax);
            let (xs, ys) = if fast { (x, y) } else { (0.0, 0.0) };
            // SAFETY: 0 ≤ xs < W − 1 and 0 ≤ ys < H − 1 are finite and fit in i32.
            let (x0, y0) = unsafe { (xs.to_int_unchecked::<i32>(), ys.to_int_unchecked::<i32>()) };
            *fx = xs - x0 as f32;
            *fy = ys - y0 as f32;
            *k = y0 as u32 * sw as u32 + x0 as u32;
            *sl = !fast;
            any_slow |= !fast;
        }
        for (i, o) in o.iter_mut().enumerate() {
            let k = idx[i] as usize;
            debug_assert!(k + sw + 1 < src.len());
            // SAFETY: fast entries have x0 + 1 < W and y0 + 1 < H, the others tap 0 (W, H ≥ 2), so
            // every index is below W·H.
            let (a, b, c, d) = unsafe {
                (
                    src.get_unchecked(k).to_f32(),
                    src.get_unchecked(k + 1).to_f32(),
                    src.get_unchecked(k + sw).to_f32(),
                    src.get_unchecked(k + sw + 1).to_f32(),
                )
            };
            let (fx, fy) = (wx[i], wy[i]);
            let top = a + (b - a) * fx;
            let bottom = c + (d - c) * fx;
            o.write(T::from_blend(top + (bottom - top) * fy));
        }
        if any_slow {
            for ((o, &[x, y]), _) in o.iter_mut().zip(m).zip(&slow).filter(|(_, &s)| s) {
                o.write(border_sample(src, sw, sh, x, y));
            }
        }
    }
}

/// Bilinear sample with zero outside the source (and for NaN positions).
#[inline]
pub(crate) fn border_sample<T: Sample>(src: &[T], sw: usize, sh: usize, x: f32, y: f32) -> T {
    if !(x > -1.0 && y > -1.0 && x < sw as f32 && y < sh as f32) {
        return T::default();
    }
    border_fringe(src, sw, sh, x, y)
}

/// [`border_sample`] for a position within one pixel of the source's edge.
#[cold]
fn border_fringe<T: Sample>(src: &[T], sw: usize, sh: usize, x: f32, y: f32) -> T {
    let (xf, yf) = (x.floor(), y.floor());
    let (fx, fy) = (x - xf, y - yf);
    let (x0, y0) = (xf as isize, yf as isize);
    let tap = |xi: isize, yi: isize| -> f32 {
        if xi >= 0 && yi >= 0 && (xi as usize) < sw && (yi as usize) < sh {
            src[yi as usize * sw + xi as usize].to_f32()
        } else {
            0.0
        }
    };
    let top = tap(x0, y0) + (tap(x0 + 1, y0) - tap(x0, y0)) * fx;
    let bottom = tap(x0, y0 + 1) + (tap(x0 + 1, y0 + 1) - tap(x0, y0 + 1)) * fx;
    T::from_f32(top + (bottom - top) * fy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PixelMapBuf;

    fn ramp(w: u32, h: u32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| Luma([(x * 10 + y * 3) as u8]))
    }

    #[test]
    fn identity_map_leaves_image_unchanged() {
        for (w, h) in [(7, 5), (400, 400)] {
            let img = ramp(w, h);
            let map = PixelMapBuf::from_fn([w, h], Some);
            assert_eq!(remap_u8(&img, map.view()), img);
        }
    }

    /// Hand-computed bilinear values, the fringe blending with the zero border, NaN → 0.
    #[test]
    fn hand_computed_samples() {
        // 2×2 image [[10, 20], [30, 40]].
        let img = GrayImage::from_raw(2, 2, vec![10, 20, 30, 40]).unwrap();
        let pts =
            [[0.5f32, 0.5], [0.25, 0.0], [-0.5, 0.0], [1.0, 1.5], [-1.0, 0.0], [f32::NAN, 0.0], [0.3, 0.6]];
        let map = PixelMapBuf::new([pts.len() as u32, 1], pts.to_vec());
        let out = remap_u8(&img, map.view());
        // (0.3, 0.6): top 10 + 10·0.3 = 13, bottom 30 + 3 = 33, 13 + 20·0.6 = 25.
        assert_eq!(out.as_raw(), &[25, 13, 5, 20, 0, 0, 25]);
        let imgf = GrayF32::from_raw(2, 2, vec![10.0, 20.0, 30.0, 40.0]).unwrap();
        let outf = remap_f32(&imgf, map.view());
        let expected = [25.0, 12.5, 5.0, 20.0, 0.0, 0.0, 25.0];
        for (a, b) in outf.as_raw().iter().zip(expected) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }

    /// The explicit SIMD kernels give exactly the scalar kernel's values on entries of every kind:
    /// interior, the fringe, the last row and column, outside, NaN, odd lengths.
    #[test]
    fn simd_and_scalar_kernels_agree_bit_for_bit() {
        let (w, h) = (37u32, 23u32);
        let img = GrayImage::from_fn(w, h, |x, y| Luma([((x * 37 + y * 101) % 256) as u8]));
        let imgf = GrayF32::from_fn(w, h, |x, y| Luma([((x * 37 + y * 101) % 256) as f32 * 0.37 - 9.0]));
        let mut pts = Vec::new();
        let mut state = 12345u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..3000 {
            pts.push([next() * (w as f32 + 4.0) - 2.0, next() * (h as f32 + 4.0) - 2.0]);
        }
        let (xm, ym) = ((w - 1) as f32, (h - 1) as f32);
        for p in [
            [xm, ym],
            [xm - 0.5, ym - 0.5],
            [xm - 1.0, ym - 1.0],
            [xm - 2.0, ym - 0.01],
            [0.0, 0.0],
            [f32::NAN, 1.0],
            [1.0, f32::NAN],
            [f32::INFINITY, 0.0],
            [-0.0, -0.0],
            [xm - 1e-6, 3.0],
        ] {
            pts.push(p);
        }
        pts.extend((0..h).flat_map(|y| (0..w).map(move |x| [x as f32 + 0.25, y as f32 + 0.75])));
        for len in [pts.len(), pts.len() - 3, 7] {
            let map = &pts[..len];
            let (sw, sh) = (w as usize, h as usize);
            let (mut got8, mut want8) = (vec![0u8; len], vec![0u8; len]);
            remap_run(img.as_raw(), sw, sh, map, as_uninit(&mut got8));
            remap_kernel(img.as_raw(), sw, sh, map, as_uninit(&mut want8));
            assert_eq!(got8, want8);
            let (mut got, mut want) = (vec![0f32; len], vec![0f32; len]);
            remap_run(imgf.as_raw(), sw, sh, map, as_uninit(&mut got));
            remap_kernel(imgf.as_raw(), sw, sh, map, as_uninit(&mut want));
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want));
            // The AVX2 kernels too (the dispatcher prefers AVX-512 where the CPU has it).
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut c = vec![0u8; len];
                // SAFETY: AVX2 is present (checked above); the source is 37×23.
                let done =
                    unsafe { crate::remap_simd::remap_u8(img.as_raw(), sw, sh, map, as_uninit(&mut c)) };
                remap_kernel(img.as_raw(), sw, sh, &map[done..], as_uninit(&mut c[done..]));
                assert_eq!(c, want8);
                let mut d = vec![0f32; len];
                // SAFETY: as above.
                let done =
                    unsafe { crate::remap_simd::remap_f32(imgf.as_raw(), sw, sh, map, as_uninit(&mut d)) };
                remap_kernel(imgf.as_raw(), sw, sh, &map[done..], as_uninit(&mut d[done..]));
                assert_eq!(bits(&d), bits(&want));
            }
        }
    }

    /// The parallel path agrees with the single-threaded kernel, and with the border sampler used
    /// everywhere (an independent evaluation of the same formula).
    #[test]
    fn parallel_fast_and_border_paths_agree() {
        let (w, h) = (600u32, 300u32);
        let img = GrayF32::from_fn(w, h, |x, y| Luma([((x * 7 + y * 13) % 251) as f32]));
        let map = PixelMapBuf::from_fn([w, h], |[x, y]| {
            Some([x * 1.013 - 3.3 + 0.7 * (y / 40.0).sin(), y * 0.991 + 2.1 * (x / 70.0).cos() - 1.0])
        });
        let mut par = vec![0f32; (w * h) as usize];
        remap_into(img.as_raw(), [w, h], map.view(), &mut par);
        let mut seq = vec![0f32; (w * h) as usize];
        remap_run(img.as_raw(), w as usize, h as usize, map.view().as_slice(), as_uninit(&mut seq));
        assert_eq!(par, seq);
        // The baseline build (used where the CPU lacks AVX2) gives the same results.
        let mut base = vec![0f32; (w * h) as usize];
        remap_kernel(img.as_raw(), w as usize, h as usize, map.view().as_slice(), as_uninit(&mut base));
        assert_eq!(base, seq);
        for (i, &[x, y]) in map.view().as_slice().iter().enumerate() {
            let b: f32 = border_sample(img.as_raw(), w as usize, h as usize, x, y);
            assert!((b - seq[i]).abs() < 1e-3, "pixel {i}: {b} vs {}", seq[i]);
        }
    }
}
