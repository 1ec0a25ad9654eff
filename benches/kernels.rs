//! Criterion benchmarks of the GPU kernels on the adapter `gpu-reflect` would pick: incoherent
//! rays, photon tracing, re-weighting, grid build, gathering (grid search, disc-list building
//! and the sum over disc lists) on the glossy fold at 128² texels. Each measurement includes
//! its submit and wait (what the estimator pays).
//!
//! Run: `cargo bench --bench kernels` (figures in target/criterion/).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::Vec3;

fn point(position: Vec3, intensity: Vec3) -> gpu_reflect::capture::Emitter {
    gpu_reflect::capture::Emitter::Point { position, intensity }
}
use gpu_reflect::cpu::common::{pcg, rand};
use gpu_reflect::gpu::gather::{GatherJob, Gatherer};
use gpu_reflect::gpu::grid::GridBuilder;
use gpu_reflect::gpu::photons::{PhotonOptions, PhotonTracer};
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::model::layout::GpuRay;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::synth;

fn kernels(c: &mut Criterion) {
    let gpu = GpuContext::new(&AdapterChoice::default()).expect("a Vulkan adapter");
    let fold = Scene::new(synth::fold(0.2, 32, 128), 128, 128);
    let fold_gpu = SceneGpu::new(&gpu, &fold).expect("scene");
    let maps = ParamMaps::uniform(128, 128, [0.7, 0.6, 0.5], 0.15, 0.15);
    let other = ParamMaps::uniform(128, 128, [0.5, 0.6, 0.7], 0.1, 0.2);
    let params = gpu.storage("params", &maps.texels).expect("params");
    let other_params = gpu.storage("other params", &other.texels).expect("params");
    let light = Vec3::new(0.15, 0.1, 0.35);
    let mut g = c.benchmark_group("kernels");
    g.sample_size(10);

    let sphere = Scene::new(synth::sphere_inside(0.5, 160, 160), 64, 64);
    let sphere_gpu = SceneGpu::new(&gpu, &sphere).expect("scene");
    let mut s = pcg(1);
    let mut pt = || Vec3::new(rand(&mut s), rand(&mut s), rand(&mut s)) * 0.8 - 0.4;
    let rays: Vec<GpuRay> = (0..200_000)
        .map(|_| {
            let (o, t) = (pt(), pt());
            GpuRay { origin: o.into(), tmax: 1e30, dir: (t - o).normalize().into(), _pad: 0 }
        })
        .collect();
    let tracer = RayTracer::new(&gpu).expect("kernel");
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("trace_rays/200k incoherent, 51k triangles", |b| {
        b.iter(|| tracer.trace_on_adapter(&gpu, &sphere_gpu, &rays).expect("trace"))
    });
    // The machine's own yardstick: the same rays through the same BVH on the CPU, every core.
    g.bench_function("trace_rays/CPU reference (rayon), the same rays", |b| {
        b.iter(|| sphere.bvh.trace_rays(&rays))
    });

    let photons = PhotonTracer::new(&gpu).expect("kernel");
    let opts = PhotonOptions { photons: 500_000, seed: 1, ..Default::default() };
    g.throughput(Throughput::Elements(opts.photons as u64));
    g.bench_function("trace_photons/500k paths, fold (with grid)", |b| {
        b.iter(|| {
            photons.trace(&gpu, &fold, &fold_gpu, &params, &point(light, Vec3::ONE), &opts).expect("trace")
        })
    });
    let map = photons.trace(&gpu, &fold, &fold_gpu, &params, &point(light, Vec3::ONE), &opts).expect("trace");
    g.throughput(Throughput::Elements(map.stored));
    g.bench_function("reweight/photons of 500k paths", |b| {
        b.iter(|| {
            let mut enc = gpu.encoder();
            photons.record_reweight(&gpu, &mut enc, &map, &other_params);
            gpu.submit_wait(enc).expect("reweight")
        })
    });
    let grid = GridBuilder::new(&gpu).expect("kernel");
    let chunk = &map.chunks[0];
    g.bench_function("build_grid/photons of 500k paths", |b| {
        b.iter(|| grid.build(&gpu, &chunk.photons, chunk.count, map.radius).expect("grid"))
    });
    let gatherer = Gatherer::new(&gpu).expect("kernel");
    let queries = fold.texel_queries();
    let qbuf = gpu.storage("queries", &queries).expect("queries");
    g.throughput(Throughput::Elements(queries.len() as u64));
    g.bench_function("gather/16k texels", |b| {
        b.iter(|| gatherer.gather(&gpu, &map, &qbuf, queries.len() as u32, &params).expect("gather"))
    });
    let n = queries.len() as u32;
    g.bench_function("build_lists/16k texels (count, fill and finish)", |b| {
        b.iter(|| gatherer.build_lists(&gpu, &map, &qbuf, n, &params, None).expect("lists"))
    });
    let lists = gatherer.build_lists(&gpu, &map, &qbuf, n, &params, None).expect("lists");
    let out = gpu.storage_zeroed("results", n as u64 * 32).expect("results");
    let job = GatherJob { queries: &qbuf, count: n, params: &params, results: &out };
    let prepared = gatherer.prepare(&gpu, &[(&map, Some(&lists))], &job);
    g.bench_function("gather_lists/16k texels", |b| {
        b.iter(|| {
            let mut enc = gpu.encoder();
            gatherer.record_prepared(&gpu, &mut enc, &prepared);
            gpu.submit_wait(enc).expect("gather")
        })
    });
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
