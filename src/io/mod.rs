//! Reading and writing files: problem files (TOML), data sets (CSV), results.

pub mod dataset;
pub mod output;
pub mod problem_file;
pub mod sto;
pub mod table;
