//! `gpu-reflect simplify`: a mesh reduced to a triangle budget by edge collapses (meshoptimizer's
//! simplifier, through the `meshopt` crate), for scans with more triangles than the parameter
//! maps need or the GPU's scene buffers hold ([`super::mesh::MAX_TRIANGLES`]).
//!
//! The mesh is read with one vertex per distinct (position, texture coordinate, normal), so a UV
//! seam is two vertices at one position; the simplifier keeps such seams (it collapses a seam
//! vertex only along its seam, onto another seam vertex), so the atlas stays valid. Texture
//! coordinates and normals are carried by the vertices that remain.

use super::mesh::IndexedMesh;
use crate::error::{Error, Result};
use serde::Serialize;
use std::path::Path;

/// What [`simplify`] made.
#[derive(Clone, Debug, Serialize)]
pub struct SimplifyReport {
    /// Triangles read.
    pub input_triangles: usize,
    /// Triangles written.
    pub triangles: usize,
    /// Vertices written.
    pub vertices: usize,
    /// The simplifier's geometric error, relative to the mesh's extent (0: exact).
    pub relative_error: f32,
    /// Whether the mesh has texture coordinates (kept through the seams).
    pub uvs: bool,
}

/// `mesh` with at most `target` triangles (fewer only where the simplifier can collapse no
/// further edge without breaking a seam or the topology), its unused vertices dropped.
pub fn simplify(mesh: &IndexedMesh, target: usize) -> Result<(IndexedMesh, SimplifyReport)> {
    let indices: Vec<u32> = mesh.faces.iter().flatten().copied().collect();
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
    let mut error = 0.0f32;
    let kept = if target >= mesh.faces.len() {
        indices
    } else {
        // No error bound (1 = the mesh's extent): the triangle budget decides.
        meshopt::simplify_decoder(
            &indices,
            &positions,
            target * 3,
            1.0,
            meshopt::SimplifyOptions::empty(),
            Some(&mut error),
        )
    };
    // Only the vertices the kept triangles use, in their first use's order.
    let mut remap = vec![u32::MAX; mesh.positions.len()];
    let mut out = IndexedMesh::default();
    let mut faces = Vec::with_capacity(kept.len() / 3);
    for f in kept.chunks_exact(3) {
        let mut face = [0u32; 3];
        for (k, &v) in f.iter().enumerate() {
            if remap[v as usize] == u32::MAX {
                remap[v as usize] = out.positions.len() as u32;
                out.positions.push(mesh.positions[v as usize]);
                if !mesh.uvs.is_empty() {
                    out.uvs.push(mesh.uvs[v as usize]);
                }
                if !mesh.normals.is_empty() {
                    out.normals.push(mesh.normals[v as usize]);
                }
            }
            face[k] = remap[v as usize];
        }
        faces.push(face);
    }
    out.faces = faces;
    let report = SimplifyReport {
        input_triangles: mesh.faces.len(),
        triangles: out.faces.len(),
        vertices: out.positions.len(),
        relative_error: error,
        uvs: !out.uvs.is_empty(),
    };
    Ok((out, report))
}

/// Reads `input` (OBJ or PLY), simplifies it to `target` triangles and writes `output` (OBJ).
pub fn simplify_file(input: &Path, output: &Path, target: usize) -> Result<SimplifyReport> {
    if crate::capture::image_io::extension(output) != "obj" {
        return Err(Error::invalid(output, "the simplified mesh is written as OBJ: name a .obj file"));
    }
    if target == 0 {
        return Err(Error::invalid(input, "a target of 0 triangles leaves no mesh"));
    }
    let mesh = IndexedMesh::load(input)?;
    let (out, report) = simplify(&mesh, target)?;
    if out.faces.is_empty() {
        return Err(Error::invalid(input, "simplifying left no triangles"));
    }
    out.save_obj(output)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec2, Vec3};

    /// A unit square of n × n quads in two UV charts: the left half at u in [0, 0.45], the right
    /// at [0.55, 1], so the middle column of vertices is a seam (two vertices at each position).
    fn seamed_plate(n: usize) -> IndexedMesh {
        let mut m = IndexedMesh::default();
        let half = n / 2;
        let mut index = std::collections::HashMap::new();
        let mut vertex = |m: &mut IndexedMesh, i: usize, j: usize, chart: usize| -> u32 {
            *index.entry((i, j, chart)).or_insert_with(|| {
                let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
                let u = if chart == 0 { 0.9 * x } else { 0.55 + 0.9 * (x - 0.5) };
                m.positions.push(Vec3::new(x, y, 0.0));
                m.uvs.push(Vec2::new(u, y));
                m.normals.push(Vec3::Z);
                (m.positions.len() - 1) as u32
            })
        };
        for j in 0..n {
            for i in 0..n {
                let chart = usize::from(i >= half);
                let a = vertex(&mut m, i, j, chart);
                let b = vertex(&mut m, i + 1, j, chart);
                let c = vertex(&mut m, i + 1, j + 1, chart);
                let d = vertex(&mut m, i, j + 1, chart);
                m.faces.push([a, b, c]);
                m.faces.push([a, c, d]);
            }
        }
        m
    }

    #[test]
    fn a_plate_simplifies_to_its_budget_and_keeps_its_seam() {
        let mesh = seamed_plate(32);
        let (out, report) = simplify(&mesh, 200).unwrap();
        assert_eq!(report.input_triangles, 2048);
        assert!(out.faces.len() <= 200 && out.faces.len() >= 50, "{} triangles", out.faces.len());
        // A flat plate: nothing is lost in shape.
        assert!(report.relative_error < 1e-4, "{}", report.relative_error);
        // The area is the plate's, and every triangle lies in one chart (its three texture
        // coordinates on one side of the seam's gap).
        let area: f32 = out
            .faces
            .iter()
            .map(|f| {
                let p = f.map(|v| out.positions[v as usize]);
                0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
            })
            .sum();
        assert!((area - 1.0).abs() < 1e-4, "area {area}");
        for f in &out.faces {
            let us = f.map(|v| out.uvs[v as usize].x);
            let left = us.iter().all(|&u| u <= 0.45 + 1e-6);
            let right = us.iter().all(|&u| u >= 0.55 - 1e-6);
            assert!(left || right, "a triangle straddles the seam: u = {us:?}");
        }
        // The seam's vertices are still at its x = 0.5, on both charts.
        let on_seam = |u: f32| {
            out.positions
                .iter()
                .zip(&out.uvs)
                .any(|(p, t)| (p.x - 0.5).abs() < 1e-6 && (t.x - u).abs() < 1e-6)
        };
        assert!(on_seam(0.45) && on_seam(0.55));
    }

    #[test]
    fn a_budget_above_the_mesh_changes_nothing() {
        let mesh = seamed_plate(4);
        let (out, report) = simplify(&mesh, 1000).unwrap();
        assert_eq!(out.faces.len(), mesh.faces.len());
        assert_eq!(report.relative_error, 0.0);
    }
}
