//! Explicit SIMD kernels for the interior of [`crate::remap_into`]: AVX2 (8 map entries per step)
//! and, in [`avx512`], AVX-512F (16 per step). Taps come from hardware gathers that bring each tap
//! with its right neighbour (`f32`: 64-bit gathers; `u8`: 32-bit gathers). The bilinear formula is
//! the scalar kernel's in the same operation order (`top = a + (b − a)·fx`, …, no fused
//! multiply-add), so the results are bit-identical to it. Entries whose taps are not all inside the
//! source (and NaN entries) are redone one by one with the scalar border sampler.

use crate::remap::border_sample;
use std::arch::x86_64::*;
use std::mem::MaybeUninit;

/// Map entries per step.
const LANES: usize = 8;

/// What a step needs for 8 entries: the fast-lane mask (all bits set where the four taps are
/// inside), the top-left tap index (0 for the other lanes) and the two weights.
struct Step {
    fast: __m256,
    idx: __m256i,
    fx: __m256,
    fy: __m256,
}

/// Deinterleave 8 `[x, y]` entries at `p` and compute their taps; `xmax = W − 1`, `ymax = H − 1`.
#[inline(always)]
unsafe fn step(p: *const f32, xmax: __m256, ymax: __m256, sw: __m256i) -> Step {
    let lo = _mm256_loadu_ps(p); // x0 y0 x1 y1 | x2 y2 x3 y3
    let hi = _mm256_loadu_ps(p.add(LANES)); // x4 y4 x5 y5 | x6 y6 x7 y7
    let x = deinterleave::<0b10_00_10_00>(lo, hi);
    let y = deinterleave::<0b11_01_11_01>(lo, hi);
    let zero = _mm256_setzero_ps();
    // ordered comparisons: NaN is never fast
    let fast = _mm256_and_ps(
        _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(x, zero), _mm256_cmp_ps::<_CMP_GE_OQ>(y, zero)),
        _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(x, xmax), _mm256_cmp_ps::<_CMP_LT_OQ>(y, ymax)),
    );
    let (xs, ys) = (_mm256_and_ps(fast, x), _mm256_and_ps(fast, y));
    let (x0, y0) = (_mm256_cvttps_epi32(xs), _mm256_cvttps_epi32(ys));
    Step {
        fast,
        idx: _mm256_add_epi32(_mm256_mullo_epi32(y0, sw), x0),
        fx: _mm256_sub_ps(xs, _mm256_cvtepi32_ps(x0)),
        fy: _mm256_sub_ps(ys, _mm256_cvtepi32_ps(y0)),
    }
}

/// `top + (bottom − top)·fy` with `top = a + (b − a)·fx`, `bottom = c + (d − c)·fx`.
#[inline(always)]
unsafe fn blend(a: __m256, b: __m256, c: __m256, d: __m256, fx: __m256, fy: __m256) -> __m256 {
    let top = _mm256_add_ps(a, _mm256_mul_ps(_mm256_sub_ps(b, a), fx));
    let bottom = _mm256_add_ps(c, _mm256_mul_ps(_mm256_sub_ps(d, c), fx));
    _mm256_add_ps(top, _mm256_mul_ps(_mm256_sub_ps(bottom, top), fy))
}

/// `(base[idx[j]], base[idx[j] + 1])` for the 8 lanes, as two vectors: four 64-bit gathers bring
/// each tap with its right neighbour (half the loads of gathering both separately).
#[inline(always)]
unsafe fn gather_pairs(base: *const f32, idx: __m256i) -> (__m256, __m256) {
    let base = base as *const i64;
    // a0 b0 a1 b1 | a2 b2 a3 b3  and  a4 b4 a5 b5 | a6 b6 a7 b7
    let lo = _mm256_castsi256_ps(_mm256_i32gather_epi64::<4>(base, _mm256_castsi256_si128(idx)));
    let hi = _mm256_castsi256_ps(_mm256_i32gather_epi64::<4>(base, _mm256_extracti128_si256::<1>(idx)));
    (deinterleave::<0b10_00_10_00>(lo, hi), deinterleave::<0b11_01_11_01>(lo, hi))
}

