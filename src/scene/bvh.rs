//! Bounding volume hierarchy: a binned-SAH binary tree built on the host, packed to the GPU
//! layout of [`BvhNode`] (both children's boxes in one node, as 16-bit coordinates on a
//! [`BvhGrid`]); the CPU traversal in `src/cpu/trace_rays.rs` reads it exactly as the WGSL does.
//!
//! Why this layout: on lavapipe a load from a storage buffer costs a few cycles per word and
//! lane, and loads were most of a traversal's time. The binary tree's 32-byte nodes cost three
//! loads per step (the node, then both children's boxes); a packed node is one 32-byte load.

use crate::capture::mesh::Mesh;
use crate::model::layout::{BvhGrid, BvhNode, GpuTriangle, TriangleShading, BVH_LEAF};
use glam::Vec3;

const BINS: usize = 16;
const LEAF_MAX: usize = 4;
/// Depth beyond which a subtree is split by count, not by SAH. With the count splits a leaf
/// needs below it (at most 2²⁶ triangles in leaves of 31), a tree stays within the traversal's
/// 64-entry stack.
const MAX_DEPTH: usize = 40;
/// Most triangles a leaf holds (5 bits of a child reference).
const LEAF_LIMIT: usize = 31;
/// Most triangles a BVH holds (26 bits of a child reference; the mesh loader's limit).
pub use crate::capture::mesh::MAX_TRIANGLES;
/// Grid units across the scene's box: 16-bit coordinates, with room to round outward.
const GRID_SPAN: f32 = 65534.0;

/// The flattened BVH and the triangles in its order.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    /// Packed nodes, root first: one per inner node of the binary tree (a tree of one leaf gets
    /// one node, whose right child is an empty leaf).
    pub nodes: Vec<BvhNode>,
    /// The grid of the nodes' box coordinates.
    pub grid: BvhGrid,
    /// Triangles in leaf order, each carrying its mesh index.
    pub triangles: Vec<GpuTriangle>,
    /// Per mesh triangle: shading normals and UVs.
    pub shading: Vec<TriangleShading>,
}

/// A node of the binary tree as built: leaves have `count > 0` and hold triangles
/// `first..first + count`; an inner node's left child is the next node, its right one at
/// `right_or_first`.
#[derive(Clone, Copy)]
struct BuildNode {
    bounds: Aabb,
    right_or_first: u32,
    count: u32,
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
    /// Builds the BVH of a mesh of at most [`MAX_TRIANGLES`] triangles.
    pub fn build(mesh: &Mesh) -> Bvh {
        assert!(mesh.triangles.len() <= MAX_TRIANGLES, "a BVH holds at most {MAX_TRIANGLES} triangles");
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
        let mut tree = Vec::with_capacity(2 * prims.len().max(1));
        if !prims.is_empty() {
            let n = prims.len();
            build_node(&mut prims, 0, n, 0, &mut tree);
        } else {
            tree.push(BuildNode { bounds: Aabb::EMPTY, right_or_first: 0, count: 0 });
        }
        let (nodes, grid) = pack(&tree);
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
        Bvh { nodes, grid, triangles, shading }
    }
}

/// The grid of a tree's box coordinates: the root's box over [0, GRID_SPAN] on each axis (an axis
/// the box is flat on gets a millionth of its longest side).
fn grid_of(root: &Aabb) -> BvhGrid {
    if !(root.lo.cmple(root.hi).all()) {
        return BvhGrid { scale: [1.0; 3], ..Default::default() }; // no triangles
    }
    let extent = (root.hi - root.lo).max(Vec3::ZERO);
    let extent = extent.max(Vec3::splat((extent.max_element() * 1e-6).max(1e-30)));
    BvhGrid { origin: root.lo.into(), scale: (Vec3::splat(GRID_SPAN) / extent).into(), ..Default::default() }
}

/// A child of a packed node: its box on the grid, rounded outward (in f64, so the rounding
/// itself never cuts into the box), and `reference`.
fn packed_child(bounds: &Aabb, grid: &BvhGrid, reference: u32) -> [u32; 4] {
    let on_grid = |p: Vec3, round: fn(f64) -> f64| -> [u32; 3] {
        std::array::from_fn(|k| {
            round((p[k] as f64 - grid.origin[k] as f64) * grid.scale[k] as f64).clamp(0.0, 65535.0) as u32
        })
    };
    let (lo, hi) = (on_grid(bounds.lo, f64::floor), on_grid(bounds.hi, f64::ceil));
    [lo[0] | lo[1] << 16, lo[2] | hi[0] << 16, hi[1] | hi[2] << 16, reference]
}

/// The triangles of child reference `c` when it is a leaf ([`BVH_LEAF`] set), as `test_leaf` in
/// the shaders decodes them.
pub(crate) fn leaf_triangles(c: u32) -> Option<std::ops::Range<usize>> {
    let first = (c & 0x03ff_ffff) as usize;
    (c & BVH_LEAF != 0).then(|| first..first + ((c >> 26) & 31) as usize)
}

/// The box of a packed child in grid units, `(min, max)`, as `child_entry` in the shaders reads it.
pub(crate) fn child_box(c: &[u32; 4]) -> (Vec3, Vec3) {
    let (lo, hi) = (|w: u32| (w & 0xffff) as f32, |w: u32| (w >> 16) as f32);
    (Vec3::new(lo(c[0]), hi(c[0]), lo(c[1])), Vec3::new(hi(c[1]), lo(c[2]), hi(c[2])))
}

