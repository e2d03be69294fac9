//! The floating-point element type of the networks: `f32` for training speed, `f64` for gradient checks.
//!
//! The matrix products go through `matrixmultiply` (sgemm/dgemm with run-time AVX2/FMA/AVX-512
//! dispatch).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A network element type. Only `f32` and `f64` implement it.
pub trait Float:
    Copy
    + Send
    + Sync
    + Default
    + Debug
    + PartialOrd
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// The safetensors dtype of this type.
    const DTYPE: safetensors::Dtype;
    /// Conversion from f64 (rounding for f32).
    fn from_f64(x: f64) -> Self;
    /// Conversion to f64 (exact).
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// tanh; `f32` uses a rational approximation (max error about 1e-7), `f64` the exact one.
    fn tanh_fast(self) -> Self;
    /// Little-endian bytes appended to `out`.
    fn put_le(self, out: &mut Vec<u8>);
    /// Its gemm kernel (matrixmultiply's `sgemm` or `dgemm`).
    const GEMM: Gemm<Self>;
}

/// A BLAS gemm kernel: `(m, k, n, alpha, a, rsa, csa, b, rsb, csb, beta, c, rsc, csc)` sets
/// `C = alpha A B + beta C` for an `m x k` A, a `k x n` B and an `m x n` C, each given by a
/// pointer and its row and column strides.
///
/// # Safety
/// The pointers and strides must describe valid `m x k`, `k x n` and `m x n` matrices.
pub type Gemm<F> =
    unsafe fn(usize, usize, usize, F, *const F, isize, isize, *const F, isize, isize, F, *mut F, isize, isize);

/// tanh for f32 by the 13/6 rational approximation used by Eigen (`generic_fast_tanh_float`):
/// branch-free, so loops over it vectorise. The coefficients are Eigen's, digit for digit.
#[inline(always)]
#[allow(clippy::excessive_precision)]
pub fn tanh_f32(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = -2.760_768_5e-16_f32;
    p = p * x2 + 2.000_187_9e-13;
    p = p * x2 - 8.604_672e-11;
    p = p * x2 + 5.122_297e-8;
    p = p * x2 + 1.485_722_4e-5;
    p = p * x2 + 6.372_619_3e-4;
    p = p * x2 + 4.893_524_6e-3;
    p *= x;
    let mut q = 1.198_258_4e-6_f32;
    q = q * x2 + 1.185_347e-4;
    q = q * x2 + 2.268_434_6e-3;
    q = q * x2 + 4.893_525e-3;
    p / q
}

/// The two implementations, alike but for the dtype, the tanh and the gemm kernel.
macro_rules! impl_float {
    ($t:ident, $dtype:ident, $tanh:path, $gemm:path) => {
        impl Float for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const DTYPE: safetensors::Dtype = safetensors::Dtype::$dtype;
            #[inline(always)]
            #[allow(clippy::unnecessary_cast)]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            #[allow(clippy::unnecessary_cast)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $t::sqrt(self)
            }
            #[inline(always)]
            fn tanh_fast(self) -> Self {
                $tanh(self)
            }
            fn put_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            const GEMM: Gemm<Self> = $gemm;
        }
    };
}

impl_float!(f32, F32, tanh_f32, matrixmultiply::sgemm);
impl_float!(f64, F64, f64::tanh, matrixmultiply::dgemm);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_tanh_matches_std_tanh_to_float_precision() {
        let mut worst = 0.0f64;
        for i in -20000..=20000 {
            let x = i as f32 * 1e-3;
            let e = (tanh_f32(x) as f64 - (x as f64).tanh()).abs();
            worst = worst.max(e);
        }
        assert!(worst < 5e-7, "worst error {worst}");
    }

    #[test]
    fn fast_tanh_is_odd_and_saturates() {
        assert_eq!(tanh_f32(0.0), 0.0);
        assert_eq!(tanh_f32(0.3).to_bits(), (-tanh_f32(-0.3)).to_bits());
        assert!((tanh_f32(50.0) - 1.0).abs() < 1e-6);
    }
}