/// The even (`SEL = 0b10_00_10_00`) or odd (`0b11_01_11_01`) floats of `lo ++ hi`, in order.
#[inline(always)]
unsafe fn deinterleave<const SEL: i32>(lo: __m256, hi: __m256) -> __m256 {
    // x0 x1 x4 x5 | x2 x3 x6 x7 → x0 … x7 (64-bit lanes 0 2 1 3)
    let v = _mm256_shuffle_ps::<SEL>(lo, hi);
    _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(v)))
}

/// Redo the lanes of `mask` (bit j = entry j is not fast) with the border sampler.
#[cold]
fn redo_slow<T: crate::Sample, const N: usize>(
    src: &[T],
    sw: usize,
    sh: usize,
    m: &[[f32; 2]],
    o: &mut [MaybeUninit<T>],
    mask: i32,
) {
    for j in 0..N {
        if mask & (1 << j) != 0 {
            let [x, y] = m[j];
            o[j].write(border_sample(src, sw, sh, x, y));
        }
    }
}

/// Remap the first `8·⌊n/8⌋` entries of `map` into `out` (`f32` source `sw × sh`, both ≥ 2);
/// returns how many entries were done.
///
/// # Safety
/// The CPU must support AVX2; `src.len() = sw·sh < 2³¹`.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn remap_f32(
    src: &[f32],
    sw: usize,
    sh: usize,
    map: &[[f32; 2]],
    out: &mut [MaybeUninit<f32>],
) -> usize {
    debug_assert!(sw >= 2 && sh >= 2 && src.len() == sw * sh && src.len() < i32::MAX as usize);
    let n = map.len().min(out.len()) / LANES * LANES;
    let (xmax, ymax) = (_mm256_set1_ps((sw - 1) as f32), _mm256_set1_ps((sh - 1) as f32));
    let swv = _mm256_set1_epi32(sw as i32);
    let base = src.as_ptr();
    for i in (0..n).step_by(LANES) {
        let s = step(map.as_ptr().add(i) as *const f32, xmax, ymax, swv);
        // SAFETY: fast lanes have x0 + 1 < W and y0 + 1 < H, the others tap 0 (W, H ≥ 2): every
        // index + offset is below W·H.
        let (a, b) = gather_pairs(base, s.idx);
        let (c, d) = gather_pairs(base.add(sw), s.idx);
        _mm256_storeu_ps((out.as_mut_ptr() as *mut f32).add(i), blend(a, b, c, d, s.fx, s.fy));
        let slow = !_mm256_movemask_ps(s.fast) & 0xff;
        if slow != 0 {
            redo_slow::<_, LANES>(src, sw, sh, &map[i..i + LANES], &mut out[i..i + LANES], slow);
        }
    }
    n
}

