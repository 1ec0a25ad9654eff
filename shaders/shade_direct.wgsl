// Camera rays: exact direct light from one point light (shadow ray) and a gather query per pixel
// for the indirect part. CPU mirror: src/cpu/shade_direct.rs.

struct ShadeParams {
    origin: vec4<f32>,
    right: vec4<f32>,     // scaled by tan(fov/2) · W/H
    up: vec4<f32>,        // scaled by tan(fov/2)
    forward: vec4<f32>,
    light_pos: vec4<f32>,
    intensity: vec4<f32>,
    width: u32,
    height: u32,
    tex_w: u32,
    tex_h: u32,
    eps: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var<uniform> C: ShadeParams;
@group(0) @binding(1) var<storage, read> params: array<TexelParams>;
@group(0) @binding(2) var<storage, read_write> direct: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> queries: array<GatherQuery>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i >= C.width * C.height) { return; }
    let px = f32(i % C.width);
    let py = f32(i / C.width);
    let x = 2.0 * (px + 0.5) / f32(C.width) - 1.0;
    let y = 1.0 - 2.0 * (py + 0.5) / f32(C.height);
    let d = normalize(x * C.right.xyz + y * C.up.xyz + C.forward.xyz);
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
            let to_light = C.light_pos.xyz - s.pos;
            let dist = length(to_light);
            let wl = to_light / dist;
            if (dot(s.geo_normal, wl) > 0.0 && dot(s.normal, wl) > 0.0) {
                let start = s.pos + s.geo_normal * C.eps;
                if (!trace_any(start, wl, dist * (1.0 - 1e-5) - C.eps)) {
                    let e = C.intensity.xyz * dot(s.normal, wl) / (dist * dist);
                    l = ward(params[texel], s.normal, wl, wo) * e;
                }
            }
        }
    }
    direct[i] = vec4<f32>(l, 0.0);
    queries[i] = q;
}
