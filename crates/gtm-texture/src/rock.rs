//! Rock files: the RON description of a crystalline rock for the grain texture model
//! (docs/grain-texture.md "Inputs"; Zhao et al. 2021, Table 4).
//!
//! The file carries units in its field names (`volume_fraction_percent`, `seed_diameter_min_mm`,
//! `effective_modulus_gpa`, `tensile_strength_mpa`, `friction_angle_deg`, ...). [`Rock::from_ron_str`]
//! parses it (unknown fields are errors, with the line number), converts every value to SI once,
//! and validates it ([`Rock::validate`]); everything after that works in SI.
//!
//! ```
//! let rock = gtm_texture::Rock::from_ron_str(gtm_texture::rock::LAC_DU_BONNET_RON, "ldb.ron").unwrap();
//! assert_eq!(rock.minerals.len(), 4);
//! assert!((rock.minerals[0].volume_fraction - 0.17).abs() < 1e-12);
//! ```

use gtm_core::error::{require_non_negative, require_positive};
use gtm_core::{GtmError, Real, Result};
use serde::{Deserialize, Serialize};

/// The shipped Lac du Bonnet rock file (`data/rocks/lac_du_bonnet.ron`), embedded for tests and
/// examples.
pub const LAC_DU_BONNET_RON: &str = include_str!("../../../data/rocks/lac_du_bonnet.ron");

const MM: Real = 1e-3;
const GPA: Real = 1e9;
const MPA: Real = 1e6;

/// Grain shape as written in the file (degrees).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "GrainShape")]
pub struct GrainShapeFile {
    /// Aspect ratio AR = a/b of the prolate spheroid (≥ 1).
    pub aspect_ratio: Real,
    /// Dip direction θz of the long axis (rotation about z) \[deg\].
    pub dip_direction_deg: Real,
    /// Dip angle θy of the long axis (rotation about y) \[deg\].
    pub dip_angle_deg: Real,
}

/// One mineral as written in the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Mineral")]
pub struct MineralFile {
    /// Name (plagioclase, ...).
    pub name: String,
    /// Short name used in contact-class names (Pl, Kfs, Qz, Bt).
    pub abbreviation: String,
    /// Volume fraction C_m \[%\].
    pub volume_fraction_percent: Real,
    /// Smallest grain-seed diameter D_min \[mm\].
    pub seed_diameter_min_mm: Real,
    /// Largest grain-seed diameter D_max \[mm\].
    pub seed_diameter_max_mm: Real,
    /// Density ρ \[kg/m³\].
    pub density_kg_m3: Real,
    /// Contact effective modulus E_c (linear part, frictional contacts) \[GPa\].
    pub effective_modulus_gpa: Real,
    /// Contact stiffness ratio k_c \[-\].
    pub stiffness_ratio: Real,
    /// Friction coefficient μ_c \[-\].
    pub friction: Real,
    /// Bond effective modulus E_b \[GPa\].
    pub bond_modulus_gpa: Real,
    /// Bond stiffness ratio k_b \[-\].
    pub bond_stiffness_ratio: Real,
    /// Bond tensile strength σ_t,b \[MPa\].
    pub tensile_strength_mpa: Real,
    /// Bond cohesion C_b \[MPa\].
    pub cohesion_mpa: Real,
    /// Bond friction angle φ_b \[deg\].
    pub friction_angle_deg: Real,
    /// Grain shape of this mineral (overrides the rock's `grain_shape`).
    #[serde(default)]
    pub grain_shape: Option<GrainShapeFile>,
}

/// How the number of particles is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ParticleRule {
    /// `N = round((1 − n) V / E[4/3 π r³])` for a target porosity n \[-\], radii uniform in
    /// `[Rmin, Rmax]` (`E[r³] = (Rmax⁴ − Rmin⁴) / (4 (Rmax − Rmin))`).
    Porosity(Real),
    /// A fixed count.
    Count(usize),
}

