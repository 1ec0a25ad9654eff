//! The command line: the global flags, one module per command (its flags as `Args`, its work
//! and its output in `run`), and the value parsers the flags share.

/// `println!` that returns an error instead of panicking when standard output cannot take the
/// line (a full device, a closed pipe): `say!("…", …)` in a function returning
/// `anyhow::Result`.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*), true)?
    };
}

/// `print!` as [`say!`] is `println!`.
macro_rules! say_raw {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*), false)?
    };
}

pub mod bench;
pub mod compare;
pub mod demo;
pub mod estimate;
pub mod export;
pub mod import;
pub mod info;
pub mod plan;
pub mod render;
pub mod reproduce;
pub mod simplify;
pub mod synth;
pub mod unwrap;

use clap::{Parser, Subcommand};
use gpu_reflect::inverse::estimate::LightChoice;
use gpu_reflect::inverse::plan::PlanOptions;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "gpu-reflect",
    version,
    about = "Per-texel reflectance by inverse global illumination rendering on the GPU",
    after_help = "Exit codes: 0 success, 1 error (the message names the file and the problem), 2 bad command line, 130 interrupted (Ctrl-C).\nRUST_LOG=info (or -v) shows diagnostics; --json on commands that report prints machine-readable output."
)]
pub struct Cli {
    /// Adapter to use (substring of its name); also GPU_REFLECT_ADAPTER or WGPU_ADAPTER_NAME.
    #[arg(long, global = true)]
    pub adapter: Option<String>,
    /// Most device memory to use, in MiB, as on a smaller GPU: photon maps are traced in smaller
    /// chunks and not kept between iterations to stay under it, and a run that cannot stops with
    /// the figures.
    #[arg(long, global = true, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_device_mib: Option<u64>,
    /// Most host memory to hold, in MiB: a run whose resident memory outgrows it stops between
    /// its stages with the figures (and the changes that need less) instead of being killed.
    #[arg(long, global = true, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_host_mib: Option<u64>,
    /// Print only results and errors: no progress, no warnings.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// More diagnostics on stderr: -v info, -vv debug (RUST_LOG, when set, decides instead).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

/// The capture folder, given first as every command takes it.
#[derive(clap::Args, Debug)]
pub struct CaptureArg {
    /// Capture folder (capture.json, mesh, images).
    #[arg(value_name = "CAPTURE")]
    pub capture: PathBuf,
}

/// Flags renamed so that one name means one thing in every command: (command, old, new, why).
/// `--lights` is a choice of lights (estimate, synth); `--size` the texture's side.
const RENAMED_FLAGS: [(&str, &str, &str, &str); 3] = [
    ("import", "--texture", "--size", "as every command names the texture size"),
    ("import", "--lights", "--lights-file", "--lights names a choice of lights in every command"),
    (
        "bench",
        "--lights",
        "--max-lights",
        "as plan names the planner's cap; --lights names a choice of lights",
    ),
];

/// The flags of [`RENAMED_FLAGS`] under their new names, with a warning each (see
/// [`rewrite_deprecated`]).
fn rewrite_renamed_flags(args: Vec<std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut warned: Vec<&str> = Vec::new();
    // The command: the first argument that names one (a global flag's value comes before it).
    let names: Vec<String> = {
        use clap::CommandFactory;
        Cli::command().get_subcommands().map(|c| c.get_name().to_string()).collect()
    };
    let command = args.iter().skip(1).find(|a| names.iter().any(|n| *a == n.as_str())).cloned();
    args.into_iter()
        .map(|a| {
            let text = a.to_string_lossy().into_owned();
            for (cmd, old, new, why) in RENAMED_FLAGS {
                if command.as_deref() != Some(std::ffi::OsStr::new(cmd)) {
                    continue;
                }
                let renamed = if text == old {
                    Some(new.to_string())
                } else {
                    text.strip_prefix(&format!("{old}=")).map(|v| format!("{new}={v}"))
                };
                if let Some(renamed) = renamed {
                    if !warned.contains(&old) {
                        warned.push(old);
                        eprintln!("warning: `{cmd} {old}` is deprecated and goes in the next release: use {new}, {why}");
                    }
                    return renamed.into();
                }
            }
            a
        })
        .collect()
}

/// Commands that took the capture as `--capture DIR` before it came first.
const CAPTURE_FLAG_COMMANDS: [&str; 3] = ["render", "compare", "export"];

/// The command line with the spellings of earlier releases turned into today's, with a warning
/// each; they still work for one release, and `--help` shows only today's:
/// - `--capture DIR` (or `--capture=DIR`), as `render`, `compare` and `export` took the capture,
///   becomes the positional CAPTURE (so `--help` shows it as the required argument it is);
/// - the flags of [`RENAMED_FLAGS`] (`import colmap --texture N` becomes `--size N`, its
///   `--lights FILE` `--lights-file FILE`, `bench --lights N` `--max-lights N`).
pub fn rewrite_deprecated(args: Vec<std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let args = rewrite_renamed_flags(args);
    let command = args.iter().skip(1).position(|a| CAPTURE_FLAG_COMMANDS.iter().any(|c| a == *c));
    let Some(at) = command.map(|i| i + 1) else { return args };
    let mut out: Vec<std::ffi::OsString> = args[..=at].to_vec();
    let mut dir = None;
    let mut rest = args[at + 1..].iter();
    while let Some(a) = rest.next() {
        let text = a.to_string_lossy();
        if text == "--capture" {
            dir = rest.next().cloned();
        } else if let Some(d) = text.strip_prefix("--capture=") {
            dir = Some(d.into());
        } else {
            out.push(a.clone());
        }
    }
    if let Some(dir) = dir {
        eprintln!(
            "warning: `--capture DIR` is deprecated and goes in the next release: give the capture first, as every command takes it (gpu-reflect {} {} ...)",
            args[at].to_string_lossy(),
            dir.to_string_lossy()
        );
        out.insert(at + 1, dir);
    }
    out
}

#[derive(Subcommand)]
pub enum Command {
    /// Print the adapter, driver, backend, device type and the limits gpu-reflect relies on.
    ///
    /// Example: gpu-reflect info
    Info(info::Args),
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
    Render(render::Args),
    /// The main job on a built-in capture: synthesise the glossy fold (CPU path tracer), plan the lights, estimate ρd, ρs and α with Methods I, II and III, relight each estimate under held-out lights and compare (Table 1).
    ///
    /// Writes OUT/report.html (maps, residual curve, relit images and their differences), report.json, the capture, estimate/ and model.glb.
    ///
    /// Example: gpu-reflect demo --out demo-out
    Demo(demo::Args),
    /// Run the demo's study (synthesise, plan, Methods I–III, held-out relighting) on every
    /// built-in scene and write Table 1 for all of them (OUT/table1.md, OUT/<scene>/...).
    ///
    /// Example: gpu-reflect reproduce --out study --scenes fold-glossy,duck
    Reproduce(reproduce::Args),
    /// Make a capture folder from another tool's output (COLMAP).
    ///
    /// Example: gpu-reflect import colmap sparse/0 --images photos --lights lights.json --mesh scan_uv.obj --out ball
    Import(import::Args),
    /// Build a UV atlas for a mesh without one (OBJ or PLY in, OBJ out), packed for the
    /// texture size estimation will use, with a gutter so no texel is shared by two charts.
    ///
    /// Example: gpu-reflect unwrap scan.ply --out scan_uv.obj --size 256
    Unwrap(unwrap::Args),
    /// Reduce a mesh to a triangle budget (OBJ or PLY in, OBJ out), keeping its UV seams: for a
    /// scan with more triangles than the maps need or the GPU's scene buffers hold (10 485 760).
    ///
    /// Example: gpu-reflect simplify scan_uv.obj --triangles 2000000 --out scan_2m.obj
    Simplify(simplify::Args),
    /// Write a synthetic capture set of a built-in scene (images path-traced on the CPU).
    ///
    /// Example: gpu-reflect synth fold-glossy --out fold
    Synth(synth::Args),
    /// Choose the lights from the capture's candidates so nearly every texel is measurable
    /// (≥1 diffuse-only and ≥2 specular observations), from geometry alone; prints Fig. 4(d).
    ///
    /// Example: gpu-reflect plan fold --out fold-plan.json
    Plan(plan::Args),
    /// Estimate ρd, ρs and α per texel (Method III by default, after Methods I and II).
    ///
    /// Example: gpu-reflect estimate fold --out fold-est --iterations 20
    Estimate(estimate::Args),
    /// Errors of an estimate against the capture's truth maps, and its re-rendered shots against
    /// the real images (Table 1: average and variance of differences in 8-bit units).
    ///
    /// Example: gpu-reflect compare fold --estimate fold-est --json
    Compare(compare::Args),
    /// Export the mesh and an estimate's maps as a glTF 2.0 binary with a PBR material
    /// (baseColor = ρd, roughness fitted from α, KHR_materials_specular from ρs), a Mitsuba 3
    /// scene, or a PBR texture set.
    ///
    /// Example: gpu-reflect export fold --estimate fold-est --gltf fold.glb
    ///
    /// Example (Mitsuba 3): gpu-reflect export fold --estimate fold-est --mitsuba fold-mitsuba
    ///
    /// Example (textures for Blender, Substance): gpu-reflect export fold --estimate fold-est --pbr fold-pbr
    Export(export::Args),
    /// Time the paper-scale workload (Method III on a concave, non-uniform scene: 256² texels, 10
    /// planned lights, 2 M photon paths per light and pass, 50 iterations) with a breakdown per
    /// stage, then the kernels (rays/s, one photon pass).
    ///
    /// Example: gpu-reflect bench --baseline --json
    ///
    /// Example (small): gpu-reflect bench --size 64 --photons 200000 --iterations 10
    Bench(bench::Args),
}

/// Where photon paths start (`--paths-from`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PathsFrom {
    /// On the surface, where the light falls.
    Surface,
    /// At the lamp.
    Lamp,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum MethodArg {
    Local,
    Radiosity,
    Photon,
}

/// How many lights the planner picks (`plan`, and `estimate --lights plan`).
#[derive(clap::Args)]
pub struct PlanLimits {
    /// Most lights the plan selects.
    #[arg(long, default_value_t = PlanOptions::default().max_lights, value_parser = positive_count)]
    pub max_lights: usize,
    /// Stop adding lights when the best adds less than this share of the visible texels'
    /// needs (0: add lights while any adds an observation a texel still needs; with a large
    /// --max-lights, as many as all the candidates can use).
    #[arg(long, default_value_t = PlanOptions::default().min_gain)]
    pub min_gain: f64,
}

/// Writes `text` (and a newline, with `newline`) to standard output and flushes it: a full
/// device or a closed pipe is an error naming standard output (exit 1), never a panic.
pub fn write_stdout(text: std::fmt::Arguments, newline: bool) -> anyhow::Result<()> {
    write_stdout_bytes(text.to_string().as_bytes(), newline)
}

/// [`write_stdout`] for bytes.
pub fn write_stdout_bytes(bytes: &[u8], newline: bool) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)
        .and_then(|()| if newline { out.write_all(b"\n") } else { Ok(()) })
        .and_then(|()| out.flush())
        .map_err(|e| gpu_reflect::Error::io("standard output", e).into())
}

