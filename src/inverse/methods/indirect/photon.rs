//! Method III's indirect light — inverse photon mapping (the paper's step E): each iteration
//! brings a photon map per selected light up to the current estimate (GPU; kept, re-weighted and
//! re-traced in parts by [`crate::inverse::photon::PhotonCache`]) and gathers each observation's indirect
//! irradiance and its ρs = 1 lobe radiance toward the camera (GPU), both averaged over the
//! iterations.

use super::IndirectSource;
use crate::capture::Capture;
use crate::error::Result;
use crate::inverse::methods::{physical, Estimate, Indirect, IterationStats};
use crate::inverse::observe::Observations;
use crate::inverse::photon::{PhotonCache, PhotonStages};
use crate::scene::Scene;

pub use crate::inverse::photon::PhotonMethodOptions;

/// Photon maps as the driver loop's source of indirect light.
pub struct PhotonSource<'a> {
    cache: PhotonCache<'a>,
    min_weight: f32,
}

impl<'a> PhotonSource<'a> {
    /// The gather queries of every observation of `lights`, uploaded once.
    pub fn new(
        stages: PhotonStages<'a>,
        scene: &'a Scene,
        capture: &'a Capture,
        obs: &'a Observations,
        lights: &[usize],
        opts: &PhotonMethodOptions,
    ) -> Result<PhotonSource<'a>> {
        Ok(PhotonSource {
            cache: PhotonCache::new(stages, scene, capture, obs, lights, opts)?,
            min_weight: opts.min_weight,
        })
    }
}

impl IndirectSource for PhotonSource<'_> {
    fn update(
        &mut self,
        current: &Estimate,
        it: usize,
        indirect: &mut [Indirect],
        st: &mut IterationStats,
    ) -> Result<()> {
        st.effective_size = 1.0;
        let physical: Vec<_> = current.maps.texels.iter().map(physical).collect();
        let weight = (1.0 / (it + 1) as f32).max(self.min_weight.clamp(0.0, 1.0));
        self.cache.gather(&physical, it, st, |g| {
            let old = indirect[g.obs];
            indirect[g.obs] =
                Indirect { e: old.e + (g.e - old.e) * weight, s: old.s + (g.s - old.s) * weight };
        })
    }
}