/// Packing parameters as written in the file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Packing")]
pub struct PackingFile {
    /// Smallest particle radius R_min \[mm\].
    pub radius_min_mm: Real,
    /// R_max / R_min \[-\].
    pub radius_ratio: Real,
    /// Packing effective modulus E* \[GPa\].
    pub effective_modulus_gpa: Real,
    /// Packing stiffness ratio k* \[-\].
    pub stiffness_ratio: Real,
    /// Isotropic stress σ0 to install \[MPa\].
    pub isotropic_stress_mpa: Real,
    /// Particle-count rule.
    pub particles: ParticleRule,
    /// Remove the particles left with fewer than 3 contacts at the end of genesis (default
    /// `false`: they stay, as in Potyondy & Cundall's procedure, which only enlarges floaters, and
    /// PFC's material genesis, where floater elimination is optional).
    #[serde(default)]
    pub remove_floaters: bool,
    /// Installation gap ratio g_i / R: bonds are installed at every particle pair whose surface
    /// gap is at most this ratio times the smaller radius of the two \[-\] (default 0: touching
    /// pairs only, as Zhao et al. 2021 write "a contact will be built only if two particles just
    /// touch each other"; PFC's material genesis has an installation gap g_i for this).
    #[serde(default)]
    pub installation_gap_ratio: Real,
}

/// Grain-boundary attenuation coefficients (Eq. 7–8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Attenuation {
    /// α_E (moduli).
    pub alpha_e: Real,
    /// α_k (stiffness ratios).
    pub alpha_k: Real,
    /// α_μ (friction).
    pub alpha_mu: Real,
    /// α_t (tensile strength).
    pub alpha_t: Real,
    /// α_C (cohesion).
    pub alpha_c: Real,
    /// α_φ (friction angle).
    pub alpha_phi: Real,
}

/// How gap balls join grains (docs/grain-texture.md step 4; Zhao et al. 2021: "once a particle
/// belonging to a grain cluster contacts a gap ball ... the gap ball will be assigned the same
/// group name ... This growth step is executed several times"). The paper does not say in which
/// order a gap ball touching two grains is decided; the two readings are:
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum GrowthRule {
    /// Synchronous rounds: every gap ball touching grains joins the grain with the most contacts
    /// to it (ties: lowest grain id), all decided on the assignment at the start of the round
    /// ([`crate::texture::grow`]). Grains grow layer by layer, compact.
    Majority,
    /// Sweeps over the contact list in its order (pairs sorted by particle index, particles in
    /// Morton order), each gap ball taking the grain of the first grain particle it is found in
    /// contact with, at once, so a gap ball assigned in a sweep passes its grain on in the same
    /// sweep; sweeps repeat until no gap ball changes (PFC's loop over contacts, as a FISH
    /// implementation of the paper's sentence would do it). Boundaries follow the contact order.
    ContactOrder,
    /// Synchronous rounds like `Majority`, but a gap ball touching grains joins the one whose
    /// seed spheroid is nearest in normalised distance ([`crate::texture::Seed::normalised_distance`];
    /// ties: lowest grain id), so grains grow outwards along their own spheroid's shape. The
    /// default: on the 25 × 50 mm specimen its grains measure closest to the requested shape
    /// (docs/texture.md).
    #[default]
    NormalisedDistance,
}

/// Bond geometry of the texture (Zhao et al. 2021: flat joints `N_r = 1`, `N_α = 3`, radius
/// multiplier 1 inside grains; parallel bonds with radius multiplier 1 on grain boundaries).
/// The same in the file and in SI (no units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Bonds", default)]
pub struct BondLayout {
    /// Flat-joint radius multiplier λ: joint radius `λ min(R1, R2)` \[-\].
    pub flat_joint_radius_multiplier: Real,
    /// Flat-joint elements in the radial direction `N_r`.
    pub flat_joint_nr: u32,
    /// Flat-joint elements in the circumferential direction `N_α`.
    pub flat_joint_nalpha: u32,
    /// Parallel-bond radius multiplier λ̄: bond radius `λ̄ min(R1, R2)` \[-\].
    pub parallel_bond_radius_multiplier: Real,
}

