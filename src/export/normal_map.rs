//! The shading normals of `normal.exr` as a tangent-space normal map, as glTF's `normalTexture`,
//! Blender and three.js read one: per mesh corner a MikkTSpace tangent (`bevy_mikktspace`, the
//! reference algorithm), and per texel the world normal in the frame (T, B, N) those tangents
//! give at its centre, B = (N × T)·w (glTF 2.0, `TANGENT`), stored as (n + 1)/2 in 8-bit linear
//! RGB. Texels that hold no normal of their own, and uncovered ones, are flat (0, 0, 1).

use crate::model::maps::ParamMaps;
use crate::scene::Scene;
use glam::{Vec2, Vec3};

/// The mesh's corners as MikkTSpace reads them (three per triangle, in the glb's order), and the
/// tangents found.
struct Corners<'a> {
    scene: &'a Scene,
    tangents: Vec<[f32; 4]>,
}

impl bevy_mikktspace::Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.scene.mesh.triangles.len()
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.scene.mesh.triangles[face].p[vert].to_array()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.scene.mesh.triangles[face].n[vert].normalize_or(Vec3::Z).to_array()
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        // With v growing upward (the capture format's, OpenGL's and Blender's), so that B points
        // up the image: glTF's normal textures have +X right and +Y up (toward the top row),
        // though its texture coordinates grow downward.
        self.scene.mesh.triangles[face].uv[vert].to_array()
    }
    fn set_tangent(&mut self, t: Option<bevy_mikktspace::TangentSpace>, face: usize, vert: usize) {
        self.tangents[3 * face + vert] = t.unwrap_or_default().tangent_encoded();
    }
}

/// A MikkTSpace tangent (xyz, and w the bitangent's sign) per corner of `scene`'s triangles, in
/// their order; a corner the algorithm leaves without one (a degenerate face) gets a unit vector
/// across its normal.
pub fn tangents(scene: &Scene) -> Vec<[f32; 4]> {
    let mut corners = Corners { scene, tangents: vec![[1.0, 0.0, 0.0, 1.0]; 3 * scene.mesh.triangles.len()] };
    // An error means no face had a usable tangent; the defaults stand.
    let _ = bevy_mikktspace::generate_tangents(&mut corners);
    // A face whose texture coordinates are degenerate gets a zero tangent: any unit vector
    // across its normal stands in (glTF wants unit tangents).
    for (k, t) in corners.tangents.iter_mut().enumerate() {
        let v = Vec3::from_slice(&t[..3]);
        if !v.is_finite() || v.length() <= 0.5 {
            let n = scene.mesh.triangles[k / 3].n[k % 3].normalize_or(Vec3::Z);
            *t = n.any_orthonormal_vector().extend(1.0).to_array();
        } else {
            *t = v.normalize().extend(if t[3] < 0.0 { -1.0 } else { 1.0 }).to_array();
        }
    }
    corners.tangents
}

/// The tangent frame (T, B, N) at point `p` of triangle `tri`, from the corner `tangents`
/// interpolated by `p`'s barycentric weights (T made orthogonal to N, B = (N × T)·w).
pub fn frame_at(scene: &Scene, tangents: &[[f32; 4]], tri: usize, p: Vec3) -> (Vec3, Vec3, Vec3) {
    let t = &scene.mesh.triangles[tri];
    let w = barycentric(t.p, p);
    let n = (t.n[0] * w[0] + t.n[1] * w[1] + t.n[2] * w[2]).normalize_or(t.face_normal());
    let c = |k: usize| Vec3::from_slice(&tangents[3 * tri + k][..3]);
    let tan = c(0) * w[0] + c(1) * w[1] + c(2) * w[2];
    let tan = (tan - n * n.dot(tan)).normalize_or(n.any_orthonormal_vector());
    let sign = if tangents[3 * tri][3] < 0.0 { -1.0 } else { 1.0 };
    (tan, n.cross(tan) * sign, n)
}

/// Barycentric weights of `p` (projected onto the triangle's plane) in triangle `v`.
fn barycentric(v: [Vec3; 3], p: Vec3) -> [f32; 3] {
    let (e1, e2, d) = (v[1] - v[0], v[2] - v[0], p - v[0]);
    let (a, b, c) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (x, y) = (d.dot(e1), d.dot(e2));
    let det = a * c - b * b;
    if det.abs() < 1e-30 {
        return [1.0, 0.0, 0.0];
    }
    let s = Vec2::new((c * x - b * y) / det, (a * y - b * x) / det);
    [1.0 - s.x - s.y, s.x, s.y]
}

