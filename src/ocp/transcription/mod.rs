//! Transcription of the continuous problem onto the mesh: the collocation schemes, the
//! nonlinear program of a [`crate::ocp::model::ContinuousModel`] ([`collocation`]), the
//! convex program of a linear muscle-redundancy problem ([`convex`]), and the conic-program
//! data both hand to the solver backends ([`program`]).

pub mod collocation;
pub mod convex;
pub mod program;
