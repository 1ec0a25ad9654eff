//! The downhill simplex (Nelder & Mead 1965) that fits each texel's specular parameters, as the
//! paper does. Standard coefficients (reflection 1, expansion 2, contraction ½, shrink ½).

/// When to stop.
#[derive(Clone, Copy, Debug)]
pub struct SimplexOptions {
    /// Most objective evaluations.
    pub max_evals: u32,
    /// Stop when the spread of the objective over the simplex falls below
    /// `f_tol · (|f_best| + f_abs)`.
    pub f_tol: f64,
    /// Absolute floor of the spread test (objectives near 0).
    pub f_abs: f64,
    /// Stop when every vertex lies within `x_tol` of the best one in every coordinate.
    pub x_tol: f64,
}

impl Default for SimplexOptions {
    fn default() -> Self {
        SimplexOptions { max_evals: 400, f_tol: 1e-9, f_abs: 1e-20, x_tol: 1e-7 }
    }
}

/// The minimum found.
#[derive(Clone, Copy, Debug)]
pub struct Minimum<const N: usize> {
    /// Best point.
    pub x: [f64; N],
    /// Objective there.
    pub f: f64,
    /// Evaluations used.
    pub evals: u32,
}

/// Minimises `f` from `x0` with initial steps `step` along each axis.
pub fn minimize<const N: usize>(
    mut f: impl FnMut(&[f64; N]) -> f64,
    x0: [f64; N],
    step: [f64; N],
    opts: &SimplexOptions,
) -> Minimum<N> {
    let mut evals = 0u32;
    let mut eval = |x: &[f64; N], evals: &mut u32| {
        *evals += 1;
        let v = f(x);
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    // N + 1 vertices, kept sorted by objective.
    let mut pts: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    pts.push((x0, eval(&x0, &mut evals)));
    for i in 0..N {
        let mut x = x0;
        x[i] += step[i];
        pts.push((x, eval(&x, &mut evals)));
    }
    let order = |pts: &mut Vec<([f64; N], f64)>| pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    order(&mut pts);
    let lerp = |a: &[f64; N], b: &[f64; N], t: f64| -> [f64; N] {
        std::array::from_fn(|i| a[i] + t * (b[i] - a[i]))
    };
    while evals < opts.max_evals {
        let (best, worst) = (pts[0].1, pts[N].1);
        let spread_ok = (worst - best).abs() <= opts.f_tol * (best.abs() + opts.f_abs) + opts.f_abs;
        let size_ok = pts[1..].iter().all(|(x, _)| (0..N).all(|i| (x[i] - pts[0].0[i]).abs() <= opts.x_tol));
        if spread_ok || size_ok {
            break;
        }
        let centroid: [f64; N] =
            std::array::from_fn(|i| pts[..N].iter().map(|(x, _)| x[i]).sum::<f64>() / N as f64);
        let xw = pts[N].0;
        let xr = lerp(&centroid, &xw, -1.0);
        let fr = eval(&xr, &mut evals);
        if fr < pts[0].1 {
            let xe = lerp(&centroid, &xw, -2.0);
            let fe = eval(&xe, &mut evals);
            pts[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < pts[N - 1].1 {
            pts[N] = (xr, fr);
        } else {
            // Contract toward the better of the worst point and its reflection.
            let (xc, fc) = if fr < pts[N].1 {
                let xc = lerp(&centroid, &xr, 0.5);
                (xc, eval(&xc, &mut evals))
            } else {
                let xc = lerp(&centroid, &xw, 0.5);
                (xc, eval(&xc, &mut evals))
            };
            if fc < pts[N].1.min(fr) {
                pts[N] = (xc, fc);
            } else {
                let x0 = pts[0].0;
                for p in pts.iter_mut().skip(1) {
                    p.0 = lerp(&x0, &p.0, 0.5);
                    p.1 = eval(&p.0, &mut evals);
                }
            }
        }
        order(&mut pts);
    }
    Minimum { x: pts[0].0, f: pts[0].1, evals }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rosenbrock_minimum() {
        let rosen = |x: &[f64; 2]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let opts = SimplexOptions { max_evals: 2000, f_tol: 1e-14, f_abs: 1e-30, x_tol: 1e-10 };
        let m = minimize(rosen, [-1.2, 1.0], [0.5, 0.5], &opts);
        assert!((m.x[0] - 1.0).abs() < 1e-4 && (m.x[1] - 1.0).abs() < 1e-4, "{m:?}");
        assert!(m.f < 1e-8, "{m:?}");
    }

    #[test]
    fn quadratic_in_three_dimensions() {
        let q =
            |x: &[f64; 3]| (x[0] - 3.0).powi(2) + 2.0 * (x[1] + 1.0).powi(2) + 0.5 * (x[2] - 0.25).powi(2);
        let m = minimize(q, [0.0; 3], [1.0; 3], &SimplexOptions { max_evals: 3000, ..Default::default() });
        for (got, want) in m.x.iter().zip([3.0, -1.0, 0.25]) {
            assert!((got - want).abs() < 1e-3, "{m:?}");
        }
    }

    #[test]
    fn nan_objective_is_avoided() {
        // Undefined (NaN) for x < 0: the simplex must treat it as infinitely bad and stay right.
        let f = |x: &[f64; 1]| if x[0] < 0.0 { f64::NAN } else { (x[0] - 0.5).powi(2) };
        let m = minimize(f, [2.0], [-3.0], &SimplexOptions::default());
        assert!((m.x[0] - 0.5).abs() < 1e-3, "{m:?}");
    }
}
