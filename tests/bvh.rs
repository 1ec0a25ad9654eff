//! BVH traversal: the CPU traversal against a brute-force scan, and the WGSL traversal against
//! the CPU one on ≥100k random rays over three meshes (one with ≥50k triangles) and on rays whose
//! stack outgrows the shaders' registers.

mod common;

use glam::Vec3;
use gpu_reflect::capture::mesh::Mesh;
use gpu_reflect::cpu::common::{pcg, rand};
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::model::layout::{GpuRay, NONE};
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::synth;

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
            // No bound at all (the path tracer's f32::MAX) is the same work as a far one.
            let unbounded = scene.bvh.trace_closest(o, d, f32::MAX);
            assert_eq!(unbounded.tri, a.tri, "{name} ray {i}: tmax f32::MAX");
            let work = |t: f32| scene.bvh.stack_needed(o, d, t);
            assert_eq!(work(f32::MAX), work(r.tmax), "{name} ray {i}: tmax f32::MAX does more work");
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
        let gpu_hits = tracer.trace_on_adapter(&gpu, &scene_gpu, &rays).unwrap();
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
    let k = gpu_reflect::studies::bench::kernels(&gpu, 40_000, 20_000).unwrap();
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

/// 2¹⁶ small squares' halves stacked along x, 0.1 mm apart: a ray along x enters both children of
/// every node on its way down, so its stack grows with the tree's depth.
fn comb() -> Mesh {
    let n = 1 << 16;
    let triangles: Vec<_> = (0..n)
        .map(|i| {
            let x = i as f32 * 1e-4;
            let p = [Vec3::new(x, -0.01, -0.01), Vec3::new(x, 0.02, -0.01), Vec3::new(x, -0.01, 0.02)];
            gpu_reflect::capture::mesh::Triangle { p, n: [Vec3::NEG_X; 3], uv: [glam::Vec2::ZERO; 3] }
        })
        .collect();
    Mesh::from_triangles(triangles)
}

#[test]
fn rays_whose_stack_outgrows_the_registers_match_the_cpu() {
    use gpu_reflect::cpu::trace_rays::REGISTER_STACK;
    let scene = Scene::new(comb(), 64, 64);
    let mut s = pcg(3);
    let rays: Vec<GpuRay> = (0..2000)
        .map(|_| {
            let o =
                Vec3::new(-0.5 - rand(&mut s), rand(&mut s) * 0.006 - 0.003, rand(&mut s) * 0.006 - 0.003);
            let d = Vec3::new(1.0, rand(&mut s) * 1e-3, rand(&mut s) * 1e-3).normalize();
            GpuRay { origin: o.into(), tmax: 1e30, dir: d.into(), _pad: 0 }
        })
        .collect();
    let deep = rays
        .iter()
        .filter(|r| scene.bvh.stack_needed(r.origin.into(), r.dir.into(), r.tmax) > REGISTER_STACK)
        .count();
    assert!(deep > 1000, "only {deep} of 2000 rays outgrow the register stack; the test would prove little");
    let gpu = common::gpu();
    let hits = RayTracer::new(&gpu)
        .unwrap()
        .trace_on_adapter(&gpu, &SceneGpu::new(&gpu, &scene).unwrap(), &rays)
        .unwrap();
    for (i, (g, r)) in hits.iter().zip(&rays).enumerate() {
        let (o, d) = (Vec3::from(r.origin), Vec3::from(r.dir));
        let c = scene.bvh.trace_closest(o, d, r.tmax);
        let b = scene.bvh.trace_brute_force(o, d, r.tmax);
        assert_eq!(
            (g.tri, c.tri),
            (b.tri, b.tri),
            "ray {i}: GPU, CPU and brute force hit different triangles"
        );
        assert!(((g.t - b.t) / b.t).abs() <= 1e-5, "ray {i}: t {} on the GPU, {} by brute force", g.t, b.t);
        assert_ne!(b.tri, NONE, "ray {i} misses the comb");
        let any = |t: f32| scene.bvh.trace_any(o, d, t);
        assert!(any(b.t * 1.001) && !any(b.t * 0.999), "ray {i}: any-hit disagrees with the closest hit");
    }
}
