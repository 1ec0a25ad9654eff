//! Photon tracing, grid and gathering: GPU against the CPU references, determinism, chunking and
//! overflow, and the closed-sphere furnace.

mod common;

use glam::Vec3;

fn point(position: Vec3, intensity: Vec3) -> Emitter {
    Emitter::Point { position, intensity }
}
use gpu_reflect::capture::Emitter;
use gpu_reflect::cpu;
use gpu_reflect::gpu::emit::EmissionTable;
use gpu_reflect::gpu::gather::{GatherJob, Gatherer, COS_NORMAL};
use gpu_reflect::gpu::host::HostMap;
use gpu_reflect::gpu::photons::{photon_params, PhotonOptions, PhotonTracer};
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::gpu::Engine;
use gpu_reflect::gpu::{GpuContext, GpuScene};
use gpu_reflect::model::layout::{
    DiscEntry, GatherResult, GridParams, Photon, PhotonLink, NONE, NOT_COUNTED,
};
use gpu_reflect::model::lobe::Lobe;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::synth;

struct Setup {
    gpu: GpuContext,
    scene: Scene,
    scene_gpu: SceneGpu,
    maps: ParamMaps,
    params: wgpu::Buffer,
    tracer: PhotonTracer,
    gatherer: Gatherer,
}

fn setup(scene: Scene, maps: ParamMaps) -> Setup {
    let gpu = common::gpu();
    let scene_gpu = SceneGpu::new(&gpu, &scene).unwrap();
    let params = gpu.storage("params", &maps.texels).unwrap();
    let tracer = PhotonTracer::new(&gpu).unwrap();
    let gatherer = Gatherer::new(&gpu).unwrap();
    Setup { gpu, scene, scene_gpu, maps, params, tracer, gatherer }
}

fn fold_setup() -> Setup {
    fold_setup_in(Lobe::Ward)
}

/// The coated lobe's index in these tests.
const COAT: Lobe = Lobe::Ggx { ior: 1.5 };

/// The fold in `lobe` (a coat with ρs = 1: a clear coat of index 1.5).
fn fold_setup_in(lobe: Lobe) -> Setup {
    let scene = Scene::new(synth::fold(0.2, 8, 32), 32, 32);
    let rho_s = if lobe == Lobe::Ward { 0.2 } else { 1.0 };
    setup(scene, ParamMaps::uniform(32, 32, [0.7, 0.5, 0.3], rho_s, 0.15).with_lobe(lobe))
}

const LIGHT: Vec3 = Vec3::new(0.12, 0.08, 0.35);

fn gather_texels(s: &Setup, opts: &PhotonOptions) -> (Vec<GatherResult>, u32) {
    let map =
        s.tracer.trace(&s.gpu, &s.scene, &s.scene_gpu, &s.params, &point(LIGHT, Vec3::ONE), opts).unwrap();
    let queries = s.scene.texel_queries();
    let qbuf = s.gpu.storage("queries", &queries).unwrap();
    (s.gatherer.gather(&s.gpu, &map, &qbuf, queries.len() as u32, &s.params).unwrap(), map.overflows)
}

fn sorted_by_key(mut p: Vec<Photon>) -> Vec<Photon> {
    p.sort_by_key(|p| p.key);
    p
}

/// The emission table of `light` on the setup's scene (paths that start on the surface).
fn surface_emission(s: &Setup, light: &Emitter) -> EmissionTable {
    let rays = RayTracer::new(&s.gpu).unwrap();
    EmissionTable::traced(&s.gpu, &rays, &s.scene, &s.scene_gpu, light)
        .unwrap()
        .expect("the light reaches the scene")
}

/// A whole map of `light` with `params`, from the lamp or (with a table) from the surface.
fn trace_whole(
    s: &Setup,
    params: &wgpu::Buffer,
    light: &Emitter,
    table: Option<&EmissionTable>,
    opts: &PhotonOptions,
) -> gpu_reflect::gpu::photons::PhotonMap {
    s.tracer
        .trace_paths(
            GpuScene { gpu: &s.gpu, scene: &s.scene, scene_gpu: &s.scene_gpu },
            params,
            (light, table),
            opts,
            0..opts.photons,
        )
        .unwrap()
}

#[test]
fn gpu_photons_match_the_cpu_reference() {
    photons_match_the_cpu_reference(false);
}

#[test]
fn surface_started_photons_match_the_cpu_reference() {
    photons_match_the_cpu_reference(true);
}

#[test]
fn coated_photons_match_the_cpu_reference() {
    photons_match_the_cpu_reference_in(false, COAT);
    photons_match_the_cpu_reference_in(true, COAT);
}

fn photons_match_the_cpu_reference(from_surface: bool) {
    photons_match_the_cpu_reference_in(from_surface, Lobe::Ward);
}

