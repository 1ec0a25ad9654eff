//! `gather.wgsl`: photon-map estimates at query points (camera pixels or texels), from a chunk's
//! hash grid or from disc lists recorded once for a fixed set of queries.

use super::context::{Kernel, Slot};
use super::photons::{PhotonChunk, PhotonMap};
use super::{shaders, GpuContext};
use crate::error::{Error, Result};
use crate::model::layout::{DiscEntry, GatherParams, GatherResult};

/// Least cosine between a photon's surface normal and the query's for the photon to count.
pub const COS_NORMAL: f32 = 0.5;

/// The queries one gather answers: `count` of them in `queries`, the texels' parameters in
/// `params` (α and ρs for the specular term), the results into `results` (one
/// [`GatherResult`] per query).
#[derive(Clone, Copy)]
pub struct GatherJob<'a> {
    /// The queries ([`GatherQuery`](crate::model::layout::GatherQuery)s).
    pub queries: &'a wgpu::Buffer,
    /// How many.
    pub count: u32,
    /// The texel parameters.
    pub params: &'a wgpu::Buffer,
    /// Where the results go.
    pub results: &'a wgpu::Buffer,
}

/// The gather kernels: grid search, the three list passes, and the list sum.
pub struct Gatherer {
    grid: Kernel,
    count: Kernel,
    fill: Kernel,
    finish: Kernel,
    lists: Kernel,
    /// Bound where a kernel does not use the list buffers.
    unused: wgpu::Buffer,
}

/// The photons of one chunk that each query's disc holds, for one query buffer: `entries`
/// (`DiscEntry`), query after query, from `offsets` (count + 1 values).
pub struct DiscLists {
    /// Per query the first entry, then the end (count + 1 values).
    pub offsets: wgpu::Buffer,
    /// The entries.
    pub entries: wgpu::Buffer,
    /// Entries recorded.
    pub len: u64,
    /// `offsets`, as the host computed them.
    pub host: Vec<u32>,
}

impl DiscLists {
    /// Device bytes held.
    pub fn device_bytes(&self) -> u64 {
        self.offsets.size() + self.entries.size()
    }
}

/// The bind group of a kernel over one chunk's photons and grid, the queries and parameters,
/// and `out`: the results, the offsets and the entries (in `gather.wgsl`'s binding order).
fn chunk_group(
    gpu: &GpuContext,
    kernel: &Kernel,
    uniform: &wgpu::Buffer,
    chunk: &PhotonChunk,
    queries: &wgpu::Buffer,
    params: &wgpu::Buffer,
    out: [&wgpu::Buffer; 3],
) -> wgpu::BindGroup {
    let g = &chunk.grid;
    let [results, offsets, entries] = out;
    gpu.bind(
        kernel,
        &[
            uniform,
            &chunk.photons,
            &g.cell_count,
            &g.cell_start,
            &g.sorted,
            queries,
            params,
            results,
            offsets,
            entries,
        ],
    )
}

/// One gather dispatch, bound (see [`Gatherer::prepare`]).
pub struct PreparedGather {
    /// From disc lists (else from the grid).
    lists: bool,
    group: wgpu::BindGroup,
    count: u32,
}

impl PreparedGather {
    /// Whether it sums disc lists rather than searching a grid.
    pub fn from_lists(&self) -> bool {
        self.lists
    }
}

/// The lists of every chunk of one map (`None` where a chunk's would not fit one binding; that
/// chunk is searched in its grid instead).
pub type MapLists = Vec<Option<DiscLists>>;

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
        segments: 1,
        ..Default::default()
    }
}

impl Gatherer {
    /// Compiles the stage.
    pub fn new(gpu: &GpuContext) -> Result<Gatherer> {
        let module = gpu.module("gather", &[shaders::COMMON, shaders::GATHER])?;
        let mut slots = vec![Slot::Params];
        slots.extend([Slot::Read; 6]);
        slots.extend([Slot::ReadWrite; 3]);
        let entries = ["main", "count_lists", "fill_lists", "finish_lists", "gather_lists"];
        let [grid, count, fill, finish, lists]: [Kernel; 5] = gpu
            .kernels("gather", &module, &entries, &slots, false)?
            .try_into()
            .map_err(|_| Error::Gpu("gather: kernel count".into()))?;
        let unused = gpu.storage_zeroed("gather: unused buffer", 64)?;
        Ok(Gatherer { grid, count, fill, finish, lists, unused })
    }

