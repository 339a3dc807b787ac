//! Checkpoints of a running test: a long test (a paper-size UCS takes hours) written
//! every [`Checkpointing::interval_s`] of wall time, atomically, to `<run dir>.checkpoint.bin`
//! beside its run directory, and resumed from there with [`Checkpointing::resume`]
//! (`gtm ucs|triaxial|tension|brazilian|envelope --resume`). A resumed test gives the result of
//! an uninterrupted one, bit for bit.
//! The file is removed once the run directory is written.

use std::path::{Path, PathBuf};

use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_lab::{LabTest, RunningTest};
use gtm_sim::{envelope, Simulation};
use serde::{Deserialize, Serialize};

use super::RunRecord;
use gtm_io::atomic::write_atomic;

/// When to checkpoint a test, and whether to resume from a checkpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checkpointing {
    /// Wall time between two checkpoints \[s\].
    pub interval_s: Real,
    /// Continue from the checkpoint beside the run directory, if there is one.
    pub resume: bool,
}

impl Default for Checkpointing {
    /// Every 10 minutes; no resume.
    fn default() -> Self {
        Checkpointing {
            interval_s: 600.0,
            resume: false,
        }
    }
}

/// The checkpoint file of the run directory `dir`: `<dir>.checkpoint.bin` beside it.
pub fn checkpoint_path(dir: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "run".into());
    dir.with_file_name(format!("{name}.checkpoint.bin"))
}

/// What a checkpoint holds: the inputs it was written for, the simulation, the protocol state
/// and what the run directory needs from the start of the test.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct TestCheckpoint {
    /// `run.ron` of the test (threads left out: results do not depend on them), as RON text.
    pub inputs: String,
    /// [`Simulation::checkpoint`] bytes.
    pub sim: Vec<u8>,
    /// The protocol state, its settings included.
    pub run: RunningTest,
    pub cracks0: usize,
    pub initial: Vec<Vec3>,
    pub t_start: Real,
    pub contacts: usize,
    /// Wall time of the test before the checkpoint \[s\].
    pub elapsed_s: Real,
}

/// The record as compared between a checkpoint and a resumed run.
pub(crate) fn inputs_of(record: &RunRecord) -> Result<String> {
    let mut r = record.clone();
    r.threads = None;
    ron::ser::to_string(&r).map_err(|e| GtmError::Io {
        path: "checkpoint".into(),
        message: e.to_string(),
    })
}

/// Magic of a test checkpoint file, in the envelope of [`gtm_sim::envelope`]. Format version
/// 3: the triaxial run holds its settings (version 2: the stress-area rule of the uniaxial and
/// tension runs).
pub const TEST_CHECKPOINT_MAGIC: &[u8; 8] = b"GTMLAB03";

pub(crate) fn write(path: &Path, ck: &TestCheckpoint) -> Result<()> {
    let bytes = envelope::encode(TEST_CHECKPOINT_MAGIC, ck, &path.display().to_string())?;
    write_atomic(path, &bytes)
}

/// Read the checkpoint at `path` and check that it was written for `inputs`.
///
/// # Errors
/// [`GtmError::Io`] when it cannot be read, [`GtmError::Parse`] when it is not a checkpoint of
/// this version, [`GtmError::InvalidInput`] naming `checkpointing.resume` when its inputs differ.
pub(crate) fn read(path: &Path, inputs: &str) -> Result<(TestCheckpoint, Simulation)> {
    let bytes = std::fs::read(path).map_err(|e| GtmError::Io {
        path: path.display().to_string(),
        message: format!("cannot read the checkpoint: {e}"),
    })?;
    decode(&bytes, &path.display().to_string(), inputs)
}

/// [`read`] from bytes; `source` names the file in errors.
pub(crate) fn decode(
    bytes: &[u8],
    source: &str,
    inputs: &str,
) -> Result<(TestCheckpoint, Simulation)> {
    let ck: TestCheckpoint =
        envelope::decode(TEST_CHECKPOINT_MAGIC, bytes, source).map_err(|e| match e {
            GtmError::Parse {
                file,
                line,
                message,
            } => GtmError::Parse {
                file,
                line,
                message: format!("not a gtm test checkpoint of this version: {message}"),
            },
            e => e,
        })?;
    if ck.inputs != inputs {
        return Err(GtmError::invalid(
            "checkpointing.resume",
            source,
            "the checkpoint was written for other inputs (rock, specimen, protocol, analysis or \
             version); run without `checkpointing.resume` to start again",
        ));
    }
    let in_file = |e: GtmError| match e {
        GtmError::Parse { line, message, .. } => GtmError::Parse {
            file: source.to_string(),
            line,
            message,
        },
        GtmError::InvalidInput {
            field,
            value,
            reason,
        } => GtmError::InvalidInput {
            field: format!("{source}: {field}"),
            value,
            reason,
        },
        e => e,
    };
    let sim = Simulation::from_checkpoint(&ck.sim).map_err(in_file)?;
    ck.check(&sim).map_err(in_file)?;
    Ok((ck, sim))
}

