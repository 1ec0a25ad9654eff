//! Utilities the pipeline leans on: atomic result folders, the outputs' guard over inputs, cancellation, host memory, progress, provenance, statistics and the downhill simplex.

pub mod atomic;
pub mod cancel;
pub mod fsutil;
pub mod guard;
pub mod memory;
pub mod progress;
pub mod provenance;
pub mod simplex;
pub mod stats;