/// [`remap_f32`] for `u8` (rounding `floor(v + 0.5)`). A gather reads 4 bytes from the tap on, so
/// a lane is fast only when that stays inside the source (`idx + W + 3 < W·H`; the last two
/// pixels' entries go to the scalar sampler). Returns 0 for sources too small for that.
///
/// # Safety
/// The CPU must support AVX2; `src.len() = sw·sh < 2³¹`.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn remap_u8(
    src: &[u8],
    sw: usize,
    sh: usize,
    map: &[[f32; 2]],
    out: &mut [MaybeUninit<u8>],
) -> usize {
    debug_assert!(sw >= 2 && sh >= 2 && src.len() == sw * sh && src.len() < i32::MAX as usize);
    if src.len() < sw + 8 {
        return 0;
    }
    let n = map.len().min(out.len()) / LANES * LANES;
    let (xmax, ymax) = (_mm256_set1_ps((sw - 1) as f32), _mm256_set1_ps((sh - 1) as f32));
    let swv = _mm256_set1_epi32(sw as i32);
    // idx < len − W − 3  ⇔  the 4-byte reads at idx and idx + W stay inside
    let limit = _mm256_set1_epi32((src.len() - sw - 3) as i32);
    let byte = _mm256_set1_epi32(0xff);
    let half = _mm256_set1_ps(0.5);
    // dword 0 of each 128-bit lane (bytes r0..r3 and r4..r7 after packing) to dwords 0 and 1
    let gather_lo = _mm256_setr_epi32(0, 4, 0, 0, 0, 0, 0, 0);
    let base = src.as_ptr() as *const i32;
    let below = src.as_ptr().add(sw) as *const i32;
    for i in (0..n).step_by(LANES) {
        let mut s = step(map.as_ptr().add(i) as *const f32, xmax, ymax, swv);
        let inside = _mm256_castsi256_ps(_mm256_cmpgt_epi32(limit, s.idx));
        s.fast = _mm256_and_ps(s.fast, inside);
        let idx = _mm256_and_si256(s.idx, _mm256_castps_si256(s.fast));
        // SAFETY: fast lanes read [idx, idx + 4) and [idx + W, idx + W + 4) below W·H (limit);
        // the others read the same at index 0, inside since W·H ≥ W + 8.
        let top = _mm256_i32gather_epi32::<1>(base, idx);
        let bottom = _mm256_i32gather_epi32::<1>(below, idx);
        let lo_byte = |v: __m256i| _mm256_cvtepi32_ps(_mm256_and_si256(v, byte));
        let hi_byte = |v: __m256i| _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32::<8>(v), byte));
        let v = blend(lo_byte(top), hi_byte(top), lo_byte(bottom), hi_byte(bottom), s.fx, s.fy);
        // A convex blend of values in [0, 255]: 0.5 ≤ v + 0.5 < 256, truncation = floor.
        let r = _mm256_cvttps_epi32(_mm256_add_ps(v, half));
        let w16 = _mm256_packus_epi32(r, r);
        let w8 = _mm256_packus_epi16(w16, w16);
        let packed = _mm256_permutevar8x32_epi32(w8, gather_lo);
        _mm_storel_epi64(out.as_mut_ptr().add(i) as *mut __m128i, _mm256_castsi256_si128(packed));
        let slow = !_mm256_movemask_ps(s.fast) & 0xff;
        if slow != 0 {
            redo_slow::<_, LANES>(src, sw, sh, &map[i..i + LANES], &mut out[i..i + LANES], slow);
        }
    }
    n
}

/// The AVX-512 kernels: 16 entries per step, the same operations (so the same results as the
/// AVX2 and scalar kernels).
pub(crate) mod avx512 {
    use super::redo_slow;
    use std::arch::x86_64::*;
    use std::mem::MaybeUninit;

    const LANES: usize = 16;

    struct Step {
        fast: __mmask16,
        idx: __m512i,
        fx: __m512,
        fy: __m512,
    }

    /// Even (`x`) and odd (`y`) floats of 16 interleaved pairs.
    #[inline(always)]
    unsafe fn deinterleave(lo: __m512, hi: __m512) -> (__m512, __m512) {
        let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
        let odd = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
        (_mm512_permutex2var_ps(lo, even, hi), _mm512_permutex2var_ps(lo, odd, hi))
    }