/// Packs the binary tree: one node per inner node, in the tree's depth-first order.
fn pack(tree: &[BuildNode]) -> (Vec<BvhNode>, BvhGrid) {
    let grid = grid_of(&tree[0].bounds);
    let leaf = |n: &BuildNode| {
        debug_assert!(n.count as usize <= LEAF_LIMIT);
        BVH_LEAF | n.count << 26 | n.right_or_first
    };
    if tree[0].count > 0 || tree.len() == 1 {
        // A single leaf (or an empty mesh): the right child is a leaf of no triangles.
        let root = &tree[0];
        let empty = BVH_LEAF;
        let l = if root.count > 0 { leaf(root) } else { empty };
        let node =
            BvhNode { l: packed_child(&root.bounds, &grid, l), r: packed_child(&root.bounds, &grid, empty) };
        return (vec![node], grid);
    }
    let mut index = vec![u32::MAX; tree.len()];
    let mut next = 0;
    for (i, n) in tree.iter().enumerate() {
        if n.count == 0 {
            index[i] = next;
            next += 1;
        }
    }
    let child = |i: usize| {
        let n = &tree[i];
        packed_child(&n.bounds, &grid, if n.count > 0 { leaf(n) } else { index[i] })
    };
    let nodes = tree
        .iter()
        .enumerate()
        .filter(|(_, n)| n.count == 0)
        .map(|(i, n)| BvhNode { l: child(i + 1), r: child(n.right_or_first as usize) })
        .collect();
    (nodes, grid)
}

fn leaf(start: usize, end: usize, bounds: Aabb, nodes: &mut Vec<BuildNode>) {
    nodes.push(BuildNode { bounds, right_or_first: start as u32, count: (end - start) as u32 });
}

fn build_node(prims: &mut [Prim], start: usize, end: usize, depth: usize, nodes: &mut Vec<BuildNode>) {
    let mut bounds = Aabb::EMPTY;
    let mut cbounds = Aabb::EMPTY;
    for p in &prims[start..end] {
        bounds.merge(&p.bounds);
        cbounds.grow(p.centroid);
    }
    let n = end - start;
    if n <= LEAF_MAX || (depth >= MAX_DEPTH && n <= LEAF_LIMIT) {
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
    if ext > 0.0 && depth < MAX_DEPTH {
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
    nodes.push(BuildNode { bounds, right_or_first: 0, count: 0 });
    build_node(prims, start, mid, depth + 1, nodes);
    nodes[me].right_or_first = nodes.len() as u32;
    build_node(prims, mid, end, depth + 1, nodes);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::synth;

    /// The triangles under child reference `c`.
    fn under(bvh: &Bvh, c: u32, out: &mut Vec<usize>) {
        if let Some(tris) = leaf_triangles(c) {
            out.extend(tris);
        } else {
            let n = bvh.nodes[c as usize];
            under(bvh, n.l[3], out);
            under(bvh, n.r[3], out);
        }
    }

    #[test]
    fn every_packed_box_holds_its_triangles() {
        for mesh in [synth::plane(1.0, 8), synth::fold(0.2, 12, 64), synth::sphere_inside(0.5, 40, 40)] {
            let bvh = Bvh::build(&mesh);
            let (origin, scale) = (Vec3::from(bvh.grid.origin), Vec3::from(bvh.grid.scale));
            let mut seen = 0;
            for node in &bvh.nodes {
                for c in [node.l, node.r] {
                    let (qmin, qmax) = child_box(&c);
                    let (bmin, bmax) = (origin + qmin / scale, origin + qmax / scale);
                    let mut tris = Vec::new();
                    under(&bvh, c[3], &mut tris);
                    for t in tris {
                        let t = &bvh.triangles[t];
                        for p in [
                            Vec3::from(t.v0),
                            Vec3::from(t.v0) + Vec3::from(t.e1),
                            Vec3::from(t.v0) + Vec3::from(t.e2),
                        ] {
                            assert!(p.cmpge(bmin).all() && p.cmple(bmax).all(), "{p} outside {bmin}..{bmax}");
                        }
                    }
                }
                seen += 1;
            }
            // Every triangle is under the root exactly once.
            let mut all = Vec::new();
            under(&bvh, 0, &mut all);
            all.sort_unstable();
            assert_eq!(all, (0..mesh.triangles.len()).collect::<Vec<_>>());
            assert_eq!(seen, bvh.nodes.len());
        }
    }

    #[test]
    fn a_tree_of_one_leaf_or_none_is_one_node() {
        let one = Bvh::build(&synth::plane(1.0, 1));
        assert_eq!(one.nodes.len(), 1);
        let hit = one.trace_closest(Vec3::new(0.1, 0.1, 1.0), Vec3::NEG_Z, 1e30);
        assert!(hit.tri != crate::model::layout::NONE && (hit.t - 1.0).abs() < 1e-6, "{hit:?}");
        let none = Bvh::build(&crate::capture::mesh::Mesh::from_triangles(Vec::new()));
        assert_eq!(none.nodes.len(), 1);
        assert_eq!(none.trace_closest(Vec3::ZERO, Vec3::Z, 1e30).tri, crate::model::layout::NONE);
    }
}
