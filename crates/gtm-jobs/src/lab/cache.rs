//! The specimen cache: a generated specimen stored under its [`gtm_texture::cache_key`] and
//! loaded instead of generating it again.
//!
//! One file per specimen, `specimen-<key as 16 hex digits>.bin`, holding (bincode, in the
//! checksummed envelope of [`gtm_sim::envelope`] with the magic [`CACHE_MAGIC`]) the format
//! version, the key, the RON text of `(rock, spec)` (compared on loading, so that a hash
//! collision or an edited file can never hand back the wrong specimen), the exact
//! [`Simulation::checkpoint`] of the bonded specimen, its statistics, contact classes and grain
//! seeds. A file that cannot be read, or is of another format or other inputs, is ignored and
//! regenerated. Written atomically.
//!
//! The packing is cached on its own too, `packing-<pack key as 16 hex digits>.bin`
//! ([`gtm_texture::pack_cache_key`]: the packing parameters, the packing friction, the vessel
//! and the seed; magic [`PACKING_MAGIC`]): specimens that differ only in their texture (grain
//! shape, micro-parameters other than the friction, attenuation, installation gap) share it, so
//! an aspect-ratio or dip sweep packs once. A specimen made from a cached packing is bit for
//! bit the one [`gtm_texture::generate`] makes (`generate` is `pack` then `apply_texture`).

use std::path::{Path, PathBuf};

use gtm_core::{GtmError, Result};
use gtm_sim::Simulation;
use gtm_texture::texture::Seed;
use gtm_texture::{
    cache_key, pack_cache_key, ContactClass, PackedSpecimen, Rock, Specimen, SpecimenSpec,
    SpecimenStats,
};
use serde::{Deserialize, Serialize};

use gtm_io::atomic::write_atomic;

/// Version of the cache file layout (bumped when it changes).
pub const CACHE_FORMAT: u32 = 3;

/// Class tags of a cache file are below this (the texture gives `s + s(s+1)/2` classes for `s`
/// minerals).
const MAX_CLASS_TAG: u32 = 1 << 16;

/// Magic of a cache file.
pub const CACHE_MAGIC: &[u8; 8] = b"GTMSPC02";

/// Magic of a packing cache file.
pub const PACKING_MAGIC: &[u8; 8] = b"GTMPCK01";

#[derive(Serialize, Deserialize)]
struct CachedPacking {
    format: u32,
    key: u64,
    inputs_ron: String,
    packing: PackedSpecimen,
}

fn packing_inputs_ron(rock: &Rock, spec: &SpecimenSpec) -> String {
    ron::to_string(&(
        &gtm_texture::packing_inputs(rock),
        gtm_texture::genesis::packing_friction(rock),
        &spec.vessel,
        spec.seed,
    ))
    .unwrap_or_default()
}

/// The packing cache file: `<cache_dir>/packing-<pack_cache_key:016x>.bin`.
pub fn packing_file(cache_dir: &Path, rock: &Rock, spec: &SpecimenSpec) -> PathBuf {
    cache_dir.join(format!(
        "packing-{:016x}.bin",
        pack_cache_key(rock, &spec.vessel, spec.seed)
    ))
}

/// The packing of `rock` and `spec` from `path` if it holds exactly these packing inputs.
fn load_packing(path: &Path, rock: &Rock, spec: &SpecimenSpec) -> Option<PackedSpecimen> {
    let bytes = std::fs::read(path).ok()?;
    let c: CachedPacking = gtm_sim::envelope::decode(PACKING_MAGIC, &bytes, "cache").ok()?;
    (c.format == CACHE_FORMAT
        && c.key == pack_cache_key(rock, &spec.vessel, spec.seed)
        && c.inputs_ron == packing_inputs_ron(rock, spec)
        && c.packing.particles.validate().is_ok())
    .then_some(c.packing)
}

fn store_packing(path: &Path, rock: &Rock, spec: &SpecimenSpec, p: &PackedSpecimen) -> Result<()> {
    let c = CachedPacking {
        format: CACHE_FORMAT,
        key: pack_cache_key(rock, &spec.vessel, spec.seed),
        inputs_ron: packing_inputs_ron(rock, spec),
        packing: p.clone(),
    };
    let bytes = gtm_sim::envelope::encode(PACKING_MAGIC, &c, &path.display().to_string())?;
    write_atomic(path, &bytes)
}

/// Where a specimen came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum CacheOutcome {
    /// Loaded from this cache file.
    Hit(PathBuf),
    /// Generated and stored in this cache file.
    Stored(PathBuf),
    /// Generated; no cache directory was given.
    Disabled,
    /// Bonded from this particle file ([`super::ParticleFile`]; never cached).
    ParticleFile(PathBuf),
}

impl CacheOutcome {
    /// One line for a log: `loaded from <file>`, `generated, cached in <file>`, `generated`.
    pub fn describe(&self) -> String {
        match self {
            CacheOutcome::Hit(p) => format!("loaded from {}", p.display()),
            CacheOutcome::Stored(p) => format!("generated, cached in {}", p.display()),
            CacheOutcome::Disabled => "generated (no cache)".to_string(),
            CacheOutcome::ParticleFile(p) => {
                format!("bonded from the particles of {}", p.display())
            }
        }
    }
}

