//! What the processor offers, checked once: the kernels built for AVX2 and FMA run
//! only where both exist, and a portable path runs everywhere else.

#[cfg(target_arch = "x86_64")]
static HAVE_AVX2_FMA: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(2);

/// Whether this processor has AVX2 and FMA.
#[inline]
pub fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::sync::atomic::Ordering;
        match HAVE_AVX2_FMA.load(Ordering::Relaxed) {
            2 => {
                let yes = is_x86_feature_detected!("fma") && is_x86_feature_detected!("avx2");
                HAVE_AVX2_FMA.store(yes as u8, Ordering::Relaxed);
                yes
            }
            v => v == 1,
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
