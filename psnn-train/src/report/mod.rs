//! Reports of benchmark results (figures).

pub mod figure;
