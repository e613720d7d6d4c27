//! The one audited `unsafe` of the workspace: clearing the upper halves of the vector registers
//! after faer's kernels.
//!
//! faer's matrix products on x86-64 run hand-written AVX-512 kernels (`private-gemm-x86`, inline
//! assembly) that return with the upper bits of the vector registers dirty: they do not execute
//! `vzeroupper`, and the compiler inserts none after inline assembly. Until one runs, every
//! legacy-SSE instruction on that thread pays a false dependency on the dirty upper state — the
//! scalar code around faer, and above all glibc's `exp` (SSE2-encoded), ran 36× slower
//! (measured with perf; docs/notes.md). So
//! the crate calls faer only through the wrappers below, each of which runs the call with
//! `Par::Seq` and then [`clear_upper_state`], which executes `vzeroupper` (about one cycle) when
//! the CPU has AVX; `clippy.toml` disallows calling the wrapped faer functions anywhere else. It changes no value: `vzeroupper` zeroes
//! only the bits above 128 of `ymm0–15`, which code compiled without AVX never reads.
//!
//! Every faer call of the crate runs with `Par::Seq` on the calling thread (the Cholesky
//! factorisation too, [`cholesky`]), so the thread that dirtied the registers is the
//! thread that clears them; faer's own rayon workers are never used.

#![allow(clippy::disallowed_methods, reason = "the one place that calls faer's kernels, and clears after them")]

use faer::diag::DiagMut;
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::cholesky::llt::update::rank_r_update_clobber;
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// `rhs ← L⁻¹ rhs` for lower-triangular `l`.
pub(crate) fn solve_lower(l: MatRef<'_, f64>, rhs: MatMut<'_, f64>) {
    solve_lower_triangular_in_place(l, rhs, Par::Seq);
    clear_upper_state();
}

/// `rhs ← U⁻¹ rhs` for upper-triangular `u`.
pub(crate) fn solve_upper(u: MatRef<'_, f64>, rhs: MatMut<'_, f64>) {
    solve_upper_triangular_in_place(u, rhs, Par::Seq);
    clear_upper_state();
}

/// `dst ← alpha · lhs · rhs` (`Accum::Replace`) or `dst ← dst + alpha · lhs · rhs` (`Accum::Add`).
pub(crate) fn mat_mul(dst: MatMut<'_, f64>, accum: Accum, lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, alpha: f64) {
    matmul(dst, accum, lhs, rhs, alpha, Par::Seq);
    clear_upper_state();
}

/// The lower Cholesky factor of the lower triangle of `a` (strict upper triangle zero), or
/// `None` if a pivot is not positive. On the calling thread: faer's `Mat::llt` takes the global
/// parallelism, whose rayon workers would be left with dirty vector registers.
pub(crate) fn cholesky(a: &Mat<f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    let mut l = Mat::from_fn(n, n, |i, j| if i >= j { a[(i, j)] } else { 0.0 });
    let mut mem = faer::dyn_stack::MemBuffer::new(cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default()));
    let stack = faer::dyn_stack::MemStack::new(&mut mem);
    let ok = cholesky_in_place(l.as_mut(), Default::default(), Par::Seq, stack, Default::default()).is_ok();
    clear_upper_state();
    if !ok {
        return None;
    }
    for j in 1..n {
        for i in 0..j {
            l[(i, j)] = 0.0;
        }
    }
    Some(l)
}

/// Updates the lower Cholesky factor `factor` of `A` in place to that of `A + W·diag(alpha)·Wᵀ`
/// (clobbering `w`); `false` if the result is not positive definite.
pub(crate) fn rank_update(factor: MatMut<'_, f64>, w: MatMut<'_, f64>, alpha: DiagMut<'_, f64>) -> bool {
    let ok = rank_r_update_clobber(factor, w, alpha).is_ok();
    clear_upper_state();
    ok
}

/// Executes `vzeroupper` when the CPU supports AVX (a no-op elsewhere).
#[inline]
fn clear_upper_state() {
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
