//! `gpu-reflect plan`: Choose the lights from the capture's candidates so nearly every texel is
//! measurable (≥1 diffuse-only and ≥2 specular observations), from geometry alone; prints Fig.
//! 4(d).

use super::PlanLimits;
use anyhow::Result;
use gpu_reflect::capture::Capture;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::inverse::estimate;
use gpu_reflect::inverse::observe::Geometry;
use gpu_reflect::inverse::plan::PlanOptions;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Capture folder.
    pub capture: PathBuf,
    /// Write the plan as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Roughness assumed when classifying observations.
    #[arg(long, default_value_t = 0.15)]
    pub alpha: f32,
    #[command(flatten)]
    pub limits: PlanLimits,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    let Args { capture, out, alpha, limits: PlanLimits { max_lights, min_gain }, json } = args;
    let cap = Capture::load(&capture)?;
    if let Some(out) = &out {
        gpu_reflect::util::guard::check_file_output("--out", out, &cap.inputs())?;
        gpu_reflect::util::fsutil::check_writable(out)?;
    }
    let gpu = GpuContext::new(choice)?;
    estimate::check_texture_fits(&gpu, &cap)?;
    let scene = estimate::load_scene(&cap)?;
    let engine = gpu_reflect::gpu::Engine::Auto.resolve(&gpu, false)?;
    let tracer = gpu_reflect::gpu::trace_rays::RayTracer::on(&gpu, engine)?;
    let scene_gpu = gpu_reflect::gpu::scene::SceneGpu::new(&gpu, &scene)?;
    let candidates = estimate::shot_lights(&cap);
    let geo = Geometry::build(&gpu, &tracer, &scene, &scene_gpu, &cap, &candidates)?;
    let opts = PlanOptions { alpha, max_lights, min_gain, ..Default::default() };
    let p = gpu_reflect::inverse::plan::plan(&scene, &cap, &geo, &candidates, &opts);
    let stamped = super::stamped_json("gpu-reflect/plan@1", &p, None, Some(gpu.describe()))?;
    if json {
        say!("{stamped}");
    } else {
        say!("{}", p.summary());
        say!("lights: {:?}", p.lights);
        for l in p.advice_lines() {
            say!("{l}");
        }
    }
    if let Some(out) = out {
        gpu_reflect::util::fsutil::write_atomic(&out, stamped.as_bytes())?;
    }
    Ok(())
}
