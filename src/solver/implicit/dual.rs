//! Forward-mode dual numbers: a value and N directional derivatives.
//!
//! The ANCF element kernel is generic over [`Real`], so running it on `Dual<N>` gives the
//! exact directional derivatives of the element force (to rounding), with no hand-derived
//! second derivatives of the strain and curvature energies to keep in step with the
//! kernel. The tangent uses N = 12: one direction per element coordinate, each seeding the
//! coordinate and its rate together (see `tangent.rs`).

use crate::net::real::Real;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A value with N derivative components.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// The value.
    pub v: f64,
    /// Its derivatives along the N seeded directions.
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// A constant (zero derivatives).
    pub fn constant(v: f64) -> Self {
        Dual { v, d: [0.0; N] }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Dual {
            v: self.v + o.v,
            d: std::array::from_fn(|i| self.d[i] + o.d[i]),
        }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Dual {
            v: self.v - o.v,
            d: std::array::from_fn(|i| self.d[i] - o.d[i]),
        }
    }
}

#[allow(clippy::suspicious_arithmetic_impl)] // the product rule adds
impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Dual {
            v: self.v * o.v,
            d: std::array::from_fn(|i| self.d[i] * o.v + self.v * o.d[i]),
        }
    }
}

#[allow(clippy::suspicious_arithmetic_impl)] // the quotient rule
impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        let q = self.v * inv;
        Dual {
            v: q,
            d: std::array::from_fn(|i| (self.d[i] - q * o.d[i]) * inv),
        }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Dual {
            v: -self.v,
            d: self.d.map(|x| -x),
        }
    }
}

impl<const N: usize> AddAssign for Dual<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const N: usize> SubAssign for Dual<N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<const N: usize> MulAssign for Dual<N> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl<const N: usize> Real for Dual<N> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Dual::constant(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        let k = 0.5 / s;
        Dual {
            v: s,
            d: self.d.map(|x| x * k),
        }
    }
    /// The Heaviside step is piecewise constant: its derivative is zero away from the
    /// switch, which is the exact tangent of the active set the value selects.
    #[inline(always)]
    fn step(self) -> Self {
        Dual::constant(if self.v > 0.0 { 1.0 } else { 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// d/dx of (x^2 + 3) / sqrt(x) at x = 2 against the closed form
    /// (3/2 x^(1/2) - 3/2 x^(-3/2)), to rounding.
    #[test]
    fn chain_rule_matches_closed_form() {
        let x = Dual::<1> { v: 2.0, d: [1.0] };
        let y = (x * x + Dual::splat(3.0)) / x.sqrt();
        let exact = 1.5 * 2f64.sqrt() - 1.5 * 2f64.powf(-1.5);
        assert!((y.v - 7.0 / 2f64.sqrt()).abs() < 1e-14);
        assert!((y.d[0] - exact).abs() < 1e-14, "{} vs {exact}", y.d[0]);
    }
}
