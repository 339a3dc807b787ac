//! `gtm-lab`: the virtual laboratory: test protocols (uniaxial and triaxial compression, direct tension, Brazilian) and
//! the analysis of their results.
//!
//! Pure functions over sampled curves and crack logs; no I/O, no printing.
//!
//! # Conventions
//!
//! - SI units inside: stresses and moduli in Pa, strains dimensionless ([`units`] converts to
//!   MPa/GPa for reports).
//! - Rock-mechanics signs: stresses **compression-positive**, strains **contraction-positive**
//!   (lateral expansion is negative), `ε_v = ε_a + 2 ε_l`, deviatoric stress `q = σ1 − σ3`
//!   (details in [`curve`]).
//!
//! # Contents
//!
//! - [`curve`]: [`TestCurve`], a validated sampled compression curve (ε_a, ε_l, σ1, σ3, cracks).
//! - [`analysis`]: [`peak`]; [`elastic_moduli`] (tangent E over 40–60 % of peak, secant E at 50 %,
//!   ν = −dε_l/dε_a); σci by sustained cracking ([`ci_sustained_cracking`]), crack volumetric
//!   strain ([`ci_crack_volumetric_strain`], Martin & Chandler 1994), lateral strain response
//!   ([`ci_lateral_strain_response`], Nicksiar & Martin 2012) and secant stiffness
//!   ([`ci_secant_stiffness`], Zhao Eq. 9); σcd at the volumetric reversal
//!   ([`cd_volumetric_reversal`]); the post-peak stop rule ([`post_peak_below`]); the
//!   quasi-static check ([`quasi_static`]).
//! - [`cracks`]: intra-grain (flat joint) / grain-boundary (parallel bond) × tensile / shear
//!   counts, per contact-class tag, over time ([`CrackCounts`], [`counts_until`]).
//! - [`hoek_brown`]: Hoek-Brown envelope (Zhao Eq. 10), its least-squares fits
//!   ([`fit_hoek_brown`]), the linear σci law ([`fit_linear_threshold`], Eq. 11/13) and
//!   [`tensile_strength_from_hb`].
//! - [`protocol`]: the one shape of the four tests: [`LabTest`] (start / advance / finish, a
//!   resumable state machine), [`LabResult`] (report, `history.csv` columns, figures,
//!   stress-strain curve), [`Protocol`] (a test with its settings), [`RunningTest`] and
//!   [`FinishedTest`] (any test), [`run_test`].
//! - [`outputs`]: what a finished test shows, described for the writers: [`SampleTable`],
//!   [`TestFigures`], [`StressStrain`].
//! - [`uniaxial`]: the uniaxial compression protocol ([`run_uniaxial`]).
//! - [`area`]: the stress area of the uniaxial and tension tests ([`StressArea`]: automatic,
//!   nominal or fixed).
//! - [`tension`]: the direct tension protocol with end grips ([`run_direct_tension`]).
//! - [`brazilian`]: the Brazilian disc test ([`run_brazilian`], `σ_t = 2F/(πDt)`).
//! - [`triaxial`]: the triaxial protocol with a servo-controlled cylindrical wall or a flexible
//!   membrane ([`run_triaxial`], [`Confinement`]).
//! - [`membrane`]: σ3 as a uniform traction on the outermost particles ([`membrane::Membrane`]).
//! - [`report`]: [`TestReport`] (the `summary.json` of one test: peak, moduli, every σci method
//!   with a named headline, σcd, tensile strength, crack counts per category and class,
//!   quasi-static warning) and [`EnvelopeReport`] (Hoek-Brown with s = 1 and s free, linear fits).
//! - [`platens`]: what the protocols put on a specimen: its extent ([`CylinderExtent`]), the
//!   platen pair, the frictionless wall material, the loading-velocity ramp.
//! - [`gauge`]: virtual strain gauges on the specimen ([`gauge::StrainGauges`]), away from the
//!   platens.
//! - [`units`]: Pa ↔ MPa/GPa.

#![warn(missing_docs)]

pub mod analysis;
pub mod area;
pub mod brazilian;
pub mod cracks;
pub mod curve;
pub mod gauge;
pub mod hoek_brown;
pub mod membrane;
pub mod outputs;
pub mod platens;
pub mod protocol;
pub mod report;
mod sample_log;
pub mod tension;
pub mod triaxial;
pub mod uniaxial;
pub mod units;

pub use analysis::{
    cd_volumetric_reversal, ci_crack_volumetric_strain, ci_lateral_strain_response,
    ci_secant_stiffness, ci_sustained_cracking, crack_volumetric_strain, elastic_moduli,
    lateral_strain_response, peak, post_peak_below, quasi_static, secant_stiffness, CrackIncrement,
    CrackVolumetricStrain, ElasticModuli, ModulusWindow, Peak, QuasiStatic, SecantStiffness,
    StrainWindow, StressBasis, SustainedCracking, Threshold, ThresholdMethod,
    DEFAULT_CVS_TOLERANCE, DEFAULT_QUASI_STATIC_LIMIT, DEFAULT_SECANT_TOLERANCE,
    DEFAULT_STOP_FRACTION,
};
pub use area::{AreaRule, StressArea, StressAreaUsed};
pub use brazilian::{run_brazilian, BrazilianResult, BrazilianRun, BrazilianSettings, DiscAxis};
pub use cracks::{
    counts_until, crack_count_at_steps, CrackCategory, CrackClock, CrackCounts, ModeCounts,
};
pub use curve::{TestCurve, TestCurveData};
pub use hoek_brown::{
    fit_hoek_brown, fit_linear_threshold, tensile_strength_from_hb, HbFitMethod, HbFitMode,
    HbWarning, HoekBrown, HoekBrownFit, LinearFit,
};
pub use outputs::{Chart, LegendPlace, Line, SampleTable, StressStrain, TestFigures};
pub use platens::CylinderExtent;
pub use protocol::{run_test, FinishedTest, LabResult, LabTest, Protocol, RunningTest};
pub use report::{
    category_counts_at_steps, pre_peak_quasi_static_ratio, ClassCracks, CrackReport, EnvelopeFits,
    EnvelopePoint, EnvelopeReport, HbFitReport, LinearFitReport, ReportContext, ReportOptions,
    TestKind, TestReport, ThresholdReport, PRE_PEAK_FROM_FRACTION,
};
pub use tension::{run_direct_tension, TensionResult, TensionRun, TensionSettings};
pub use triaxial::{run_triaxial, Confinement, TriaxialResult, TriaxialRun, TriaxialSettings};
pub use uniaxial::{run_uniaxial, StopReason, UniaxialResult, UniaxialRun, UniaxialSettings};
