//! Mirror of `shaders/build_grid.wgsl`: the same buckets, starts and per-bucket key order.

use super::common::pcg;
use crate::model::layout::{GridParams, Photon};
use glam::{IVec3, Vec3};

/// Cell of a point, as `cell_of` in the shaders.
pub fn cell_of(p: Vec3, inv_cell: f32) -> IVec3 {
    (p * inv_cell).floor().as_ivec3()
}

/// Bucket of a cell, as `cell_hash` in the shaders.
pub fn cell_hash(c: IVec3, mask: u32) -> u32 {
    let h = (c.x as u32).wrapping_mul(73856093)
        ^ (c.y as u32).wrapping_mul(19349663)
        ^ (c.z as u32).wrapping_mul(83492791);
    pcg(h) & mask
}

/// A grid on the host: counts, exclusive starts and photon indices by bucket then key.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CpuGrid {
    /// Photons per bucket.
    pub cell_count: Vec<u32>,
    /// First index in `sorted` per bucket.
    pub cell_start: Vec<u32>,
    /// Photon indices.
    pub sorted: Vec<u32>,
}

/// Builds the grid of `photons` with the uniforms `g`.
pub fn build_grid(photons: &[Photon], g: &GridParams) -> CpuGrid {
    let table = g.mask as usize + 1;
    let bucket = |p: &Photon| cell_hash(cell_of(Vec3::from(p.pos), g.inv_cell), g.mask) as usize;
    let mut cell_count = vec![0u32; table];
    for p in &photons[..g.count as usize] {
        cell_count[bucket(p)] += 1;
    }
    let mut cell_start = vec![0u32; table];
    let mut run = 0;
    for b in 0..table {
        cell_start[b] = run;
        run += cell_count[b];
    }
    let mut sorted = vec![0u32; g.count as usize];
    let mut cursor = cell_start.clone();
    for (i, p) in photons[..g.count as usize].iter().enumerate() {
        let b = bucket(p);
        sorted[cursor[b] as usize] = i as u32;
        cursor[b] += 1;
    }
    for b in 0..table {
        let s = cell_start[b] as usize;
        sorted[s..s + cell_count[b] as usize].sort_by_key(|&i| photons[i as usize].key);
    }
    CpuGrid { cell_count, cell_start, sorted }
}
