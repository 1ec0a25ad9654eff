//! gpu-reflect: per-texel Ward reflectance from photographs by inverse global illumination
//! rendering, with photon tracing, BVH traversal and gathering in WGSL compute shaders.
//!
//! Data flows capture → [`scene::Scene`] (mesh, BVH, texel atlas) → GPU stages in [`gpu`]
//! (photon tracing, hash grid, gathering, direct shading) → images or parameter maps. Every
//! GPU stage has a plain CPU reference in [`cpu`].

pub mod bench;
pub mod bvh;
pub mod camera;
pub mod cancel;
pub mod capture;
pub mod compare;
pub mod coverage;
pub mod cpu;
pub mod demo;
pub mod error;
pub mod estimate;
pub mod export;
pub mod fsutil;
pub mod fuzzing;
pub mod gpu;
pub mod layout;
pub mod maps;
pub mod methods;
pub mod observe;
pub mod pathtrace;
pub mod plan;
pub mod plot;
pub mod progress;
pub mod render;
pub mod scene;
pub mod simplex;
pub mod synth;
pub mod texels;

pub use error::{Error, Result};
