//! Photon maps between iterations: the cache of kept, re-weighted and re-traced parts that
//! Method III's indirect light comes from, and Method III's settings (the GPU stages themselves
//! are in `gpu/`).

pub mod cache;

pub use cache::{Gathered, PhotonCache, PhotonStages};

use crate::gpu::Engine;

use crate::gpu::photons::PhotonOptions;

/// Photon paths per pass over all lights, by default ([`PhotonMethodOptions::budget`]): 8 lights
/// at a million paths each; more lights share it. On the real bear (38 lights) and a glossy
/// fold of 45 lights, 8 M paths a pass relight held-out lights as 1 M paths per light do (5.46%
/// and 5.90%) in 0.46 and 0.22 of Method III's time (docs/benchmarks.md).
pub const PHOTON_BUDGET: u64 = 8_000_000;

/// Fewest photon paths a light traces under a budget.
pub const MIN_PHOTONS_PER_LIGHT: u32 = 125_000;

impl PhotonMethodOptions {
    /// The engine these settings trace and gather on with `gpu` (`Gpu` or `Cpu`): the maps
    /// are kept between passes only with more than one part or `retrace_ess`.
    pub fn engine_on(&self, gpu: &crate::gpu::GpuContext) -> crate::error::Result<Engine> {
        self.engine.resolve(gpu, self.parts > 1 || self.retrace_ess.is_some())
    }

    /// These settings for `lights` lights: under a [`budget`](Self::budget), each light's
    /// share of it, with the gather's expected disc count scaled to keep the radius.
    pub fn for_lights(&self, lights: usize) -> PhotonMethodOptions {
        let mut o = self.clone();
        if let Some(budget) = self.budget {
            let full = self.photons.photons;
            let share =
                (budget / lights.max(1) as u64).clamp(MIN_PHOTONS_PER_LIGHT.min(full) as u64, full as u64);
            o.photons.photons = share as u32;
            o.photons.target_count = self.photons.target_count * share as f32 / full as f32;
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn many_lights_share_the_budget_and_keep_the_gather_radius() {
        let o = PhotonMethodOptions::default();
        let few = o.for_lights(8);
        assert_eq!((few.photons.photons, few.photons.target_count), (1_000_000, 64.0));
        let many = o.for_lights(64);
        assert_eq!(many.photons.photons, 125_000);
        assert_eq!(many.photons.target_count, 8.0);
        // The radius a map picks is the same: its disc holds the same share of its photons.
        let r = |p: &PhotonMethodOptions| {
            crate::gpu::photons::auto_radius(1.0, p.photons.photons as f64 * 0.3, p.photons.target_count)
        };
        assert!((r(&few) - r(&many)).abs() < 1e-6 * r(&few));
        assert_eq!(o.for_lights(1000).photons.photons, MIN_PHOTONS_PER_LIGHT);
        // --photons N: N per light, whatever the number of lights.
        let fixed = PhotonMethodOptions { budget: None, ..o.clone() };
        assert_eq!(fixed.for_lights(64).photons.photons, 1_000_000);
    }
}

/// Settings of Method III.
#[derive(Clone, Debug)]
pub struct PhotonMethodOptions {
    /// Most iterations (`th` in the paper).
    pub iterations: usize,
    /// Stop once this many iterations in a row have not lowered the least residual by more than
    /// its noise scale ([`crate::inverse::methods::converged`]); 0 runs all `iterations`. The default, 5,
    /// is the memory of the running average of indirect light (1 / `min_weight`): a shorter
    /// window can stop while the average is still taking noise out (docs/benchmarks.md).
    pub stop_window: usize,
    /// Stop, after the second iteration, at the first whose least error is lower than the
    /// least before it by less than this share of it (0.01: 1%); the error is the prediction of
    /// the lights held out of the check where there is one (`estimate --validate`), else the
    /// residual. 0 leaves the stop to `stop_window`. Applies only with a stopping rule
    /// (`stop_window` > 0). On the real bear and the one-station glossy fold, relit on lights
    /// held out of everything, 1% stops after 2 and 7 passes where 0.2% took 7 and 10, at the
    /// same relit error (5.47% and 5.90%; docs/benchmarks.md).
    pub pass_gain: f64,
    /// Photon paths per pass over all lights: where set, each light traces `budget / lights`
    /// paths (no more than `photons.photons`, no fewer than [`MIN_PHOTONS_PER_LIGHT`]) and its
    /// gather disc holds proportionally fewer photons, so that the radius — the blur of the
    /// indirect light — stays that of `photons.photons` paths. A texel's photon noise falls with
    /// the photons gathered over all of its lights, so with many lights each can take fewer;
    /// `None` traces `photons.photons` per light, whatever their number.
    pub budget: Option<u64>,
    /// Photon tracing per light and iteration (its seed is varied per light and iteration).
    pub photons: PhotonOptions,
    /// Least weight of a new iteration's gathered indirect light in the running estimate: the
    /// indirect light used at iteration k is a moving average with weight max(1/k,
    /// `min_weight`), which keeps up with the parameters (they change little after the first
    /// iterations) while averaging out photon noise over ~2/`min_weight` maps. 1 uses only the
    /// latest map, as the paper does.
    pub min_weight: f32,
    /// Parts each light's photon paths are kept in. 1 with `retrace_ess` `None` re-traces every
    /// path every iteration, as the paper does.
    pub parts: u32,
    /// Re-trace a kept part only when its re-weighted powers' effective sample size, relative
    /// to its value as traced (1 = as even as when traced), is below this, the lowest part
    /// first, one per iteration and light. `None`: one part every iteration, in turn.
    pub retrace_ess: Option<f32>,
    /// Most device memory the kept photon maps (stores and disc lists) may hold; lights beyond
    /// it are kept as part maps gathered from their grids, or re-traced whole every iteration.
    pub keep_bytes: u64,
    /// Start photon paths on the surface, where the light falls (`gpu::emit`), instead of at
    /// the lamp: the same maps for about half the rays.
    pub from_surface: bool,
    /// Where the maps are traced and gathered ([`Engine`]: by default the host where the
    /// adapter is a CPU).
    pub engine: Engine,
}

impl Default for PhotonMethodOptions {
    fn default() -> Self {
        PhotonMethodOptions {
            iterations: 50,
            stop_window: 5,
            pass_gain: 0.01,
            budget: Some(PHOTON_BUDGET),
            photons: PhotonOptions { photons: 1_000_000, ..Default::default() },
            min_weight: 0.2,
            parts: 1,
            retrace_ess: None,
            keep_bytes: 1 << 30,
            from_surface: true,
            engine: Engine::Auto,
        }
    }
}
