//! Utilities the pipeline leans on: atomic result folders, cancellation, progress, provenance, statistics, the downhill simplex, and the fuzzing entry points.

pub mod cancel;
pub mod fsutil;
pub mod fuzzing;
pub mod progress;
pub mod provenance;
pub mod simplex;
pub mod stats;