fn photons_match_the_cpu_reference_in(from_surface: bool, lobe: Lobe) {
    let s = fold_setup_in(lobe);
    let opts = PhotonOptions { photons: 120_000, seed: 3, ..Default::default() };
    let light = point(LIGHT, Vec3::ONE);
    let emission = from_surface.then(|| surface_emission(&s, &light));
    let table = emission.as_ref();
    // The CPU traces the surface paths that stand for the lamp's, as the tracer does.
    let n = table.map_or(opts.photons, |t| t.paths(opts.photons));
    let p =
        photon_params(&s.scene, &light, table, &PhotonOptions { photons: n, ..opts.clone() }, 0, n, 400_000);
    let words = table.map_or(&[][..], |t| &t.words);
    let (cpu_photons, cpu_links) = cpu::trace_photons::trace_photons(&s.scene.bvh, &s.maps.texels, &p, words);
    let map = trace_whole(&s, &s.params, &light, emission.as_ref(), &opts);
    assert_eq!(map.chunks.len(), 1);
    let gpu_photons =
        sorted_by_key(s.gpu.read::<Photon>(&map.chunks[0].photons, map.chunks[0].count as usize).unwrap());
    assert!(
        cpu_photons.len() > 5_000,
        "too few photons stored ({}) for a meaningful test",
        cpu_photons.len()
    );
    // Same RNG, same arithmetic: paths agree except where float rounding (FMA contraction on
    // the GPU) flips a branch; require 98% of photons to match by key and position.
    let by_key: std::collections::HashMap<u32, &Photon> = gpu_photons.iter().map(|p| (p.key, p)).collect();
    let matched = cpu_photons
        .iter()
        .filter(|c| {
            by_key
                .get(&c.key)
                .is_some_and(|g| Vec3::from(g.pos).distance(Vec3::from(c.pos)) < 1e-4 && g.texel == c.texel)
        })
        .count();
    assert!(
        matched as f64 >= 0.98 * cpu_photons.len() as f64,
        "only {matched} of {} CPU photons have a GPU twin (GPU stored {})",
        cpu_photons.len(),
        gpu_photons.len()
    );
    let power = |v: &[Photon]| v.iter().map(|p| p.power[0] as f64).sum::<f64>();
    let (pc, pg) = (power(&cpu_photons), power(&gpu_photons));
    assert!((pc - pg).abs() / pc < 0.02, "stored power CPU {pc} vs GPU {pg}");

    // Links: the same scattering record, and `prev` names the same path's previous photon.
    let chunk = &map.chunks[0];
    let raw = s.gpu.read::<Photon>(&chunk.photons, chunk.count as usize).unwrap();
    let gpu_links = s.gpu.read::<PhotonLink>(&chunk.links, chunk.count as usize).unwrap();
    let gpu_by_key: std::collections::HashMap<u32, usize> =
        raw.iter().enumerate().map(|(i, p)| (p.key, i)).collect();
    let prev_key = |prev: u32, photons: &[Photon]| (prev != NONE).then(|| photons[prev as usize].key);
    let mut same = 0;
    for (c, cl) in cpu_photons.iter().zip(&cpu_links) {
        let Some(&gi) = gpu_by_key.get(&c.key) else { continue };
        let gl = &gpu_links[gi];
        let agree = gl.texel == cl.texel
            && prev_key(gl.prev, &raw) == prev_key(cl.prev, &cpu_photons)
            && (gl.g - cl.g).abs() <= 1e-3 * cl.g.abs()
            && cpu::common::oct_decode(gl.wi_oct).dot(cpu::common::oct_decode(cl.wi_oct)) > 0.9999;
        same += agree as usize;
    }
    assert!(same as f64 >= 0.98 * cpu_photons.len() as f64, "only {same} links agree");
}

/// Parameters unlike `fold_setup`'s: other albedo per channel, a stronger and wider lobe.
fn other_maps() -> ParamMaps {
    other_maps_in(Lobe::Ward)
}

/// [`other_maps`] in `lobe` (the coat's ρs 0.8).
fn other_maps_in(lobe: Lobe) -> ParamMaps {
    let rho_s = if lobe == Lobe::Ward { 0.35 } else { 0.8 };
    let mut m = ParamMaps::uniform(32, 32, [0.3, 0.6, 0.8], rho_s, 0.22).with_lobe(lobe);
    for (i, t) in m.texels.iter_mut().enumerate() {
        t.rho_d[0] += 0.3 * ((i % 32) as f32 / 31.0);
    }
    m
}

#[test]
fn gpu_reweighting_matches_the_cpu_reference() {
    reweighting_matches_the_cpu_reference(Lobe::Ward, Lobe::Ward);
}

/// Traced in Ward, re-weighted to the coat; traced in the coat, re-weighted to Ward.
#[test]
fn gpu_reweighting_across_lobes_matches_the_cpu_reference() {
    reweighting_matches_the_cpu_reference(Lobe::Ward, COAT);
    reweighting_matches_the_cpu_reference(COAT, Lobe::Ward);
}

fn reweighting_matches_the_cpu_reference(traced_in: Lobe, to: Lobe) {
    let s = fold_setup_in(traced_in);
    let opts = PhotonOptions { photons: 60_000, seed: 8, ..Default::default() };
    let map =
        s.tracer.trace(&s.gpu, &s.scene, &s.scene_gpu, &s.params, &point(LIGHT, Vec3::ONE), &opts).unwrap();
    let chunk = &map.chunks[0];
    let n = chunk.count as usize;
    let traced = s.gpu.read::<Photon>(&chunk.photons, n).unwrap();
    let links = s.gpu.read::<PhotonLink>(&chunk.links, n).unwrap();
    let emitted = Vec3::new(map.path_power[0], map.path_power[1], map.path_power[2]);
    // To the tracing parameters: the traced powers again (up to the octahedral directions).
    let same = cpu::reweight::reweight(&s.maps.texels, &traced, &links, emitted);
    let mut worst = 0f32;
    for (p, w) in traced.iter().zip(&same) {
        let v = Vec3::from(p.power);
        worst = worst.max((v - *w).abs().max_element() / v.max_element().max(1e-12));
    }
    assert!(worst < 2e-3, "re-weighting to the tracing parameters is off by {worst}");
    // To other parameters: GPU against CPU.
    let other = other_maps_in(to);
    let params = s.gpu.storage("other params", &other.texels).unwrap();
    let mut enc = s.gpu.encoder();
    s.tracer.record_reweight(&s.gpu, &mut enc, &map, &params);
    s.gpu.submit_wait(enc).unwrap();
    let gpu = s.gpu.read::<Photon>(&chunk.photons, n).unwrap();
    let cpu = cpu::reweight::reweight(&other.texels, &traced, &links, emitted);
    let moved = gpu.iter().zip(&traced).filter(|(a, b)| a.power != b.power).count();
    assert!(moved > n / 2, "only {moved} of {n} powers changed");
    for (i, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
        let g = Vec3::from(g.power);
        assert!(
            (g - *c).abs().max_element() <= 1e-4 * c.max_element() + 1e-12,
            "photon {i}: GPU {g} vs CPU {c}"
        );
    }
}

