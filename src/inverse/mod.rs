//! The inverse pipeline, in the order data flows: observations and their classification, light planning and measurability, Methods I–III with Method III's photon cache, the materials, and the estimate that runs them.

pub mod estimate;
pub mod methods;
pub mod observe;
pub mod photon;
pub mod plan;
pub mod swatch;
