//! Forward rendering of shots: exact direct light plus the photon-map estimate of the indirect
//! light (boundary-corrected, `coverage.rs`), per camera pixel (GPU; a single map's photons on
//! the host where the adapter is a CPU, `inverse::photon::host`); the host adds the two.

use crate::capture::image_io::RgbImage;
use crate::capture::{Emitter, ShotList};
use crate::error::Result;
use crate::forward::coverage::disc_coverage;
use crate::gpu::emit::EmissionTable;
use crate::gpu::gather::{GatherJob, Gatherer};
use crate::gpu::host::{Engine, HostMap};
use crate::gpu::photons::{PhotonMap, PhotonOptions, PhotonTracer};
use crate::gpu::scene::SceneGpu;
use crate::gpu::shade::DirectShader;
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::GpuContext;
use crate::gpu::GpuScene;
use crate::model::layout::{GatherQuery, GatherResult, NONE};
use crate::model::maps::ParamMaps;
use crate::scene::camera::Frame;
use crate::scene::Scene;
use glam::Vec3;
use std::f32::consts::PI;

/// The compiled stages of the forward renderer.
pub struct Renderer {
    shader: DirectShader,
    /// Photon tracer (shared with the inverse methods).
    pub tracer: PhotonTracer,
    /// Gather kernel.
    pub gatherer: Gatherer,
    /// Ray batches (disc coverage of the gathers, the texels' shadow rays of paths from the
    /// surface).
    rays: RayTracer,
    /// Start photon paths on the surface where the light falls (`gpu::emit`) instead of at
    /// the lamp.
    pub from_surface: bool,
    /// Trace and gather one estimate's photon maps on the host (several estimates share a
    /// map re-weighted on the adapter).
    host: bool,
}

/// One light's photon map: on the adapter, or on the host.
enum LightMap {
    Device(PhotonMap),
    Host(HostMap),
}

impl LightMap {
    fn radius(&self) -> f32 {
        match self {
            LightMap::Device(m) => m.radius,
            LightMap::Host(m) => m.radius,
        }
    }
}

/// What to include in a rendered image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Light {
    /// Direct light only.
    Direct,
    /// Direct plus photon-mapped indirect.
    Global,
}

/// Adds the direct radiance and the indirect estimate `ρd/π·E + ρs·S` per pixel.
pub fn compose(
    direct: &[[f32; 4]],
    queries: &[GatherQuery],
    gathered: Option<&[GatherResult]>,
    maps: &ParamMaps,
) -> Vec<[f32; 3]> {
    (0..direct.len())
        .map(|i| {
            let mut l = Vec3::new(direct[i][0], direct[i][1], direct[i][2]);
            if let (Some(g), true) = (gathered, queries[i].texel != NONE) {
                let p = &maps.texels[queries[i].texel as usize];
                let e = Vec3::new(g[i].irradiance[0], g[i].irradiance[1], g[i].irradiance[2]);
                let s = Vec3::new(g[i].specular[0], g[i].specular[1], g[i].specular[2]);
                l += Vec3::from(p.rho_d) / PI * e + p.rho_s * s;
            }
            l.into()
        })
        .collect()
}

impl Renderer {
    /// Compiles the stages; rays and photons run where [`Engine::Auto`] puts them.
    pub fn new(gpu: &GpuContext) -> Result<Renderer> {
        Renderer::on(gpu, Engine::Auto)
    }

    /// Compiles the stages, with rays and photons on `engine` (`Auto`: the host where the
    /// adapter is a CPU).
    pub fn on(gpu: &GpuContext, engine: Engine) -> Result<Renderer> {
        let engine = engine.resolve(gpu, false)?;
        Ok(Renderer {
            shader: DirectShader::new(gpu)?,
            tracer: PhotonTracer::new(gpu)?,
            gatherer: Gatherer::new(gpu)?,
            rays: RayTracer::on(gpu, engine)?,
            from_surface: true,
            host: engine == Engine::Cpu,
        })
    }

    /// Renders one view under one light, with the indirect light from `indirect`'s photon map
    /// when given (its photon powers must be those of `params`, the buffer of `maps`). Its
    /// `cover` holds the view's disc coverage once it is known: it depends on the view and the
    /// map's radius only, not on the parameters, so several estimates rendered from one map
    /// share it.
    fn render_view(
        &self,
        on: GpuScene,
        (maps, params): (&ParamMaps, &wgpu::Buffer),
        frame: &Frame,
        light: &Emitter,
        indirect: Option<(&LightMap, &mut Option<Vec<f32>>)>,
    ) -> Result<RgbImage> {
        let GpuScene { gpu, scene, scene_gpu } = on;
        let (map, cover) = match indirect {
            Some((map, cover)) => (Some(map), Some(cover)),
            None => (None, None),
        };
        let mut enc = gpu.encoder();
        let view = self.shader.record(on, &mut enc, params, frame, light)?;
        let results = gpu.storage_zeroed("gather results", view.count as u64 * 32)?;
        if let Some(LightMap::Device(map)) = map {
            let job = GatherJob { queries: &view.queries, count: view.count, params, results: &results };
            self.gatherer.record(gpu, &mut enc, &[(map, None)], &job);
        }
        gpu.submit_wait(enc)?;
        let direct: Vec<[f32; 4]> = gpu.read(&view.direct, view.count as usize)?;
        let queries: Vec<GatherQuery> = gpu.read(&view.queries, view.count as usize)?;
        let gathered: Option<Vec<GatherResult>> = match map {
            Some(map) => {
                let mut g: Vec<GatherResult> = match map {
                    LightMap::Device(_) => gpu.read(&results, view.count as usize)?,
                    LightMap::Host(m) => m.gather(&queries, &maps.texels),
                };
                // Boundary correction, as the estimator applies it (coverage.rs).
                let cover = cover.expect("a coverage slot with the map");
                if cover.is_none() {
                    *cover = Some(disc_coverage(gpu, &self.rays, scene, scene_gpu, &queries, map.radius())?);
                }
                for (r, f) in g.iter_mut().zip(cover.iter().flatten()) {
                    r.irradiance = r.irradiance.map(|v| v / f);
                    r.specular = r.specular.map(|v| v / f);
                }
                Some(g)
            }
            None => None,
        };
        let pixels = compose(&direct, &queries, gathered.as_deref(), maps);
        Ok(RgbImage { width: frame.width, height: frame.height, pixels })
    }

