//! glibc's allocator, tuned once per process for libtorch's CPU tensors. By default glibc serves
//! large blocks with fresh `mmap`s and returns freed memory at the top of the heap to the kernel, so
//! every forward pass page-faults its activations in again: measured here, adaptation with one
//! thread spent 47 % of its CPU time in the kernel (4.65 s system vs 5.29 s user for 6 images × 20
//! warps), 8 % after this tuning (0.53 s system vs 6.07 s user); wall time 16.0 → 10.7 s with other
//! jobs on the machine; labels byte-identical. Freed
//! memory now stays with the process (its resident size stays at its peak), which is what a
//! process running networks wants.
//!
//! Blocks of [`MMAP_THRESHOLD`] and more (an activation of a full camera frame: 64 channels of a
//! 1280×966 frame in fp32 are 317 MB) still get `mmap`s of their own and go back to the kernel when
//! freed. Kept in the heap, a freed block of that size was not always reused: `fsp detect` on one
//! 1600×1532 frame peaked at 1.7, 2.3 or 2.9 GB from run to run (one or two 629 MB activations
//! more), against 1.7 GB every run with them mapped; their page faults cost little beside the
//! convolution that fills them. Adaptation's and training's blocks (10 warps × 64 channels of
//! 256² in fp32: 168 MB) stay below it.

use std::sync::Once;

/// Blocks below this size come from the heap rather than a fresh `mmap` (256 MiB).
pub const MMAP_THRESHOLD: i32 = 256 << 20;
/// Free memory at the top of the heap is returned to the kernel only beyond this.
pub const TRIM_THRESHOLD: i32 = 1 << 30;
/// Extra memory asked of the kernel each time the heap grows.
pub const TOP_PAD: i32 = 256 << 20;

static TUNE: Once = Once::new();

/// Apply the tuning (once; later calls do nothing). Environment variables `MALLOC_*_` the user set
/// win: the tuning is skipped when any is present. A no-op off glibc.
pub fn keep_freed_memory() {
    TUNE.call_once(|| {
        let user_set = std::env::vars_os().any(|(k, _)| k.to_string_lossy().starts_with("MALLOC_"));
        if !user_set {
            tune();
        }
    });
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn tune() {
    // SAFETY: mallopt only sets allocator parameters; it is thread-safe and takes plain integers.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
        libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD);
        libc::mallopt(libc::M_TOP_PAD, TOP_PAD);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn tune() {}

#[cfg(test)]
mod tests {
    #[test]
    fn tuning_is_idempotent_and_memory_still_works() {
        super::keep_freed_memory();
        super::keep_freed_memory();
        let big = vec![1u8; 64 << 20];
        assert_eq!(big.iter().map(|&b| b as usize).sum::<usize>(), 64 << 20);
    }
}
