//! One light's photon map kept between iterations as `parts` path ranges in one set of buffers,
//! so that re-weighting the whole map is one dispatch (on lavapipe a dispatch costs about a
//! millisecond whatever its size) and its disc lists are merged into one pair of buffers,
//! gathered in one dispatch too. Each part owns a
//! fixed slot range (a multiple of 64 photons, with room to grow) and is replaced in place when
//! it is re-traced; slots a part does not fill are gaps (zero links), which `reweight.wgsl`
//! skips. Each chunk is placed in its grid's order (`store.wgsl`), so a gather disc's photons lie
//! together.

use super::context::{Kernel, Slot};
use super::photons::{
    effective_size_of, relative_ess, PhotonMap, PhotonTracer, PreparedReweight, PHOTONS_PER_SUM,
};
use super::{shaders, GpuContext};
use crate::error::{Error, Result};
use crate::model::layout::{Photon, PhotonLink, PlaceParams};
use std::mem::size_of;

/// The kernels of `store.wgsl`: a chunk's photons ranked by their grid order, then placed.
pub struct StorePlacer {
    rank: Kernel,
    place: Kernel,
}

impl StorePlacer {
    /// Compiles the stage.
    pub fn new(gpu: &GpuContext) -> Result<StorePlacer> {
        let module = gpu.module("store", &[shaders::COMMON, shaders::STORE])?;
        use Slot::*;
        let slots = [Params, Read, Read, Read, ReadWrite, ReadWrite, ReadWrite];
        let [rank, place]: [Kernel; 2] = gpu
            .kernels("store", &module, &["rank_photons", "place"], &slots, false)?
            .try_into()
            .map_err(|_| Error::Gpu("store: kernel count".into()))?;
        Ok(StorePlacer { rank, place })
    }
}

/// Slots a part's range starts at and grows by (a multiple of the photons per re-weighting sum).
const ALIGN: u32 = 64;

/// Room a part's range leaves over its first trace's photons (re-traces store a few % more or
/// fewer).
const SLACK: f64 = 1.25;

/// The slot range of one part.
#[derive(Clone, Copy, Debug)]
pub struct StorePart {
    /// First slot.
    pub base: u32,
    /// Slots reserved.
    pub capacity: u32,
    /// Photons held.
    pub count: u32,
    /// Effective sample size of its powers as traced.
    pub traced_ess: f64,
}

/// A light's kept photon map, in parts.
pub struct PhotonStore {
    /// Photons of every part, at their slots.
    pub photons: wgpu::Buffer,
    /// Their links, with absolute indices.
    pub links: wgpu::Buffer,
    /// Per re-weighting invocation (`PHOTONS_PER_SUM` slots): (n, ΣY, ΣY², 0).
    pub sums: wgpu::Buffer,
    /// Slots in all.
    pub slots: u32,
    /// The parts.
    pub parts: Vec<StorePart>,
    /// Emitted power of one path.
    pub path_power: [f32; 4],
    /// Gather radius.
    pub radius: f32,
}

impl PhotonStore {
    /// The re-weighting of the whole store: one dispatch over its slots (gaps skipped).
    pub fn prepare_reweight(
        &self,
        gpu: &GpuContext,
        tracer: &PhotonTracer,
        params: &wgpu::Buffer,
    ) -> PreparedReweight {
        tracer.prepare_slots_reweight(
            gpu,
            self.path_power,
            self.slots,
            params,
            [&self.photons, &self.links, &self.sums],
        )
    }

