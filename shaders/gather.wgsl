// Photon-map radiance estimate at query points: irradiance E = Σ Φ / (π r²) and the ρs = 1 Ward
// lobe radiance S = Σ Φ f_lobe / (π r²) toward the query's viewer, from photons within r that
// arrive at the front and lie on a surface facing the same way. Sums over chunks when
// `accumulate` is set. CPU mirror: src/cpu/gather.rs.

struct GatherParams { count: u32, mask: u32, inv_cell: f32, radius: f32, inv_area: f32, cos_normal: f32, accumulate: u32, _pad: u32 }

@group(0) @binding(0) var<uniform> Q: GatherParams;
@group(0) @binding(1) var<storage, read> photons: array<Photon>;
@group(0) @binding(2) var<storage, read> cell_count: array<u32>;
@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read> sorted: array<u32>;
@group(0) @binding(5) var<storage, read> queries: array<GatherQuery>;
@group(0) @binding(6) var<storage, read> params: array<TexelParams>;
@group(0) @binding(7) var<storage, read_write> results: array<GatherResult>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i >= Q.count) { return; }
    let q = queries[i];
    var e = vec3<f32>(0.0);
    var s = vec3<f32>(0.0);
    if (q.texel != NONE) {
        let alpha = params[q.texel].alpha;
        let r2 = Q.radius * Q.radius;
        let base = vec3<i32>(floor(q.pos * Q.inv_cell - 0.5));
        for (var c = 0u; c < 8u; c++) {
            let cell = base + vec3<i32>(i32(c & 1u), i32((c >> 1u) & 1u), i32(c >> 2u));
            let b = cell_hash(cell, Q.mask);
            let start = cell_start[b];
            let end = start + cell_count[b];
            for (var k = start; k < end; k++) {
                let p = photons[sorted[k]];
                if (any(cell_of(p.pos, Q.inv_cell) != cell)) { continue; }
                let dv = p.pos - q.pos;
                if (dot(dv, dv) > r2) { continue; }
                if (dot(p.dir, q.normal) <= 0.0) { continue; }
                if (dot(oct_decode(p.normal_oct), q.normal) < Q.cos_normal) { continue; }
                e += p.power;
                s += p.power * ward_lobe(q.normal, p.dir, q.wo, alpha);
            }
        }
    }
    var out = GatherResult(vec4<f32>(e * Q.inv_area, 0.0), vec4<f32>(s * Q.inv_area, 0.0));
    if (Q.accumulate != 0u) {
        let prev = results[i];
        out.irradiance += prev.irradiance;
        out.specular += prev.specular;
    }
    results[i] = out;
}
