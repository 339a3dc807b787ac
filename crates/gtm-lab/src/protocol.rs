//! One shape for the four tests: a test is started on a [`Simulation`], advanced in budgets of
//! steps (a resumable state machine, serialisable between two calls), finished into its result,
//! and the result gives its report, its `history.csv` columns and its figures.
//!
//! * [`LabTest`]: start / advance / finish, implemented by [`UniaxialRun`], [`TriaxialRun`],
//!   [`TensionRun`], [`BrazilianRun`] and by [`RunningTest`] (any of them).
//! * [`LabResult`]: report / history / figures / stress-strain curve, implemented by the four
//!   results and by [`FinishedTest`] (any of them).
//! * [`Protocol`]: a test with its settings, as a job records it (`run.ron`) and a study lists
//!   it; [`Protocol::start`] gives the [`RunningTest`].
//!
//! A job or a study drives any test through [`RunningTest`] and [`FinishedTest`] without
//! naming the kind of test; the one dispatch over the four kinds is in this module.

use crate::area::StressArea;
use crate::brazilian::{BrazilianResult, BrazilianRun, BrazilianSettings};
use crate::outputs::{SampleTable, StressStrain, TestFigures};
use crate::report::{ReportContext, ReportOptions, TestKind, TestReport};
use crate::tension::{TensionResult, TensionRun, TensionSettings};
use crate::triaxial::{TriaxialResult, TriaxialRun, TriaxialSettings};
use crate::uniaxial::{UniaxialResult, UniaxialRun, UniaxialSettings};
use gtm_core::{GtmError, Real, Result};
use gtm_sim::Simulation;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// A laboratory test in progress over a [`Simulation`]: everything the protocol keeps between
/// two steps, its settings included. It is serialisable, so that a long test can be
/// checkpointed together with its simulation and resumed; a resumed test gives the result of an
/// uninterrupted one, bit for bit, whatever the budgets of [`LabTest::advance`].
pub trait LabTest: Sized + Clone + Serialize + DeserializeOwned {
    /// The settings the test is started with (and keeps).
    type Settings;
    /// What the finished test produced.
    type Result: LabResult;

    /// Check the settings and put the loading on the specimen in `sim` (walls, grips,
    /// membrane, gauges). `stress_area` is the area the uniaxial and direct tension tests divide
    /// their force by; the triaxial and Brazilian tests have their own and take only
    /// [`StressArea::Auto`].
    ///
    /// # Errors
    /// Invalid settings (named), a specimen the test cannot be put on.
    fn start(
        sim: &mut Simulation,
        settings: &Self::Settings,
        stress_area: StressArea,
    ) -> Result<Self>;

    /// Run at most `budget` more steps; returns whether the test has ended (post-peak stop or
    /// its step budget). `progress(step, value)` is called at every sample (the value of
    /// [`TestKind::sample_value_scale`]). `sim` must be the simulation the run was started on
    /// (or restored from the same checkpoint).
    ///
    /// # Errors
    /// Those of [`Simulation::step`] and of the protocol (a triaxial hydrostatic stage that
    /// does not settle).
    fn advance(
        &mut self,
        sim: &mut Simulation,
        budget: u64,
        progress: &mut impl FnMut(u64, Real),
    ) -> Result<bool>;

    /// Steps done so far (both stages of a triaxial test).
    fn steps(&self) -> u64;

    /// Undo what the protocol applies to the particles besides walls and grips (the membrane's
    /// forces); [`LabTest::finish`] does it, a caller abandoning a test on an error calls it.
    fn release(&self, _sim: &mut Simulation) {}

    /// End the test ([`LabTest::release`]) and return its result (of the steps run so far, if
    /// it has not ended).
    ///
    /// # Errors
    /// A result that cannot be formed (no sample yet; a triaxial test still in its hydrostatic
    /// stage).
    fn finish(self, sim: &mut Simulation) -> Result<Self::Result>;

    /// Check a run restored from a checkpoint against its simulation `sim` before it goes on:
    /// valid settings, walls and particles that exist, per-sample series of one length.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming the field (`uniaxial.top`, `gauges.lower[3]`).
    fn check_resumable(&self, sim: &Simulation) -> Result<()>;
}

