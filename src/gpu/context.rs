//! The one place that makes the wgpu instance, adapter and device, plus small buffer and
//! pipeline helpers every stage uses.

use super::scene::SceneGpu;
use crate::error::{Error, Result};
use bytemuck::Pod;
use std::sync::{Arc, Mutex};

/// Environment variable naming the adapter to use (substring, case-insensitive).
pub const ADAPTER_ENV: &str = "GPU_REFLECT_ADAPTER";

/// Keeps Mesa's device-select layer (an implicit Vulkan layer that orders GPUs so the one driving
/// the display comes first) from asking for a Wayland compositor on a machine that has no display:
/// there libwayland prints "error: XDG_RUNTIME_DIR is invalid or not set in the environment." for
/// every instance, which reads like an error of ours. Without WAYLAND_DISPLAY or DISPLAY there is
/// no display GPU to prefer, so the layer is switched off (`NODEVICE_SELECT=1`, its documented
/// switch) unless the user set that variable; our own adapter choice (`--adapter`) is unchanged
/// and driver errors still reach the user. Done once, before the first instance.
pub fn headless_device_select() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let unset = |k: &str| std::env::var_os(k).is_none_or(|v| v.is_empty());
        if unset("WAYLAND_DISPLAY") && unset("DISPLAY") && std::env::var_os("NODEVICE_SELECT").is_none() {
            std::env::set_var("NODEVICE_SELECT", "1");
        }
    });
}

/// Least size of every storage buffer. A binding must hold at least one element of the array it
/// is bound to, so an empty buffer (a light that stores no photons, a chart with no queries) is
/// given room for one element of any shared struct (tests/shaders.rs checks each is smaller).
pub const MIN_STORAGE_BYTES: u64 = 256;

/// How to choose the adapter.
#[derive(Clone, Debug, Default)]
pub struct AdapterChoice {
    /// Substring of the adapter name; falls back to `GPU_REFLECT_ADAPTER`, then `WGPU_ADAPTER_NAME`.
    pub name: Option<String>,
    /// Most device memory gpu-reflect may hold (`--max-device-mib`), to behave like a smaller GPU.
    pub max_device_bytes: Option<u64>,
}

/// A device and queue with the adapter's description and the limits in force.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter says about itself.
    pub info: wgpu::AdapterInfo,
    /// The limits the device was created with.
    pub limits: wgpu::Limits,
    /// Layout of bind group 1 (the scene: BVH nodes, triangles, shading, the BVH's grid), shared by all tracing stages.
    pub scene_layout: wgpu::BindGroupLayout,
    errors: Arc<Mutex<Vec<String>>>,
    /// The device-memory cap in force (`AdapterChoice::max_device_bytes`).
    pub max_device_bytes: Option<u64>,
}

/// The kind of one binding in a bind group of a kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// A stage's parameters (a small struct, `var<storage, read>` in WGSL). Not a uniform
    /// buffer: lavapipe inlines uniform values into the shader and compiles and keeps a new
    /// variant for every distinct content as long as the pipeline lives, so a long run grew by
    /// about 0.75 MiB per photon trace (`tests/long_session.rs`).
    Params,
    /// A read-only storage buffer.
    Read,
    /// A read-write storage buffer.
    ReadWrite,
}

/// A compute pipeline with the layouts of its bind groups.
pub struct Kernel {
    /// The pipeline (for a stage that traces the scene: for a scene of one chunk per array).
    pub pipeline: wgpu::ComputePipeline,
    /// Bind group 0's layout (the stage's own buffers).
    pub layout: wgpu::BindGroupLayout,
    /// For a stage that traces the scene: its variant for any scene, compiled when first needed.
    large: Option<LargeScene>,
}

/// A scene stage's variant for a scene beyond one chunk per array (`scene_chunked.wgsl`).
struct LargeScene {
    label: String,
    source: String,
    entry: String,
    layout: wgpu::PipelineLayout,
    pipeline: std::sync::OnceLock<wgpu::ComputePipeline>,
}

