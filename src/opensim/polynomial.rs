//! OpenSim's `MultivariatePolynomialFunction`: a polynomial of `dimension` variables whose
//! terms have total degree ≤ `order`, with its exact gradient.
//!
//! The coefficients are "in order of ascending powers starting from the last independent
//! component" (opensim-core 4.6, `MultivariatePolynomialFunction.h`): term i has the
//! exponents (p₀, …, p_{n−1}) of the i-th tuple with p₀ + … + p_{n−1} ≤ order in
//! lexicographic order, the last exponent varying fastest
//! (`MultivariatePolynomial::generateCombinations` in `MultivariatePolynomialFunction.cpp`);
//! for n = 2, order 2: 1, x₁, x₁², x₀, x₀x₁, x₀². There are C(n + order, order) of them.
//! OpenSim evaluates by a Horner scheme; musco sums the terms from a table of powers, which
//! agrees to rounding.

use crate::error::{Error, Result};

/// The most variables a polynomial may have (OpenSim's path fitter fits up to 6 coordinates
/// per path).
pub const MAX_DIMENSION: usize = 6;
/// The highest order read (the table of powers lives on the stack).
pub const MAX_ORDER: usize = 12;

/// One nonzero term: coefficient · Π xₖ^powers\[k\].
#[derive(Debug, Clone, PartialEq)]
struct Term {
    coefficient: f64,
    powers: [u8; MAX_DIMENSION],
}

/// A `MultivariatePolynomialFunction`.
#[derive(Debug, Clone, PartialEq)]
pub struct MultivariatePolynomial {
    dimension: usize,
    order: usize,
    terms: Vec<Term>,
    /// The nonzero terms of ∂/∂xₖ, for each k.
    derivatives: Vec<Vec<Term>>,
}

/// C(dimension + order, order): the number of coefficients of a polynomial of this dimension
/// and order.
pub fn coefficient_count(dimension: usize, order: usize) -> usize {
    (1..=order).fold(1, |count, k| count * (dimension + k) / k)
}

/// The exponents of every term, in OpenSim's coefficient order.
pub fn exponents(dimension: usize, order: usize) -> Vec<Vec<usize>> {
    fn extend(prefix: &mut Vec<usize>, left: usize, dimension: usize, out: &mut Vec<Vec<usize>>) {
        if prefix.len() == dimension {
            out.push(prefix.clone());
            return;
        }
        for p in 0..=left {
            prefix.push(p);
            extend(prefix, left - p, dimension, out);
            prefix.pop();
        }
    }
    let mut out = Vec::with_capacity(coefficient_count(dimension, order));
    extend(&mut Vec::new(), order, dimension, &mut out);
    out
}

impl MultivariatePolynomial {
    /// The polynomial with these `coefficients` (OpenSim's order). Errors name the property
    /// (`dimension`, `order`, `coefficients`) that is wrong.
    pub fn new(dimension: usize, order: usize, coefficients: &[f64]) -> Result<Self> {
        if !(1..=MAX_DIMENSION).contains(&dimension) {
            return Err(Error::invalid(
                "dimension",
                format!("must lie in 1..={MAX_DIMENSION}, got {dimension}"),
            ));
        }
        if order > MAX_ORDER {
            return Err(Error::invalid(
                "order",
                format!("must be at most {MAX_ORDER}, got {order}"),
            ));
        }
        let expected = coefficient_count(dimension, order);
        if coefficients.len() != expected {
            return Err(Error::invalid(
                "coefficients",
                format!(
                    "a polynomial of dimension {dimension} and order {order} has {expected} \
                     coefficients, got {}",
                    coefficients.len()
                ),
            ));
        }
        if let Some(bad) = coefficients.iter().find(|c| !c.is_finite()) {
            return Err(Error::invalid(
                "coefficients",
                format!("must be finite, got {bad}"),
            ));
        }
        let mut terms = Vec::new();
        for (&coefficient, exponents) in coefficients.iter().zip(exponents(dimension, order)) {
            if coefficient != 0.0 {
                let mut powers = [0u8; MAX_DIMENSION];
                for (p, &e) in powers.iter_mut().zip(&exponents) {
                    *p = e as u8;
                }
                terms.push(Term {
                    coefficient,
                    powers,
                });
            }
        }
        let derivatives = (0..dimension)
            .map(|k| {
                terms
                    .iter()
                    .filter(|t| t.powers[k] > 0)
                    .map(|t| {
                        let mut powers = t.powers;
                        powers[k] -= 1;
                        Term {
                            coefficient: t.coefficient * f64::from(t.powers[k]),
                            powers,
                        }
                    })
                    .collect()
            })
            .collect();
        Ok(MultivariatePolynomial {
            dimension,
            order,
            terms,
            derivatives,
        })
    }

    /// The number of variables.
    pub fn dimension(&self) -> usize {
        self.dimension
    }

    /// The largest total degree a term may have.
    pub fn order(&self) -> usize {
        self.order
    }

    /// Its value at `x` (`x.len()` = dimension).
    pub fn value(&self, x: &[f64]) -> f64 {
        let powers = self.powers(x);
        sum(&self.terms, &powers, self.dimension)
    }

    /// Its value at `x`, and its gradient written into `gradient[..dimension]`. No
    /// allocation.
    pub fn value_and_gradient(&self, x: &[f64], gradient: &mut [f64]) -> f64 {
        let powers = self.powers(x);
        for (g, terms) in gradient.iter_mut().zip(&self.derivatives) {
            *g = sum(terms, &powers, self.dimension);
        }
        sum(&self.terms, &powers, self.dimension)
    }

    /// xₖ^p for every variable k and p ≤ order.
    fn powers(&self, x: &[f64]) -> [[f64; MAX_ORDER + 1]; MAX_DIMENSION] {
        debug_assert_eq!(x.len(), self.dimension, "one value per variable");
        let mut powers = [[1.0; MAX_ORDER + 1]; MAX_DIMENSION];
        for (row, &xk) in powers.iter_mut().zip(x) {
            for p in 1..=self.order {
                row[p] = row[p - 1] * xk;
            }
        }
        powers
    }
}

fn sum(terms: &[Term], powers: &[[f64; MAX_ORDER + 1]; MAX_DIMENSION], dimension: usize) -> f64 {
    terms
        .iter()
        .map(|t| {
            (0..dimension).fold(t.coefficient, |product, k| {
                product * powers[k][usize::from(t.powers[k])]
            })
        })
        .sum()
}