/// What a finished laboratory test produced, as the writers of its run directory and the
/// studies read it.
pub trait LabResult {
    /// Which test.
    fn kind(&self) -> TestKind;

    /// The simulation's step counter at each sample (a break logged at step `k` is counted in
    /// the samples with `sample_step > k`).
    fn sample_step(&self) -> &[u64];

    /// Simulated time of each sample \[s\].
    fn time_s(&self) -> &[Real];

    /// Mean unbalanced and mean contact force per sample \[N\].
    fn force_means(&self) -> &[(Real, Real)];

    /// The headline numbers of the test (`summary.json`); `options` choose the analysis of a
    /// compression curve.
    fn report(&self, ctx: &ReportContext, options: &ReportOptions) -> TestReport;

    /// The test's own columns of `history.csv` (strains and stresses, per sample).
    fn history(&self) -> SampleTable;

    /// What `stress_strain.png` and `cracks.png` show; `report` is this test's report (the
    /// titles state its peak and thresholds).
    fn figures(&self, report: &TestReport) -> TestFigures;

    /// The stress-strain curve, `None` for a test that measures a force against a
    /// displacement (Brazilian).
    fn stress_strain(&self) -> Option<StressStrain>;
}

/// The [`LabResult`] accessors of a result with the fields `sample_step`, `time_s` and
/// `force_means`.
macro_rules! sample_series {
    () => {
        fn sample_step(&self) -> &[u64] {
            &self.sample_step
        }

        fn time_s(&self) -> &[Real] {
            &self.time_s
        }

        fn force_means(&self) -> &[(Real, Real)] {
            &self.force_means
        }
    };
}
pub(crate) use sample_series;

/// Run a whole test: [`LabTest::start`], [`LabTest::advance`] to the end and
/// [`LabTest::finish`]; what the protocol applied to the particles is released whatever the
/// outcome. `progress(step, value)` at every sample.
///
/// # Errors
/// Those of the three calls.
pub fn run_test<T: LabTest>(
    sim: &mut Simulation,
    settings: &T::Settings,
    stress_area: StressArea,
    mut progress: impl FnMut(u64, Real),
) -> Result<T::Result> {
    let mut run = T::start(sim, settings, stress_area)?;
    loop {
        match run.advance(sim, u64::MAX, &mut progress) {
            Ok(true) => return run.finish(sim),
            Ok(false) => {}
            Err(e) => {
                run.release(sim);
                return Err(e);
            }
        }
    }
}

/// `stress_area` must be [`StressArea::Auto`] for a test with its own area (`test` names it).
pub(crate) fn own_stress_area(test: &str, stress_area: StressArea) -> Result<()> {
    if stress_area.is_auto() {
        return Ok(());
    }
    Err(GtmError::invalid(
        "stress_area",
        format!("{stress_area:?}"),
        format!(
            "the {test} test has its own area (the confining wall's section; the disc's 2F/(pi D \
             t)); only the uniaxial and direct tension tests take a stress area"
        ),
    ))
}

/// A test protocol with its settings (SI units), as a job records it in `run.ron` and a study
/// lists it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Protocol {
    /// Uniaxial compression.
    Uniaxial(UniaxialSettings),
    /// Triaxial compression.
    Triaxial(TriaxialSettings),
    /// Direct tension.
    DirectTension(TensionSettings),
    /// Brazilian disc.
    Brazilian(BrazilianSettings),
}

/// `$body` with `$x` bound to the inner value of whichever variant `$value` (of `$enum`) is.
macro_rules! each {
    ($enum:ident, $value:expr, $x:ident => $body:expr) => {
        match $value {
            $enum::Uniaxial($x) => $body,
            $enum::Triaxial($x) => $body,
            $enum::DirectTension($x) => $body,
            $enum::Brazilian($x) => $body,
        }
    };
}

impl Protocol {
    /// Which test.
    pub fn kind(&self) -> TestKind {
        match self {
            Protocol::Uniaxial(_) => TestKind::Uniaxial,
            Protocol::Triaxial(_) => TestKind::Triaxial,
            Protocol::DirectTension(_) => TestKind::DirectTension,
            Protocol::Brazilian(_) => TestKind::Brazilian,
        }
    }

    /// Name used in outputs: `uniaxial`, `triaxial`, `direct_tension`, `brazilian`.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// The step budget of the loading stage.
    pub fn max_steps(&self) -> u64 {
        each!(Protocol, self, s => s.max_steps)
    }

