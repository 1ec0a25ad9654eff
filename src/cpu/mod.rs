//! Plain CPU references of the GPU stages, each named after its shader and written to read like it.

pub mod build_grid;
pub mod common;
pub mod gather;
pub mod reweight;
pub mod shade_direct;
pub mod store;
pub mod trace_photons;
pub mod trace_rays;
