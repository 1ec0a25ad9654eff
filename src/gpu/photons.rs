//! `trace_photons.wgsl`: photon maps per point light, traced in chunks that each fit one storage
//! binding, each chunk with its own hash grid (`grid.rs`), from the lamp or from the surface
//! (`emit.rs`). Gathers sum over the chunks.
//! `reweight.wgsl`: the powers of traced photons recomputed for new texel parameters, so a map
//! can follow the estimate without re-tracing its paths.

use super::context::{Kernel, Slot};
pub use super::emit::Emission;
use super::emit::EmissionTable;
use super::grid::{Grid, GridBuilder};
use super::scene::SceneGpu;
use super::{shaders, GpuContext, GpuScene};
use crate::capture::Emitter;
use crate::error::{Error, Result};
use crate::model::layout::{
    Photon, PhotonLink, PhotonParams, ReweightParams, EMIT_CONE, EMIT_DISC, EMIT_SURFACE,
};
use crate::scene::Scene;
use glam::Vec3;
use std::collections::VecDeque;
use std::time::Instant;

/// How to trace a photon map.
#[derive(Clone, Debug)]
pub struct PhotonOptions {
    /// Photon paths emitted from the light, counted as paths from the lamp (paths that start
    /// on the surface stand for them, `super::emit::EmissionTable::paths`).
    pub photons: u32,
    /// Seed of the path RNG.
    pub seed: u32,
    /// Gather radius in metres; `None` picks one for ~`target_count` photons per disc.
    pub radius: Option<f32>,
    /// Photons expected in a gather disc when the radius is picked automatically.
    pub target_count: f32,
    /// Most surface hits per path (≤ 31).
    pub max_depth: u32,
    /// Largest number of paths traced in one chunk (also bounded by the device's binding size).
    pub max_chunk_paths: u32,
    /// Photon slots per traced path in a chunk's buffer before it overflows and is split.
    pub slots_per_path: f32,
    /// Most photons one chunk may put in an average gather disc; chunks are split to stay below
    /// it, which keeps every gather loop short (llvmpipe caps loop iterations per shader).
    pub max_disc_photons: f32,
    /// Paths each shader invocation traces one after the other (path regeneration: lanes that
    /// finish a path start the next instead of idling); 0 picks for the adapter.
    pub paths_per_lane: u32,
}

impl Default for PhotonOptions {
    fn default() -> Self {
        PhotonOptions {
            photons: 1 << 20,
            seed: 1,
            radius: None,
            target_count: 64.0,
            max_depth: 24,
            max_chunk_paths: 1 << 20,
            slots_per_path: 2.0,
            max_disc_photons: 256.0,
            paths_per_lane: 0,
        }
    }
}

impl PhotonOptions {
    /// These options scaled down to a device-memory cap (`--max-device-mib`): the trace buffers
    /// of a chunk (photons and links) take at most an eighth of it. `None`: unchanged.
    pub fn within(mut self, cap: Option<u64>) -> PhotonOptions {
        if let Some(cap) = cap {
            let per_path = self.slots_per_path as f64
                * (std::mem::size_of::<Photon>() + std::mem::size_of::<PhotonLink>()) as f64;
            let paths = ((cap / 8) as f64 / per_path).max(1.0) as u32;
            if paths < self.max_chunk_paths {
                log::warn!(
                    "device-memory cap {} MiB: photon maps are traced in chunks of {paths} paths",
                    cap >> 20
                );
                self.max_chunk_paths = paths;
            }
        }
        self
    }
}

/// One traced chunk: its photons, their links and their grid.
pub struct PhotonChunk {
    /// Photons, tightly sized.
    pub photons: wgpu::Buffer,
    /// The link of each photon (same index).
    pub links: wgpu::Buffer,
    /// Number of photons.
    pub count: u32,
    /// Its hash grid.
    pub grid: Grid,
    /// Per re-weighting invocation (`PHOTONS_PER_SUM` photons): (n, ΣY, ΣY², 0) of its photons' powers Y (the mean of the
    /// channels) after the latest re-weighting.
    pub sums: wgpu::Buffer,
}

