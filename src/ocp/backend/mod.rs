//! Solver backends: Clarabel for every conic program ([`clarabel`]) and sequential convex
//! programming for nonlinear ones ([`scp`]).

pub mod clarabel;
pub mod scp;
