//! `bench --scale` in its smallest setting, as CI runs it: every axis grows, each point is its own
//! estimate process with its time and peak memory, and the growth exponents are fitted.

use std::process::Command;

#[test]
fn bench_scale_small_measures_every_axis() {
    let out = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["-q", "bench", "--scale", "small", "--json"])
        .output()
        .expect("gpu-reflect runs");
    assert!(out.status.success(), "bench --scale failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["format"], "gpu-reflect/bench-scale@1");
    let points = v["points"].as_array().expect("points");
    for axis in ["texels", "triangles", "shots", "pixels"] {
        let own: Vec<&serde_json::Value> = points.iter().filter(|p| p["axis"] == axis).collect();
        assert_eq!(own.len(), 2, "{axis}: {own:?}");
        assert!(own[1]["size"].as_u64() > own[0]["size"].as_u64(), "{axis} does not grow: {own:?}");
        for p in &own {
            assert!(p["wall_s"].as_f64().unwrap() > 0.0 && p["peak_host_bytes"].as_u64().unwrap() > 0, "{p}");
        }
    }
    // Four times the texels, or twice the shots, hold more memory: the measure sees the work.
    let peak = |axis: &str, i: usize| {
        points.iter().filter(|p| p["axis"] == axis).nth(i).unwrap()["peak_host_bytes"].as_u64().unwrap()
    };
    assert!(peak("texels", 1) > peak("texels", 0), "{points:?}");
    assert!(peak("shots", 1) > peak("shots", 0), "{points:?}");
    assert_eq!(v["exponents"].as_array().map(Vec::len), Some(4));
}
