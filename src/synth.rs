//! Procedural scenes with UV atlases: a plane, a closed sphere seen from inside, and the paper's
//! Object A (two plates folded at 90°).

use crate::capture::mesh::{Mesh, Triangle};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// A flat rectangular patch `origin + a·s + b·t` (s, t ∈ [0, 1]) split into `nu × nv` quads,
/// wound so its front faces `front`, mapped onto the UV rectangle `uv0..uv1`.
pub fn patch(origin: Vec3, a: Vec3, b: Vec3, front: Vec3, n: (u32, u32), uv0: Vec2, uv1: Vec2) -> Vec<Triangle> {
    let (nu, nv) = n;
    let normal = front.normalize();
    let flip = a.cross(b).dot(front) < 0.0;
    let vert = |i: u32, j: u32| {
        let (s, t) = (i as f32 / nu as f32, j as f32 / nv as f32);
        (origin + a * s + b * t, uv0 + (uv1 - uv0) * Vec2::new(s, t))
    };
    let mut out = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let q = [vert(i, j), vert(i + 1, j), vert(i + 1, j + 1), vert(i, j + 1)];
            for tri in [[0, 1, 2], [0, 2, 3]] {
                let mut idx = tri;
                if flip {
                    idx.swap(1, 2);
                }
                out.push(Triangle { p: idx.map(|k| q[k].0), n: [normal; 3], uv: idx.map(|k| q[k].1) });
            }
        }
    }
    out
}

/// A square plate of side `size` in the z = 0 plane facing +z, centred at the origin.
pub fn plane(size: f32, n: u32) -> Mesh {
    let h = size * 0.5;
    Mesh::from_triangles(patch(Vec3::new(-h, -h, 0.0), Vec3::X * size, Vec3::Y * size, Vec3::Z, (n, n), Vec2::ZERO, Vec2::ONE))
}

/// A closed UV sphere of radius `r` whose front faces point inward, with smooth inward normals.
/// u = φ / 2π, v = 1 − θ / π.
pub fn sphere_inside(r: f32, n_theta: u32, n_phi: u32) -> Mesh {
    let point = |i: u32, j: u32| {
        let (theta, phi) = (PI * j as f32 / n_theta as f32, 2.0 * PI * i as f32 / n_phi as f32);
        let dir = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
        (dir * r, -dir, Vec2::new(i as f32 / n_phi as f32, 1.0 - j as f32 / n_theta as f32))
    };
    let mut tris = Vec::new();
    for j in 0..n_theta {
        for i in 0..n_phi {
            let q = [point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)];
            for idx in [[0usize, 1, 2], [0, 2, 3]] {
                let mut t = Triangle { p: idx.map(|k| q[k].0), n: idx.map(|k| q[k].1), uv: idx.map(|k| q[k].2) };
                if t.face_normal().dot(t.n[0] + t.n[1] + t.n[2]) < 0.0 {
                    t.p.swap(1, 2);
                    t.n.swap(1, 2);
                    t.uv.swap(1, 2);
                }
                tris.push(t);
            }
        }
    }
    Mesh::from_triangles(tris)
}

/// The paper's Object A: two square plates of side `size` meeting at 90° along the y axis,
/// opening toward +z. Plate A (x < 0) maps to u ∈ [0, 0.5), plate B to u ∈ [0.5, 1), with a
/// one-texel-wide gap at `tex` texels so the charts never share a texel.
pub fn fold(size: f32, n: u32, tex: u32) -> Mesh {
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let (a_dir, b_dir) = (Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s));
    let down = Vec3::new(0.0, -size * 0.5, 0.0);
    let gap = 1.0 / tex.max(2) as f32;
    let mut tris = patch(
        down,
        a_dir * size,
        Vec3::Y * size,
        Vec3::new(s, 0.0, s),
        (n, n),
        Vec2::new(0.5 - gap, gap),
        Vec2::new(gap, 1.0 - gap),
    );
    tris.extend(patch(
        down,
        b_dir * size,
        Vec3::Y * size,
        Vec3::new(-s, 0.0, s),
        (n, n),
        Vec2::new(0.5 + gap, gap),
        Vec2::new(1.0 - gap, 1.0 - gap),
    ));
    Mesh::from_triangles(tris)
}
