//! A hint to the processor to bring a value's cache line in ahead of its use, for the passes that visit scattered
//! nodes (lakes' settle events): issued a group ahead, the misses overlap the work on the group before.

/// Asks for the cache line holding `value` to be brought into every cache level. It changes nothing a program can
/// observe but its timing; elsewhere than x86-64 it does nothing.
#[inline(always)]
pub fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `prefetch` never faults and reads nothing the program sees: it has no memory-safety precondition.
    // Its one requirement, SSE, is part of the x86-64 baseline every build of this crate targets.
    #[allow(unsafe_code)]
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((value as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}