impl Default for BondLayout {
    fn default() -> Self {
        BondLayout {
            flat_joint_radius_multiplier: 1.0,
            flat_joint_nr: 1,
            flat_joint_nalpha: 3,
            parallel_bond_radius_multiplier: 1.0,
        }
    }
}

/// The rock file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Rock")]
pub struct RockFile {
    /// Name of the rock.
    pub name: String,
    /// Minerals.
    pub minerals: Vec<MineralFile>,
    /// Grain shape of every mineral without its own.
    pub grain_shape: GrainShapeFile,
    /// Particle packing.
    pub packing: PackingFile,
    /// Attenuation coefficients of grain boundaries.
    pub attenuation: Attenuation,
    /// How gap balls join grains (default `NormalisedDistance`).
    #[serde(default)]
    pub growth: GrowthRule,
    /// Bond geometry (default: the paper's).
    #[serde(default)]
    pub bonds: BondLayout,
}

/// Grain shape in SI (radians).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GrainShape {
    /// Aspect ratio AR ≥ 1.
    pub aspect_ratio: Real,
    /// Dip direction θz \[rad\].
    pub dip_direction: Real,
    /// Dip angle θy \[rad\].
    pub dip_angle: Real,
}

impl GrainShape {
    fn from_file(f: &GrainShapeFile) -> Self {
        GrainShape {
            aspect_ratio: f.aspect_ratio,
            dip_direction: f.dip_direction_deg.to_radians(),
            dip_angle: f.dip_angle_deg.to_radians(),
        }
    }

    /// Errors name `{prefix}.aspect_ratio` (must be ≥ 1) or the angles (must be finite).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        if !(self.aspect_ratio.is_finite() && self.aspect_ratio >= 1.0) {
            return Err(GtmError::invalid(
                format!("{prefix}.aspect_ratio"),
                self.aspect_ratio,
                "must be a finite number >= 1 (1 = spherical grains)",
            ));
        }
        for (n, v) in [
            ("dip_direction_deg", self.dip_direction),
            ("dip_angle_deg", self.dip_angle),
        ] {
            if !v.is_finite() {
                return Err(GtmError::invalid(
                    format!("{prefix}.{n}"),
                    v.to_degrees(),
                    "must be finite",
                ));
            }
        }
        Ok(())
    }
}

/// Flat-joint / parallel-bond micro-parameters of a mineral or a boundary class, SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MicroParams {
    /// E_c \[Pa\].
    pub contact_modulus: Real,
    /// k_c \[-\].
    pub contact_kratio: Real,
    /// μ_c \[-\].
    pub friction: Real,
    /// E_b \[Pa\].
    pub bond_modulus: Real,
    /// k_b \[-\].
    pub bond_kratio: Real,
    /// σ_t,b \[Pa\].
    pub tensile_strength: Real,
    /// C_b \[Pa\].
    pub cohesion: Real,
    /// φ_b \[rad\].
    pub friction_angle: Real,
}

/// A mineral in SI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mineral {
    /// Name.
    pub name: String,
    /// Short name.
    pub abbreviation: String,
    /// Volume fraction C_m as a fraction (0–1).
    pub volume_fraction: Real,
    /// D_min \[m\].
    pub seed_diameter_min: Real,
    /// D_max \[m\].
    pub seed_diameter_max: Real,
    /// ρ \[kg/m³\].
    pub density: Real,
    /// Micro-parameters.
    pub micro: MicroParams,
    /// Own grain shape, if any.
    pub grain_shape: Option<GrainShape>,
}

