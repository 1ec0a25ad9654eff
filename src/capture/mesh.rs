//! Triangle meshes from Wavefront OBJ and PLY (capture-format.md, Mesh), with or without the
//! texture coordinates estimation needs (`gpu-reflect unwrap` builds them).

use crate::error::{Error, Result};
use glam::{Vec2, Vec3};
use std::path::Path;

/// Most triangles a mesh may have: 10 485 760, what the GPU's scene buffers hold
/// (`gpu::scene`: five chunks of 2^21 triangles; a BVH's child reference would hold 2^26).
pub const MAX_TRIANGLES: usize = 5 << 21;

/// One triangle with its shading normals and texture coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// Vertex positions, counter-clockwise seen from the front.
    pub p: [Vec3; 3],
    /// Unit shading normals pointing to the front (the face normal where the OBJ has none).
    pub n: [Vec3; 3],
    /// Texture coordinates.
    pub uv: [Vec2; 3],
}

impl Triangle {
    /// The unit face normal (front side).
    pub fn face_normal(&self) -> Vec3 {
        (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0]).normalize_or_zero()
    }
    /// Area in square metres.
    pub fn area(&self) -> f32 {
        0.5 * (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0]).length()
    }
    /// Point at barycentrics (u, v) of vertices 1 and 2.
    pub fn point(&self, u: f32, v: f32) -> Vec3 {
        self.p[0] * (1.0 - u - v) + self.p[1] * u + self.p[2] * v
    }
    /// Interpolated unit shading normal at (u, v).
    pub fn normal(&self, u: f32, v: f32) -> Vec3 {
        (self.n[0] * (1.0 - u - v) + self.n[1] * u + self.n[2] * v).normalize_or_zero()
    }
    /// Interpolated texture coordinate at (u, v).
    pub fn uv_at(&self, u: f32, v: f32) -> Vec2 {
        self.uv[0] * (1.0 - u - v) + self.uv[1] * u + self.uv[2] * v
    }
}

/// A triangle soup: the scene's geometry.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Triangles in file order (degenerate ones dropped).
    pub triangles: Vec<Triangle>,
    /// How many degenerate (zero-area, or with non-finite coordinates) triangles were skipped.
    pub skipped_degenerate: usize,
    /// How many vertices had texture coordinates outside [0, 1].
    pub uv_outside: usize,
}

impl Mesh {
    /// Builds a mesh from triangles, dropping degenerate ones.
    pub fn from_triangles(tris: impl IntoIterator<Item = Triangle>) -> Mesh {
        let mut mesh = Mesh::default();
        for t in tris {
            let ok =
                t.p.iter().all(|p| p.is_finite()) && t.uv.iter().all(|uv| uv.is_finite()) && t.area() > 1e-14;
            if !ok {
                mesh.skipped_degenerate += 1;
                continue;
            }
            mesh.uv_outside +=
                t.uv.iter().filter(|uv| !(0.0..=1.0).contains(&uv.x) || !(0.0..=1.0).contains(&uv.y)).count();
            mesh.triangles.push(t);
        }
        mesh
    }

    /// Loads the mesh a capture names: OBJ or PLY by extension, with texture coordinates.
    pub fn load(path: &Path) -> Result<Mesh> {
        let mesh = match super::image_io::extension(path).as_str() {
            "ply" => IndexedMesh::load(path)?.into_mesh(path),
            _ => Mesh::load_obj(path),
        }?;
        let most = MAX_TRIANGLES;
        if mesh.triangles.len() > most {
            let n = mesh.triangles.len();
            return Err(Error::invalid(
                path,
                format!(
                    "{n} triangles, more than the {most} gpu-reflect holds: reduce it with `gpu-reflect simplify {} --triangles {most} --out SMALLER.obj`",
                    path.display()
                ),
            ));
        }
        Ok(mesh)
    }

    /// Loads an OBJ: triangulates polygons, requires `vt`, takes `vn` where present.
    pub fn load_obj(path: &Path) -> Result<Mesh> {
        if !path.is_file() {
            return Err(Error::invalid(path, "mesh file not found (capture.json \"mesh\" names it)"));
        }
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Mesh::parse_obj(path, &bytes)
    }

