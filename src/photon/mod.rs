//! Photon maps between iterations: the cache of kept, re-weighted and re-traced parts that
//! Method III's indirect light comes from (the GPU stages themselves are in `gpu/`).

pub mod cache;

pub use cache::{Gathered, PhotonCache, PhotonStages};
