//! Independent truth: synthetic captures path-traced on the CPU, and the comparison of estimates and relit images with the truth and the photographs.

pub mod compare;
pub mod pathtrace;
pub mod synth;
