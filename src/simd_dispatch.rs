//! Loops over time compiled for wider vectors when the CPU has them. The batch
//! forms (the tape's rows, the guard circuit's rows) are straight loops over n
//! values that the compiler vectorises; built for the baseline x86-64 target they
//! use two lanes, and AVX2 gives four. Each such loop nest lives in an
//! `#[inline(always)]` function with two callers: a copy compiled with
//! `#[target_feature(enable = "avx2")]`, chosen when `has_avx2` says the CPU has
//! it, and the plain one. The same operations in the same order run either way,
//! so the numbers are the same. Other architectures run the plain copy only.

/// Whether the AVX2 copies may run (the check is cached by the standard library).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}
