// Camera rays: exact direct light from one point or directional light (shadow ray) and a gather
// query per pixel for the indirect part. CPU mirror: src/cpu/shade_direct.rs.

struct ShadeParams {
    origin: vec4<f32>,
    step_x: vec4<f32>,    // ray direction per pixel column (Frame::ray_steps)
    step_y: vec4<f32>,    // per pixel row
    dir0: vec4<f32>,      // at pixel coordinate (0, 0)
    light_pos: vec4<f32>, // w = 1: a point light's position; w = 0: the unit direction toward the light
    intensity: vec4<f32>, // intensity, or irradiance of a directional light
    width: u32,
    height: u32,
    tex_w: u32,
    tex_h: u32,
    eps: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var<storage, read> C: ShadeParams;
@group(0) @binding(1) var<storage, read> params: array<TexelParams>;
@group(0) @binding(2) var<storage, read_write> direct: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> queries: array<GatherQuery>;

// The normal a pixel at `uv` shades with, where its nearest texel holds one: the normal map
// bilinear between the centres of the four texels around uv, of those holding a normal within
// 25° of the nearest's (not across a chart's seam); else the mesh's `n` (TexelParams.normal = 0).
// CPU mirror: cpu::shade_direct::shading_normal_at.
fn shading_normal_at(uv: vec2<f32>, size: vec2<u32>, n: vec3<f32>) -> vec3<f32> {
    let near = params[texel_of(uv, size)].normal;
    if (near == 0u) { return n; }
    let c = oct_decode(near);
    let f = vec2<f32>(uv.x * f32(size.x) - 0.5, (1.0 - uv.y) * f32(size.y) - 0.5);
    let i0 = floor(f);
    let w = f - i0;
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < 4u; k++) {
        let dx = k & 1u;
        let dy = k >> 1u;
        let x = i32(i0.x) + i32(dx);
        let y = i32(i0.y) + i32(dy);
        if (x < 0 || y < 0 || x >= i32(size.x) || y >= i32(size.y)) { continue; }
        let e = params[u32(y) * size.x + u32(x)].normal;
        if (e == 0u) { continue; }
        let m = oct_decode(e);
        if (dot(m, c) < 0.9) { continue; }
        let wx = select(1.0 - w.x, w.x, dx == 1u);
        let wy = select(1.0 - w.y, w.y, dy == 1u);
        sum += wx * wy * m;
    }
    if (dot(sum, sum) <= 0.0) { return c; }
    return normalize(sum);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i >= C.width * C.height) { return; }
    let px = f32(i % C.width) + 0.5;
    let py = f32(i / C.width) + 0.5;
    let d = normalize(px * C.step_x.xyz + py * C.step_y.xyz + C.dir0.xyz);
    let o = C.origin.xyz;
    var q = GatherQuery(vec3<f32>(0.0), NONE, vec3<f32>(0.0), 0u, vec3<f32>(0.0), 0u);
    var l = vec3<f32>(0.0);
    let hit = trace_closest(o, d, 3.0e38);
    if (hit.tri != NONE) {
        let s = surface_at(o, d, hit);
        if (dot(s.geo_normal, d) < 0.0) {
            let wo = -d;
            let texel = texel_of(s.uv, vec2<u32>(C.tex_w, C.tex_h));
            q = GatherQuery(s.pos, texel, s.normal, 0u, wo, 0u);
            let li = light_at(C.light_pos, C.intensity.xyz, s.pos);
            let wl = li.wl;
            // Shaded with the texel's normal map where it has one; visibility and the gather
            // keep the mesh's geometry (capture-format.md, normal.exr).
            let n = shading_normal_at(s.uv, vec2<u32>(C.tex_w, C.tex_h), s.normal);
            if (dot(s.geo_normal, wl) > 0.0 && dot(n, wl) > 0.0) {
                let eps = C.eps + s.err;
                let start = s.pos + s.geo_normal * eps;
                if (!trace_any(start, wl, li.dist * (1.0 - 1e-5) - eps)) {
                    let e = li.e * dot(n, wl);
                    l = brdf(params[texel], n, wl, wo) * e;
                }
            }
        }
    }
    direct[i] = vec4<f32>(l, 0.0);
    queries[i] = q;
}
