//! What every protocol records at a sample besides its own strains and stresses: the breaks
//! since the start, the time, the step counter and the force means of the quasi-static check.

use crate::analysis::{post_peak_below, quasi_static, QuasiStatic, DEFAULT_QUASI_STATIC_LIMIT};
use gtm_core::{GtmError, Real, Result};
use gtm_sim::Simulation;
use serde::{Deserialize, Serialize};

/// The per-sample record shared by the protocols.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct SampleLog {
    /// Breaks logged before the loading stage began.
    pub breaks0: u64,
    /// Breaks since then, per sample.
    pub cracks: Vec<u64>,
    /// Simulated time per sample \[s\].
    pub times: Vec<Real>,
    /// The simulation's step counter per sample.
    pub sample_step: Vec<u64>,
    /// Mean unbalanced and mean contact force per sample \[N\].
    pub means: Vec<(Real, Real)>,
}

impl SampleLog {
    /// An empty log counting the breaks from now.
    pub fn new(sim: &Simulation) -> Self {
        SampleLog {
            breaks0: sim.breaks.total(),
            cracks: Vec::new(),
            times: Vec::new(),
            sample_step: Vec::new(),
            means: Vec::new(),
        }
    }

    /// Record one sample of `sim`.
    pub fn record(&mut self, sim: &Simulation) {
        self.cracks.push(sim.breaks.total() - self.breaks0);
        self.times.push(sim.time);
        self.sample_step.push(sim.step);
        self.means.push(sim.force_means());
    }

    /// The post-peak stop: the specimen has cracked and `series` has fallen below
    /// `stop_fraction` of its peak ([`post_peak_below`]).
    pub fn past_peak(&self, series: &[Real], stop_fraction: Real) -> bool {
        self.cracks.last().is_some_and(|&c| c > 0) && post_peak_below(series, stop_fraction)
    }

    /// How quasi-static the samples stayed ([`quasi_static`] at the default limit).
    pub fn quasi_static(&self) -> Result<QuasiStatic> {
        let (fu, fc): (Vec<Real>, Vec<Real>) = self.means.iter().copied().unzip();
        quasi_static(&fu, &fc, DEFAULT_QUASI_STATIC_LIMIT)
    }
}

/// Checks of a run state restored from a checkpoint against its simulation: errors are
/// [`GtmError::InvalidInput`] naming the field of the run state.
pub(crate) mod check {
    use super::*;

    /// `w` indexes a wall of `sim`.
    pub fn wall(field: &str, w: usize, sim: &Simulation) -> Result<()> {
        if w < sim.walls.len() {
            Ok(())
        } else {
            Err(GtmError::invalid(
                field,
                w,
                format!("the simulation has {} walls", sim.walls.len()),
            ))
        }
    }

    /// `ids` is a non-empty list of particles of `sim`.
    pub fn particles(
        field: &str,
        ids: impl ExactSizeIterator<Item = usize>,
        sim: &Simulation,
    ) -> Result<()> {
        let n = sim.particles.len();
        if ids.len() == 0 {
            return Err(GtmError::invalid(
                field,
                "[]",
                "must name at least one particle",
            ));
        }
        for (k, i) in ids.enumerate() {
            if i >= n {
                return Err(GtmError::invalid(
                    format!("{field}[{k}]"),
                    i,
                    format!("the simulation has {n} particles"),
                ));
            }
        }
        Ok(())
    }

    /// The per-sample series `lens` (named by `field`) have one length.
    pub fn lengths(field: &str, lens: &[usize]) -> Result<()> {
        if lens.windows(2).all(|w| w[0] == w[1]) {
            Ok(())
        } else {
            Err(GtmError::invalid(
                field,
                format!("{lens:?}"),
                "every per-sample series must have the same length",
            ))
        }
    }

    /// `v` is finite and > 0.
    pub fn positive(field: &str, v: Real) -> Result<()> {
        gtm_core::error::require_positive(field, v)
    }
}

impl SampleLog {
    /// The number of samples, after checking that the series agree with each other and with
    /// the breaks of `sim` (for a run state restored from a checkpoint).
    pub fn check(&self, field: &str, sim: &Simulation) -> Result<usize> {
        let n = self.times.len();
        check::lengths(
            &format!("{field}.cracks/times/sample_step/means"),
            &[
                self.cracks.len(),
                n,
                self.sample_step.len(),
                self.means.len(),
            ],
        )?;
        let total = sim.breaks.total();
        if self.breaks0 > total || self.cracks.iter().any(|&c| c > total - self.breaks0) {
            return Err(GtmError::invalid(
                format!("{field}.breaks0"),
                self.breaks0,
                format!("the simulation counts {total} breaks"),
            ));
        }
        Ok(n)
    }
}
