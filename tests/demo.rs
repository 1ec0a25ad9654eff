//! The demo's claim, at its quick settings: re-rendering the path-traced fold with photon-mapped
//! interreflection beats the local (direct-only) model on both Table-1 figures.

mod common;

#[test]
fn demo_global_beats_local_on_both_table1_figures() {
    let gpu = common::gpu();
    let out = std::env::temp_dir().join(format!("gpu-reflect-demo-{}", std::process::id()));
    let r = gpu_reflect::demo::run(&gpu, &out, true).unwrap();
    assert_eq!(r.shots, 60);
    assert!(out.join("report.json").is_file() && out.join("capture/capture.json").is_file());
    assert!(
        r.global.average.abs() < r.local.average.abs(),
        "average: global {} vs local {}",
        r.global.average,
        r.local.average
    );
    assert!(
        r.global.variance < r.local.variance,
        "variance: global {} vs local {}",
        r.global.variance,
        r.local.variance
    );
    assert!(r.global.rel_rmse < 0.12, "global relative RMSE {:.1}%", r.global.rel_rmse * 100.0);
    let _ = std::fs::remove_dir_all(&out);
}