/// The tangent-space normal map of `maps`' shading normals on `scene` (RGB, 8 bits, linear,
/// row 0 at the top as the maps), with `tangents` from [`tangents`]; `None` where the maps hold
/// no normals.
pub fn bake(scene: &Scene, maps: &ParamMaps, tangents: &[[f32; 4]]) -> Option<image::RgbImage> {
    if !maps.has_normals() {
        return None;
    }
    let byte = |v: f32| ((0.5 * (v.clamp(-1.0, 1.0) + 1.0)) * 255.0).round() as u8;
    let mut img = image::RgbImage::from_pixel(maps.width, maps.height, image::Rgb([128, 128, 255]));
    for (i, (p, x)) in maps.texels.iter().zip(&scene.atlas.texels).enumerate() {
        let (Some(x), Some(n)) = (x, p.own_normal()) else { continue };
        let (t, b, m) = frame_at(scene, tangents, x.tri as usize, x.pos);
        let local = Vec3::new(n.dot(t), n.dot(b), n.dot(m).max(0.0)).normalize_or(Vec3::Z);
        img.put_pixel(i as u32 % maps.width, i as u32 / maps.width, image::Rgb(local.to_array().map(byte)));
    }
    Some(img)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    /// A normal baked into tangent space and read back by glTF's rule (n = T x + B y + N z, B =
    /// (N × T)·w) is the world normal, to 8-bit precision, on a plane and on a curved mesh.
    #[test]
    fn baked_normals_read_back_by_gltfs_rule() {
        for mesh in [crate::truth::synth::plane(1.0, 4), crate::truth::synth::fold(0.2, 8, 16)] {
            let scene = Scene::new(mesh, 16, 16);
            let mut maps = ParamMaps::uniform(16, 16, [0.5; 3], 0.1, 0.1);
            for (i, p) in maps.texels.iter_mut().enumerate() {
                if let Some(x) = scene.atlas.texels[i] {
                    let turn = Quat::from_rotation_x(0.3 * (i as f32 * 0.7).sin())
                        * Quat::from_rotation_y(0.2 * (i as f32 * 0.3).cos());
                    p.set_normal(Some(turn * x.normal));
                }
            }
            let tangents = tangents(&scene);
            let img = bake(&scene, &maps, &tangents).expect("normals");
            let mut checked = 0;
            for (i, x) in scene.atlas.texels.iter().enumerate() {
                let Some(x) = x else { continue };
                let c = img.get_pixel(i as u32 % 16, i as u32 / 16).0.map(|v| v as f32 / 255.0 * 2.0 - 1.0);
                let (t, b, n) = frame_at(&scene, &tangents, x.tri as usize, x.pos);
                let back = (t * c[0] + b * c[1] + n * c[2]).normalize();
                let want = maps.texels[i].shading_normal(x.normal);
                let err = back.dot(want).clamp(-1.0, 1.0).acos().to_degrees();
                assert!(err < 0.7, "texel {i}: {err:.2}° off");
                checked += 1;
            }
            assert!(checked > 100, "only {checked} texels");
        }
    }

    /// MikkTSpace's tangent on a plane runs along ∂p/∂u of the glb's texture coordinates.
    #[test]
    fn the_tangent_follows_u() {
        let scene = Scene::new(crate::truth::synth::plane(1.0, 2), 8, 8);
        let tangents = tangents(&scene);
        for (k, t) in scene.mesh.triangles.iter().enumerate() {
            let uv = t.uv.map(|w| Vec2::new(w.x, 1.0 - w.y));
            let (e1, e2, d1, d2) = (t.p[1] - t.p[0], t.p[2] - t.p[0], uv[1] - uv[0], uv[2] - uv[0]);
            let dp_du = (e1 * d2.y - e2 * d1.y) / (d1.x * d2.y - d2.x * d1.y);
            for c in 0..3 {
                let tan = Vec3::from_slice(&tangents[3 * k + c][..3]);
                assert!(tan.dot(dp_du.normalize()) > 0.99, "triangle {k} corner {c}: {tan} against {dp_du}");
            }
        }
    }
}
