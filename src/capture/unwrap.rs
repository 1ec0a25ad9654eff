//! `gpu-reflect unwrap`: a UV atlas for a mesh that has none (a scan, a photogrammetry mesh),
//! built by the `uvunwrap` crate (chart segmentation, LSCM/ARAP flattening and packing in the
//! manner of xatlas) for the texture size estimation will use, with a gutter so that no texel is
//! shared by two charts.

use crate::capture::mesh::IndexedMesh;
use crate::error::{Error, Result};
use glam::Vec2;
use serde::Serialize;
use std::path::Path;

/// Settings of an unwrap.
#[derive(Clone, Copy, Debug)]
pub struct UnwrapOptions {
    /// Texels per side of the texture the atlas is packed for (capture.json `texture`).
    pub size: u32,
    /// Empty texels between charts.
    pub padding: u32,
}

impl Default for UnwrapOptions {
    fn default() -> Self {
        UnwrapOptions { size: 256, padding: 2 }
    }
}

/// What an unwrap made.
#[derive(Clone, Debug, Serialize)]
pub struct UnwrapReport {
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Vertices after splitting along chart seams.
    pub vertices: usize,
    /// UV charts.
    pub charts: usize,
    /// Texture size the atlas was packed for.
    pub size: u32,
}

/// Builds a UV atlas for `mesh` (its own UVs, if any, are replaced), in the format's texel
/// layout (v = 1 at the top row).
pub fn unwrap(mesh: &IndexedMesh, opts: &UnwrapOptions) -> Result<(IndexedMesh, UnwrapReport)> {
    if opts.size < 8 || opts.size <= 2 * opts.padding {
        return Err(Error::Argument(format!(
            "--size {}: an atlas needs at least 8 texels per side and more than twice --padding ({})",
            opts.size, opts.padding
        )));
    }
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
    let indices: Vec<u32> = mesh.faces.iter().flatten().copied().collect();
    let options = uvunwrap::Options {
        density: uvunwrap::Density::Auto { page_size: opts.size },
        padding: opts.padding,
        ..Default::default()
    };
    let atlas = uvunwrap::generate(&[uvunwrap::MeshInput::new(&positions, &indices)], &options)
        .map_err(|e| Error::Argument(format!("the mesh cannot be unwrapped: {e}")))?;
    if atlas.page_count != 1 {
        return Err(Error::Argument(format!(
            "the charts need {} pages of {1}×{1} texels: unwrap for a larger --size",
            atlas.page_count, opts.size
        )));
    }
    let out = &atlas.meshes[0];
    // UVs are in [0, 1] of the (possibly cropped) page, v growing with the row; the format's v
    // is 1 at the top row of the size × size texture.
    let (su, sv) = (atlas.width as f32 / opts.size as f32, atlas.height as f32 / opts.size as f32);
    let result = IndexedMesh {
        positions: out.vertices.iter().map(|v| mesh.positions[v.xref as usize]).collect(),
        normals: if mesh.normals.is_empty() {
            Vec::new()
        } else {
            out.vertices.iter().map(|v| mesh.normals[v.xref as usize]).collect()
        },
        uvs: out.vertices.iter().map(|v| Vec2::new(v.uv[0] * su, 1.0 - v.uv[1] * sv)).collect(),
        faces: out.indices.chunks_exact(3).map(|f| [f[0], f[1], f[2]]).collect(),
    };
    let report = UnwrapReport {
        triangles: result.faces.len(),
        vertices: result.positions.len(),
        charts: atlas.chart_count as usize,
        size: opts.size,
    };
    Ok((result, report))
}

/// Reads `input` (OBJ or PLY), unwraps it and writes `output` as OBJ.
pub fn unwrap_file(input: &Path, output: &Path, opts: &UnwrapOptions) -> Result<UnwrapReport> {
    if crate::capture::image_io::extension(output) != "obj" {
        return Err(Error::invalid(output, "the unwrapped mesh is written as OBJ: name a .obj file"));
    }
    let mesh = IndexedMesh::load(input)?;
    let (out, report) = unwrap(&mesh, opts)?;
    out.save_obj(output)?;
    Ok(report)
}
