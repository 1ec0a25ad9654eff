//! `gpu-reflect simplify`: reduce a mesh to a triangle budget (OBJ or PLY in, OBJ out), keeping
//! its UV seams.

use anyhow::Result;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Mesh to simplify (OBJ or PLY, with or without texture coordinates).
    pub mesh: PathBuf,
    /// Most triangles to keep.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub triangles: u64,
    /// Output OBJ.
    #[arg(long)]
    pub out: PathBuf,
    /// Print what was written as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args) -> Result<()> {
    let Args { mesh, triangles, out, json } = args;
    let inputs = gpu_reflect::util::guard::Inputs::new().with(&mesh, "the mesh");
    gpu_reflect::util::guard::check_file_output("--out", &out, &inputs)?;
    gpu_reflect::util::fsutil::check_writable(&out)?;
    let r = gpu_reflect::capture::simplify::simplify_file(&mesh, &out, triangles as usize)?;
    if json {
        super::print_json("gpu-reflect/simplify@1", &r, None, None)?;
    } else {
        say!(
            "wrote {}: {} of {} triangles, {} vertices, geometric error {:.2e} of the mesh's extent{}",
            out.display(),
            r.triangles,
            r.input_triangles,
            r.vertices,
            r.relative_error,
            if r.uvs { " (texture coordinates kept, seams intact)" } else { "" }
        );
    }
    Ok(())
}
