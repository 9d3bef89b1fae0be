//! Forward-mode automatic differentiation: the scalar the right-hand side is generic over.
//!
//! The plant, the references, the current laws and the observer are written once, for any
//! [`Real`]; run on `f64` they are the simulation, run on [`Dual`] they also carry the
//! exact derivatives of every value with respect to up to `K` seeded inputs (one pass gives
//! `K` columns of a Jacobian). A dual's value part is computed by the same floating-point
//! operations as the `f64` code, so every branch (a limit, |e|, a sign) takes the same side
//! and the derivatives are those of the branch the simulation is on. At a kink itself the
//! derivative is one of the one-sided ones.

use nalgebra::{ClosedAddAssign, ClosedDivAssign, ClosedMulAssign, ClosedSubAssign, Scalar};
use num_traits::{One, Zero};
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// What the right-hand side computes with: `f64`, or a [`Dual`] carrying derivatives.
/// Comparisons are on [`Real::value`]; mixed arithmetic with `f64` constants is on the
/// right (`x * 2.0`, never `2.0 * x`).
pub trait Real:
    Scalar
    + Copy
    + Default
    + From<f64>
    + Zero
    + One
    + ClosedAddAssign
    + ClosedSubAssign
    + ClosedMulAssign
    + ClosedDivAssign
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The value, without derivatives.
    fn value(self) -> f64;
    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn abs(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// `|self|` with the sign of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// The larger by value (`f64::max`: a NaN loses).
    fn max(self, other: Self) -> Self;
    /// `f64::clamp` on the value; a clamped result is constant.
    fn clamp(self, lo: f64, hi: f64) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> f64 {
        f64::ln(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    #[inline(always)]
    fn copysign(self, sign: f64) -> f64 {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn max(self, other: f64) -> f64 {
        f64::max(self, other)
    }
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> f64 {
        f64::clamp(self, lo, hi)
    }
}

/// A value and its derivatives along `K` directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<const K: usize> {
    pub re: f64,
    pub eps: [f64; K],
}

impl<const K: usize> Dual<K> {
    /// A constant: all derivatives zero.
    pub const fn constant(re: f64) -> Self {
        Dual { re, eps: [0.0; K] }
    }

    /// The `k`-th independent variable at `re` (derivative 1 along direction `k`).
    pub fn variable(re: f64, k: usize) -> Self {
        let mut d = Dual::constant(re);
        d.eps[k] = 1.0;
        d
    }

    /// The value `re` with the derivatives `eps`.
    pub const fn new(re: f64, eps: [f64; K]) -> Self {
        Dual { re, eps }
    }

    /// The function of value `re` and slope `slope` at `self`: the chain rule.
    #[inline(always)]
    fn chain(self, re: f64, slope: f64) -> Self {
        Dual {
            re,
            eps: self.eps.map(|e| e * slope),
        }
    }
}

impl<const K: usize> Default for Dual<K> {
    fn default() -> Self {
        Dual::constant(0.0)
    }
}

impl<const K: usize> From<f64> for Dual<K> {
    fn from(re: f64) -> Self {
        Dual::constant(re)
    }
}

#[inline(always)]
fn zip<const K: usize>(a: [f64; K], b: [f64; K], f: impl Fn(f64, f64) -> f64) -> [f64; K] {
    let mut out = a;
    for k in 0..K {
        out[k] = f(a[k], b[k]);
    }
    out
}

impl<const K: usize> Add for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Dual::new(self.re + b.re, zip(self.eps, b.eps, |x, y| x + y))
    }
}

impl<const K: usize> Sub for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        Dual::new(self.re - b.re, zip(self.eps, b.eps, |x, y| x - y))
    }
}

// The product and quotient rules mix operations, which is what they are.
#[allow(clippy::suspicious_arithmetic_impl)]
impl<const K: usize> Mul for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        let (a_re, b_re) = (self.re, b.re);
        Dual::new(
            a_re * b_re,
            zip(self.eps, b.eps, |x, y| x * b_re + a_re * y),
        )
    }
}

#[allow(clippy::suspicious_arithmetic_impl)]
impl<const K: usize> Div for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        let re = self.re / b.re;
        Dual::new(re, zip(self.eps, b.eps, |x, y| (x - re * y) / b.re))
    }
}

impl<const K: usize> Neg for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Dual::new(-self.re, self.eps.map(|e| -e))
    }
}

impl<const K: usize> Add<f64> for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn add(self, c: f64) -> Self {
        Dual::new(self.re + c, self.eps)
    }
}