    /// Start the test on `sim` ([`LabTest::start`]).
    ///
    /// # Errors
    /// Those of the protocol's [`LabTest::start`].
    pub fn start(&self, sim: &mut Simulation, stress_area: StressArea) -> Result<RunningTest> {
        Ok(match self {
            Protocol::Uniaxial(s) => {
                RunningTest::Uniaxial(UniaxialRun::start(sim, s, stress_area)?)
            }
            Protocol::Triaxial(s) => {
                RunningTest::Triaxial(TriaxialRun::start(sim, s, stress_area)?)
            }
            Protocol::DirectTension(s) => {
                RunningTest::DirectTension(TensionRun::start(sim, s, stress_area)?)
            }
            Protocol::Brazilian(s) => {
                RunningTest::Brazilian(BrazilianRun::start(sim, s, stress_area)?)
            }
        })
    }
}

/// Any of the four tests in progress: the protocol state a test checkpoint holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RunningTest {
    /// Uniaxial compression.
    Uniaxial(UniaxialRun),
    /// Triaxial compression.
    Triaxial(TriaxialRun),
    /// Direct tension.
    DirectTension(TensionRun),
    /// Brazilian disc.
    Brazilian(BrazilianRun),
}

impl RunningTest {
    /// Which test.
    pub fn kind(&self) -> TestKind {
        match self {
            RunningTest::Uniaxial(_) => TestKind::Uniaxial,
            RunningTest::Triaxial(_) => TestKind::Triaxial,
            RunningTest::DirectTension(_) => TestKind::DirectTension,
            RunningTest::Brazilian(_) => TestKind::Brazilian,
        }
    }
}

impl LabTest for RunningTest {
    type Settings = Protocol;
    type Result = FinishedTest;

    fn start(sim: &mut Simulation, settings: &Protocol, stress_area: StressArea) -> Result<Self> {
        settings.start(sim, stress_area)
    }

    fn advance(
        &mut self,
        sim: &mut Simulation,
        budget: u64,
        progress: &mut impl FnMut(u64, Real),
    ) -> Result<bool> {
        each!(RunningTest, self, r => r.advance(sim, budget, progress))
    }

    fn steps(&self) -> u64 {
        each!(RunningTest, self, r => r.steps())
    }

    fn release(&self, sim: &mut Simulation) {
        each!(RunningTest, self, r => r.release(sim))
    }

    fn finish(self, sim: &mut Simulation) -> Result<FinishedTest> {
        Ok(match self {
            RunningTest::Uniaxial(r) => FinishedTest::Uniaxial(r.finish(sim)?),
            RunningTest::Triaxial(r) => FinishedTest::Triaxial(r.finish(sim)?),
            RunningTest::DirectTension(r) => FinishedTest::DirectTension(r.finish(sim)?),
            RunningTest::Brazilian(r) => FinishedTest::Brazilian(r.finish(sim)?),
        })
    }

    fn check_resumable(&self, sim: &Simulation) -> Result<()> {
        each!(RunningTest, self, r => r.check_resumable(sim))
    }
}

/// Any of the four tests' results.
#[derive(Debug, Clone)]
pub enum FinishedTest {
    /// Uniaxial compression.
    Uniaxial(UniaxialResult),
    /// Triaxial compression.
    Triaxial(TriaxialResult),
    /// Direct tension.
    DirectTension(TensionResult),
    /// Brazilian disc.
    Brazilian(BrazilianResult),
}

impl LabResult for FinishedTest {
    fn kind(&self) -> TestKind {
        each!(FinishedTest, self, r => r.kind())
    }

    fn sample_step(&self) -> &[u64] {
        each!(FinishedTest, self, r => r.sample_step())
    }

    fn time_s(&self) -> &[Real] {
        each!(FinishedTest, self, r => r.time_s())
    }

    fn force_means(&self) -> &[(Real, Real)] {
        each!(FinishedTest, self, r => r.force_means())
    }

    fn report(&self, ctx: &ReportContext, options: &ReportOptions) -> TestReport {
        each!(FinishedTest, self, r => r.report(ctx, options))
    }

    fn history(&self) -> SampleTable {
        each!(FinishedTest, self, r => r.history())
    }