    /// Parses the bytes of an OBJ file (`path` names it in errors; materials are ignored). What
    /// `load_obj` does after reading the file; fuzzed.
    pub fn parse_obj(path: &Path, bytes: &[u8]) -> Result<Mesh> {
        let opts = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
        let (models, _materials) =
            tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| Ok(Default::default()))
                .map_err(|e| Error::invalid(path, format!("not a readable OBJ mesh: {e}")))?;
        let mut tris = Vec::new();
        for model in &models {
            let m = &model.mesh;
            if m.indices.is_empty() {
                continue;
            }
            if m.texcoords.is_empty() || m.texcoord_indices.len() != m.indices.len() {
                return Err(Error::invalid(
                    path,
                    format!(
                        "object \"{}\" has faces without texture coordinates: every face needs `vt` indices (f v/vt or v/vt/vn); {NO_UV_FIX}",
                        model.name
                    ),
                ));
            }
            let has_normals = !m.normals.is_empty() && m.normal_indices.len() == m.indices.len();
            let get3 = |data: &[f32], i: u32| -> Option<Vec3> {
                let i = i as usize * 3;
                data.get(i..i + 3).map(|s| Vec3::new(s[0], s[1], s[2]))
            };
            let get2 = |data: &[f32], i: u32| -> Option<Vec2> {
                let i = i as usize * 2;
                data.get(i..i + 2).map(|s| Vec2::new(s[0], s[1]))
            };
            for (f, face) in m.indices.chunks_exact(3).enumerate() {
                let range_err = |what: &str| {
                    Error::invalid(
                        path,
                        format!("object \"{}\", face {}: {what} index out of range", model.name, f + 1),
                    )
                };
                let mut t = Triangle { p: [Vec3::ZERO; 3], n: [Vec3::ZERO; 3], uv: [Vec2::ZERO; 3] };
                for (k, &vi) in face.iter().enumerate() {
                    t.p[k] = get3(&m.positions, vi).ok_or_else(|| range_err("vertex"))?;
                    t.uv[k] =
                        get2(&m.texcoords, m.texcoord_indices[f * 3 + k]).ok_or_else(|| range_err("vt"))?;
                }
                let face_n = t.face_normal();
                for k in 0..3 {
                    t.n[k] = if has_normals {
                        let n =
                            get3(&m.normals, m.normal_indices[f * 3 + k]).ok_or_else(|| range_err("vn"))?;
                        let n = n.normalize_or_zero();
                        if n == Vec3::ZERO || !n.is_finite() {
                            face_n
                        } else {
                            n
                        }
                    } else {
                        face_n
                    };
                }
                tris.push(t);
            }
        }
        let mesh = Mesh::from_triangles(tris);
        if mesh.triangles.is_empty() {
            return Err(Error::invalid(path, "the mesh has no (non-degenerate) triangles"));
        }
        if mesh.skipped_degenerate > 0 {
            log::warn!(
                "{}: skipped {} degenerate triangles (zero area or non-finite coordinates)",
                path.display(),
                mesh.skipped_degenerate
            );
        }
        if mesh.uv_outside > 0 {
            let n = mesh.triangles.len();
            let affected = mesh
                .triangles
                .iter()
                .filter(|t| {
                    t.uv.iter().any(|uv| !(0.0..=1.0).contains(&uv.x) || !(0.0..=1.0).contains(&uv.y))
                })
                .count();
            log::warn!(
                "{}: {affected} of {n} triangles ({:.1}%) have texture coordinates outside [0, 1]; their texels are clipped at the atlas border",
                path.display(),
                affected as f64 * 100.0 / n as f64
            );
        }
        Ok(mesh)
    }

    /// Writes the mesh as OBJ (one `v`/`vt`/`vn` per corner), atomically.
    pub fn save_obj(&self, path: &Path) -> Result<()> {
        use std::fmt::Write;
        let mut s = String::from("# gpu-reflect mesh\n");
        for t in &self.triangles {
            for k in 0..3 {
                let _ = writeln!(s, "v {} {} {}", t.p[k].x, t.p[k].y, t.p[k].z);
                let _ = writeln!(s, "vt {} {}", t.uv[k].x, t.uv[k].y);
                let _ = writeln!(s, "vn {} {} {}", t.n[k].x, t.n[k].y, t.n[k].z);
            }
        }
        for i in 0..self.triangles.len() {
            let b = i * 3;
            let _ = writeln!(s, "f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}", b + 1, b + 2, b + 3);
        }
        crate::util::fsutil::write_atomic(path, s.as_bytes())
    }

    /// Centre and radius of a sphere that bounds every vertex.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for t in &self.triangles {
            for p in t.p {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let c = 0.5 * (lo + hi);
        let r = self.triangles.iter().flat_map(|t| t.p).map(|p| p.distance(c)).fold(0.0, f32::max);
        (c, r)
    }
}