/// Prints `value` as pretty JSON with its `format` and the run's provenance (the tool, version,
/// commit, command line, and the seed and adapter where the command has them).
pub fn print_json(
    format: &str,
    value: &impl serde::Serialize,
    seed: Option<u32>,
    adapter: Option<String>,
) -> anyhow::Result<()> {
    say!("{}", stamped_json(format, value, seed, adapter)?);
    Ok(())
}

/// `value` as pretty JSON with its `format` and the run's provenance ([`print_json`]).
pub fn stamped_json(
    format: &str,
    value: &impl serde::Serialize,
    seed: Option<u32>,
    adapter: Option<String>,
) -> anyhow::Result<String> {
    use gpu_reflect::util::provenance::{stamped, Provenance};
    Ok(serde_json::to_string_pretty(&stamped(format, value, &Provenance::of_this_run(seed, adapter)))?)
}

/// `--lights`: `all`, `plan` or a comma-separated list of light indices.
pub fn light_choice(s: &str) -> std::result::Result<LightChoice, String> {
    Ok(match s {
        "plan" => LightChoice::Plan,
        "all" => LightChoice::All,
        list => LightChoice::List(
            list.split(',')
                .map(|x| {
                    x.trim().parse::<usize>().map_err(|_| {
                        format!("\"{x}\" is not a light index (use all, plan, or indices like 0,3,7)")
                    })
                })
                .collect::<std::result::Result<_, _>>()?,
        ),
    })
}

