// Photon emission and tracing from one point or directional light. Photons are stored at every front-facing hit
// after the first (direct light is computed exactly elsewhere), each with the link that lets
// reweight.wgsl recompute its power for new parameters. CPU mirror: src/cpu/trace_photons.rs.
//
// A path starts at the lamp (EMIT_CONE, EMIT_DISC: the first ray finds the first hit) or on the
// surface (EMIT_SURFACE: the first hit is sampled where the light falls, from a table the host
// builds, src/gpu/emit.rs, so the first ray is never traced).

struct PhotonParams {
    light_pos: vec4<f32>,   // xyz; w: 1 − cos θmax of the emission cone (2 = whole sphere)
    power: vec4<f32>,       // xyz: power of one photon = I · Ω / N (point), E · π r² / N (directional)
    bound: vec4<f32>,       // bounding sphere centre xyz, radius w
    axis: vec4<f32>,        // cone axis xyz (directional: toward the light); w: EMIT_CONE or EMIT_DISC
    count: u32,             // photons in this chunk
    first_path: u32,        // global index of the chunk's first photon path
    seed: u32,
    capacity: u32,          // photon slots in the buffer
    tex_w: u32,
    tex_h: u32,
    max_depth: u32,
    paths_per_lane: u32,    // consecutive paths each invocation traces, one after the other
    eps: f32,
    emit_triangles: u32,    // EMIT_SURFACE: triangles in the emission table
    _pad2: f32,
    _pad3: f32,
}

const EMIT_CONE: f32 = 0.0;
const EMIT_DISC: f32 = 1.0;
const EMIT_SURFACE: f32 = 2.0;

@group(0) @binding(0) var<storage, read> P: PhotonParams;
@group(0) @binding(1) var<storage, read> params: array<TexelParams>;
@group(0) @binding(2) var<storage, read_write> photons: array<Photon>;
// [0]: photons written (may exceed capacity), [1]: overflow flag.
@group(0) @binding(3) var<storage, read_write> counter: array<atomic<u32>, 2>;
// Beside each photon: how its path left the hit before it (for re-weighting, reweight.wgsl).
@group(0) @binding(4) var<storage, read_write> links: array<PhotonLink>;
// EMIT_SURFACE: per triangle in leaf order 4 words (alias probability, alias, the light's least
// distance to it, 0), then one bit per texel: the light reaches the texel's centre.
@group(0) @binding(5) var<storage, read> emit: array<u32>;

// Uniform direction in the cone around `axis` with 1 − cos θmax = omc (omc = 2: the sphere).
fn sample_cone(axis: vec3<f32>, omc: f32, u1: f32, u2: f32) -> vec3<f32> {
    let x = u1 * omc;
    let cos_t = 1.0 - x;
    let sin_t = sqrt(max(0.0, x * (2.0 - x)));
    let phi = 2.0 * PI * u2;
    return basis(axis) * vec3<f32>(sin_t * cos(phi), sin_t * sin(phi), cos_t);
}

fn sample_cosine(n: vec3<f32>, u1: f32, u2: f32) -> vec3<f32> {
    let r = sqrt(u1);
    let phi = 2.0 * PI * u2;
    return basis(n) * vec3<f32>(r * cos(phi), r * sin(phi), sqrt(max(0.0, 1.0 - u1)));
}

// Ward half-vector sample: pdf_h = exp(−tan²θh/α²) / (π α² cos³θh).
fn sample_ward_h(n: vec3<f32>, alpha: f32, u1: f32, u2: f32) -> vec3<f32> {
    let tan2 = -alpha * alpha * log(1.0 - u1);
    let cos_h = 1.0 / sqrt(1.0 + tan2);
    let sin_h = sqrt(tan2) * cos_h;
    let phi = 2.0 * PI * u2;
    return basis(n) * vec3<f32>(sin_h * cos(phi), sin_h * sin(phi), cos_h);
}

// GGX half-vector sample: pdf_h = D cos θh (model/ggx.rs, sample_half).
fn sample_ggx_h(n: vec3<f32>, alpha: f32, u1: f32, u2: f32) -> vec3<f32> {
    let tan2 = alpha * alpha * u1 / max(1.0 - u1, 1e-7);
    let cos_h = 1.0 / sqrt(1.0 + tan2);
    let sin_h = sqrt(tan2) * cos_h;
    let phi = 2.0 * PI * u2;
    return basis(n) * vec3<f32>(sin_h * cos(phi), sin_h * sin(phi), cos_h);
}

// The first ray of a path that starts at the lamp: a point light's in the cone that holds the
// bounds, from where it enters the bounding sphere (so far lights keep full precision near the
// object); a directional light's uniform over the bounding sphere's disc facing it, from just
// outside the sphere. `ok = false`: the ray misses the sphere.
struct LampStart { o: vec3<f32>, d: vec3<f32>, ok: bool }