/// Packing parameters in SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Packing {
    /// R_min \[m\].
    pub radius_min: Real,
    /// R_max/R_min \[-\].
    pub radius_ratio: Real,
    /// E* \[Pa\].
    pub effective_modulus: Real,
    /// k* \[-\].
    pub stiffness_ratio: Real,
    /// σ0 \[Pa\].
    pub isotropic_stress: Real,
    /// Particle-count rule.
    pub particles: ParticleRule,
    /// Remove the floaters left at the end of genesis ([`PackingFile::remove_floaters`]).
    #[serde(default)]
    pub remove_floaters: bool,
    /// Installation gap ratio g_i / R ([`PackingFile::installation_gap_ratio`]) \[-\].
    #[serde(default)]
    pub installation_gap_ratio: Real,
}

impl Packing {
    /// R_max = ratio · R_min \[m\].
    pub fn radius_max(&self) -> Real {
        self.radius_min * self.radius_ratio
    }
}

/// A rock in SI units (parsed from a [`RockFile`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rock {
    /// Name.
    pub name: String,
    /// Minerals (index = mineral id).
    pub minerals: Vec<Mineral>,
    /// Default grain shape.
    pub grain_shape: GrainShape,
    /// Packing.
    pub packing: Packing,
    /// Attenuation coefficients.
    pub attenuation: Attenuation,
    /// How gap balls join grains.
    #[serde(default)]
    pub growth: GrowthRule,
    /// Bond geometry.
    #[serde(default)]
    pub bonds: BondLayout,
}

impl Rock {
    /// Parse a RON rock file (units in the field names), convert to SI and validate.
    /// Syntax errors and unknown fields are [`GtmError::Parse`] with the 1-based line of
    /// `source_name`; bad values are [`GtmError::InvalidInput`] naming the field.
    pub fn from_ron_str(text: &str, source_name: &str) -> Result<Rock> {
        let file: RockFile =
            ron::Options::default()
                .from_str(text)
                .map_err(|e| GtmError::Parse {
                    file: source_name.to_string(),
                    line: e.span.start.line,
                    message: format!("column {}: {}", e.span.start.col, e.code),
                })?;
        let rock = Rock::from_file(&file);
        rock.validate()?;
        Ok(rock)
    }

    /// Convert a file (units in names) to SI: mm → m, GPa/MPa → Pa, deg → rad, % → fraction.
    /// Does not validate.
    pub fn from_file(f: &RockFile) -> Rock {
        Rock {
            name: f.name.clone(),
            minerals: f
                .minerals
                .iter()
                .map(|m| Mineral {
                    name: m.name.clone(),
                    abbreviation: m.abbreviation.clone(),
                    volume_fraction: m.volume_fraction_percent / 100.0,
                    seed_diameter_min: m.seed_diameter_min_mm * MM,
                    seed_diameter_max: m.seed_diameter_max_mm * MM,
                    density: m.density_kg_m3,
                    micro: MicroParams {
                        contact_modulus: m.effective_modulus_gpa * GPA,
                        contact_kratio: m.stiffness_ratio,
                        friction: m.friction,
                        bond_modulus: m.bond_modulus_gpa * GPA,
                        bond_kratio: m.bond_stiffness_ratio,
                        tensile_strength: m.tensile_strength_mpa * MPA,
                        cohesion: m.cohesion_mpa * MPA,
                        friction_angle: m.friction_angle_deg.to_radians(),
                    },
                    grain_shape: m.grain_shape.as_ref().map(GrainShape::from_file),
                })
                .collect(),
            grain_shape: GrainShape::from_file(&f.grain_shape),
            packing: Packing {
                radius_min: f.packing.radius_min_mm * MM,
                radius_ratio: f.packing.radius_ratio,
                effective_modulus: f.packing.effective_modulus_gpa * GPA,
                stiffness_ratio: f.packing.stiffness_ratio,
                isotropic_stress: f.packing.isotropic_stress_mpa * MPA,
                particles: f.packing.particles,
                remove_floaters: f.packing.remove_floaters,
                installation_gap_ratio: f.packing.installation_gap_ratio,
            },
            attenuation: f.attenuation,
            growth: f.growth,
            bonds: f.bonds,
        }
    }