/// A photon map of one light, in chunks.
pub struct PhotonMap {
    /// Chunks, in path order.
    pub chunks: Vec<PhotonChunk>,
    /// Gather radius.
    pub radius: f32,
    /// Paths traced (from the surface: the surface paths, fewer than the lamp paths they stand for).
    pub emitted: u32,
    /// Photons stored.
    pub stored: u64,
    /// Chunks that overflowed and were split.
    pub overflows: u32,
    /// Emitted power of one path (what the powers are re-weighted from).
    pub path_power: [f32; 4],
    /// Effective sample size of the powers as traced (see `PhotonTracer::effective_sizes`).
    pub traced_ess: f64,
    /// Seconds spent tracing (kernel and read-back of the counters).
    pub trace_s: f64,
    /// Seconds spent building grids.
    pub grid_s: f64,
}

impl PhotonMap {
    /// Its chunks' re-weighting sums, as `GpuContext::read_many` reads them.
    pub fn sums_reads(&self) -> impl Iterator<Item = (&wgpu::Buffer, usize)> {
        self.chunks.iter().map(|c| (&c.sums, (c.sums.size() / 16) as usize))
    }

    /// Bytes the map holds on the device (photons, links and grids).
    pub fn device_bytes(&self) -> u64 {
        self.chunks
            .iter()
            .map(|c| {
                c.photons.size()
                    + c.links.size()
                    + c.sums.size()
                    + c.grid.cell_count.size()
                    + c.grid.cell_start.size()
                    + c.grid.sorted.size()
            })
            .sum()
    }
}

/// The re-weighting dispatches of one map, bound (see [`PhotonTracer::prepare_reweight`]).
pub struct PreparedReweight {
    groups: Vec<(wgpu::BindGroup, u32)>,
}

/// Traces and re-weights photon maps.
pub struct PhotonTracer {
    kernel: Kernel,
    /// Bound at `emit` for paths from the lamp.
    no_emission: wgpu::Buffer,
    reweight: Kernel,
    grid: GridBuilder,
    /// Trace buffers kept between calls (grown on demand).
    scratch: std::sync::Mutex<Scratch>,
}

/// The buffers a trace writes into before its photons are copied out tightly.
#[derive(Default)]
struct Scratch {
    /// Photons, links, counter; and the photon slots they hold.
    buffers: Option<(wgpu::Buffer, wgpu::Buffer, wgpu::Buffer, u32)>,
}

impl Scratch {
    /// Buffers with room for at least `capacity` photons.
    fn get(
        &mut self,
        gpu: &GpuContext,
        capacity: u32,
    ) -> Result<(&wgpu::Buffer, &wgpu::Buffer, &wgpu::Buffer)> {
        if self.buffers.as_ref().is_none_or(|b| b.3 < capacity) {
            self.buffers = None;
            let photons = gpu
                .storage_zeroed("photons (trace)", capacity as u64 * std::mem::size_of::<Photon>() as u64)?;
            let links = gpu.storage_zeroed(
                "photon links (trace)",
                capacity as u64 * std::mem::size_of::<PhotonLink>() as u64,
            )?;
            let counter = gpu.storage_zeroed("photon counter", 8)?;
            self.buffers = Some((photons, links, counter, capacity));
        }
        let b = self.buffers.as_ref().expect("just made");
        Ok((&b.0, &b.1, &b.2))
    }
}

