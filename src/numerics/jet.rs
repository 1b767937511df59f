//! Second-order forward differentiation in N variables: a [`Jet`] carries a value with its
//! gradient and Hessian, and every operation applies the chain rule to both, so that a formula
//! written once on jets gives its exact second derivatives (the Hessians of the muscle models'
//! residuals and forces). The rules are those of the sum, the product and the composition
//! `∇²f(g) = f″(g)·∇g∇gᵀ + f′(g)·∇²g` (e.g. Griewank & Walther 2008, ch. 13, truncated at
//! second order).
//!
//! Griewank, A. & Walther, A. (2008). Evaluating Derivatives, 2nd ed. SIAM.

use std::ops::{Add, Mul, Neg, Sub};

/// A value with its gradient and (symmetric) Hessian in N variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<const N: usize> {
    /// The value.
    pub value: f64,
    /// ∂/∂x_i.
    pub gradient: [f64; N],
    /// ∂²/∂x_i∂x_j.
    pub hessian: [[f64; N]; N],
}

impl<const N: usize> Jet<N> {
    /// A constant: no gradient, no curvature.
    pub fn constant(value: f64) -> Self {
        Self {
            value,
            gradient: [0.0; N],
            hessian: [[0.0; N]; N],
        }
    }

    /// The variable x_index at `value`.
    pub fn variable(value: f64, index: usize) -> Self {
        let mut jet = Self::constant(value);
        jet.gradient[index] = 1.0;
        jet
    }

    /// f(self) for a scalar function with value `f`, slope `f1` and curvature `f2` at
    /// `self.value`.
    pub fn compose(&self, f: f64, f1: f64, f2: f64) -> Self {
        let mut out = Self::constant(f);
        for i in 0..N {
            out.gradient[i] = f1 * self.gradient[i];
            for j in 0..N {
                out.hessian[i][j] =
                    f2 * self.gradient[i] * self.gradient[j] + f1 * self.hessian[i][j];
            }
        }
        out
    }

    /// self·factor.
    pub fn scale(&self, factor: f64) -> Self {
        let mut out = *self;
        out.value *= factor;
        out.gradient.iter_mut().for_each(|g| *g *= factor);
        out.hessian.iter_mut().flatten().for_each(|h| *h *= factor);
        out
    }
}

impl<const N: usize> Add for Jet<N> {
    type Output = Self;
    fn add(mut self, other: Self) -> Self {
        self.value += other.value;
        for i in 0..N {
            self.gradient[i] += other.gradient[i];
            for j in 0..N {
                self.hessian[i][j] += other.hessian[i][j];
            }
        }
        self
    }
}

impl<const N: usize> Neg for Jet<N> {
    type Output = Self;
    fn neg(self) -> Self {
        self.scale(-1.0)
    }
}

impl<const N: usize> Sub for Jet<N> {
    type Output = Self;
    fn sub(self, other: Self) -> Self {
        self + (-other)
    }
}

impl<const N: usize> Mul for Jet<N> {
    type Output = Self;
    /// The product rule: ∇²(ab) = a∇²b + b∇²a + ∇a∇bᵀ + ∇b∇aᵀ.
    fn mul(self, other: Self) -> Self {
        let mut out = Self::constant(self.value * other.value);
        for i in 0..N {
            out.gradient[i] = self.value * other.gradient[i] + other.value * self.gradient[i];
            for j in 0..N {
                out.hessian[i][j] = self.value * other.hessian[i][j]
                    + other.value * self.hessian[i][j]
                    + self.gradient[i] * other.gradient[j]
                    + other.gradient[i] * self.gradient[j];
            }
        }
        out
    }
}

impl<const N: usize> Add<f64> for Jet<N> {
    type Output = Self;
    fn add(mut self, constant: f64) -> Self {
        self.value += constant;
        self
    }
}

impl<const N: usize> Mul<f64> for Jet<N> {
    type Output = Self;
    fn mul(self, factor: f64) -> Self {
        self.scale(factor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x, y) = x²·sin(y) + 3x − y·exp(x), against its Hessian by hand.
    #[test]
    fn a_formula_on_jets_gives_its_exact_hessian() {
        let (x0, y0) = (0.7, -1.3);
        let x = Jet::<2>::variable(x0, 0);
        let y = Jet::<2>::variable(y0, 1);
        let sin_y = y.compose(y0.sin(), y0.cos(), -y0.sin());
        let exp_x = x.compose(x0.exp(), x0.exp(), x0.exp());
        let f = x * x * sin_y + x * 3.0 - y * exp_x;
        let value = x0 * x0 * y0.sin() + 3.0 * x0 - y0 * x0.exp();
        let gradient = [
            2.0 * x0 * y0.sin() + 3.0 - y0 * x0.exp(),
            x0 * x0 * y0.cos() - x0.exp(),
        ];
        let hessian = [
            [
                2.0 * y0.sin() - y0 * x0.exp(),
                2.0 * x0 * y0.cos() - x0.exp(),
            ],
            [2.0 * x0 * y0.cos() - x0.exp(), -x0 * x0 * y0.sin()],
        ];
        assert!((f.value - value).abs() < 1e-15);
        for (i, row) in hessian.iter().enumerate() {
            assert!((f.gradient[i] - gradient[i]).abs() < 1e-14, "{i}");
            for (j, &expected) in row.iter().enumerate() {
                let found = f.hessian[i][j];
                assert!(
                    (found - expected).abs() < 1e-14,
                    "{i}{j}: {found} vs {expected}"
                );
            }
        }
    }
}
