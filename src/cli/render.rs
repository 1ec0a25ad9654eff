//! `gpu-reflect render`: Render every shot of a capture (or of a shot list) with given parameter
//! maps.

use super::{CaptureArg, PathsFrom};
use anyhow::{Context, Result};
use gpu_reflect::capture::{image_io, Capture, ShotList};
use gpu_reflect::forward::render::{Light, Renderer};
use gpu_reflect::gpu::photons::PhotonOptions;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::inverse::estimate;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::util::fsutil::ResultDir;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub capture: CaptureArg,
    /// Folder with diffuse.exr, specular.exr, roughness.exr.
    #[arg(long)]
    pub params: PathBuf,
    /// Output folder. It must not be, hold or lie inside an input. An existing folder is replaced only if gpu-reflect made it (or it is empty), and only once the new result is complete (a failed or killed run leaves it untouched); a second run into the same folder is refused.
    #[arg(long)]
    pub out: PathBuf,
    /// JSON with `cameras`, `lights`, `shots` to render instead of the capture's shots.
    #[arg(long)]
    pub shots: Option<PathBuf>,
    /// Photon paths per light.
    #[arg(long, default_value_t = 1_000_000, value_parser = super::photon_count)]
    pub photons: u32,
    /// Where the photon paths start: on the surface, where the light falls, or at the lamp
    /// (the same maps in expectation).
    #[arg(long, value_enum, default_value_t = PathsFrom::Surface)]
    pub paths_from: PathsFrom,
    /// Photons expected in a gather disc (the radius follows): more is less noise and more
    /// blur of the indirect light.
    #[arg(long, default_value_t = 64.0)]
    pub gather: f32,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u32,
    /// Direct light only (no photon map).
    #[arg(long)]
    pub direct_only: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    let Args { capture, params, out, shots, photons, paths_from, gather, seed, direct_only } = args;
    let cap = Capture::load(capture.capture)?;
    let mut inputs = cap.inputs().with(&params, "the parameter maps (--params)");
    if let Some(f) = &shots {
        inputs.add(f, "the shot list (--shots)");
    }
    let result = ResultDir::begin("--out", &out, &inputs)?;
    let gpu = GpuContext::new(choice)?;
    estimate::check_texture_fits(&gpu, &cap)?;
    let scene = estimate::load_scene(&cap)?;
    let tex = cap.desc.texture;
    let maps = ParamMaps::load(&params, tex.width, tex.height)?;
    let list = match &shots {
        Some(f) => ShotList::load(f)?,
        None => cap.shot_list(),
    };
    let mut renderer = Renderer::new(&gpu)?;
    renderer.from_surface = paths_from == PathsFrom::Surface;
    let opts = PhotonOptions { photons, seed, target_count: gather, ..Default::default() }
        .within(gpu.max_device_bytes);
    let mode = if direct_only { Light::Direct } else { Light::Global };
    let images = renderer.render_shots(
        &gpu,
        &scene,
        &maps,
        &list,
        mode,
        &opts,
        gpu_reflect::util::progress::counter("rendering shot"),
    )?;
    for (shot, img) in list.shots.iter().zip(&images) {
        let name = std::path::Path::new(&shot.image)
            .file_name()
            .with_context(|| format!("shot image \"{}\" has no file name", shot.image))?;
        let exr = result.path().join(name).with_extension("exr");
        image_io::write_rgb_exr(&exr, img)?;
        image_io::write_srgb_png(&exr.with_extension("png"), img, image_io::auto_exposure(img))?;
    }
    result.commit()?;
    say!("wrote {} images to {}", images.len(), out.display());
    Ok(())
}
