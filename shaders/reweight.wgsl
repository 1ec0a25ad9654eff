// Re-weighting of traced photons to new texel parameters: a photon's power is the emitted power
// times Π f_c(wi, wo) · g over the scatterings of its path, where f_c is the BRDF component that
// was sampled there (ρd/π, or ρs times the Ward lobe) and g the sampling weight stored in its
// link. The paths (and so the photon positions and the grid) stay; only the powers change.
// CPU mirror: src/cpu/reweight.rs.

struct ReweightParams { power: vec4<f32>, count: u32, _pad0: u32, _pad1: u32, _pad2: u32 }

@group(0) @binding(0) var<uniform> R: ReweightParams;
@group(0) @binding(1) var<storage, read> params: array<TexelParams>;
@group(0) @binding(2) var<storage, read_write> photons: array<Photon>;
@group(0) @binding(3) var<storage, read> links: array<PhotonLink>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i >= R.count) { return; }
    var power = R.power.xyz;
    var j = i;
    // A path has at most 31 hits, so at most 31 scatterings before a photon.
    for (var k = 0u; k < 32u; k++) {
        let l = links[j];
        let m = params[l.texel & ~LINK_SPECULAR];
        if ((l.texel & LINK_SPECULAR) != 0u) {
            let wo = -photons[j].dir;
            power *= m.rho_s * ward_lobe(oct_decode(l.normal_oct), oct_decode(l.wi_oct), wo, m.alpha) * l.g;
        } else {
            power *= m.rho_d * (l.g / PI);
        }
        if (l.prev == NONE) { break; }
        j = l.prev;
    }
    photons[i].power = power;
}
