//! `trace_rays.wgsl`: closest hits of a ray batch (BVH tests and benchmarks).

use super::context::{Kernel, Slot};
use super::scene::SceneGpu;
use super::{shaders, GpuContext};
use crate::error::Result;
use crate::model::layout::{GpuHit, GpuRay, TraceParams};

/// The ray-batch kernel.
pub struct RayTracer {
    kernel: Kernel,
}

impl RayTracer {
    /// Compiles the stage.
    pub fn new(gpu: &GpuContext) -> Result<RayTracer> {
        let module = gpu.module("trace_rays", &[shaders::COMMON, shaders::BVH, shaders::TRACE_RAYS])?;
        let kernel =
            gpu.kernel("trace_rays", &module, "main", &[Slot::Params, Slot::Read, Slot::ReadWrite], true)?;
        Ok(RayTracer { kernel })
    }

    /// Traces `rays` and reads the hits back, in chunks that fit one binding.
    pub fn trace(&self, gpu: &GpuContext, scene: &SceneGpu, rays: &[GpuRay]) -> Result<Vec<GpuHit>> {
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
            gpu.dispatch(
                &mut enc,
                &self.kernel,
                &[&group, &scene.bind_group],
                part.len() as u32,
                super::WORKGROUP,
            );
            gpu.submit_wait(enc)?;
            out.extend(gpu.read::<GpuHit>(&hit_buf, part.len())?);
        }
        Ok(out)
    }
}
