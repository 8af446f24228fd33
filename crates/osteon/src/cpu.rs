//! What the processor offers, checked once: the kernels built for the AVX2 generation
//! of x86 (AVX2, FMA, BMI1, BMI2, POPCNT: every such processor since 2013 has all
//! five) run only where all exist, and a portable path runs everywhere else.

#[cfg(target_arch = "x86_64")]
static HAVE_AVX2: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(2);

/// Whether this processor has AVX2, FMA, BMI1, BMI2 and POPCNT.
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
                    && is_x86_feature_detected!("popcnt");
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
