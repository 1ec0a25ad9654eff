//! `gpu-reflect synth`: Write a synthetic capture set of a built-in scene (images path-traced on
//! the CPU).

use super::non_negative;
use anyhow::Result;
use gpu_reflect::util::fsutil::ResultDir;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// fold-diffuse, fold-glossy, corner, box (15 patches), duck, pig, or the real-capture look-alikes: ball and ball-directional (Ward), plastic-ball (a coated rough plastic, which Ward does not fit and `--lobe ggx` does, with clipped highlights, mixed silhouette pixels and sensor noise); fold-plastic (the glossy fold in one coated rough plastic: interreflections of a GGX lobe with Fresnel).
    #[arg(value_parser = super::scene_name)]
    pub scene: String,
    /// Output folder. It must not be, hold or lie inside an input. An existing folder is replaced only if gpu-reflect made it (or it is empty), and only once the new result is complete (a failed or killed run leaves it untouched); a second run into the same folder is refused.
    #[arg(long)]
    pub out: PathBuf,
    /// Texels per side.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    pub size: u32,
    /// Image size in pixels.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    pub image: u32,
    /// Path-tracing samples per pixel.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    /// Relative Gaussian noise per pixel.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
    pub noise: f32,
    /// Write PNG images instead of EXR: 8 (sRGB curve) or 16 (linear); lights are scaled so
    /// the brightest pixel fits [0, 1].
    #[arg(long)]
    pub png: Option<u8>,
    /// Only the shots of these lights, as indices into the rig that `capture.json` lists
    /// (every station's lights in turn), comma-separated; the other shots are left out of
    /// `capture.json` and not rendered. Default: every shot.
    #[arg(long, value_delimiter = ',')]
    pub lights: Option<Vec<usize>>,
    /// Shoot the scene with the cameras and lights of this capture set instead of the scene's own
    /// (e.g. `--rig ../shared/real/diligent-ball`: the object in a real capture's rig). Its
    /// cameras keep their image size; `--image` is then not used.
    #[arg(long, value_name = "CAPTURE")]
    pub rig: Option<PathBuf>,
    /// Fine relief that the written mesh lacks, in degrees: the images are rendered with the
    /// shading normals turned by up to this angle in smooth bumps, `mesh.obj` keeps the smooth
    /// ones, and the truth's normal.exr holds the turned ones (`estimate --normals` finds them;
    /// `compare` scores them).
    #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
    pub relief: f32,
}

/// Runs it and prints its output.
pub fn run(args: Args) -> Result<()> {
    let Args { scene, out, size, image, spp, noise, png, lights, rig, relief } = args;
    let images = match png {
        None => gpu_reflect::truth::synth::ImageKind::Exr,
        Some(8) => gpu_reflect::truth::synth::ImageKind::Png8,
        Some(16) => gpu_reflect::truth::synth::ImageKind::Png16,
        Some(b) => anyhow::bail!("--png {b}: use 8 (sRGB) or 16 (linear)"),
    };
    let inputs = match &rig {
        Some(r) => gpu_reflect::Capture::load(r)?.inputs(),
        None => gpu_reflect::util::guard::Inputs::new(),
    };
    let opts = gpu_reflect::truth::synth::SynthOptions {
        size,
        image,
        spp,
        noise,
        seed: 1,
        images,
        lights,
        rig,
        relief: relief.to_radians(),
        ..Default::default()
    };
    let result = ResultDir::begin("--out", &out, &inputs)?;
    gpu_reflect::truth::synth::write_capture(
        &scene,
        result.path(),
        &opts,
        gpu_reflect::util::progress::counter("shot"),
    )?;
    result.commit()?;
    say!("wrote capture set {}", out.display());
    Ok(())
}
