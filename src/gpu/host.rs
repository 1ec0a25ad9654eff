//! Where the ray and photon stages run: the [`Engine`] choice, and a photon map traced, gridded
//! and gathered on the host by the CPU twins of `trace_photons.wgsl`, `build_grid.wgsl` and
//! `gather.wgsl` (`crate::cpu`), on every core.
//!
//! Where the adapter is itself a CPU (llvmpipe), the same arithmetic compiled by rustc runs
//! faster than as WGSL under lavapipe (`gpu-reflect bench --kernels-only` measures both), so
//! [`Engine::Auto`] runs the stages there; on a GPU the device does. The paths are the
//! device's (a path's random numbers depend only on its index), so either engine gives the
//! same map but for the last bits of floating point.

use super::emit::EmissionTable;
use super::gather::COS_NORMAL;
use super::grid::GridBuilder;
use super::photons::{auto_radius, photon_params, PhotonOptions};
use super::GpuContext;
use crate::capture::Emitter;
use crate::cpu::build_grid::{build_grid, CpuGrid};
use crate::cpu::gather::gather_grid;
use crate::cpu::trace_photons::trace_photons_parallel;
use crate::error::{Error, Result};
use crate::model::layout::{GatherQuery, GatherResult, GridParams, Photon, TexelParams};
use crate::scene::Scene;
use rayon::prelude::*;
use std::time::Instant;

/// Where the ray batches and the photon maps of an estimate run (`--backend`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// The host where the adapter is a CPU (a software driver such as llvmpipe) and the maps
    /// are traced anew every pass; the adapter otherwise.
    #[default]
    Auto,
    /// The adapter, in WGSL.
    Gpu,
    /// The host, in Rust on every core.
    Cpu,
}

impl Engine {
    /// The engine that runs: `Gpu` or `Cpu`. `kept`: the maps are kept and re-weighted between
    /// passes (`--parts` > 1 or `--retrace-ess`), which only the adapter does.
    pub fn resolve(self, gpu: &GpuContext, kept: bool) -> Result<Engine> {
        match self {
            Engine::Cpu if kept => Err(Error::Argument(
                "--backend cpu traces every photon map anew each pass; kept maps (--parts above 1 or \
                 --retrace-ess) are re-weighted on the adapter only: drop those flags or use --backend gpu"
                    .into(),
            )),
            Engine::Auto if !kept && gpu.info.device_type == wgpu::DeviceType::Cpu => Ok(Engine::Cpu),
            Engine::Auto => Ok(Engine::Gpu),
            e => Ok(e),
        }
    }

    /// Its name as the flag takes it.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Auto => "auto",
            Engine::Gpu => "gpu",
            Engine::Cpu => "cpu",
        }
    }
}

/// One light's photon map on the host, with its hash grid.
pub struct HostMap {
    photons: Vec<Photon>,
    grid: CpuGrid,
    params: GridParams,
    /// Gather radius.
    pub radius: f32,
    /// Paths traced.
    pub emitted: u32,
    /// Seconds to trace.
    pub trace_s: f64,
    /// Seconds to build the grid.
    pub grid_s: f64,
}

impl HostMap {
    /// Traces the `opts.photons`-path map of `light` with the texel parameters `params`, from
    /// the surface where `table` is given (the paths that stand for the lamp's, as
    /// `PhotonTracer::trace_paths` does), else from the lamp; the radius is `opts.radius`, or
    /// picked for `opts.target_count` photons a disc.
    pub fn trace(
        scene: &Scene,
        light: &Emitter,
        table: Option<&EmissionTable>,
        params: &[TexelParams],
        opts: &PhotonOptions,
    ) -> HostMap {
        let t = Instant::now();
        let paths = table.map_or(opts.photons, |t| t.paths(opts.photons).max(1));
        let opts = PhotonOptions { photons: paths, ..opts.clone() };
        let p = photon_params(scene, light, table, &opts, 0, paths, u32::MAX);
        let words = table.map_or(&[][..], |t| &t.words);
        let photons = trace_photons_parallel(&scene.bvh, params, &p, words);
        let trace_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let radius = opts.radius.unwrap_or_else(|| {
            auto_radius(scene.area, photons.len() as f64, opts.target_count).max(scene.radius * 1e-4)
        });
        let grid_params = GridBuilder::params(photons.len() as u32, radius);
        let grid = build_grid(&photons, &grid_params);
        HostMap {
            photons,
            grid,
            params: grid_params,
            radius,
            emitted: paths,
            trace_s,
            grid_s: t.elapsed().as_secs_f64(),
        }
    }

    /// Photons stored.
    pub fn stored(&self) -> u64 {
        self.photons.len() as u64
    }

    /// The estimate at each of `queries` (as `Gatherer::gather`), on every core.
    pub fn gather(&self, queries: &[GatherQuery], params: &[TexelParams]) -> Vec<GatherResult> {
        queries
            .par_iter()
            .with_min_len(256)
            .map(|q| gather_grid(&self.photons, &self.grid, &self.params, q, params, self.radius, COS_NORMAL))
            .collect()
    }
}
