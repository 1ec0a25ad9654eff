//! `gpu-reflect unwrap`: Build a UV atlas for a mesh without one (OBJ or PLY in, OBJ out), packed
//! for the texture size estimation will use, with a gutter so no texel is shared by two charts.

use anyhow::Result;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Mesh to unwrap (OBJ or PLY; its own UVs, if any, are replaced).
    pub mesh: PathBuf,
    /// Output OBJ with the atlas.
    #[arg(long)]
    pub out: PathBuf,
    /// Texels per side of the parameter maps (capture.json "texture").
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(8..=16384))]
    pub size: u32,
    /// Empty texels between charts.
    #[arg(long, default_value_t = 2)]
    pub padding: u32,
    /// Print what was written as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args) -> Result<()> {
    let Args { mesh, out, size, padding, json } = args;
    let inputs = gpu_reflect::util::guard::Inputs::new().with(&mesh, "the mesh");
    gpu_reflect::util::guard::check_file_output("--out", &out, &inputs)?;
    gpu_reflect::util::fsutil::check_writable(&out)?;
    let opts = gpu_reflect::capture::unwrap::UnwrapOptions { size, padding };
    let r = gpu_reflect::capture::unwrap::unwrap_file(&mesh, &out, &opts)?;
    if json {
        super::print_json("gpu-reflect/unwrap@1", &r, None, None)?;
    } else {
        say!(
            "wrote {}: {} triangles, {} charts packed for {}×{} texels",
            out.display(),
            r.triangles,
            r.charts,
            r.size,
            r.size
        );
    }
    Ok(())
}