    /// Estimates at the queries of `job`, summing over the chunks of `maps` (parts of one
    /// light's map, all with the same radius), each from its disc lists when given (recorded for
    /// these queries), else from its grid; records into `enc`.
    pub fn record(
        &self,
        gpu: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        maps: &[(&PhotonMap, Option<&MapLists>)],
        job: &GatherJob,
    ) {
        let prepared = self.prepare(gpu, maps, job);
        if prepared.is_empty() {
            enc.clear_buffer(job.results, 0, None);
        }
        self.record_prepared(gpu, enc, &prepared);
    }

    /// The dispatches of [`Gatherer::record`], bound once: recording them again gathers anew
    /// whatever the photons' powers and the texel parameters now hold (their buffers' contents
    /// may change, not the buffers). Empty when the maps hold no chunk.
    pub fn prepare(
        &self,
        gpu: &GpuContext,
        maps: &[(&PhotonMap, Option<&MapLists>)],
        job: &GatherJob,
    ) -> Vec<PreparedGather> {
        let GatherJob { queries, count, params, results } = *job;
        let mut prepared = Vec::new();
        for (map, lists) in maps {
            debug_assert_eq!(map.radius, maps[0].0.radius, "parts of a map share one radius");
            for (ci, chunk) in map.chunks.iter().enumerate() {
                let g = &chunk.grid;
                let list = lists.and_then(|l| l.get(ci)).and_then(Option::as_ref);
                let first = prepared.is_empty();
                let uniform = gpu
                    .uniform("gather params", &gather_params(count, g.mask, g.inv_cell, map.radius, !first));
                let (kernel, offsets, entries) = match list {
                    Some(l) => (&self.lists, &l.offsets, &l.entries),
                    None => (&self.grid, &self.unused, &self.unused),
                };
                let group =
                    chunk_group(gpu, kernel, &uniform, chunk, queries, params, [results, offsets, entries]);
                prepared.push(PreparedGather { lists: list.is_some(), group, count });
            }
        }
        prepared
    }

    /// The dispatch that gathers at the queries of `job` from a store's photons by its segment
    /// lists: one, each query summing its discs of every part in turn (measured: a dispatch per
    /// part, each adding into the results, was about 10% slower on lavapipe).
    pub fn prepare_segments(
        &self,
        gpu: &GpuContext,
        store: &super::store::PhotonStore,
        lists: &SegmentLists,
        job: &GatherJob,
    ) -> Vec<PreparedGather> {
        let (photons, radius) = (&store.photons, store.radius);
        let GatherJob { queries, count, params, results } = *job;
        let u = &self.unused;
        let segments = lists.segments.len() as u32;
        let uniform = gpu.uniform(
            "gather params",
            &GatherParams { segments, ..gather_params(count, 0, 0.0, radius, false) },
        );
        let group = gpu.bind(
            &self.lists,
            &[&uniform, photons, u, u, u, queries, params, results, &lists.offsets, &lists.entries],
        );
        vec![PreparedGather { lists: true, group, count }]
    }

    /// Records prepared dispatches into `enc`, in one pass.
    pub fn record_prepared(
        &self,
        gpu: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        prepared: &[PreparedGather],
    ) {
        let mut pass = gpu.pass(enc);
        for p in prepared {
            let kernel = if p.lists { &self.lists } else { &self.grid };
            gpu.dispatch_in(&mut pass, kernel, &[&p.group], p.count, super::WORKGROUP);
        }
    }

