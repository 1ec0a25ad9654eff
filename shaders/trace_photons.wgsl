// Photon emission and tracing from one point or directional light. Photons are stored at every front-facing hit
// after the first (direct light is computed exactly elsewhere), each with the link that lets
// reweight.wgsl recompute its power for new parameters. CPU mirror: src/cpu/trace_photons.rs.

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
    _pad1: f32,
    _pad2: f32,
    _pad3: f32,
}

const EMIT_CONE: f32 = 0.0;
const EMIT_DISC: f32 = 1.0;

@group(0) @binding(0) var<storage, read> P: PhotonParams;
@group(0) @binding(1) var<storage, read> params: array<TexelParams>;
@group(0) @binding(2) var<storage, read_write> photons: array<Photon>;
// [0]: photons written (may exceed capacity), [1]: overflow flag.
@group(0) @binding(3) var<storage, read_write> counter: array<atomic<u32>, 2>;
// Beside each photon: how its path left the hit before it (for re-weighting, reweight.wgsl).
@group(0) @binding(4) var<storage, read_write> links: array<PhotonLink>;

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

// Each invocation traces `paths_per_lane` consecutive paths, starting the next one as soon as
// one ends, in one loop whose every turn traces one ray. SIMD lanes (a CPU's vector lanes under
// lavapipe, a GPU's subgroup) run a loop as long as its longest lane: one path per lane would
// leave most lanes idle behind the deepest path of their group, several in turn even it out
// (path regeneration, Novák et al. 2010). A path's photons do not depend on which lane traced it.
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
            let u1 = rand(&rng);
            let u2 = rand(&rng);
            if (P.axis.w == EMIT_DISC) {
                // A directional light: uniform over the bounding sphere's disc facing it, from
                // just outside the sphere.
                let r = P.bound.w * sqrt(u1);
                let phi = 2.0 * PI * u2;
                o = P.bound.xyz + basis(P.axis.xyz) * vec3<f32>(r * cos(phi), r * sin(phi), P.bound.w * 1.001);
                d = -P.axis.xyz;
            } else {
                d = sample_cone(P.axis.xyz, P.light_pos.w, u1, u2);
                // Start at the bounding sphere so far lights keep full precision near the object.
                o = P.light_pos.xyz;
                let oc = o - P.bound.xyz;
                let b = dot(oc, d);
                let disc = b * b - (dot(oc, oc) - P.bound.w * P.bound.w);
                if (disc < 0.0) { continue; }
                let t0 = -b - sqrt(disc);
                if (t0 > 0.0) { o = o + d * max(0.0, t0 - P.bound.w * 1e-3); }
            }
            power = P.power.xyz;
            link = PhotonLink(NONE, 0u, 0u, 0u, 0.0);
            bounce = 0u;
            live = P.max_depth > 0u;
            if (!live) { continue; }
        }
        // One surface hit of path idx; `live = false` ends the path.
        live = false;
        let hit = trace_closest(o, d, 3.0e38);
        if (hit.tri == NONE) { continue; }
        let s = surface_at(o, d, hit);
        if (dot(s.geo_normal, d) >= 0.0) { continue; } // the back of a surface absorbs
        let wi = -d;
        var n = s.normal;
        if (dot(n, wi) <= 0.0) { n = s.geo_normal; }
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
        // Scatter by the texel's Ward BRDF, one component chosen with probability pd or ps (each
        // at least MIN_PD, MIN_PS); what is not reflected ends the path (Russian roulette).
        let m = params[texel];
        var pd = max((m.rho_d.x + m.rho_d.y + m.rho_d.z) / 3.0, MIN_PD);
        var ps = max(m.rho_s, MIN_PS);
        let total = pd + ps;
        if (total > 1.0) { pd /= total; ps /= total; }
        let xi = rand(&rng);
        let v1 = rand(&rng);
        let v2 = rand(&rng);
        var wo: vec3<f32>;
        link.wi_oct = oct_encode(wi);
        link.normal_oct = oct_encode(n);
        if (xi < pd) {
            wo = sample_cosine(n, v1, v2);
            power *= m.rho_d / pd;
            link.texel = texel;
            link.g = PI / pd;
        } else if (xi < pd + ps) {
            let h = sample_ward_h(n, m.alpha, v1, v2);
            let ih = dot(wi, h);
            if (ih <= 0.0) { continue; }
            wo = 2.0 * ih * h - wi;
            let co = dot(n, wo);
            if (co <= 0.0) { continue; }
            let ch = dot(n, h);
            power *= m.rho_s / ps * ih * ch * ch * ch * sqrt(co / dot(n, wi));
            // cos θo / (ps · pdf(wo)), pdf(wo) = pdf(h) / (4 wi·h), pdf(h) = (1 − v1) / (π α² cos³θh).
            link.texel = texel | LINK_SPECULAR;
            link.g = co * 4.0 * ih * PI * m.alpha * m.alpha * ch * ch * ch / (ps * (1.0 - v1));
        } else {
            continue;
        }
        if (dot(wo, s.geo_normal) <= 0.0) { continue; }
        o = s.pos + s.geo_normal * P.eps;
        d = wo;
        bounce++;
        live = bounce < P.max_depth;
    }
}