    /// Renders every shot of `shots`; photon maps are traced once per light.
    #[expect(
        clippy::too_many_arguments,
        reason = "scene, maps, shots, mode, options and a progress callback"
    )]
    pub fn render_shots(
        &self,
        gpu: &GpuContext,
        scene: &Scene,
        maps: &ParamMaps,
        shots: &ShotList,
        mode: Light,
        opts: &PhotonOptions,
        progress: impl FnMut(usize, usize),
    ) -> Result<Vec<RgbImage>> {
        let mut each = self.render_shots_each(gpu, scene, &[maps], shots, mode, opts, progress)?;
        Ok(each.remove(0))
    }

    /// Renders every shot of `shots` under each of several parameter maps (e.g. the estimates
    /// of Methods I, II and III): per light, one photon map is traced with the last maps'
    /// parameters and re-weighted to each of the others (the same paths, their powers
    /// recomputed: common random numbers, so the images differ by the parameters, not by photon
    /// noise), and each view's disc coverage is found once. The last maps' images are those
    /// `render_shots` gives for them alone on the adapter (a renderer on the host traces one
    /// estimate's maps there; several stay on the adapter, which re-weights). `progress` counts
    /// shots × maps.
    #[expect(
        clippy::too_many_arguments,
        reason = "scene, maps, shots, mode, options and a progress callback"
    )]
    pub fn render_shots_each(
        &self,
        gpu: &GpuContext,
        scene: &Scene,
        maps: &[&ParamMaps],
        shots: &ShotList,
        mode: Light,
        opts: &PhotonOptions,
        mut progress: impl FnMut(usize, usize),
    ) -> Result<Vec<Vec<RgbImage>>> {
        let scene_gpu = SceneGpu::new(gpu, scene)?;
        let params: Vec<wgpu::Buffer> =
            maps.iter().map(|m| gpu.storage("texel params", &m.texels)).collect::<Result<_>>()?;
        let traced = maps.len() - 1;
        let mut images: Vec<Vec<Option<RgbImage>>> = vec![vec![None; shots.shots.len()]; maps.len()];
        let mut lights: Vec<usize> = shots.shots.iter().map(|s| s.light).collect();
        lights.sort_unstable();
        lights.dedup();
        let (mut done, total) = (0, shots.shots.len() * maps.len());
        for li in lights {
            let light = shots.lights[li].emitter();
            let map = match mode {
                Light::Global => {
                    let emission = match self.from_surface {
                        true => EmissionTable::traced(gpu, &self.rays, scene, &scene_gpu, &light)?,
                        false => None,
                    };
                    if self.host && maps.len() == 1 {
                        crate::util::cancel::check()?;
                        let map = HostMap::trace(scene, &light, emission.as_ref(), &maps[0].texels, opts);
                        Some(LightMap::Host(map))
                    } else {
                        let source = (&light, emission.as_ref());
                        Some(LightMap::Device(self.tracer.trace_paths(
                            GpuScene { gpu, scene, scene_gpu: &scene_gpu },
                            &params[traced],
                            source,
                            opts,
                            0..opts.photons,
                        )?))
                    }
                }
                Light::Direct => None,
            };
            let here: Vec<usize> = (0..shots.shots.len()).filter(|&i| shots.shots[i].light == li).collect();
            let mut covers: Vec<Option<Vec<f32>>> = vec![None; here.len()];
            // The traced parameters first, then each other's re-weighting.
            for k in std::iter::once(traced).chain(0..traced) {
                if let (Some(LightMap::Device(map)), true) = (&map, k != traced) {
                    let mut enc = gpu.encoder();
                    self.tracer.record_reweight(gpu, &mut enc, map, &params[k]);
                    gpu.submit_wait(enc)?;
                }
                for (&i, cover) in here.iter().zip(&mut covers) {
                    crate::util::cancel::check()?;
                    let frame = Frame::new(&shots.cameras[&shots.shots[i].camera]);
                    let on = GpuScene { gpu, scene, scene_gpu: &scene_gpu };
                    let indirect = map.as_ref().map(|m| (m, cover));
                    images[k][i] =
                        Some(self.render_view(on, (maps[k], &params[k]), &frame, &light, indirect)?);
                    done += 1;
                    progress(done, total);
                }
            }
        }
        Ok(images
            .into_iter()
            .map(|per| per.into_iter().map(|i| i.expect("every shot rendered")).collect())
            .collect())
    }
}