    /// Records, for every chunk of `map`, which photons each of `count` queries' discs holds,
    /// so later gathers with re-weighted powers need no grid search. The entries name photons by
    /// their index in their chunk, or, with `store_base`, by their slot in a store that holds
    /// the map's chunks one after another from that slot, each in its grid's order
    /// ([`PhotonStore`](super::store::PhotonStore)). A list holds every photon within the
    /// radius; those the facing tests reject are marked [`NOT_COUNTED`](crate::model::layout::NOT_COUNTED)
    /// (on lavapipe a walk that tests the distance alone, then a pass over the recorded photons,
    /// costs half the walk that tests everything: `gather.wgsl`).
    pub fn build_lists(
        &self,
        gpu: &GpuContext,
        map: &PhotonMap,
        queries: &wgpu::Buffer,
        count: u32,
        params: &wgpu::Buffer,
        store_base: Option<u32>,
    ) -> Result<MapLists> {
        let mut bases = Vec::with_capacity(map.chunks.len());
        let mut at = store_base.unwrap_or(0);
        for c in &map.chunks {
            bases.push(if store_base.is_some() { at } else { 0 });
            at += c.count;
        }
        let offsets: Vec<wgpu::Buffer> = map
            .chunks
            .iter()
            .map(|_| gpu.storage_zeroed("disc offsets", (count as u64 + 1) * 4))
            .collect::<Result<_>>()?;
        let groups = |kernel: &Kernel, lists: &[(&wgpu::Buffer, &wgpu::Buffer)]| -> Vec<wgpu::BindGroup> {
            map.chunks
                .iter()
                .zip(lists)
                .zip(&bases)
                .map(|((chunk, (offsets, entries)), &base)| {
                    let g = &chunk.grid;
                    let uniform = gpu.uniform(
                        "gather params",
                        &GatherParams {
                            base,
                            ranked: store_base.is_some() as u32,
                            ..gather_params(count, g.mask, g.inv_cell, map.radius, false)
                        },
                    );
                    chunk_group(
                        gpu,
                        kernel,
                        &uniform,
                        chunk,
                        queries,
                        params,
                        [&self.unused, offsets, entries],
                    )
                })
                .collect()
        };
        // Pass 1: the photons per disc.
        let unused: Vec<_> = offsets.iter().map(|o| (o, &self.unused)).collect();
        let mut enc = gpu.encoder();
        for group in groups(&self.count, &unused) {
            gpu.dispatch(&mut enc, &self.count, &[&group], count, super::WORKGROUP);
        }
        gpu.submit_wait(enc)?;
        let counts =
            gpu.read_many::<u32>(&offsets.iter().map(|o| (o, count as usize)).collect::<Vec<_>>())?;
        // Offsets on the host; a chunk whose entries would not fit one binding keeps its grid.
        let mut lists: Vec<Option<(wgpu::Buffer, u64, Vec<u32>)>> = Vec::new();
        for (c, o) in counts.iter().zip(&offsets) {
            let mut at = Vec::with_capacity(c.len() + 1);
            let mut total = 0u64;
            for &n in c {
                at.push(total as u32);
                total += n as u64;
            }
            at.push(total as u32);
            let entry = std::mem::size_of::<DiscEntry>() as u64;
            if total * entry > gpu.max_binding() || total > u32::MAX as u64 {
                lists.push(None);
                continue;
            }
            gpu.queue.write_buffer(o, 0, bytemuck::cast_slice(&at));
            lists.push(Some((gpu.storage_zeroed("disc entries", total.max(1) * entry)?, total, at)));
        }
        // Pass 2: the grid positions of the photons within reach; pass 3: the entries.
        let pairs: Vec<(&wgpu::Buffer, &wgpu::Buffer)> = offsets
            .iter()
            .zip(&lists)
            .map(|(o, l)| (o, l.as_ref().map_or(&self.unused, |(e, _, _)| e)))
            .collect();
        let mut enc = gpu.encoder();
        for (group, l) in groups(&self.fill, &pairs).iter().zip(&lists) {
            if l.is_some() {
                gpu.dispatch(&mut enc, &self.fill, &[group], count, super::WORKGROUP);
                gpu.dispatch(&mut enc, &self.finish, &[group], count, super::WORKGROUP);
            }
        }
        gpu.submit_wait(enc)?;
        Ok(offsets
            .into_iter()
            .zip(lists)
            .map(|(offsets, l)| l.map(|(entries, len, host)| DiscLists { offsets, entries, len, host }))
            .collect())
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
        self.record(gpu, &mut enc, &[(map, None)], &GatherJob { queries, count, params, results: &results });
        gpu.submit_wait(enc)?;
        gpu.read(&results, count as usize)
    }
}

