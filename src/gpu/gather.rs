//! `gather.wgsl`: photon-map estimates at query points (camera pixels or texels).

use super::context::{Kernel, Slot};
use super::photons::PhotonMap;
use super::{shaders, GpuContext};
use crate::error::Result;
use crate::layout::{GatherParams, GatherResult};

/// Least cosine between a photon's surface normal and the query's for the photon to count.
pub const COS_NORMAL: f32 = 0.5;

/// The gather kernel.
pub struct Gatherer {
    kernel: Kernel,
}

/// The uniforms for `count` queries against one chunk's grid.
pub fn gather_params(count: u32, mask: u32, inv_cell: f32, radius: f32, accumulate: bool) -> GatherParams {
    GatherParams {
        count,
        mask,
        inv_cell,
        radius,
        inv_area: 1.0 / (std::f32::consts::PI * radius * radius),
        cos_normal: COS_NORMAL,
        accumulate: accumulate as u32,
        _pad: 0,
    }
}

impl Gatherer {
    /// Compiles the stage.
    pub fn new(gpu: &GpuContext) -> Result<Gatherer> {
        let module = gpu.module("gather", &[shaders::COMMON, shaders::GATHER])?;
        let mut slots = vec![Slot::Uniform];
        slots.extend([Slot::Read; 6]);
        slots.push(Slot::ReadWrite);
        Ok(Gatherer { kernel: gpu.kernel("gather", &module, "main", &slots, false)? })
    }

    /// Estimates at `count` queries in `queries` (texel α from `params`) into `results`,
    /// summing over the chunks of `maps` (parts of one light's map, all with the same radius);
    /// records into `enc`.
    #[expect(clippy::too_many_arguments, reason = "buffers of one dispatch; a struct would only rename them")]
    pub fn record(
        &self,
        gpu: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        maps: &[&PhotonMap],
        queries: &wgpu::Buffer,
        count: u32,
        params: &wgpu::Buffer,
        results: &wgpu::Buffer,
    ) {
        let chunks: Vec<_> = maps.iter().flat_map(|m| m.chunks.iter().map(move |c| (m.radius, c))).collect();
        if chunks.is_empty() {
            enc.clear_buffer(results, 0, None);
            return;
        }
        for (i, (radius, chunk)) in chunks.into_iter().enumerate() {
            debug_assert_eq!(radius, maps[0].radius, "parts of a map share one radius");
            let g = &chunk.grid;
            let uniform =
                gpu.uniform("gather params", &gather_params(count, g.mask, g.inv_cell, radius, i > 0));
            let group = gpu.bind(
                &self.kernel,
                &[
                    &uniform,
                    &chunk.photons,
                    &g.cell_count,
                    &g.cell_start,
                    &g.sorted,
                    queries,
                    params,
                    results,
                ],
            );
            gpu.dispatch(enc, &self.kernel, &[&group], count, 64);
        }
    }

    /// Gathers and reads the results back.
    pub fn gather(
        &self,
        gpu: &GpuContext,
        map: &PhotonMap,
        queries: &wgpu::Buffer,
        count: u32,
        params: &wgpu::Buffer,
    ) -> Result<Vec<GatherResult>> {
        let results =
            gpu.storage_zeroed("gather results", count as u64 * std::mem::size_of::<GatherResult>() as u64)?;
        let mut enc = gpu.encoder();
        self.record(gpu, &mut enc, &[map], queries, count, params, &results);
        gpu.submit_wait(enc)?;
        gpu.read(&results, count as usize)
    }
}
