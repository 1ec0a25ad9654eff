// The scene bind group (group 1) and BVH traversal, prepended after common.wgsl to every stage
// that traces rays. Mirrored by src/cpu/trace_rays.rs; the node layout is BvhNode's (src/model/layout.rs).
//
// On lavapipe a load from a storage buffer costs a few cycles per word and lane, and an array
// indexed per lane (a stack) costs as much: a packed node tests both children in one 32-byte
// load, a triangle loads its 9 floats (its id only once a hit is final), and the traversal keeps
// its stack in registers, falling back to an array stack for the rare ray that needs more.

// A mesh of millions of triangles outgrows one storage binding (128 MiB on lavapipe), so each
// array is split into chunks of 2^SHIFT entries, each its own binding (those a small scene does
// not need are bound to a one-entry buffer). The accessors bvh_node, tri_edges, tri_id and
// tri_shading_of come from scene_one.wgsl (a scene of one chunk per array: the first chunk read
// directly, as fast as one binding) or scene_chunked.wgsl (any scene; a compare per load made
// the traversal about 40% slower on lavapipe, so it is compiled only for a scene that needs
// it). Mirrored by src/gpu/scene.rs (the chunk sizes and counts).
const NODE_SHIFT: u32 = 21u;
const TRI_SHIFT: u32 = 21u;
const SHADING_SHIFT: u32 = 20u;
@group(1) @binding(0) var<storage, read> bvh_nodes0: array<BvhNode>;
@group(1) @binding(1) var<storage, read> bvh_nodes1: array<BvhNode>;
@group(1) @binding(2) var<storage, read> bvh_nodes2: array<BvhNode>;
@group(1) @binding(3) var<storage, read> bvh_nodes3: array<BvhNode>;
@group(1) @binding(4) var<storage, read> bvh_tris0: array<GpuTriangle>;
@group(1) @binding(5) var<storage, read> bvh_tris1: array<GpuTriangle>;
@group(1) @binding(6) var<storage, read> bvh_tris2: array<GpuTriangle>;
@group(1) @binding(7) var<storage, read> bvh_tris3: array<GpuTriangle>;
@group(1) @binding(8) var<storage, read> bvh_tris4: array<GpuTriangle>;
@group(1) @binding(9) var<storage, read> tri_shading0: array<TriangleShading>;
@group(1) @binding(10) var<storage, read> tri_shading1: array<TriangleShading>;
@group(1) @binding(11) var<storage, read> tri_shading2: array<TriangleShading>;
@group(1) @binding(12) var<storage, read> tri_shading3: array<TriangleShading>;
@group(1) @binding(13) var<storage, read> tri_shading4: array<TriangleShading>;
@group(1) @binding(14) var<storage, read> tri_shading5: array<TriangleShading>;
@group(1) @binding(15) var<storage, read> tri_shading6: array<TriangleShading>;
@group(1) @binding(16) var<storage, read> tri_shading7: array<TriangleShading>;
@group(1) @binding(17) var<storage, read> tri_shading8: array<TriangleShading>;
@group(1) @binding(18) var<storage, read> tri_shading9: array<TriangleShading>;
@group(1) @binding(19) var<storage, read> bvh_grid: BvhGrid;

// A triangle's vertex and edges, the part of GpuTriangle the traversal loads.
struct TriEdges { v0: vec3<f32>, e1: vec3<f32>, e2: vec3<f32> }


const MISS: f32 = 3.0e38;
const BVH_LEAF: u32 = 0x80000000u;
// Entries of the register stack (s0, s1, s2 in `traverse`).
const REGISTER_STACK: u32 = 12u;

// A ray as the traversal uses it: its origin and inverse direction also on the BVH's grid.
struct TraceRay { o: vec3<f32>, d: vec3<f32>, oq: vec3<f32>, inv_dq: vec3<f32> }

fn trace_ray(o: vec3<f32>, d: vec3<f32>) -> TraceRay {
    return TraceRay(o, d, (o - bvh_grid.origin) * bvh_grid.scale, safe_inverse(d) / bvh_grid.scale);
}

// Entry distance into a child box of a packed node, or MISS when the ray misses it before tmax.
fn child_entry(ray: TraceRay, c: vec4<u32>, tmax: f32) -> f32 {
    let bmin = vec3<f32>(f32(c.x & 0xffffu), f32(c.x >> 16u), f32(c.y & 0xffffu));
    let bmax = vec3<f32>(f32(c.y >> 16u), f32(c.z & 0xffffu), f32(c.z >> 16u));
    let t0 = (bmin - ray.oq) * ray.inv_dq;
    let t1 = (bmax - ray.oq) * ray.inv_dq;
    let tn = min(t0, t1);
    let tf = max(t0, t1);
    let enter = max(max(tn.x, tn.y), max(tn.z, 0.0));
    let exit = min(min(tf.x, tf.y), min(tf.z, tmax));
    return select(MISS, enter, enter <= exit);
}

// The triangles of leaf reference c against the ray; a hit keeps the triangle's BVH index.
fn test_leaf(ray: TraceRay, c: u32, hit: ptr<function, GpuHit>) {
    let first = c & 0x03ffffffu;
    let end = first + ((c >> 26u) & 31u);
    for (var i = first; i < end; i++) {
        let t = tri_edges(i);
        let r = intersect_triangle(ray.o, ray.d, t.v0, t.e1, t.e2, (*hit).t);
        if (r.x > 0.0) { *hit = GpuHit(r.x, r.y, r.z, i); }
    }
}

