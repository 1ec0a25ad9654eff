// Closest hit of a batch of rays (tests and benchmarks of the BVH). CPU mirror: src/cpu/trace_rays.rs.

struct TraceParams { count: u32, _pad0: u32, _pad1: u32, _pad2: u32 }

@group(0) @binding(0) var<storage, read> P: TraceParams;
@group(0) @binding(1) var<storage, read> rays: array<GpuRay>;
@group(0) @binding(2) var<storage, read_write> hits: array<GpuHit>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_id(gid, nwg, 64u);
    if (i >= P.count) { return; }
    let r = rays[i];
    hits[i] = trace_closest(r.origin, r.dir, r.tmax);
}