/// The uniforms of a chunk (shared with the CPU reference): paths from the lamp, or (with a
/// table) from the surface.
pub fn photon_params(
    scene: &Scene,
    light: &Emitter,
    emission: Option<&EmissionTable>,
    opts: &PhotonOptions,
    first_path: u32,
    count: u32,
    capacity: u32,
) -> PhotonParams {
    let n = opts.photons.max(1) as f32;
    // A point light: I·Ω over the cone's solid angle; a directional light: E·A over the disc
    // of the bounding sphere seen from the light (capture-format.md, Lights). From the
    // surface: I (or E) times the table's Σ area × bound.
    let (light_pos, power, axis) = match (*light, emission) {
        (Emitter::Point { position, intensity }, Some(t)) => {
            (position.extend(1.0), intensity * (t.total / n as f64) as f32, Vec3::Z.extend(EMIT_SURFACE))
        }
        (Emitter::Directional { direction, irradiance }, Some(t)) => {
            (Vec3::ZERO.extend(0.0), irradiance * (t.total / n as f64) as f32, direction.extend(EMIT_SURFACE))
        }
        (Emitter::Point { position, intensity }, None) => {
            let em = Emission::toward(position, scene.center, scene.radius);
            (position.extend(em.one_minus_cos), intensity * em.solid_angle() / n, em.axis.extend(EMIT_CONE))
        }
        (Emitter::Directional { direction, irradiance }, None) => {
            let area = std::f32::consts::PI * scene.radius * scene.radius;
            (direction.extend(0.0), irradiance * area / n, direction.extend(EMIT_DISC))
        }
    };
    PhotonParams {
        light_pos: light_pos.into(),
        power: power.extend(0.0).into(),
        bound: scene.center.extend(scene.radius).into(),
        axis: axis.into(),
        count,
        first_path,
        seed: opts.seed,
        capacity,
        tex_w: scene.tex_w(),
        tex_h: scene.tex_h(),
        max_depth: opts.max_depth.min(31),
        paths_per_lane: opts.paths_per_lane.max(1),
        eps: scene.eps,
        emit_triangles: emission.map_or(0, |t| t.triangles),
        ..Default::default()
    }
}

/// Paths per shader invocation: `asked`, or (0) 16 on a CPU adapter, whose few threads each run
/// 8 lanes in step (lavapipe), and 1 on a GPU, which wants as many invocations as it can get.
pub fn paths_per_lane(gpu: &GpuContext, asked: u32) -> u32 {
    match asked {
        0 if gpu.info.device_type == wgpu::DeviceType::Cpu => 16,
        0 => 1,
        n => n,
    }
}

/// The automatic gather radius: `target` photons expected in a disc when `stored` photons
/// spread over `area`.
pub fn auto_radius(area: f32, stored: f64, target: f32) -> f32 {
    ((target as f64 * area as f64) / (std::f64::consts::PI * stored.max(1.0))).sqrt() as f32
}

use crate::cpu::reweight::effective_size_of_sums;

/// Photons per re-weighting sum (`PHOTONS_PER_SUM` in `reweight.wgsl`).
pub const PHOTONS_PER_SUM: u32 = 16;

/// [`effective_size_of_sums`] of the re-weighting sums (n, ΣY, ΣY², 0).
pub fn effective_size_of<'a>(sums: impl IntoIterator<Item = &'a [f32; 4]>) -> f64 {
    let (mut n, mut sy, mut syy) = (0f64, 0f64, 0f64);
    for s in sums {
        n += s[0] as f64;
        sy += s[1] as f64;
        syy += s[2] as f64;
    }
    effective_size_of_sums(n, sy, syy)
}

/// An effective sample size relative to `traced`, the map's as traced: photon powers differ by
/// nature (colour, depth); re-weighting far from the tracing parameters makes them differ more.
pub fn relative_ess(ess: f64, traced: f64) -> f64 {
    ess / traced.max(1e-12)
}

/// The path ranges `(first, count)` that cover `first..first + count` in pieces of `part`.
fn ranges(first: u32, count: u32, part: u32) -> impl Iterator<Item = (u32, u32)> {
    let end = first + count;
    (first..end).step_by(part.max(1) as usize).map(move |f| (f, part.max(1).min(end - f)))
}

/// How far a chunk's average gather disc may exceed `max_disc_photons` before the chunk is
/// split: a map whose radius was picked for exactly the cap (relighting's 256 photons per
/// disc) lands on it up to rounding, and a plain `ceil` then re-traced every other such map
/// whole in two chunks (a decision a last bit could flip, and 1.5× the relighting's tracing).
const DISC_MARGIN: f64 = 1e-3;

/// Chunks a traced chunk whose average gather disc holds `disc` photons is split into, so that
/// each stays within `max` ([`DISC_MARGIN`] over it is within).
fn disc_parts(disc: f64, max: f32) -> u32 {
    (disc / (max as f64 * (1.0 + DISC_MARGIN))).ceil().max(1.0) as u32
}