    #[inline(always)]
    unsafe fn step(p: *const f32, xmax: __m512, ymax: __m512, sw: __m512i) -> Step {
        let (x, y) = deinterleave(_mm512_loadu_ps(p), _mm512_loadu_ps(p.add(LANES)));
        let zero = _mm512_setzero_ps();
        let fast = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(x, zero)
            & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(y, zero)
            & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x, xmax)
            & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(y, ymax);
        let (xs, ys) = (_mm512_maskz_mov_ps(fast, x), _mm512_maskz_mov_ps(fast, y));
        let (x0, y0) = (_mm512_cvttps_epi32(xs), _mm512_cvttps_epi32(ys));
        Step {
            fast,
            idx: _mm512_add_epi32(_mm512_mullo_epi32(y0, sw), x0),
            fx: _mm512_sub_ps(xs, _mm512_cvtepi32_ps(x0)),
            fy: _mm512_sub_ps(ys, _mm512_cvtepi32_ps(y0)),
        }
    }

    #[inline(always)]
    unsafe fn blend(a: __m512, b: __m512, c: __m512, d: __m512, fx: __m512, fy: __m512) -> __m512 {
        let top = _mm512_add_ps(a, _mm512_mul_ps(_mm512_sub_ps(b, a), fx));
        let bottom = _mm512_add_ps(c, _mm512_mul_ps(_mm512_sub_ps(d, c), fx));
        _mm512_add_ps(top, _mm512_mul_ps(_mm512_sub_ps(bottom, top), fy))
    }

    /// Each tap with its right neighbour: two 64-bit gathers of 8 lanes.
    #[inline(always)]
    unsafe fn gather_pairs(base: *const f32, idx: __m512i) -> (__m512, __m512) {
        let lo = _mm512_i32gather_epi64::<4>(_mm512_castsi512_si256(idx), base as *const i64);
        let hi = _mm512_i32gather_epi64::<4>(_mm512_extracti64x4_epi64::<1>(idx), base as *const i64);
        deinterleave(_mm512_castsi512_ps(lo), _mm512_castsi512_ps(hi))
    }

    /// As [`super::remap_f32`], 16 entries per step.
    ///
    /// # Safety
    /// The CPU must support AVX-512F; `src.len() = sw·sh < 2³¹`, `sw, sh ≥ 2`.
    #[target_feature(enable = "avx512f")]
    pub(crate) unsafe fn remap_f32(
        src: &[f32],
        sw: usize,
        sh: usize,
        map: &[[f32; 2]],
        out: &mut [MaybeUninit<f32>],
    ) -> usize {
        let n = map.len().min(out.len()) / LANES * LANES;
        let (xmax, ymax) = (_mm512_set1_ps((sw - 1) as f32), _mm512_set1_ps((sh - 1) as f32));
        let swv = _mm512_set1_epi32(sw as i32);
        let base = src.as_ptr();
        for i in (0..n).step_by(LANES) {
            let s = step(map.as_ptr().add(i) as *const f32, xmax, ymax, swv);
            // SAFETY: as in the AVX2 kernel: fast lanes read inside, the others read index 0.
            let (a, b) = gather_pairs(base, s.idx);
            let (c, d) = gather_pairs(base.add(sw), s.idx);
            _mm512_storeu_ps((out.as_mut_ptr() as *mut f32).add(i), blend(a, b, c, d, s.fx, s.fy));
            let slow = !(s.fast as i32) & 0xffff;
            if slow != 0 {
                redo_slow::<_, LANES>(src, sw, sh, &map[i..i + LANES], &mut out[i..i + LANES], slow);
            }
        }
        n
    }

    /// As [`super::remap_u8`], 16 entries per step.
    ///
    /// # Safety
    /// The CPU must support AVX-512F; `src.len() = sw·sh < 2³¹`, `sw, sh ≥ 2`.
    #[target_feature(enable = "avx512f")]
    pub(crate) unsafe fn remap_u8(
        src: &[u8],
        sw: usize,
        sh: usize,
        map: &[[f32; 2]],
        out: &mut [MaybeUninit<u8>],
    ) -> usize {
        if src.len() < sw + 8 {
            return 0;
        }
        let n = map.len().min(out.len()) / LANES * LANES;
        let (xmax, ymax) = (_mm512_set1_ps((sw - 1) as f32), _mm512_set1_ps((sh - 1) as f32));
        let swv = _mm512_set1_epi32(sw as i32);
        let limit = _mm512_set1_epi32((src.len() - sw - 3) as i32);
        let byte = _mm512_set1_epi32(0xff);
        let half = _mm512_set1_ps(0.5);
        let base = src.as_ptr() as *const i32;
        let below = src.as_ptr().add(sw) as *const i32;
        for i in (0..n).step_by(LANES) {
            let mut s = step(map.as_ptr().add(i) as *const f32, xmax, ymax, swv);
            s.fast &= _mm512_cmplt_epi32_mask(s.idx, limit);
            let idx = _mm512_maskz_mov_epi32(s.fast, s.idx);
            // SAFETY: as in the AVX2 kernel (4-byte reads stay below W·H).
            let top = _mm512_i32gather_epi32::<1>(idx, base);
            let bottom = _mm512_i32gather_epi32::<1>(idx, below);
            let lo_byte = |v: __m512i| _mm512_cvtepi32_ps(_mm512_and_si512(v, byte));
            let hi_byte = |v: __m512i| _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srli_epi32::<8>(v), byte));
            let v = blend(lo_byte(top), hi_byte(top), lo_byte(bottom), hi_byte(bottom), s.fx, s.fy);
            let r = _mm512_cvttps_epi32(_mm512_add_ps(v, half));
            _mm_storeu_si128(out.as_mut_ptr().add(i) as *mut __m128i, _mm512_cvtepi32_epi8(r));
            let slow = !(s.fast as i32) & 0xffff;
            if slow != 0 {
                redo_slow::<_, LANES>(src, sw, sh, &map[i..i + LANES], &mut out[i..i + LANES], slow);
            }
        }
        n
    }
}