#[derive(Serialize, Deserialize)]
struct CachedSpecimen {
    format: u32,
    key: u64,
    inputs_ron: String,
    checkpoint: Vec<u8>,
    stats: SpecimenStats,
    classes: Vec<ContactClass>,
    seeds: Vec<Seed>,
}

fn inputs_ron(rock: &Rock, spec: &SpecimenSpec) -> String {
    ron::to_string(&(rock, spec)).unwrap_or_default()
}

/// The cache file of a specimen: `<cache_dir>/specimen-<cache_key:016x>.bin`.
pub fn cache_file(cache_dir: &Path, rock: &Rock, spec: &SpecimenSpec) -> PathBuf {
    cache_dir.join(format!("specimen-{:016x}.bin", cache_key(rock, spec)))
}

/// Load a specimen from `path` if it holds exactly these inputs; `None` when it is absent,
/// unreadable, of another format or of other inputs.
pub fn load_cached(path: &Path, rock: &Rock, spec: &SpecimenSpec) -> Option<Specimen> {
    let bytes = std::fs::read(path).ok()?;
    decode_cached(&bytes, rock, spec)
}

/// [`load_cached`] from the bytes of a cache file.
pub(crate) fn decode_cached(bytes: &[u8], rock: &Rock, spec: &SpecimenSpec) -> Option<Specimen> {
    let c: CachedSpecimen = gtm_sim::envelope::decode(CACHE_MAGIC, bytes, "cache").ok()?;
    if c.format != CACHE_FORMAT
        || c.key != cache_key(rock, spec)
        || c.inputs_ron != inputs_ron(rock, spec)
        // Class tags index the class names (`class_names`): bounded, not a huge allocation.
        || c.classes.iter().any(|k| k.tag >= MAX_CLASS_TAG)
    {
        return None;
    }
    let sim = Simulation::from_checkpoint(&c.checkpoint).ok()?;
    Some(Specimen {
        sim,
        stats: c.stats,
        classes: c.classes,
        seeds: c.seeds,
    })
}

/// Store `specimen` (generated from `rock` and `spec`) at `path`, atomically.
///
/// # Errors
/// [`GtmError::Io`] naming the path if the checkpoint or the write fails.
pub fn store_cached(
    path: &Path,
    rock: &Rock,
    spec: &SpecimenSpec,
    specimen: &Specimen,
) -> Result<()> {
    let c = CachedSpecimen {
        format: CACHE_FORMAT,
        key: cache_key(rock, spec),
        inputs_ron: inputs_ron(rock, spec),
        checkpoint: specimen.sim.checkpoint()?,
        stats: specimen.stats.clone(),
        classes: specimen.classes.clone(),
        seeds: specimen.seeds.clone(),
    };
    let bytes = gtm_sim::envelope::encode(CACHE_MAGIC, &c, &path.display().to_string())?;
    write_atomic(path, &bytes)
}

/// The specimen of `rock` and `spec`: loaded from `cache_dir` when it holds it, otherwise
/// generated with [`gtm_texture::generate`] (`progress(stage, fraction)`) and stored there.
/// Without a cache directory the specimen is always generated.
///
/// # Errors
/// Those of [`gtm_texture::generate`]; [`GtmError::Io`] naming the file if it cannot be stored.
pub fn specimen_cached(
    rock: &Rock,
    spec: &SpecimenSpec,
    cache_dir: Option<&Path>,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<(Specimen, CacheOutcome)> {
    spec.vessel.validate()?;
    gtm_texture::check_seeds_fit(rock, &spec.vessel)?;
    let Some(dir) = cache_dir else {
        return Ok((
            gtm_texture::generate(rock, spec, progress)?,
            CacheOutcome::Disabled,
        ));
    };
    let path = cache_file(dir, rock, spec);
    if let Some(s) = load_cached(&path, rock, spec) {
        return Ok((s, CacheOutcome::Hit(path)));
    }
    let ppath = packing_file(dir, rock, spec);
    let packed = match load_packing(&ppath, rock, spec) {
        Some(p) => p,
        None => {
            let p = gtm_texture::pack(rock, &spec.vessel, spec.seed, progress)?;
            store_packing(&ppath, rock, spec, &p).map_err(|e| match e {
                GtmError::Io { path, message } => GtmError::Io {
                    path,
                    message: format!(
                        "{message} (the specimen cache; choose another with `cache_dir`)"
                    ),
                },
                e => e,
            })?;
            p
        }
    };
    let s = gtm_texture::apply_texture(rock, &packed, spec, progress)?;
    store_cached(&path, rock, spec, &s).map_err(|e| match e {
        GtmError::Io { path, message } => GtmError::Io {
            path,
            message: format!("{message} (the specimen cache; choose another with `cache_dir`)"),
        },
        e => e,
    })?;
    Ok((s, CacheOutcome::Stored(path)))
}
