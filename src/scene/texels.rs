//! The texel atlas: per texel of the parameter maps, the surface point, normal and triangle it
//! stands for (capture-format.md, texel layout). Texels whose centre lies in a triangle take that
//! triangle; texels that a triangle only touches (seams, thin charts) take the nearest point of
//! the nearest touching triangle, so no touched texel is lost.

use crate::capture::mesh::Mesh;
use glam::{Vec2, Vec3};

/// What one texel stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Texel {
    /// Surface point.
    pub pos: Vec3,
    /// Unit shading normal.
    pub normal: Vec3,
    /// Mesh triangle.
    pub tri: u32,
    /// True when the centre lies inside the triangle in UV space.
    pub centre_inside: bool,
}

/// Texels of a `width × height` grid; `None` where no triangle covers the texel.
#[derive(Clone, Debug)]
pub struct TexelAtlas {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major from the top row.
    pub texels: Vec<Option<Texel>>,
    /// Texels whose centre lies in triangles at different surface points (overlapping charts).
    pub overlapping: usize,
}

/// Barycentrics (u, v) of `p` in the 2-D triangle (a, b, c): p = a + u (b − a) + v (c − a).
fn barycentric(p: Vec2, a: Vec2, b: Vec2, c: Vec2) -> Option<(f32, f32)> {
    let (e1, e2, d) = (b - a, c - a, p - a);
    let det = e1.perp_dot(e2);
    if det.abs() < 1e-20 {
        return None;
    }
    Some((d.perp_dot(e2) / det, e1.perp_dot(d) / det))
}

/// Closest point of the 2-D triangle to `p`, as clamped barycentrics.
fn closest_barycentric(p: Vec2, a: Vec2, b: Vec2, c: Vec2) -> (f32, f32, f32) {
    let seg = |p: Vec2, x: Vec2, y: Vec2| {
        let t = ((p - x).dot(y - x) / (y - x).length_squared().max(1e-30)).clamp(0.0, 1.0);
        (t, (x + (y - x) * t).distance(p))
    };
    let (tab, dab) = seg(p, a, b);
    let (tac, dac) = seg(p, a, c);
    let (tbc, dbc) = seg(p, b, c);
    if dab <= dac && dab <= dbc {
        (tab, 0.0, dab)
    } else if dac <= dbc {
        (0.0, tac, dac)
    } else {
        (1.0 - tbc, tbc, dbc)
    }
}

impl TexelAtlas {
    /// Rasterises the mesh's UV charts into the texel grid.
    pub fn build(mesh: &Mesh, width: u32, height: u32) -> TexelAtlas {
        let (w, h) = (width as f32, height as f32);
        let mut texels: Vec<Option<Texel>> = vec![None; (width * height) as usize];
        let mut best_dist = vec![f32::MAX; texels.len()];
        let mut overlap = vec![false; texels.len()];
        let mut overlapping = 0;
        // A texel is touched when the triangle comes within half a texel diagonal of its centre.
        let touch = std::f32::consts::FRAC_1_SQRT_2;
        for (ti, t) in mesh.triangles.iter().enumerate() {
            // Texel-space coordinates: x = u·W, y = (1 − v)·H; centres at integer + 0.5.
            let q: [Vec2; 3] = t.uv.map(|uv| Vec2::new(uv.x * w, (1.0 - uv.y) * h));
            let size = t.p[0].distance(t.p[1]).max(t.p[1].distance(t.p[2])).max(t.p[2].distance(t.p[0]));
            let lo = q[0].min(q[1]).min(q[2]) - Vec2::splat(1.0);
            let hi = q[0].max(q[1]).max(q[2]) + Vec2::splat(1.0);
            let (i0, j0) = (lo.x.floor().max(0.0) as u32, lo.y.floor().max(0.0) as u32);
            let (i1, j1) = (hi.x.ceil().min(w - 1.0) as u32, hi.y.ceil().min(h - 1.0) as u32);
            for j in j0..=j1.max(j0) {
                for i in i0..=i1.max(i0) {
                    if i >= width || j >= height {
                        continue;
                    }
                    let c = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
                    let Some((u, v)) = barycentric(c, q[0], q[1], q[2]) else { continue };
                    let k = (j * width + i) as usize;
                    let inside = u >= 0.0 && v >= 0.0 && u + v <= 1.0;
                    let (u, v, dist) =
                        if inside { (u, v, 0.0) } else { closest_barycentric(c, q[0], q[1], q[2]) };
                    if dist > touch {
                        continue;
                    }
                    if inside && best_dist[k] == 0.0 {
                        // Inside two triangles that put it at different surface points (not a
                        // shared edge, not a duplicated face): the charts overlap.
                        let elsewhere =
                            texels[k].is_some_and(|x| x.pos.distance(t.point(u, v)) > 0.01 * size);
                        if elsewhere && !overlap[k] {
                            overlap[k] = true;
                            overlapping += 1;
                        }
                        continue;
                    }
                    if dist < best_dist[k] {
                        best_dist[k] = dist;
                        texels[k] = Some(Texel {
                            pos: t.point(u, v),
                            normal: t.normal(u, v),
                            tri: ti as u32,
                            centre_inside: inside,
                        });
                    }
                }
            }
        }
        TexelAtlas { width, height, texels, overlapping }
    }

    /// Number of covered texels.
    pub fn covered(&self) -> usize {
        self.texels.iter().filter(|t| t.is_some()).count()
    }
}
