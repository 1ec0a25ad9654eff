//! Bounding volume hierarchy: binned-SAH build on the host, flattened to the GPU layout of
//! [`BvhNode`]; the CPU traversal in `src/cpu/trace_rays.rs` reads it exactly as the WGSL does.

use crate::capture::mesh::Mesh;
use crate::layout::{BvhNode, GpuTriangle, TriangleShading};
use glam::Vec3;

const BINS: usize = 16;
const LEAF_MAX: usize = 4;
/// Deepest tree the fixed traversal stack (64 entries) allows with margin.
const MAX_DEPTH: usize = 48;

/// The flattened BVH and the triangles in its order.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    /// Nodes, root first, depth-first order.
    pub nodes: Vec<BvhNode>,
    /// Triangles in leaf order, each carrying its mesh index.
    pub triangles: Vec<GpuTriangle>,
    /// Per mesh triangle: shading normals and UVs.
    pub shading: Vec<TriangleShading>,
}

#[derive(Clone, Copy)]
struct Aabb {
    lo: Vec3,
    hi: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb { lo: Vec3::splat(f32::MAX), hi: Vec3::splat(f32::MIN) };
    fn grow(&mut self, p: Vec3) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }
    fn merge(&mut self, o: &Aabb) {
        self.lo = self.lo.min(o.lo);
        self.hi = self.hi.max(o.hi);
    }
    fn area(&self) -> f32 {
        let d = (self.hi - self.lo).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
}

struct Prim {
    bounds: Aabb,
    centroid: Vec3,
    index: u32,
}

impl Bvh {
    /// Builds the BVH of a mesh.
    pub fn build(mesh: &Mesh) -> Bvh {
        let mut prims: Vec<Prim> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let mut b = Aabb::EMPTY;
                t.p.iter().for_each(|&p| b.grow(p));
                Prim { bounds: b, centroid: (b.lo + b.hi) * 0.5, index: i as u32 }
            })
            .collect();
        let mut nodes = Vec::with_capacity(2 * prims.len().max(1));
        if !prims.is_empty() {
            let n = prims.len();
            build_node(&mut prims, 0, n, 0, &mut nodes);
        } else {
            nodes.push(BvhNode { bmin: [1.0; 3], bmax: [-1.0; 3], right_or_first: 0, count: 0 });
        }
        let triangles = prims
            .iter()
            .map(|p| {
                let t = &mesh.triangles[p.index as usize];
                GpuTriangle {
                    v0: t.p[0].into(),
                    id: p.index,
                    e1: (t.p[1] - t.p[0]).into(),
                    e2: (t.p[2] - t.p[0]).into(),
                    ..Default::default()
                }
            })
            .collect();
        let shading = mesh
            .triangles
            .iter()
            .map(|t| {
                let f = t.face_normal();
                TriangleShading {
                    n0: t.n[0].extend(f.x).into(),
                    n1: t.n[1].extend(f.y).into(),
                    n2: t.n[2].extend(f.z).into(),
                    uv01: [t.uv[0].x, t.uv[0].y, t.uv[1].x, t.uv[1].y],
                    uv2: [t.uv[2].x, t.uv[2].y, 0.0, 0.0],
                }
            })
            .collect();
        Bvh { nodes, triangles, shading }
    }
}

fn leaf(start: usize, end: usize, bounds: Aabb, nodes: &mut Vec<BvhNode>) {
    nodes.push(BvhNode {
        bmin: bounds.lo.into(),
        bmax: bounds.hi.into(),
        right_or_first: start as u32,
        count: (end - start) as u32,
    });
}

fn build_node(prims: &mut [Prim], start: usize, end: usize, depth: usize, nodes: &mut Vec<BvhNode>) {
    let mut bounds = Aabb::EMPTY;
    let mut cbounds = Aabb::EMPTY;
    for p in &prims[start..end] {
        bounds.merge(&p.bounds);
        cbounds.grow(p.centroid);
    }
    let n = end - start;
    if n <= LEAF_MAX || depth >= MAX_DEPTH {
        return leaf(start, end, bounds, nodes);
    }
    // Binned SAH over the widest centroid axis.
    let extent = cbounds.hi - cbounds.lo;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let (lo, ext) = (cbounds.lo[axis], extent[axis]);
    let bin_of = |c: Vec3| (((c[axis] - lo) / ext * BINS as f32) as usize).min(BINS - 1);
    let mut best: Option<(f32, usize)> = None;
    if ext > 0.0 {
        let mut bins = [(Aabb::EMPTY, 0usize); BINS];
        for p in &prims[start..end] {
            let b = &mut bins[bin_of(p.centroid)];
            b.0.merge(&p.bounds);
            b.1 += 1;
        }
        for split in 1..BINS {
            let (mut l, mut r) = (Aabb::EMPTY, Aabb::EMPTY);
            let (mut nl, mut nr) = (0, 0);
            for b in &bins[..split] {
                l.merge(&b.0);
                nl += b.1;
            }
            for b in &bins[split..] {
                r.merge(&b.0);
                nr += b.1;
            }
            let cost = l.area() * nl as f32 + r.area() * nr as f32;
            if nl > 0 && nr > 0 && best.is_none_or(|b| cost < b.0) {
                best = Some((cost, split));
            }
        }
    }
    let mid = match best {
        // Too few triangles for a split to pay: stay a leaf.
        Some((cost, _)) if n <= 2 * LEAF_MAX && cost >= bounds.area() * n as f32 => {
            return leaf(start, end, bounds, nodes)
        }
        Some((_, split)) => {
            let slice = &mut prims[start..end];
            let mut i = 0;
            for j in 0..slice.len() {
                if bin_of(slice[j].centroid) < split {
                    slice.swap(i, j);
                    i += 1;
                }
            }
            start + i
        }
        // Centroids coincide on the axis: split by count.
        None => start + n / 2,
    };
    let me = nodes.len();
    nodes.push(BvhNode { bmin: bounds.lo.into(), bmax: bounds.hi.into(), right_or_first: 0, count: 0 });
    build_node(prims, start, mid, depth + 1, nodes);
    nodes[me].right_or_first = nodes.len() as u32;
    build_node(prims, mid, end, depth + 1, nodes);
}
