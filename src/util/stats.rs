//! What one iteration of the inverse loop measured: the driver loop's residual and fits
//! (`methods`) and the photon cache's tracing, re-weighting and gathering (`photon`), in one
//! record per iteration (report.json's `iterations`).

use serde::Serialize;

/// What one iteration measured.
#[derive(Clone, Debug, Default, Serialize)]
pub struct IterationStats {
    /// Relative residual √(Σ‖L − L̂‖² / Σ‖L‖²) after the iteration's fit.
    pub residual: f64,
    /// Seconds tracing photons (kernel and counter read-back).
    pub trace_s: f64,
    /// Seconds building photon grids.
    pub grid_s: f64,
    /// Seconds re-weighting kept photons (and reading back their effective sample sizes).
    pub reweight_s: f64,
    /// Seconds recording which photons each gather disc holds and filling the stores (once per
    /// traced part; tracing not included).
    pub lists_s: f64,
    /// Seconds gathering (kernel).
    pub gather_s: f64,
    /// Seconds moving data between host and device (parameters up, gather results down).
    pub transfer_s: f64,
    /// Seconds measuring gather-disc coverage (once per light).
    pub coverage_s: f64,
    /// Seconds fitting on the host.
    pub fit_s: f64,
    /// With a check on held-out lights: the pass's prediction error on them (relative RMSE of a
    /// refit without them; what the loop keeps and stops by).
    pub held_out: Option<f64>,
    /// Seconds of that check (a refit and its score).
    pub check_s: f64,
    /// Photon paths traced over all lights.
    pub paths_traced: u64,
    /// Photons in the maps gathered from, over all lights.
    pub photons_stored: u64,
    /// Photons re-weighted.
    pub photons_reweighted: u64,
    /// Lowest effective sample size of a re-weighted part, relative to its value as traced
    /// (before re-tracing; 1 when none was re-weighted).
    pub effective_size: f64,
    /// Parts re-traced over all lights.
    pub parts_traced: u64,
    /// Gather queries answered from disc lists rather than a grid search.
    pub list_queries: u64,
    /// Gather queries.
    pub queries: u64,
    /// Texels fitted by the simplex in stage (b).
    pub simplex_fits: u64,
    /// Texels whose status changed in this pass (classification under the new estimate).
    pub status_changes: u64,
    /// Observations whose class changed in this pass.
    pub class_changes: u64,
    /// Fully estimated texels that kept their own lobe against their material's.
    pub own_lobes: u64,
    /// Materials that took another's lobe for want of highlights of their own.
    pub borrowing_materials: u64,
    /// Device bytes held by photon maps and queries at the end of the iteration.
    pub device_bytes: u64,
}
