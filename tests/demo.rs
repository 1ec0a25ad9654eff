//! The demo's claim, at its quick settings: Method III beats Methods I and II on both Table-1
//! figures (relit vs path-traced images under held-out lights).

mod common;

#[test]
fn demo_method_three_beats_one_and_two_on_both_table1_figures() {
    let gpu = common::gpu();
    let out = std::env::temp_dir().join(format!("gpu-reflect-demo-{}", std::process::id()));
    let r = gpu_reflect::demo::run(&gpu, &out, &gpu_reflect::demo::DemoOptions::new(true)).unwrap();
    for f in [
        "report.json",
        "capture/capture.json",
        "estimate/report.json",
        "estimate/residuals.png",
        "fold_profile_R.png",
    ] {
        assert!(out.join(f).is_file(), "demo did not write {f}");
    }
    assert_eq!(r.methods.len(), 3);
    let (one, two, three) = (&r.methods[0].relit, &r.methods[1].relit, &r.methods[2].relit);
    eprintln!("Table 1: I {one:?}\n II {two:?}\n III {three:?}");
    for (name, other) in [("I", one), ("II", two)] {
        assert!(
            three.average.abs() < other.average.abs(),
            "average: III {} vs {name} {}",
            three.average,
            other.average
        );
        assert!(
            three.variance < other.variance,
            "variance: III {} vs {name} {}",
            three.variance,
            other.variance
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