#[test]
fn a_reweighted_map_estimates_the_new_parameters() {
    a_reweighted_map_estimates_the_new_parameters_from(false);
}

#[test]
fn a_reweighted_surface_map_estimates_the_new_parameters() {
    // The start's weight rides in the first link: re-weighting keeps it.
    a_reweighted_map_estimates_the_new_parameters_from(true);
}

/// Traced in Ward and re-weighted to the coat, against the coat traced: the coat's sampling
/// weights (trace_photons.wgsl) and its re-weighting (reweight.wgsl) agree.
#[test]
fn a_map_reweighted_to_the_coat_estimates_the_coat() {
    a_reweighted_map_estimates(false, Lobe::Ward, COAT);
    a_reweighted_map_estimates(true, COAT, Lobe::Ward);
}

fn a_reweighted_map_estimates_the_new_parameters_from(from_surface: bool) {
    a_reweighted_map_estimates(from_surface, Lobe::Ward, Lobe::Ward);
}

fn a_reweighted_map_estimates(from_surface: bool, traced_in: Lobe, to: Lobe) {
    // Trace with one set of parameters, re-weight to another, and compare with a map traced
    // with the other set directly: the same expected indirect light, within photon noise.
    let s = fold_setup_in(traced_in);
    let light = point(LIGHT, Vec3::ONE);
    let emission = from_surface.then(|| surface_emission(&s, &light));
    let trace = |params: &wgpu::Buffer, opts: &PhotonOptions| {
        trace_whole(&s, params, &light, emission.as_ref(), opts)
    };
    let other = other_maps_in(to);
    let other_params = s.gpu.storage("other params", &other.texels).unwrap();
    let radius = Some(0.015);
    let queries = s.scene.texel_queries();
    let qbuf = s.gpu.storage("queries", &queries).unwrap();
    // From the surface the lobe sums vary more between seeds (1.5–4.3% at 400 k paths, 0.9% at
    // 1.6 M: noise, not a bias), so that map has 4× the paths.
    let photons = if from_surface { 1_600_000 } else { 400_000 };
    let opts = PhotonOptions { photons, seed: 31, radius, ..Default::default() };
    let map = trace(&s.params, &opts);
    let mut enc = s.gpu.encoder();
    s.tracer.record_reweight(&s.gpu, &mut enc, &map, &other_params);
    s.gpu.submit_wait(enc).unwrap();
    let reweighted = s.gatherer.gather(&s.gpu, &map, &qbuf, queries.len() as u32, &other_params).unwrap();
    let direct_opts = PhotonOptions { seed: 32, ..opts };
    let direct_map = trace(&other_params, &direct_opts);
    let direct = s.gatherer.gather(&s.gpu, &direct_map, &qbuf, queries.len() as u32, &other_params).unwrap();
    // Compare sums over all texels per channel (irradiance and lobe radiance).
    let sum = |r: &[GatherResult], spec: bool, c: usize| {
        r.iter().map(|g| if spec { g.specular[c] } else { g.irradiance[c] } as f64).sum::<f64>()
    };
    for spec in [false, true] {
        for c in 0..3 {
            let (a, b) = (sum(&reweighted, spec, c), sum(&direct, spec, c));
            assert!(b > 0.0);
            let rel = (a / b - 1.0).abs();
            assert!(rel < 0.03, "channel {c} (specular: {spec}): re-weighted {a} vs traced {b} ({rel:.4})");
        }
    }
}

#[test]
fn gpu_grid_matches_the_cpu_reference_exactly() {
    let s = fold_setup();
    let opts = PhotonOptions { photons: 30_000, seed: 9, radius: Some(0.03), ..Default::default() };
    let map =
        s.tracer.trace(&s.gpu, &s.scene, &s.scene_gpu, &s.params, &point(LIGHT, Vec3::ONE), &opts).unwrap();
    let chunk = &map.chunks[0];
    let photons = s.gpu.read::<Photon>(&chunk.photons, chunk.count as usize).unwrap();
    let g = GridParams {
        count: chunk.count,
        mask: chunk.grid.mask,
        inv_cell: chunk.grid.inv_cell,
        blocks: (chunk.grid.mask + 1) / 1024,
    };
    let reference = cpu::build_grid::build_grid(&photons, &g);
    // Buckets of hundreds of photons, as relighting's maps have, ranked in full.
    let largest = reference.cell_count.iter().max().copied().unwrap_or(0);
    assert!(largest >= 200, "the largest bucket holds only {largest} photons");
    let table = chunk.grid.mask as usize + 1;
    assert_eq!(s.gpu.read::<u32>(&chunk.grid.cell_count, table).unwrap(), reference.cell_count);
    assert_eq!(s.gpu.read::<u32>(&chunk.grid.cell_start, table).unwrap(), reference.cell_start);
    assert_eq!(s.gpu.read::<u32>(&chunk.grid.sorted, chunk.count as usize).unwrap(), reference.sorted);
}

