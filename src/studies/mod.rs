//! Studies that run the whole pipeline on built-in captures: the demo (the paper's Object A and Table 1) and the benchmarks.

pub mod bench;
pub mod demo;