impl TestCheckpoint {
    /// Check the test's part of the checkpoint against its simulation `sim`.
    fn check(&self, sim: &Simulation) -> Result<()> {
        let bad = |field: &str, value: String, reason: String| {
            GtmError::invalid(format!("checkpoint: {field}"), value, reason)
        };
        if let Some(path) = gtm_core::finite::first_nan(self) {
            return Err(bad(&path, "NaN".into(), "a checkpoint holds no NaN".into()));
        }
        let n = sim.particles.len();
        if self.initial.len() != n {
            return Err(bad(
                "initial",
                self.initial.len().to_string(),
                format!("must hold one position per particle ({n})"),
            ));
        }
        if let Some(i) = self.initial.iter().position(|x| !x.is_finite()) {
            return Err(bad(
                &format!("initial[{i}]"),
                self.initial[i].to_string(),
                "must be finite".into(),
            ));
        }
        if self.cracks0 > sim.cracks.len() {
            return Err(bad(
                "cracks0",
                self.cracks0.to_string(),
                format!("the simulation holds {} cracks", sim.cracks.len()),
            ));
        }
        if !(self.t_start.is_finite() && self.t_start <= sim.time) {
            return Err(bad(
                "t_start",
                self.t_start.to_string(),
                format!("must be finite and at most the simulated time {}", sim.time),
            ));
        }
        if !(self.elapsed_s.is_finite() && self.elapsed_s >= 0.0) {
            return Err(bad(
                "elapsed_s",
                self.elapsed_s.to_string(),
                "must be a finite number >= 0".into(),
            ));
        }
        self.run.check_resumable(sim).map_err(|e| match e {
            GtmError::InvalidInput {
                field,
                value,
                reason,
            } => GtmError::InvalidInput {
                field: format!("checkpoint: run.{field}"),
                value,
                reason,
            },
            e => e,
        })
    }
}

/// Writes the checkpoints of one test run at most every `interval_s` of wall time.
pub(crate) struct Saver {
    pub path: PathBuf,
    pub inputs: String,
    pub interval_s: Real,
    pub last: std::time::Instant,
    pub cracks0: usize,
    pub initial: Vec<Vec3>,
    pub t_start: Real,
    pub contacts: usize,
    /// Wall time before this process took the test up \[s\], and when it did.
    pub elapsed_before: Real,
    pub clock: std::time::Instant,
}

