// Placing a traced chunk into a photon store in its grid's order (`sorted`: bucket after
// bucket), so that the photons of one gather disc — a few buckets — lie together and a list
// gather reads them from a few cache lines instead of one each. The links' `prev` follow the
// photons to their new slots. CPU mirror: src/cpu/store.rs.

struct PlaceParams { count: u32, base: u32, _pad0: u32, _pad1: u32 }

@group(0) @binding(0) var<storage, read> S: PlaceParams;
@group(0) @binding(1) var<storage, read> sorted: array<u32>;
@group(0) @binding(2) var<storage, read> chunk_photons: array<Photon>;
@group(0) @binding(3) var<storage, read> chunk_links: array<PhotonLink>;
// Per chunk photon: its position in `sorted`.
@group(0) @binding(4) var<storage, read_write> rank: array<u32>;
@group(0) @binding(5) var<storage, read_write> photons: array<Photon>;
@group(0) @binding(6) var<storage, read_write> links: array<PhotonLink>;

@compute @workgroup_size(64)
fn rank_photons(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_id(gid, nwg, 64u);
    if (k < S.count) { rank[sorted[k]] = k; }
}

@compute @workgroup_size(64)
fn place(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_id(gid, nwg, 64u);
    if (k >= S.count) { return; }
    let src = sorted[k];
    photons[S.base + k] = chunk_photons[src];
    var l = chunk_links[src];
    if (l.prev != NONE) { l.prev = S.base + rank[l.prev]; }
    links[S.base + k] = l;
}
