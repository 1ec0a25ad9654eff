//! gpu-reflect: per-texel Ward reflectance from photographs by inverse global illumination
//! rendering, with photon tracing, BVH traversal and gathering in WGSL compute shaders.
//!
//! Data flows capture → [`scene::Scene`] (mesh, BVH, texel atlas) → GPU stages in [`gpu`]
//! (photon tracing, hash grid, gathering, direct shading) → images or parameter maps. Every
//! GPU stage has a plain CPU reference in [`cpu`].
//!
//! # Using the library
//!
//! Load a capture set ([`Capture::load`], the format in `docs/capture-format.md`), estimate its
//! reflectance ([`estimate()`], Methods I–III) and relight it ([`render()`]):
//!
//! ```
//! use gpu_reflect::{truth::synth, Capture, EstimateOptions, LightChoice};
//! # fn main() -> gpu_reflect::Result<()> {
//! // A tiny synthetic capture (the glossy fold, two shots) to stand for your own folder.
//! let dir = std::env::temp_dir().join(format!("gpu-reflect-doc-{}", std::process::id()));
//! let synth_opts = synth::SynthOptions { size: 16, image: 24, spp: 4, lights: Some(vec![0, 67]), ..Default::default() };
//! synth::write_capture("fold-glossy", &dir, &synth_opts, |_, _| {})?;
//!
//! let capture = Capture::load(&dir)?;
//! let mut opts = EstimateOptions::default(); // Method III, planned lights
//! opts.lights = gpu_reflect::inverse::estimate::LightChoice::All;
//! opts.photon.iterations = 2;
//! opts.photon.photons.photons = 20_000;
//! let outcome = gpu_reflect::estimate(&capture, &opts)?;
//! let maps = &outcome.final_estimate().maps; // ρd, ρs, α per texel
//! assert_eq!(maps.texels.len(), 16 * 16);
//!
//! // Relight every shot of the capture with the estimate.
//! let images = gpu_reflect::render(&capture, maps, &capture.shot_list(), 20_000)?;
//! assert_eq!(images.len(), capture.desc.shots.len());
//! # Ok(())
//! # }
//! ```

pub mod capture;
pub mod cpu;
mod error;
pub mod export;
pub mod forward;
pub mod gpu;
pub mod inverse;
pub mod model;
pub mod report;
pub mod scene;
pub mod studies;
pub mod truth;
pub mod util;

pub use capture::Capture;
pub use error::{Error, Result};
pub use inverse::estimate::{EstimateOptions, LightChoice, Method, Outcome};
pub use model::maps::ParamMaps;

/// Estimates the reflectance of `capture` on the preferred adapter (a discrete GPU, else
/// lavapipe; `GPU_REFLECT_ADAPTER` picks another): the whole pipeline of `gpu-reflect estimate`
/// without writing anything. `Outcome::final_estimate` holds the maps of `opts.method`.
pub fn estimate(capture: &Capture, opts: &EstimateOptions) -> Result<Outcome> {
    let gpu = gpu::GpuContext::new(&Default::default())?;
    inverse::estimate::check_texture_fits(&gpu, capture)?;
    let scene = inverse::estimate::load_scene(capture)?;
    inverse::estimate::run(&gpu, capture, &scene, opts, |line| log::info!("{line}"))
}

/// Writes what `gpu-reflect estimate` writes for `outcome` into `out`: the maps of the data
/// contract, the textures, `maps.exr`, the figures, the relighting viewer and its page, and
/// `report.json` last.
pub fn write_estimate(out: &std::path::Path, capture: &Capture, outcome: &Outcome) -> Result<()> {
    let scene = inverse::estimate::load_scene(capture)?;
    inverse::estimate::write(out, outcome, capture, &scene)
}

/// Renders `shots` (cameras, lights, shots in the capture format) of the capture's mesh with the
/// parameter maps `maps`: direct light exact, indirect light from a photon map of `photons`
/// paths per light. Returns linear RGB images in shot order.
pub fn render(
    capture: &Capture,
    maps: &ParamMaps,
    shots: &capture::ShotList,
    photons: u32,
) -> Result<Vec<capture::image_io::RgbImage>> {
    let gpu = gpu::GpuContext::new(&Default::default())?;
    inverse::estimate::check_texture_fits(&gpu, capture)?;
    let scene = inverse::estimate::load_scene(capture)?;
    let renderer = forward::render::Renderer::new(&gpu)?;
    let opts = gpu::photons::PhotonOptions { photons, ..Default::default() };
    renderer.render_shots(&gpu, &scene, maps, shots, forward::render::Light::Global, &opts, |_, _| {})
}
