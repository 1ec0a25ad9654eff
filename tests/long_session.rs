//! A long session: the library's `estimate` called 100 times in one process keeps host and
//! device memory flat and gives bit-identical maps every time. (Its own test binary, so that no
//! other test allocates in the process while it measures.)

mod common;

use gpu_reflect::capture::Capture;
use gpu_reflect::inverse::estimate::{self, EstimateOptions, LightChoice, Method};
use std::path::Path;

/// Resident set size of this process, bytes.
fn rss() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS in /proc/self/status");
    kb * 1024
}

#[test]
fn estimate_100_times_in_one_process_keeps_memory_flat_and_maps_identical() {
    let gpu = common::gpu();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("long-session");
    let _ = std::fs::remove_dir_all(&dir);
    common::write_small_fold(&dir);
    let cap = Capture::load(&dir).unwrap();
    let scene = estimate::load_scene(&cap).unwrap();
    let mut eopts =
        EstimateOptions { method: Method::Photon, lights: LightChoice::All, ..Default::default() };
    eopts.photon.iterations = 2;
    eopts.photon.photons.photons = 20_000;
    let device = || gpu.device.generate_allocator_report().map(|r| r.total_reserved_bytes);
    let mut first_maps = None;
    let (mut at10, mut dev10) = (0, None);
    for k in 1..=100 {
        let outcome = estimate::run(&gpu, &cap, &scene, &eopts, |_| {}).unwrap();
        let maps = outcome.final_estimate().maps.texels.clone();
        let bits: Vec<u32> = bytemuck::cast_slice::<_, u32>(&maps).to_vec();
        match &first_maps {
            None => first_maps = Some(bits),
            Some(f) => assert!(f == &bits, "call {k}: the maps differ from the first call's"),
        }
        drop(outcome);
        if k % 10 == 0 {
            eprintln!("call {k}: RSS {} KiB", rss() >> 10);
        }
        if k == 10 {
            (at10, dev10) = (rss(), device());
        }
    }
    let (at100, dev100) = (rss(), device());
    eprintln!(
        "host RSS after 10 calls {} MiB, after 100 {} MiB; device {dev10:?} → {dev100:?} bytes",
        at10 >> 20,
        at100 >> 20
    );
    let grew = at100 as f64 / at10 as f64 - 1.0;
    assert!(
        grew <= 0.05,
        "host RSS grew {:.1}% from the 10th to the 100th call ({at10} → {at100} bytes)",
        grew * 100.0
    );
    if let (Some(a), Some(b)) = (dev10, dev100) {
        let grew = b as f64 / a.max(1) as f64 - 1.0;
        assert!(grew <= 0.05, "device memory grew {:.1}% ({a} → {b} bytes)", grew * 100.0);
    } else {
        eprintln!("the adapter gives no allocator report; device memory not measured");
    }
}
