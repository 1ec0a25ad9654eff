//! `gpu-reflect reproduce`: Run the demo's study (synthesise, plan, Methods I–III, held-out
//! relighting) on every built-in scene and write Table 1 for all of them (OUT/table1.md,
//! OUT/<scene>/...).

use super::positive_count;
use anyhow::Result;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::util::fsutil::ResultDir;
use gpu_reflect::util::guard::Inputs;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder.
    #[arg(long, default_value = "reproduce-out")]
    pub out: PathBuf,
    /// Comma-separated scenes (default: all built-in scenes).
    #[arg(long, value_delimiter = ',', value_parser = super::scene_name)]
    pub scenes: Option<Vec<String>>,
    /// Texels per side.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    pub size: u32,
    /// Image width and height in pixels (about two per texel keeps each texel's observation
    /// its own surface: at one, it blends with its neighbours' materials).
    #[arg(long, default_value_t = 48, value_parser = clap::value_parser!(u32).range(1..))]
    pub image: u32,
    /// Path-tracing samples per pixel of the synthetic images.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    /// Method III iterations.
    #[arg(long, default_value_t = 50, value_parser = positive_count)]
    pub iterations: usize,
    /// Photon paths per light and iteration.
    #[arg(long, default_value_t = 1_000_000, value_parser = super::photon_count)]
    pub photons: u32,
    /// Print every scene's demo report as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    let Args { out, scenes, size, image, spp, iterations, photons, json } = args;
    // Written beside --out and swapped in whole once every scene is done.
    let result = ResultDir::begin("--out", &out, &Inputs::new())?;
    let gpu = GpuContext::new(choice)?;
    let names: Vec<String> = match scenes {
        Some(list) => list,
        None => gpu_reflect::truth::synth::SCENES.iter().map(|s| s.to_string()).collect(),
    };
    let mut reports = Vec::new();
    for name in names {
        let mut opts = gpu_reflect::studies::demo::DemoOptions::new(false);
        opts.scene = name.clone();
        opts.synth.size = size;
        opts.synth.image = image;
        opts.synth.spp = spp;
        opts.iterations = iterations;
        opts.photons = photons;
        opts.held_out_stride = 12;
        gpu_reflect::util::progress::line(&format!("== {name}"));
        let r = gpu_reflect::studies::demo::run(&gpu, &result.path().join(&name), &opts)?;
        reports.push((name, r));
    }
    let md = gpu_reflect::studies::demo::table_markdown(&reports);
    gpu_reflect::util::fsutil::write_atomic(&result.path().join("table1.md"), md.as_bytes())?;
    result.commit()?;
    if json {
        let all: serde_json::Map<String, serde_json::Value> =
            reports.iter().map(|(n, r)| Ok((n.clone(), serde_json::to_value(r)?))).collect::<Result<_>>()?;
        super::print_json("gpu-reflect/reproduce@1", &all, None, Some(gpu.describe()))?;
        return Ok(());
    }
    say_raw!("{md}");
    say!("wrote {}", out.join("table1.md").display());
    Ok(())
}
