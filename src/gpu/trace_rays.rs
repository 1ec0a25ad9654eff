//! `trace_rays.wgsl`: closest hits of a ray batch, on the adapter or (its CPU twin,
//! `Bvh::trace_rays`) on the host.

use super::context::{Kernel, Slot};
use super::scene::SceneGpu;
use super::{shaders, GpuContext, GpuScene};
use crate::error::Result;
use crate::model::layout::{GpuHit, GpuRay, TraceParams, NONE};
use crate::scene::texels::Texel;
use crate::scene::Scene;
use glam::Vec3;

/// The ray-batch kernel.
pub struct RayTracer {
    kernel: Kernel,
    /// Trace on the host's cores instead (the same BVH walk in Rust).
    host: bool,
}

impl RayTracer {
    /// Compiles the stage, which traces on the adapter.
    pub fn new(gpu: &GpuContext) -> Result<RayTracer> {
        let kernel = gpu.scene_kernel(
            "trace_rays",
            shaders::TRACE_RAYS,
            "main",
            &[Slot::Params, Slot::Read, Slot::ReadWrite],
        )?;
        Ok(RayTracer { kernel, host: false })
    }

    /// The stage on `engine` (`Cpu`: the host's cores; otherwise the adapter).
    pub fn on(gpu: &GpuContext, engine: super::Engine) -> Result<RayTracer> {
        Ok(RayTracer { host: engine == super::Engine::Cpu, ..RayTracer::new(gpu)? })
    }

    /// Whether it traces on the host.
    pub fn on_host(&self) -> bool {
        self.host
    }

    /// The closest hits of `rays` in `on`'s scene: on the host, or on the adapter (see
    /// [`Self::trace_on_adapter`]).
    pub fn trace(&self, on: GpuScene, rays: &[GpuRay]) -> Result<Vec<GpuHit>> {
        if self.host {
            crate::util::cancel::check()?;
            return Ok(on.scene.bvh.trace_rays(rays));
        }
        self.trace_on_adapter(on.gpu, on.scene_gpu, rays)
    }

    /// Traces `rays` on the adapter and reads the hits back, in chunks that fit one binding.
    pub fn trace_on_adapter(
        &self,
        gpu: &GpuContext,
        scene: &SceneGpu,
        rays: &[GpuRay],
    ) -> Result<Vec<GpuHit>> {
        let max_binding = gpu.limits.max_storage_buffer_binding_size as usize;
        let chunk = (max_binding / std::mem::size_of::<GpuRay>()).clamp(1, 1 << 22);
        let mut out = Vec::with_capacity(rays.len());
        for part in rays.chunks(chunk) {
            let uniform =
                gpu.uniform("trace params", &TraceParams { count: part.len() as u32, ..Default::default() });
            let ray_buf = gpu.storage("rays", part)?;
            let hit_buf = gpu.storage_zeroed("hits", (part.len() * std::mem::size_of::<GpuHit>()) as u64)?;
            let group = gpu.bind(&self.kernel, &[&uniform, &ray_buf, &hit_buf]);
            let mut enc = gpu.encoder();
            gpu.dispatch_scene(&mut enc, &self.kernel, &group, scene, part.len() as u32, super::WORKGROUP)?;
            gpu.submit_wait(enc)?;
            out.extend(gpu.read::<GpuHit>(&hit_buf, part.len())?);
        }
        Ok(out)
    }
}

/// A shadow ray from just off `pos` to `target` (tmax 1: the segment).
pub(crate) fn offset_ray(pos: Vec3, normal: Vec3, target: Vec3, off: f32) -> GpuRay {
    let o = pos + normal * off;
    let d = target - o;
    GpuRay { origin: o.into(), tmax: 1.0, dir: d.into(), _pad: 0 }
}

/// Per texel: whether a ray from just off it toward a target meets nothing. `aim` gives a covered
/// texel's offset normal and target, or `None` where it does not face the target (false, as for
/// uncovered texels); one batch of rays on the adapter.
pub fn shadow_test(
    gpu: &GpuContext,
    tracer: &RayTracer,
    scene: &Scene,
    scene_gpu: &SceneGpu,
    aim: &dyn Fn(&Texel) -> Option<(Vec3, Vec3)>,
) -> Result<Vec<bool>> {
    let off = scene.visibility_offset();
    let facing: Vec<(usize, GpuRay)> = scene
        .atlas
        .texels
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let t = t.as_ref()?;
            let (n, target) = aim(t)?;
            Some((i, offset_ray(t.pos, n, target, off)))
        })
        .collect();
    let rays: Vec<GpuRay> = facing.iter().map(|(_, r)| *r).collect();
    let hits = tracer.trace(GpuScene { gpu, scene, scene_gpu }, &rays)?;
    let mut visible = vec![false; scene.atlas.texels.len()];
    for ((i, _), hit) in facing.iter().zip(&hits) {
        visible[*i] = hit.tri == NONE;
    }
    Ok(visible)
}
