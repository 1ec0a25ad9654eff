//! Mirror of `shaders/bvh.wgsl` and `shaders/trace_rays.wgsl`: BVH traversal on the CPU, and a
//! brute-force scan of all triangles that checks it.

use crate::bvh::Bvh;
use crate::layout::{GpuHit, GpuRay, GpuTriangle, NONE};
use glam::{Vec2, Vec3};

const MISS: f32 = 3.0e38;

/// Möller–Trumbore, two-sided: `(t, u, v)` or `None`.
pub fn intersect_triangle(o: Vec3, d: Vec3, tri: &GpuTriangle, tmax: f32) -> Option<(f32, f32, f32)> {
    let (e1, e2) = (Vec3::from(tri.e1), Vec3::from(tri.e2));
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - Vec3::from(tri.v0);
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    if t <= 0.0 || t >= tmax {
        return None;
    }
    Some((t, u, v))
}

fn safe_inverse(d: Vec3) -> Vec3 {
    let e = 1e-30;
    let f = |x: f32| {
        if x.abs() < e {
            if x >= 0.0 {
                e
            } else {
                -e
            }
        } else {
            x
        }
    };
    Vec3::ONE / Vec3::new(f(d.x), f(d.y), f(d.z))
}

fn box_entry(o: Vec3, inv_d: Vec3, bmin: [f32; 3], bmax: [f32; 3], tmax: f32) -> f32 {
    let t0 = (Vec3::from(bmin) - o) * inv_d;
    let t1 = (Vec3::from(bmax) - o) * inv_d;
    let (tn, tf) = (t0.min(t1), t0.max(t1));
    let enter = tn.x.max(tn.y).max(tn.z.max(0.0));
    let exit = tf.x.min(tf.y).min(tf.z.min(tmax));
    if enter <= exit {
        enter
    } else {
        MISS
    }
}

impl Bvh {
    fn entry(&self, o: Vec3, inv_d: Vec3, i: u32, tmax: f32) -> f32 {
        let n = &self.nodes[i as usize];
        box_entry(o, inv_d, n.bmin, n.bmax, tmax)
    }

    /// Closest hit before `tmax`, as `trace_closest` in the shaders.
    pub fn trace_closest(&self, o: Vec3, d: Vec3, tmax: f32) -> GpuHit {
        let mut hit = GpuHit { t: tmax, u: 0.0, v: 0.0, tri: NONE };
        let inv_d = safe_inverse(d);
        if self.entry(o, inv_d, 0, tmax) >= MISS {
            return hit;
        }
        let mut stack = Vec::with_capacity(64);
        let mut at = 0u32;
        loop {
            let node = self.nodes[at as usize];
            if node.count > 0 {
                for tri in
                    &self.triangles[node.right_or_first as usize..(node.right_or_first + node.count) as usize]
                {
                    if let Some((t, u, v)) = intersect_triangle(o, d, tri, hit.t) {
                        hit = GpuHit { t, u, v, tri: tri.id };
                    }
                }
            } else {
                let (l, r) = (at + 1, node.right_or_first);
                let (tl, tr) = (self.entry(o, inv_d, l, hit.t), self.entry(o, inv_d, r, hit.t));
                if tl < MISS && tr < MISS {
                    stack.push(if tl <= tr { r } else { l });
                    at = if tl <= tr { l } else { r };
                    continue;
                }
                if tl < MISS {
                    at = l;
                    continue;
                }
                if tr < MISS {
                    at = r;
                    continue;
                }
            }
            match stack.pop() {
                Some(next) => at = next,
                None => break,
            }
        }
        hit
    }

    /// True when anything lies on the ray before `tmax`, as `trace_any` in the shaders.
    pub fn trace_any(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        let inv_d = safe_inverse(d);
        if self.entry(o, inv_d, 0, tmax) >= MISS {
            return false;
        }
        let mut stack = Vec::with_capacity(64);
        let mut at = 0u32;
        loop {
            let node = self.nodes[at as usize];
            if node.count > 0 {
                let tris = &self.triangles
                    [node.right_or_first as usize..(node.right_or_first + node.count) as usize];
                if tris.iter().any(|tri| intersect_triangle(o, d, tri, tmax).is_some()) {
                    return true;
                }
            } else {
                let (l, r) = (at + 1, node.right_or_first);
                let (tl, tr) = (self.entry(o, inv_d, l, tmax), self.entry(o, inv_d, r, tmax));
                if tl < MISS && tr < MISS {
                    stack.push(r);
                    at = l;
                    continue;
                }
                if tl < MISS {
                    at = l;
                    continue;
                }
                if tr < MISS {
                    at = r;
                    continue;
                }
            }
            match stack.pop() {
                Some(next) => at = next,
                None => break,
            }
        }
        false
    }

    /// Closest hit by testing every triangle: the oracle for [`Bvh::trace_closest`].
    pub fn trace_brute_force(&self, o: Vec3, d: Vec3, tmax: f32) -> GpuHit {
        let mut hit = GpuHit { t: tmax, u: 0.0, v: 0.0, tri: NONE };
        for tri in &self.triangles {
            if let Some((t, u, v)) = intersect_triangle(o, d, tri, hit.t) {
                hit = GpuHit { t, u, v, tri: tri.id };
            }
        }
        hit
    }

    /// The kernel `trace_rays` on the CPU: closest hit of each ray.
    pub fn trace_rays(&self, rays: &[GpuRay]) -> Vec<GpuHit> {
        use rayon::prelude::*;
        rays.par_iter().map(|r| self.trace_closest(r.origin.into(), r.dir.into(), r.tmax)).collect()
    }

    /// Surface data at a hit, as `surface_at` in the shaders.
    pub fn surface_at(&self, o: Vec3, d: Vec3, hit: &GpuHit) -> Surface {
        let s = &self.shading[hit.tri as usize];
        let w = 1.0 - hit.u - hit.v;
        let v3 = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
        Surface {
            pos: o + d * hit.t,
            normal: (v3(s.n0) * w + v3(s.n1) * hit.u + v3(s.n2) * hit.v).normalize(),
            geo_normal: Vec3::new(s.n0[3], s.n1[3], s.n2[3]),
            err: position_error(o, hit.t),
            uv: Vec2::new(s.uv01[0], s.uv01[1]) * w
                + Vec2::new(s.uv01[2], s.uv01[3]) * hit.u
                + Vec2::new(s.uv2[0], s.uv2[1]) * hit.v,
        }
    }
}

/// A point on the surface with its normals and texture coordinate.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Position.
    pub pos: Vec3,
    /// Unit shading normal.
    pub normal: Vec3,
    /// Unit face normal (front side).
    pub geo_normal: Vec3,
    /// Texture coordinate.
    pub uv: Vec2,
    /// Bound on the error of `pos` (`position_error` in bvh.wgsl).
    pub err: f32,
}

/// 8 ulps of the largest magnitude that enters o + d·t, as `position_error` in bvh.wgsl.
pub fn position_error(o: Vec3, t: f32) -> f32 {
    (o.abs().max_element() + t) * 1.0e-6
}

/// Texel index of a texture coordinate, clamped to the atlas, as `texel_of` in the shaders.
pub fn texel_of(uv: Vec2, width: u32, height: u32) -> u32 {
    let i = (uv.x * width as f32).floor().clamp(0.0, (width - 1) as f32) as u32;
    let j = ((1.0 - uv.y) * height as f32).floor().clamp(0.0, (height - 1) as f32) as u32;
    j * width + i
}
