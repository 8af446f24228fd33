//! What the processor offers, checked once: the kernels built for the AVX2 generation
//! of x86 (AVX2, FMA, BMI1, BMI2, POPCNT, F16C: every such processor since 2013 has
//! all six) run only where all exist, and a portable path runs everywhere else; the few
//! built for AVX-512 (F, with the AVX2 set) only where it is there too.

#[cfg(target_arch = "x86_64")]
static HAVE_AVX2: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(2);

/// Whether this processor has AVX2, FMA, BMI1, BMI2, POPCNT and F16C.
#[inline]
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::sync::atomic::Ordering;
        match HAVE_AVX2.load(Ordering::Relaxed) {
            2 => {
                let yes = is_x86_feature_detected!("fma")
                    && is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("bmi1")
                    && is_x86_feature_detected!("bmi2")
                    && is_x86_feature_detected!("popcnt")
                    && is_x86_feature_detected!("f16c");
                HAVE_AVX2.store(yes as u8, Ordering::Relaxed);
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

#[cfg(target_arch = "x86_64")]
static HAVE_AVX512: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(2);

/// Whether this processor has AVX-512 F besides everything [`has_avx2`] asks for; the
/// environment variable `OSTEON_NO_AVX512` (any value) says no, to time or test the
/// AVX2 kernels on such a processor.
#[inline]
pub fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::sync::atomic::Ordering;
        match HAVE_AVX512.load(Ordering::Relaxed) {
            2 => {
                let yes = has_avx2()
                    && is_x86_feature_detected!("avx512f")
                    && std::env::var_os("OSTEON_NO_AVX512").is_none();
                HAVE_AVX512.store(yes as u8, Ordering::Relaxed);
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