/// One list segment of [`SegmentLists`]: a chunk's lists for one part of a store.
struct Segment {
    /// The part it belongs to.
    part: usize,
    /// First entry in the merged buffer, and entries.
    at: u64,
    len: u64,
    /// Offsets relative to `at` (count + 1 values).
    host: Vec<u32>,
}

/// The disc lists of all parts of a store for one query buffer, in one pair of buffers, so one
/// dispatch gathers them all: `entries` holds each segment's entries after the other's, and
/// `offsets` per segment the absolute offsets of each query's (count + 1 values).
pub struct SegmentLists {
    offsets: wgpu::Buffer,
    entries: wgpu::Buffer,
    segments: Vec<Segment>,
    count: u32,
}

/// Where a segment's entries come from when the lists are put together.
enum Source<'a> {
    Fresh(&'a DiscLists),
    Kept(&'a SegmentLists, &'a Segment),
}

impl SegmentLists {
    /// The lists of every part, in part order (each built with its store slot); `None` when a
    /// chunk's lists are missing or the whole would not fit one binding.
    pub fn new(gpu: &GpuContext, parts: &[MapLists], count: u32) -> Result<Option<SegmentLists>> {
        let mut sources = Vec::new();
        for (p, lists) in parts.iter().enumerate() {
            for l in lists {
                match l {
                    Some(l) => sources.push((p, Source::Fresh(l))),
                    None => return Ok(None),
                }
            }
        }
        Self::assemble(gpu, sources, count)
    }

    /// These lists with part `part`'s replaced by `fresh` (the part re-traced).
    pub fn replace(&self, gpu: &GpuContext, part: usize, fresh: &MapLists) -> Result<Option<SegmentLists>> {
        let mut sources = Vec::new();
        let parts = self.segments.iter().map(|s| s.part).max().map_or(0, |m| m + 1).max(part + 1);
        for p in 0..parts {
            if p == part {
                for l in fresh {
                    match l {
                        Some(l) => sources.push((p, Source::Fresh(l))),
                        None => return Ok(None),
                    }
                }
            } else {
                sources
                    .extend(self.segments.iter().filter(|s| s.part == p).map(|s| (p, Source::Kept(self, s))));
            }
        }
        Self::assemble(gpu, sources, self.count)
    }

    fn assemble(gpu: &GpuContext, sources: Vec<(usize, Source)>, count: u32) -> Result<Option<SegmentLists>> {
        let entry = std::mem::size_of::<DiscEntry>() as u64;
        let total: u64 = sources
            .iter()
            .map(|(_, s)| match s {
                Source::Fresh(l) => l.len,
                Source::Kept(_, seg) => seg.len,
            })
            .sum();
        if total * entry > gpu.max_binding() || total > u32::MAX as u64 {
            return Ok(None);
        }
        let entries = gpu.storage_zeroed("segment entries", total.max(1) * entry)?;
        let mut offsets = Vec::with_capacity(sources.len() * (count as usize + 1));
        let mut segments = Vec::with_capacity(sources.len());
        let mut enc = gpu.encoder();
        let mut at = 0u64;
        for (part, source) in sources {
            let (buffer, from, len, host) = match source {
                Source::Fresh(l) => (&l.entries, 0, l.len, &l.host),
                Source::Kept(old, seg) => (&old.entries, seg.at, seg.len, &seg.host),
            };
            if len > 0 {
                enc.copy_buffer_to_buffer(buffer, from * entry, &entries, at * entry, len * entry);
            }
            offsets.extend(host.iter().map(|o| (*o as u64 + at) as u32));
            segments.push(Segment { part, at, len, host: host.clone() });
            at += len;
        }
        gpu.submit_wait(enc)?;
        let offsets = gpu.storage("segment offsets", &offsets)?;
        Ok(Some(SegmentLists { offsets, entries, segments, count }))
    }

    /// Device bytes held.
    pub fn device_bytes(&self) -> u64 {
        self.offsets.size() + self.entries.size()
    }
}