    /// Check every value; the error names the file field (`minerals[1].effective_modulus_gpa`).
    ///
    /// Rules: at least one mineral; fractions > 0 and summing to 100 % (± 0.01 %); seed diameters
    /// `0 < D_min ≤ D_max`; density, moduli and stiffness ratios > 0; friction, strengths ≥ 0;
    /// friction angles in `[0, 90)` deg; aspect ratio ≥ 1; `R_min > 0`, `R_max/R_min ≥ 1`,
    /// `E*, k* > 0`, `σ0 > 0`; porosity in `(0, 1)` or count ≥ 1; attenuation coefficients > 0.
    pub fn validate(&self) -> Result<()> {
        if self.minerals.is_empty() {
            return Err(GtmError::invalid("minerals", "[]", "at least one mineral"));
        }
        let mut sum = 0.0;
        for (k, m) in self.minerals.iter().enumerate() {
            let p = format!("minerals[{k}]");
            if !(m.volume_fraction.is_finite() && m.volume_fraction > 0.0) {
                return Err(GtmError::invalid(
                    format!("{p}.volume_fraction_percent"),
                    m.volume_fraction * 100.0,
                    "must be > 0",
                ));
            }
            sum += m.volume_fraction;
            require_positive(
                &format!("{p}.seed_diameter_min_mm"),
                m.seed_diameter_min / MM,
            )?;
            require_positive(
                &format!("{p}.seed_diameter_max_mm"),
                m.seed_diameter_max / MM,
            )?;
            if m.seed_diameter_max < m.seed_diameter_min {
                return Err(GtmError::invalid(
                    format!("{p}.seed_diameter_max_mm"),
                    m.seed_diameter_max / MM,
                    format!(
                        "must be >= seed_diameter_min_mm ({})",
                        m.seed_diameter_min / MM
                    ),
                ));
            }
            require_positive(&format!("{p}.density_kg_m3"), m.density)?;
            let mp = &m.micro;
            require_positive(
                &format!("{p}.effective_modulus_gpa"),
                mp.contact_modulus / GPA,
            )?;
            require_positive(&format!("{p}.stiffness_ratio"), mp.contact_kratio)?;
            require_non_negative(&format!("{p}.friction"), mp.friction)?;
            require_positive(&format!("{p}.bond_modulus_gpa"), mp.bond_modulus / GPA)?;
            require_positive(&format!("{p}.bond_stiffness_ratio"), mp.bond_kratio)?;
            require_non_negative(
                &format!("{p}.tensile_strength_mpa"),
                mp.tensile_strength / MPA,
            )?;
            require_non_negative(&format!("{p}.cohesion_mpa"), mp.cohesion / MPA)?;
            check_angle(&format!("{p}.friction_angle_deg"), mp.friction_angle)?;
            if let Some(s) = &m.grain_shape {
                s.validate(&format!("{p}.grain_shape"))?;
            }
        }
        if (sum - 1.0).abs() > 1e-4 {
            return Err(GtmError::invalid(
                "minerals[].volume_fraction_percent",
                format!("{:.4}", sum * 100.0),
                "the volume fractions must sum to 100 %",
            ));
        }
        self.grain_shape.validate("grain_shape")?;
        let pk = &self.packing;
        require_positive("packing.radius_min_mm", pk.radius_min / MM)?;
        if !(pk.radius_ratio.is_finite() && pk.radius_ratio >= 1.0) {
            return Err(GtmError::invalid(
                "packing.radius_ratio",
                pk.radius_ratio,
                "R_max/R_min must be a finite number >= 1",
            ));
        }
        require_positive("packing.effective_modulus_gpa", pk.effective_modulus / GPA)?;
        require_positive("packing.stiffness_ratio", pk.stiffness_ratio)?;
        require_positive("packing.isotropic_stress_mpa", pk.isotropic_stress / MPA)?;
        let b = &self.bonds;
        for (f, v) in [
            (
                "bonds.flat_joint_radius_multiplier",
                b.flat_joint_radius_multiplier,
            ),
            (
                "bonds.parallel_bond_radius_multiplier",
                b.parallel_bond_radius_multiplier,
            ),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 2.0) {
                return Err(GtmError::invalid(
                    f,
                    v,
                    "must be in (0, 2] (1 = the smaller radius)",
                ));
            }
        }
        for (f, v) in [
            ("bonds.flat_joint_nr", b.flat_joint_nr),
            ("bonds.flat_joint_nalpha", b.flat_joint_nalpha),
        ] {
            if !(1..=16).contains(&v) {
                return Err(GtmError::invalid(f, v, "must be between 1 and 16"));
            }
        }
        if !(pk.installation_gap_ratio.is_finite()
            && (0.0..=0.5).contains(&pk.installation_gap_ratio))
        {
            return Err(GtmError::invalid(
                "packing.installation_gap_ratio",
                pk.installation_gap_ratio,
                "must be between 0 (touching pairs only) and 0.5 (gaps up to half the smaller radius)",
            ));
        }
        match pk.particles {
            ParticleRule::Porosity(n) => {
                if !(n.is_finite() && n > 0.0 && n < 1.0) {
                    return Err(GtmError::invalid(
                        "packing.particles.Porosity",
                        n,
                        "the target porosity must lie in (0, 1) (0.35-0.40 is typical)",
                    ));
                }
            }
            ParticleRule::Count(c) => {
                if c == 0 {
                    return Err(GtmError::invalid(
                        "packing.particles.Count",
                        c,
                        "must be at least 1",
                    ));
                }
            }
        }
        let a = &self.attenuation;
        for (n, v) in [
            ("alpha_e", a.alpha_e),
            ("alpha_k", a.alpha_k),
            ("alpha_mu", a.alpha_mu),
            ("alpha_t", a.alpha_t),
            ("alpha_c", a.alpha_c),
            ("alpha_phi", a.alpha_phi),
        ] {
            require_positive(&format!("attenuation.{n}"), v)?;
        }
        // Mixed friction angles must stay below 90 degrees.
        for i in 0..self.minerals.len() {
            for j in i..self.minerals.len() {
                let b = crate::mix::boundary_params(
                    &self.minerals[i].micro,
                    &self.minerals[j].micro,
                    &self.attenuation,
                );
                check_angle("attenuation.alpha_phi", b.friction_angle).map_err(|_| {
                    GtmError::invalid(
                        "attenuation.alpha_phi",
                        a.alpha_phi,
                        format!(
                            "gives a boundary friction angle of {:.1} deg for {}-{}; it must stay below 90",
                            b.friction_angle.to_degrees(),
                            self.minerals[i].abbreviation,
                            self.minerals[j].abbreviation
                        ),
                    )
                })?;
            }
        }
        Ok(())
    }

    /// Grain shape of mineral `m`: its own, else the rock's.
    pub fn shape_of(&self, m: usize) -> GrainShape {
        self.minerals[m].grain_shape.unwrap_or(self.grain_shape)
    }

    /// The file form of this rock (SI → mm, GPa, MPa, degrees, %), the inverse of
    /// [`Rock::from_file`]: `Rock::from_file(&r.to_file())` gives `r` back up to rounding.
    pub fn to_file(&self) -> RockFile {
        let shape = |g: &GrainShape| GrainShapeFile {
            aspect_ratio: g.aspect_ratio,
            dip_direction_deg: g.dip_direction.to_degrees(),
            dip_angle_deg: g.dip_angle.to_degrees(),
        };
        RockFile {
            name: self.name.clone(),
            minerals: self
                .minerals
                .iter()
                .map(|m| MineralFile {
                    name: m.name.clone(),
                    abbreviation: m.abbreviation.clone(),
                    volume_fraction_percent: m.volume_fraction * 100.0,
                    seed_diameter_min_mm: m.seed_diameter_min / MM,
                    seed_diameter_max_mm: m.seed_diameter_max / MM,
                    density_kg_m3: m.density,
                    effective_modulus_gpa: m.micro.contact_modulus / GPA,
                    stiffness_ratio: m.micro.contact_kratio,
                    friction: m.micro.friction,
                    bond_modulus_gpa: m.micro.bond_modulus / GPA,
                    bond_stiffness_ratio: m.micro.bond_kratio,
                    tensile_strength_mpa: m.micro.tensile_strength / MPA,
                    cohesion_mpa: m.micro.cohesion / MPA,
                    friction_angle_deg: m.micro.friction_angle.to_degrees(),
                    grain_shape: m.grain_shape.as_ref().map(shape),
                })
                .collect(),
            grain_shape: shape(&self.grain_shape),
            packing: PackingFile {
                radius_min_mm: self.packing.radius_min / MM,
                radius_ratio: self.packing.radius_ratio,
                effective_modulus_gpa: self.packing.effective_modulus / GPA,
                stiffness_ratio: self.packing.stiffness_ratio,
                isotropic_stress_mpa: self.packing.isotropic_stress / MPA,
                particles: self.packing.particles,
                remove_floaters: self.packing.remove_floaters,
                installation_gap_ratio: self.packing.installation_gap_ratio,
            },
            attenuation: self.attenuation,
            growth: self.growth,
            bonds: self.bonds,
        }
    }

    /// This rock as a RON rock file (pretty-printed, units in the field names), readable by
    /// [`Rock::from_ron_str`]. `header` lines are written first as `//` comments.
    pub fn to_ron_string(&self, header: &[String]) -> String {
        let cfg = ron::ser::PrettyConfig::new()
            .depth_limit(4)
            .struct_names(true);
        let body = ron::ser::to_string_pretty(&self.to_file(), cfg)
            .expect("a rock file always serialises");
        let mut out = String::new();
        for h in header {
            out.push_str("// ");
            out.push_str(h);
            out.push('\n');
        }
        out.push_str(&body);
        out.push('\n');
        out
    }

    /// The rock made of mineral `m` alone (volume fraction 100 %, the same packing and
    /// attenuation): the single-mineral model of stage-1 calibration.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming `mineral` when `m` is out of range.
    pub fn single_mineral(&self, m: usize) -> Result<Rock> {
        let Some(min) = self.minerals.get(m) else {
            return Err(GtmError::invalid(
                "mineral",
                m,
                format!(
                    "the rock has {} minerals (0-based index)",
                    self.minerals.len()
                ),
            ));
        };
        let mut min = min.clone();
        min.volume_fraction = 1.0;
        Ok(Rock {
            name: format!("{} ({} only)", self.name, min.name),
            minerals: vec![min],
            ..self.clone()
        })
    }
}

