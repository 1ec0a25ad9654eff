//! `build_grid.wgsl`: a hash grid over one chunk of photons, built by counting sort on the GPU.

use super::context::{Kernel, Slot};
use super::{shaders, GpuContext};
use crate::error::Result;
use crate::model::layout::GridParams;

/// Buckets handled by one scan workgroup.
pub const SCAN_BLOCK: u32 = 1024;

/// Threads per workgroup of the grid build (`WG` and `@workgroup_size(256)` in build_grid.wgsl).
pub const GRID_WORKGROUP: u32 = 256;

/// The bucket table size for `count` photons: a power of two, at least one scan block.
pub fn table_size(count: u32) -> u32 {
    count.max(SCAN_BLOCK).next_power_of_two()
}

/// A built grid: per bucket its count and start in `sorted` (photon indices).
pub struct Grid {
    /// Photons per bucket.
    pub cell_count: wgpu::Buffer,
    /// First index in `sorted` per bucket.
    pub cell_start: wgpu::Buffer,
    /// Photon indices grouped by bucket, sorted by key within a bucket.
    pub sorted: wgpu::Buffer,
    /// Buckets − 1.
    pub mask: u32,
    /// 1 / cell size; cells are 2 r wide.
    pub inv_cell: f32,
}

/// The grid-building kernels.
pub struct GridBuilder {
    count: Kernel,
    scan_blocks: Kernel,
    scan_sums: Kernel,
    add_sums: Kernel,
    scatter: Kernel,
    rank: Kernel,
}

const SLOTS: [Slot; 9] = [
    Slot::Params,
    Slot::Read,
    Slot::ReadWrite,
    Slot::ReadWrite,
    Slot::ReadWrite,
    Slot::ReadWrite,
    Slot::ReadWrite,
    Slot::ReadWrite,
    Slot::ReadWrite,
];

impl GridBuilder {
    /// Compiles the stage.
    pub fn new(gpu: &GpuContext) -> Result<GridBuilder> {
        let module = gpu.module("build_grid", &[shaders::COMMON, shaders::BUILD_GRID])?;
        let entries = ["count_cells", "scan_blocks", "scan_sums", "add_sums", "scatter", "rank_cells"];
        let [count, scan_blocks, scan_sums, add_sums, scatter, rank]: [Kernel; 6] = gpu
            .kernels("build_grid", &module, &entries, &SLOTS, false)?
            .try_into()
            .map_err(|_| crate::error::Error::Gpu("build_grid: kernel count".into()))?;
        Ok(GridBuilder { count, scan_blocks, scan_sums, add_sums, scatter, rank })
    }

    /// The uniforms for `count` photons and gather radius `radius`.
    pub fn params(count: u32, radius: f32) -> GridParams {
        let table = table_size(count);
        GridParams { count, mask: table - 1, inv_cell: 1.0 / (2.0 * radius), blocks: table / SCAN_BLOCK }
    }

    /// Builds the grid of `count` photons in `photons`.
    pub fn build(&self, gpu: &GpuContext, photons: &wgpu::Buffer, count: u32, radius: f32) -> Result<Grid> {
        let p = Self::params(count, radius);
        let table = p.mask as u64 + 1;
        let uniform = gpu.uniform("grid params", &p);
        let cell_count = gpu.storage_zeroed("cell count", table * 4)?;
        let cell_start = gpu.storage_zeroed("cell start", table * 4)?;
        let block_sums = gpu.storage_zeroed("block sums", p.blocks as u64 * 4)?;
        let cursor = gpu.storage_zeroed("cell cursor", table * 4)?;
        let unsorted = gpu.storage_zeroed("bucketed photons", count as u64 * 4)?;
        let sorted = gpu.storage_zeroed("sorted photons", count as u64 * 4)?;
        let unsorted_keys = gpu.storage_zeroed("bucketed keys", count as u64 * 4)?;
        let buffers = [
            &uniform,
            photons,
            &cell_count,
            &cell_start,
            &block_sums,
            &cursor,
            &unsorted,
            &sorted,
            &unsorted_keys,
        ];
        let group = gpu.bind(&self.count, &buffers);
        let mut enc = gpu.encoder();
        let t = table as u32;
        gpu.dispatch(&mut enc, &self.count, &[&group], count, GRID_WORKGROUP);
        gpu.dispatch(&mut enc, &self.scan_blocks, &[&group], p.blocks * GRID_WORKGROUP, GRID_WORKGROUP);
        gpu.dispatch(&mut enc, &self.scan_sums, &[&group], GRID_WORKGROUP, GRID_WORKGROUP);
        gpu.dispatch(&mut enc, &self.add_sums, &[&group], t, GRID_WORKGROUP);
        gpu.dispatch(&mut enc, &self.scatter, &[&group], count, GRID_WORKGROUP);
        gpu.dispatch(&mut enc, &self.rank, &[&group], count, GRID_WORKGROUP);
        gpu.submit_wait(enc)?;
        Ok(Grid { cell_count, cell_start, sorted, mask: p.mask, inv_cell: p.inv_cell })
    }
}