#[test]
fn gpu_gather_matches_brute_force() {
    let s = fold_setup();
    let opts = PhotonOptions { photons: 40_000, seed: 5, radius: Some(0.012), ..Default::default() };
    let map =
        s.tracer.trace(&s.gpu, &s.scene, &s.scene_gpu, &s.params, &point(LIGHT, Vec3::ONE), &opts).unwrap();
    let photons = s.gpu.read::<Photon>(&map.chunks[0].photons, map.chunks[0].count as usize).unwrap();
    let mut queries = s.scene.texel_queries();
    // View from a camera-like direction so the specular lobe term is exercised.
    for q in &mut queries {
        q.wo = (Vec3::new(0.0, 0.1, 0.5) - Vec3::from(q.pos)).normalize().into();
    }
    let qbuf = s.gpu.storage("queries", &queries).unwrap();
    let got = s.gatherer.gather(&s.gpu, &map, &qbuf, queries.len() as u32, &s.params).unwrap();
    let mut checked = 0;
    for (i, q) in queries.iter().enumerate() {
        let want = cpu::gather::gather_brute_force(&photons, q, &s.maps.texels, map.radius, COS_NORMAL);
        if q.texel == NONE {
            assert_eq!(got[i], GatherResult::default());
            continue;
        }
        // Only the summation order differs: 1e-4 relative (plus a tiny absolute floor).
        for c in 0..3 {
            for (a, b) in [(got[i].irradiance[c], want.irradiance[c]), (got[i].specular[c], want.specular[c])]
            {
                assert!(
                    (a - b).abs() <= 1e-4 * b.abs() + 1e-9,
                    "texel {i} channel {c}: GPU {a} vs brute force {b}"
                );
            }
        }
        checked += (want.irradiance[0] > 0.0) as usize;
    }
    assert!(checked > 300, "only {checked} texels received photons");
}

/// Texel queries seen from a camera-like point, so the lobe term is exercised.
fn viewed_queries(s: &Setup) -> Vec<gpu_reflect::model::layout::GatherQuery> {
    let mut queries = s.scene.texel_queries();
    for q in &mut queries {
        q.wo = (Vec3::new(0.0, 0.1, 0.5) - Vec3::from(q.pos)).normalize().into();
    }
    queries
}

#[test]
fn gpu_disc_lists_match_the_cpu_reference_and_the_grid_gather() {
    disc_lists_match(Lobe::Ward);
}

/// The coat's list factors (tan²θh, cos θi) and its lobe from them.
#[test]
fn coated_disc_lists_match_the_cpu_reference_and_the_grid_gather() {
    disc_lists_match(COAT);
}

fn disc_lists_match(lobe: Lobe) {
    let s = fold_setup_in(lobe);
    let opts = PhotonOptions { photons: 40_000, seed: 6, radius: Some(0.012), ..Default::default() };
    let map =
        s.tracer.trace(&s.gpu, &s.scene, &s.scene_gpu, &s.params, &point(LIGHT, Vec3::ONE), &opts).unwrap();
    let queries = viewed_queries(&s);
    let n = queries.len() as u32;
    let qbuf = s.gpu.storage("queries", &queries).unwrap();
    let lists = s.gatherer.build_lists(&s.gpu, &map, &qbuf, n, &s.params, None).unwrap();
    assert_eq!(lists.len(), map.chunks.len());
    let chunk = &map.chunks[0];
    let list = lists[0].as_ref().expect("the lists fit one binding");
    let offsets = s.gpu.read::<u32>(&list.offsets, n as usize + 1).unwrap();
    let entries = s.gpu.read::<DiscEntry>(&list.entries, list.len as usize).unwrap();
    assert_eq!(offsets[n as usize] as u64, list.len);
    let photons = s.gpu.read::<Photon>(&chunk.photons, chunk.count as usize).unwrap();
    // The same photons as the brute-force disc (the GPU lists them in grid order).
    let (mut nonempty, mut not_counted) = (0, 0);
    for (i, q) in queries.iter().enumerate() {
        let mut got = entries[offsets[i] as usize..offsets[i + 1] as usize].to_vec();
        got.sort_by_key(|e| e.photon & !NOT_COUNTED);
        let want = cpu::gather::disc_list(&photons, q, &s.maps.texels, map.radius, COS_NORMAL);
        not_counted += want.iter().filter(|e| e.photon & NOT_COUNTED != 0).count();
        assert_eq!(
            got.iter().map(|e| e.photon).collect::<Vec<_>>(),
            want.iter().map(|e| e.photon).collect::<Vec<_>>(),
            "texel {i}: disc photons differ"
        );
        for (a, b) in got.iter().zip(&want) {
            assert!(
                (a.tan2 - b.tan2).abs() <= 1e-4 * b.tan2.abs() + 1e-6
                    && (a.k - b.k).abs() <= 1e-4 * b.k.abs()
            );
        }
        nonempty += !want.is_empty() as usize;
    }
    assert!(nonempty > 300, "only {nonempty} discs hold photons");
    // Where the plates meet, photons within reach on the other plate fail the normal test.
    assert!(not_counted > 0, "no photon within reach failed the facing tests");
    // Re-weighted to other parameters, the lists give the grid's estimate, and the CPU's.
    let other = other_maps_in(lobe);
    let other_params = s.gpu.storage("other params", &other.texels).unwrap();
    let mut enc = s.gpu.encoder();
    s.tracer.record_reweight(&s.gpu, &mut enc, &map, &other_params);
    s.gpu.submit_wait(enc).unwrap();
    let grid = s.gatherer.gather(&s.gpu, &map, &qbuf, n, &other_params).unwrap();
    let out = s.gpu.storage_zeroed("results", n as u64 * 32).unwrap();
    let mut enc = s.gpu.encoder();
    let job = GatherJob { queries: &qbuf, count: n, params: &other_params, results: &out };
    s.gatherer.record(&s.gpu, &mut enc, &[(&map, Some(&lists))], &job);
    s.gpu.submit_wait(enc).unwrap();
    let from_lists = s.gpu.read::<GatherResult>(&out, n as usize).unwrap();
    let photons = s.gpu.read::<Photon>(&chunk.photons, chunk.count as usize).unwrap();
    for (i, q) in queries.iter().enumerate() {
        let list = &entries[offsets[i] as usize..offsets[i + 1] as usize];
        let cpu = cpu::gather::gather_list(&photons, list, q, &other.texels, map.radius);
        for c in 0..3 {
            for (a, b, r) in [
                (from_lists[i].irradiance[c], grid[i].irradiance[c], cpu.irradiance[c]),
                (from_lists[i].specular[c], grid[i].specular[c], cpu.specular[c]),
            ] {
                assert!(
                    (a - b).abs() <= 1e-5 * b.abs() + 1e-12,
                    "texel {i} channel {c}: lists {a} vs grid {b}"
                );
                assert!((a - r).abs() <= 1e-4 * r.abs() + 1e-9, "texel {i} channel {c}: GPU {a} vs CPU {r}");
            }
        }
    }
}

