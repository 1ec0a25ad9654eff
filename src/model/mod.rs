//! The reflectance model: the isotropic Ward lobe and the coated GGX lobe beside it, the per-texel parameter maps, and the layouts the GPU buffers share with Rust.

pub mod frame;
pub mod ggx;
pub mod layout;
pub mod lobe;
pub mod maps;
pub mod ward;