/// Puts `first..first + count` back at the front of `queue` as `parts` chunks, in path order.
fn requeue_split(queue: &mut VecDeque<(u32, u32)>, first: u32, count: u32, parts: u32) {
    let part = count.div_ceil(parts.clamp(1, count.max(1)));
    let pieces: Vec<(u32, u32)> = ranges(first, count, part).collect();
    for piece in pieces.into_iter().rev() {
        queue.push_front(piece);
    }
}

impl PhotonTracer {
    /// Compiles the stage and the grid builder.
    pub fn new(gpu: &GpuContext) -> Result<PhotonTracer> {
        let kernel = gpu.scene_kernel(
            "trace_photons",
            shaders::TRACE_PHOTONS,
            "main",
            &[Slot::Params, Slot::Read, Slot::ReadWrite, Slot::ReadWrite, Slot::ReadWrite, Slot::Read],
        )?;
        let no_emission = gpu.storage("no emission table", &[0u32; 4])?;
        let module = gpu.module("reweight", &[shaders::COMMON, shaders::REWEIGHT])?;
        let reweight = gpu.kernel(
            "reweight",
            &module,
            "main",
            &[Slot::Params, Slot::Read, Slot::ReadWrite, Slot::Read, Slot::ReadWrite],
            false,
        )?;
        Ok(PhotonTracer {
            kernel,
            no_emission,
            reweight,
            grid: GridBuilder::new(gpu)?,
            scratch: Default::default(),
        })
    }

    /// Recomputes the powers of every photon of `map` for the texel parameters in `params`
    /// (the positions, and so the grids, stay), and the sums `effective_sizes` reads. Records
    /// into `enc`.
    pub fn record_reweight(
        &self,
        gpu: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        map: &PhotonMap,
        params: &wgpu::Buffer,
    ) {
        self.record_prepared(gpu, enc, &[&self.prepare_reweight(gpu, map, params)]);
    }

    /// The dispatches of [`PhotonTracer::record_reweight`], bound once: recording them again
    /// re-weights to whatever `params` then holds.
    pub fn prepare_reweight(
        &self,
        gpu: &GpuContext,
        map: &PhotonMap,
        params: &wgpu::Buffer,
    ) -> PreparedReweight {
        let groups = map
            .chunks
            .iter()
            .filter(|c| c.count > 0)
            .map(|chunk| (self.reweight_group(gpu, map.path_power, chunk, params, false), chunk.count))
            .collect();
        PreparedReweight { groups }
    }

    /// The re-weighting of `count` photon slots in `photons` and `links` (a photon store's, gaps
    /// skipped), summing into `sums`: one dispatch.
    pub fn prepare_slots_reweight(
        &self,
        gpu: &GpuContext,
        path_power: [f32; 4],
        count: u32,
        params: &wgpu::Buffer,
        [photons, links, sums]: [&wgpu::Buffer; 3],
    ) -> PreparedReweight {
        let uniform = gpu
            .uniform("reweight params", &ReweightParams { power: path_power, count, ..Default::default() });
        let group = gpu.bind(&self.reweight, &[&uniform, params, photons, links, sums]);
        PreparedReweight { groups: vec![(group, count)] }
    }

    /// Records prepared re-weightings into `enc`, in one compute pass.
    pub fn record_prepared(
        &self,
        gpu: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        prepared: &[&PreparedReweight],
    ) {
        let mut pass = gpu.pass(enc);
        for (group, count) in prepared.iter().flat_map(|p| &p.groups) {
            gpu.dispatch_in(
                &mut pass,
                &self.reweight,
                &[group],
                count.div_ceil(PHOTONS_PER_SUM),
                super::WORKGROUP,
            );
        }
    }

    fn reweight_group(
        &self,
        gpu: &GpuContext,
        power: [f32; 4],
        chunk: &PhotonChunk,
        params: &wgpu::Buffer,
        snapshot: bool,
    ) -> wgpu::BindGroup {
        let uniform = gpu.uniform(
            "reweight params",
            &ReweightParams { power, count: chunk.count, snapshot: snapshot as u32, ..Default::default() },
        );
        gpu.bind(&self.reweight, &[&uniform, params, &chunk.photons, &chunk.links, &chunk.sums])
    }

