//! The three sources of indirect light, one per method: none (Method I), inverse radiosity
//! (Method II) and inverse photon mapping (Method III). The driver loop in
//! [`crate::inverse::methods`] asks its source for every observation's indirect light under the current
//! estimate, then refits.

pub mod none;
pub mod photon;
pub mod radiosity;

use crate::error::Result;
use crate::inverse::methods::{Estimate, Indirect, IterationStats};

/// Where an iteration's indirect light comes from.
pub trait IndirectSource {
    /// Brings `indirect` (one per observation, as the previous iteration left it) up to the
    /// estimate `current` at iteration `it`, adding what it measured to `st`.
    fn update(
        &mut self,
        current: &Estimate,
        it: usize,
        indirect: &mut [Indirect],
        st: &mut IterationStats,
    ) -> Result<()>;
}
