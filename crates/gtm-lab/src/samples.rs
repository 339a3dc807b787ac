//! What every protocol records at a sample besides its own strains and stresses: the breaks
//! since the start, the time, the step counter and the force means of the quasi-static check.

use crate::analysis::{post_peak_below, quasi_static, QuasiStatic, DEFAULT_QUASI_STATIC_LIMIT};
use gtm_core::{Real, Result};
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
