//! Method II's indirect light — inverse radiosity: diffuse interreflection only. Each texel's
//! hemisphere is sampled once by cosine-weighted rays traced on the GPU (`trace_rays.wgsl`); the
//! texels they hit (fronts only: backs absorb) form a sparse gathering operator, with which the
//! indirect irradiance of every selected light is solved from the current ρd (diffuse bounces,
//! Jacobi). S_ind is 0.

use super::IndirectSource;
use crate::capture::Capture;
use crate::cpu::common::basis;
use crate::cpu::trace_rays::texel_of;
use crate::error::Result;
use crate::gpu::scene::SceneGpu;
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::GpuContext;
use crate::inverse::methods::{physical, Estimate, Indirect, IterationStats};
use crate::inverse::observe::{Geometry, Observations};
use crate::model::layout::{GpuRay, NONE};
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::PI;

/// Hemisphere rays traced at a time when links are built (48 MiB of rays and hits on the host).
pub const LINK_RAYS: usize = 1 << 20;

/// Per texel, the texels its `k` cosine-weighted hemisphere rays hit, in ray order; rays that hit
/// nothing or a back are not kept (a convex object has no links at all).
pub struct Links {
    /// Rays per texel.
    pub k: usize,
    /// `hits[start[t]..start[t + 1]]` are texel t's.
    pub start: Vec<u32>,
    /// The texels hit.
    pub hits: Vec<u32>,
}

impl Links {
    /// The share of the hemisphere rays (from every covered texel) that hit the object again:
    /// the most of its own light a surface can send back to itself; 0 on a convex object.
    pub fn hit_share(&self, covered: usize) -> f64 {
        self.hits.len() as f64 / (self.k * covered).max(1) as f64
    }
}

/// Direction `j` of `k` (stratified on a √k × √k grid, jittered by `seed`) in the cosine-weighted
/// hemisphere around `n`.
fn hemisphere_dir(n: Vec3, j: usize, k: usize, seed: u32) -> Vec3 {
    let side = (k as f32).sqrt().ceil() as usize;
    let mut s = crate::cpu::common::pcg(seed ^ (j as u32).wrapping_mul(0x9E37_79B9));
    let (jx, jy) = (crate::cpu::common::rand(&mut s), crate::cpu::common::rand(&mut s));
    let u1 = ((j % side) as f32 + jx) / side as f32;
    let u2 = ((j / side) as f32 + jy) / side as f32;
    let (r, phi) = (u1.sqrt(), 2.0 * PI * u2);
    let local = Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u1).max(0.0).sqrt());
    basis(n) * local
}

impl Links {
    /// Traces `k` rays per covered texel, [`LINK_RAYS`] at a time (all at once held about 3 KB
    /// per texel of rays and hits at 64 rays: 12 GB at 2048² texels), and keeps the hits (4 bytes
    /// each, and 4 a texel).
    pub fn build(
        gpu: &GpuContext,
        tracer: &RayTracer,
        scene: &Scene,
        scene_gpu: &SceneGpu,
        k: usize,
    ) -> Result<Links> {
        let off = scene.visibility_offset();
        let n = scene.atlas.texels.len();
        let (w, h) = (scene.tex_w(), scene.tex_h());
        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        let mut hits = Vec::new();
        let per = (LINK_RAYS / k.max(1)).max(1);
        for first in (0..n).step_by(per) {
            let texels = first..(first + per).min(n);
            let rays: Vec<GpuRay> = (texels.start * k..texels.end * k)
                .into_par_iter()
                .map(|i| {
                    let (t, j) = (i / k, i % k);
                    match scene.atlas.texels[t] {
                        Some(x) => GpuRay {
                            origin: (x.pos + x.normal * off).into(),
                            tmax: f32::MAX,
                            dir: hemisphere_dir(x.normal, j, k, t as u32).into(),
                            _pad: 0,
                        },
                        None => GpuRay { tmax: 0.0, dir: [0.0, 0.0, 1.0], ..Default::default() },
                    }
                })
                .collect();
            let traced = tracer.trace(crate::gpu::GpuScene { gpu, scene, scene_gpu }, &rays)?;
            let linked: Vec<u32> = traced
                .par_iter()
                .zip(&rays)
                .map(|(hit, r)| {
                    if hit.tri == NONE || r.tmax == 0.0 {
                        return NONE;
                    }
                    let tri = &scene.mesh.triangles[hit.tri as usize];
                    if tri.face_normal().dot(Vec3::from(r.dir)) >= 0.0 {
                        return NONE; // the back of a triangle absorbs
                    }
                    texel_of(tri.uv_at(hit.u, hit.v), w, h)
                })
                .collect();
            for texel in linked.chunks(k.max(1)) {
                hits.extend(texel.iter().copied().filter(|&h| h != NONE));
                start.push(hits.len() as u32);
            }
        }
        hits.shrink_to_fit();
        Ok(Links { k, start, hits })
    }