fn start_at_lamp(rng: ptr<function, u32>) -> LampStart {
    let u1 = rand(rng);
    let u2 = rand(rng);
    if (P.axis.w == EMIT_DISC) {
        let r = P.bound.w * sqrt(u1);
        let phi = 2.0 * PI * u2;
        let o = P.bound.xyz + basis(P.axis.xyz) * vec3<f32>(r * cos(phi), r * sin(phi), P.bound.w * 1.001);
        return LampStart(o, -P.axis.xyz, true);
    }
    let d = sample_cone(P.axis.xyz, P.light_pos.w, u1, u2);
    var o = P.light_pos.xyz;
    let oc = o - P.bound.xyz;
    let b = dot(oc, d);
    let disc = b * b - (dot(oc, oc) - P.bound.w * P.bound.w);
    if (disc < 0.0) { return LampStart(o, d, false); }
    let t0 = -b - sqrt(disc);
    if (t0 > 0.0) { o = o + d * max(0.0, t0 - P.bound.w * 1e-3); }
    return LampStart(o, d, true);
}

// The first hit of a path that starts on the surface: a triangle drawn by the alias table in
// proportion to its area times the most irradiance the light gives it (a point light: h / r_min³,
// h its plane's distance from the light; a directional one: its cosine), a point uniform in it,
// and the weight w = E(x) / that bound, (r_min / r)³ (1 for a directional light), times the
// texel's visibility. `w = 0`: the path carries nothing.
struct SurfaceStart { s: Surface, wi: vec3<f32>, w: f32 }

fn start_on_surface(rng: ptr<function, u32>) -> SurfaceStart {
    let n = P.emit_triangles;
    let x = rand(rng) * f32(n);
    var i = min(u32(x), n - 1u);
    if (x - f32(i) >= bitcast<f32>(emit[3u * i])) { i = emit[3u * i + 1u]; }
    let r_min = bitcast<f32>(emit[3u * i + 2u]);
    let a = sqrt(rand(rng));
    let b = rand(rng);
    let u = a * (1.0 - b);
    let v = a * b;
    let tri = tri_edges(i);
    let pos = tri.v0 + tri.e1 * u + tri.e2 * v;
    var out: SurfaceStart;
    out.s = surface_at(pos, vec3<f32>(0.0), GpuHit(0.0, u, v, tri_id(i)));
    out.w = 1.0;
    out.wi = P.axis.xyz;
    if (P.light_pos.w != 0.0) {
        let to = P.light_pos.xyz - pos;
        let r = length(to);
        out.wi = to / r;
        let q = r_min / r;
        out.w = q * q * q;
    }
    let texel = texel_of(out.s.uv, vec2<u32>(P.tex_w, P.tex_h));
    let lit = (emit[3u * n + texel / 32u] >> (texel % 32u)) & 1u;
    if (lit == 0u || dot(out.s.geo_normal, out.wi) <= 0.0) { out.w = 0.0; }
    return out;
}

// Scattering at a hit by the texel's BRDF (Ward's, or the coated lobe's: its coat chosen with
// probability ρs F(θi)), one component chosen with probability pd or
// ps (each at least MIN_PD, MIN_PS); what is not reflected ends the path (Russian roulette).
// Updates the path's power and its link; returns the new direction, w = 0 where the path ends.
fn scatter(s: Surface, n: vec3<f32>, texel: u32, wi: vec3<f32>, rng: ptr<function, u32>, power: ptr<function, vec3<f32>>, link: ptr<function, PhotonLink>) -> vec4<f32> {
    let m = params[texel];
    let ci = dot(n, wi);
    let coated = m.lobe == LOBE_GGX;
    var pd = max((m.rho_d.x + m.rho_d.y + m.rho_d.z) / 3.0, MIN_PD);
    var ps = max(select(m.rho_s, m.rho_s * fresnel(m.ior, ci), coated), MIN_PS);
    let total = pd + ps;
    if (total > 1.0) { pd /= total; ps /= total; }
    let xi = rand(rng);
    let v1 = rand(rng);
    let v2 = rand(rng);
    var wo: vec3<f32>;
    (*link).wi_oct = oct_encode(wi);
    (*link).normal_oct = oct_encode(n);
    if (xi < pd) {
        wo = sample_cosine(n, v1, v2);
        *power *= m.rho_d / pd;
        if (coated) { *power *= base_weight(m, ci, dot(n, wo)); }
        (*link).texel = texel;
        (*link).g = PI / pd;
    } else if (xi < pd + ps) {
        var h: vec3<f32>;
        if (coated) { h = sample_ggx_h(n, m.alpha, v1, v2); } else { h = sample_ward_h(n, m.alpha, v1, v2); }
        let ih = dot(wi, h);
        if (ih <= 0.0) { return vec4<f32>(0.0); }
        wo = 2.0 * ih * h - wi;
        let co = dot(n, wo);
        if (co <= 0.0) { return vec4<f32>(0.0); }
        let ch = dot(n, h);
        (*link).texel = texel | LINK_SPECULAR;
        // g = cos θo / (ps · pdf(wo)), pdf(wo) = pdf(h) / (4 wi·h).
        if (coated) {
            // pdf(h) = D cos θh.
            (*link).g = co * 4.0 * ih / (ps * ggx_d(tan2_of(ch), m.alpha) * ch);
            *power *= m.rho_s * spec_lobe(m, n, wi, wo) * (*link).g;
        } else {
            // pdf(h) = (1 − v1) / (π α² cos³θh).
            *power *= m.rho_s / ps * ih * ch * ch * ch * sqrt(co / dot(n, wi));
            (*link).g = co * 4.0 * ih * PI * m.alpha * m.alpha * ch * ch * ch / (ps * (1.0 - v1));
        }
    } else {
        return vec4<f32>(0.0);
    }
    if (dot(wo, s.geo_normal) <= 0.0) { return vec4<f32>(0.0); }
    return vec4<f32>(wo, 1.0);
}