#[test]
fn effective_sample_size_matches_the_cpu_reference() {
    let s = fold_setup();
    let opts = PhotonOptions { photons: 60_000, seed: 12, ..Default::default() };
    let map =
        s.tracer.trace(&s.gpu, &s.scene, &s.scene_gpu, &s.params, &point(LIGHT, Vec3::ONE), &opts).unwrap();
    let chunk = &map.chunks[0];
    let n = chunk.count as usize;
    let traced = s.gpu.read::<Photon>(&chunk.photons, n).unwrap();
    let links = s.gpu.read::<PhotonLink>(&chunk.links, n).unwrap();
    let emitted = Vec3::new(map.path_power[0], map.path_power[1], map.path_power[2]);
    // As traced: the snapshot's sums, over the powers the links give for the tracing parameters.
    let at_trace =
        cpu::reweight::effective_size(&cpu::reweight::reweight(&s.maps.texels, &traced, &links, emitted));
    assert!((map.traced_ess - at_trace).abs() < 1e-4, "traced: GPU {} vs CPU {at_trace}", map.traced_ess);
    assert!(at_trace > 0.05 && at_trace < 1.0, "a traced map's powers vary: {at_trace}");
    // Re-weighted to parameters with a much narrower lobe: a few photons carry the highlight.
    let mut narrow = other_maps();
    for t in &mut narrow.texels {
        t.alpha = 0.03;
        t.rho_s = 0.6;
    }
    let params = s.gpu.storage("narrow params", &narrow.texels).unwrap();
    let mut enc = s.gpu.encoder();
    s.tracer.record_reweight(&s.gpu, &mut enc, &map, &params);
    s.gpu.submit_wait(enc).unwrap();
    let gpu = s.tracer.effective_sizes(&s.gpu, &[&map]).unwrap()[0];
    let cpu =
        cpu::reweight::effective_size(&cpu::reweight::reweight(&narrow.texels, &traced, &links, emitted));
    assert!((gpu - cpu).abs() <= 1e-3 * cpu + 1e-6, "re-weighted: GPU {gpu} vs CPU {cpu}");
    assert!(cpu < 0.5 * at_trace, "a much narrower lobe should make the powers uneven: {cpu} vs {at_trace}");
}

#[test]
fn seeded_runs_are_identical_and_seeds_differ() {
    let s = fold_setup();
    let opts = PhotonOptions { photons: 50_000, seed: 21, ..Default::default() };
    let (a, _) = gather_texels(&s, &opts);
    let (b, _) = gather_texels(&s, &opts);
    assert!(a == b, "same seed, different result");
    let (c, _) = gather_texels(&s, &PhotonOptions { seed: 22, ..opts });
    assert!(a != c, "different seeds gave identical results");
}

#[test]
fn chunked_and_overflowing_traces_agree_with_one_chunk() {
    let s = fold_setup();
    let base = PhotonOptions { photons: 60_000, seed: 4, radius: Some(0.012), ..Default::default() };
    let (one, _) = gather_texels(&s, &base);
    // Many small chunks: the same paths, summed chunk by chunk.
    let (chunked, _) = gather_texels(&s, &PhotonOptions { max_chunk_paths: 7_000, ..base.clone() });
    // A buffer far too small: every chunk overflows and is split until it fits.
    let (split, overflows) =
        gather_texels(&s, &PhotonOptions { max_chunk_paths: 20_000, slots_per_path: 0.02, ..base });
    assert!(overflows > 0, "the undersized buffer did not overflow");
    for other in [&chunked, &split] {
        for (i, (a, b)) in one.iter().zip(other.iter()).enumerate() {
            for c in 0..3 {
                let (x, y) = (a.irradiance[c], b.irradiance[c]);
                assert!((x - y).abs() <= 1e-4 * x.abs() + 1e-9, "texel {i}: one chunk {x} vs chunked {y}");
            }
        }
    }
}

#[test]
fn paths_from_the_surface_give_the_lamps_photon_map() {
    paths_from_the_surface_give_the_lamps_photon_map_of(point(LIGHT, Vec3::ONE));
}

#[test]
fn paths_from_the_surface_give_the_lamps_photon_map_of_a_directional_light() {
    let direction = Vec3::new(0.3, 0.2, 1.0).normalize();
    paths_from_the_surface_give_the_lamps_photon_map_of(Emitter::Directional {
        direction,
        irradiance: Vec3::splat(8.0),
    });
}

