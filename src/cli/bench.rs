//! `gpu-reflect bench`: Time the paper-scale workload (Method III on a concave, non-uniform scene:
//! 256² texels, 10 planned lights, 2 M photon paths per light and pass, 50 iterations) with a
//! breakdown per stage, then the kernels (rays/s, one photon pass).

use super::{fraction_or_zero, positive_count, weight, PathsFrom};
use anyhow::Result;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in scene of the workload.
    #[arg(long, default_value = "pig", value_parser = super::scene_name)]
    pub scene: String,
    /// Texels per side.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    pub size: u32,
    /// Most lights the planner selects.
    #[arg(long, default_value_t = 10, value_parser = positive_count)]
    pub max_lights: usize,
    /// Photon paths per light and pass.
    #[arg(long, default_value_t = 2_000_000, value_parser = super::photon_count)]
    pub photons: u32,
    /// Method III iterations.
    #[arg(long, default_value_t = 50, value_parser = positive_count)]
    pub iterations: usize,
    /// Parts per photon map, kept and re-weighted.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..))]
    pub parts: u32,
    /// Re-trace a part when its re-weighting's effective sample size falls below this
    /// fraction of its photons; 0 re-traces one part every iteration, in turn.
    #[arg(long, default_value_t = 0.9, value_parser = fraction_or_zero)]
    pub retrace_ess: f32,
    /// Least weight of each new gather in the running average (optimised run).
    #[arg(long, default_value_t = 0.2, value_parser = weight)]
    pub min_weight: f32,
    /// Also run the unoptimised path (every photon re-traced every iteration).
    #[arg(long)]
    pub baseline: bool,
    /// Image side of the synthetic capture, pixels.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    pub image: u32,
    /// Path-tracing samples per pixel of the synthetic capture.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    /// Seed of the synthetic capture's image noise only (the estimate's own seed stays):
    /// another value draws the images' Monte Carlo noise anew.
    #[arg(long, default_value_t = 11)]
    pub synth_seed: u64,
    /// Nudge every pixel of the synthetic capture by −1, 0 or +1 ulp, chosen by this seed (0:
    /// none): the same images in their last bits as another machine's floating point might
    /// give, to check that the estimate takes the same decisions and does the same work.
    #[arg(long, default_value_t = 0)]
    pub perturb: u64,
    /// Stop Method III once this many iterations in a row have not lowered its least
    /// residual by more than its noise scale; 0 runs all --iterations.
    #[arg(long, default_value_t = 5)]
    pub stop_window: usize,
    /// Where the optimised run's photon paths start (the baseline's start at the lamp, as
    /// the paper's).
    #[arg(long, value_enum, default_value_t = PathsFrom::Surface)]
    pub paths_from: PathsFrom,
    /// Only the kernels, not the workload.
    #[arg(long)]
    pub kernels_only: bool,
    /// Incoherent rays traced against the 51k-triangle mesh.
    #[arg(long, default_value_t = 1_000_000)]
    pub rays: u32,
    /// Instead of the workload: how an estimate's time and peak memory grow with texels,
    /// triangles, shots and pixels (a synthetic ball grown along each in turn, each point its
    /// own process; `small` is two points per axis, `full` the benchmarks page's table).
    #[arg(long, value_enum)]
    pub scale: Option<ScaleSetting>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The sizes `--scale` runs at.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ScaleSetting {
    /// Two small points per axis (a minute or two).
    Small,
    /// 128²–2048² texels, 8 k–2 M triangles, 1–20 views of 64 shots, 192²–768² pixels.
    Full,
}

/// `bench --scale`: the points and the fitted growth of each axis.
fn scale(setting: ScaleSetting, choice: &AdapterChoice, json: bool) -> Result<()> {
    use gpu_reflect::studies::scale;
    let opts = match setting {
        ScaleSetting::Small => scale::ScaleOptions::small(),
        ScaleSetting::Full => scale::ScaleOptions::full(),
    };
    let opts = scale::ScaleOptions { adapter: choice.name.clone(), ..opts };
    let exe = std::env::current_exe()?;
    let work = std::env::temp_dir().join(format!("gpu-reflect-scale-{}", std::process::id()));
    let result = scale::run(&exe, &work, &opts, |line| {
        if !json {
            eprintln!("{line}")
        }
    });
    let _ = std::fs::remove_dir_all(&work);
    let r = result?;
    if json {
        return super::print_json("gpu-reflect/bench-scale@1", &r, None, None);
    }
    say!("| axis | size | wall (s) | peak host (MiB) | device (MiB) |");
    say!("| --- | --- | --- | --- | --- |");
    for p in &r.points {
        say!(
            "| {} | {} | {:.1} | {:.0} | {:.0} |",
            p.axis,
            p.size,
            p.wall_s,
            p.peak_host_bytes as f64 / 1048576.0,
            p.device_bytes as f64 / 1048576.0
        );
    }
    say!("");
    for (axis, t, m) in &r.exponents {
        say!("{axis}: time ∝ size^{t:.2}, peak host memory ∝ size^{m:.2}");
    }
    Ok(())
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    if let Some(setting) = args.scale {
        return scale(setting, choice, args.json);
    }
    let gpu = GpuContext::new(choice)?;
    let json = args.json;
    let workload = if args.kernels_only {
        None
    } else {
        let opts = gpu_reflect::studies::bench::WorkloadOptions {
            scene: args.scene,
            size: args.size,
            lights: args.max_lights,
            photons: args.photons,
            iterations: args.iterations,
            parts: args.parts,
            retrace_ess: (args.retrace_ess > 0.0).then_some(args.retrace_ess),
            min_weight: args.min_weight,
            baseline: args.baseline,
            image: args.image,
            spp: args.spp,
            synth_seed: args.synth_seed,
            perturb: args.perturb,
            stop_window: args.stop_window,
            from_surface: args.paths_from == PathsFrom::Surface,
        };
        let w = gpu_reflect::studies::bench::workload(&gpu, &opts, |line| {
            if !json {
                eprintln!("{line}")
            }
        })?;
        if !json {
            say!("{w}");
        }
        Some(w)
    };
    let kernels = gpu_reflect::studies::bench::kernels(&gpu, args.photons, args.rays)?;
    if json {
        let all = serde_json::json!({ "workload": workload, "kernels": kernels });
        super::print_json("gpu-reflect/bench@1", &all, None, Some(gpu.describe()))?;
    } else {
        say!("{kernels}");
    }
    Ok(())
}
