//! `shade_direct.wgsl`: camera rays, exact direct light and per-pixel gather queries.

use super::context::{Kernel, Slot};
use super::{shaders, GpuContext, GpuScene};
use crate::capture::Emitter;
use crate::error::Result;
use crate::model::layout::{GatherQuery, ShadeParams};
use crate::scene::camera::Frame;
use crate::scene::Scene;

/// The direct-shading kernel.
pub struct DirectShader {
    kernel: Kernel,
}

/// Buffers of one shaded view: direct radiance (vec4 per pixel) and gather queries.
pub struct ShadedView {
    /// Direct radiance per pixel.
    pub direct: wgpu::Buffer,
    /// A gather query per pixel (`texel == NONE` where the pixel sees no front surface).
    pub queries: wgpu::Buffer,
    /// Pixels.
    pub count: u32,
}

/// The uniforms of one view and light (shared with the CPU reference).
pub fn shade_params(scene: &Scene, frame: &Frame, light: &Emitter) -> ShadeParams {
    let (step_x, step_y, dir0) = frame.ray_steps();
    let (light_pos, intensity) = light.gpu();
    ShadeParams {
        origin: frame.origin.extend(0.0).into(),
        step_x: step_x.extend(0.0).into(),
        step_y: step_y.extend(0.0).into(),
        dir0: dir0.extend(0.0).into(),
        light_pos,
        intensity,
        width: frame.width,
        height: frame.height,
        tex_w: scene.tex_w(),
        tex_h: scene.tex_h(),
        eps: scene.eps,
        ..Default::default()
    }
}

impl DirectShader {
    /// Compiles the stage.
    pub fn new(gpu: &GpuContext) -> Result<DirectShader> {
        let kernel = gpu.scene_kernel(
            "shade_direct",
            shaders::SHADE_DIRECT,
            "main",
            &[Slot::Params, Slot::Read, Slot::ReadWrite, Slot::ReadWrite],
        )?;
        Ok(DirectShader { kernel })
    }

    /// Shades one view under one light; records into `enc`.
    pub fn record(
        &self,
        on: GpuScene,
        enc: &mut wgpu::CommandEncoder,
        params: &wgpu::Buffer,
        frame: &Frame,
        light: &Emitter,
    ) -> Result<ShadedView> {
        let GpuScene { gpu, scene, scene_gpu } = on;
        let count = frame.width * frame.height;
        let uniform = gpu.uniform("shade params", &shade_params(scene, frame, light));
        let direct = gpu.storage_zeroed("direct", count as u64 * 16)?;
        let queries =
            gpu.storage_zeroed("queries", count as u64 * std::mem::size_of::<GatherQuery>() as u64)?;
        let group = gpu.bind(&self.kernel, &[&uniform, params, &direct, &queries]);
        gpu.dispatch_scene(enc, &self.kernel, &group, scene_gpu, count, super::WORKGROUP)?;
        Ok(ShadedView { direct, queries, count })
    }
}