fn paths_from_the_surface_give_the_lamps_photon_map_of(light: Emitter) {
    // The same light's indirect light, traced from the lamp and from the surface (independent
    // samplings of the first hit): the stored power, and the texels' gathered irradiance and
    // lobe-weighted irradiance on average, agree within their photon noise.
    let s = fold_setup();
    let emission = surface_emission(&s, &light);
    let opts = PhotonOptions { photons: 400_000, seed: 21, radius: Some(0.02), ..Default::default() };
    let queries = viewed_queries(&s);
    let qbuf = s.gpu.storage("queries", &queries).unwrap();
    let trace = |emission: Option<&EmissionTable>, seed: u32| {
        let opts = PhotonOptions { seed, ..opts.clone() };
        let map = trace_whole(&s, &s.params, &light, emission, &opts);
        let photons: Vec<Photon> = map
            .chunks
            .iter()
            .flat_map(|c| s.gpu.read::<Photon>(&c.photons, c.count as usize).unwrap())
            .collect();
        let power: f64 = photons.iter().map(|p| p.power[1] as f64).sum();
        let got = s.gatherer.gather(&s.gpu, &map, &qbuf, queries.len() as u32, &s.params).unwrap();
        (power, photons.len(), got, map.emitted)
    };
    let (lamp_power, lamp_n, lamp, lamp_paths) = trace(None, 21);
    let (surf_power, surf_n, surf, surf_paths) = trace(Some(&emission), 22);
    // Powers: a sum of ~n photons of similar power, relative noise ~1/√n each (measured here:
    // 0.4% against a bound of 2.2%; the irradiance means 0.4% and 1.1%).
    let noise = 2.5 * (1.0 / (lamp_n as f64).sqrt() + 1.0 / (surf_n as f64).sqrt());
    let rel = (surf_power / lamp_power - 1.0).abs();
    assert!(rel < noise, "stored power: lamp {lamp_power} ({lamp_n} photons), surface {surf_power} ({surf_n}): off by {rel:.4} > {noise:.4}");
    // Over the texels the lamp's photons reach, the gathered light agrees on average (a
    // triangle's weight (r_min / r)² instead of ³ moves the irradiance by 3.4% here).
    for (what, get, bound) in [
        ("irradiance", (|g: &GatherResult| g.irradiance[1]) as fn(&GatherResult) -> f32, 0.015),
        ("lobe-weighted irradiance", |g: &GatherResult| g.specular[1], 0.03),
    ] {
        let pairs: Vec<(f64, f64)> = queries
            .iter()
            .zip(lamp.iter().zip(&surf))
            .filter(|(q, (a, _))| q.texel != NONE && get(a) > 0.0)
            .map(|(_, (a, b))| (get(a) as f64, get(b) as f64))
            .collect();
        assert!(pairs.len() > 300, "{what}: only {} texels lit", pairs.len());
        let (sa, sb): (f64, f64) = pairs.iter().fold((0.0, 0.0), |(x, y), (a, b)| (x + a, y + b));
        let mean_rel = (sb / sa - 1.0).abs();
        assert!(mean_rel < bound, "{what}: mean over texels differs by {:.2}%", mean_rel * 100.0);
    }
    // The same photons from fewer paths: none of the surface's is lost missing the object.
    assert!(surf_paths < lamp_paths, "{surf_paths} surface paths for {lamp_paths} from the lamp");
}

#[test]
fn closed_sphere_indirect_irradiance_is_uniform() {
    // Inside a closed Lambertian sphere of albedo ρ, the indirect irradiance is ρ/(1−ρ) · I/R²
    // everywhere, wherever the light is.
    let (r, rho, intensity) = (0.5f32, 0.5f32, 2.0f32);
    let scene = Scene::new(synth::sphere_inside(r, 48, 96), 64, 32);
    let maps = ParamMaps::uniform(64, 32, [rho; 3], 0.0, 0.2);
    let s = setup(scene, maps);
    let n = 1_000_000u32;
    let radius = 0.12 * r;
    let light = Vec3::new(0.13, -0.21, 0.08);
    let opts = PhotonOptions { photons: n, seed: 17, radius: Some(radius), ..Default::default() };
    let map = s
        .tracer
        .trace(&s.gpu, &s.scene, &s.scene_gpu, &s.params, &point(light, Vec3::splat(intensity)), &opts)
        .unwrap();
    let queries = s.scene.texel_queries();
    let qbuf = s.gpu.storage("queries", &queries).unwrap();
    let device = s.gatherer.gather(&s.gpu, &map, &qbuf, queries.len() as u32, &s.params).unwrap();
    // The host engine's map of the same light, held to the same bounds.
    let host = HostMap::trace(&s.scene, &point(light, Vec3::splat(intensity)), None, &s.maps.texels, &opts)
        .gather(&queries, &s.maps.texels);
    let expected = rho / (1.0 - rho) * intensity / (r * r);
    // Noise bound: RR at ρ keeps every stored photon at Φ0 = 4πI/N, so the count in a disc of
    // radius ρ_g is Poisson with mean λ = E π ρ_g² / Φ0 (the sphere's area within a ball of
    // radius ρ_g around a surface point is exactly π ρ_g²). Allow 5σ = 5/√λ, plus 1.5% for
    // the tessellation of the sphere (flat facets, 48 × 96).
    let lambda = expected * std::f32::consts::PI * radius * radius
        / (4.0 * std::f32::consts::PI * intensity / n as f32);
    let bound = 5.0 / lambda.sqrt() + 0.015;
    for (engine, got) in [("adapter", &device), ("host", &host)] {
        let values: Vec<f32> =
            queries.iter().zip(got).filter(|(q, _)| q.texel != NONE).map(|(_, g)| g.irradiance[1]).collect();
        assert!(values.len() > 1500);
        let mean = values.iter().map(|&v| v as f64).sum::<f64>() / values.len() as f64;
        let rel = (mean / expected as f64 - 1.0).abs();
        assert!(
            rel < 0.02,
            "{engine}: mean indirect irradiance {mean} vs {expected} (off by {:.2}%)",
            rel * 100.0
        );
        let worst = values.iter().map(|&v| (v / expected - 1.0).abs()).fold(0.0, f32::max);
        assert!(
            worst <= bound,
            "{engine}: worst texel off by {:.2}% > bound {:.2}% (λ = {lambda:.0})",
            worst * 100.0,
            bound * 100.0
        );
    }
}

