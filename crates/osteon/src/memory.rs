//! Hints to the memory system, for the kernels that wait on memory rather than on
//! arithmetic: 2 MB pages under large buffers, cache lines asked for ahead of use.
//! Only hints: where they are not followed, nothing but the time changes.

/// Asks Linux for 2 MB pages under a large buffer not yet touched (a fresh zeroed
/// allocation, whose pages the first write brings in): a buffer of 80 MB takes
/// 20,000 page faults in 4 kB pages and 40 in 2 MB ones, and one read at random in
/// tens of megabytes misses the address cache (TLB) of 4 kB pages nearly every time.
pub fn huge_pages<T>(buf: &mut [T]) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let (start, len) = (buf.as_mut_ptr() as usize, std::mem::size_of_val(buf));
        let first = start.next_multiple_of(HUGE);
        let end = (start + len) / HUGE * HUGE;
        if end > first {
            // SAFETY: the range lies inside `buf`; MADV_HUGEPAGE changes no contents.
            unsafe {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = buf;
}

/// Every cache line of `values` asked for, into all levels of the cache, so that
/// the reads of several buffers overlap instead of each waiting its turn.
#[inline(always)]
pub fn prefetch<T>(values: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let bytes = std::mem::size_of_val(values);
        let p = values.as_ptr().cast::<i8>();
        for at in (0..bytes).step_by(64) {
            // SAFETY: a hint with an address inside the slice; it never faults.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(at)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = values;
}