fn bind_group_layout(device: &wgpu::Device, label: &str, slots: &[Slot]) -> wgpu::BindGroupLayout {
    let entries: Vec<wgpu::BindGroupLayoutEntry> = slots
        .iter()
        .enumerate()
        .map(|(i, s)| wgpu::BindGroupLayoutEntry {
            binding: i as u32,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match s {
                    Slot::Params => wgpu::BufferBindingType::Storage { read_only: true },
                    Slot::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Slot::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(label), entries: &entries })
}

fn no_adapter_help() -> String {
    "no Vulkan adapter found. On Debian/Ubuntu install Mesa's software driver (lavapipe): \
     `apt-get install -y mesa-vulkan-drivers`; on a workstation install your GPU's Vulkan driver. \
     WGPU_BACKEND selects another backend."
        .to_string()
}

impl GpuContext {
    /// All adapters of the backends in force (Vulkan unless `WGPU_BACKEND` says otherwise).
    pub fn adapters() -> Vec<wgpu::Adapter> {
        let instance = Self::instance();
        pollster::block_on(instance.enumerate_adapters(Self::backends()))
    }

    fn backends() -> wgpu::Backends {
        wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN)
    }

    fn instance() -> wgpu::Instance {
        headless_device_select();
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = Self::backends();
        wgpu::Instance::new(desc)
    }

    /// Opens a device on the chosen adapter with the adapter's full limits.
    pub fn new(choice: &AdapterChoice) -> Result<GpuContext> {
        let wanted = choice
            .name
            .clone()
            .or_else(|| std::env::var(ADAPTER_ENV).ok())
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok())
            .filter(|s| !s.is_empty());
        let instance = Self::instance();
        let adapters = pollster::block_on(instance.enumerate_adapters(Self::backends()));
        if adapters.is_empty() {
            return Err(Error::Gpu(no_adapter_help()));
        }
        let adapter = match &wanted {
            Some(name) => {
                let lower = name.to_lowercase();
                let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                adapters.into_iter().find(|a| a.get_info().name.to_lowercase().contains(&lower)).ok_or_else(
                    || Error::Gpu(format!("no adapter matches \"{name}\"; available: {names:?}")),
                )?
            }
            None => {
                // Prefer a discrete GPU, then integrated, then anything (lavapipe is `Cpu`).
                let rank = |a: &wgpu::Adapter| match a.get_info().device_type {
                    wgpu::DeviceType::DiscreteGpu => 0,
                    wgpu::DeviceType::IntegratedGpu => 1,
                    wgpu::DeviceType::VirtualGpu => 2,
                    wgpu::DeviceType::Cpu => 3,
                    wgpu::DeviceType::Other => 4,
                };
                adapters.into_iter().min_by_key(rank).ok_or_else(|| Error::Gpu(no_adapter_help()))?
            }
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("gpu-reflect"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| Error::Gpu(format!("adapter \"{}\": could not open a device: {e}", info.name)))?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            log::error!("wgpu: {e}");
            sink.lock().expect("error sink").push(e.to_string());
        }));
        let lost_name = info.name.clone();
        let lost_sink = errors.clone();
        device.set_device_lost_callback(move |reason, msg| {
            log::error!("GPU device on adapter \"{lost_name}\" was lost ({reason:?}): {msg}");
            lost_sink.lock().expect("error sink").push(format!("the device was lost ({reason:?}): {msg}"));
        });
        let scene_layout = bind_group_layout(&device, "scene", &[Slot::Read; super::scene::SCENE_BINDINGS]);
        Ok(GpuContext {
            device,
            queue,
            info,
            limits,
            scene_layout,
            errors,
            max_device_bytes: choice.max_device_bytes,
        })
    }

    /// Fails with the first device error recorded since the last check.
    pub fn check(&self) -> Result<()> {
        let mut errors = self.errors.lock().expect("error sink");
        if errors.is_empty() {
            Ok(())
        } else {
            let all = errors.join("; ");
            errors.clear();
            Err(Error::Gpu(format!("adapter \"{}\": {all}", self.info.name)))
        }
    }

    /// A one-line description: adapter, backend, type, driver.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?}, driver {} {})",
            self.info.name, self.info.backend, self.info.device_type, self.info.driver, self.info.driver_info
        )
    }

    /// Builds a compute kernel from `module`'s entry `entry`, with group 0 as `slots` and, where
    /// `scene` is set, group 1 as the scene.
    pub fn kernel(
        &self,
        label: &str,
        module: &wgpu::ShaderModule,
        entry: &str,
        slots: &[Slot],
        scene: bool,
    ) -> Result<Kernel> {
        let mut k = self.kernels(label, module, &[entry], slots, scene)?;
        Ok(k.remove(0))
    }

    /// Builds several kernels of one module that share one group-0 layout, so one bind group
    /// serves them all.
    pub fn kernels(
        &self,
        label: &str,
        module: &wgpu::ShaderModule,
        entries: &[&str],
        slots: &[Slot],
        scene: bool,
    ) -> Result<Vec<Kernel>> {
        let layout = bind_group_layout(&self.device, label, slots);
        let mut groups = vec![Some(&layout)];
        if scene {
            groups.push(Some(&self.scene_layout));
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let pl = self.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &groups,
            immediate_size: 0,
        });
        let pipelines: Vec<wgpu::ComputePipeline> = entries
            .iter()
            .map(|entry| {
                self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(label),
                    layout: Some(&pl),
                    module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            })
            .collect();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("kernel {label} {entries:?}: {e}")));
        }
        Ok(pipelines
            .into_iter()
            .map(|pipeline| Kernel { pipeline, layout: layout.clone(), large: None })
            .collect())
    }

    /// A stage that traces the scene: `stage` (its WGSL, after common.wgsl and bvh.wgsl), with
    /// entry point `entry` and group-0 `slots`. Compiled for scenes of one chunk per array; the
    /// variant for larger scenes is compiled when [`GpuContext::scene_pipeline`] first needs it.
    pub fn scene_kernel(&self, label: &str, stage: &str, entry: &str, slots: &[Slot]) -> Result<Kernel> {
        use super::shaders::{BVH, COMMON, SCENE_CHUNKED, SCENE_ONE};
        let module = self.module(label, &[COMMON, BVH, SCENE_ONE, stage])?;
        let mut kernel = self.kernel(label, &module, entry, slots, true)?;
        let layout = self.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &[Some(&kernel.layout), Some(&self.scene_layout)],
            immediate_size: 0,
        });
        kernel.large = Some(LargeScene {
            label: format!("{label} (large scene)"),
            source: [COMMON, BVH, SCENE_CHUNKED, stage].concat(),
            entry: entry.to_string(),
            layout,
            pipeline: std::sync::OnceLock::new(),
        });
        Ok(kernel)
    }

    /// The pipeline of scene stage `kernel` for `scene`: the one-chunk variant, or (compiled
    /// once) the one for any scene.
    pub fn scene_pipeline<'k>(
        &self,
        kernel: &'k Kernel,
        scene: &SceneGpu,
    ) -> Result<&'k wgpu::ComputePipeline> {
        let Some(large) = kernel.large.as_ref().filter(|_| scene.chunked) else {
            return Ok(&kernel.pipeline);
        };
        if let Some(p) = large.pipeline.get() {
            return Ok(p);
        }
        let module = self.module(&large.label, &[&large.source])?;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&large.label),
            layout: Some(&large.layout),
            module: &module,
            entry_point: Some(&large.entry),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("kernel {}: {e}", large.label)));
        }
        Ok(large.pipeline.get_or_init(|| pipeline))
    }

    /// Records one dispatch of scene stage `kernel` over `scene` (bind group 1) with its own
    /// bind group `group`.
    pub fn dispatch_scene(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        kernel: &Kernel,
        group: &wgpu::BindGroup,
        scene: &SceneGpu,
        threads: u32,
        wg: u32,
    ) -> Result<()> {
        let pipeline = self.scene_pipeline(kernel, scene)?;
        let mut pass =
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.set_bind_group(1, &scene.bind_group, &[]);
        let (x, y) = self.grid_of(threads, wg);
        pass.dispatch_workgroups(x, y, 1);
        Ok(())
    }

    /// Compiles a WGSL module made of `parts` joined in order (common code first).
    pub fn module(&self, label: &str, parts: &[&str]) -> Result<wgpu::ShaderModule> {
        let source = parts.concat();
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("shader {label}: {e}")));
        }
        Ok(module)
    }

    /// A bind group for group 0 of `kernel` over `buffers` in binding order.
    pub fn bind(&self, kernel: &Kernel, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &kernel.layout,
            entries: &entries,
        })
    }

    /// Largest storage buffer one binding can hold on this adapter, in bytes.
    pub fn max_binding(&self) -> u64 {
        self.limits.max_storage_buffer_binding_size.min(self.limits.max_buffer_size)
    }

    /// Device memory held by live allocations, where the backend reports it (Vulkan does).
    pub fn device_bytes(&self) -> Option<u64> {
        self.device.generate_allocator_report().map(|r| r.total_allocated_bytes)
    }

    fn check_binding(&self, label: &str, bytes: u64) -> Result<()> {
        if let Some(cap) = self.max_device_bytes {
            // Buffers dropped since the last submission are freed once the device is polled.
            let _ = self.device.poll(wgpu::PollType::Poll);
            let used = self.device_bytes().unwrap_or(0);
            if used + bytes > cap {
                return Err(Error::Limits(format!(
                    "buffer \"{label}\" needs {:.1} MiB with {:.1} MiB already in use, beyond the device-memory cap of {:.1} MiB (--max-device-mib); raise the cap or use fewer photons (--photons) or a smaller texture",
                    bytes as f64 / 1048576.0,
                    used as f64 / 1048576.0,
                    cap as f64 / 1048576.0
                )));
            }
        }
        let max = self.max_binding();
        if bytes > max {
            return Err(Error::Limits(format!(
                "buffer \"{label}\" needs {:.1} MiB but adapter \"{}\" binds at most {:.1} MiB",
                bytes as f64 / 1048576.0,
                self.info.name,
                max as f64 / 1048576.0
            )));
        }
        Ok(())
    }

    /// A storage buffer holding `data` (at least [`MIN_STORAGE_BYTES`], so empty inputs still
    /// bind).
    pub fn storage<T: Pod>(&self, label: &str, data: &[T]) -> Result<wgpu::Buffer> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        self.check_binding(label, bytes.len() as u64)?;
        if bytes.len() < MIN_STORAGE_BYTES as usize {
            let mut padded = bytes.to_vec();
            padded.resize(MIN_STORAGE_BYTES as usize, 0);
            return Ok(self.buffer_init(label, &padded));
        }
        Ok(self.buffer_init(label, bytes))
    }

    // Buffers are created unmapped and filled through the queue: `create_buffer_init` maps at
    // creation, which panics on a lost device; this way a lost device is an error at the next
    // submission instead.
    fn buffer_init(&self, label: &str, bytes: &[u8]) -> wgpu::Buffer {
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: (bytes.len() as u64).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.write_padded(&buffer, bytes);
        buffer
    }

    fn write_padded(&self, buffer: &wgpu::Buffer, bytes: &[u8]) {
        if bytes.len().is_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT as usize) {
            self.queue.write_buffer(buffer, 0, bytes);
        } else {
            let mut padded = bytes.to_vec();
            padded.resize(bytes.len().next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT as usize), 0);
            self.queue.write_buffer(buffer, 0, &padded);
        }
    }

    /// A zero-filled storage buffer of `bytes` bytes (at least [`MIN_STORAGE_BYTES`]).
    pub fn storage_zeroed(&self, label: &str, bytes: u64) -> Result<wgpu::Buffer> {
        let bytes = bytes.max(MIN_STORAGE_BYTES).next_multiple_of(4);
        self.check_binding(label, bytes)?;
        Ok(self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        }))
    }

    /// The parameters buffer of one dispatch, holding `value` (bound as [`Slot::Params`]).
    pub fn uniform<T: Pod>(&self, label: &str, value: &T) -> wgpu::Buffer {
        let bytes = bytemuck::bytes_of(value);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: (bytes.len() as u64).next_multiple_of(16),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.write_padded(&buffer, bytes);
        buffer
    }

    /// Records one dispatch of `kernel` over `threads` invocations (`wg` per workgroup).
    pub fn dispatch(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        kernel: &Kernel,
        groups: &[&wgpu::BindGroup],
        threads: u32,
        wg: u32,
    ) {
        let mut pass =
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
        self.dispatch_in(&mut pass, kernel, groups, threads, wg);
    }

    /// Records one dispatch into an open compute pass: dispatches that share a pass save the
    /// pass's cost (about a millisecond each on lavapipe), and the device orders them as recorded.
    pub fn dispatch_in(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        kernel: &Kernel,
        groups: &[&wgpu::BindGroup],
        threads: u32,
        wg: u32,
    ) {
        pass.set_pipeline(&kernel.pipeline);
        for (i, g) in groups.iter().enumerate() {
            pass.set_bind_group(i as u32, *g, &[]);
        }
        let (x, y) = self.grid_of(threads, wg);
        pass.dispatch_workgroups(x, y, 1);
    }

    /// A compute pass on `encoder`.
    pub fn pass<'e>(&self, encoder: &'e mut wgpu::CommandEncoder) -> wgpu::ComputePass<'e> {
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None })
    }

    /// The workgroups `dispatch` launches for `threads` invocations, `wg` per workgroup: large
    /// 1-D launches are folded into 2-D grids, and shaders rebuild the index from
    /// num_workgroups.
    fn grid_of(&self, threads: u32, wg: u32) -> (u32, u32) {
        let n = threads.div_ceil(wg).max(1);
        let max = self.limits.max_compute_workgroups_per_dimension;
        if n <= max {
            (n, 1)
        } else {
            (max, n.div_ceil(max))
        }
    }

    /// How many workgroups `dispatch` launches for `threads` invocations, `wg` per workgroup.
    pub fn workgroups(&self, threads: u32, wg: u32) -> u32 {
        let (x, y) = self.grid_of(threads, wg);
        x * y
    }

    /// A new command encoder.
    pub fn encoder(&self) -> wgpu::CommandEncoder {
        self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None })
    }

    /// Submits `encoder` and waits until the device is idle.
    pub fn submit_wait(&self, encoder: wgpu::CommandEncoder) -> Result<()> {
        self.queue.submit([encoder.finish()]);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("adapter \"{}\": {e}", self.info.name)))?;
        self.check()
    }

    /// Lets the device free what was dropped and flush what was written since the last submit
    /// (wgpu does both at a submit): stages that ran on the host leave their device buffers
    /// held until then.
    pub fn settle(&self) -> Result<()> {
        self.submit_wait(self.encoder())
    }

    /// Copies the first `count` elements of `buffer` back to the host.
    pub fn read<T: Pod>(&self, buffer: &wgpu::Buffer, count: usize) -> Result<Vec<T>> {
        Ok(self.read_many(&[(buffer, count)])?.pop().unwrap_or_default())
    }

    /// Copies the first `count` elements of each buffer back to the host, through one staging
    /// buffer and one submit.
    pub fn read_many<T: Pod>(&self, buffers: &[(&wgpu::Buffer, usize)]) -> Result<Vec<Vec<T>>> {
        let size = std::mem::size_of::<T>() as u64;
        let mut at = Vec::with_capacity(buffers.len());
        let mut total = 0u64;
        for (_, count) in buffers {
            at.push(total);
            total += (*count as u64 * size).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT);
        }
        if total == 0 {
            return Ok(buffers.iter().map(|_| Vec::new()).collect());
        }
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: total,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self.encoder();
        for ((buffer, count), &offset) in buffers.iter().zip(&at) {
            let bytes = *count as u64 * size;
            if bytes > 0 {
                encoder.copy_buffer_to_buffer(buffer, 0, &staging, offset, bytes);
            }
        }
        self.submit_wait(encoder)?;
        let slice = staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("adapter \"{}\": {e}", self.info.name)))?;
        rx.recv()
            .map_err(|_| Error::Gpu("read-back was cancelled".into()))?
            .map_err(|e| Error::Gpu(format!("adapter \"{}\": map failed: {e}", self.info.name)))?;
        let view = slice.get_mapped_range().map_err(|e| Error::Gpu(format!("mapped range: {e}")))?;
        let out = buffers
            .iter()
            .zip(&at)
            .map(|((_, count), &offset)| {
                let bytes = &view[offset as usize..(offset + *count as u64 * size) as usize];
                bytemuck::pod_collect_to_vec(bytes)
            })
            .collect();
        drop(view);
        staging.unmap();
        Ok(out)
    }
}