/// A built-in scene's name (`synth::SCENES`).
pub fn scene_name(s: &str) -> std::result::Result<String, String> {
    if gpu_reflect::truth::synth::SCENES.contains(&s) {
        Ok(s.to_string())
    } else {
        Err(format!("unknown scene; built-in scenes: {}", gpu_reflect::truth::synth::SCENES.join(", ")))
    }
}

/// A number in `lo..hi` (`lo` included when `with_lo`), for clap to refuse with the flag named.
pub fn number_in(s: &str, lo: f32, hi: f32, with_lo: bool, what: &str) -> std::result::Result<f32, String> {
    let v: f32 = s.parse().map_err(|e| format!("{e}"))?;
    let above = if with_lo { v >= lo } else { v > lo };
    if above && v < hi {
        Ok(v)
    } else {
        Err(what.to_string())
    }
}

/// A count of at least 1.
pub fn positive_count(s: &str) -> std::result::Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("use 1 or more".into()),
        Ok(v) => Ok(v),
        Err(e) => Err(e.to_string()),
    }
}

/// A number of at least 0.
pub fn non_negative(s: &str) -> std::result::Result<f32, String> {
    number_in(s, 0.0, f32::INFINITY, true, "use 0 or more")
}

/// A fraction strictly between 0 and 1.
pub fn fraction(s: &str) -> std::result::Result<f32, String> {
    number_in(s, 0.0, 1.0, false, "use a fraction between 0 and 1 (e.g. 0.9)")
}

