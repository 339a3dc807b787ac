//! The files of a test run: staging directory, `history.csv`, `cracks.csv`, crack-disc and
//! particle VTU frames, the specimen VTU files.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use gtm_core::contact::BreakMode;
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_lab::{category_counts_at_steps, report::class_name, CrackCategory, LabResult};
use gtm_sim::{BondLaw, CrackRecord, Simulation};

use gtm_io::atomic::{io_err, write_atomic};
use gtm_io::history::HistoryWriter;
use gtm_io::particles_csv::fmt_real;
use gtm_io::vtk::{write_discs_vtu, write_points_vtu, PointData, PvdIndex};

static STAGE_COUNTER: AtomicU64 = AtomicU64::new(0);

/// The crack-count columns of `history.csv`: cumulative counts since the start of the test, the
/// total then the four categories.
pub const HISTORY_CRACK_COLUMNS: [&str; 5] = [
    "cracks_total",
    "cracks_intra_grain_tensile",
    "cracks_intra_grain_shear",
    "cracks_grain_boundary_tensile",
    "cracks_grain_boundary_shear",
];

/// Header of `cracks.csv`, one row per break: the step (the simulation's step counter when it
/// broke) and time, the crack centre \[m\], its unit normal, radius \[m\] and area `π r²`
/// \[m²\], the law (`flat_joint`, `parallel_bond`), the mode (`tension`, `shear`), the category
/// (`intra_grain_tensile`, ...), the contact-class tag and name, the two particles, the
/// flat-joint element (0 for a parallel bond), the tensile and shear stress at failure and the
/// strength exceeded \[Pa\], and the strain energy stored in the bond or element just before it
/// broke \[J\].
pub const CRACKS_CSV_HEADER: &str = "step,time_s,x_m,y_m,z_m,normal_x,normal_y,normal_z,radius_m,\
area_m2,law,mode,category,class_tag,class_name,particle_i,particle_j,element,sigma_pa,tau_pa,\
strength_pa,energy_j";

/// A run directory being written: a hidden sibling directory renamed into place by
/// [`Staging::commit`] and removed if dropped uncommitted.
pub(crate) struct Staging {
    tmp: PathBuf,
    dest: PathBuf,
    done: bool,
}

fn out_error(dest: &Path, reason: &str) -> GtmError {
    GtmError::invalid("out_dir", dest.display(), reason)
}

/// `dest` may be replaced: absent, an empty directory, or a previous run directory.
fn check_dest(dest: &Path) -> Result<()> {
    if !dest.exists() {
        return Ok(());
    }
    if !dest.is_dir() {
        return Err(out_error(dest, "exists and is not a directory"));
    }
    let empty = std::fs::read_dir(dest)
        .map_err(|e| io_err(dest, "cannot read directory", e))?
        .next()
        .is_none();
    if empty || dest.join("run.ron").is_file() {
        Ok(())
    } else {
        Err(out_error(
            dest,
            "exists, is not empty and is not a gtm run directory (no run.ron); choose another directory",
        ))
    }
}

