//! General numerical building blocks below the models: nothing here knows about muscles,
//! problem files or optimal control (it depends on [`crate::error`] only).
//!
//! * [`roots`]: safeguarded Newton iteration with bisection for scalar monotone equations.
//! * [`minimize`]: minimisation on an interval, derivative-free (Brent) or on the slope.
//! * [`dense`]: fixed-size 3×3 dense algebra (pivoted Gaussian elimination, symmetric
//!   eigenvalues).
//! * [`spline`]: the natural cubic smoothing spline and its pentadiagonal solve.
//! * [`quintic_spline`]: the natural quintic interpolating spline (OpenSim's `GCVSplineSet`
//!   of degree 5 with zero error variance).
//! * [`banded`]: band matrices and their LU factorisation with partial pivoting.
//! * [`jet`]: second-order forward differentiation (value, gradient and Hessian together).
//! * [`components`]: the independent parts of a sparse structure (connected components).

pub mod banded;
pub mod components;
pub mod dense;
pub mod jet;
pub mod minimize;
pub mod quintic_spline;
pub mod roots;
pub mod spline;
