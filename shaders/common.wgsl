// Shared structs and functions, prepended to every stage (mirrored in src/cpu/common.rs and
// src/cpu/trace_rays.rs; the host structs live in src/model/layout.rs and are checked by tests/shaders.rs).

const PI: f32 = 3.14159265358979;
const NONE: u32 = 0xffffffffu;
const STACK_SIZE: u32 = 64u;

struct BvhNode { l: vec4<u32>, r: vec4<u32> }
struct BvhGrid { origin: vec3<f32>, _pad0: u32, scale: vec3<f32>, _pad1: u32 }
struct GpuTriangle { v0: vec3<f32>, id: u32, e1: vec3<f32>, _pad0: u32, e2: vec3<f32>, _pad1: u32 }
struct TriangleShading { n0: vec4<f32>, n1: vec4<f32>, n2: vec4<f32>, uv01: vec4<f32>, uv2: vec4<f32> }
struct TexelParams { rho_d: vec3<f32>, rho_s: f32, alpha: f32, lobe: u32, ior: f32, normal: u32 }
struct Photon { pos: vec3<f32>, texel: u32, dir: vec3<f32>, normal_oct: u32, power: vec3<f32>, key: u32 }
struct PhotonLink { prev: u32, texel: u32, wi_oct: u32, normal_oct: u32, g: f32 }
const LINK_SPECULAR: u32 = 0x80000000u;
// Least probabilities of continuing a photon path diffusely and specularly, so that re-weighting
// a traced path to other parameters stays unbiased wherever those reflect light.
const MIN_PD: f32 = 0.05;
const MIN_PS: f32 = 0.05;
struct GatherQuery { pos: vec3<f32>, texel: u32, normal: vec3<f32>, _pad0: u32, wo: vec3<f32>, _pad1: u32 }
struct GatherResult { irradiance: vec4<f32>, specular: vec4<f32> }
struct DiscEntry { photon: u32, tan2: f32, k: f32 }
struct GpuRay { origin: vec3<f32>, tmax: f32, dir: vec3<f32>, _pad: u32 }
struct GpuHit { t: f32, u: f32, v: f32, tri: u32 }

// ---- random numbers: PCG hash (Jarzynski & Olano 2020) ----
fn pcg(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}
fn rand(s: ptr<function, u32>) -> f32 {
    *s = pcg(*s);
    return f32(*s >> 8u) * (1.0 / 16777216.0);
}