fn check_angle(field: &str, rad: Real) -> Result<()> {
    if rad.is_finite() && (0.0..std::f64::consts::FRAC_PI_2).contains(&rad) {
        Ok(())
    } else {
        Err(GtmError::invalid(
            field,
            rad.to_degrees(),
            "must lie in [0, 90) degrees",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ldb() -> Rock {
        Rock::from_ron_str(LAC_DU_BONNET_RON, "lac_du_bonnet.ron").unwrap()
    }

    #[test]
    fn lac_du_bonnet_is_table_4_in_si() {
        let r = ldb();
        let names: Vec<&str> = r.minerals.iter().map(|m| m.abbreviation.as_str()).collect();
        assert_eq!(names, ["Pl", "Kfs", "Qz", "Bt"]);
        let f: Vec<Real> = r.minerals.iter().map(|m| m.volume_fraction).collect();
        for (a, b) in f.iter().zip([0.17, 0.48, 0.29, 0.06]) {
            assert!((a - b).abs() < 1e-12);
        }
        let pl = &r.minerals[0];
        assert!((pl.seed_diameter_min - 2e-3).abs() < 1e-15);
        assert!((pl.seed_diameter_max - 6e-3).abs() < 1e-15);
        assert_eq!(pl.density, 2600.0);
        assert!((pl.micro.contact_modulus - 55e9).abs() < 1.0);
        assert!((pl.micro.tensile_strength - 50e6).abs() < 1e-6);
        assert!((pl.micro.cohesion - 174e6).abs() < 1e-6);
        assert!((pl.micro.friction_angle - 50f64.to_radians()).abs() < 1e-15);
        let qz = &r.minerals[2];
        assert!((qz.micro.bond_modulus - 58e9).abs() < 1.0);
        assert_eq!(qz.micro.bond_kratio, 1.0);
        assert!((r.packing.radius_min - 0.35e-3).abs() < 1e-15);
        assert_eq!(r.packing.radius_ratio, 1.66);
        assert!((r.packing.effective_modulus - 58e9).abs() < 1.0);
        assert_eq!(r.attenuation.alpha_k, 2.0);
        assert_eq!(r.attenuation.alpha_t, 0.25);
        assert_eq!(r.grain_shape.aspect_ratio, 1.0);
    }

    fn err_of(text: &str) -> String {
        Rock::from_ron_str(text, "x.ron").unwrap_err().to_string()
    }

    #[test]
    fn bad_inputs_name_the_field() {
        let t = LAC_DU_BONNET_RON;
        let e = err_of(&t.replace(
            "volume_fraction_percent: 48.0",
            "volume_fraction_percent: 40.0",
        ));
        assert!(
            e.contains("volume_fraction_percent") && e.contains("100"),
            "{e}"
        );
        let e = err_of(&t.replace("aspect_ratio: 1.0", "aspect_ratio: 0.5"));
        assert!(e.contains("grain_shape.aspect_ratio"), "{e}");
        let e = err_of(&t.replace("radius_ratio: 1.66", "radius_ratio: 0.9"));
        assert!(e.contains("packing.radius_ratio"), "{e}");
        let e = err_of(&t.replace(
            "effective_modulus_gpa: 48.0",
            "effective_modulus_gpa: -48.0",
        ));
        assert!(e.contains("minerals[1].effective_modulus_gpa"), "{e}");
        let e = err_of(&t.replace("seed_diameter_max_mm: 6.0", "seed_diameter_max_mm: 1.0"));
        assert!(e.contains("minerals[0].seed_diameter_max_mm"), "{e}");
        let e = err_of(&t.replace("cohesion_mpa: 90.0", "cohesion_mpa: -1.0"));
        assert!(e.contains("minerals[3].cohesion_mpa"), "{e}");
        let e = err_of(&t.replace("friction_angle_deg: 60.0", "friction_angle_deg: 95.0"));
        assert!(e.contains("minerals[2].friction_angle_deg"), "{e}");
        let e = err_of(&t.replace("alpha_c: 0.7", "alpha_c: 0.0"));
        assert!(e.contains("attenuation.alpha_c"), "{e}");
    }

    #[test]
    fn unknown_field_is_a_parse_error_with_line() {
        let t =
            LAC_DU_BONNET_RON.replace("density_kg_m3: 2650.0", "density_kg_m3: 2650.0, colour: 1");
        match Rock::from_ron_str(&t, "x.ron").unwrap_err() {
            GtmError::Parse {
                file,
                line,
                message,
            } => {
                assert_eq!(file, "x.ron");
                let expect = t.lines().position(|l| l.contains("colour")).unwrap() + 1;
                assert_eq!(line, expect, "{message}");
                assert!(message.contains("colour"), "{message}");
            }
            e => panic!("unexpected {e}"),
        }
    }
}