impl<const K: usize> Sub<f64> for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, c: f64) -> Self {
        Dual::new(self.re - c, self.eps)
    }
}

impl<const K: usize> Mul<f64> for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, c: f64) -> Self {
        self.chain(self.re * c, c)
    }
}

impl<const K: usize> Div<f64> for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn div(self, c: f64) -> Self {
        Dual::new(self.re / c, self.eps.map(|e| e / c))
    }
}

macro_rules! assign {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const K: usize> $tr for Dual<K> {
            #[inline(always)]
            fn $f(&mut self, b: Self) {
                *self = *self $op b;
            }
        }
    };
}
assign!(AddAssign, add_assign, +);
assign!(SubAssign, sub_assign, -);
assign!(MulAssign, mul_assign, *);
assign!(DivAssign, div_assign, /);

impl<const K: usize> Zero for Dual<K> {
    fn zero() -> Self {
        Dual::constant(0.0)
    }
    fn is_zero(&self) -> bool {
        self.re == 0.0 && self.eps.iter().all(|&e| e == 0.0)
    }
}

impl<const K: usize> One for Dual<K> {
    fn one() -> Self {
        Dual::constant(1.0)
    }
}

impl<const K: usize> Real for Dual<K> {
    #[inline(always)]
    fn value(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        self.chain(r, 0.5 / r)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.chain(self.re.ln(), 1.0 / self.re)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        if self.re < 0.0 { -self } else { self }
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.chain(self.re.sin(), self.re.cos())
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.chain(self.re.cos(), -self.re.sin())
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        let re = self.re.copysign(sign.re);
        if re.is_sign_negative() == self.re.is_sign_negative() {
            Dual::new(re, self.eps)
        } else {
            Dual::new(re, self.eps.map(|e| -e))
        }
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        // As f64::max: the other one if this is NaN or smaller.
        if self.re >= other.re || other.re.is_nan() {
            self
        } else {
            other
        }
    }
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> Self {
        let re = self.re.clamp(lo, hi);
        if re == self.re {
            self
        } else {
            Dual::constant(re)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each rule against a central difference of the f64 function, and the value parts
    /// against the f64 results bit for bit.
    #[test]
    fn every_rule_agrees_with_central_differences_and_the_f64_values() {
        type D = Dual<1>;
        type Rule = (&'static str, fn(D) -> D, fn(f64) -> f64);
        let unary: [Rule; 7] = [
            ("sqrt", |x| x.sqrt(), f64::sqrt),
            ("exp", |x| x.exp(), f64::exp),
            ("ln", |x| x.ln(), f64::ln),
            ("abs", |x| x.abs(), f64::abs),
            ("sin", |x| x.sin(), f64::sin),
            ("cos", |x| x.cos(), f64::cos),
            (
                "copysign",
                |x| (x * 3.0).copysign(-x),
                |x| (x * 3.0).copysign(-x),
            ),
        ];
        for (name, fd, ff) in unary {
            for x in [0.3, 1.7, 2.9] {
                let d = fd(D::variable(x, 0));
                assert_eq!(d.re, ff(x), "{name}({x})");
                let h = 1e-6;
                let fd_slope = (ff(x + h) - ff(x - h)) / (2.0 * h);
                assert!(
                    (d.eps[0] - fd_slope).abs() < 1e-8 * fd_slope.abs().max(1.0),
                    "{name}'({x}) = {} against {fd_slope}",
                    d.eps[0]
                );
            }
        }
        let (a, b) = (
            D::variable(1.3, 0),
            D::constant(-0.7) + D::variable(0.0, 0) * 2.0,
        );
        for (name, r, slope) in [
            ("mul", a * b, -0.7 + 2.0 * 1.3),
            ("div", a / b, (-0.7 - 1.3 * 2.0) / (0.7 * 0.7)),
            ("sub", a - b, -1.0),
            ("neg", -a, -1.0),
        ] {
            assert!((r.eps[0] - slope).abs() < 1e-15, "{name}: {r:?} vs {slope}");
        }
        assert_eq!((a / b).re, 1.3 / -0.7);
        // Branches follow the value; a clamped or maximised-away input is constant.
        assert_eq!(D::variable(2.0, 0).clamp(0.0, 1.0), D::constant(1.0));
        assert_eq!(D::variable(0.5, 0).clamp(0.0, 1.0).eps, [1.0]);
        assert_eq!(D::variable(-1.0, 0).max(D::constant(0.0)), D::constant(0.0));
        assert_eq!(D::variable(-1.0, 0).abs().eps, [-1.0]);
    }
}
