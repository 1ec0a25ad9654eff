//! `gpu-reflect demo`: The main job on a built-in capture: synthesise the glossy fold (CPU path
//! tracer), plan the lights, estimate ρd, ρs and α with Methods I, II and III, relight each
//! estimate under held-out lights and compare (Table 1).

use anyhow::Result;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::util::fsutil::ResultDir;
use gpu_reflect::util::guard::Inputs;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (report.html, report.json, capture/, estimate/, relit/, model.glb). It must not be, hold or lie inside an input. An existing folder is replaced only if gpu-reflect made it (or it is empty), and only once the new result is complete (a failed or killed run leaves it untouched); a second run into the same folder is refused.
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
    let result = ResultDir::begin("--out", &out, &Inputs::new())?;
    let gpu = GpuContext::new(choice)?;
    let r = gpu_reflect::studies::demo::run(
        &gpu,
        result.path(),
        &gpu_reflect::studies::demo::DemoOptions::new(quick),
    )?;
    result.commit()?;
    if json {
        say!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    say!("lights used: {:?}", r.lights);
    say!("");
    say!("Table 1 — relit vs path-traced images under {} held-out shots (8-bit units):", r.held_out_shots);
    say!(
        "{:<16} {:>10} {:>10} {:>9} | {:>9} {:>9} {:>9} {:>12}",
        "method",
        "average",
        "variance",
        "rel RMSE",
        "ρd RMSE",
        "ρs med.%",
        "α med.%",
        "ρd@fold RMSE"
    );
    for m in &r.methods {
        say!(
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
        say!(
            "Method III kept iteration {} of {} (residual {:.3}%)",
            c + 1,
            r.residuals.len(),
            r.residuals[c] * 100.0
        );
    }
    say!(
        "synthesis {:.1} s (CPU path tracer), estimation {:.1} s, relighting {:.1} s on {}",
        r.seconds[0],
        r.seconds[1],
        r.seconds[2],
        r.adapter
    );
    say!(
        "report: {} (maps, residual curve, relit images; the numbers in report.json)",
        out.join("report.html").display()
    );
    say!(
            "next: gpu-reflect export {} --estimate {} --gltf model.glb (the same model is in {}), or estimate your own capture: gpu-reflect estimate CAPTURE --out RESULT",
            out.join("capture").display(),
            out.join("estimate").display(),
            out.join("model.glb").display()
        );
    Ok(())
}
