//! glibc's allocator, tuned once per process for libtorch's CPU tensors. By default glibc serves
//! large blocks with fresh `mmap`s and returns freed memory at the top of the heap to the kernel, so
//! every forward pass page-faults its activations in again: measured here, adaptation with one
//! thread spent 47 % of its CPU time in the kernel (4.65 s system vs 5.29 s user for 6 images × 20
//! warps), 8 % after this tuning (0.53 s system vs 6.07 s user); wall time 16.0 → 10.7 s with other
//! jobs on the machine; labels byte-identical. Freed
//! memory now stays with the process (its resident size stays at its peak), which is what a
//! process running networks wants.

use std::sync::Once;

/// Blocks up to this size come from the heap rather than a fresh `mmap`.
pub const MMAP_THRESHOLD: i32 = 1 << 30;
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
