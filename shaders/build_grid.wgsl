// A hash grid over the photons by counting sort: count per bucket, exclusive scan, scatter, then photons
// ranked inside each bucket by key so that gathers sum in a fixed order (seeded runs are
// bit-identical). CPU mirror: src/cpu/build_grid.rs.

struct GridParams { count: u32, mask: u32, inv_cell: f32, blocks: u32 }

@group(0) @binding(0) var<storage, read> G: GridParams;
@group(0) @binding(1) var<storage, read> photons: array<Photon>;
@group(0) @binding(2) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read_write> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read_write> block_sums: array<u32>;
@group(0) @binding(5) var<storage, read_write> cursor: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> unsorted: array<u32>;
@group(0) @binding(7) var<storage, read_write> sorted: array<u32>;
// The keys of `unsorted`'s photons, beside them.
@group(0) @binding(8) var<storage, read_write> unsorted_keys: array<u32>;

const WG: u32 = 256u;
const PER_THREAD: u32 = 4u;
const BLOCK: u32 = 1024u; // WG * PER_THREAD buckets per scan block

var<workgroup> scratch: array<u32, 256>;

fn bucket_of(i: u32) -> u32 {
    return cell_hash(cell_of(photons[i].pos, G.inv_cell), G.mask);
}

@compute @workgroup_size(256)
fn count_cells(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, WG);
    if (i >= G.count) { return; }
    atomicAdd(&cell_count[bucket_of(i)], 1u);
}

// Inclusive Hillis–Steele scan of `scratch` across the workgroup; returns this thread's value.
fn workgroup_scan(lid: u32, value: u32) -> u32 {
    scratch[lid] = value;
    workgroupBarrier();
    for (var off = 1u; off < WG; off = off << 1u) {
        var add = 0u;
        if (lid >= off) { add = scratch[lid - off]; }
        workgroupBarrier();
        scratch[lid] = scratch[lid] + add;
        workgroupBarrier();
    }
    return scratch[lid];
}

// Exclusive scan inside each block of BLOCK buckets; block totals go to block_sums.
@compute @workgroup_size(256)
fn scan_blocks(@builtin(local_invocation_id) lid3: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let lid = lid3.x;
    let base = wid.x * BLOCK + lid * PER_THREAD;
    var v: array<u32, 4>;
    var sum = 0u;
    for (var k = 0u; k < PER_THREAD; k++) {
        v[k] = atomicLoad(&cell_count[base + k]);
        sum += v[k];
    }
    let inclusive = workgroup_scan(lid, sum);
    var run = inclusive - sum;
    for (var k = 0u; k < PER_THREAD; k++) {
        cell_start[base + k] = run;
        run += v[k];
    }
    if (lid == WG - 1u) { block_sums[wid.x] = inclusive; }
}

// Exclusive scan of the block totals by one workgroup.
@compute @workgroup_size(256)
fn scan_sums(@builtin(local_invocation_id) lid3: vec3<u32>) {
    let lid = lid3.x;
    let per = (G.blocks + WG - 1u) / WG;
    let first = lid * per;
    var sum = 0u;
    for (var k = first; k < min(first + per, G.blocks); k++) { sum += block_sums[k]; }
    let inclusive = workgroup_scan(lid, sum);
    var run = inclusive - sum;
    for (var k = first; k < min(first + per, G.blocks); k++) {
        let v = block_sums[k];
        block_sums[k] = run;
        run += v;
    }
}

@compute @workgroup_size(256)
fn add_sums(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, WG);
    if (i > G.mask) { return; }
    let start = cell_start[i] + block_sums[i / BLOCK];
    cell_start[i] = start;
    atomicStore(&cursor[i], start);
}

@compute @workgroup_size(256)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, WG);
    if (i >= G.count) { return; }
    let slot = atomicAdd(&cursor[bucket_of(i)], 1u);
    unsorted[slot] = i;
    unsorted_keys[slot] = photons[i].key;
}

// Each photon's place in its bucket is its rank by key among the bucket's photons, so the
// order no longer depends on the atomics above. O(bucket) per photon: loops stay short, which
// matters on llvmpipe (it caps a shader's loop iterations at 65535 per SIMD group). Invocations
// go in bucket order (slot t of `unsorted`), so the lanes that run in step rank within one
// bucket, over the same contiguous keys, for the same number of steps (in photon order each
// lane had its own bucket, and a step cost two dependent loads: 13× slower on the relighting's
// maps, whose buckets hold hundreds of photons).
@compute @workgroup_size(256)
fn rank_cells(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = flat_id(gid, nwg, WG);
    if (t >= G.count) { return; }
    let i = unsorted[t];
    let b = bucket_of(i);
    let start = cell_start[b];
    let end = start + atomicLoad(&cell_count[b]);
    let key = unsorted_keys[t];
    var rank = 0u;
    for (var k = start; k < end; k++) {
        if (unsorted_keys[k] < key) { rank++; }
    }
    sorted[start + rank] = i;
}