#[test]
fn a_photon_store_gathers_and_reweights_as_its_parts_do() {
    use gpu_reflect::gpu::gather::SegmentLists;
    use gpu_reflect::gpu::store::{PhotonStore, StorePlacer};
    let s = fold_setup();
    let opts = PhotonOptions { photons: 60_000, seed: 17, radius: Some(0.012), ..Default::default() };
    let part = |k: u32| {
        s.tracer
            .trace_paths(
                GpuScene { gpu: &s.gpu, scene: &s.scene, scene_gpu: &s.scene_gpu },
                &s.params,
                (&point(LIGHT, Vec3::ONE), None),
                &opts,
                k * 20_000..(k + 1) * 20_000,
            )
            .unwrap()
    };
    let maps: Vec<_> = (0..3).map(part).collect();
    let queries = viewed_queries(&s);
    let n = queries.len() as u32;
    let qbuf = s.gpu.storage("queries", &queries).unwrap();
    let mut store =
        PhotonStore::new(&s.gpu, &StorePlacer::new(&s.gpu).unwrap(), &maps).unwrap().expect("the store fits");
    // Each part lies at its slots in its grids' order, as the CPU mirror places it.
    let stored_photons = s.gpu.read::<Photon>(&store.photons, store.slots as usize).unwrap();
    let stored_links = s.gpu.read::<PhotonLink>(&store.links, store.slots as usize).unwrap();
    for (m, part) in maps.iter().zip(&store.parts) {
        let mut at = part.base;
        for c in m.chunks.iter().filter(|c| c.count > 0) {
            let n = c.count as usize;
            let (want, want_links) = cpu::store::place(
                &s.gpu.read::<u32>(&c.grid.sorted, n).unwrap(),
                &s.gpu.read::<Photon>(&c.photons, n).unwrap(),
                &s.gpu.read::<PhotonLink>(&c.links, n).unwrap(),
                at,
            );
            let range = at as usize..at as usize + n;
            assert_eq!(
                &stored_photons[range.clone()],
                &want[..],
                "photons of the part at slot {}",
                part.base
            );
            assert_eq!(&stored_links[range], &want_links[..], "links of the part at slot {}", part.base);
            at += c.count;
        }
        assert!(stored_links[at as usize..(part.base + part.capacity) as usize].iter().all(|l| l.g == 0.0));
    }
    let lists: Vec<_> = maps
        .iter()
        .zip(&store.parts)
        .map(|(m, p)| s.gatherer.build_lists(&s.gpu, m, &qbuf, n, &s.params, Some(p.base)).unwrap())
        .collect();
    let mut segments = SegmentLists::new(&s.gpu, &lists, n).unwrap().expect("the lists fit");
    let other = other_maps();
    let other_params = s.gpu.storage("other params", &other.texels).unwrap();
    // Re-weighted to other parameters: the store (one dispatch each) against its parts.
    let from_store = |store: &PhotonStore, segments: &SegmentLists| {
        let out = s.gpu.storage_zeroed("results", n as u64 * 32).unwrap();
        let mut enc = s.gpu.encoder();
        let rw = store.prepare_reweight(&s.gpu, &s.tracer, &other_params);
        s.tracer.record_prepared(&s.gpu, &mut enc, &[&rw]);
        let job = GatherJob { queries: &qbuf, count: n, params: &other_params, results: &out };
        let g = s.gatherer.prepare_segments(&s.gpu, store, segments, &job);
        s.gatherer.record_prepared(&s.gpu, &mut enc, &g);
        s.gpu.submit_wait(enc).unwrap();
        s.gpu.read::<GatherResult>(&out, n as usize).unwrap()
    };
    let from_parts = |maps: &[gpu_reflect::gpu::photons::PhotonMap]| {
        let mut enc = s.gpu.encoder();
        for m in maps {
            s.tracer.record_reweight(&s.gpu, &mut enc, m, &other_params);
        }
        s.gpu.submit_wait(enc).unwrap();
        let out = s.gpu.storage_zeroed("results", n as u64 * 32).unwrap();
        let sources: Vec<_> = maps.iter().map(|m| (m, None)).collect();
        let mut enc = s.gpu.encoder();
        let job = GatherJob { queries: &qbuf, count: n, params: &other_params, results: &out };
        s.gatherer.record(&s.gpu, &mut enc, &sources, &job);
        s.gpu.submit_wait(enc).unwrap();
        s.gpu.read::<GatherResult>(&out, n as usize).unwrap()
    };
    let agree = |a: &[GatherResult], b: &[GatherResult], what: &str| {
        let mut lit = 0;
        for i in 0..n as usize {
            for c in 0..3 {
                for (x, y) in [(a[i].irradiance[c], b[i].irradiance[c]), (a[i].specular[c], b[i].specular[c])]
                {
                    assert!(
                        (x - y).abs() <= 1e-4 * y.abs() + 1e-9,
                        "{what}: texel {i} channel {c}: store {x} vs parts {y}"
                    );
                }
            }
            lit += (b[i].irradiance[0] > 0.0) as usize;
        }
        assert!(lit > 300, "{what}: only {lit} texels lit");
    };
    agree(&from_store(&store, &segments), &from_parts(&maps), "as stored");
    let ess_store = store.effective_sizes(&s.gpu).unwrap();
    let refs: Vec<_> = maps.iter().collect();
    let ess_parts = s.tracer.effective_sizes(&s.gpu, &refs).unwrap();
    for ((a, b), m) in ess_store.iter().zip(&ess_parts).zip(&maps) {
        let b = b / m.traced_ess;
        assert!((a - b).abs() < 1e-4, "effective sample size: store {a} vs part {b}");
    }
    // A part re-traced with another seed replaces its range and its lists.
    let retraced = s
        .tracer
        .trace_paths(
            GpuScene { gpu: &s.gpu, scene: &s.scene, scene_gpu: &s.scene_gpu },
            &s.params,
            (&point(LIGHT, Vec3::ONE), None),
            &PhotonOptions { seed: 99, ..opts.clone() },
            20_000..40_000,
        )
        .unwrap();
    assert!(store.replace(&s.gpu, &StorePlacer::new(&s.gpu).unwrap(), 1, &retraced).unwrap());
    let fresh =
        s.gatherer.build_lists(&s.gpu, &retraced, &qbuf, n, &s.params, Some(store.parts[1].base)).unwrap();
    segments = segments.replace(&s.gpu, 1, &fresh).unwrap().expect("the lists fit");
    let mut maps = maps;
    maps[1] = retraced;
    agree(&from_store(&store, &segments), &from_parts(&maps), "after a re-trace");
}