    fn figures(&self, report: &TestReport) -> TestFigures {
        each!(FinishedTest, self, r => r.figures(report))
    }

    fn stress_strain(&self) -> Option<StressStrain> {
        each!(FinishedTest, self, r => r.stress_strain())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::triaxial::Confinement;
    use gtm_core::Vec3;
    use gtm_sim::reference::{benchmark_granite, benchmark_particles};
    use gtm_sim::SimSettings;

    /// About 60 loose spheres in a 3 × 3 × 6 mm box (nothing is stepped).
    fn specimen() -> Simulation {
        let size = Vec3::new(3.0, 3.0, 6.0) * 1e-3;
        let (pos, rad) =
            gtm_sim::reference_packings::relaxed_box_packing(60, size, 0.3e-3, 0.45e-3, 3, 10);
        let p = benchmark_particles(&pos, &rad, false);
        Simulation::new(p, vec![benchmark_granite()], vec![], SimSettings::default()).unwrap()
    }

    fn protocols() -> [Protocol; 5] {
        [
            Protocol::Uniaxial(UniaxialSettings::default()),
            Protocol::Triaxial(TriaxialSettings::default()),
            Protocol::Triaxial(TriaxialSettings {
                confinement: Confinement::Membrane,
                ..Default::default()
            }),
            Protocol::DirectTension(TensionSettings {
                grip_thickness_m: 1e-3,
                ..Default::default()
            }),
            Protocol::Brazilian(BrazilianSettings::default()),
        ]
    }

    #[test]
    fn a_protocol_names_its_test_and_reads_as_before() {
        let names: Vec<&str> = protocols().iter().map(|p| p.name()).collect();
        assert_eq!(
            names,
            [
                "uniaxial",
                "triaxial",
                "triaxial",
                "direct_tension",
                "brazilian"
            ]
        );
        for p in protocols() {
            assert_eq!(p.max_steps(), 2_000_000);
            let text = serde_json::to_string(&p).unwrap();
            let back: Protocol = serde_json::from_str(&text).unwrap();
            assert_eq!(back, p, "{text}");
        }
        // The settings of a wall test are written without the confinement (study inputs and
        // run.ron keep their form), those of a membrane test with it.
        let [_, wall, membrane, _, _] = protocols();
        assert!(!serde_json::to_string(&wall)
            .unwrap()
            .contains("confinement"));
        assert!(serde_json::to_string(&membrane)
            .unwrap()
            .contains(r#""confinement":"membrane""#));
    }

    /// Every test started on a specimen survives a binary round trip with its settings (the
    /// checkpoint of a test), and reports its own kind.
    #[test]
    fn running_tests_survive_a_binary_round_trip() {
        for p in protocols() {
            let mut sim = specimen();
            let run = p.start(&mut sim, StressArea::Auto).unwrap();
            assert_eq!(run.kind(), p.kind());
            assert_eq!(run.steps(), 0);
            run.check_resumable(&sim).unwrap();
            let bytes = bincode::serialize(&run).unwrap();
            let back: RunningTest = bincode::deserialize(&bytes).unwrap();
            assert_eq!(back, run, "{}", p.name());
            back.release(&mut sim);
        }
    }

    #[test]
    fn tests_with_their_own_area_refuse_another() {
        let fixed = StressArea::Fixed { area_m2: 1e-5 };
        for p in protocols() {
            let mut sim = specimen();
            let r = p.start(&mut sim, fixed);
            match p.kind() {
                TestKind::Triaxial | TestKind::Brazilian => {
                    let e = r.unwrap_err().to_string();
                    assert!(e.contains("stress_area") && e.contains(p.name()), "{e}");
                }
                TestKind::Uniaxial | TestKind::DirectTension => assert!(r.is_ok()),
            }
        }
    }

    #[test]
    fn invalid_settings_are_refused_by_name_before_the_specimen_is_touched() {
        let mut sim = specimen();
        let walls = sim.walls.len();
        let p = Protocol::Triaxial(TriaxialSettings {
            sample_interval_steps: 0,
            ..Default::default()
        });
        let e = p.start(&mut sim, StressArea::Auto).unwrap_err().to_string();
        assert!(e.contains("triaxial.sample_interval_steps"), "{e}");
        assert_eq!(sim.walls.len(), walls);
    }
}
