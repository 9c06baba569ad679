//! The one processor intrinsic of the contact stage outside its SIMD kernels (avx2.rs,
//! avx512.rs): a cache prefetch hint for the cell list's gather.

/// Hints the processor to load `r`'s cache line: the gather reads by vertex index, in an
/// order the hardware cannot predict (8 % off a `hex_10000` step at 1 thread, 4 % at 2).
#[inline(always)]
pub fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint; the address is that of a live reference.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((r as *const T).cast())
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}
