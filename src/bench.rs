//! `gpu-reflect bench`: ray throughput on a ≥50k-triangle mesh and one photon pass (trace, grid,
//! gather per texel) on the glossy fold, timed on the adapter in use.

use crate::cpu::common::{pcg, rand};
use crate::error::Result;
use crate::gpu::gather::Gatherer;
use crate::gpu::photons::{PhotonOptions, PhotonTracer};
use crate::gpu::scene::SceneGpu;
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::GpuContext;
use crate::layout::GpuRay;
use crate::maps::ParamMaps;
use crate::scene::Scene;
use crate::synth;
use glam::Vec3;
use serde::Serialize;
use std::time::Instant;

/// Measured figures.
#[derive(Debug, Serialize)]
pub struct BenchReport {
    /// Adapter description.
    pub adapter: String,
    /// Triangles of the ray-test mesh.
    pub triangles: usize,
    /// Rays traced.
    pub rays: u32,
    /// Incoherent closest-hit rays per second (upload, trace, read-back included).
    pub rays_per_s: f64,
    /// Photon paths emitted in the photon pass.
    pub photons: u32,
    /// Photons stored.
    pub stored: u64,
    /// Chunks the pass was traced in.
    pub chunks: usize,
    /// Seconds to trace the photons and build their grids.
    pub trace_and_grid_s: f64,
    /// Seconds to gather at every texel.
    pub gather_s: f64,
    /// Texels gathered.
    pub texels: usize,
    /// Photon paths per second over the whole pass.
    pub photons_per_s: f64,
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "adapter: {}", self.adapter)?;
        writeln!(
            f,
            "rays:    {:.2} M incoherent rays/s ({} rays, {} triangles)",
            self.rays_per_s / 1e6,
            self.rays,
            self.triangles
        )?;
        writeln!(
            f,
            "photons: {} paths → {} stored in {} chunks; trace + grid {:.2} s, gather at {} texels {:.2} s; {:.2} M paths/s",
            self.photons,
            self.stored,
            self.chunks,
            self.trace_and_grid_s,
            self.texels,
            self.gather_s,
            self.photons_per_s / 1e6
        )
    }
}

/// Runs the benchmark.
pub fn run(gpu: &GpuContext, photons: u32, rays: u32) -> Result<BenchReport> {
    // Rays: random chords through a 51k-triangle closed sphere (incoherent by construction).
    let sphere = Scene::new(synth::sphere_inside(0.5, 160, 160), 64, 64);
    let sphere_gpu = SceneGpu::new(gpu, &sphere)?;
    let mut s = pcg(1);
    let mut pt = || Vec3::new(rand(&mut s), rand(&mut s), rand(&mut s)) * 0.8 - 0.4;
    let batch: Vec<GpuRay> = (0..rays)
        .map(|_| {
            let (o, t) = (pt(), pt());
            GpuRay { origin: o.into(), tmax: 1e30, dir: (t - o).normalize().into(), _pad: 0 }
        })
        .collect();
    let tracer = RayTracer::new(gpu)?;
    tracer.trace(gpu, &sphere_gpu, &batch[..batch.len().min(1000)])?; // warm-up
    let t = Instant::now();
    tracer.trace(gpu, &sphere_gpu, &batch)?;
    let rays_per_s = rays as f64 / t.elapsed().as_secs_f64();

    // Photons: the glossy fold at 256×256 texels.
    let fold = Scene::new(synth::fold(0.2, 32, 256), 256, 256);
    let fold_gpu = SceneGpu::new(gpu, &fold)?;
    let maps = ParamMaps::uniform(256, 256, [0.7, 0.6, 0.5], 0.15, 0.15);
    let params = gpu.storage("params", &maps.texels)?;
    let photon_tracer = PhotonTracer::new(gpu)?;
    let gatherer = Gatherer::new(gpu)?;
    let opts = PhotonOptions { photons, seed: 1, ..Default::default() };
    let light = Vec3::new(0.15, 0.1, 0.35);
    let t = Instant::now();
    let map = photon_tracer.trace(gpu, &fold, &fold_gpu, &params, light, Vec3::ONE, &opts)?;
    let trace_and_grid_s = t.elapsed().as_secs_f64();
    let queries = fold.texel_queries();
    let qbuf = gpu.storage("queries", &queries)?;
    let t = Instant::now();
    gatherer.gather(gpu, &map, &qbuf, queries.len() as u32, &params)?;
    let gather_s = t.elapsed().as_secs_f64();
    Ok(BenchReport {
        adapter: gpu.describe(),
        triangles: sphere.mesh.triangles.len(),
        rays,
        rays_per_s,
        photons,
        stored: map.stored,
        chunks: map.chunks.len(),
        trace_and_grid_s,
        gather_s,
        texels: fold.atlas.covered(),
        photons_per_s: photons as f64 / (trace_and_grid_s + gather_s),
    })
}
