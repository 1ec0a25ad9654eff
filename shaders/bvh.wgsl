// The scene bind group (group 1) and BVH traversal, prepended after common.wgsl to every stage
// that traces rays. Mirrored by src/cpu/trace_rays.rs.

@group(1) @binding(0) var<storage, read> bvh_nodes: array<BvhNode>;
@group(1) @binding(1) var<storage, read> bvh_tris: array<GpuTriangle>;
@group(1) @binding(2) var<storage, read> tri_shading: array<TriangleShading>;

const MISS: f32 = 3.0e38;

fn trace_closest(o: vec3<f32>, d: vec3<f32>, tmax: f32) -> GpuHit {
    var hit = GpuHit(tmax, 0.0, 0.0, NONE);
    let inv_d = safe_inverse(d);
    if (box_entry(o, inv_d, bvh_nodes[0], tmax) >= MISS) { return hit; }
    var stack: array<u32, STACK_SIZE>;
    var sp = 0u;
    var at = 0u;
    loop {
        let node = bvh_nodes[at];
        if (node.count > 0u) {
            for (var i = node.right_or_first; i < node.right_or_first + node.count; i++) {
                let tri = bvh_tris[i];
                let r = intersect_triangle(o, d, tri, hit.t);
                if (r.x > 0.0) { hit = GpuHit(r.x, r.y, r.z, tri.id); }
            }
        } else {
            let l = at + 1u;
            let r = node.right_or_first;
            let tl = box_entry(o, inv_d, bvh_nodes[l], hit.t);
            let tr = box_entry(o, inv_d, bvh_nodes[r], hit.t);
            if (tl < MISS && tr < MISS) {
                stack[sp] = select(l, r, tl <= tr);
                sp++;
                at = select(r, l, tl <= tr);
                continue;
            }
            if (tl < MISS) { at = l; continue; }
            if (tr < MISS) { at = r; continue; }
        }
        if (sp == 0u) { break; }
        sp--;
        at = stack[sp];
    }
    return hit;
}

// True when anything lies on the ray before tmax (shadow rays).
fn trace_any(o: vec3<f32>, d: vec3<f32>, tmax: f32) -> bool {
    let inv_d = safe_inverse(d);
    if (box_entry(o, inv_d, bvh_nodes[0], tmax) >= MISS) { return false; }
    var stack: array<u32, STACK_SIZE>;
    var sp = 0u;
    var at = 0u;
    loop {
        let node = bvh_nodes[at];
        if (node.count > 0u) {
            for (var i = node.right_or_first; i < node.right_or_first + node.count; i++) {
                if (intersect_triangle(o, d, bvh_tris[i], tmax).x > 0.0) { return true; }
            }
        } else {
            let l = at + 1u;
            let r = node.right_or_first;
            let tl = box_entry(o, inv_d, bvh_nodes[l], tmax);
            let tr = box_entry(o, inv_d, bvh_nodes[r], tmax);
            if (tl < MISS && tr < MISS) {
                stack[sp] = r;
                sp++;
                at = l;
                continue;
            }
            if (tl < MISS) { at = l; continue; }
            if (tr < MISS) { at = r; continue; }
        }
        if (sp == 0u) { break; }
        sp--;
        at = stack[sp];
    }
    return false;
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
    let s = tri_shading[hit.tri];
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
