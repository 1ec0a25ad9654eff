//! BVH traversal: the CPU traversal against a brute-force scan, and the WGSL traversal against
//! the CPU one on ≥100k random rays over three meshes (one with ≥50k triangles).

mod common;

use glam::Vec3;
use gpu_reflect::capture::mesh::Mesh;
use gpu_reflect::cpu::common::{pcg, rand};
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::layout::{GpuRay, NONE};
use gpu_reflect::scene::Scene;
use gpu_reflect::synth;

fn meshes() -> Vec<(&'static str, Mesh)> {
    vec![
        ("plane", synth::plane(1.0, 8)),
        ("fold", synth::fold(0.2, 12, 64)),
        ("sphere-51k", synth::sphere_inside(0.5, 160, 160)),
    ]
}

/// Rays from random points in a box around the mesh toward random points near it.
fn random_rays(scene: &Scene, n: usize, seed: u32) -> Vec<GpuRay> {
    let mut s = pcg(seed);
    let mut pt = |scale: f32| {
        let v = Vec3::new(rand(&mut s), rand(&mut s), rand(&mut s)) * 2.0 - 1.0;
        scene.center + v * scene.radius * scale
    };
    (0..n)
        .map(|_| {
            let o = pt(1.6);
            let d = (pt(0.9) - o).normalize();
            GpuRay { origin: o.into(), tmax: 1e30, dir: d.into(), _pad: 0 }
        })
        .collect()
}

#[test]
fn cpu_traversal_matches_brute_force() {
    for (name, mesh) in meshes() {
        let scene = Scene::new(mesh, 64, 64);
        for (i, r) in random_rays(&scene, 3000, 11).iter().enumerate() {
            let (o, d) = (Vec3::from(r.origin), Vec3::from(r.dir));
            let a = scene.bvh.trace_closest(o, d, r.tmax);
            let b = scene.bvh.trace_brute_force(o, d, r.tmax);
            assert_eq!(a.tri == NONE, b.tri == NONE, "{name} ray {i}: hit/miss differ");
            if a.tri != NONE {
                assert_eq!(a.t, b.t, "{name} ray {i}: t differs");
                assert!(scene.bvh.trace_any(o, d, a.t * 1.001), "{name} ray {i}: any-hit misses");
            } else {
                assert!(!scene.bvh.trace_any(o, d, r.tmax), "{name} ray {i}: any-hit finds a hit on a miss");
            }
        }
    }
}

#[test]
fn gpu_traversal_matches_cpu_on_100k_rays_per_mesh() {
    let gpu = common::gpu();
    let tracer = RayTracer::new(&gpu).unwrap();
    let mut big = 0;
    for (name, mesh) in meshes() {
        big = big.max(mesh.triangles.len());
        let scene = Scene::new(mesh, 64, 64);
        let scene_gpu = SceneGpu::new(&gpu, &scene).unwrap();
        let rays = random_rays(&scene, 100_000, 5);
        let gpu_hits = tracer.trace(&gpu, &scene_gpu, &rays).unwrap();
        let cpu_hits = scene.bvh.trace_rays(&rays);
        let mut hits = 0;
        for (i, (g, c)) in gpu_hits.iter().zip(&cpu_hits).enumerate() {
            assert_eq!(g.tri == NONE, c.tri == NONE, "{name} ray {i}: GPU {g:?} vs CPU {c:?}");
            if c.tri == NONE {
                continue;
            }
            hits += 1;
            let rel = ((g.t - c.t) / c.t).abs();
            assert!(rel <= 1e-4, "{name} ray {i}: t {} vs {} (rel {rel})", g.t, c.t);
            if g.tri != c.tri {
                // Allowed only where both triangles are hit at the same t (a shared edge).
                let (o, d) = (Vec3::from(rays[i].origin), Vec3::from(rays[i].dir));
                let tri = |id: u32| scene.bvh.triangles.iter().find(|t| t.id == id).copied().unwrap();
                let tg = gpu_reflect::cpu::trace_rays::intersect_triangle(o, d, &tri(g.tri), 1e30);
                let tc = gpu_reflect::cpu::trace_rays::intersect_triangle(o, d, &tri(c.tri), 1e30);
                let near_edge = |h: Option<(f32, f32, f32)>| {
                    h.map(|(_, u, v)| u.min(v).min(1.0 - u - v) < 1e-4).unwrap_or(true)
                };
                assert!(
                    near_edge(tg) && near_edge(tc),
                    "{name} ray {i}: different triangles {} vs {} away from an edge",
                    g.tri,
                    c.tri
                );
            }
        }
        assert!(hits > 20_000, "{name}: only {hits} of 100k rays hit; the test would prove little");
    }
    assert!(big >= 50_000, "largest mesh has only {big} triangles");
}

/// `bench`'s yardstick must time the adapter's own work: the same rays (their closest hits agree)
/// and the same photon paths (the same photons stored).
#[test]
fn bench_yardstick_runs_the_same_work_on_the_cpu() {
    let gpu = common::gpu();
    let k = gpu_reflect::bench::kernels(&gpu, 40_000, 20_000).unwrap();
    assert!(
        k.rays_disagreeing * 1000 <= k.rays as usize,
        "{} of {} rays disagree",
        k.rays_disagreeing,
        k.rays
    );
    assert!(k.stored > 1000, "only {} photons stored; the check would prove little", k.stored);
    assert_eq!(k.cpu_stored, k.stored, "the CPU reference traced other paths than the adapter");
    assert!(k.cpu_rays_per_s > 0.0 && k.cpu_photons_per_s > 0.0 && k.cpu_threads >= 1);
}
