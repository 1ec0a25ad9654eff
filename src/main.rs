//! The `gpu-reflect` command line.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use gpu_reflect::capture::{image_io, mesh::Mesh, Capture, ShotList};
use gpu_reflect::gpu::photons::PhotonOptions;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::maps::ParamMaps;
use gpu_reflect::render::{Light, Renderer};
use gpu_reflect::scene::Scene;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "gpu-reflect",
    version,
    about = "Per-texel reflectance by inverse global illumination rendering on the GPU"
)]
struct Cli {
    /// Adapter to use (substring of its name); also GPU_REFLECT_ADAPTER or WGPU_ADAPTER_NAME.
    #[arg(long, global = true)]
    adapter: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the adapter, driver, backend, device type and the limits gpu-reflect relies on.
    ///
    /// Example: gpu-reflect info
    Info,
    /// Render every shot of a capture (or of a shot list) with given parameter maps.
    ///
    /// Example: gpu-reflect render --capture demo/capture --params demo/capture/truth --out relit
    Render {
        /// Capture folder (capture.json, mesh).
        #[arg(long)]
        capture: PathBuf,
        /// Folder with diffuse.exr, specular.exr, roughness.exr.
        #[arg(long)]
        params: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// JSON with `cameras`, `lights`, `shots` to render instead of the capture's shots.
        #[arg(long)]
        shots: Option<PathBuf>,
        /// Photon paths per light.
        #[arg(long, default_value_t = 1_000_000)]
        photons: u32,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u32,
        /// Direct light only (no photon map).
        #[arg(long)]
        direct_only: bool,
    },
    /// The main job on a built-in capture: synthesise the glossy fold, re-render it on the GPU, compare.
    ///
    /// Example: gpu-reflect demo --out demo-out
    Demo {
        /// Output folder (capture, relit previews, report.json).
        #[arg(long, default_value = "demo-out")]
        out: PathBuf,
        /// Smaller images and fewer samples (for smoke tests).
        #[arg(long)]
        quick: bool,
    },
    /// Write a synthetic capture set of a built-in scene (images path-traced on the CPU).
    ///
    /// Example: gpu-reflect synth fold-glossy --out fold
    Synth {
        /// fold-diffuse or fold-glossy.
        scene: String,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Texels per side.
        #[arg(long, default_value_t = 64)]
        size: u32,
        /// Image size in pixels.
        #[arg(long, default_value_t = 64)]
        image: u32,
        /// Path-tracing samples per pixel.
        #[arg(long, default_value_t = 64)]
        spp: u32,
        /// Relative Gaussian noise per pixel.
        #[arg(long, default_value_t = 0.0)]
        noise: f32,
    },
    /// Measure ray and photon throughput on this adapter.
    ///
    /// Example: gpu-reflect bench --json
    Bench {
        /// Photon paths in the photon pass.
        #[arg(long, default_value_t = 2_000_000)]
        photons: u32,
        /// Incoherent rays traced against the 51k-triangle mesh.
        #[arg(long, default_value_t = 1_000_000)]
        rays: u32,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> Result<()> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let choice = AdapterChoice { name: cli.adapter.clone() };
    match cli.command {
        Command::Info => {
            let gpu = GpuContext::new(&choice)?;
            let i = &gpu.info;
            println!("adapter:      {}", i.name);
            println!("backend:      {:?}", i.backend);
            println!("device type:  {:?}", i.device_type);
            println!("driver:       {} ({})", i.driver, i.driver_info);
            let l = &gpu.limits;
            println!("max storage buffer binding: {} MiB", l.max_storage_buffer_binding_size >> 20);
            println!("max buffer size:            {} MiB", l.max_buffer_size >> 20);
            println!("max storage buffers/stage:  {}", l.max_storage_buffers_per_shader_stage);
            println!("max workgroup storage:      {} KiB", l.max_compute_workgroup_storage_size >> 10);
            println!("max invocations/workgroup:  {}", l.max_compute_invocations_per_workgroup);
            println!("max workgroups/dimension:   {}", l.max_compute_workgroups_per_dimension);
            let others: Vec<String> = GpuContext::adapters().iter().map(|a| a.get_info().name).collect();
            println!("adapters:     {others:?}");
        }
        Command::Render { capture, params, out, shots, photons, seed, direct_only } => {
            let cap = Capture::load(&capture)?;
            let mesh = Mesh::load_obj(&cap.path(&cap.desc.mesh))?;
            let tex = cap.desc.texture;
            let scene = Scene::new(mesh, tex.width, tex.height);
            let maps = ParamMaps::load(&params, tex.width, tex.height)?;
            let list = match &shots {
                Some(f) => ShotList::load(f)?,
                None => cap.shot_list(),
            };
            let gpu = GpuContext::new(&choice)?;
            let renderer = Renderer::new(&gpu)?;
            let opts = PhotonOptions { photons, seed, ..Default::default() };
            let mode = if direct_only { Light::Direct } else { Light::Global };
            let images = renderer.render_shots(&gpu, &scene, &maps, &list, mode, &opts, |done, total| {
                eprint!("\rrendering shot {done}/{total}");
            })?;
            eprintln!();
            for (shot, img) in list.shots.iter().zip(&images) {
                let name = std::path::Path::new(&shot.image)
                    .file_name()
                    .with_context(|| format!("shot image \"{}\" has no file name", shot.image))?;
                let exr = out.join(name).with_extension("exr");
                image_io::write_rgb_exr(&exr, img)?;
                image_io::write_srgb_png(&exr.with_extension("png"), img, image_io::auto_exposure(img))?;
            }
            println!("wrote {} images to {}", images.len(), out.display());
        }
        Command::Demo { out, quick } => {
            let gpu = GpuContext::new(&choice)?;
            let r = gpu_reflect::demo::run(&gpu, &out, quick)?;
            println!(
                "Real (path-traced) vs synthetic (GPU re-render from the truth maps), {} shots, lit pixels:",
                r.shots
            );
            println!("{:<34} {:>12} {:>12} {:>10}", "model", "avg (8-bit)", "var (8-bit)", "rel RMSE");
            for (name, d) in [("local (direct only)", &r.local), ("global (photon-mapped)", &r.global)] {
                println!(
                    "{:<34} {:>12.3} {:>12.3} {:>9.2}%",
                    name,
                    d.average,
                    d.variance,
                    d.rel_rmse * 100.0
                );
            }
            println!(
                "synthesis {:.1} s (CPU path tracer), GPU rendering {:.1} s on {}",
                r.seconds[0], r.seconds[1], r.adapter
            );
            println!("report: {}", out.join("report.json").display());
        }
        Command::Synth { scene, out, size, image, spp, noise } => {
            let opts = gpu_reflect::synth::SynthOptions { size, image, spp, noise, seed: 1 };
            gpu_reflect::synth::write_capture(&scene, &out, &opts, |d, n| eprint!("\rshot {d}/{n}"))?;
            eprintln!();
            println!("wrote capture set {}", out.display());
        }
        Command::Bench { photons, rays, json } => {
            let gpu = GpuContext::new(&choice)?;
            let report = gpu_reflect::bench::run(&gpu, photons, rays)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!("{report}");
            }
        }
    }
    Ok(())
}
