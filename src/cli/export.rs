//! `gpu-reflect export`: Export the mesh and an estimate's maps as a glTF 2.0 binary with a PBR
//! material (baseColor = ρd, roughness fitted from α, KHR_materials_specular from ρs), a Mitsuba 3
//! scene, or a PBR texture set.

use super::CaptureArg;
use anyhow::Result;
use gpu_reflect::capture::Capture;
use gpu_reflect::util::fsutil::ResultDir;
use gpu_reflect::util::guard::Inputs;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
#[group(id = "output", required = true, multiple = true, args = ["gltf", "mitsuba", "pbr"])]
pub struct Args {
    #[command(flatten)]
    pub capture: CaptureArg,
    /// Folder with diffuse.exr, specular.exr, roughness.exr.
    #[arg(long)]
    pub estimate: PathBuf,
    /// Output .glb file (glTF 2.0 binary).
    #[arg(long)]
    pub gltf: Option<PathBuf>,
    /// Output folder for a Mitsuba 3 scene: scene.xml (mesh, maps as bitmaps, cameras as perspective sensors, lights as point or directional emitters), the Ward BSDF as a Python plugin (ward.py) and its loader (render.py). It must not be, hold or lie inside an input; an existing folder is replaced only if gpu-reflect made it (or it is empty), and only once the new one is complete.
    #[arg(long)]
    pub mitsuba: Option<PathBuf>,
    /// Output folder for a PBR texture set (glTF, Blender's Principled BSDF, Substance): basecolor.png (sRGB), roughness.png (perceptual GGX roughness fitted to the Ward lobe) with roughness_fit_error.exr, specular_f0.png, specular_level.png, metallic.png and a README.md of what each is. It must not be, hold or lie inside an input; an existing folder is replaced only if gpu-reflect made it (or it is empty), and only once the new one is complete.
    #[arg(long)]
    pub pbr: Option<PathBuf>,
    /// Print what was written as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args) -> Result<()> {
    let Args { capture, estimate, gltf, mitsuba, pbr, json } = args;
    let cap = Capture::load(capture.capture)?;
    // Every output place is checked (and the folders claimed) before any work: clear of the
    // inputs, and of one another (a folder's swap would take a file written inside it).
    let inputs = cap.inputs().with(&estimate, "the estimate's maps (--estimate)");
    let mut outputs = Inputs::new();
    for (flag, path) in [("--mitsuba", &mitsuba), ("--pbr", &pbr)] {
        if let Some(p) = path {
            outputs.check(flag, p)?;
            outputs.add(p, format!("the {flag} output"));
        }
    }
    if let Some(gltf) = &gltf {
        outputs.check("--gltf", gltf)?;
        gpu_reflect::util::guard::check_file_output("--gltf", gltf, &inputs)?;
        gpu_reflect::util::fsutil::check_writable(gltf)?;
    }
    let mitsuba =
        mitsuba.map(|dir| ResultDir::begin("--mitsuba", &dir, &inputs).map(|r| (dir, r))).transpose()?;
    let pbr = pbr.map(|dir| ResultDir::begin("--pbr", &dir, &inputs).map(|r| (dir, r))).transpose()?;
    let mut reports = serde_json::Map::new();
    if let Some(gltf) = &gltf {
        let report = gpu_reflect::export::export(&cap, &estimate, gltf)?;
        if !json {
            say!(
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
    if let Some((dir, result)) = mitsuba {
        let report = gpu_reflect::export::mitsuba::write(&cap, &estimate, result.path())?;
        result.commit()?;
        if !json {
            say!(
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
    if let Some((dir, result)) = pbr {
        let report = gpu_reflect::export::pbr::write(&cap, &estimate, result.path())?;
        result.commit()?;
        if !json {
            say!(
                "wrote {} (PBR textures {}×{}; the GGX roughness fit's lobe error: mean {:.1}%, at most {:.1}%; what each file is: {})",
                dir.display(),
                report.texture[0],
                report.texture[1],
                100.0 * report.roughness_fit_error[0],
                100.0 * report.roughness_fit_error[1],
                dir.join("README.md").display()
            );
        }
        reports.insert("pbr".into(), serde_json::to_value(report)?);
    }
    if json {
        super::print_json("gpu-reflect/export@1", &reports, None, None)?;
    }
    Ok(())
}
