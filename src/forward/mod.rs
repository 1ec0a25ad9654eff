//! The forward renderer: shots of a mesh with parameter maps, direct light exact and indirect light from photon maps.

pub mod render;
