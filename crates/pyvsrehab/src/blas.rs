//! The wheel's BLAS/LAPACK: the eight routines Clarabel's PSD cones call, forwarded to the
//! `scipy-openblas32` build of OpenBLAS (the one SciPy ships: glibc 2.27, no libgfortran, its
//! symbols prefixed `scipy_`). Built only with the `scipy-openblas` feature, which the wheel build
//! (`build_backend/pyvsrehab_build.py`) turns on after pointing `openblas-src`'s pkg-config probe at
//! that library; a plain `cargo build` links the system OpenBLAS instead and compiles none of this.
//!
//! The signatures are those of `blas-sys` 0.7 / `lapack-sys` 0.14 (what Clarabel declares and
//! calls), so each forwarder passes exactly the arguments the caller gave.
//!
//! Thread policy: the matrices are 3 × 3 cones; a BLAS thread pool only costs. [`single_thread`]
//! sets this library's pool to one thread at import (threadpoolctl lists it as
//! `libscipy_openblas`, `num_threads` 1); numpy's own OpenBLAS is a different library and keeps
//! its setting.

#![allow(unsafe_code, clippy::too_many_arguments, missing_docs)]

use std::os::raw::{c_char, c_int};

macro_rules! forward {
    ($($name:ident => $target:ident ( $($arg:ident : $ty:ty),* $(,)? );)*) => {
        extern "C" {
            $(fn $target($($arg: $ty),*);)*
            fn scipy_openblas_set_num_threads(n: c_int);
        }
        $(
            /// Forwards to the same routine of `libscipy_openblas`.
            ///
            /// # Safety
            /// The BLAS/LAPACK contract of the routine (valid pointers and leading dimensions).
            #[no_mangle]
            pub unsafe extern "C" fn $name($($arg: $ty),*) {
                // SAFETY: same arguments, same ABI, same routine (prefixed build).
                unsafe { $target($($arg),*) }
            }
        )*
    };
}

forward! {
    dgemm_ => scipy_dgemm_(transa: *const c_char, transb: *const c_char, m: *const c_int,
        n: *const c_int, k: *const c_int, alpha: *const f64, a: *const f64, lda: *const c_int,
        b: *const f64, ldb: *const c_int, beta: *const f64, c: *mut f64, ldc: *const c_int);
    dsyrk_ => scipy_dsyrk_(uplo: *const c_char, trans: *const c_char, n: *const c_int,
        k: *const c_int, alpha: *const f64, a: *const f64, lda: *const c_int, beta: *const f64,
        c: *mut f64, ldc: *const c_int);
    dsyr2k_ => scipy_dsyr2k_(uplo: *const c_char, trans: *const c_char, n: *const c_int,
        k: *const c_int, alpha: *const f64, a: *const f64, lda: *const c_int, b: *const f64,
        ldb: *const c_int, beta: *const f64, c: *mut f64, ldc: *const c_int);
    dgesdd_ => scipy_dgesdd_(jobz: *const c_char, m: *const c_int, n: *const c_int, a: *mut f64,
        lda: *const c_int, s: *mut f64, u: *mut f64, ldu: *const c_int, vt: *mut f64,
        ldvt: *const c_int, work: *mut f64, lwork: *const c_int, iwork: *mut c_int,
        info: *mut c_int);
    dgesvd_ => scipy_dgesvd_(jobu: *const c_char, jobvt: *const c_char, m: *const c_int,
        n: *const c_int, a: *mut f64, lda: *const c_int, s: *mut f64, u: *mut f64,
        ldu: *const c_int, vt: *mut f64, ldvt: *const c_int, work: *mut f64, lwork: *const c_int,
        info: *mut c_int);
    dpotrf_ => scipy_dpotrf_(uplo: *const c_char, n: *const c_int, a: *mut f64, lda: *const c_int,
        info: *mut c_int);
    dpotrs_ => scipy_dpotrs_(uplo: *const c_char, n: *const c_int, nrhs: *const c_int,
        a: *const f64, lda: *const c_int, b: *mut f64, ldb: *const c_int, info: *mut c_int);
    dsyevr_ => scipy_dsyevr_(jobz: *const c_char, range: *const c_char, uplo: *const c_char,
        n: *const c_int, a: *mut f64, lda: *const c_int, vl: *const f64, vu: *const f64,
        il: *const c_int, iu: *const c_int, abstol: *const f64, m: *mut c_int, w: *mut f64,
        z: *mut f64, ldz: *const c_int, isuppz: *mut c_int, work: *mut f64, lwork: *const c_int,
        iwork: *mut c_int, liwork: *const c_int, info: *mut c_int);
}

/// One BLAS thread for this library (see the module docs).
pub fn single_thread() {
    // SAFETY: a plain setter of the library's thread count, callable at any time.
    unsafe { scipy_openblas_set_num_threads(1) }
}
