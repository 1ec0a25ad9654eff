//! `gpu-reflect compare`: Errors of an estimate against the capture's truth maps, and its
//! re-rendered shots against the real images (Table 1: average and variance of differences in
//! 8-bit units).

use super::CaptureArg;
use anyhow::Result;
use gpu_reflect::capture::{Capture, ShotList};
use gpu_reflect::gpu::photons::PhotonOptions;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::inverse::estimate;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub capture: CaptureArg,
    /// Folder with diffuse.exr, specular.exr, roughness.exr (and status.png).
    #[arg(long)]
    pub estimate: PathBuf,
    /// JSON with `cameras`, `lights`, `shots` (paths relative to the capture) to compare instead of all shots.
    #[arg(long)]
    pub shots: Option<PathBuf>,
    /// Photon paths per light for the re-render.
    #[arg(long, default_value_t = 1_000_000, value_parser = super::photon_count)]
    pub photons: u32,
    /// Photons expected in a gather disc of the re-render (more: less noise, more blur).
    #[arg(long, default_value_t = 64.0)]
    pub gather: f32,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    let Args { capture, estimate: est, shots, photons, gather, json } = args;
    let cap = Capture::load(capture.capture)?;
    let list = shots.as_deref().map(ShotList::load).transpose()?;
    let gpu = GpuContext::new(choice)?;
    estimate::check_texture_fits(&gpu, &cap)?;
    let popts = PhotonOptions { photons, target_count: gather, ..Default::default() };
    let r = gpu_reflect::truth::compare::compare(&gpu, &cap, &est, list, &popts)?;
    if json {
        super::print_json("gpu-reflect/compare@1", &r, Some(popts.seed), Some(gpu.describe()))?;
    } else {
        let row = |name: &str, e: &gpu_reflect::truth::compare::ParamErrors| -> Result<()> {
            say!(
                    "{:<14} {:>7} | ρd RMSE {:.4} MAE {:.4} med {:>5.1}% | ρs RMSE {:.4} med {:>5.1}% | α RMSE {:.4} med {:>5.1}%",
                    name, e.texels, e.diffuse.rmse, e.diffuse.mae, e.diffuse.median_rel * 100.0,
                    e.specular.rmse, e.specular.median_rel * 100.0, e.roughness.rmse, e.roughness.median_rel * 100.0
                );
            Ok(())
        };
        match &r.params_all {
            Some(all) => {
                row("all covered", all)?;
                for (name, e) in &r.params_by_status {
                    row(name, e)?;
                }
            }
            None => say!("no truth maps in the capture: parameter errors skipped"),
        }
        if let Some((est, truth)) = r.lobes_differ {
            say!(
                "note: the estimate holds the {est} lobe and the truth the {truth} lobe: their ρs and α measure different things, so only ρd (the base's head-on albedo in both) and the re-rendered shots compare"
            );
        }
        let d = &r.images;
        say!(
            "{} shots re-rendered: average {:.3}, variance {:.3} (8-bit units), relative RMSE {:.2}%",
            r.shots,
            d.average,
            d.variance,
            d.rel_rmse * 100.0
        );
    }
    Ok(())
}
