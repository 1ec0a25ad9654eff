//! Method I's indirect light: none (inverse local rendering).

use super::IndirectSource;
use crate::error::Result;
use crate::inverse::methods::{Estimate, Indirect, IterationStats};

/// No interreflection: every observation's indirect light stays 0.
pub struct NoIndirect;

impl IndirectSource for NoIndirect {
    fn update(&mut self, _: &Estimate, _: usize, _: &mut [Indirect], _: &mut IterationStats) -> Result<()> {
        Ok(())
    }
}
