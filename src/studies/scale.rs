//! `bench --scale`: how an estimate's time and memory grow with the capture. One synthetic
//! ball (the real capture's look-alike: one view, 64 lights) is grown along one axis at a time —
//! texels, triangles, views (the same photographs under more camera names) and image pixels —
//! and each point runs `gpu-reflect estimate` as its own process, for a fixed work (the planner's
//! lights, one Method III iteration of a fixed photon count: the ball is convex, so the run stops
//! after it; the other axes at [`ScaleOptions::base_texels`]), timed
//! by the wall clock and measured by the child's peak resident memory (`wait4`). Each axis gets
//! the fitted growth exponents of time and memory (least squares of the logarithms). The images
//! are path-traced at 1 sample per pixel: the figures are for timing, not accuracy.

use crate::capture::mesh::Mesh;
use crate::error::{Error, Result};
use crate::truth::synth::{self, SynthOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The sizes each axis runs at.
#[derive(Clone, Debug)]
pub struct ScaleOptions {
    /// Texels per side.
    pub texels: Vec<u32>,
    /// Rings (and segments) of the ball's hemisphere mesh: 2·n² triangles.
    pub rings: Vec<u32>,
    /// Views (copies of the camera with all its shots).
    pub views: Vec<u32>,
    /// Image side in pixels.
    pub pixels: Vec<u32>,
    /// Texels per side where the texels are not the axis.
    pub base_texels: u32,
    /// Photon paths per light of the one iteration.
    pub photons: u32,
    /// The adapter the estimates run on (`--adapter`; `None`: the default choice).
    pub adapter: Option<String>,
}

impl ScaleOptions {
    /// The smallest setting (CI): two points per axis.
    pub fn small() -> ScaleOptions {
        ScaleOptions {
            texels: vec![32, 64],
            rings: vec![32, 64],
            views: vec![1, 2],
            pixels: vec![32, 64],
            base_texels: 64,
            photons: 50_000,
            adapter: None,
        }
    }

    /// The table of the benchmarks page.
    pub fn full() -> ScaleOptions {
        ScaleOptions {
            texels: vec![128, 256, 512, 1024, 2048],
            rings: vec![64, 128, 256, 512, 1024],
            views: vec![1, 5, 20],
            pixels: vec![192, 384, 768],
            base_texels: 256,
            photons: 1_000_000,
            adapter: None,
        }
    }
}

/// One run.
#[derive(Clone, Debug, Serialize)]
pub struct ScalePoint {
    /// `texels`, `triangles`, `shots` or `pixels`.
    pub axis: &'static str,
    /// The size along it (texels, triangles, shots, pixels per image).
    pub size: u64,
    /// Wall time of the estimate, seconds.
    pub wall_s: f64,
    /// The estimate's peak resident host memory, bytes (on lavapipe the device's buffers live
    /// there too).
    pub peak_host_bytes: u64,
    /// Most device bytes its photon maps and gather queries held (report.json).
    pub device_bytes: u64,
}

/// The points, and per axis the growth exponents of time and of peak memory.
#[derive(Clone, Debug, Serialize)]
pub struct ScaleReport {
    /// Every run, axis by axis.
    pub points: Vec<ScalePoint>,
    /// Per axis: (its name, time ∝ size^a, memory ∝ size^b).
    pub exponents: Vec<(&'static str, f64, f64)>,
}

/// Slope of log y against log x (0 with fewer than two points).
pub fn growth_exponent(points: &[(f64, f64)]) -> f64 {
    let p: Vec<(f64, f64)> =
        points.iter().filter(|(x, y)| *x > 0.0 && *y > 0.0).map(|(x, y)| (x.ln(), y.ln())).collect();
    if p.len() < 2 {
        return 0.0;
    }
    let n = p.len() as f64;
    let (mx, my) = (p.iter().map(|q| q.0).sum::<f64>() / n, p.iter().map(|q| q.1).sum::<f64>() / n);
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

/// Runs every axis of `opts` with the binary `exe` in `work` (left there).
pub fn run(
    exe: &Path,
    work: &Path,
    opts: &ScaleOptions,
    mut progress: impl FnMut(&str),
) -> Result<ScaleReport> {
    std::fs::create_dir_all(work).map_err(|e| Error::io(work, e))?;
    let base_px = opts.pixels[0];
    let mut images: Vec<(u32, PathBuf)> = Vec::new();
    let mut capture_at = |px: u32, progress: &mut dyn FnMut(&str)| -> Result<PathBuf> {
        if let Some((_, d)) = images.iter().find(|(p, _)| *p == px) {
            return Ok(d.clone());
        }
        let dir = work.join(format!("ball-{px}px"));
        progress(&format!("synthesising the ball at {px}² pixels, 1 sample per pixel"));
        let so = SynthOptions { size: 64, image: px, spp: 1, ..Default::default() };
        synth::write_capture("ball", &dir, &so, |_, _| {})?;
        images.push((px, dir.clone()));
        Ok(dir)
    };
    let mut points = Vec::new();
    let mut exponents = Vec::new();
    let axes: [(&'static str, Vec<u32>); 4] = [
        ("texels", opts.texels.clone()),
        ("triangles", opts.rings.clone()),
        ("shots", opts.views.clone()),
        ("pixels", opts.pixels.clone()),
    ];
    for (axis, sizes) in axes {
        let mut own = Vec::new();
        for &v in &sizes {
            let px = if axis == "pixels" { v } else { base_px };
            let source = capture_at(px, &mut progress)?;
            let dir = work.join(format!("{axis}-{v}"));
            let size = derive(&source, &dir, axis, v, opts.base_texels)?;
            progress(&format!("{axis} {size}: estimating"));
            let out = work.join(format!("{axis}-{v}-estimate"));
            let point = estimate_point(exe, (&dir, &out), opts, axis, size)?;
            progress(&format!(
                "{axis} {size}: {:.1} s, peak host {:.0} MiB, device {:.0} MiB",
                point.wall_s,
                point.peak_host_bytes as f64 / 1048576.0,
                point.device_bytes as f64 / 1048576.0
            ));
            own.push(point);
        }
        let t: Vec<(f64, f64)> = own.iter().map(|p| (p.size as f64, p.wall_s)).collect();
        let m: Vec<(f64, f64)> = own.iter().map(|p| (p.size as f64, p.peak_host_bytes as f64)).collect();
        exponents.push((axis, growth_exponent(&t), growth_exponent(&m)));
        points.extend(own);
    }
    Ok(ScaleReport { points, exponents })
}

/// A capture in `dir` from `source` grown to `v` along `axis`; returns the size it counts.
fn derive(source: &Path, dir: &Path, axis: &str, v: u32, base_texels: u32) -> Result<u64> {
    let json_path = source.join("capture.json");
    let text = std::fs::read_to_string(&json_path).map_err(|e| Error::io(&json_path, e))?;
    let mut desc: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Error::invalid(&json_path, e.to_string()))?;
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let link = |name: &str| -> Result<()> {
        let (from, to) =
            (source.join(name).canonicalize().map_err(|e| Error::io(source, e))?, dir.join(name));
        std::os::unix::fs::symlink(&from, &to).map_err(|e| Error::io(&to, e))
    };
    link("images")?;
    let shots = desc["shots"].as_array().map_or(0, Vec::len) as u64;
    let mut size = shots;
    let texels = if axis == "texels" { v } else { base_texels };
    desc["texture"] = serde_json::json!({ "width": texels, "height": texels });
    match axis {
        "triangles" => {
            let mesh = synth::hemisphere(synth::BALL_RADIUS, v, v);
            size = mesh.triangles.len() as u64;
            write_mesh(&mesh, &dir.join("mesh.obj"))?;
        }
        _ => link("mesh.obj")?,
    }
    match axis {
        "texels" => size = texels as u64 * texels as u64,
        "pixels" => size = v as u64 * v as u64,
        "shots" => {
            // The same camera under `v` names, each with every shot.
            let cameras = desc["cameras"].as_object().cloned().unwrap_or_default();
            let (name, cam) = cameras.iter().next().ok_or_else(|| Error::invalid(&json_path, "no camera"))?;
            let mut all = serde_json::Map::new();
            let mut all_shots = Vec::new();
            for k in 0..v {
                let n = format!("{name}-{k}");
                all.insert(n.clone(), cam.clone());
                for s in desc["shots"].as_array().cloned().unwrap_or_default() {
                    let mut s = s;
                    s["camera"] = serde_json::Value::String(n.clone());
                    all_shots.push(s);
                }
            }
            size = all_shots.len() as u64;
            desc["cameras"] = serde_json::Value::Object(all);
            desc["shots"] = serde_json::Value::Array(all_shots);
        }
        _ => {}
    }
    if let Some(t) = desc.as_object_mut() {
        t.remove("truth");
    }
    let out = dir.join("capture.json");
    std::fs::write(&out, serde_json::to_string_pretty(&desc).unwrap_or_default())
        .map_err(|e| Error::io(&out, e))?;
    Ok(size)
}

fn write_mesh(mesh: &Mesh, path: &Path) -> Result<()> {
    use std::fmt::Write;
    let mut s = String::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            let _ = writeln!(
                s,
                "v {} {} {}\nvt {} {}\nvn {} {} {}",
                t.p[k].x, t.p[k].y, t.p[k].z, t.uv[k].x, t.uv[k].y, t.n[k].x, t.n[k].y, t.n[k].z
            );
        }
    }
    for i in 0..mesh.triangles.len() {
        let b = 3 * i + 1;
        let _ = writeln!(s, "f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}", b, b + 1, b + 2);
    }
    std::fs::write(path, s).map_err(|e| Error::io(path, e))
}

/// Runs the estimate of `capture` in a child process and measures it.
fn estimate_point(
    exe: &Path,
    (capture, out): (&Path, &Path),
    opts: &ScaleOptions,
    axis: &'static str,
    size: u64,
) -> Result<ScalePoint> {
    let t = Instant::now();
    let mut command = std::process::Command::new(exe);
    if let Some(a) = &opts.adapter {
        command.args(["--adapter", a]);
    }
    let child = command
        .arg("-q")
        .arg("estimate")
        .arg(capture)
        .arg("--out")
        .arg(out)
        .args(["--lights", "plan", "--iterations", "1", "--stop-window", "0", "--material-lights", "0"])
        .args(["--photons", &opts.photons.to_string()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| Error::io(exe, e))?;
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: `rusage` is plain data that wait4 fills; `pid` is our own child, waited for once.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let waited = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    let wall_s = t.elapsed().as_secs_f64();
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    if waited != pid || !libc::WIFEXITED(status) || libc::WEXITSTATUS(status) != 0 {
        return Err(Error::Argument(format!(
            "bench --scale: the estimate of {} failed: {}",
            capture.display(),
            stderr.trim()
        )));
    }
    let report_path = out.join("report.json");
    let report: serde_json::Value = std::fs::read_to_string(&report_path)
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .ok_or_else(|| Error::invalid(&report_path, "no readable report.json"))?;
    let device_bytes = report["iterations"]
        .as_array()
        .map_or(0, |its| its.iter().filter_map(|i| i["device_bytes"].as_u64()).max().unwrap_or(0));
    Ok(ScalePoint { axis, size, wall_s, peak_host_bytes: usage.ru_maxrss as u64 * 1024, device_bytes })
}

#[cfg(test)]
mod tests {
    use super::growth_exponent;

    #[test]
    fn the_exponent_of_a_power_law_is_its_power() {
        let p: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0].iter().map(|&x: &f64| (x, 3.0 * x.powf(1.5))).collect();
        assert!((growth_exponent(&p) - 1.5).abs() < 1e-9);
        assert_eq!(growth_exponent(&p[..1]), 0.0);
    }
}
