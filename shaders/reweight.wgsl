// Re-weighting of traced photons to new texel parameters: a photon's power is the emitted power
// times Π f_c(wi, wo) · g over the scatterings of its path, where f_c is the BRDF component that
// was sampled there (ρd/π times what the coat passes, or ρs times the lobe) and g the sampling weight stored in its
// link. The paths (and so the photon positions and the grid) stay; only the powers change.
//
// How noisy the re-weighted map is: each invocation writes (n, ΣY, ΣY²) of its photons' powers
// (Y the mean of the channels), from which the host forms the effective sample size
// (ΣY)² / (n ΣY²): 1 when all photons carry the same power, small when a few carry most of it.
// A snapshot pass, run with the tracing parameters, leaves the powers as traced and writes the
// same sums as the reference. CPU mirror: src/cpu/reweight.rs.

struct ReweightParams { power: vec4<f32>, count: u32, snapshot: u32, _pad1: u32, _pad2: u32 }

@group(0) @binding(0) var<storage, read> R: ReweightParams;
@group(0) @binding(1) var<storage, read> params: array<TexelParams>;
@group(0) @binding(2) var<storage, read_write> photons: array<Photon>;
@group(0) @binding(3) var<storage, read> links: array<PhotonLink>;
@group(0) @binding(4) var<storage, read_write> sums: array<vec4<f32>>;

fn path_power(i: u32) -> vec3<f32> {
    var power = R.power.xyz;
    var j = i;
    // A path has at most 31 hits, so at most 31 scatterings before a photon.
    for (var k = 0u; k < 32u; k++) {
        let l = links[j];
        let m = params[l.texel & ~LINK_SPECULAR];
        let wo = -photons[j].dir;
        if ((l.texel & LINK_SPECULAR) != 0u) {
            power *= m.rho_s * spec_lobe(m, oct_decode(l.normal_oct), oct_decode(l.wi_oct), wo) * l.g;
        } else {
            power *= m.rho_d * (l.g / PI);
            if (m.lobe == LOBE_GGX) {
                let n = oct_decode(l.normal_oct);
                power *= base_weight(m, dot(n, oct_decode(l.wi_oct)), dot(n, wo));
            }
        }
        if (l.prev == NONE) { break; }
        j = l.prev;
    }
    return power;
}

// Photons each invocation re-weights, one after the other, summing them in registers: no
// workgroup barrier (on lavapipe a barrier and a serial sum cost a third of the pass), and lanes
// whose photons have short paths take the next instead of idling. Each invocation writes its
// sums; PHOTONS_PER_SUM divides a store part's slot alignment, so no sum spans two parts.
const PHOTONS_PER_SUM: u32 = 16u;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let lane = flat_id(gid, nwg, 64u);
    let first = lane * PHOTONS_PER_SUM;
    if (first >= R.count) { return; }
    var r = vec3<f32>(0.0);
    for (var i = first; i < min(first + PHOTONS_PER_SUM, R.count); i++) {
        // A zero link (g = 0) is a gap in a store's slot range (a real link has g > 0).
        if (links[i].g <= 0.0) { continue; }
        let power = path_power(i);
        if (R.snapshot == 0u) {
            photons[i].power = power;
        }
        let y = (power.x + power.y + power.z) / 3.0;
        r += vec3<f32>(1.0, y, y * y);
    }
    sums[lane] = vec4<f32>(r, 0.0);
}
