//! `gpu-reflect import`: Make a capture folder from another tool's output (COLMAP).

use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum From {
    /// A COLMAP text model (cameras.txt, images.txt) of undistorted images (PINHOLE or
    /// SIMPLE_PINHOLE cameras), with a lights file that says which light lit each image
    /// (capture-format.md, "Importing from COLMAP"). The images are hard-linked (copied across
    /// file systems) and everything written is read back before the folder appears.
    ///
    /// Example: gpu-reflect import colmap sparse/0 --images photos --lights-file lights.json --mesh scan_uv.obj --out ball
    Colmap {
        /// Folder with cameras.txt and images.txt.
        model: PathBuf,
        /// Folder that the images' NAMEs are relative to.
        #[arg(long)]
        images: PathBuf,
        /// The lights file (JSON): which light lit each image.
        #[arg(long)]
        lights_file: PathBuf,
        /// Mesh with texture coordinates (OBJ or PLY; `gpu-reflect unwrap` builds them).
        #[arg(long)]
        mesh: PathBuf,
        /// Capture folder to write (must not exist).
        #[arg(long)]
        out: PathBuf,
        /// Texels per side of the parameter maps (capture.json "texture").
        #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=16384))]
        size: u32,
        /// Print what was written as JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub from: From,
}

/// Runs it and prints its output.
pub fn run(args: Args) -> Result<()> {
    let Args { from: From::Colmap { model, images, lights_file, mesh, out, size, json } } = args;
    let opts = gpu_reflect::capture::import::ColmapImport {
        model,
        images,
        lights: lights_file,
        mesh,
        out: out.clone(),
        texture: size,
    };
    let r = gpu_reflect::capture::import::import_colmap(&opts)?;
    if json {
        super::print_json("gpu-reflect/import@1", &r, None, None)?;
    } else {
        say!(
            "wrote capture {}: {} cameras, {} shots, {} lights ({} images linked, {} copied)",
            out.display(),
            r.cameras,
            r.shots,
            r.lights,
            r.linked,
            r.shots - r.linked.min(r.shots)
        );
        // Whether the texture resolves the photographs, before anything is estimated at it.
        let cap = gpu_reflect::Capture::load(&out)?;
        let scene = gpu_reflect::inverse::estimate::load_scene(&cap)?;
        let frames: Vec<_> = cap.desc.cameras.values().map(gpu_reflect::scene::camera::Frame::new).collect();
        if let Some(f) = scene.texel_footprint(&frames) {
            say!("texture {size}×{size}: {}", f.describe());
            if let Some(hint) = f.hint() {
                say!("hint: {hint}");
            }
        }
    }
    Ok(())
}
