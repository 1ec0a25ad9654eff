//! `gpu-reflect demo`: The main job on a built-in capture: synthesise the glossy fold (CPU path
//! tracer), plan the lights, estimate ρd, ρs and α with Methods I, II and III, relight each
//! estimate under held-out lights and compare (Table 1).

use anyhow::Result;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::util::fsutil::ResultDir;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (report.html, report.json, capture/, estimate/, relit/, model.glb). An existing folder is replaced whole only once the new result is complete (until then it stays as it was; a failed or killed run leaves it untouched), and a second run into the same folder is refused.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Smaller images and fewer samples (for smoke tests).
    #[arg(long)]
    pub quick: bool,
    /// Print the demo's report (the table, plan, timings) as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    let Args { out, quick, json } = args;
    let result = ResultDir::begin(&out)?;
    let gpu = GpuContext::new(choice)?;
    let r = gpu_reflect::studies::demo::run(
        &gpu,
        result.path(),
        &gpu_reflect::studies::demo::DemoOptions::new(quick),
    )?;
    result.commit()?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!("lights used: {:?}", r.lights);
    println!();
    println!(
        "Table 1 — relit vs path-traced images under {} held-out shots (8-bit units):",
        r.held_out_shots
    );
    println!(
        "{:<16} {:>10} {:>10} {:>9} | {:>9} {:>9} {:>9} {:>12}",
        "method", "average", "variance", "rel RMSE", "ρd RMSE", "ρs med.%", "α med.%", "ρd@fold RMSE"
    );
    for m in &r.methods {
        println!(
            "{:<16} {:>10.3} {:>10.3} {:>8.2}% | {:>9.4} {:>9.1} {:>9.1} {:>12.4}",
            m.method,
            m.relit.average,
            m.relit.variance,
            m.relit.rel_rmse * 100.0,
            m.params.diffuse.rmse,
            m.params.specular.median_rel * 100.0,
            m.params.roughness.median_rel * 100.0,
            m.fold_band_rmse
        );
    }
    if let Some(c) = r.chosen_iteration {
        println!(
            "Method III kept iteration {} of {} (residual {:.3}%)",
            c + 1,
            r.residuals.len(),
            r.residuals[c] * 100.0
        );
    }
    println!(
        "synthesis {:.1} s (CPU path tracer), estimation {:.1} s, relighting {:.1} s on {}",
        r.seconds[0], r.seconds[1], r.seconds[2], r.adapter
    );
    println!(
        "report: {} (maps, residual curve, relit images; the numbers in report.json)",
        out.join("report.html").display()
    );
    println!(
            "next: gpu-reflect export {} --estimate {} --gltf model.glb (the same model is in {}), or estimate your own capture: gpu-reflect estimate CAPTURE --out RESULT",
            out.join("capture").display(),
            out.join("estimate").display(),
            out.join("model.glb").display()
        );
    Ok(())
}