#[test]
fn the_parallel_trace_is_one_trace() {
    // Blocks on every core, joined in path order: the photons of one call, keys included.
    let s = fold_setup();
    let light = point(LIGHT, Vec3::ONE);
    let n = 3 * cpu::trace_photons::BLOCK_PATHS + 123;
    let opts = PhotonOptions { photons: n, seed: 8, ..Default::default() };
    let p = photon_params(&s.scene, &light, None, &opts, 0, n, u32::MAX);
    let whole = cpu::trace_photons::trace_photons(&s.scene.bvh, &s.maps.texels, &p, &[]).0;
    let parallel = cpu::trace_photons::trace_photons_parallel(&s.scene.bvh, &s.maps.texels, &p, &[]);
    assert!(whole.len() > 1000, "{} photons", whole.len());
    assert_eq!(parallel, whole);
}

#[test]
fn the_cpu_grid_gather_matches_brute_force() {
    // The host engine's gather: `walk` of gather.wgsl over the CPU grid, against an O(N) scan.
    let s = fold_setup();
    let light = point(LIGHT, Vec3::ONE);
    let opts = PhotonOptions { photons: 40_000, seed: 5, radius: Some(0.012), ..Default::default() };
    let map = HostMap::trace(&s.scene, &light, None, &s.maps.texels, &opts);
    let p = photon_params(&s.scene, &light, None, &opts, 0, opts.photons, u32::MAX);
    let photons = cpu::trace_photons::trace_photons_parallel(&s.scene.bvh, &s.maps.texels, &p, &[]);
    assert_eq!(map.stored(), photons.len() as u64);
    let queries = viewed_queries(&s);
    let got = map.gather(&queries, &s.maps.texels);
    let mut checked = 0;
    for (i, q) in queries.iter().enumerate() {
        let want = cpu::gather::gather_brute_force(&photons, q, &s.maps.texels, map.radius, COS_NORMAL);
        for c in 0..3 {
            for (a, b) in [(got[i].irradiance[c], want.irradiance[c]), (got[i].specular[c], want.specular[c])]
            {
                assert!(
                    (a - b).abs() <= 1e-5 * b.abs() + 1e-9,
                    "texel {i} channel {c}: grid {a} vs brute force {b}"
                );
            }
        }
        checked += (want.irradiance[0] > 0.0) as usize;
    }
    assert!(checked > 300, "only {checked} texels received photons");
}

#[test]
fn host_maps_match_the_adapters() {
    host_maps_match_the_adapters_from(false);
}

#[test]
fn host_maps_from_the_surface_match_the_adapters() {
    host_maps_match_the_adapters_from(true);
}

/// The same map traced and gathered by the two engines: the same radius, and the same gathered
/// light but where float rounding flips a path's branch (FMA contraction on the adapter).
fn host_maps_match_the_adapters_from(from_surface: bool) {
    let s = fold_setup();
    let light = point(LIGHT, Vec3::ONE);
    let emission = from_surface.then(|| surface_emission(&s, &light));
    let opts = PhotonOptions { photons: 200_000, seed: 13, ..Default::default() };
    let device = trace_whole(&s, &s.params, &light, emission.as_ref(), &opts);
    let host = HostMap::trace(&s.scene, &light, emission.as_ref(), &s.maps.texels, &opts);
    assert!(
        (host.radius / device.radius - 1.0).abs() < 0.01,
        "radius: host {} vs adapter {}",
        host.radius,
        device.radius
    );
    let stored = (host.stored() as f64, device.stored as f64);
    assert!((stored.0 / stored.1 - 1.0).abs() < 0.01, "stored: host {} vs adapter {}", stored.0, stored.1);
    // Both gathered with the same radius, so only the photons can differ.
    let opts = PhotonOptions { radius: Some(device.radius), ..opts };
    let host = HostMap::trace(&s.scene, &light, emission.as_ref(), &s.maps.texels, &opts);
    let queries = viewed_queries(&s);
    let qbuf = s.gpu.storage("queries", &queries).unwrap();
    let want = s.gatherer.gather(&s.gpu, &device, &qbuf, queries.len() as u32, &s.params).unwrap();
    let got = host.gather(&queries, &s.maps.texels);
    let lit: Vec<usize> = (0..queries.len()).filter(|&i| want[i].irradiance[1] > 0.0).collect();
    assert!(lit.len() > 300, "only {} texels received photons", lit.len());
    let close = lit
        .iter()
        .filter(|&&i| {
            (0..3).all(|c| {
                let (a, b) = (got[i].irradiance[c], want[i].irradiance[c]);
                let (x, y) = (got[i].specular[c], want[i].specular[c]);
                (a - b).abs() <= 1e-3 * b.abs() && (x - y).abs() <= 1e-3 * y.abs() + 1e-9
            })
        })
        .count();
    assert!(close as f64 >= 0.9 * lit.len() as f64, "only {close} of {} texels agree to 0.1%", lit.len());
    let total = |r: &[GatherResult]| lit.iter().map(|&i| r[i].irradiance[1] as f64).sum::<f64>();
    let (h, d) = (total(&got), total(&want));
    assert!((h / d - 1.0).abs() < 0.005, "gathered irradiance: host {h} vs adapter {d}");
}

#[test]
fn the_engine_follows_the_adapter_and_kept_maps_stay_on_it() {
    let gpu = common::gpu();
    let on_cpu = gpu.info.device_type == wgpu::DeviceType::Cpu;
    let auto = Engine::Auto.resolve(&gpu, false).unwrap();
    assert_eq!(auto, if on_cpu { Engine::Cpu } else { Engine::Gpu });
    assert_eq!(
        Engine::Auto.resolve(&gpu, true).unwrap(),
        Engine::Gpu,
        "kept maps are re-weighted on the adapter"
    );
    assert_eq!(Engine::Gpu.resolve(&gpu, false).unwrap(), Engine::Gpu);
    let err = Engine::Cpu.resolve(&gpu, true).unwrap_err().to_string();
    assert!(err.contains("--backend gpu") && err.contains("--parts"), "{err}");
}
