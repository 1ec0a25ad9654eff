//! One light's photon map kept between iterations as `parts` path ranges in one set of buffers,
//! so that re-weighting the whole map is one dispatch (on lavapipe a dispatch costs about a
//! millisecond whatever its size) and its disc lists are merged into one pair of buffers
//! (gathered part by part, which keeps each dispatch's photons in the caches). Each part owns a fixed slot range (a multiple of 64 photons, with room to grow) and is
//! replaced in place when it is re-traced; slots a part does not fill are gaps (zero links),
//! which `reweight.wgsl` skips.

use super::photons::{effective_size_of, PhotonMap};
use super::GpuContext;
use crate::error::Result;
use crate::layout::{Photon, PhotonLink, NONE};
use std::mem::size_of;

/// Slots a part's range starts at and grows by (one re-weighting workgroup).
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
    /// Per re-weighting workgroup: (n, ΣY, ΣY², 0).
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
    /// A store laid out for `maps` (the parts, as traced) and holding them; `None` when its
    /// buffers would not fit one binding.
    pub fn new(gpu: &GpuContext, maps: &[PhotonMap]) -> Result<Option<PhotonStore>> {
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
            sums: gpu.storage_zeroed("store sums", gpu.workgroups(slots, ALIGN) as u64 * 16)?,
            slots,
            parts,
            path_power: maps.first().map_or([0.0; 4], |m| m.path_power),
            radius: maps.first().map_or(0.0, |m| m.radius),
        };
        for (p, m) in maps.iter().enumerate() {
            if !store.replace(gpu, p, m)? {
                return Ok(None);
            }
        }
        Ok(Some(store))
    }

    /// Puts `map` (part `p`, traced anew) into the part's slot range, its links' indices made
    /// absolute; false (and nothing changed) when it holds more photons than the range.
    pub fn replace(&mut self, gpu: &GpuContext, p: usize, map: &PhotonMap) -> Result<bool> {
        let part = self.parts[p];
        if map.stored > part.capacity as u64 {
            return Ok(false);
        }
        let (psize, lsize) = (size_of::<Photon>() as u64, size_of::<PhotonLink>() as u64);
        let reads: Vec<(&wgpu::Buffer, usize)> =
            map.chunks.iter().map(|c| (&c.links, c.count as usize)).collect();
        let chunk_links = gpu.read_many::<PhotonLink>(&reads)?;
        let mut enc = gpu.encoder();
        let (base, cap) = (part.base as u64, part.capacity as u64);
        enc.clear_buffer(&self.links, base * lsize, Some(cap * lsize));
        enc.clear_buffer(&self.photons, base * psize, Some(cap * psize));
        let mut at = part.base;
        let mut writes = Vec::new();
        for (chunk, mut links) in map.chunks.iter().zip(chunk_links) {
            if chunk.count > 0 {
                enc.copy_buffer_to_buffer(
                    &chunk.photons,
                    0,
                    &self.photons,
                    at as u64 * psize,
                    chunk.count as u64 * psize,
                );
            }
            for l in &mut links {
                if l.prev != NONE {
                    l.prev += at;
                }
            }
            writes.push((at, links));
            at += chunk.count;
        }
        gpu.submit_wait(enc)?;
        // Written after the clear above: queued writes land before the next submission.
        for (at, links) in writes.iter().filter(|(_, l)| !l.is_empty()) {
            gpu.queue.write_buffer(&self.links, *at as u64 * lsize, bytemuck::cast_slice(links));
        }
        self.parts[p].count = map.stored as u32;
        self.parts[p].traced_ess = map.traced_ess;
        Ok(true)
    }

    /// Each part's effective sample size after the latest re-weighting, relative to its powers
    /// as traced (see `PhotonTracer::effective_sizes`).
    pub fn effective_sizes(&self, gpu: &GpuContext) -> Result<Vec<f64>> {
        let sums = gpu.read::<[f32; 4]>(&self.sums, (self.sums.size() / 16) as usize)?;
        Ok(self
            .parts
            .iter()
            .map(|p| {
                let range = (p.base / ALIGN) as usize..((p.base + p.capacity) / ALIGN) as usize;
                effective_size_of(&sums[range]) / p.traced_ess.max(1e-12)
            })
            .collect())
    }

    /// Device bytes held.
    pub fn device_bytes(&self) -> u64 {
        self.photons.size() + self.links.size() + self.sums.size()
    }
}
