//! `gpu-reflect info`: Print the adapter, driver, backend, device type and the limits gpu-reflect
//! relies on.

use anyhow::Result;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    let Args { json } = args;
    let gpu = GpuContext::new(choice)?;
    let i = &gpu.info;
    let l = &gpu.limits;
    if json {
        let adapters: Vec<String> = GpuContext::adapters().iter().map(|a| a.get_info().name).collect();
        let v = serde_json::json!({
            "adapter": i.name,
            "backend": format!("{:?}", i.backend),
            "device_type": format!("{:?}", i.device_type),
            "driver": i.driver,
            "driver_info": i.driver_info,
            "max_storage_buffer_binding_size": l.max_storage_buffer_binding_size,
            "max_buffer_size": l.max_buffer_size,
            "max_storage_buffers_per_shader_stage": l.max_storage_buffers_per_shader_stage,
            "max_compute_workgroup_storage_size": l.max_compute_workgroup_storage_size,
            "max_compute_invocations_per_workgroup": l.max_compute_invocations_per_workgroup,
            "max_compute_workgroups_per_dimension": l.max_compute_workgroups_per_dimension,
            "adapters": adapters,
        });
        super::print_json("gpu-reflect/info@1", &v, None, Some(gpu.describe()))?;
        return Ok(());
    }
    say!("adapter:      {}", i.name);
    say!("backend:      {:?}", i.backend);
    say!("device type:  {:?}", i.device_type);
    say!("driver:       {} ({})", i.driver, i.driver_info);
    say!("max storage buffer binding: {} MiB", l.max_storage_buffer_binding_size >> 20);
    say!("max buffer size:            {} MiB", l.max_buffer_size >> 20);
    say!("max storage buffers/stage:  {}", l.max_storage_buffers_per_shader_stage);
    say!("max workgroup storage:      {} KiB", l.max_compute_workgroup_storage_size >> 10);
    say!("max invocations/workgroup:  {}", l.max_compute_invocations_per_workgroup);
    say!("max workgroups/dimension:   {}", l.max_compute_workgroups_per_dimension);
    let others: Vec<String> = GpuContext::adapters().iter().map(|a| a.get_info().name).collect();
    say!("adapters:     {others:?}");
    Ok(())
}
