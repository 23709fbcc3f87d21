//! The scalar abstraction the element math is written against.
//!
//! The ANCF element is written once, generic over [`Real`], and instantiated for `f64`
//! (the reference), `f32` (what the GPU computes, for parity tests) and the SIMD lane
//! types of `wide` (f64x4/f64x8, f32x8/f32x16 depending on the CPU), which evaluate
//! several elements at once with exactly the same operation sequence as the scalar code.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};
use wide::{f32x8, f32x16, f64x4, f64x8};

/// Arithmetic needed by the element kernels. Branch-free on purpose: SIMD lanes cannot
/// branch, so conditionals are expressed with [`Real::step`].
pub trait Real:
    Copy
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + 'static
{
    /// Broadcasts an f64 constant (rounded to the type's precision).
    fn splat(x: f64) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Heaviside step: 1 where `self > 0`, else 0.
    fn step(self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn step(self) -> Self {
        if self > 0.0 { 1.0 } else { 0.0 }
    }
}

impl Real for f32 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn step(self) -> Self {
        if self > 0.0 { 1.0 } else { 0.0 }
    }
}

/// Lane type of f64 and f32 for this build: 512-bit vectors where the CPU has AVX-512,
/// 256-bit otherwise (wide falls back to narrower instructions transparently).
#[cfg(target_feature = "avx512f")]
pub type LanesF64 = f64x8;
/// See above.
#[cfg(not(target_feature = "avx512f"))]
pub type LanesF64 = f64x4;
/// See above.
#[cfg(target_feature = "avx512f")]
pub type LanesF32 = f32x16;
/// See above.
#[cfg(not(target_feature = "avx512f"))]
pub type LanesF32 = f32x8;

macro_rules! real_lanes {
    ($t:ty, $s:ty) => {
        impl Real for $t {
            #[inline(always)]
            fn splat(x: f64) -> Self {
                <$t>::splat(x as $s)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn step(self) -> Self {
                self.simd_gt(<$t>::ZERO) & <$t>::ONE
            }
        }
    };
}
real_lanes!(f64x8, f64);
real_lanes!(f32x16, f32);

impl Real for f64x4 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        f64x4::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64x4::sqrt(self)
    }
    #[inline(always)]
    fn step(self) -> Self {
        self.simd_gt(f64x4::ZERO) & f64x4::ONE
    }
}

impl Real for f32x8 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        f32x8::splat(x as f32)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32x8::sqrt(self)
    }
    #[inline(always)]
    fn step(self) -> Self {
        self.simd_gt(f32x8::ZERO) & f32x8::ONE
    }
}

/// A scalar precision the whole CPU backend can run in (state, mass solve, forces).
pub trait Scalar: Real + PartialOrd + std::fmt::Debug + Default {
    /// SIMD lane type evaluating several elements per instruction.
    type Lanes: Real;
    /// Number of lanes in [`Scalar::Lanes`].
    const LANES: usize;
    /// Packs up to `LANES` scalars (missing lanes are zero).
    fn pack(values: &[Self]) -> Self::Lanes;
    /// Unpacks lanes into scalars.
    fn unpack(lanes: Self::Lanes, out: &mut [Self]);
    /// Widens to f64 (exact).
    fn to_f64(self) -> f64;
    /// Name for reports: "f64" or "f32".
    const NAME: &'static str;
}

impl Scalar for f64 {
    type Lanes = LanesF64;
    const LANES: usize = std::mem::size_of::<LanesF64>() / 8;
    const NAME: &'static str = "f64";
    #[inline(always)]
    fn pack(values: &[Self]) -> LanesF64 {
        let mut a = [0.0; Self::LANES];
        a[..values.len()].copy_from_slice(values);
        LanesF64::new(a)
    }
    #[inline(always)]
    fn unpack(lanes: LanesF64, out: &mut [Self]) {
        let a = lanes.to_array();
        let n = out.len();
        out.copy_from_slice(&a[..n]);
    }
    fn to_f64(self) -> f64 {
        self
    }
}

impl Scalar for f32 {
    type Lanes = LanesF32;
    const LANES: usize = std::mem::size_of::<LanesF32>() / 4;
    const NAME: &'static str = "f32";
    #[inline(always)]
    fn pack(values: &[Self]) -> LanesF32 {
        let mut a = [0.0; Self::LANES];
        a[..values.len()].copy_from_slice(values);
        LanesF32::new(a)
    }
    #[inline(always)]
    fn unpack(lanes: LanesF32, out: &mut [Self]) {
        let a = lanes.to_array();
        let n = out.len();
        out.copy_from_slice(&a[..n]);
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_matches_scalar_in_lanes() {
        let v = f64x4::new([-1.0, 0.0, 2.0, 1e-300]);
        assert_eq!(v.step().to_array(), [0.0, 0.0, 1.0, 1.0]);
        let w = f32x8::new([-1.0, 0.0, 2.0, 1e-30, -0.0, 5.0, -5.0, 0.5]);
        assert_eq!(
            w.step().to_array(),
            [0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0]
        );
    }
}
