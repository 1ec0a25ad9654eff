//! Disc coverage (the boundary correction of photon density estimates) on analytic cases: the
//! share of a gather disc that the query's own surface covers.

mod common;

use gpu_reflect::forward::coverage::disc_coverage;
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::model::layout::GatherQuery;
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::synth;

fn query(pos: [f32; 3], normal: [f32; 3]) -> GatherQuery {
    GatherQuery { pos, texel: 0, normal, wo: normal, ..Default::default() }
}

#[test]
fn coverage_is_one_inside_a_half_at_edges_and_creases_a_quarter_at_corners() {
    let gpu = common::gpu();
    let tracer = RayTracer::new(&gpu).unwrap();
    // A 1 m plate facing +z, centred at the origin.
    let plate = Scene::new(synth::plane(1.0, 4), 16, 16);
    let plate_gpu = SceneGpu::new(&gpu, &plate).unwrap();
    let z = [0.0, 0.0, 1.0];
    let qs = [query([0.1, -0.2, 0.0], z), query([0.5, 0.0, 0.0], z), query([0.5, 0.5, 0.0], z)];
    let got = disc_coverage(&gpu, &tracer, &plate, &plate_gpu, &qs, 0.1).unwrap();
    for (g, want) in got.iter().zip([1.0, 0.5, 0.25]) {
        assert!((g - want).abs() <= 0.06, "coverage {got:?}, expected 1, ½, ¼");
    }
    // The fold's crease: the other plate faces 90° away, so it does not count.
    let fold = Scene::new(synth::fold(0.2, 8, 32), 32, 32);
    let fold_gpu = SceneGpu::new(&gpu, &fold).unwrap();
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let got =
        disc_coverage(&gpu, &tracer, &fold, &fold_gpu, &[query([0.0, 0.0, 0.0], [s, 0.0, s])], 0.02).unwrap();
    assert!((got[0] - 0.5).abs() <= 0.06, "coverage at the crease {}", got[0]);
}
