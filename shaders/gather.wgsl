// Photon-map radiance estimate at query points: irradiance E = Σ Φ / (π r²) and the ρs = 1
// lobe radiance (the query texel's lobe, Ward's or the coated one) S = Σ Φ f_lobe / (π r²) toward the query's viewer, from photons within r that
// arrive at the front and lie on a surface facing the same way. Sums over chunks when
// `accumulate` is set. CPU mirror: src/cpu/gather.rs.
//
// `main` searches the chunk's hash grid. When only the photons' powers change between gathers
// (re-weighting), `count_lists`, `fill_lists` and `finish_lists` record once which photons each
// query's disc holds (offsets and entries, in the grid's order), and `gather_lists` then sums
// just those.
//
// llvmpipe runs a branch's body for all its lanes whenever one needs it, so what a grid walk
// costs is what its loop body does for every candidate photon. The list walks test only the
// distance (one 3-word load per candidate, beside the grid's index) and record the grid
// position; `finish_lists` then visits just the recorded photons to apply the facing tests and
// write each entry's lobe factors. A photon within reach that fails them stays in the list,
// marked NOT_COUNTED, and adds nothing.

struct GatherParams {
    count: u32, mask: u32, inv_cell: f32, radius: f32, inv_area: f32, cos_normal: f32, accumulate: u32,
    // gather_lists: the list segments to sum, from first_segment (offsets hold count + 1
    // values per segment)
    segments: u32,
    // fill_lists: added to the photon indices written (their chunk's first slot in a store);
    // with `ranked`, a photon is written as its position in `sorted` (its slot in a store, which
    // holds a chunk in grid order), else as its index in the chunk
    base: u32, first_segment: u32, ranked: u32, _pad2: u32,
}

@group(0) @binding(0) var<storage, read> Q: GatherParams;
@group(0) @binding(1) var<storage, read> photons: array<Photon>;
@group(0) @binding(2) var<storage, read> cell_count: array<u32>;
@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read> sorted: array<u32>;
@group(0) @binding(5) var<storage, read> queries: array<GatherQuery>;
@group(0) @binding(6) var<storage, read> params: array<TexelParams>;
@group(0) @binding(7) var<storage, read_write> results: array<GatherResult>;
// Per query: its photon count (count_lists), then the exclusive prefix sums (count + 1 values).
@group(0) @binding(8) var<storage, read_write> offsets: array<u32>;
// The discs' photons, query after query, each with its lobe's α-free factor toward the query's
// viewer (so a gather evaluates only α's part).
@group(0) @binding(9) var<storage, read_write> entries: array<DiscEntry>;

const SUM: u32 = 0u;
const COUNT: u32 = 1u;
const FILL: u32 = 2u;
// Marks a disc entry whose photon lies within reach but fails the facing tests (layout.rs).
const NOT_COUNTED: u32 = 0x80000000u;

// Walks the grid cells around query i: SUM adds each disc photon to its estimate; COUNT counts
// the photons within reach into offsets[i], FILL writes their grid positions from
// entries[offsets[i]].
fn walk(i: u32, mode: u32) {
    let q = queries[i];
    var e = vec3<f32>(0.0);
    var s = vec3<f32>(0.0);
    var n = 0u;
    var at = 0u;
    if (mode == FILL) { at = offsets[i]; }
    if (q.texel != NONE) {
        let m = params[q.texel];
        let r2 = Q.radius * Q.radius;
        let base = vec3<i32>(floor(q.pos * Q.inv_cell - 0.5));
        for (var c = 0u; c < 8u; c++) {
            let cell = base + vec3<i32>(i32(c & 1u), i32((c >> 1u) & 1u), i32(c >> 2u));
            let b = cell_hash(cell, Q.mask);
            let start = cell_start[b];
            let end = start + cell_count[b];
            for (var k = start; k < end; k++) {
                let j = sorted[k];
                let pos = photons[j].pos;
                if (any(cell_of(pos, Q.inv_cell) != cell) || !in_reach(pos, q, r2)) { continue; }
                if (mode == SUM) {
                    let p = photons[j];
                    if (faces(p, q, Q.cos_normal)) {
                        e += p.power;
                        s += p.power * spec_lobe(m, q.normal, p.dir, q.wo);
                    }
                } else if (mode == FILL) {
                    entries[at + n].photon = k;
                }
                n++;
            }
        }
    }
    if (mode == SUM) {
        store(i, e, s);
    } else if (mode == COUNT) {
        offsets[i] = n;
    }
}

fn store(i: u32, e: vec3<f32>, s: vec3<f32>) {
    var out = GatherResult(vec4<f32>(e * Q.inv_area, 0.0), vec4<f32>(s * Q.inv_area, 0.0));
    if (Q.accumulate != 0u) {
        let prev = results[i];
        out.irradiance += prev.irradiance;
        out.specular += prev.specular;
    }
    results[i] = out;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i < Q.count) { walk(i, SUM); }
}

@compute @workgroup_size(64)
fn count_lists(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i < Q.count) { walk(i, COUNT); }
}

@compute @workgroup_size(64)
fn fill_lists(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i < Q.count) { walk(i, FILL); }
}

// The recorded grid positions of query i's disc made entries: the photon's index (its chunk's,
// or with `ranked` its slot in a store, plus `base`), NOT_COUNTED where it fails the facing tests,
// and its lobe's α-free factors (0 where not counted).
@compute @workgroup_size(64)
fn finish_lists(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i >= Q.count) { return; }
    let q = queries[i];
    if (offsets[i] == offsets[i + 1u]) { return; }
    let m = params[q.texel];
    for (var at = offsets[i]; at < offsets[i + 1u]; at++) {
        let k = entries[at].photon;
        let j = sorted[k];
        let p = photons[j];
        let counted = faces(p, q, Q.cos_normal);
        let g = select(vec2<f32>(0.0), list_factors(m, q.normal, p.dir, q.wo), counted);
        let photon = (Q.base + select(j, k, Q.ranked != 0u)) | select(NOT_COUNTED, 0u, counted);
        entries[at] = DiscEntry(photon, g.x, g.y);
    }
}

// The estimate from the recorded discs: the same photons, in the same order, as `main`; from
// `segments` lists in turn from `first_segment` (the chunks of a store's parts, `offsets`
// segment after segment).
@compute @workgroup_size(64)
fn gather_lists(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i >= Q.count) { return; }
    let q = queries[i];
    var e = vec3<f32>(0.0);
    var s = vec3<f32>(0.0);
    if (q.texel != NONE) {
        let m = params[q.texel];
        let co = dot(q.normal, q.wo);
        for (var seg = Q.first_segment; seg < Q.first_segment + Q.segments; seg++) {
            let at = seg * (Q.count + 1u) + i;
            for (var k = offsets[at]; k < offsets[at + 1u]; k++) {
                let d = entries[k];
                // A photon not counted adds exactly 0 (its lobe factors are 0 too).
                let power = photons[d.photon & ~NOT_COUNTED].power * select(1.0, 0.0, (d.photon & NOT_COUNTED) != 0u);
                e += power;
                s += power * list_lobe(m, vec2<f32>(d.tan2, d.k), co, m.alpha);
            }
        }
    }
    store(i, e, s);
}