    /// The effective sample size of each map's photon powers after its latest re-weighting (or
    /// trace), as a fraction of its photons: (ΣY)² / (n ΣY²). A map re-weighted far from its
    /// tracing parameters has a few photons carrying much of the power, and this falls below
    /// the map's `traced_ess`.
    pub fn effective_sizes(&self, gpu: &GpuContext, maps: &[&PhotonMap]) -> Result<Vec<f64>> {
        let chunks: Vec<(&wgpu::Buffer, usize)> = maps.iter().flat_map(|m| m.sums_reads()).collect();
        let sums = gpu.read_many::<[f32; 4]>(&chunks)?;
        let mut sums = sums.iter();
        Ok(maps.iter().map(|m| effective_size_of(sums.by_ref().take(m.chunks.len()).flatten())).collect())
    }

    /// Traces the photon map of one light with texel parameters `params` (a `TexelParams` buffer),
    /// its paths from the lamp.
    pub fn trace(
        &self,
        gpu: &GpuContext,
        scene: &Scene,
        scene_gpu: &SceneGpu,
        params: &wgpu::Buffer,
        light: &Emitter,
        opts: &PhotonOptions,
    ) -> Result<PhotonMap> {
        self.trace_paths(GpuScene { gpu, scene, scene_gpu }, params, (light, None), opts, 0..opts.photons)
    }