// Each invocation traces `paths_per_lane` consecutive paths, starting the next one as soon as
// one ends, in one loop whose every turn traces one ray. SIMD lanes (a CPU's vector lanes under
// lavapipe, a GPU's subgroup) run a loop as long as its longest lane: one path per lane would
// leave most lanes idle behind the deepest path of their group, several in turn even it out
// (path regeneration, Novák et al. 2010). A path's photons do not depend on which lane traced it.
// The normal a hit scatters about: the shading normal, or the face's where light arrives from
// behind the shading normal.
fn facing_normal(s: Surface, wi: vec3<f32>) -> vec3<f32> {
    return select(s.normal, s.geo_normal, dot(s.normal, wi) <= 0.0);
}

// A path that starts on the surface scatters there in the turn that starts it, so that turn's
// ray is already its second: no lane spends a turn without a ray.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let lane = flat_id(gid, nwg, 64u);
    var next = lane * P.paths_per_lane;
    let end = min(next + P.paths_per_lane, P.count);
    var idx = 0u;
    var rng = 0u;
    var live = false;
    var bounce = 0u;
    var o = vec3<f32>(0.0);
    var d = vec3<f32>(0.0);
    var power = vec3<f32>(0.0);
    var link = PhotonLink(NONE, 0u, 0u, 0u, 0.0);
    loop {
        if (!live) {
            if (next >= end) { break; }
            idx = next;
            next++;
            rng = pcg((P.first_path + idx) ^ pcg(P.seed));
            power = P.power.xyz;
            link = PhotonLink(NONE, 0u, 0u, 0u, 0.0);
            if (P.max_depth == 0u) { continue; }
            if (P.axis.w == EMIT_SURFACE) {
                let start = start_on_surface(&rng);
                if (start.w <= 0.0) { continue; }
                power *= start.w;
                let texel = texel_of(start.s.uv, vec2<u32>(P.tex_w, P.tex_h));
                let wo = scatter(start.s, facing_normal(start.s, start.wi), texel, start.wi, &rng, &power, &link);
                if (wo.w == 0.0) { continue; }
                link.g *= start.w; // the start's weight, for re-weighting
                o = start.s.pos + start.s.geo_normal * P.eps;
                d = wo.xyz;
                bounce = 1u;
            } else {
                let ray = start_at_lamp(&rng);
                if (!ray.ok) { continue; }
                o = ray.o;
                d = ray.d;
                bounce = 0u;
            }
            live = bounce < P.max_depth;
            if (!live) { continue; }
        }
        // One ray of path idx, and what its hit stores and scatters; `live = false` ends the path.
        live = false;
        let hit = trace_closest(o, d, 3.0e38);
        if (hit.tri == NONE) { continue; }
        let s = surface_at(o, d, hit);
        if (dot(s.geo_normal, d) >= 0.0) { continue; } // the back of a surface absorbs
        let wi = -d;
        let n = facing_normal(s, wi);
        let texel = texel_of(s.uv, vec2<u32>(P.tex_w, P.tex_h));
        if (bounce > 0u) {
            let slot = atomicAdd(&counter[0], 1u);
            if (slot < P.capacity) {
                photons[slot] = Photon(s.pos, texel, wi, oct_encode(n), power, idx * 32u + bounce);
                links[slot] = link;
                link.prev = slot;
            } else {
                atomicStore(&counter[1], 1u);
            }
        }
        let wo = scatter(s, n, texel, wi, &rng, &power, &link);
        if (wo.w == 0.0) { continue; }
        o = s.pos + s.geo_normal * P.eps;
        d = wo.xyz;
        bounce++;
        live = bounce < P.max_depth;
    }
}
