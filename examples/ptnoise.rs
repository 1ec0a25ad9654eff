//! Per-pixel relative noise of the path tracer on the glossy fold (a debugging aid).
use gpu_reflect::{camera::Frame, pathtrace, scene::Scene, synth};
fn main() {
    let spp: u32 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(32);
    let s = synth::scene(&std::env::args().nth(2).unwrap_or("fold-glossy".into()), 64).unwrap();
    let scene = Scene::new(s.mesh, 64, 64);
    let ci: usize = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(0);
    let mut cam = s.cameras[ci].1.clone();
    cam.width = 64;
    cam.height = 64;
    let frame = Frame::new(&cam);
    let lights = synth::rig(&cam, 0.25);
    let l = (glam::Vec3::from(lights[24].position), glam::Vec3::from(lights[24].intensity));
    let t = std::time::Instant::now();
    let a = pathtrace::render(
        &scene,
        &s.truth,
        &frame,
        l,
        &pathtrace::PathOptions { spp, seed: 1, ..Default::default() },
    );
    let b = pathtrace::render(
        &scene,
        &s.truth,
        &frame,
        l,
        &pathtrace::PathOptions { spp, seed: 2, ..Default::default() },
    );
    let (mut num, mut den, mut n) = (0.0f64, 0.0f64, 0);
    let mut rels = vec![];
    for (x, y) in a.pixels.iter().zip(&b.pixels) {
        if x[0] > 0.0 && y[0] > 0.0 {
            num += ((x[0] - y[0]) as f64).powi(2);
            den += (x[0] as f64).powi(2);
            n += 1;
            rels.push(((x[0] - y[0]).abs() / x[0]) as f64);
        }
    }
    rels.sort_by(f64::total_cmp);
    println!(
        "spp {spp}: rel rms noise per pixel {:.4}, median |diff|/v {:.4} over {n} px, {:.2}s",
        (num / den / 2.0).sqrt(),
        rels[rels.len() / 2] / 2f64.sqrt(),
        t.elapsed().as_secs_f64() / 2.0
    );
}