// ---- geometry ----
// An orthonormal basis around n (Duff et al. 2017).
fn basis(n: vec3<f32>) -> mat3x3<f32> {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    let t = vec3<f32>(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
    let bt = vec3<f32>(b, s + n.y * n.y * a, -n.y);
    return mat3x3<f32>(t, bt, n);
}
fn oct_encode(n: vec3<f32>) -> u32 {
    var p = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    if (n.z < 0.0) {
        p = (1.0 - abs(p.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), p >= vec2<f32>(0.0));
    }
    return pack2x16snorm(p);
}
fn oct_decode(e: u32) -> vec3<f32> {
    let p = unpack2x16snorm(e);
    var n = vec3<f32>(p, 1.0 - abs(p.x) - abs(p.y));
    let t = max(-n.z, 0.0);
    n.x += select(t, -t, n.x >= 0.0);
    n.y += select(t, -t, n.y >= 0.0);
    return normalize(n);
}

// ---- the lobes: isotropic Ward (capture-format.md) and the coated GGX lobe (model/ggx.rs),
// chosen per texel by TexelParams.lobe ----
const LOBE_GGX: u32 = 1u;
// Ward's ρs = 1 lobe in two factors: what depends on the directions only, (tan²θh,
// 1 / (4π √(cos θi cos θo))) with (0, 0) where the lobe vanishes, and α's part.
fn lobe_geometry(n: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec2<f32> {
    let ci = dot(n, wi);
    let co = dot(n, wo);
    if (ci <= 0.0 || co <= 0.0) { return vec2<f32>(0.0); }
    let h = normalize(wi + wo);
    let ch = dot(n, h);
    if (ch <= 0.0) { return vec2<f32>(0.0); }
    let c2 = ch * ch;
    return vec2<f32>((1.0 - c2) / c2, 1.0 / (4.0 * PI * sqrt(ci * co)));
}
// By 1/α² (no division per photon once a loop over one query's photons hoists it).
fn lobe_at(g: vec2<f32>, alpha: f32) -> f32 {
    let inv_a2 = 1.0 / (alpha * alpha);
    return g.y * exp(-g.x * inv_a2) * inv_a2;
}
fn ward_lobe(n: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>, alpha: f32) -> f32 {
    return lobe_at(lobe_geometry(n, wi, wo), alpha);
}
// Unpolarised Fresnel reflectance of a dielectric of index `ior` from air at cos θ = c.
fn fresnel(ior: f32, c_in: f32) -> f32 {
    let c = clamp(c_in, 0.0, 1.0);
    let ct = sqrt(max(0.0, 1.0 - (1.0 - c * c) / (ior * ior)));
    let rs = (c - ior * ct) / (c + ior * ct);
    let rp = (ior * c - ct) / (ior * c + ct);
    return 0.5 * (rs * rs + rp * rp);
}
// What a coat of strength ρs (≤ 1) lets through at cos θ = c, relative to head-on.
fn coat_transmission(ior: f32, rho_s: f32, c: f32) -> f32 {
    let k = clamp(rho_s, 0.0, 1.0);
    return (1.0 - k * fresnel(ior, c)) / (1.0 - k * fresnel(ior, 1.0));
}
// GGX's D at tan²θh, and Smith's G1 at tan²θ.
fn ggx_d(tan2: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let c2 = 1.0 / (1.0 + tan2);
    let t = a2 + tan2;
    return a2 / (PI * c2 * c2 * t * t);
}
fn ggx_g1(tan2: f32, alpha: f32) -> f32 {
    return 2.0 / (1.0 + sqrt(1.0 + alpha * alpha * tan2));
}
fn tan2_of(c: f32) -> f32 {
    return max(0.0, 1.0 - c * c) / (c * c);
}
// Texel m's ρs = 1 lobe in two factors (what disc entries keep): Ward's lobe_geometry, or the
// coated lobe's (tan²θh, cos θi); (0, 0) where the lobe vanishes.
fn list_factors(m: TexelParams, n: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec2<f32> {
    let g = lobe_geometry(n, wi, wo);
    if (m.lobe == LOBE_GGX && g.y > 0.0) { return vec2<f32>(g.x, dot(n, wi)); }
    return g;
}
// The lobe from its factors f, cos θo = co and α; the coated lobe recovers ωi·h as
// (cos θi + cos θo) / (2 cos θh).
fn list_lobe(m: TexelParams, f: vec2<f32>, co: f32, alpha: f32) -> f32 {
    if (m.lobe != LOBE_GGX) { return lobe_at(f, alpha); }
    let ci = f.y;
    if (ci <= 0.0 || co <= 0.0) { return 0.0; }
    let ih = min(1.0, (ci + co) * 0.5 * sqrt(1.0 + f.x));
    return fresnel(m.ior, ih) / (4.0 * ci * co) * ggx_d(f.x, alpha) * ggx_g1(tan2_of(ci), alpha) * ggx_g1(tan2_of(co), alpha);
}
fn spec_lobe(m: TexelParams, n: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> f32 {
    return list_lobe(m, list_factors(m, n, wi, wo), dot(n, wo), m.alpha);
}
// What the base passes of light in at cos θi and out at cos θo: 1 for Ward, what the coat
// lets through in and out.
fn base_weight(m: TexelParams, ci: f32, co: f32) -> f32 {
    if (m.lobe != LOBE_GGX) { return 1.0; }
    return coat_transmission(m.ior, m.rho_s, ci) * coat_transmission(m.ior, m.rho_s, co);
}
fn brdf(p: TexelParams, n: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let ci = dot(n, wi);
    let co = dot(n, wo);
    if (ci <= 0.0 || co <= 0.0) { return vec3<f32>(0.0); }
    return p.rho_d / PI * base_weight(p, ci, co) + vec3<f32>(p.rho_s * spec_lobe(p, n, wi, wo));
}

// ---- lights (capture-format.md): (position, 1) of a point light or (direction, 0) of a
// directional one; `power` is the intensity or the irradiance ----
struct LightSample { wl: vec3<f32>, dist: f32, e: vec3<f32> }
// Direction toward the light from p, the distance to it (3e38 for a directional light) and the
// irradiance a surface facing it receives.
fn light_at(light: vec4<f32>, power: vec3<f32>, p: vec3<f32>) -> LightSample {
    if (light.w == 0.0) { return LightSample(light.xyz, 3.0e38, power); }
    let to = light.xyz - p;
    let d2 = dot(to, to);
    let d = sqrt(d2);
    return LightSample(to / d, d, power / d2);
}

// ---- ray–triangle (Möller–Trumbore, two-sided) and BVH traversal ----
// The triangle v0, v0 + e1, v0 + e2 (a GpuTriangle's fields).
fn intersect_triangle(o: vec3<f32>, d: vec3<f32>, v0: vec3<f32>, e1: vec3<f32>, e2: vec3<f32>, tmax: f32) -> vec3<f32> {
    let p = cross(d, e2);
    let det = dot(e1, p);
    if (det == 0.0) { return vec3<f32>(-1.0); }
    let inv = 1.0 / det;
    let s = o - v0;
    let u = dot(s, p) * inv;
    if (u < 0.0 || u > 1.0) { return vec3<f32>(-1.0); }
    let q = cross(s, e1);
    let v = dot(d, q) * inv;
    if (v < 0.0 || u + v > 1.0) { return vec3<f32>(-1.0); }
    let t = dot(e2, q) * inv;
    if (t <= 0.0 || t >= tmax) { return vec3<f32>(-1.0); }
    return vec3<f32>(t, u, v);
}
fn safe_inverse(d: vec3<f32>) -> vec3<f32> {
    let e = 1e-30;
    let dd = select(d, select(vec3<f32>(-e), vec3<f32>(e), d >= vec3<f32>(0.0)), abs(d) < vec3<f32>(e));
    return 1.0 / dd;
}
// Index of this invocation in a 1-D launch folded into a 2-D grid (see GpuContext::dispatch).
fn flat_id(gid: vec3<u32>, nwg: vec3<u32>, wg: u32) -> u32 {
    return gid.x + gid.y * nwg.x * wg;
}

// ---- photon hash grid (build_grid.wgsl, gather.wgsl) ----
fn cell_of(p: vec3<f32>, inv_cell: f32) -> vec3<i32> {
    return vec3<i32>(floor(p * inv_cell));
}
fn cell_hash(c: vec3<i32>, mask: u32) -> u32 {
    let h = (u32(c.x) * 73856093u) ^ (u32(c.y) * 19349663u) ^ (u32(c.z) * 83492791u);
    return pcg(h) & mask;
}
// Whether a photon at pos lies within query q's disc radius (radius² r2).
fn in_reach(pos: vec3<f32>, q: GatherQuery, r2: f32) -> bool {
    let dv = pos - q.pos;
    return dot(dv, dv) <= r2;
}
// Whether photon p, within reach, counts toward q's disc: arriving at the front and lying on a
// surface that faces the same way.
fn faces(p: Photon, q: GatherQuery, cos_normal: f32) -> bool {
    return dot(p.dir, q.normal) > 0.0 && dot(oct_decode(p.normal_oct), q.normal) >= cos_normal;
}
