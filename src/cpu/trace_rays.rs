//! Mirror of `shaders/bvh.wgsl` and `shaders/trace_rays.wgsl`: BVH traversal on the CPU, and a
//! brute-force scan of all triangles that checks it.

use crate::model::layout::{GpuHit, GpuRay, GpuTriangle, BVH_LEAF, NONE};
use crate::scene::bvh::{child_box, leaf_triangles, Bvh};
use glam::{Vec2, Vec3};

const MISS: f32 = 3.0e38;

/// Entries of the traversal stack the shaders keep in registers (`REGISTER_STACK` in
/// `bvh.wgsl`); a ray that needs more is traced again with an array stack (`traverse_deep`).
pub const REGISTER_STACK: usize = 12;

/// Entries of the array stack (`STACK_SIZE` in `common.wgsl`): the deepest a tree of
/// [`crate::scene::bvh::MAX_TRIANGLES`] gets.
pub const STACK_SIZE: usize = 64;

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

/// Entry distance of the ray into a child box of a packed node (`child_entry` in the shaders), the
/// ray's origin and inverse direction on the BVH's grid: `MISS` when it misses before `tmax`.
fn child_entry(oq: Vec3, inv_dq: Vec3, c: &[u32; 4], tmax: f32) -> f32 {
    let (bmin, bmax) = child_box(c);
    let t0 = (bmin - oq) * inv_dq;
    let t1 = (bmax - oq) * inv_dq;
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
    /// Closest hit before `tmax`, as `trace_closest` in the shaders.
    pub fn trace_closest(&self, o: Vec3, d: Vec3, tmax: f32) -> GpuHit {
        self.traverse(o, d, tmax, false).0
    }

    /// True when anything lies on the ray before `tmax`, as `trace_any` in the shaders.
    pub fn trace_any(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        self.traverse(o, d, tmax, true).0.tri != NONE
    }

    /// The most entries the closest-hit traversal of this ray holds on its stack (beyond
    /// [`REGISTER_STACK`], the shaders fall back to an array stack).
    pub fn stack_needed(&self, o: Vec3, d: Vec3, tmax: f32) -> usize {
        self.traverse(o, d, tmax, false).1
    }

    /// The traversal of `bvh.wgsl` (`visit` and its loops): nearer child first, leaves tested
    /// where their parent is; with `first`, it stops at the first hit. Also returns the deepest
    /// the stack grew.
    fn traverse(&self, o: Vec3, d: Vec3, tmax: f32, first: bool) -> (GpuHit, usize) {
        let mut hit = GpuHit { t: tmax, u: 0.0, v: 0.0, tri: NONE };
        let inv_d = safe_inverse(d);
        let (origin, scale) = (Vec3::from(self.grid.origin), Vec3::from(self.grid.scale));
        let (oq, inv_dq) = ((o - origin) * scale, inv_d / scale);
        // The tree's depth stays within the shaders' STACK_SIZE (bvh.rs): an array, no
        // allocation per ray.
        let mut stack = [0u32; STACK_SIZE];
        let mut sp = 0;
        let mut deepest = 0;
        let mut at = 0u32;
        loop {
            let node = &self.nodes[at as usize];
            let tl = child_entry(oq, inv_dq, &node.l, hit.t);
            let tr = child_entry(oq, inv_dq, &node.r, hit.t);
            for (t, c) in [(tl, node.l[3]), (tr, node.r[3])] {
                let Some(leaf) = leaf_triangles(c).filter(|_| t < MISS) else { continue };
                for tri in &self.triangles[leaf] {
                    if let Some((t, u, v)) = intersect_triangle(o, d, tri, hit.t) {
                        hit = GpuHit { t, u, v, tri: tri.id };
                    }
                }
            }
            if first && hit.tri != NONE {
                break;
            }
            // `hit.t` may have shrunk at a leaf; MISS bounds a `tmax` beyond it (f32::MAX).
            let gl = tl < hit.t.min(MISS) && node.l[3] & BVH_LEAF == 0;
            let gr = tr < hit.t.min(MISS) && node.r[3] & BVH_LEAF == 0;
            if gl && gr {
                let near_left = tl <= tr;
                stack[sp] = if near_left { node.r[3] } else { node.l[3] };
                sp += 1;
                deepest = deepest.max(sp);
                at = if near_left { node.l[3] } else { node.r[3] };
            } else if gl {
                at = node.l[3];
            } else if gr {
                at = node.r[3];
            } else {
                if sp == 0 {
                    break;
                }
                sp -= 1;
                at = stack[sp];
            }
        }
        (hit, deepest)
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
