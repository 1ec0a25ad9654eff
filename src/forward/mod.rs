//! The forward renderer: shots of a mesh with parameter maps, direct light exact and indirect light from photon maps, and the gather disc's boundary correction that it and Method III share.

pub mod coverage;
pub mod render;
