//! Prints errors of an estimate folder against a capture's truth by status (a debugging aid).
use gpu_reflect::capture::Capture;
use gpu_reflect::maps::ParamMaps;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cap = Capture::load(&args[1]).unwrap();
    let t = cap.desc.truth.as_ref().unwrap();
    let tex = cap.desc.texture;
    let truth = ParamMaps::load_files(
        &cap.path(&t.diffuse),
        &cap.path(&t.specular),
        &cap.path(&t.roughness),
        tex.width,
        tex.height,
    )
    .unwrap();
    let est = ParamMaps::load(std::path::Path::new(&args[2]), tex.width, tex.height).unwrap();
    let status = image::open(std::path::Path::new(&args[2]).join("status.png")).unwrap().to_luma8();
    for s in [255u8, 128, 64] {
        let e = gpu_reflect::compare::param_errors(&est, &truth, |i| status.as_raw()[i] == s);
        println!("status {s}: {e:?}");
    }
    let w = tex.width as usize;
    let mut img = image::RgbImage::new(tex.width * 6, tex.height * 6);
    for (x, y, px) in img.enumerate_pixels_mut() {
        let i = (y / 6) as usize * w + (x / 6) as usize;
        let d = est.texels[i].rho_d[0] - truth.texels[i].rho_d[0];
        let v = (d / 0.2 * 127.0).clamp(-127.0, 127.0);
        *px = if v >= 0.0 {
            image::Rgb([128 + v as u8, 128 - (v * 0.5) as u8, 128 - v as u8])
        } else {
            image::Rgb([128 - (-v) as u8, 128 - (-v * 0.5) as u8, 128 + (-v) as u8])
        };
    }
    img.save(std::path::Path::new(&args[2]).join("err_rho_d.png")).unwrap();
    for row in [tex.height as usize / 2] {
        for i in 0..w {
            let p = &est.texels[row * w + i];
            print!("{:>3} {:.2} {:.3} {:.3} |", status.as_raw()[row * w + i], p.rho_d[0], p.rho_s, p.alpha);
            if i % 4 == 3 {
                println!();
            }
        }
    }
}
#[allow(dead_code)]
fn unused() {}