/// What a mesh without texture coordinates needs, for messages.
pub const NO_UV_FIX: &str =
    "build a UV atlas with `gpu-reflect unwrap MESH --out MESH_UV.obj` and name that mesh in capture.json";

/// A mesh as files index it: shared vertices with optional normals and texture coordinates, and
/// triangles of vertex indices. The form `unwrap` works on; [`IndexedMesh::into_mesh`] gives the
/// triangle soup estimation works on.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IndexedMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex normals (empty when the file has none).
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates (empty when the file has none).
    pub uvs: Vec<Vec2>,
    /// Triangles (counter-clockwise from the front).
    pub faces: Vec<[u32; 3]>,
}

impl IndexedMesh {
    /// Reads an OBJ or PLY file (by extension), texture coordinates optional.
    pub fn load(path: &Path) -> Result<IndexedMesh> {
        if !path.is_file() {
            return Err(Error::invalid(path, "mesh file not found"));
        }
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        match super::image_io::extension(path).as_str() {
            "ply" => IndexedMesh::parse_ply(path, &bytes),
            "obj" => IndexedMesh::parse_obj(path, &bytes),
            other => {
                Err(Error::invalid(path, format!("unsupported mesh type \".{other}\": use .obj or .ply")))
            }
        }
    }

    /// Parses an OBJ with one index per corner (`tobj`'s single index).
    pub fn parse_obj(path: &Path, bytes: &[u8]) -> Result<IndexedMesh> {
        let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
        let (models, _) =
            tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| Ok(Default::default()))
                .map_err(|e| Error::invalid(path, format!("not a readable OBJ mesh: {e}")))?;
        let mut out = IndexedMesh::default();
        let all_uv = models.iter().all(|m| m.mesh.texcoords.len() / 2 == m.mesh.positions.len() / 3);
        let all_n = models.iter().all(|m| m.mesh.normals.len() / 3 == m.mesh.positions.len() / 3);
        for m in &models {
            let base = out.positions.len() as u32;
            let m = &m.mesh;
            out.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
            if all_uv {
                out.uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
            }
            if all_n {
                out.normals.extend(m.normals.chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2])));
            }
            out.faces.extend(m.indices.chunks_exact(3).map(|f| [f[0] + base, f[1] + base, f[2] + base]));
        }
        out.check(path)?;
        Ok(out)
    }

    /// Parses an ASCII or binary PLY: `vertex` with x, y, z (float or double), optional nx, ny,
    /// nz and s, t or u, v (also texture_u, texture_v); `face` with a `vertex_indices` (or
    /// `vertex_index`) list, polygons fanned into triangles.
    pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<IndexedMesh> {
        use ply_rs_bw::parser::Parser;
        use ply_rs_bw::ply::{DefaultElement, Property};
        let ply = Parser::<DefaultElement>::new()
            .read_ply(&mut std::io::Cursor::new(bytes))
            .map_err(|e| Error::invalid(path, format!("not a readable PLY mesh: {e}")))?;
        let bad = |m: String| Error::invalid(path, m);
        let vertices =
            ply.payload.get("vertex").ok_or_else(|| bad("PLY has no \"vertex\" element".into()))?;
        let faces = ply.payload.get("face").ok_or_else(|| bad("PLY has no \"face\" element".into()))?;
        let scalar = |v: &DefaultElement, names: &[&str]| {
            names.iter().find_map(|n| v.get(*n).and_then(Property::to_f32_lossy))
        };
        let mut out = IndexedMesh::default();
        for (i, v) in vertices.iter().enumerate() {
            let p = [scalar(v, &["x"]), scalar(v, &["y"]), scalar(v, &["z"])];
            let [Some(x), Some(y), Some(z)] = p else {
                return Err(bad(format!("vertex {i} lacks x, y or z")));
            };
            out.positions.push(Vec3::new(x, y, z));
            if let (Some(nx), Some(ny), Some(nz)) =
                (scalar(v, &["nx"]), scalar(v, &["ny"]), scalar(v, &["nz"]))
            {
                out.normals.push(Vec3::new(nx, ny, nz));
            }
            let u = scalar(v, &["s", "u", "texture_u"]);
            let t = scalar(v, &["t", "v", "texture_v"]);
            if let (Some(u), Some(t)) = (u, t) {
                out.uvs.push(Vec2::new(u, t));
            }
        }
        let n = out.positions.len();
        if out.normals.len() != n {
            out.normals.clear();
        }
        if out.uvs.len() != n {
            out.uvs.clear();
        }
        for (f, face) in faces.iter().enumerate() {
            let list = face.get("vertex_indices").or_else(|| face.get("vertex_index"));
            let idx: Vec<i64> = match list {
                Some(Property::ListInt(l)) => l.iter().map(|&i| i as i64).collect(),
                Some(Property::ListUInt(l)) => l.iter().map(|&i| i as i64).collect(),
                Some(Property::ListShort(l)) => l.iter().map(|&i| i as i64).collect(),
                Some(Property::ListUShort(l)) => l.iter().map(|&i| i as i64).collect(),
                Some(Property::ListUChar(l)) => l.iter().map(|&i| i as i64).collect(),
                Some(Property::ListChar(l)) => l.iter().map(|&i| i as i64).collect(),
                _ => return Err(bad(format!("face {f} has no integer vertex_indices list"))),
            };
            if idx.iter().any(|&i| i < 0 || i as usize >= n) {
                return Err(bad(format!("face {f}: vertex index out of range (the file has {n} vertices)")));
            }
            for k in 1..idx.len().saturating_sub(1) {
                out.faces.push([idx[0] as u32, idx[k] as u32, idx[k + 1] as u32]);
            }
        }
        out.check(path)?;
        Ok(out)
    }

    fn check(&self, path: &Path) -> Result<()> {
        if self.faces.is_empty() {
            return Err(Error::invalid(path, "the mesh has no faces"));
        }
        let n = self.positions.len() as u32;
        if self.faces.iter().flatten().any(|&i| i >= n) {
            return Err(Error::invalid(path, "a face indexes a vertex the file does not have"));
        }
        Ok(())
    }

    /// The triangle soup estimation works on; refuses a mesh without texture coordinates,
    /// naming the command that builds them.
    pub fn into_mesh(self, path: &Path) -> Result<Mesh> {
        if self.uvs.is_empty() {
            return Err(Error::invalid(path, format!("the mesh has no texture coordinates: {NO_UV_FIX}")));
        }
        let tris = self.faces.iter().map(|f| {
            let mut t = Triangle {
                p: f.map(|i| self.positions[i as usize]),
                n: [Vec3::ZERO; 3],
                uv: f.map(|i| self.uvs[i as usize]),
            };
            let face_n = t.face_normal();
            t.n = f.map(|i| {
                let n = self.normals.get(i as usize).map_or(Vec3::ZERO, |n| n.normalize_or_zero());
                if n == Vec3::ZERO || !n.is_finite() {
                    face_n
                } else {
                    n
                }
            });
            t
        });
        let mesh = Mesh::from_triangles(tris.collect::<Vec<_>>());
        if mesh.triangles.is_empty() {
            return Err(Error::invalid(path, "the mesh has no (non-degenerate) triangles"));
        }
        Ok(mesh)
    }

    /// Writes the mesh as OBJ (`v`, `vt` where present, `vn` where present), atomically.
    pub fn save_obj(&self, path: &Path) -> Result<()> {
        use std::fmt::Write;
        let mut s = String::from("# gpu-reflect mesh\n");
        for p in &self.positions {
            let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
        }
        for t in &self.uvs {
            let _ = writeln!(s, "vt {} {}", t.x, t.y);
        }
        for n in &self.normals {
            let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
        }
        let (uv, nr) = (!self.uvs.is_empty(), !self.normals.is_empty());
        for f in &self.faces {
            let corner = |i: u32| match (uv, nr) {
                (true, true) => format!("{0}/{0}/{0}", i + 1),
                (true, false) => format!("{0}/{0}", i + 1),
                (false, true) => format!("{0}//{0}", i + 1),
                (false, false) => format!("{}", i + 1),
            };
            let _ = writeln!(s, "f {} {} {}", corner(f[0]), corner(f[1]), corner(f[2]));
        }
        crate::util::fsutil::write_atomic(path, s.as_bytes())
    }
}