    /// A store laid out for `maps` (the parts, as traced) and holding them; `None` when its
    /// buffers would not fit one binding.
    pub fn new(gpu: &GpuContext, placer: &StorePlacer, maps: &[PhotonMap]) -> Result<Option<PhotonStore>> {
        let mut parts = Vec::with_capacity(maps.len());
        let mut slots = 0u32;
        for m in maps {
            let capacity = ((m.stored as f64 * SLACK) as u32 + ALIGN).next_multiple_of(ALIGN);
            parts.push(StorePart { base: slots, capacity, count: 0, traced_ess: 1.0 });
            slots = match slots.checked_add(capacity) {
                Some(s) => s,
                None => return Ok(None),
            };
        }
        if slots as u64 * size_of::<Photon>() as u64 > gpu.max_binding() {
            return Ok(None);
        }
        let mut store = PhotonStore {
            photons: gpu.storage_zeroed("store photons", slots as u64 * size_of::<Photon>() as u64)?,
            links: gpu.storage_zeroed("store links", slots as u64 * size_of::<PhotonLink>() as u64)?,
            sums: gpu.storage_zeroed("store sums", slots.div_ceil(PHOTONS_PER_SUM) as u64 * 16)?,
            slots,
            parts,
            path_power: maps.first().map_or([0.0; 4], |m| m.path_power),
            radius: maps.first().map_or(0.0, |m| m.radius),
        };
        for (p, m) in maps.iter().enumerate() {
            if !store.replace(gpu, placer, p, m)? {
                return Ok(None);
            }
        }
        Ok(Some(store))
    }

    /// Puts `map` (part `p`, traced anew) into the part's slot range, each chunk in its grid's
    /// order and its links' indices following; false (and nothing changed) when it holds more
    /// photons than the range.
    pub fn replace(
        &mut self,
        gpu: &GpuContext,
        placer: &StorePlacer,
        p: usize,
        map: &PhotonMap,
    ) -> Result<bool> {
        let part = self.parts[p];
        if map.stored > part.capacity as u64 {
            return Ok(false);
        }
        let (psize, lsize) = (size_of::<Photon>() as u64, size_of::<PhotonLink>() as u64);
        let mut enc = gpu.encoder();
        let (base, cap) = (part.base as u64, part.capacity as u64);
        enc.clear_buffer(&self.links, base * lsize, Some(cap * lsize));
        enc.clear_buffer(&self.photons, base * psize, Some(cap * psize));
        let mut at = part.base;
        let mut groups = Vec::new();
        for chunk in map.chunks.iter().filter(|c| c.count > 0) {
            let uniform = gpu
                .uniform("place params", &PlaceParams { count: chunk.count, base: at, ..Default::default() });
            let rank = gpu.storage_zeroed("photon ranks", chunk.count as u64 * 4)?;
            let buffers = [
                &uniform,
                &chunk.grid.sorted,
                &chunk.photons,
                &chunk.links,
                &rank,
                &self.photons,
                &self.links,
            ];
            groups.push((gpu.bind(&placer.rank, &buffers), chunk.count));
            at += chunk.count;
        }
        {
            let mut pass = gpu.pass(&mut enc);
            for (group, count) in &groups {
                gpu.dispatch_in(&mut pass, &placer.rank, &[group], *count, super::WORKGROUP);
                gpu.dispatch_in(&mut pass, &placer.place, &[group], *count, super::WORKGROUP);
            }
        }
        gpu.submit_wait(enc)?;
        self.parts[p].count = map.stored as u32;
        self.parts[p].traced_ess = map.traced_ess;
        Ok(true)
    }

    /// Its re-weighting sums, as `GpuContext::read_many` reads them.
    pub fn sums_read(&self) -> (&wgpu::Buffer, usize) {
        (&self.sums, (self.sums.size() / 16) as usize)
    }

    /// Each part's effective sample size after the latest re-weighting, relative to its powers
    /// as traced (see `PhotonTracer::effective_sizes`).
    pub fn effective_sizes(&self, gpu: &GpuContext) -> Result<Vec<f64>> {
        let (buffer, n) = self.sums_read();
        Ok(self.effective_sizes_from(&gpu.read::<[f32; 4]>(buffer, n)?))
    }

    /// [`effective_sizes`](Self::effective_sizes) from the sums read back.
    pub fn effective_sizes_from(&self, sums: &[[f32; 4]]) -> Vec<f64> {
        self.parts
            .iter()
            .map(|p| {
                let range =
                    (p.base / PHOTONS_PER_SUM) as usize..((p.base + p.capacity) / PHOTONS_PER_SUM) as usize;
                relative_ess(effective_size_of(sums.get(range).unwrap_or_default()), p.traced_ess)
            })
            .collect()
    }

    /// Device bytes held.
    pub fn device_bytes(&self) -> u64 {
        self.photons.size() + self.links.size() + self.sums.size()
    }
}
