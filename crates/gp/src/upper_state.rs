//! The one audited `unsafe` of the workspace: clearing the upper halves of the vector registers
//! after faer's kernels.
//!
//! faer's matrix products on x86-64 run hand-written AVX-512 kernels (`private-gemm-x86`, inline
//! assembly) that return with the upper bits of the vector registers dirty: they do not execute
//! `vzeroupper`, and the compiler inserts none after inline assembly. Until one runs, every
//! legacy-SSE instruction on that thread pays a false dependency on the dirty upper state — the
//! scalar code around faer, and above all glibc's `exp` (SSE2-encoded), ran 36× slower
//! (141 ns against 3.9 ns a call, measured with perf on this project's machine; issue 15). So
//! every faer call in this crate is followed by [`clear_upper_state`], which executes
//! `vzeroupper` (about one cycle) when the CPU has AVX. It changes no value: `vzeroupper` zeroes
//! only the bits above 128 of `ymm0–15`, which code compiled without AVX never reads.
//!
//! Every faer call of the crate runs with `Par::Seq` on the calling thread (the Cholesky
//! factorisation too, `single::cholesky_seq`), so the thread that dirtied the registers is the
//! thread that clears them; faer's own rayon workers are never used.

/// Executes `vzeroupper` when the CPU supports AVX (a no-op elsewhere).
#[inline]
pub(crate) fn clear_upper_state() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        #[allow(unsafe_code, reason = "calling an AVX function after detecting AVX at run time")]
        // SAFETY: `zero_upper` needs only AVX, detected just above.
        unsafe {
            zero_upper();
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn zero_upper() {
    std::arch::x86_64::_mm256_zeroupper();
}

#[cfg(test)]
mod tests {
    #[test]
    fn clearing_changes_no_value() {
        let a = [1.5f64, -2.25, 3.0e-300, f64::MAX];
        super::clear_upper_state();
        let b = a.map(|x| (x * 2.0).exp().ln_1p());
        super::clear_upper_state();
        assert_eq!(a.map(|x| (x * 2.0).exp().ln_1p()).map(f64::to_bits), b.map(f64::to_bits));
    }
}
