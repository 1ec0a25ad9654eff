//! Estimate a capture with the library and write the maps and report, as `gpu-reflect estimate`
//! does: `cargo run --release --example estimate_capture -- CAPTURE_DIR OUT_DIR`.

use gpu_reflect::inverse::estimate::EstimateOptions;
use gpu_reflect::Capture;

fn main() -> gpu_reflect::Result<()> {
    let mut args = std::env::args().skip(1);
    let (Some(dir), Some(out)) = (args.next(), args.next()) else {
        eprintln!("usage: estimate_capture CAPTURE_DIR OUT_DIR");
        std::process::exit(2);
    };
    let capture = Capture::load(&dir)?;
    let mut opts = EstimateOptions::default();
    opts.photon.iterations = 20;
    let outcome = gpu_reflect::estimate(&capture, &opts)?;
    gpu_reflect::write_estimate(out.as_ref(), &capture, &outcome)?;
    let r = &outcome.report;
    println!(
        "lights {:?}; residual per iteration {:?}; kept iteration {:?}; {} texels fully estimated",
        r.lights, r.residuals, r.chosen_iteration, r.status.full
    );
    Ok(())
}