/// A fraction below 1, or 0.
pub fn fraction_or_zero(s: &str) -> std::result::Result<f32, String> {
    number_in(s, 0.0, 1.0, true, "use 0, or a fraction between 0 and 1 (e.g. 0.9)")
}

/// A share below 1, or 0, in double precision.
pub fn share_or_zero(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if (0.0..1.0).contains(&v) {
        Ok(v)
    } else {
        Err("use 0, or a share between 0 and 1 (e.g. 0.002)".into())
    }
}

/// A running-average weight in (0, 1].
pub fn weight(s: &str) -> std::result::Result<f32, String> {
    number_in(s, 0.0, 1.0 + f32::EPSILON, false, "use a weight above 0 and at most 1")
}

/// Most photon paths per light a command accepts: beyond it a light's photon map alone would
/// outgrow any device's memory (about 20 GiB at one stored photon per path).
pub const MAX_PHOTONS: u32 = 1 << 28;

/// `--photons`: 1 to [`MAX_PHOTONS`] photon paths per light.
pub fn photon_count(s: &str) -> std::result::Result<u32, String> {
    let v: u64 = s.parse().map_err(|e| format!("{e}"))?;
    if v == 0 {
        return Err(format!("use 1 to {MAX_PHOTONS} photon paths per light"));
    }
    if v > MAX_PHOTONS as u64 {
        return Err(format!(
            "use 1 to {MAX_PHOTONS} photon paths per light (a map of {v} paths could need up to {:.0} GiB of GPU memory)",
            v as f64 * 68.0 / (1u64 << 30) as f64
        ));
    }
    Ok(v as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rewritten(args: &[&str]) -> Vec<String> {
        rewrite_deprecated(args.iter().map(Into::into).collect())
            .into_iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn earlier_spellings_become_todays() {
        assert_eq!(
            rewritten(&["gpu-reflect", "-q", "render", "--params", "p", "--capture", "cap", "--out", "o"]),
            ["gpu-reflect", "-q", "render", "cap", "--params", "p", "--out", "o"]
        );
        assert_eq!(
            rewritten(&["gpu-reflect", "export", "--capture=cap", "--gltf", "g"]),
            ["gpu-reflect", "export", "cap", "--gltf", "g"]
        );
        assert_eq!(
            rewritten(&["gpu-reflect", "import", "colmap", "m", "--texture", "64"]),
            ["gpu-reflect", "import", "colmap", "m", "--size", "64"]
        );
        assert_eq!(rewritten(&["gpu-reflect", "import", "colmap", "m", "--texture=64"])[4], "--size=64");
        assert_eq!(
            rewritten(&["gpu-reflect", "import", "colmap", "m", "--lights", "l.json"]),
            ["gpu-reflect", "import", "colmap", "m", "--lights-file", "l.json"]
        );
        assert_eq!(
            rewritten(&["gpu-reflect", "--adapter", "llvmpipe", "bench", "--lights=4"]),
            ["gpu-reflect", "--adapter", "llvmpipe", "bench", "--max-lights=4"]
        );
        // estimate's --lights is today's name.
        let estimate = ["gpu-reflect", "estimate", "cap", "--out", "o", "--lights", "plan"];
        assert_eq!(rewritten(&estimate), estimate);
        // Today's spellings, and another command's --capture, pass as they are.
        let today = ["gpu-reflect", "estimate", "cap", "--out", "o", "--capture", "x"];
        assert_eq!(rewritten(&today), today);
    }
}
