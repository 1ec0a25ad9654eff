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
            if (dot(s.geo_normal, wl) > 0.0 && dot(s.normal, wl) > 0.0) {
                let eps = C.eps + s.err;
                let start = s.pos + s.geo_normal * eps;
                if (!trace_any(start, wl, li.dist * (1.0 - 1e-5) - eps)) {
                    let e = li.e * dot(s.normal, wl);
                    l = brdf(params[texel], s.normal, wl, wo) * e;
                }
            }
        }
    }
    direct[i] = vec4<f32>(l, 0.0);
    queries[i] = q;
}
