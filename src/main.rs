//! The `gpu-reflect` command line.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use gpu_reflect::capture::{image_io, Capture, ShotList};
use gpu_reflect::estimate::{self, EstimateOptions, LightChoice, Method};
use gpu_reflect::fsutil::ResultDir;
use gpu_reflect::gpu::photons::PhotonOptions;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::maps::ParamMaps;
use gpu_reflect::methods::materials::SpecularFill;
use gpu_reflect::observe::Geometry;
use gpu_reflect::plan::PlanOptions;
use gpu_reflect::render::{Light, Renderer};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "gpu-reflect",
    version,
    about = "Per-texel reflectance by inverse global illumination rendering on the GPU",
    after_help = "Exit codes: 0 success, 1 error (the message names the file and the problem), 2 bad command line, 130 interrupted (Ctrl-C).\nRUST_LOG=info (or -v) shows diagnostics; --json on commands that report prints machine-readable output."
)]
struct Cli {
    /// Adapter to use (substring of its name); also GPU_REFLECT_ADAPTER or WGPU_ADAPTER_NAME.
    #[arg(long, global = true)]
    adapter: Option<String>,
    /// Most device memory to use, in MiB, as on a smaller GPU: photon maps are traced in smaller
    /// chunks and not kept between iterations to stay under it, and a run that cannot stops with
    /// the figures.
    #[arg(long, global = true, value_parser = clap::value_parser!(u64).range(1..))]
    max_device_mib: Option<u64>,
    /// Print only results and errors: no progress, no warnings.
    #[arg(short, long, global = true)]
    quiet: bool,
    /// More diagnostics on stderr: -v info, -vv debug (RUST_LOG, when set, decides instead).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

/// The capture folder, given first as every command takes it; `--capture DIR`, as `render`,
/// `compare` and `export` spelled it before, still works for one release, with a warning.
#[derive(clap::Args, Debug)]
struct CaptureArg {
    /// Capture folder (capture.json, mesh, images).
    #[arg(value_name = "CAPTURE", required_unless_present = "capture_flag")]
    capture: Option<PathBuf>,
    /// Deprecated spelling of CAPTURE.
    #[arg(long = "capture", value_name = "DIR", hide = true, conflicts_with = "capture")]
    capture_flag: Option<PathBuf>,
}

impl CaptureArg {
    /// The folder, warning once when it came as `--capture`.
    fn path(self, command: &str) -> PathBuf {
        match (self.capture, self.capture_flag) {
            (Some(dir), _) => dir,
            (None, Some(dir)) => {
                log::warn!(
                    "`--capture DIR` is deprecated and goes in the next release: give the capture first, as every command takes it (gpu-reflect {command} {} ...)",
                    dir.display()
                );
                dir
            }
            (None, None) => unreachable!("clap requires CAPTURE or --capture"),
        }
    }
}

#[derive(Subcommand)]
enum ImportFrom {
    /// A COLMAP text model (cameras.txt, images.txt) of undistorted images (PINHOLE or
    /// SIMPLE_PINHOLE cameras), with a lights file that says which light lit each image
    /// (capture-format.md, "Importing from COLMAP"). The images are hard-linked (copied across
    /// file systems) and everything written is read back before the folder appears.
    ///
    /// Example: gpu-reflect import colmap sparse/0 --images photos --lights lights.json --mesh scan_uv.obj --out ball
    Colmap {
        /// Folder with cameras.txt and images.txt.
        model: PathBuf,
        /// Folder that the images' NAMEs are relative to.
        #[arg(long)]
        images: PathBuf,
        /// The lights file (JSON).
        #[arg(long)]
        lights: PathBuf,
        /// Mesh with texture coordinates (OBJ or PLY; `gpu-reflect unwrap` builds them).
        #[arg(long)]
        mesh: PathBuf,
        /// Capture folder to write (must not exist).
        #[arg(long)]
        out: PathBuf,
        /// Texels per side of the parameter maps.
        #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=16384))]
        texture: u32,
        /// Print what was written as JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum Command {
    /// Print the adapter, driver, backend, device type and the limits gpu-reflect relies on.
    ///
    /// Example: gpu-reflect info
    Info {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    ///
    /// Example: gpu-reflect completions bash > /etc/bash_completion.d/gpu-reflect
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Render every shot of a capture (or of a shot list) with given parameter maps.
    ///
    /// Example: gpu-reflect render demo-out/capture --params demo-out/capture/truth --out relit
    Render {
        #[command(flatten)]
        capture: CaptureArg,
        /// Folder with diffuse.exr, specular.exr, roughness.exr.
        #[arg(long)]
        params: PathBuf,
        /// Output folder. An existing folder is replaced whole only once the new result is complete (until then it stays as it was; a failed or killed run leaves it untouched), and a second run into the same folder is refused.
        #[arg(long)]
        out: PathBuf,
        /// JSON with `cameras`, `lights`, `shots` to render instead of the capture's shots.
        #[arg(long)]
        shots: Option<PathBuf>,
        /// Photon paths per light.
        #[arg(long, default_value_t = 1_000_000)]
        photons: u32,
        /// Photons expected in a gather disc (the radius follows): more is less noise and more
        /// blur of the indirect light.
        #[arg(long, default_value_t = 64.0)]
        gather: f32,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u32,
        /// Direct light only (no photon map).
        #[arg(long)]
        direct_only: bool,
    },
    /// The main job on a built-in capture: synthesise the glossy fold (CPU path tracer), plan the lights, estimate ρd, ρs and α with Methods I, II and III, relight each estimate under held-out lights and compare (Table 1).
    ///
    /// Writes OUT/report.html (maps, residual curve, relit images and their differences), report.json, the capture, estimate/ and model.glb.
    ///
    /// Example: gpu-reflect demo --out demo-out
    Demo {
        /// Output folder (report.html, report.json, capture/, estimate/, relit/, model.glb). An existing folder is replaced whole only once the new result is complete (until then it stays as it was; a failed or killed run leaves it untouched), and a second run into the same folder is refused.
        #[arg(long, default_value = "demo-out")]
        out: PathBuf,
        /// Smaller images and fewer samples (for smoke tests).
        #[arg(long)]
        quick: bool,
        /// Print the demo's report (the table, plan, timings) as JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run the demo's study (synthesise, plan, Methods I–III, held-out relighting) on every
    /// built-in scene and write Table 1 for all of them (OUT/table1.md, OUT/<scene>/...).
    ///
    /// Example: gpu-reflect reproduce --out study --scenes fold-glossy,duck
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "reproduce-out")]
        out: PathBuf,
        /// Comma-separated scenes (default: all built-in scenes).
        #[arg(long)]
        scenes: Option<String>,
        /// Texels per side.
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
        size: u32,
        /// Image width and height in pixels (about two per texel keeps each texel's observation
        /// its own surface: at one, it blends with its neighbours' materials).
        #[arg(long, default_value_t = 48, value_parser = clap::value_parser!(u32).range(1..))]
        image: u32,
        /// Path-tracing samples per pixel of the synthetic images.
        #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        /// Method III iterations.
        #[arg(long, default_value_t = 50, value_parser = positive_count)]
        iterations: usize,
        /// Photon paths per light and iteration.
        #[arg(long, default_value_t = 1_000_000)]
        photons: u32,
        /// Print every scene's demo report as JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Make a capture folder from another tool's output (COLMAP).
    ///
    /// Example: gpu-reflect import colmap sparse/0 --images photos --lights lights.json --mesh scan_uv.obj --out ball
    Import {
        #[command(subcommand)]
        from: ImportFrom,
    },
    /// Build a UV atlas for a mesh without one (OBJ or PLY in, OBJ out), packed for the
    /// texture size estimation will use, with a gutter so no texel is shared by two charts.
    ///
    /// Example: gpu-reflect unwrap scan.ply --out scan_uv.obj --size 256
    Unwrap {
        /// Mesh to unwrap (OBJ or PLY; its own UVs, if any, are replaced).
        mesh: PathBuf,
        /// Output OBJ with the atlas.
        #[arg(long)]
        out: PathBuf,
        /// Texels per side of the parameter maps (capture.json "texture").
        #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(8..=16384))]
        size: u32,
        /// Empty texels between charts.
        #[arg(long, default_value_t = 2)]
        padding: u32,
        /// Print what was written as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write a synthetic capture set of a built-in scene (images path-traced on the CPU).
    ///
    /// Example: gpu-reflect synth fold-glossy --out fold
    Synth {
        /// fold-diffuse, fold-glossy, corner, box (15 patches), duck, pig, or the real-capture look-alikes ball and ball-directional.
        scene: String,
        /// Output folder. An existing folder is replaced whole only once the new result is complete (until then it stays as it was; a failed or killed run leaves it untouched), and a second run into the same folder is refused.
        #[arg(long)]
        out: PathBuf,
        /// Texels per side.
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
        size: u32,
        /// Image size in pixels.
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
        image: u32,
        /// Path-tracing samples per pixel.
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        /// Relative Gaussian noise per pixel.
        #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
        noise: f32,
        /// Write PNG images instead of EXR: 8 (sRGB curve) or 16 (linear); lights are scaled so
        /// the brightest pixel fits [0, 1].
        #[arg(long)]
        png: Option<u8>,
    },
    /// Choose the lights from the capture's candidates so nearly every texel is measurable
    /// (≥1 diffuse-only and ≥2 specular observations), from geometry alone; prints Fig. 4(d).
    ///
    /// Example: gpu-reflect plan fold --out fold-plan.json
    Plan {
        /// Capture folder.
        capture: PathBuf,
        /// Write the plan as JSON here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Roughness assumed when classifying observations.
        #[arg(long, default_value_t = 0.15)]
        alpha: f32,
        /// Most lights to select.
        #[arg(long, default_value_t = 16, value_parser = positive_count)]
        max_lights: usize,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Estimate ρd, ρs and α per texel (Method III by default, after Methods I and II).
    ///
    /// Example: gpu-reflect estimate fold --out fold-est --iterations 20
    Estimate {
        /// Capture folder.
        capture: PathBuf,
        /// Output folder (maps, status.png, previews, residuals.png, report.json). An existing folder is replaced whole only once the new result is complete (until then it stays as it was; a failed or killed run leaves it untouched), and a second run into the same folder is refused.
        #[arg(long)]
        out: PathBuf,
        /// local (Method I), radiosity (Method II) or photon (Method III).
        #[arg(long, value_enum, default_value_t = MethodArg::Photon)]
        method: MethodArg,
        /// plan, all, or a comma-separated list of light indices.
        #[arg(long, default_value = "plan")]
        lights: String,
        /// Most Method III iterations (th): it stops earlier once converged (--stop-window).
        #[arg(long, default_value_t = 50, value_parser = positive_count)]
        iterations: usize,
        /// Stop Method III once this many iterations in a row have not lowered its least
        /// residual by more than the residual's noise scale; 0 runs all --iterations.
        #[arg(long, default_value_t = 5)]
        stop_window: usize,
        /// Photon paths per light (the size of each light's photon map).
        #[arg(long, default_value_t = 1_000_000)]
        photons: u32,
        /// Parts per photon map: kept between iterations and re-weighted to the new estimate;
        /// one part is re-traced per iteration (or, with --retrace-ess, only when re-weighting
        /// gets noisy). 1 (the default) without --retrace-ess re-traces every path every
        /// iteration, which at equal time averages out more photon noise (README, Benchmarks).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        parts: u32,
        /// Keep the photon maps and re-trace a part only when its re-weighting's effective
        /// sample size falls below this fraction of its photons (e.g. 0.9).
        #[arg(long, value_parser = fraction)]
        retrace_ess: Option<f32>,
        /// Least weight of each new gather in the running average of indirect light (1: the
        /// latest map only).
        #[arg(long, default_value_t = 0.2, value_parser = weight)]
        min_weight: f32,
        /// How texels without ≥ 2 specular observations of their own get ρs and α: materials
        /// (the lobe fitted to all texels of like diffuse colour) or rows (interpolated along
        /// texel rows and columns of the chart, the paper's way).
        #[arg(long, value_enum, default_value_t = SpecularFill::Materials)]
        specular_fill: SpecularFill,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u32,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Errors of an estimate against the capture's truth maps, and its re-rendered shots against
    /// the real images (Table 1: average and variance of differences in 8-bit units).
    ///
    /// Example: gpu-reflect compare fold --estimate fold-est --json
    Compare {
        #[command(flatten)]
        capture: CaptureArg,
        /// Folder with diffuse.exr, specular.exr, roughness.exr (and status.png).
        #[arg(long)]
        estimate: PathBuf,
        /// JSON with `cameras`, `lights`, `shots` (paths relative to the capture) to compare instead of all shots.
        #[arg(long)]
        shots: Option<PathBuf>,
        /// Photon paths per light for the re-render.
        #[arg(long, default_value_t = 1_000_000)]
        photons: u32,
        /// Photons expected in a gather disc of the re-render (more: less noise, more blur).
        #[arg(long, default_value_t = 64.0)]
        gather: f32,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Export the mesh and an estimate's maps as a glTF 2.0 binary with a PBR material
    /// (baseColor = ρd, roughness fitted from α, KHR_materials_specular from ρs).
    ///
    /// Example: gpu-reflect export fold --estimate fold-est --gltf fold.glb
    /// Example (Mitsuba 3): gpu-reflect export fold --estimate fold-est --mitsuba fold-mitsuba
    Export {
        #[command(flatten)]
        capture: CaptureArg,
        /// Folder with diffuse.exr, specular.exr, roughness.exr.
        #[arg(long)]
        estimate: PathBuf,
        /// Output .glb file (glTF 2.0 binary).
        #[arg(long, required_unless_present = "mitsuba")]
        gltf: Option<PathBuf>,
        /// Output folder for a Mitsuba 3 scene: scene.xml (mesh, maps as bitmaps, cameras as perspective sensors, lights as point or directional emitters), the Ward BSDF as a Python plugin (ward.py) and its loader (render.py). An existing folder is replaced whole only once the new one is complete.
        #[arg(long)]
        mitsuba: Option<PathBuf>,
        /// Print what was written as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Time the paper-scale workload (Method III on a concave, non-uniform scene: 256² texels, 10
    /// planned lights, 2 M photon paths per light and pass, 50 iterations) with a breakdown per
    /// stage, then the kernels (rays/s, one photon pass).
    ///
    /// Example: gpu-reflect bench --baseline --json
    /// Example (small): gpu-reflect bench --size 64 --photons 200000 --iterations 10
    Bench {
        /// Built-in scene of the workload.
        #[arg(long, default_value = "pig")]
        scene: String,
        /// Texels per side.
        #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
        size: u32,
        /// Lights the planner selects.
        #[arg(long, default_value_t = 10, value_parser = positive_count)]
        lights: usize,
        /// Photon paths per light and pass.
        #[arg(long, default_value_t = 2_000_000)]
        photons: u32,
        /// Method III iterations.
        #[arg(long, default_value_t = 50, value_parser = positive_count)]
        iterations: usize,
        /// Parts per photon map, kept and re-weighted.
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..))]
        parts: u32,
        /// Re-trace a part when its re-weighting's effective sample size falls below this
        /// fraction of its photons; 0 re-traces one part every iteration, in turn.
        #[arg(long, default_value_t = 0.9, value_parser = fraction_or_zero)]
        retrace_ess: f32,
        /// Least weight of each new gather in the running average (optimised run).
        #[arg(long, default_value_t = 0.2, value_parser = weight)]
        min_weight: f32,
        /// Also run the unoptimised path (every photon re-traced every iteration).
        #[arg(long)]
        baseline: bool,
        /// Image side of the synthetic capture, pixels.
        #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
        image: u32,
        /// Path-tracing samples per pixel of the synthetic capture.
        #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        /// Seed of the synthetic capture's image noise only (the estimate's own seed stays):
        /// another value perturbs the inputs in their last bits, as another machine would.
        #[arg(long, default_value_t = 11)]
        synth_seed: u64,
        /// Stop Method III once this many iterations in a row have not lowered its least
        /// residual by more than its noise scale; 0 runs all --iterations.
        #[arg(long, default_value_t = 5)]
        stop_window: usize,
        /// Only the kernels, not the workload.
        #[arg(long)]
        kernels_only: bool,
        /// Incoherent rays traced against the 51k-triangle mesh.
        #[arg(long, default_value_t = 1_000_000)]
        rays: u32,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    Local,
    Radiosity,
    Photon,
}

fn parse_lights(s: &str) -> Result<LightChoice> {
    Ok(match s {
        "plan" => LightChoice::Plan,
        "all" => LightChoice::All,
        list => LightChoice::List(
            list.split(',')
                .map(|x| {
                    x.trim()
                        .parse::<usize>()
                        .with_context(|| format!("--lights: \"{x}\" is not a light index"))
                })
                .collect::<Result<_>>()?,
        ),
    })
}

fn main() -> std::process::ExitCode {
    // Before any thread starts: the environment is changed only here and in tests.
    gpu_reflect::gpu::context::headless_device_select();
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if matches!(e.downcast_ref(), Some(gpu_reflect::Error::Interrupted)) => {
            eprintln!("error: interrupted; nothing was written as complete");
            std::process::ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("error: {}", error_line(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// A number in `lo..hi` (`lo` included when `with_lo`), for clap to refuse with the flag named.
fn number_in(s: &str, lo: f32, hi: f32, with_lo: bool, what: &str) -> std::result::Result<f32, String> {
    let v: f32 = s.parse().map_err(|e| format!("{e}"))?;
    let above = if with_lo { v >= lo } else { v > lo };
    if above && v < hi {
        Ok(v)
    } else {
        Err(what.to_string())
    }
}

/// A count of at least 1.
fn positive_count(s: &str) -> std::result::Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("use 1 or more".into()),
        Ok(v) => Ok(v),
        Err(e) => Err(e.to_string()),
    }
}

/// A number of at least 0.
fn non_negative(s: &str) -> std::result::Result<f32, String> {
    number_in(s, 0.0, f32::INFINITY, true, "use 0 or more")
}

/// A fraction strictly between 0 and 1.
fn fraction(s: &str) -> std::result::Result<f32, String> {
    number_in(s, 0.0, 1.0, false, "use a fraction between 0 and 1 (e.g. 0.9)")
}

/// A fraction below 1, or 0.
fn fraction_or_zero(s: &str) -> std::result::Result<f32, String> {
    number_in(s, 0.0, 1.0, true, "use 0, or a fraction between 0 and 1 (e.g. 0.9)")
}

/// A running-average weight in (0, 1].
fn weight(s: &str) -> std::result::Result<f32, String> {
    number_in(s, 0.0, 1.0 + f32::EPSILON, false, "use a weight above 0 and at most 1")
}

/// Most photon paths per light a command accepts: beyond it a light's photon map alone would
/// outgrow any device's memory (about 20 GiB at one stored photon per path).
const MAX_PHOTONS: u32 = 1 << 28;

fn check_photons(photons: u32) -> Result<()> {
    if photons == 0 || photons > MAX_PHOTONS {
        anyhow::bail!(
            "--photons {photons}: use 1 to {MAX_PHOTONS} photon paths per light (a map of {photons} paths could need up to {:.0} GiB of GPU memory)",
            photons as f64 * 68.0 / (1u64 << 30) as f64
        );
    }
    Ok(())
}

/// Parses the command line. Every flag that takes a value also takes a negative number, so that
/// `--iterations -3` is refused as a bad value of `--iterations`, naming the flag, instead of as
/// an unexpected argument.
fn parse_cli() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    let negative = |a: clap::Arg| {
        let takes = a.get_long().is_some() && a.get_action().takes_values();
        a.allow_negative_numbers(takes)
    };
    let command = Cli::command().mut_args(negative).mut_subcommands(move |c| c.mut_args(negative));
    Cli::from_arg_matches(&command.get_matches()).unwrap_or_else(|e| e.exit())
}

/// Our warnings and errors as `warning: …` and `error: …` lines, like the tool's own messages;
/// diagnostics (`-v`) with their level and module.
fn init_logging(level: &str) {
    use std::io::Write;
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format(|buf, record| match record.level() {
            log::Level::Warn => writeln!(buf, "warning: {}", record.args()),
            log::Level::Error => writeln!(buf, "error: {}", record.args()),
            level => writeln!(buf, "[{level} {}] {}", record.target(), record.args()),
        })
        .init();
}

/// The error and its causes in one line, leaving out a cause whose text the line already holds
/// (`Error::Io` shows its I/O error itself).
fn error_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}

fn run() -> Result<()> {
    let cli = parse_cli();
    let level = match (cli.quiet, cli.verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        _ => "debug",
    };
    init_logging(level);
    gpu_reflect::progress::set_quiet(cli.quiet);
    gpu_reflect::cancel::install_handler();
    let choice =
        AdapterChoice { name: cli.adapter.clone(), max_device_bytes: cli.max_device_mib.map(|m| m << 20) };
    match cli.command {
        Command::Completions { shell } => {
            use clap::CommandFactory;
            clap_complete::generate(shell, &mut Cli::command(), "gpu-reflect", &mut std::io::stdout());
        }
        Command::Info { json } => {
            let gpu = GpuContext::new(&choice)?;
            let i = &gpu.info;
            let l = &gpu.limits;
            if json {
                let adapters: Vec<String> =
                    GpuContext::adapters().iter().map(|a| a.get_info().name).collect();
                let v = serde_json::json!({
                    "adapter": i.name,
                    "backend": format!("{:?}", i.backend),
                    "device_type": format!("{:?}", i.device_type),
                    "driver": i.driver,
                    "driver_info": i.driver_info,
                    "max_storage_buffer_binding_size": l.max_storage_buffer_binding_size,
                    "max_buffer_size": l.max_buffer_size,
                    "max_storage_buffers_per_shader_stage": l.max_storage_buffers_per_shader_stage,
                    "max_compute_workgroup_storage_size": l.max_compute_workgroup_storage_size,
                    "max_compute_invocations_per_workgroup": l.max_compute_invocations_per_workgroup,
                    "max_compute_workgroups_per_dimension": l.max_compute_workgroups_per_dimension,
                    "adapters": adapters,
                });
                println!("{}", serde_json::to_string_pretty(&v)?);
                return Ok(());
            }
            println!("adapter:      {}", i.name);
            println!("backend:      {:?}", i.backend);
            println!("device type:  {:?}", i.device_type);
            println!("driver:       {} ({})", i.driver, i.driver_info);
            println!("max storage buffer binding: {} MiB", l.max_storage_buffer_binding_size >> 20);
            println!("max buffer size:            {} MiB", l.max_buffer_size >> 20);
            println!("max storage buffers/stage:  {}", l.max_storage_buffers_per_shader_stage);
            println!("max workgroup storage:      {} KiB", l.max_compute_workgroup_storage_size >> 10);
            println!("max invocations/workgroup:  {}", l.max_compute_invocations_per_workgroup);
            println!("max workgroups/dimension:   {}", l.max_compute_workgroups_per_dimension);
            let others: Vec<String> = GpuContext::adapters().iter().map(|a| a.get_info().name).collect();
            println!("adapters:     {others:?}");
        }
        Command::Render { capture, params, out, shots, photons, gather, seed, direct_only } => {
            let cap = Capture::load(capture.path("render"))?;
            let result = ResultDir::begin(&out)?;
            let gpu = GpuContext::new(&choice)?;
            estimate::check_texture_fits(&gpu, &cap)?;
            check_photons(photons)?;
            let scene = estimate::load_scene(&cap)?;
            let tex = cap.desc.texture;
            let maps = ParamMaps::load(&params, tex.width, tex.height)?;
            let list = match &shots {
                Some(f) => ShotList::load(f)?,
                None => cap.shot_list(),
            };
            let renderer = Renderer::new(&gpu)?;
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
                gpu_reflect::progress::counter("rendering shot"),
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
            println!("wrote {} images to {}", images.len(), out.display());
        }
        Command::Demo { out, quick, json } => {
            let result = ResultDir::begin(&out)?;
            let gpu = GpuContext::new(&choice)?;
            let r = gpu_reflect::demo::run(&gpu, result.path(), &gpu_reflect::demo::DemoOptions::new(quick))?;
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
        }
        Command::Reproduce { out, scenes, size, image, spp, iterations, photons, json } => {
            let gpu = GpuContext::new(&choice)?;
            let names: Vec<String> = match scenes {
                Some(list) => list.split(',').map(|s| s.trim().to_string()).collect(),
                None => gpu_reflect::synth::SCENES.iter().map(|s| s.to_string()).collect(),
            };
            let mut reports = Vec::new();
            for name in names {
                let mut opts = gpu_reflect::demo::DemoOptions::new(false);
                opts.scene = name.clone();
                opts.synth.size = size;
                opts.synth.image = image;
                opts.synth.spp = spp;
                opts.iterations = iterations;
                opts.photons = photons;
                opts.held_out_stride = 12;
                gpu_reflect::progress::line(&format!("== {name}"));
                let r = gpu_reflect::demo::run(&gpu, &out.join(&name), &opts)?;
                reports.push((name, r));
            }
            let md = gpu_reflect::demo::table_markdown(&reports);
            gpu_reflect::fsutil::write_atomic(&out.join("table1.md"), md.as_bytes())?;
            if json {
                let all: serde_json::Map<String, serde_json::Value> = reports
                    .iter()
                    .map(|(n, r)| Ok((n.clone(), serde_json::to_value(r)?)))
                    .collect::<Result<_>>()?;
                println!("{}", serde_json::to_string_pretty(&all)?);
                return Ok(());
            }
            print!("{md}");
            println!("wrote {}", out.join("table1.md").display());
        }
        Command::Import { from: ImportFrom::Colmap { model, images, lights, mesh, out, texture, json } } => {
            let opts =
                gpu_reflect::import::ColmapImport { model, images, lights, mesh, out: out.clone(), texture };
            let r = gpu_reflect::import::import_colmap(&opts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!(
                    "wrote capture {}: {} cameras, {} shots, {} lights ({} images linked, {} copied)",
                    out.display(),
                    r.cameras,
                    r.shots,
                    r.lights,
                    r.linked,
                    r.shots - r.linked.min(r.shots)
                );
            }
        }
        Command::Unwrap { mesh, out, size, padding, json } => {
            let opts = gpu_reflect::unwrap::UnwrapOptions { size, padding };
            let r = gpu_reflect::unwrap::unwrap_file(&mesh, &out, &opts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!(
                    "wrote {}: {} triangles, {} charts packed for {}×{} texels",
                    out.display(),
                    r.triangles,
                    r.charts,
                    r.size,
                    r.size
                );
            }
        }
        Command::Synth { scene, out, size, image, spp, noise, png } => {
            let images = match png {
                None => gpu_reflect::synth::ImageKind::Exr,
                Some(8) => gpu_reflect::synth::ImageKind::Png8,
                Some(16) => gpu_reflect::synth::ImageKind::Png16,
                Some(b) => anyhow::bail!("--png {b}: use 8 (sRGB) or 16 (linear)"),
            };
            let opts = gpu_reflect::synth::SynthOptions {
                size,
                image,
                spp,
                noise,
                seed: 1,
                images,
                ..Default::default()
            };
            let result = ResultDir::begin(&out)?;
            gpu_reflect::synth::write_capture(
                &scene,
                result.path(),
                &opts,
                gpu_reflect::progress::counter("shot"),
            )?;
            result.commit()?;
            println!("wrote capture set {}", out.display());
        }
        Command::Plan { capture, out, alpha, max_lights, json } => {
            let cap = Capture::load(&capture)?;
            let gpu = GpuContext::new(&choice)?;
            estimate::check_texture_fits(&gpu, &cap)?;
            let scene = estimate::load_scene(&cap)?;
            let tracer = gpu_reflect::gpu::trace_rays::RayTracer::new(&gpu)?;
            let scene_gpu = gpu_reflect::gpu::scene::SceneGpu::new(&gpu, &scene)?;
            let candidates = estimate::shot_lights(&cap);
            let geo = Geometry::build(&gpu, &tracer, &scene, &scene_gpu, &cap, &candidates)?;
            let opts = PlanOptions { alpha, max_lights, ..Default::default() };
            let p = gpu_reflect::plan::plan(&scene, &cap, &geo, &candidates, &opts);
            if json {
                println!("{}", serde_json::to_string_pretty(&p)?);
            } else {
                println!("{}", p.summary());
                println!("lights: {:?}", p.lights);
                p.advice_lines().iter().for_each(|l| println!("{l}"));
            }
            if let Some(out) = out {
                gpu_reflect::fsutil::write_atomic(&out, serde_json::to_string_pretty(&p)?.as_bytes())?;
            }
        }
        Command::Estimate {
            capture,
            out,
            method,
            lights,
            iterations,
            stop_window,
            photons,
            parts,
            retrace_ess,
            min_weight,
            specular_fill,
            seed,
            json,
        } => {
            let cap = Capture::load(&capture)?;
            check_photons(photons)?;
            // The result is written beside --out and replaces it whole only when complete.
            let result = ResultDir::begin(&out)?;
            let gpu = GpuContext::new(&choice)?;
            estimate::check_texture_fits(&gpu, &cap)?;
            let scene = estimate::load_scene(&cap)?;
            let mut opts = EstimateOptions {
                method: match method {
                    MethodArg::Local => Method::Local,
                    MethodArg::Radiosity => Method::Radiosity,
                    MethodArg::Photon => Method::Photon,
                },
                lights: parse_lights(&lights)?,
                ..Default::default()
            };
            opts.photon.iterations = iterations;
            opts.photon.stop_window = stop_window;
            opts.photon.photons.photons = photons;
            opts.photon.parts = parts;
            opts.photon.retrace_ess = retrace_ess;
            opts.photon.min_weight = min_weight;
            opts.photon.photons.seed = seed;
            opts.photon.photons = opts.photon.photons.clone().within(gpu.max_device_bytes);
            if let Some(cap) = gpu.max_device_bytes {
                if opts.photon.keep_bytes > cap / 4 {
                    log::warn!(
                        "device-memory cap {} MiB: kept photon maps are limited to {} MiB (the rest are re-traced every iteration)",
                        cap >> 20,
                        (cap / 4) >> 20
                    );
                    opts.photon.keep_bytes = cap / 4;
                }
            }
            opts.fit.specular_fill = specular_fill;
            let outcome = estimate::run(&gpu, &cap, &scene, &opts, gpu_reflect::progress::line)?;
            log::info!("writing the results");
            estimate::write(result.path(), &outcome)?;
            result.commit()?;
            if json {
                println!("{}", serde_json::to_string_pretty(&outcome.report)?);
            } else {
                let r = &outcome.report;
                println!("lights used: {:?}", r.lights);
                println!(
                    "residual: Method I {:.3}%{}",
                    r.residual_local * 100.0,
                    r.residual_radiosity
                        .map(|v| format!(", Method II {:.3}%", v * 100.0))
                        .unwrap_or_default()
                );
                if let Some(c) = r.chosen_iteration {
                    println!(
                        "Method III: kept iteration {} of {} (residual {:.3}%); {}",
                        c + 1,
                        r.residuals.len(),
                        r.residuals[c] * 100.0,
                        r.stopped.as_ref().map(|s| s.describe()).unwrap_or_default()
                    );
                }
                let s = &r.status;
                println!(
                    "texels: {} fully estimated, {} specular interpolated, {} unobserved, {} uncovered",
                    s.full, s.diffuse_only, s.unobserved, s.uncovered
                );
                if !r.materials.is_empty() {
                    println!("materials (ρd → ρs, α; texels):");
                    for (k, m) in r.materials.iter().enumerate() {
                        let [r0, g0, b0] = m.rho_d;
                        let from =
                            m.borrowed_from.map(|k| format!(" (lobe of material {k})")).unwrap_or_default();
                        println!(
                            "  {k}: ({r0:.3}, {g0:.3}, {b0:.3}) → {:.3}, {:.3}; {}{from}",
                            m.rho_s, m.alpha, m.texels
                        );
                    }
                }
                println!("wrote {}", out.display());
            }
        }
        Command::Compare { capture, estimate: est, shots, photons, gather, json } => {
            let cap = Capture::load(capture.path("compare"))?;
            check_photons(photons)?;
            let list = shots.as_deref().map(ShotList::load).transpose()?;
            let gpu = GpuContext::new(&choice)?;
            estimate::check_texture_fits(&gpu, &cap)?;
            let popts = PhotonOptions { photons, target_count: gather, ..Default::default() };
            let r = gpu_reflect::compare::compare(&gpu, &cap, &est, list, &popts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                let row = |name: &str, e: &gpu_reflect::compare::ParamErrors| {
                    println!(
                        "{:<14} {:>7} | ρd RMSE {:.4} MAE {:.4} med {:>5.1}% | ρs RMSE {:.4} med {:>5.1}% | α RMSE {:.4} med {:>5.1}%",
                        name, e.texels, e.diffuse.rmse, e.diffuse.mae, e.diffuse.median_rel * 100.0,
                        e.specular.rmse, e.specular.median_rel * 100.0, e.roughness.rmse, e.roughness.median_rel * 100.0
                    )
                };
                match &r.params_all {
                    Some(all) => {
                        row("all covered", all);
                        for (name, e) in &r.params_by_status {
                            row(name, e);
                        }
                    }
                    None => println!("no truth maps in the capture: parameter errors skipped"),
                }
                let d = &r.images;
                println!(
                    "{} shots re-rendered: average {:.3}, variance {:.3} (8-bit units), relative RMSE {:.2}%",
                    r.shots,
                    d.average,
                    d.variance,
                    d.rel_rmse * 100.0
                );
            }
        }
        Command::Export { capture, estimate, gltf, mitsuba, json } => {
            let cap = Capture::load(capture.path("export"))?;
            let mut reports = serde_json::Map::new();
            if let Some(gltf) = &gltf {
                let report = gpu_reflect::export::export(&cap, &estimate, gltf)?;
                if !json {
                    println!(
                        "wrote {} ({} triangles, {}×{} textures, {} bytes)",
                        gltf.display(),
                        report.triangles,
                        report.texture[0],
                        report.texture[1],
                        report.bytes
                    );
                }
                reports.insert("gltf".into(), serde_json::to_value(report)?);
            }
            if let Some(dir) = &mitsuba {
                let result = ResultDir::begin(dir)?;
                let report = gpu_reflect::export::mitsuba::write(&cap, &estimate, result.path())?;
                result.commit()?;
                if !json {
                    println!(
                        "wrote {} (Mitsuba 3: {} sensors, {} lights, {} shots; render one with: python {} --shot 0)",
                        dir.join("scene.xml").display(),
                        report.sensors,
                        report.lights,
                        report.shots,
                        dir.join("render.py").display()
                    );
                }
                reports.insert("mitsuba".into(), serde_json::to_value(report)?);
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&reports)?);
            }
        }
        Command::Bench {
            scene,
            size,
            lights,
            photons,
            iterations,
            parts,
            retrace_ess,
            min_weight,
            baseline,
            image,
            spp,
            synth_seed,
            stop_window,
            kernels_only,
            rays,
            json,
        } => {
            let gpu = GpuContext::new(&choice)?;
            let workload = if kernels_only {
                None
            } else {
                let opts = gpu_reflect::bench::WorkloadOptions {
                    scene,
                    size,
                    lights,
                    photons,
                    iterations,
                    parts,
                    retrace_ess: (retrace_ess > 0.0).then_some(retrace_ess),
                    min_weight,
                    baseline,
                    image,
                    spp,
                    synth_seed,
                    stop_window,
                };
                let w = gpu_reflect::bench::workload(&gpu, &opts, |line| {
                    if !json {
                        eprintln!("{line}")
                    }
                })?;
                if !json {
                    println!("{w}");
                }
                Some(w)
            };
            let kernels = gpu_reflect::bench::kernels(&gpu, photons, rays)?;
            if json {
                let all = serde_json::json!({ "workload": workload, "kernels": kernels });
                println!("{}", serde_json::to_string_pretty(&all)?);
            } else {
                println!("{kernels}");
            }
        }
    }
    Ok(())
}
