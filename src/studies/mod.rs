//! Studies that run the whole pipeline on built-in captures: the demo (the paper's Object A and Table 1) and the benchmarks; and the entry points the fuzz targets drive.

pub mod bench;
pub mod demo;
pub mod fuzzing;
pub mod scale;