    /// Traces the paths `paths` of the `opts.photons`-path map of one light: a part of the map,
    /// with the power of every path as in the whole map (parts gather together to the whole).
    /// With an emission table the paths start on the surface (`super::emit`), else at the lamp;
    /// `opts.photons` and `paths` count lamp paths either way.
    pub fn trace_paths(
        &self,
        on: GpuScene,
        params: &wgpu::Buffer,
        (light, table): (&Emitter, Option<&EmissionTable>),
        opts: &PhotonOptions,
        paths: std::ops::Range<u32>,
    ) -> Result<PhotonMap> {
        let GpuScene { gpu, scene, scene_gpu } = on;
        let uploaded = table.map(|t| gpu.storage("emission table", &t.words)).transpose()?;
        let emit = uploaded.as_ref().unwrap_or(&self.no_emission);
        // From the surface: the paths that stand for these lamp paths (`EmissionTable::paths`).
        let (photons, paths) = match table {
            Some(t) => (t.paths(opts.photons).max(1), t.paths(paths.start)..t.paths(paths.end)),
            None => (opts.photons, paths),
        };
        let opts = &PhotonOptions {
            photons,
            paths_per_lane: paths_per_lane(gpu, opts.paths_per_lane),
            ..opts.clone()
        };
        let photon_size = std::mem::size_of::<Photon>() as u64;
        let max_slots = (gpu.max_binding() / photon_size).min(1 << 24) as u32;
        let paths = paths.start.min(opts.photons)..paths.end.min(opts.photons);
        let chunk_paths = opts
            .max_chunk_paths
            .max(1)
            .min((max_slots as f32 / opts.slots_per_path) as u32)
            .min(paths.len() as u32)
            .max(1);
        let capacity = ((chunk_paths as f32 * opts.slots_per_path) as u32).clamp(1, max_slots);
        let link_size = std::mem::size_of::<PhotonLink>() as u64;
        let mut scratch = self.scratch.lock().expect("photon scratch");
        let (work, work_links, counter) = scratch.get(gpu, capacity)?;
        let mut queue: VecDeque<(u32, u32)> = ranges(paths.start, paths.len() as u32, chunk_paths).collect();
        let mut map = PhotonMap {
            chunks: Vec::new(),
            radius: opts.radius.unwrap_or(0.0),
            emitted: paths.len() as u32,
            stored: 0,
            overflows: 0,
            path_power: photon_params(scene, light, table, opts, 0, 0, 0).power,
            traced_ess: 1.0,
            trace_s: 0.0,
            grid_s: 0.0,
        };
        while let Some((first, count)) = queue.pop_front() {
            let t0 = Instant::now();
            let uniform = gpu
                .uniform("photon params", &photon_params(scene, light, table, opts, first, count, capacity));
            let group = gpu.bind(&self.kernel, &[&uniform, params, work, counter, work_links, emit]);
            let mut enc = gpu.encoder();
            enc.clear_buffer(counter, 0, None);
            let lanes = count.div_ceil(opts.paths_per_lane);
            gpu.dispatch_scene(&mut enc, &self.kernel, &group, scene_gpu, lanes, super::WORKGROUP)?;
            gpu.submit_wait(enc)?;
            let c = gpu.read::<u32>(counter, 2)?;
            map.trace_s += t0.elapsed().as_secs_f64();
            if c[1] != 0 {
                if count == 1 {
                    return Err(Error::Limits(format!(
                        "one photon path stored more than {capacity} photons; raise slots_per_path"
                    )));
                }
                map.overflows += 1;
                log::debug!("photon chunk at {first} overflowed ({} > {capacity}); splitting", c[0]);
                requeue_split(&mut queue, first, count, 2);
                continue;
            }
            let stored = c[0];
            if map.radius == 0.0 {
                // Extrapolate the density of this chunk to the whole map.
                let expected = stored as f64 * opts.photons as f64 / count as f64;
                map.radius = auto_radius(scene.area, expected, opts.target_count).max(scene.radius * 1e-4);
            }
            let disc = stored as f64 * std::f64::consts::PI * (map.radius as f64).powi(2) / scene.area as f64;
            let parts = disc_parts(disc, opts.max_disc_photons);
            if parts > 1 && count > 1 {
                // Too dense for short gather loops: trace this range again in smaller chunks.
                requeue_split(&mut queue, first, count, parts);
                continue;
            }
            let t0 = Instant::now();
            map.stored += stored as u64;
            let tight = gpu.storage_zeroed("photons", stored as u64 * photon_size)?;
            let links = gpu.storage_zeroed("photon links", stored as u64 * link_size)?;
            let sums =
                gpu.storage_zeroed("re-weighting sums", stored.div_ceil(PHOTONS_PER_SUM) as u64 * 16)?;
            let mut enc = gpu.encoder();
            if stored > 0 {
                enc.copy_buffer_to_buffer(work, 0, &tight, 0, stored as u64 * photon_size);
                enc.copy_buffer_to_buffer(work_links, 0, &links, 0, stored as u64 * link_size);
            }
            gpu.submit_wait(enc)?;
            let grid = self.grid.build(gpu, &tight, stored, map.radius)?;
            let chunk = PhotonChunk { photons: tight, links, count: stored, grid, sums };
            if stored > 0 {
                let mut enc = gpu.encoder();
                let group = self.reweight_group(gpu, map.path_power, &chunk, params, true);
                gpu.dispatch(
                    &mut enc,
                    &self.reweight,
                    &[&group],
                    stored.div_ceil(PHOTONS_PER_SUM),
                    super::WORKGROUP,
                );
                gpu.submit_wait(enc)?;
            }
            map.chunks.push(chunk);
            map.grid_s += t0.elapsed().as_secs_f64();
        }
        map.traced_ess = self.effective_sizes(gpu, &[&map])?[0];
        Ok(map)
    }
}

#[cfg(test)]
mod tests {
    use super::{auto_radius, disc_parts};

    #[test]
    fn a_map_picked_for_the_disc_cap_is_not_split_by_rounding() {
        // Relighting's settings: the radius picked for 256 photons per disc, the cap 256.
        for stored in [177_157u32, 575_232, 666_474, 1_000_003] {
            let (area, target) = (0.0321f32, 256.0f32);
            let r = auto_radius(area, stored as f64, target) as f64;
            let disc = stored as f64 * std::f64::consts::PI * r * r / area as f64;
            assert!((disc / target as f64 - 1.0).abs() < 1e-5, "{disc}");
            assert_eq!(disc_parts(disc, target), 1, "{stored} photons: disc {disc}");
        }
        assert_eq!(disc_parts(256.00002, 256.0), 1);
        assert_eq!(disc_parts(256.0 * 1.01, 256.0), 2);
        assert_eq!(disc_parts(600.0, 256.0), 3);
        assert_eq!(disc_parts(100.0, 256.0), 1);
        assert_eq!(disc_parts(0.0, 256.0), 1);
    }
}