// One node: both children's boxes, the triangles of a leaf child the ray enters; then (the node to
// go to, the node to come back to), either NONE. The nearer child goes first.
fn visit(ray: TraceRay, at: u32, hit: ptr<function, GpuHit>) -> vec2<u32> {
    let node = bvh_node(at);
    let tl = child_entry(ray, node.l, (*hit).t);
    let tr = child_entry(ray, node.r, (*hit).t);
    let leaf_l = (node.l.w & BVH_LEAF) != 0u;
    let leaf_r = (node.r.w & BVH_LEAF) != 0u;
    if (tl < MISS && leaf_l) { test_leaf(ray, node.l.w, hit); }
    if (tr < MISS && leaf_r) { test_leaf(ray, node.r.w, hit); }
    // hit.t may have shrunk at a leaf; MISS bounds a tmax beyond it.
    let go_l = tl < min((*hit).t, MISS) && !leaf_l;
    let go_r = tr < min((*hit).t, MISS) && !leaf_r;
    if (go_l && go_r) {
        return select(vec2<u32>(node.r.w, node.l.w), vec2<u32>(node.l.w, node.r.w), tl <= tr);
    }
    if (go_l) { return vec2<u32>(node.l.w, NONE); }
    if (go_r) { return vec2<u32>(node.r.w, NONE); }
    return vec2<u32>(NONE);
}

// The traversal with an array stack, for a ray whose register stack overflowed.
fn traverse_deep(ray: TraceRay, tmax: f32, first: bool) -> GpuHit {
    var hit = GpuHit(tmax, 0.0, 0.0, NONE);
    var stack: array<u32, STACK_SIZE>;
    var sp = 0u;
    var at = 0u;
    loop {
        let step = visit(ray, at, &hit);
        if (first && hit.tri != NONE) { break; }
        if (step.y != NONE) {
            stack[sp] = step.y;
            sp++;
        }
        if (step.x != NONE) { at = step.x; continue; }
        if (sp == 0u) { break; }
        sp--;
        at = stack[sp];
    }
    return hit;
}

// Closest hit before tmax (first: any hit), its triangle as the mesh's index.
fn traverse(o: vec3<f32>, d: vec3<f32>, tmax: f32, first: bool) -> GpuHit {
    let ray = trace_ray(o, d);
    var hit = GpuHit(tmax, 0.0, 0.0, NONE);
    var s0 = vec4<u32>(0u);
    var s1 = vec4<u32>(0u);
    var s2 = vec4<u32>(0u);
    var sp = 0u;
    var at = 0u;
    var deep = false;
    loop {
        let step = visit(ray, at, &hit);
        if (first && hit.tri != NONE) { break; }
        if (step.y != NONE) {
            if (sp == REGISTER_STACK) { deep = true; break; }
            s2 = vec4<u32>(s1.w, s2.xyz);
            s1 = vec4<u32>(s0.w, s1.xyz);
            s0 = vec4<u32>(step.y, s0.xyz);
            sp++;
        }
        if (step.x != NONE) { at = step.x; continue; }
        if (sp == 0u) { break; }
        sp--;
        at = s0.x;
        s0 = vec4<u32>(s0.yzw, s1.x);
        s1 = vec4<u32>(s1.yzw, s2.x);
        s2 = vec4<u32>(s2.yzw, 0u);
    }
    if (deep) { hit = traverse_deep(ray, tmax, first); }
    if (hit.tri != NONE) { hit.tri = tri_id(hit.tri); }
    return hit;
}

fn trace_closest(o: vec3<f32>, d: vec3<f32>, tmax: f32) -> GpuHit {
    return traverse(o, d, tmax, false);
}

// True when anything lies on the ray before tmax (shadow rays).
fn trace_any(o: vec3<f32>, d: vec3<f32>, tmax: f32) -> bool {
    return traverse(o, d, tmax, true).tri != NONE;
}

// `err` bounds the error of `pos` = o + d·t, which grows with the ray's length and the size of its
// coordinates (a camera 10 m from a 5 cm object): offsets off the surface add it to the scene's eps.
struct Surface { pos: vec3<f32>, normal: vec3<f32>, geo_normal: vec3<f32>, uv: vec2<f32>, err: f32 }

// 8 ulps of the largest magnitude that enters o + d·t.
fn position_error(o: vec3<f32>, t: f32) -> f32 {
    let a = abs(o);
    return (max(max(a.x, a.y), a.z) + t) * 1.0e-6;
}

fn surface_at(o: vec3<f32>, d: vec3<f32>, hit: GpuHit) -> Surface {
    let s = tri_shading_of(hit.tri);
    let w = 1.0 - hit.u - hit.v;
    var out: Surface;
    out.pos = o + d * hit.t;
    out.normal = normalize(s.n0.xyz * w + s.n1.xyz * hit.u + s.n2.xyz * hit.v);
    out.uv = s.uv01.xy * w + s.uv01.zw * hit.u + s.uv2.xy * hit.v;
    out.geo_normal = vec3<f32>(s.n0.w, s.n1.w, s.n2.w);
    out.err = position_error(o, hit.t);
    return out;
}

// Texel index of a texture coordinate (capture-format.md, texel layout), clamped to the atlas.
fn texel_of(uv: vec2<f32>, size: vec2<u32>) -> u32 {
    let i = u32(clamp(floor(uv.x * f32(size.x)), 0.0, f32(size.x - 1u)));
    let j = u32(clamp(floor((1.0 - uv.y) * f32(size.y)), 0.0, f32(size.y - 1u)));
    return j * size.x + i;
}
