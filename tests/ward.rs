//! The Ward importance sampling against its pdf, by a χ² test as pbrt-v4 does for its BxDFs:
//! directions reflected about sampled half vectors are binned over the sphere in (θ, φ), the
//! expected count of each bin is the pdf integrated over it numerically, bins expecting fewer
//! than 5 samples are pooled, and the χ² statistic is held against its 0.1% critical value (a
//! wrong Jacobian, a missing cos θh or a wrong α scale moves it by orders of magnitude).

use glam::Vec3;
use gpu_reflect::cpu::common::pcg;
use gpu_reflect::model::ward::{half_pdf, reflected_pdf, sample_half};
use std::f64::consts::PI;

const THETA_BINS: usize = 40;
const PHI_BINS: usize = 80;
const SAMPLES: usize = 1_000_000;

fn direction(theta: f64, phi: f64) -> Vec3 {
    Vec3::new((theta.sin() * phi.cos()) as f32, (theta.sin() * phi.sin()) as f32, theta.cos() as f32)
}

fn bin_of(d: Vec3) -> usize {
    let theta = (d.z as f64).clamp(-1.0, 1.0).acos();
    let mut phi = (d.y as f64).atan2(d.x as f64);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let ti = ((theta / PI * THETA_BINS as f64) as usize).min(THETA_BINS - 1);
    let pi = ((phi / (2.0 * PI) * PHI_BINS as f64) as usize).min(PHI_BINS - 1);
    ti * PHI_BINS + pi
}

/// χ² critical value for `dof` degrees of freedom at the upper tail `z` standard deviations out
/// (Wilson–Hilferty; accurate to well under 1% for a few dozen degrees of freedom and more).
fn chi2_critical(dof: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * dof);
    dof * (1.0 - a + z * a.sqrt()).powi(3)
}

/// The χ² statistic and its degrees of freedom for `alpha` and outgoing `wo`, sampling with
/// `sample`.
fn chi2(alpha: f32, wo: Vec3, sample: impl Fn(f32, f32) -> Vec3) -> (f64, f64) {
    let n = Vec3::Z;
    let mut observed = vec![0f64; THETA_BINS * PHI_BINS];
    let mut state = pcg(0x5EED ^ (alpha.to_bits()));
    let mut rand = || {
        state = pcg(state);
        (state >> 8) as f32 / 16_777_216.0
    };
    for _ in 0..SAMPLES {
        let h = sample(rand(), rand());
        let wi = 2.0 * wo.dot(h) * h - wo;
        observed[bin_of(wi.normalize())] += 1.0;
    }
    // Expected: the pdf integrated over each bin (8 × 8 midpoints, sin θ dθ dφ). Near −ωo the
    // Jacobian 1/(4 |ωo·h|) has an integrable singularity: those bins take 96 × 96.
    let (dt, dp) = (PI / THETA_BINS as f64, 2.0 * PI / PHI_BINS as f64);
    let mut expected = vec![0f64; THETA_BINS * PHI_BINS];
    for ti in 0..THETA_BINS {
        for pi in 0..PHI_BINS {
            let centre = direction((ti as f64 + 0.5) * dt, (pi as f64 + 0.5) * dp);
            let sub = if centre.dot(-wo) > 12f32.to_radians().cos() { 96 } else { 8 };
            let mut sum = 0.0;
            for a in 0..sub {
                for b in 0..sub {
                    let t = (ti as f64 + (a as f64 + 0.5) / sub as f64) * dt;
                    let p = (pi as f64 + (b as f64 + 0.5) / sub as f64) * dp;
                    sum += reflected_pdf(n, wo, direction(t, p), alpha) as f64 * t.sin();
                }
            }
            expected[ti * PHI_BINS + pi] = sum * dt * dp / (sub * sub) as f64 * SAMPLES as f64;
        }
    }
    // Pool the bins that expect little, smallest first, as pbrt does.
    let mut order: Vec<usize> = (0..expected.len()).collect();
    order.sort_by(|a, b| expected[*a].total_cmp(&expected[*b]));
    let (mut pooled_e, mut pooled_o, mut stat, mut dof) = (0.0, 0.0, 0.0, -1.0);
    for i in order {
        if expected[i] == 0.0 {
            assert_eq!(observed[i], 0.0, "α {alpha}: samples in bin {i}, where the pdf is 0");
        } else if expected[i] < 5.0 {
            pooled_e += expected[i];
            pooled_o += observed[i];
        } else {
            stat += (observed[i] - expected[i]).powi(2) / expected[i];
            dof += 1.0;
        }
    }
    if pooled_e > 0.0 {
        stat += (pooled_o - pooled_e).powi(2) / pooled_e;
        dof += 1.0;
    }
    (stat, dof)
}

#[test]
fn ward_sampling_matches_its_pdf() {
    for (alpha, wo) in [
        (0.08f32, Vec3::new(0.0, 0.0, 1.0)),
        (0.2, Vec3::new(0.5, 0.1, 0.86).normalize()),
        (0.45, Vec3::new(-0.7, 0.4, 0.3).normalize()),
    ] {
        let (stat, dof) = chi2(alpha, wo, |u1, u2| sample_half(Vec3::Z, alpha, u1, u2));
        // 0.1% upper tail, Bonferroni over the three cases: z ≈ 3.4.
        let limit = chi2_critical(dof, 3.4);
        assert!(
            stat <= limit,
            "α {alpha}, ωo {wo}: χ² {stat:.1} over {dof} degrees of freedom (limit {limit:.1})"
        );
    }
}

#[test]
fn a_wrong_sampler_fails_the_test() {
    // The test must be able to fail: the same sampler with α off by 15% is rejected.
    let (alpha, wo) = (0.2f32, Vec3::new(0.3, 0.0, 0.95).normalize());
    let (stat, dof) = chi2(alpha, wo, |u1, u2| sample_half(Vec3::Z, alpha * 1.15, u1, u2));
    assert!(stat > chi2_critical(dof, 3.4), "χ² {stat:.1} over {dof}: a 15% wrong α went unnoticed");
}

#[test]
fn half_pdf_is_the_density_of_the_half_vectors() {
    // The fraction of half vectors within θ of the normal is 1 − exp(−tan²θ / α²).
    let alpha = 0.25f32;
    let mut state = pcg(7);
    let mut rand = || {
        state = pcg(state);
        (state >> 8) as f32 / 16_777_216.0
    };
    let theta = 0.2f32;
    let inside =
        (0..200_000).filter(|_| sample_half(Vec3::Z, alpha, rand(), rand()).z >= theta.cos()).count();
    let want = 1.0 - (-(theta.tan() / alpha).powi(2)).exp();
    let got = inside as f32 / 200_000.0;
    assert!((got - want).abs() < 0.005, "{got} vs {want}");
    assert!(half_pdf(theta.cos(), alpha) > half_pdf((2.0 * theta).cos(), alpha));
}