impl Saver {
    /// Write a checkpoint of `sim` and the protocol state if `interval_s` has passed.
    pub fn maybe_save(
        &mut self,
        sim: &Simulation,
        state: impl FnOnce() -> RunningTest,
    ) -> Result<()> {
        if self.last.elapsed().as_secs_f64() < self.interval_s {
            return Ok(());
        }
        let ck = TestCheckpoint {
            inputs: self.inputs.clone(),
            sim: sim.checkpoint()?,
            run: state(),
            cracks0: self.cracks0,
            initial: self.initial.clone(),
            t_start: self.t_start,
            contacts: self.contacts,
            elapsed_s: self.elapsed_before + self.clock.elapsed().as_secs_f64(),
        };
        write(&self.path, &ck)?;
        self.last = std::time::Instant::now();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    //! The test checkpoint reader through the fuzzer of [`gtm_io::fuzz`]: checkpoints of the four
    //! protocols half-way on a small flat-jointed cylinder, mutated as read and mutated then
    //! sealed again (so that the content reaches the decoder and the checks against the
    //! simulation); every accepted checkpoint is resumed for a few steps and finished. The long
    //! run (`GTM_FUZZ_INPUTS`, default 10,000 per form) is ignored:
    //! `cargo test --release -p gtm-jobs --lib lab::checkpoint -- --ignored --nocapture`.

    use super::*;
    use gtm_contact::BondStrength;
    use gtm_core::material::Material;
    use gtm_core::particles::ParticleStore;
    use gtm_io::fuzz::{fuzz, Check};
    use gtm_lab::{
        BrazilianSettings, Confinement, DiscAxis, Protocol, StressArea, TensionSettings, TestKind,
        TriaxialSettings, UniaxialSettings,
    };
    use gtm_sim::SimSettings;
    use std::sync::Arc;
    use std::time::Duration;

    const INPUTS: &str = "test inputs";

    /// A flat-jointed cylinder of about 150 particles (3 x 6 mm).
    fn cylinder() -> Simulation {
        let size = Vec3::new(3.0, 3.0, 6.0) * 1e-3;
        let (pos, rad) =
            gtm_geom::reference_packings::relaxed_box_packing(220, size, 0.25e-3, 0.4e-3, 9, 30);
        let axis = Vec3::new(1.5e-3, 1.5e-3, 0.0);
        let mut p = ParticleStore::new();
        for (x, r) in pos.iter().zip(&rad) {
            let d = *x - axis;
            if (d.x * d.x + d.y * d.y).sqrt() + r <= 1.5e-3 {
                p.push(*x, *r, 2650.0, 0).unwrap();
            }
        }
        let mat = Material {
            name: "rock".into(),
            density_kg_m3: 2650.0,
            effective_modulus_pa: 20e9,
            stiffness_ratio: 1.5,
            friction: 0.5,
            normal_damping_ratio: 0.0,
            shear_damping_ratio: 0.0,
        };
        let settings = SimSettings {
            local_damping: 0.7,
            record_cracks: true,
            ..Default::default()
        };
        let mut sim = Simulation::new(p, vec![mat], vec![], settings).unwrap();
        let strength = BondStrength::new(3e6, 9e6, 30f64.to_radians()).unwrap();
        sim.install_uniform_flat_joints(0.02e-3, 20e9, 1.5, 0.5, strength)
            .unwrap();
        sim
    }

    fn uniaxial() -> UniaxialSettings {
        UniaxialSettings {
            platen_speed_m_s: 0.2,
            ramp_steps: 100,
            sample_interval_steps: 20,
            ..Default::default()
        }
    }

    fn triaxial() -> TriaxialSettings {
        TriaxialSettings {
            confining_stress_pa: 2e6,
            hydrostatic_tolerance: 0.05,
            platen_speed_m_s: 0.2,
            ramp_steps: 100,
            hydrostatic_max_steps: 20_000,
            sample_interval_steps: 20,
            confinement: Confinement::Membrane,
            ..Default::default()
        }
    }

    fn tension() -> TensionSettings {
        TensionSettings {
            grip_thickness_m: 1e-3,
            grip_speed_m_s: 0.2,
            ramp_steps: 100,
            sample_interval_steps: 20,
            ..Default::default()
        }
    }

    fn brazilian() -> BrazilianSettings {
        BrazilianSettings {
            platen_speed_m_s: 0.2,
            ramp_steps: 100,
            sample_interval_steps: 20,
            disc_axis: DiscAxis::Z,
            ..Default::default()
        }
    }

    /// The payload bytes of `v` (bincode, as in the envelope).
    fn bincode_of<T: Serialize>(v: &T) -> Vec<u8> {
        envelope::encode(b"GTMTEST0", v, "state").unwrap()[envelope::HEADER_LEN..].to_vec()
    }

    fn checkpoint_of(sim: &Simulation, run: RunningTest) -> Vec<u8> {
        let ck = TestCheckpoint {
            inputs: INPUTS.into(),
            sim: sim.checkpoint().unwrap(),
            run,
            cracks0: 0,
            initial: sim.particles.pos.clone(),
            t_start: 0.0,
            contacts: sim.flat_joints().len(),
            elapsed_s: 1.0,
        };
        envelope::encode(TEST_CHECKPOINT_MAGIC, &ck, "seed").unwrap()
    }

    /// One checkpoint per protocol (and the triaxial test with a lateral wall), 600 steps in
    /// (the triaxial ones in their hydrostatic stage, as this small specimen settles slowly).
    fn corpus() -> Vec<Vec<u8>> {
        let base = cylinder();
        let protocols = [
            Protocol::Uniaxial(uniaxial()),
            Protocol::Triaxial(triaxial()),
            Protocol::Triaxial(TriaxialSettings {
                confinement: Confinement::Wall,
                ..triaxial()
            }),
            Protocol::DirectTension(tension()),
            Protocol::Brazilian(brazilian()),
        ];
        protocols
            .iter()
            .map(|p| {
                let mut sim = base.clone();
                let mut r = p.start(&mut sim, StressArea::Auto).unwrap();
                r.advance(&mut sim, 600, &mut |_, _| {}).unwrap();
                checkpoint_of(&sim, r)
            })
            .collect()
    }

    /// Decode, resume three steps, finish: `Ok` or a clear error.
    fn resume(bytes: &[u8]) -> Result<()> {
        let (ck, mut sim) = decode(bytes, "fuzz.checkpoint.bin", INPUTS)?;
        let mut run = ck.run;
        let out = run.advance(&mut sim, 3, &mut |_, _| {});
        if let Err(e) = out {
            run.release(&mut sim);
            return Err(e);
        }
        run.finish(&mut sim).map(|_| ())
    }

    fn run(inputs: usize) {
        let corpus = corpus();
        for (k, c) in corpus.iter().enumerate() {
            decode(c, "seed", INPUTS)
                .unwrap_or_else(|e| panic!("seed checkpoint {k} does not decode: {e}"));
            if let Err(e) = resume(c) {
                eprintln!("seed checkpoint {k} resumes to: {e}");
            }
        }
        let payloads: Vec<Vec<u8>> = corpus
            .iter()
            .map(|c| c[envelope::HEADER_LEN..].to_vec())
            .collect();
        // The protocol states alone, each put back into its checkpoint.
        let decoded: Vec<TestCheckpoint> = corpus
            .iter()
            .map(|c| envelope::decode(TEST_CHECKPOINT_MAGIC, c, "seed").unwrap())
            .collect();
        let states: Vec<Vec<u8>> = decoded.iter().map(|ck| bincode_of(&ck.run)).collect();
        let kinds: Vec<TestKind> = decoded.iter().map(|ck| ck.run.kind()).collect();
        let sims: Vec<(Vec<u8>, Vec<Vec3>)> = decoded
            .iter()
            .map(|ck| (ck.sim.clone(), ck.initial.clone()))
            .collect();
        let with_state: Arc<Check> = Arc::new(move |b: &[u8]| {
            let run: RunningTest = envelope::decode_payload(b, "run state")?;
            // The (first) checkpoint of the same test.
            let k = kinds.iter().position(|&t| t == run.kind()).unwrap_or(0);
            let ck = TestCheckpoint {
                inputs: INPUTS.into(),
                sim: sims[k].0.clone(),
                run,
                cracks0: 0,
                initial: sims[k].1.clone(),
                t_start: 0.0,
                contacts: 0,
                elapsed_s: 0.0,
            };
            resume(&envelope::encode(TEST_CHECKPOINT_MAGIC, &ck, "ck")?)
        });
        let raw: Arc<Check> = Arc::new(|b: &[u8]| resume(b));
        let resealed: Arc<Check> =
            Arc::new(|b: &[u8]| resume(&envelope::seal(TEST_CHECKPOINT_MAGIC, b)));
        for (name, corpus, check, seed) in [
            ("test checkpoint", &corpus, raw, 2000),
            ("test checkpoint, resealed", &payloads, resealed, 2001),
            ("test checkpoint, protocol state", &states, with_state, 2002),
        ] {
            let s = fuzz(corpus, inputs, seed, Duration::from_secs(20), check)
                .unwrap_or_else(|f| panic!("fuzzing the {name} reader: {f}"));
            eprintln!(
                "{name:<34} {:>6} inputs: {:>6} accepted, {:>6} refused, slowest {:.3} s, total {:.1} s",
                s.inputs, s.accepted, s.refused, s.slowest_s, s.total_s
            );
            for (kind, n) in s.kinds.iter().take(12) {
                eprintln!("    {n:>6}  {kind}");
            }
            assert_eq!(s.inputs, inputs);
            assert!(s.refused > 0);
        }
    }

    #[test]
    fn test_checkpoints_survive_mutated_inputs() {
        run(200);
    }

    #[test]
    #[ignore = "long: 10,000 inputs per form (GTM_FUZZ_INPUTS), minutes"]
    fn test_checkpoints_survive_mutated_inputs_long() {
        run(std::env::var("GTM_FUZZ_INPUTS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(10_000));
    }

    #[test]
    fn other_inputs_and_damaged_files_are_refused_by_name() {
        let c = &corpus()[0];
        let e = decode(c, "x.checkpoint.bin", "other inputs")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("checkpointing.resume") && e.contains("x.checkpoint.bin"),
            "{e}"
        );
        let e = decode(&c[..c.len() / 2], "x.checkpoint.bin", INPUTS)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x.checkpoint.bin") && e.contains("truncated"),
            "{e}"
        );
        let e = decode(b"GTMSIM01", "x.checkpoint.bin", INPUTS)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a GTMLAB03 file"), "{e}");
    }
}