/// Clear what stopped processes left beside the run directory `name` in `parent`: their
/// staging directories `.{name}.partial-<pid>-<n>` are removed; a previous run they had moved
/// aside as `.{name}.old-<pid>-<n>` (stopped between the two renames of
/// [`Staging::commit`]) is moved back to `name` if that is free, removed otherwise; the
/// temporary files of a checkpoint write they left are removed. Where
/// running processes cannot be listed (no `/proc`), nothing is touched.
fn remove_stale_stages(parent: &Path, name: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let dead = |rest: &str| {
        rest.split('-')
            .next()
            .and_then(|p| p.parse::<u32>().ok())
            .is_some_and(|pid| {
                pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists()
            })
    };
    let partial = format!(".{name}.partial-");
    let old = format!(".{name}.old-");
    // Temporary files of `write_atomic` (`.<file>.tmp.<pid>.<n>`) of the checkpoint beside.
    let ck_tmp = format!(".{name}.checkpoint.bin.tmp.");
    let dest = parent.join(name);
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().to_string();
        if file.strip_prefix(&partial).is_some_and(dead) {
            let _ = std::fs::remove_dir_all(e.path());
        } else if file
            .strip_prefix(&ck_tmp)
            .is_some_and(|r| dead(&r.replace('.', "-")))
        {
            let _ = std::fs::remove_file(e.path());
        } else if file.strip_prefix(&old).is_some_and(dead)
            && (dest.exists() || std::fs::rename(e.path(), &dest).is_err())
        {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

impl Staging {
    /// Check `dest` and create the staging directory beside it; staging directories of stopped
    /// processes beside it are removed.
    pub(crate) fn begin(dest: &Path) -> Result<Self> {
        check_dest(dest)?;
        let dest = std::path::absolute(dest).map_err(|e| io_err(dest, "bad path", e))?;
        let name = dest
            .file_name()
            .ok_or_else(|| out_error(&dest, "must name a directory"))?
            .to_string_lossy()
            .to_string();
        let parent = dest.parent().unwrap_or(Path::new(".")).to_path_buf();
        std::fs::create_dir_all(&parent)
            .map_err(|e| io_err(&parent, "cannot create directory", e))?;
        remove_stale_stages(&parent, &name);
        let n = STAGE_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = parent.join(format!(".{name}.partial-{}-{n}", std::process::id()));
        if tmp.exists() {
            let _ = std::fs::remove_dir_all(&tmp);
        }
        std::fs::create_dir_all(&tmp).map_err(|e| io_err(&tmp, "cannot create directory", e))?;
        Ok(Staging {
            tmp,
            dest,
            done: false,
        })
    }

    /// The staging directory to write into.
    pub(crate) fn path(&self) -> &Path {
        &self.tmp
    }

    /// Move the staging directory to its destination, replacing a previous run there.
    pub(crate) fn commit(mut self) -> Result<()> {
        gtm_io::fault::point("stage-before-commit", &self.dest.display().to_string());
        check_dest(&self.dest)?;
        if self.dest.exists() {
            let name = self.dest.file_name().unwrap_or_default().to_string_lossy();
            let n = STAGE_COUNTER.fetch_add(1, Ordering::Relaxed);
            let old = self
                .dest
                .with_file_name(format!(".{name}.old-{}-{n}", std::process::id()));
            std::fs::rename(&self.dest, &old)
                .map_err(|e| io_err(&self.dest, "cannot move the previous run aside", e))?;
            gtm_io::fault::point("stage-between-renames", &self.dest.display().to_string());
            if let Err(e) = std::fs::rename(&self.tmp, &self.dest) {
                let _ = std::fs::rename(&old, &self.dest);
                return Err(io_err(&self.dest, "cannot move the new run into place", e));
            }
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&self.tmp, &self.dest)
                .map_err(|e| io_err(&self.dest, "cannot move the new run into place", e))?;
        }
        self.done = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

fn ratio((fu, fc): (Real, Real)) -> Real {
    if fc > 0.0 {
        fu / fc
    } else {
        0.0
    }
}

/// `history.csv`: one row per sample (see the module docs of [`crate::lab`]): `time_s`, `step`,
/// the test's own columns ([`LabResult::history`]), the cumulative crack counts
/// ([`HISTORY_CRACK_COLUMNS`]) and `unbalanced_ratio`.
pub(crate) fn write_history(path: &Path, o: &impl LabResult, cracks: &[CrackRecord]) -> Result<()> {
    let (steps, times, means) = (o.sample_step(), o.time_s(), o.force_means());
    let own = o.history();
    let counts = category_counts_at_steps(cracks, steps);
    let rows: Vec<Vec<Real>> = own
        .rows
        .iter()
        .enumerate()
        .map(|(i, values)| {
            let mut r = vec![times[i], steps[i] as Real];
            r.extend_from_slice(values);
            let c = counts[i];
            r.push(c.iter().sum::<u64>() as Real);
            r.extend(c.iter().map(|&x| x as Real));
            r.push(ratio(means[i]));
            r
        })
        .collect();
    let mut cols: Vec<&str> = vec!["time_s", "step"];
    cols.extend(own.columns);
    cols.extend(HISTORY_CRACK_COLUMNS);
    cols.push("unbalanced_ratio");
    let mut w = HistoryWriter::create(path, &cols)?;
    w.set_flush_every(usize::MAX);
    w.push_rows(&rows)?;
    w.finish()
}

fn mode_name(m: BreakMode) -> &'static str {
    match m {
        BreakMode::Tension => "tension",
        BreakMode::Shear => "shear",
    }
}

fn csv_text(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&s.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(s);
    }
}

/// `cracks.csv`: [`CRACKS_CSV_HEADER`] and one row per record, in log order.
pub(crate) fn write_cracks_csv(
    path: &Path,
    cracks: &[CrackRecord],
    class_names: &[String],
) -> Result<()> {
    let mut s = String::with_capacity(200 * (cracks.len() + 1));
    s.push_str(CRACKS_CSV_HEADER);
    s.push('\n');
    for r in cracks {
        s.push_str(&r.step.to_string());
        for v in [
            r.time_s,
            r.position_m.x,
            r.position_m.y,
            r.position_m.z,
            r.normal.x,
            r.normal.y,
            r.normal.z,
            r.radius_m,
            std::f64::consts::PI * r.radius_m * r.radius_m,
        ] {
            s.push(',');
            fmt_real(&mut s, v);
        }
        for t in [
            r.law.name(),
            mode_name(r.mode),
            CrackCategory::of_record(r).name(),
        ] {
            s.push(',');
            s.push_str(t);
        }
        s.push(',');
        s.push_str(&r.tag.to_string());
        s.push(',');
        csv_text(&mut s, &class_name(class_names, r.tag));
        for k in [
            r.particles[0] as u64,
            r.particles[1] as u64,
            r.element as u64,
        ] {
            s.push(',');
            s.push_str(&k.to_string());
        }
        for v in [r.sigma_pa, r.tau_pa, r.strength_pa, r.energy_j] {
            s.push(',');
            fmt_real(&mut s, v);
        }
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

fn category_index(r: &CrackRecord) -> i64 {
    let c = CrackCategory::of_record(r);
    CrackCategory::ALL.iter().position(|&x| x == c).unwrap_or(0) as i64
}

fn write_crack_vtu(path: &Path, cracks: &[&CrackRecord]) -> Result<()> {
    let centres: Vec<Vec3> = cracks.iter().map(|r| r.position_m).collect();
    let normals: Vec<Vec3> = cracks.iter().map(|r| r.normal).collect();
    let radii: Vec<Real> = cracks.iter().map(|r| r.radius_m).collect();
    let step: Vec<i64> = cracks.iter().map(|r| r.step as i64).collect();
    let time: Vec<Real> = cracks.iter().map(|r| r.time_s).collect();
    let mode: Vec<i64> = cracks
        .iter()
        .map(|r| i64::from(r.mode == BreakMode::Shear))
        .collect();
    let category: Vec<i64> = cracks.iter().map(|r| category_index(r)).collect();
    let law: Vec<i64> = cracks
        .iter()
        .map(|r| i64::from(r.law == BondLaw::FlatJoint))
        .collect();
    let tag: Vec<i64> = cracks.iter().map(|r| r.tag as i64).collect();
    write_discs_vtu(
        path,
        &centres,
        &normals,
        &radii,
        &[
            PointData::Int("step", &step),
            PointData::Scalar("time_s", &time),
            PointData::Int("mode_shear", &mode),
            PointData::Int("category", &category),
            PointData::Int("law_flat_joint", &law),
            PointData::Int("class_tag", &tag),
        ],
    )
}

/// Crack-disc frames `cracks_NNNN.vtu` and their index `cracks.pvd`: up to `frames − 1` frames at
/// samples evenly spread along the run (the cracks logged before each), then a final frame with
/// every crack at `t_end`. Arrays: `normal`, `radius`, `step`, `time_s`, `mode_shear` (0
/// tension, 1 shear), `category` (0 intra-grain tensile, 1 intra-grain shear, 2 grain-boundary
/// tensile, 3 grain-boundary shear), `law_flat_joint` (1 flat joint, 0 parallel bond),
/// `class_tag`.
pub(crate) fn write_crack_frames(
    dir: &Path,
    o: &impl LabResult,
    cracks: &[CrackRecord],
    frames: usize,
    t_end: Real,
) -> Result<()> {
    let (steps, times) = (o.sample_step(), o.time_s());
    let n = steps.len();
    let k = frames.max(1);
    let mut idx: Vec<usize> = (0..k - 1)
        .filter(|_| n > 0)
        .map(|j| ((j + 1) * n).div_ceil(k).max(1) - 1)
        .filter(|&i| i + 1 < n)
        .collect();
    idx.dedup();
    let mut pvd = PvdIndex::new();
    let mut frame = 0usize;
    for &i in &idx {
        let subset: Vec<&CrackRecord> = cracks.iter().filter(|r| r.step < steps[i]).collect();
        let name = format!("cracks_{frame:04}.vtu");
        write_crack_vtu(&dir.join(&name), &subset)?;
        pvd.push(times[i], name)?;
        frame += 1;
    }
    let all: Vec<&CrackRecord> = cracks.iter().collect();
    let name = format!("cracks_{frame:04}.vtu");
    write_crack_vtu(&dir.join(&name), &all)?;
    let t_last = pvd.entries().last().map_or(Real::NEG_INFINITY, |e| e.0);
    pvd.push(t_end.max(t_last), name)?;
    pvd.write(&dir.join("cracks.pvd"))
}

fn write_particles_vtu(
    path: &Path,
    pos: &[Vec3],
    sim: &Simulation,
    displacement: &[Vec3],
    cracks_per_particle: &[i64],
) -> Result<()> {
    let p = &sim.particles;
    let mineral: Vec<i64> = p.mineral.iter().map(|&m| m as i64).collect();
    let grain: Vec<i64> = p.grain.iter().map(|&g| g as i64).collect();
    write_points_vtu(
        path,
        pos,
        &[
            PointData::Scalar("radius", &p.radius),
            PointData::Int("mineral", &mineral),
            PointData::Int("grain", &grain),
            PointData::Vector("displacement", displacement),
            PointData::Int("cracks", cracks_per_particle),
        ],
    )
}

/// `particles_initial.vtu` (positions `initial`, at `t_start`), `particles_final.vtu` and
/// `particles.pvd`. Arrays: `radius`, `mineral`, `grain`, `displacement` \[m\], `cracks` (breaks
/// of the contacts of the particle).
pub(crate) fn write_particle_frames(
    dir: &Path,
    sim: &Simulation,
    initial: &[Vec3],
    t_start: Real,
    cracks: &[CrackRecord],
) -> Result<()> {
    let n = sim.particles.len();
    write_particles_vtu(
        &dir.join("particles_initial.vtu"),
        initial,
        sim,
        &vec![Vec3::ZERO; n],
        &vec![0; n],
    )?;
    let disp: Vec<Vec3> = sim
        .particles
        .pos
        .iter()
        .zip(initial)
        .map(|(a, b)| *a - *b)
        .collect();
    let mut per = vec![0i64; n];
    for r in cracks {
        for &i in &r.particles {
            if let Some(c) = per.get_mut(i as usize) {
                *c += 1;
            }
        }
    }
    write_particles_vtu(
        &dir.join("particles_final.vtu"),
        &sim.particles.pos,
        sim,
        &disp,
        &per,
    )?;
    let mut pvd = PvdIndex::new();
    pvd.push(t_start, "particles_initial.vtu")?;
    pvd.push(sim.time.max(t_start), "particles_final.vtu")?;
    pvd.write(&dir.join("particles.pvd"))
}

/// `specimen.vtu` (particles: `radius`, `mineral`, `grain`) and `contacts.vtu` (one point per
/// bonded contact, at the middle of the overlap: `class_tag`, `law_flat_joint` (1 flat joint,
/// 0 parallel bond), `normal`).
pub(crate) fn write_specimen_vtu(dir: &Path, sim: &Simulation) -> Result<()> {
    let p = &sim.particles;
    let mineral: Vec<i64> = p.mineral.iter().map(|&m| m as i64).collect();
    let grain: Vec<i64> = p.grain.iter().map(|&g| g as i64).collect();
    write_points_vtu(
        &dir.join("specimen.vtu"),
        &p.pos,
        &[
            PointData::Scalar("radius", &p.radius),
            PointData::Int("mineral", &mineral),
            PointData::Int("grain", &grain),
        ],
    )?;
    let mut pts = Vec::new();
    let mut normals = Vec::new();
    let mut tags = Vec::new();
    let mut law = Vec::new();
    let pb = sim.parallel_bonds();
    let fj = sim.flat_joints();
    let all = pb
        .pairs
        .iter()
        .zip(&pb.tag)
        .map(|(p, t)| (*p, *t, 0))
        .chain(fj.pairs.iter().zip(&fj.tag).map(|(p, t)| (*p, *t, 1)));
    for ([i, j], tag, l) in all {
        let (i, j) = (i as usize, j as usize);
        let d = p.pos[j] - p.pos[i];
        let len = d.length();
        let n = if len > 0.0 { d / len } else { Vec3::Z };
        let overlap = p.radius[i] + p.radius[j] - len;
        pts.push(p.pos[i] + n * (p.radius[i] - 0.5 * overlap));
        normals.push(n);
        tags.push(tag as i64);
        law.push(l);
    }
    write_points_vtu(
        &dir.join("contacts.vtu"),
        &pts,
        &[
            PointData::Int("class_tag", &tags),
            PointData::Int("law_flat_joint", &law),
            PointData::Vector("normal", &normals),
        ],
    )
}
