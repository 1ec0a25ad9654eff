//! The reflectance model: the isotropic Ward lobe, the per-texel parameter maps, and the layouts the GPU buffers share with Rust.

pub mod layout;
pub mod maps;
pub mod ward;
