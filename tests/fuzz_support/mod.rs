//! The fuzz harness of `tests/fuzz.rs`: a seeded generator, the mutations and the runner.

pub mod harness;
pub mod mutate;
pub mod rng;