    /// Indirect irradiance per texel for direct irradiance `e_direct` and diffuse albedo `rho_d`,
    /// after `bounces` diffuse bounces: E_ind(t) = π/k Σ_j ρd(h)/π (E_direct(h) + E_ind(h)).
    pub fn indirect(&self, rho_d: &[Vec3], e_direct: &[Vec3], bounces: usize) -> Vec<Vec3> {
        let n = rho_d.len();
        let mut e_ind = vec![Vec3::ZERO; n];
        for _ in 0..bounces {
            let radiance: Vec<Vec3> = (0..n).map(|t| rho_d[t] / PI * (e_direct[t] + e_ind[t])).collect();
            e_ind = (0..n)
                .into_par_iter()
                .map(|t| {
                    let sum: Vec3 = self.hits[self.start[t] as usize..self.start[t + 1] as usize]
                        .iter()
                        .map(|&h| radiance[h as usize])
                        .sum();
                    sum * (PI / self.k as f32)
                })
                .collect();
        }
        e_ind
    }
}

/// Per texel, the irradiance of light `l` alone (0 where the light does not reach).
pub fn direct_irradiance(scene: &Scene, capture: &Capture, geo: &Geometry, l: usize) -> Vec<Vec3> {
    let light = capture.desc.lights[l].emitter();
    let lit = &geo.lit[l];
    scene
        .atlas
        .texels
        .iter()
        .enumerate()
        .map(|(t, x)| match x {
            Some(x) if !lit.is_empty() && lit[t] => {
                let (wl, _, e) = light.incident(x.pos);
                e * x.normal.dot(wl).max(0.0)
            }
            _ => Vec3::ZERO,
        })
        .collect()
}

/// Settings of Method II.
#[derive(Clone, Copy, Debug)]
pub struct RadiosityOptions {
    /// Hemisphere rays per texel.
    pub rays: usize,
    /// Diffuse bounces per solve.
    pub bounces: usize,
    /// Alternations between solving and refitting ρd, at most.
    pub rounds: usize,
    /// Stop the alternations, from the second on, at the first that lowers the residual by less
    /// than this share of it (0: all `rounds`). On the real bear the second to fourth change it
    /// by under 0.02% of it.
    pub pass_gain: f64,
}

impl Default for RadiosityOptions {
    fn default() -> Self {
        RadiosityOptions { rays: 64, bounces: 6, rounds: 4, pass_gain: 0.01 }
    }
}

/// The radiosity solve as the driver loop's source of indirect light.
pub struct RadiositySource<'a> {
    scene: &'a Scene,
    capture: &'a Capture,
    geo: &'a Geometry,
    obs: &'a Observations,
    links: &'a Links,
    lights: Vec<usize>,
    bounces: usize,
}

impl<'a> RadiositySource<'a> {
    /// The direct irradiance of `lights`, to be bounced over `links` (computed per light as it
    /// is solved: every light's held at once took 12 bytes a texel a light).
    pub fn new(
        scene: &'a Scene,
        capture: &'a Capture,
        geo: &'a Geometry,
        obs: &'a Observations,
        links: &'a Links,
        lights: &[usize],
        opts: &RadiosityOptions,
    ) -> RadiositySource<'a> {
        RadiositySource { scene, capture, geo, obs, links, lights: lights.to_vec(), bounces: opts.bounces }
    }
}

impl IndirectSource for RadiositySource<'_> {
    fn update(
        &mut self,
        current: &Estimate,
        _it: usize,
        indirect: &mut [Indirect],
        _st: &mut IterationStats,
    ) -> Result<()> {
        let obs = self.obs;
        let rho_d: Vec<Vec3> = current.maps.texels.iter().map(|p| physical(p).rho_d.into()).collect();
        indirect.fill(Indirect::default());
        // The first of a repeated light is the one solved (as a lookup by light finds it).
        for (i, &l) in self.lights.iter().enumerate() {
            if self.lights[..i].contains(&l) {
                continue;
            }
            crate::util::cancel::check()?;
            let direct = direct_irradiance(self.scene, self.capture, self.geo, l);
            let e_ind = self.links.indirect(&rho_d, &direct, self.bounces);
            drop(direct);
            for (oi, t) in obs.of_light(l as u32) {
                indirect[oi] = Indirect { e: e_ind[t], s: Vec3::ZERO };
            }
        }
        Ok(())
    }
}
