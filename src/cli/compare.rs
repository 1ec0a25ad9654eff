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
    /// A ground-truth normal image of the capture's first camera (world frame, unit, 0 where
    /// unknown; e.g. `reference/normal_gt.exr`): the estimate's shading normals (normal.exr,
    /// else the mesh's) are scored against it, as mean and median angle.
    #[arg(long)]
    pub normals_truth: Option<PathBuf>,
    /// A PNG mask of the pixels to score the normals in (e.g. `reference/eval_mask.png`).
    #[arg(long, requires = "normals_truth")]
    pub normals_mask: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    let Args { capture, estimate: est, shots, photons, gather, normals_truth, normals_mask, json } = args;
    let cap = Capture::load(capture.capture)?;
    if let Some(truth) = normals_truth {
        return score_normals(&cap, &est, &truth, normals_mask.as_deref(), json);
    }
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
        if let Some(n) = &r.normals {
            say!(
                "shading normals over {} texels: mean {:.2}° from the truth's (the mesh's: {:.2}°)",
                n.texels,
                n.mean_deg,
                n.mesh_mean_deg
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

/// `compare --normals-truth`: the estimate's shading normals against a camera's truth image.
fn score_normals(
    cap: &Capture,
    est: &std::path::Path,
    truth: &std::path::Path,
    mask: Option<&std::path::Path>,
    json: bool,
) -> Result<()> {
    use gpu_reflect::capture::image_io;
    let scene = estimate::load_scene(cap)?;
    let maps = gpu_reflect::model::maps::ParamMaps::load(est, scene.tex_w(), scene.tex_h())?;
    let (name, camera) =
        cap.desc.cameras.iter().next().ok_or_else(|| anyhow::anyhow!("the capture has no camera"))?;
    let frame = gpu_reflect::scene::camera::Frame::new(camera);
    let truth_img = image_io::read_vectors(truth)?;
    let mask_img = mask.map(image_io::read_mask).transpose()?;
    for (path, (w, h)) in std::iter::once((truth, (truth_img.width, truth_img.height)))
        .chain(mask.zip(mask_img.as_ref().map(|m| (m.width, m.height))))
    {
        if (w, h) != (frame.width, frame.height) {
            anyhow::bail!(
                "{}: {w}×{h}, but camera \"{name}\" is {}×{}",
                path.display(),
                frame.width,
                frame.height
            );
        }
    }
    let e = gpu_reflect::truth::compare::normal_errors(&scene, &frame, &maps, &truth_img, mask_img.as_ref())
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: no pixel to score (none inside the mask sees the mesh with a truth normal)",
                truth.display()
            )
        })?;
    if json {
        super::print_json("gpu-reflect/compare-normals@1", &e, None, None)?;
    } else {
        say!(
            "normals over {} pixels of camera \"{name}\": mean {:.2}°, median {:.2}° (the mesh's: mean {:.2}°, median {:.2}°){}",
            e.pixels,
            e.mean_deg,
            e.median_deg,
            e.mesh_mean_deg,
            e.mesh_median_deg,
            if maps.has_normals() { "" } else { "; the estimate holds no normal.exr" }
        );
    }
    Ok(())
}
