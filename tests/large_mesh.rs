//! Meshes beyond one storage binding: 2 M and 10 M triangles load onto lavapipe (their scene
//! arrays split into chunks, `gpu::scene`) and the chunked traversal finds the CPU reference's
//! closest hits, mesh triangle ids included.

mod common;

use glam::Vec3;
use gpu_reflect::cpu::common::{pcg, rand};
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::model::layout::{GpuRay, NONE};
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::synth;

/// `quads`² quads of a unit plate (at least `least` triangles); at least a thousand hits must land
/// on mesh triangles from `far_from` on.
fn check(quads: u32, least: usize, far_from: u32) {
    let mesh = synth::plane(1.0, quads);
    let n = mesh.triangles.len();
    assert!(n >= least, "{n} triangles");
    let scene = Scene::new(mesh, 32, 32);
    let gpu = common::gpu();
    let scene_gpu = SceneGpu::new(&gpu, &scene).unwrap();
    assert!(scene_gpu.chunked, "{n} triangles should need more than one chunk");
    // Rays straight down onto the plate and slanted ones, from random points above it.
    let mut s = pcg(9);
    let rays: Vec<GpuRay> = (0..20_000)
        .map(|_| {
            let o =
                scene.center + Vec3::new(rand(&mut s) - 0.5, rand(&mut s) - 0.5, 0.0) * 1.2 + Vec3::Z * 0.5;
            let d = Vec3::new((rand(&mut s) - 0.5) * 0.5, (rand(&mut s) - 0.5) * 0.5, -1.0).normalize();
            GpuRay { origin: o.into(), tmax: 1e30, dir: d.into(), _pad: 0 }
        })
        .collect();
    let gpu_hits = RayTracer::new(&gpu).unwrap().trace_on_adapter(&gpu, &scene_gpu, &rays).unwrap();
    let cpu_hits = scene.bvh.trace_rays(&rays);
    let (mut hits, mut far) = (0, 0);
    for (i, (g, c)) in gpu_hits.iter().zip(&cpu_hits).enumerate() {
        assert_eq!(g.tri == NONE, c.tri == NONE, "ray {i}: GPU {g:?} vs CPU {c:?}");
        if c.tri == NONE {
            continue;
        }
        hits += 1;
        assert!(((g.t - c.t) / c.t).abs() <= 1e-4, "ray {i}: t {} vs {}", g.t, c.t);
        // A shared edge may go either way; elsewhere the same mesh triangle.
        if g.tri != c.tri {
            assert!(g.u.min(g.v).min(1.0 - g.u - g.v) < 1e-3, "ray {i}: triangle {} vs {}", g.tri, c.tri);
        }
        far += usize::from(c.tri >= far_from);
    }
    assert!(hits > 10_000, "only {hits} rays hit");
    assert!(far > 1_000, "only {far} hits beyond the first chunk: the test would prove little");
}

#[test]
fn a_two_million_triangle_mesh_traces_as_the_cpu_does() {
    check(1025, 2_100_000, 1 << 20);
}

#[test]
fn a_ten_million_triangle_mesh_traces_as_the_cpu_does() {
    check(2237, 10_000_000, 1 << 21);
}
