//! Scene files: the RON description of one simulation (materials, particles, walls, run control).
//!
//! ```
//! let text = r#"
//! Scene(
//!     name: "box-compaction",
//!     seed: 42,
//!     // gtm_core::material::Material; friction is the ball-ball friction.
//!     materials: [(name: "granite", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e9,
//!                  stiffness_ratio: 1.5, friction: 0.3)],
//!     // Or: particles: Csv(path: "specimen.csv", material: 0)  (relative to the scene file)
//!     particles: Generate(
//!         region: Box(min_m: (0.0, 0.0, 0.0), max_m: (0.01, 0.01, 0.01)),
//!         count: 200, radius_min_m: 2.5e-4, radius_max_m: 4.0e-4, material: 0,
//!         initial_solid_fraction: 0.3,
//!     ),
//!     // Six planes x_min, x_max, y_min, y_max, z_min, z_max around the box.
//!     box_walls: BoxWalls(
//!         min_m: (0.0, 0.0, 0.0), max_m: (0.01, 0.01, 0.01),
//!         effective_modulus_pa: 1.0e9, stiffness_ratio: 1.5, friction: 0.0,
//!         motion: Servo(target_stress_pa: 1.0e5, relaxation: 0.5, max_speed_m_s: 0.5),
//!     ),
//!     // Bonds installed before the first step (none by default): a rule per material pair
//!     // (`Pair(0, 1)`) or for every pair (`All`); see `BondSpec`.
//!     bonds: [
//!         (materials: All,
//!          law: FlatJoint(radial_elements: 1, circumferential_elements: 3,
//!                         radius_multiplier: 1.0, friction: 0.6),
//!          bond_modulus_pa: 1.0e9, bond_stiffness_ratio: 1.5,
//!          tensile_strength_pa: 1.0e6, cohesion_pa: 2.0e6, friction_angle_deg: 30.0,
//!          installation_gap: MinRadiusRatio(ratio: 0.01)),
//!     ],
//!     // More walls, each with its own shape and motion.
//!     walls: [
//!         (name: "floor", shape: Plane(point_m: (0, 0, -0.001), inward_normal: (0, 0, 1)),
//!          effective_modulus_pa: 1.0e9, stiffness_ratio: 1.5, friction: 0.0, motion: Fixed),
//!     ],
//!     run: (
//!         steps: 20000,
//!         stop_when_unbalanced_below: 1.0e-5,
//!         stop_requires_servo_within: 0.01,
//!         settings: (timestep_factor: 0.5, local_damping: 0.7),
//!         history_interval_steps: 100,
//!         vtk_interval_steps: 2000,
//!         checkpoint_interval_steps: 10000,
//!     ),
//! )
//! "#;
//! let scene = gtm_io::parse_scene(text, "example.ron").unwrap();
//! assert_eq!(scene.wall_specs().len(), 7);
//! ```
//!
//! Rules of the format:
//!
//! * Every struct and enum denies unknown fields: a misspelt field is a
//!   [`GtmError::Parse`] naming the field and its line (the column is in the message).
//! * Units are SI and appear in the field names (`_m`, `_pa`, `_kg_m3`, `_s`, `_m_s`).
//!   Direction vectors (`inward_normal`, `axis`) need not be unit length.
//! * `Option` fields may be written as `Some(x)`, plain `x` (the `implicit_some` extension is on)
//!   or left out (= `None`). Fields with a default may be left out.
//! * After parsing, [`Scene::validate`] checks every value; an error names the field with its
//!   path, e.g. `materials[0].effective_modulus_pa`, `walls[2].shape.inward_normal`,
//!   `run.settings.timestep_factor`, `particles.radius_min_m`, `bonds[0].tensile_strength_pa`.
//! * **Bonds** ([`BondSpec`]): [`build_simulation`] installs them on the contacts of the
//!   particles as built (before the first step, so `gtm run` and `gtm check` see them; a resumed
//!   run takes them from its checkpoint). The installation gap is absolute
//!   (`Absolute(gap_m: ...)`, metres) or a fraction of the smaller radius of the two particles
//!   (`MinRadiusRatio(ratio: ...)`). A CSV with a `material` column gives the particles their
//!   materials, and so the material pairs of the rules.
//! * A servo or moving wall needs a stress area: an automatic area that the other walls do not
//!   determine (two platens and no side walls) is an error; give `stress_area_m2`.
//!
//! **Stop rule.** A run ends after `run.steps` steps (counted from the start of the run, also when
//! resumed), once the simulated time reaches `run.end_time_s`, or earlier when
//! `run.stop_when_unbalanced_below` is set and, at a history sample, the unbalanced-force ratio is
//! below it with at least one active contact **and** (when `run.stop_requires_servo_within` is
//! set) every servo wall's stress is within that relative tolerance of its target.

use std::path::{Path, PathBuf};

use gtm_contact::{
    BondStrength, ContactBondParams, FlatJointParams, LinearParams, Microstructure,
    ParallelBondParams,
};
use gtm_core::error::{require_finite, require_non_negative, require_positive};
use gtm_core::material::{ContactMaterial, Material};
use gtm_core::particles::ParticleStore;
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::packing::random_box_packing;
use gtm_sim::{BondCandidate, BondChoice, BondCounts, SimSettings, Simulation, Wall, WallArea};
use serde::{Deserialize, Serialize};

use crate::atomic::io_err;
use crate::particles_csv::read_packing_csv_with;

/// Most particles a scene may generate (`particles.count`): about 50 GB with their contacts.
pub const MAX_GENERATED_PARTICLES: usize = 100_000_000;

/// A scene: everything needed to build and run one simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Name of the scene, copied into `summary.json`.
    pub name: String,
    /// Seed of every random choice (particle generation); same seed, same specimen.
    pub seed: u64,
    /// Particle materials; particles refer to them by index (0-based).
    pub materials: Vec<Material>,
    /// Where the particles come from.
    pub particles: Particles,
    /// Optional box of six plane walls (`x_min`, `x_max`, `y_min`, `y_max`, `z_min`, `z_max`),
    /// placed before the walls of `walls`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_walls: Option<BoxWalls>,
    /// Further walls.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Bonds installed on the particle contacts before the first step ([`BondSpec`]); none by
    /// default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bonds: Vec<BondSpec>,
    /// Run control: steps, stop rule, settings, output intervals.
    pub run: RunSpec,
}

/// One bond rule of a scene: which contacts it bonds (a material pair, or every pair), with
/// which law and parameters, and up to which gap.
///
/// Every particle–particle contact whose two materials match the rule and whose gap
/// `g = |x_j − x_i| − r_i − r_j` is at most the installation gap gets the bond; bonds start
/// stress-free. A contact between materials `a` and `b` takes the rule with
/// `materials: Pair(a, b)` (either order) if there is one, otherwise the rule with
/// `materials: All`; a contact that matches no rule stays frictional. Stiffnesses follow the
/// deformability method per contact, `k_n = E_b / (r_i + r_j)`, `k_s = k_n / κ_b`, and the bond
/// radius is `λ min(r_i, r_j)`. The class tag of every bond (in the crack log) is the rule's
/// index in `bonds`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BondSpec {
    /// Which contacts: `All` (default: every material pair without its own rule) or
    /// `Pair(a, b)` (material indices, 0-based, either order).
    #[serde(default)]
    pub materials: MaterialPair,
    /// The law: `FlatJoint(...)`, `ParallelBond(...)` or `ContactBond(...)`.
    pub law: BondLawSpec,
    /// Bond effective modulus E_b \[Pa\] (`k_n = E_b / (r_i + r_j)`); flat joints and parallel
    /// bonds only (a contact bond has the linear springs of its materials).
    #[serde(default = "not_given")]
    pub bond_modulus_pa: Real,
    /// Bond normal-to-shear stiffness ratio κ_b = k_n / k_s \[-\]; flat joints and parallel bonds.
    #[serde(default = "not_given")]
    pub bond_stiffness_ratio: Real,
    /// Tensile strength σ_c \[Pa\]; flat joints and parallel bonds (a contact bond's strengths are
    /// forces, in its law).
    #[serde(default = "not_given")]
    pub tensile_strength_pa: Real,
    /// Cohesion c \[Pa\]; flat joints and parallel bonds.
    #[serde(default = "not_given")]
    pub cohesion_pa: Real,
    /// Friction angle φ of the bond's shear strength `c + σ tan φ` \[deg\], in [0, 90); flat joints
    /// and parallel bonds.
    #[serde(default = "not_given")]
    pub friction_angle_deg: Real,
    /// Contacts up to this gap are bonded (default `Absolute(gap_m: 0.0)`: touching or
    /// overlapping contacts).
    #[serde(default)]
    pub installation_gap: InstallationGap,
}

/// The value of a bond-rule field left out of the scene (NaN: refused where the law needs it).
fn not_given() -> Real {
    Real::NAN
}

/// The material pair a bond rule applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum MaterialPair {
    /// Every pair without a rule of its own.
    #[default]
    All,
    /// Contacts between a particle of material `a` and one of material `b` (indices, 0-based;
    /// `Pair(a, a)` for contacts inside material `a`).
    Pair(usize, usize),
}

/// The bond law of a rule, with its geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum BondLawSpec {
    /// A flat joint (Potyondy 2012): a bonded interface of `radial_elements × circumferential_elements`
    /// elements that break one by one; broken elements slide with `friction`.
    FlatJoint {
        /// Elements along the radius N_r (≥ 1; 1 for Zhao et al. 2021).
        radial_elements: u16,
        /// Elements around the circumference N_α (≥ 1; 3 for Zhao et al. 2021).
        circumferential_elements: u16,
        /// Radius multiplier λ: interface radius `λ min(r_i, r_j)` \[-\].
        radius_multiplier: Real,
        /// Friction coefficient of broken (unbonded) elements \[-\].
        friction: Real,
    },
    /// A linear parallel bond (Potyondy & Cundall 2004) beside the contact's linear part (the
    /// linear law of its two materials, which carries on once the bond has broken).
    ParallelBond {
        /// Radius multiplier λ̄: bond radius `λ̄ min(r_i, r_j)` \[-\].
        radius_multiplier: Real,
        /// Moment contribution β̄ in [0, 1]: 0 carries no moment in the bond's strength, 1 the
        /// full bending and twisting moments \[-\].
        moment_factor: Real,
    },
    /// A linear contact bond (PFC's `linearcbond`): the contact's linear springs (those of its two
    /// materials) glued at the contact point, in tension and without slip, no moment, until the
    /// tensile force reaches `tensile_strength_n` or the shear force `shear_strength_n`; then the
    /// frictional linear contact. Takes none of the rule's `bond_*`, `*_pa` and
    /// `friction_angle_deg` fields.
    ContactBond {
        /// Tensile strength F_n,c \[N\], > 0.
        tensile_strength_n: Real,
        /// Shear strength F_s,c \[N\], > 0.
        shear_strength_n: Real,
    },
}

/// The installation gap of a bond rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum InstallationGap {
    /// A gap in metres, the same for every contact (negative: only contacts overlapping by more).
    Absolute {
        /// Largest gap bonded \[m\].
        gap_m: Real,
    },
    /// A fraction of the smaller radius of the two particles: contacts with
    /// `g ≤ ratio · min(r_i, r_j)` are bonded.
    MinRadiusRatio {
        /// The fraction \[-\].
        ratio: Real,
    },
}

impl Default for InstallationGap {
    fn default() -> Self {
        InstallationGap::Absolute { gap_m: 0.0 }
    }
}

impl InstallationGap {
    /// The gap \[m\] up to which a contact of radii `ri`, `rj` is bonded.
    pub fn gap_for(&self, ri: Real, rj: Real) -> Real {
        match *self {
            InstallationGap::Absolute { gap_m } => gap_m,
            InstallationGap::MinRadiusRatio { ratio } => ratio * ri.min(rj),
        }
    }
}

impl BondSpec {
    /// Check the rule (`prefix` is `bonds[k]`, `n_materials` the scene's material count).
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming the field: an unknown material, a modulus, stiffness
    /// ratio or radius multiplier that is not > 0, a strength < 0, a friction angle outside
    /// [0, 90) degrees, a friction < 0, a moment factor outside [0, 1], no elements or more than
    /// 65,535, a gap that is not finite.
    pub fn validate(&self, prefix: &str, n_materials: usize) -> Result<()> {
        if let MaterialPair::Pair(a, b) = self.materials {
            for m in [a, b] {
                if m >= n_materials {
                    return Err(GtmError::invalid(
                        format!("{prefix}.materials"),
                        format!("Pair({a}, {b})"),
                        format!(
                            "names material {m}, but there {} only {n_materials} material{} \
                             (indices start at 0); use a material of `materials`, or `All`",
                            if n_materials == 1 { "is" } else { "are" },
                            if n_materials == 1 { "" } else { "s" }
                        ),
                    ));
                }
            }
        }
        if let BondLawSpec::ContactBond {
            tensile_strength_n,
            shear_strength_n,
        } = self.law
        {
            let p = format!("{prefix}.law");
            require_positive(&format!("{p}.tensile_strength_n"), tensile_strength_n)?;
            require_positive(&format!("{p}.shear_strength_n"), shear_strength_n)?;
            for (name, v) in [
                ("bond_modulus_pa", self.bond_modulus_pa),
                ("bond_stiffness_ratio", self.bond_stiffness_ratio),
                ("tensile_strength_pa", self.tensile_strength_pa),
                ("cohesion_pa", self.cohesion_pa),
                ("friction_angle_deg", self.friction_angle_deg),
            ] {
                if !v.is_nan() {
                    return Err(GtmError::invalid(
                        format!("{prefix}.{name}"),
                        v,
                        "is not used by a ContactBond (its springs are the materials' linear \
                         ones, its strengths `tensile_strength_n` and `shear_strength_n` in \
                         newtons); leave it out",
                    ));
                }
            }
            return self.validate_gap(prefix);
        }
        require_positive(&format!("{prefix}.bond_modulus_pa"), self.bond_modulus_pa)?;
        require_positive(
            &format!("{prefix}.bond_stiffness_ratio"),
            self.bond_stiffness_ratio,
        )?;
        require_non_negative(
            &format!("{prefix}.tensile_strength_pa"),
            self.tensile_strength_pa,
        )?;
        require_non_negative(&format!("{prefix}.cohesion_pa"), self.cohesion_pa)?;
        let phi = self.friction_angle_deg;
        if !(phi.is_finite() && (0.0..90.0).contains(&phi)) {
            return Err(GtmError::invalid(
                format!("{prefix}.friction_angle_deg"),
                phi,
                "must lie in [0, 90) degrees",
            ));
        }
        match self.law {
            BondLawSpec::FlatJoint {
                radial_elements,
                circumferential_elements,
                radius_multiplier,
                friction,
            } => {
                let p = format!("{prefix}.law");
                for (name, n) in [
                    ("radial_elements", radial_elements),
                    ("circumferential_elements", circumferential_elements),
                ] {
                    if n == 0 {
                        return Err(GtmError::invalid(
                            format!("{p}.{name}"),
                            0,
                            "a flat joint needs at least 1 element in each direction",
                        ));
                    }
                }
                if radial_elements as u32 * circumferential_elements as u32 > u16::MAX as u32 {
                    return Err(GtmError::invalid(
                        format!("{p}.circumferential_elements"),
                        circumferential_elements,
                        format!(
                            "radial_elements × circumferential_elements must not exceed {} \
                             (radial_elements = {radial_elements})",
                            u16::MAX
                        ),
                    ));
                }
                require_positive(&format!("{p}.radius_multiplier"), radius_multiplier)?;
                require_non_negative(&format!("{p}.friction"), friction)?;
            }
            BondLawSpec::ParallelBond {
                radius_multiplier,
                moment_factor,
            } => {
                let p = format!("{prefix}.law");
                require_positive(&format!("{p}.radius_multiplier"), radius_multiplier)?;
                if !(moment_factor.is_finite() && (0.0..=1.0).contains(&moment_factor)) {
                    return Err(GtmError::invalid(
                        format!("{p}.moment_factor"),
                        moment_factor,
                        "must lie in [0, 1] (0: the bond carries no moment in its strength, 1: \
                         the full moments)",
                    ));
                }
            }
            BondLawSpec::ContactBond { .. } => {}
        }
        self.validate_gap(prefix)
    }

    /// Check the installation gap (finite).
    fn validate_gap(&self, prefix: &str) -> Result<()> {
        match self.installation_gap {
            InstallationGap::Absolute { gap_m } => {
                require_finite(&format!("{prefix}.installation_gap.gap_m"), gap_m)
            }
            InstallationGap::MinRadiusRatio { ratio } => {
                require_finite(&format!("{prefix}.installation_gap.ratio"), ratio)
            }
        }
    }

    /// The bond of a contact of radii `ri`, `rj` whose linear part (from its materials) is
    /// `linear`.
    ///
    /// # Errors
    /// Those of the bond constructors (not reached by a validated rule).
    pub fn bond(&self, ri: Real, rj: Real, linear: LinearParams) -> Result<BondChoice> {
        let strength = || {
            BondStrength::new(
                self.tensile_strength_pa,
                self.cohesion_pa,
                self.friction_angle_deg.to_radians(),
            )
        };
        Ok(match self.law {
            BondLawSpec::FlatJoint {
                radial_elements,
                circumferential_elements,
                radius_multiplier,
                friction,
            } => BondChoice::FlatJoint(FlatJointParams::ball_ball(
                &gtm_contact::FlatJointProperties {
                    modulus_pa: self.bond_modulus_pa,
                    stiffness_ratio: self.bond_stiffness_ratio,
                    radius_multiplier,
                    friction,
                    strength: strength()?,
                    radial_elements,
                    circumferential_elements,
                    microstructure: Microstructure::Bonded,
                },
                ri,
                rj,
            )?),
            BondLawSpec::ParallelBond {
                radius_multiplier,
                moment_factor,
            } => BondChoice::ParallelBond(ParallelBondParams::ball_ball(
                linear,
                &gtm_contact::ParallelBondProperties {
                    modulus_pa: self.bond_modulus_pa,
                    stiffness_ratio: self.bond_stiffness_ratio,
                    radius_multiplier,
                    moment_factor,
                    strength: strength()?,
                },
                ri,
                rj,
            )?),
            BondLawSpec::ContactBond {
                tensile_strength_n,
                shear_strength_n,
            } => BondChoice::ContactBond(ContactBondParams::ball_ball(
                linear,
                ri,
                rj,
                tensile_strength_n,
                shear_strength_n,
            )?),
        })
    }
}

/// The index of the bond rule of a contact between materials `a` and `b`: the `Pair` rule of
/// the two, else the `All` rule, else none.
pub fn bond_rule_of(bonds: &[BondSpec], a: usize, b: usize) -> Option<usize> {
    let (a, b) = (a.min(b), a.max(b));
    bonds
        .iter()
        .position(
            |r| matches!(r.materials, MaterialPair::Pair(x, y) if (x.min(y), x.max(y)) == (a, b)),
        )
        .or_else(|| bonds.iter().position(|r| r.materials == MaterialPair::All))
}

/// Where the particles come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Particles {
    /// A loose random cloud ([`gtm_sim::packing::random_box_packing`]): radii uniform in
    /// `[radius_min_m, radius_max_m]`, all scaled down together when needed so that the spheres
    /// fill `initial_solid_fraction` of the region; walls then compact the cloud.
    Generate {
        /// Region filled with particles.
        region: Region,
        /// Number of particles.
        count: usize,
        /// Smallest radius drawn \[m\] (before the scaling to `initial_solid_fraction`).
        radius_min_m: Real,
        /// Largest radius drawn \[m\] (before the scaling to `initial_solid_fraction`).
        radius_max_m: Real,
        /// Material index (0-based) of every particle.
        #[serde(default)]
        material: usize,
        /// Solid fraction of the loose cloud \[-\], in (0, 0.6]; 0.3-0.35 inserts quickly.
        initial_solid_fraction: Real,
    },
    /// Spheres read from a particle CSV file (`x,y,z,r` in metres, see
    /// [`crate::particles_csv`]); the density comes from the material. A further column
    /// `material` (a 0-based index into `materials`) gives each particle its own material;
    /// without it every particle has `material`.
    Csv {
        /// Path of the CSV file, relative to the scene file's directory unless absolute.
        path: PathBuf,
        /// Material index (0-based) of every particle (when the file has no `material` column).
        #[serde(default)]
        material: usize,
    },
}

/// A region of space.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Region {
    /// Axis-aligned box.
    Box {
        /// Lower corner \[m\].
        min_m: Vec3,
        /// Upper corner \[m\].
        max_m: Vec3,
    },
}

/// One wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Name (letters, digits, `_`, `-`, `.`), unique; prefixes the wall's `history.csv` columns.
    pub name: String,
    /// Shape and initial position.
    pub shape: WallShapeSpec,
    /// Effective modulus E* of the ball–wall contacts \[Pa\] (`kn = π R E*` for a ball of radius R).
    pub effective_modulus_pa: Real,
    /// Normal-to-shear stiffness ratio of the ball–wall contacts \[-\].
    pub stiffness_ratio: Real,
    /// Friction coefficient of the ball–wall contacts \[-\].
    pub friction: Real,
    /// Normal critical-damping ratio of the ball–wall dashpot \[-\] (default 0).
    #[serde(default)]
    pub normal_damping_ratio: Real,
    /// Shear critical-damping ratio of the ball–wall dashpot \[-\] (default 0).
    #[serde(default)]
    pub shear_damping_ratio: Real,
    /// Motion: `Fixed` (default), `Velocity(velocity_m_s: (x, y, z))` \[m/s\] or
    /// `Servo(target_stress_pa, relaxation, max_speed_m_s)` \[Pa, -, m/s\].
    #[serde(default)]
    pub motion: WallMotion,
    /// Area over which the wall's stress is measured \[m²\]; `None` (default): from the other walls
    /// (opposing plane pairs, or the cylinder's radius).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress_area_m2: Option<Real>,
}

/// Shape of a wall as written in a scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum WallShapeSpec {
    /// Infinite plane.
    Plane {
        /// A point on the plane \[m\].
        point_m: Vec3,
        /// Normal pointing towards the particles (any non-zero length).
        inward_normal: Vec3,
    },
    /// Inside of an infinite circular cylinder (particles inside).
    CylinderInside {
        /// A point on the axis \[m\].
        base_m: Vec3,
        /// Axis direction (any non-zero length).
        axis: Vec3,
        /// Inner radius \[m\].
        radius_m: Real,
    },
}

impl WallShapeSpec {
    /// The geometry shape (direction not yet normalised).
    pub fn to_shape(&self) -> WallShape {
        match *self {
            WallShapeSpec::Plane {
                point_m,
                inward_normal,
            } => WallShape::Plane {
                point: point_m,
                normal: inward_normal,
            },
            WallShapeSpec::CylinderInside {
                base_m,
                axis,
                radius_m,
            } => WallShape::CylinderInside {
                base: base_m,
                axis,
                radius: radius_m,
            },
        }
    }
}

/// Six plane walls around an axis-aligned box, all with the same contact properties and motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxWalls {
    /// Lower corner \[m\].
    pub min_m: Vec3,
    /// Upper corner \[m\].
    pub max_m: Vec3,
    /// Effective modulus E* of the ball–wall contacts \[Pa\].
    pub effective_modulus_pa: Real,
    /// Normal-to-shear stiffness ratio of the ball–wall contacts \[-\].
    pub stiffness_ratio: Real,
    /// Friction coefficient of the ball–wall contacts \[-\].
    pub friction: Real,
    /// Normal critical-damping ratio of the ball–wall dashpot \[-\] (default 0).
    #[serde(default)]
    pub normal_damping_ratio: Real,
    /// Shear critical-damping ratio of the ball–wall dashpot \[-\] (default 0).
    #[serde(default)]
    pub shear_damping_ratio: Real,
    /// Motion of each of the six walls (a servo moves each along its own normal).
    #[serde(default)]
    pub motion: WallMotion,
}

/// Names of the six box walls, in the order they are created.
pub const BOX_WALL_NAMES: [&str; 6] = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];

impl BoxWalls {
    /// The six walls: `x_min` (normal +x through `min_m`), `x_max` (normal −x through `max_m`),
    /// then y and z likewise.
    pub fn expand(&self) -> Vec<WallSpec> {
        let mut out = Vec::with_capacity(6);
        for (k, axis) in [Vec3::X, Vec3::Y, Vec3::Z].into_iter().enumerate() {
            for (side, (point, normal)) in [(self.min_m, axis), (self.max_m, -axis)]
                .into_iter()
                .enumerate()
            {
                out.push(WallSpec {
                    name: BOX_WALL_NAMES[2 * k + side].to_string(),
                    shape: WallShapeSpec::Plane {
                        point_m: point,
                        inward_normal: normal,
                    },
                    effective_modulus_pa: self.effective_modulus_pa,
                    stiffness_ratio: self.stiffness_ratio,
                    friction: self.friction,
                    normal_damping_ratio: self.normal_damping_ratio,
                    shear_damping_ratio: self.shear_damping_ratio,
                    motion: self.motion,
                    stress_area_m2: None,
                });
            }
        }
        out
    }
}

/// Run control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Largest total number of steps (a resumed run continues up to this count).
    pub steps: u64,
    /// Stop once the simulated time reaches this value \[s\].
    #[serde(default)]
    pub end_time_s: Option<Real>,
    /// Stop (at a history sample) once the unbalanced-force ratio (mean unbalanced force over
    /// mean contact force) is below this value \[-\] and there is at least one active contact.
    #[serde(default)]
    pub stop_when_unbalanced_below: Option<Real>,
    /// With `stop_when_unbalanced_below`: also require every servo wall's stress to be within
    /// this relative tolerance of its target, `|σ − σ_target| ≤ tol · σ_target` \[-\].
    #[serde(default)]
    pub stop_requires_servo_within: Option<Real>,
    /// Simulation settings (time step, damping, gravity, neighbour search, energy tracking),
    /// [`SimSettings`] itself: every field may be left out.
    #[serde(default)]
    pub settings: SimSettings,
    /// Steps between rows of `history.csv` (and checks of the stop rule), ≥ 1 (default 100).
    #[serde(default = "default_history_interval")]
    pub history_interval_steps: u64,
    /// Steps between `particles_{step}.vtu` frames; 0 (default): only the first and last frame.
    #[serde(default)]
    pub vtk_interval_steps: u64,
    /// Steps between `checkpoint.bin` writes; 0 (default): only at the end of the run.
    #[serde(default)]
    pub checkpoint_interval_steps: u64,
}

fn default_history_interval() -> u64 {
    100
}

/// Read and validate a scene file.
///
/// # Errors
/// [`GtmError::Io`] naming the path if it cannot be read; otherwise as [`parse_scene`], with the
/// path as the file name.
pub fn load_scene(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, "cannot read scene", e))?;
    parse_scene(&text, &path.display().to_string())
}

/// Parse and validate scene text; `source` names it in errors.
///
/// # Errors
/// [`GtmError::Parse`] with `source`, the 1-based line and a message with the column for
/// malformed RON, an unknown or missing field or a value of the wrong type; then the
/// [`GtmError::InvalidInput`] of [`Scene::validate`] naming the field.
pub fn parse_scene(text: &str, source: &str) -> Result<Scene> {
    let options =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let scene: Scene = options.from_str(text).map_err(|e| GtmError::Parse {
        file: source.to_string(),
        line: e.span.start.line,
        message: format!("column {}: {}", e.span.start.col, e.code),
    })?;
    scene.validate()?;
    Ok(scene)
}

fn require_vec_finite(field: &str, v: Vec3) -> Result<()> {
    for (c, x) in ["x", "y", "z"].iter().zip(v.to_array()) {
        require_finite(&format!("{field}.{c}"), x)?;
    }
    Ok(())
}

fn require_direction(field: &str, v: Vec3) -> Result<()> {
    require_vec_finite(field, v)?;
    if v.length_squared() > 0.0 && v.length_squared().is_finite() {
        Ok(())
    } else {
        Err(GtmError::invalid(
            field,
            format!("({}, {}, {})", v.x, v.y, v.z),
            "must be a non-zero direction",
        ))
    }
}

fn require_box(prefix: &str, min: Vec3, max: Vec3) -> Result<()> {
    require_vec_finite(&format!("{prefix}.min_m"), min)?;
    require_vec_finite(&format!("{prefix}.max_m"), max)?;
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        if max[k] <= min[k] {
            return Err(GtmError::invalid(
                format!("{prefix}.max_m.{c}"),
                max[k],
                format!(
                    "must be greater than {prefix}.min_m.{c} ({}): the box needs a positive extent",
                    min[k]
                ),
            ));
        }
    }
    Ok(())
}

/// Largest dashpot ratio β of a scene (100 times critical damping): the time-step estimate
/// scales the stiffness by `1/(√(1+β²) − β)²`, which loses its precision for larger β (and is
/// infinite, a time step of 0, from β ≈ 1e8).
pub const MAX_DAMPING_RATIO: Real = 100.0;

fn require_damping(field: &str, beta: Real) -> Result<()> {
    require_non_negative(field, beta)?;
    if beta > MAX_DAMPING_RATIO {
        return Err(GtmError::invalid(
            field,
            beta,
            format!(
                "must be at most {MAX_DAMPING_RATIO} (times critical damping): the time-step \
                 estimate is not reliable above"
            ),
        ));
    }
    Ok(())
}

fn require_contact(prefix: &str, e: Real, k: Real, mu: Real, bn: Real, bs: Real) -> Result<()> {
    require_positive(&format!("{prefix}.effective_modulus_pa"), e)?;
    require_positive(&format!("{prefix}.stiffness_ratio"), k)?;
    require_non_negative(&format!("{prefix}.friction"), mu)?;
    require_damping(&format!("{prefix}.normal_damping_ratio"), bn)?;
    require_damping(&format!("{prefix}.shear_damping_ratio"), bs)
}

fn require_material_index(field: &str, m: usize, n: usize) -> Result<()> {
    if m < n {
        Ok(())
    } else {
        Err(GtmError::invalid(
            field,
            m,
            format!(
                "there {} only {n} material{} (indices start at 0)",
                if n == 1 { "is" } else { "are" },
                if n == 1 { "" } else { "s" }
            ),
        ))
    }
}

impl Scene {
    /// Every wall of the scene: the six box walls (if any), then `walls`.
    pub fn wall_specs(&self) -> Vec<WallSpec> {
        let mut v = self
            .box_walls
            .as_ref()
            .map(BoxWalls::expand)
            .unwrap_or_default();
        v.extend(self.walls.iter().cloned());
        v
    }

    /// Check every value; the error names the field (`materials[0].effective_modulus_pa`,
    /// `walls[2].shape.inward_normal`, `run.settings.timestep_factor`, ...).
    pub fn validate(&self) -> Result<()> {
        if self.name.trim().is_empty() {
            return Err(GtmError::invalid("name", "\"\"", "must not be empty"));
        }
        if self.materials.is_empty() {
            return Err(GtmError::invalid(
                "materials",
                "[]",
                "at least one material is needed",
            ));
        }
        for (k, m) in self.materials.iter().enumerate() {
            m.validate(&format!("materials[{k}]"))?;
            require_damping(
                &format!("materials[{k}].normal_damping_ratio"),
                m.normal_damping_ratio,
            )?;
            require_damping(
                &format!("materials[{k}].shear_damping_ratio"),
                m.shear_damping_ratio,
            )?;
        }
        let nm = self.materials.len();
        match &self.particles {
            Particles::Generate {
                region,
                count,
                radius_min_m,
                radius_max_m,
                material,
                initial_solid_fraction,
            } => {
                let Region::Box { min_m, max_m } = region;
                require_box("particles.region", *min_m, *max_m)?;
                if *count == 0 || *count > MAX_GENERATED_PARTICLES {
                    return Err(GtmError::invalid(
                        "particles.count",
                        count,
                        format!(
                            "must be at least 1 and at most {MAX_GENERATED_PARTICLES} (a larger \
                             cloud would not fit in memory)"
                        ),
                    ));
                }
                require_positive("particles.radius_min_m", *radius_min_m)?;
                require_positive("particles.radius_max_m", *radius_max_m)?;
                if radius_min_m > radius_max_m {
                    return Err(GtmError::invalid(
                        "particles.radius_min_m",
                        radius_min_m,
                        format!("must not exceed particles.radius_max_m ({radius_max_m})"),
                    ));
                }
                require_material_index("particles.material", *material, nm)?;
                let f = *initial_solid_fraction;
                if !(f.is_finite() && f > 0.0 && f <= 0.6) {
                    return Err(GtmError::invalid(
                        "particles.initial_solid_fraction",
                        f,
                        "must lie in (0, 0.6]; random insertion cannot build denser clouds (0.3-0.35 is typical), the walls compact it afterwards",
                    ));
                }
            }
            Particles::Csv { path, material } => {
                if path.as_os_str().is_empty() {
                    return Err(GtmError::invalid(
                        "particles.path",
                        "\"\"",
                        "must name a particle CSV file (x,y,z,r in metres)",
                    ));
                }
                require_material_index("particles.material", *material, nm)?;
            }
        }
        if let Some(b) = &self.box_walls {
            require_box("box_walls", b.min_m, b.max_m)?;
            require_contact(
                "box_walls",
                b.effective_modulus_pa,
                b.stiffness_ratio,
                b.friction,
                b.normal_damping_ratio,
                b.shear_damping_ratio,
            )?;
            b.motion.validate("box_walls.motion")?;
        }
        let mut names: Vec<String> = if self.box_walls.is_some() {
            BOX_WALL_NAMES.iter().map(|s| s.to_string()).collect()
        } else {
            Vec::new()
        };
        for (k, w) in self.walls.iter().enumerate() {
            let p = format!("walls[{k}]");
            let ok = !w.name.is_empty()
                && w.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
            if !ok {
                return Err(GtmError::invalid(
                    format!("{p}.name"),
                    format!("{:?}", w.name),
                    "must be non-empty and use only letters, digits, `_`, `-` and `.` (it names history.csv columns)",
                ));
            }
            if names.contains(&w.name) {
                return Err(GtmError::invalid(
                    format!("{p}.name"),
                    format!("{:?}", w.name),
                    "is already used by another wall (the box walls are x_min, x_max, y_min, y_max, z_min, z_max)",
                ));
            }
            names.push(w.name.clone());
            match w.shape {
                WallShapeSpec::Plane {
                    point_m,
                    inward_normal,
                } => {
                    require_vec_finite(&format!("{p}.shape.point_m"), point_m)?;
                    require_direction(&format!("{p}.shape.inward_normal"), inward_normal)?;
                }
                WallShapeSpec::CylinderInside {
                    base_m,
                    axis,
                    radius_m,
                } => {
                    require_vec_finite(&format!("{p}.shape.base_m"), base_m)?;
                    require_direction(&format!("{p}.shape.axis"), axis)?;
                    require_positive(&format!("{p}.shape.radius_m"), radius_m)?;
                }
            }
            require_contact(
                &p,
                w.effective_modulus_pa,
                w.stiffness_ratio,
                w.friction,
                w.normal_damping_ratio,
                w.shear_damping_ratio,
            )?;
            w.motion.validate(&format!("{p}.motion"))?;
            if let Some(a) = w.stress_area_m2 {
                require_positive(&format!("{p}.stress_area_m2"), a)?;
            }
        }
        for (k, b) in self.bonds.iter().enumerate() {
            let p = format!("bonds[{k}]");
            b.validate(&p, nm)?;
            let norm = |m: MaterialPair| match m {
                MaterialPair::Pair(a, b) => MaterialPair::Pair(a.min(b), a.max(b)),
                all => all,
            };
            if let Some(j) = self.bonds[..k]
                .iter()
                .position(|o| norm(o.materials) == norm(b.materials))
            {
                return Err(GtmError::invalid(
                    format!("{p}.materials"),
                    format!("{:?}", b.materials),
                    format!(
                        "bonds[{j}] already has these materials; give each material pair (and \
                         `All`) at most one rule"
                    ),
                ));
            }
        }
        let r = &self.run;
        if r.steps == 0 {
            return Err(GtmError::invalid("run.steps", 0, "must be at least 1"));
        }
        if let Some(t) = r.end_time_s {
            require_positive("run.end_time_s", t)?;
        }
        if let Some(u) = r.stop_when_unbalanced_below {
            require_positive("run.stop_when_unbalanced_below", u)?;
        }
        if let Some(tol) = r.stop_requires_servo_within {
            require_positive("run.stop_requires_servo_within", tol)?;
            if r.stop_when_unbalanced_below.is_none() {
                return Err(GtmError::invalid(
                    "run.stop_requires_servo_within",
                    tol,
                    "only applies together with run.stop_when_unbalanced_below; set that too",
                ));
            }
            let servo = self
                .wall_specs()
                .iter()
                .any(|w| matches!(w.motion, WallMotion::Servo { .. }));
            if !servo {
                return Err(GtmError::invalid(
                    "run.stop_requires_servo_within",
                    tol,
                    "no wall has Servo motion; remove this field or give a wall `motion: Servo(...)`",
                ));
            }
        }
        r.settings.validate("run.settings")?;
        if r.history_interval_steps == 0 {
            return Err(GtmError::invalid(
                "run.history_interval_steps",
                0,
                "must be at least 1",
            ));
        }
        Ok(())
    }

    /// The scene as run: box walls expanded into `walls`, a CSV path made absolute against
    /// `scene_dir`. Building it gives the same simulation as building `self`.
    pub fn resolved(&self, scene_dir: &Path) -> Scene {
        let mut s = self.clone();
        s.walls = self.wall_specs();
        s.box_walls = None;
        if let Particles::Csv { path, .. } = &mut s.particles {
            let p = resolve_path(scene_dir, path);
            *path = std::fs::canonicalize(&p).unwrap_or(p);
        }
        s
    }
}

fn resolve_path(dir: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        dir.join(p)
    }
}

/// Build the [`Simulation`] of a scene; `scene_dir` is the directory relative paths start from.
///
/// # Errors
/// The errors of [`Scene::validate`]; of the packing (a cloud too dense for random insertion
/// names `particles.initial_solid_fraction`); of the CSV reader (file, line and column, e.g. a
/// NaN coordinate or a negative radius); and of [`Simulation::new`].
pub fn build_simulation(scene: &Scene, scene_dir: &Path) -> Result<Simulation> {
    scene.validate()?;
    let mut store = ParticleStore::new();
    match &scene.particles {
        Particles::Generate {
            region: Region::Box { min_m, max_m },
            count,
            radius_min_m,
            radius_max_m,
            material,
            initial_solid_fraction,
        } => {
            let spheres = random_box_packing(
                *min_m,
                *max_m,
                *count,
                *radius_min_m,
                *radius_max_m,
                *initial_solid_fraction,
                scene.seed,
            )?;
            let rho = scene.materials[*material].density_kg_m3;
            for (x, r) in spheres {
                store.push(x, r, rho, *material as u32)?;
            }
        }
        Particles::Csv { path, material } => {
            let p = resolve_path(scene_dir, path);
            let (spheres, column) = read_packing_csv_with(&p, "material")?;
            if spheres.is_empty() {
                return Err(GtmError::invalid(
                    "particles.path",
                    p.display(),
                    "the particle file has no particles (only a header)",
                ));
            }
            let nm = scene.materials.len();
            let materials: Vec<usize> = match column {
                None => vec![*material; spheres.len()],
                Some(values) => values
                    .iter()
                    .map(|(line, v)| match v.parse::<usize>() {
                        Ok(m) if m < nm => Ok(m),
                        _ => Err(GtmError::Parse {
                            file: p.display().to_string(),
                            line: *line,
                            message: format!(
                                "column `material`: `{v}` is no material index of the scene \
                                 (0-based, below {nm})"
                            ),
                        }),
                    })
                    .collect::<Result<_>>()?,
            };
            for ((x, r), m) in spheres.into_iter().zip(materials) {
                store.push(x, r, scene.materials[m].density_kg_m3, m as u32)?;
            }
        }
    }
    let walls: Vec<Wall> = scene
        .wall_specs()
        .iter()
        .map(|w| {
            let mut wall = Wall::new(
                w.name.clone(),
                w.shape.to_shape(),
                w.motion,
                ContactMaterial {
                    effective_modulus: w.effective_modulus_pa,
                    stiffness_ratio: w.stiffness_ratio,
                    friction: w.friction,
                    normal_damping_ratio: w.normal_damping_ratio,
                    shear_damping_ratio: w.shear_damping_ratio,
                },
            );
            if let Some(a) = w.stress_area_m2 {
                wall.area = WallArea::Fixed(a);
            }
            wall
        })
        .collect();
    let mut sim = Simulation::new(
        store,
        scene.materials.clone(),
        walls,
        scene.run.settings.clone(),
    )?;
    install_scene_bonds(scene, &mut sim)?;
    // A servo needs the stress it controls, and a moving wall (a loading platen) is there to
    // measure one: an automatic area of 0 leaves them blind.
    let specs = scene.wall_specs();
    for (k, w) in sim.walls.iter().enumerate() {
        let loading = match w.motion {
            WallMotion::Servo { .. } => true,
            WallMotion::Velocity { velocity_m_s } => velocity_m_s != Vec3::ZERO,
            _ => false,
        };
        if loading
            && w.area == WallArea::Auto
            && w.current_area.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            let box_walls = scene.box_walls.is_some();
            let field = if box_walls && k < BOX_WALL_NAMES.len() {
                "box_walls.motion".to_string()
            } else {
                let n = if box_walls { BOX_WALL_NAMES.len() } else { 0 };
                format!("walls[{}].stress_area_m2", k - n)
            };
            return Err(GtmError::invalid(
                field,
                format!("{} (automatic area {} m²)", specs[k].name, w.current_area),
                "the stress area of this servo or moving wall cannot be determined from the \
                 other walls (an automatic area needs the opposing plane pairs across it, or a \
                 cylinder wall); give `stress_area_m2` (e.g. the specimen's cross-section)",
            ));
        }
    }
    if !(sim.dt.is_finite() && sim.dt > 0.0) {
        return Err(GtmError::invalid(
            "run.settings",
            format!("time step {:e} s", sim.dt),
            "the scene gives no usable time step: a contact is infinitely stiff (check the \
             moduli and radii of materials and walls)",
        ));
    }
    Ok(sim)
}

/// Install the scene's bonds ([`Scene::bonds`], [`BondSpec`]) on `sim`, built from the scene
/// and not stepped yet. Returns the bonds installed per law.
///
/// # Errors
/// [`GtmError::InvalidInput`] naming `bonds[k].installation_gap` when a rule's gap exceeds the
/// Verlet skin (contacts farther apart are not seen; raise `run.settings.skin_m`), and the errors
/// of the bond constructors and of [`Simulation::install_bonds`].
pub fn install_scene_bonds(scene: &Scene, sim: &mut Simulation) -> Result<BondCounts> {
    if scene.bonds.is_empty() {
        return Ok(BondCounts::default());
    }
    let r_max = sim.particles.radius.iter().copied().fold(0.0, Real::max);
    let mut widest: Real = Real::NEG_INFINITY;
    for (k, b) in scene.bonds.iter().enumerate() {
        let g = b.installation_gap.gap_for(r_max, r_max);
        if g > sim.skin() {
            return Err(GtmError::invalid(
                format!("bonds[{k}].installation_gap"),
                format!("{:?} ({g:e} m)", b.installation_gap),
                format!(
                    "exceeds the Verlet skin {:e} m, beyond which contacts are not seen; raise \
                     `run.settings.skin_m` or lower the gap",
                    sim.skin()
                ),
            ));
        }
        widest = widest.max(g);
    }
    sim.install_bonds(widest, |c: &BondCandidate| {
        let [ri, rj] = c.radius;
        let Some(k) = bond_rule_of(&scene.bonds, c.material[0] as usize, c.material[1] as usize)
        else {
            return Ok(None);
        };
        let rule = &scene.bonds[k];
        if c.gap > rule.installation_gap.gap_for(ri, rj) {
            return Ok(None);
        }
        match rule.bond(ri, rj, c.linear) {
            Ok(b) => Ok(Some((b, k as u32))),
            Err(e) => Err(GtmError::invalid(
                format!("bonds[{k}]"),
                format!("the contact of particles {} and {}", c.i, c.j),
                e.to_string(),
            )),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TempDir;

    /// A small valid scene; `{P}` is replaced by the particles block, `{W}` by extra text in
    /// the walls list, `{R}` by extra run fields.
    const BASE: &str = r#"Scene(
    name: "t",
    seed: 1,
    materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3)],
    particles: {P},
    box_walls: BoxWalls(min_m: (0, 0, 0), max_m: (0.004, 0.004, 0.004), effective_modulus_pa: 1.0e8,
        stiffness_ratio: 1.5, friction: 0.0,
        motion: Servo(target_stress_pa: 1.0e4, relaxation: 0.5, max_speed_m_s: 0.5)),
    walls: [{W}],
    run: (steps: 10, settings: (local_damping: 0.7{S}){R}),
)
"#;
    const GEN: &str = "Generate(region: Box(min_m: (0, 0, 0), max_m: (0.004, 0.004, 0.004)), \
        count: 20, radius_min_m: 2.5e-4, radius_max_m: 4.0e-4, initial_solid_fraction: 0.3)";

    fn scene_text(p: &str, w: &str, r: &str) -> String {
        BASE.replace("{P}", p)
            .replace("{W}", w)
            .replace("{R}", r)
            .replace("{S}", "")
    }

    /// As [`scene_text`] with `s` appended inside `run.settings`.
    fn with_settings(s: &str) -> String {
        BASE.replace("{P}", GEN)
            .replace("{W}", "")
            .replace("{R}", "")
            .replace("{S}", s)
    }

    fn err(text: &str) -> GtmError {
        match parse_scene(text, "s.ron") {
            Ok(s) => panic!("expected an error, got {s:?}"),
            Err(e) => e,
        }
    }

    #[test]
    fn a_servo_platen_without_a_stress_area_is_an_error() {
        // Two plane platens and no other walls: nothing bounds the automatic area.
        let platens = |area: &str| {
            format!(
                r#"Scene(name: "p", seed: 1,
    materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3)],
    particles: {GEN},
    walls: [
        (name: "bottom", shape: Plane(point_m: (0, 0, 0), inward_normal: (0, 0, 1)),
         effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.0, motion: Fixed),
        (name: "top", shape: Plane(point_m: (0, 0, 0.004), inward_normal: (0, 0, -1)),
         effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.0,
         motion: Servo(target_stress_pa: 1.0e4, relaxation: 0.5, max_speed_m_s: 0.5){area}),
    ],
    run: (steps: 10),
)"#
            )
        };
        let t = TempDir::new("scene_area");
        let scene = parse_scene(&platens(""), "p.ron").unwrap();
        let e = build_simulation(&scene, t.path()).unwrap_err();
        match &e {
            GtmError::InvalidInput { field, value, .. } => {
                assert_eq!(field, "walls[1].stress_area_m2");
                assert!(value.contains("top"), "{value}");
            }
            other => panic!("expected InvalidInput, got {other:?}"),
        }
        // With the area given, or a fixed wall without one, it builds.
        let scene = parse_scene(&platens(", stress_area_m2: 1.6e-5"), "p.ron").unwrap();
        let sim = build_simulation(&scene, t.path()).unwrap();
        assert_eq!(sim.walls[1].area, WallArea::Fixed(1.6e-5));
    }

    #[test]
    fn base_scene_parses_and_builds() {
        let s = parse_scene(&scene_text(GEN, "", ""), "s.ron").unwrap();
        assert_eq!(s.wall_specs().len(), 6);
        assert_eq!(s.run.history_interval_steps, 100);
        assert_eq!(s.run.settings.timestep_factor, 0.5);
        let sim = build_simulation(&s, Path::new(".")).unwrap();
        assert_eq!(sim.particles.len(), 20);
        assert_eq!(sim.walls.len(), 6);
        assert_eq!(sim.walls[1].name, "x_max");
        assert_eq!(sim.walls[1].inward_normal(), Some(-Vec3::X));
        // The resolved scene round-trips through RON and builds the same simulation.
        let r = s.resolved(Path::new("."));
        let text = ron::ser::to_string_pretty(&r, ron::ser::PrettyConfig::default()).unwrap();
        let back = parse_scene(&text, "run.ron").unwrap();
        assert_eq!(back, r);
        let sim2 = build_simulation(&back, Path::new(".")).unwrap();
        assert_eq!(sim2.particles.pos, sim.particles.pos);
    }

    #[test]
    fn sim_settings_are_read_from_a_scene_directly() {
        // A scene's `run.settings` is `SimSettings`: written out and read back unchanged, every
        // field optional.
        let sim = SimSettings {
            timestep_factor: 0.25,
            fixed_timestep_s: Some(1e-7),
            local_damping: 0.7,
            track_energy: true,
            ..SimSettings::default()
        };
        let text = ron::to_string(&sim).unwrap();
        let s: SimSettings = ron::from_str(&text).unwrap();
        assert_eq!(s, sim);
        let empty: SimSettings = ron::from_str("()").unwrap();
        assert_eq!(empty, SimSettings::default());
        let s = parse_scene(&with_settings(", record_cracks: true"), "s.ron").unwrap();
        assert!(s.run.settings.record_cracks);
        assert_eq!(s.run.settings.local_damping, 0.7);
    }

    #[test]
    fn options_may_be_written_plain_or_with_some() {
        for v in ["1e-5", "Some(1e-5)"] {
            let s = parse_scene(
                &scene_text(GEN, "", &format!(", stop_when_unbalanced_below: {v}")),
                "s",
            )
            .unwrap();
            assert_eq!(s.run.stop_when_unbalanced_below, Some(1e-5));
        }
    }

    #[test]
    fn malformed_ron_gives_the_line() {
        let text = scene_text(GEN, "", "").replace("seed: 1,", "seed: 1,,");
        match err(&text) {
            GtmError::Parse {
                file,
                line,
                message,
            } => {
                assert_eq!(file, "s.ron");
                assert_eq!(line, 3, "{message}");
                assert!(message.contains("column"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        // Unclosed: the error is at the end.
        assert!(matches!(err("Scene(name: \"x\""), GtmError::Parse { .. }));
        assert!(matches!(err(""), GtmError::Parse { .. }));
    }

    #[test]
    fn unknown_field_names_the_field_and_line() {
        // In a struct.
        let text = scene_text(GEN, "", "").replace("friction: 0.3)", "friction: 0.3, fricton: 1)");
        match err(&text) {
            GtmError::Parse { line, message, .. } => {
                assert_eq!(line, 4);
                assert!(message.contains("fricton"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        // In an enum struct variant.
        let text = scene_text(&GEN.replace("count:", "cuont: 3, count:"), "", "");
        let m = err(&text).to_string();
        assert!(m.contains("cuont") && m.starts_with("s.ron:5:"), "{m}");
        // In the settings (all-default struct) and in the wall motion.
        let m = err(&with_settings(", timestep: 1")).to_string();
        assert!(
            m.contains("timestep") && m.contains("Settings") && m.starts_with("s.ron:10:"),
            "{m}"
        );
        let text = scene_text(GEN, "", "").replace("relaxation: 0.5", "relaxaton: 0.5");
        let m = err(&text).to_string();
        assert!(m.contains("relaxaton"), "{m}");
        // A missing field is named too.
        let text = scene_text(GEN, "", "").replace("seed: 1,", "");
        let m = err(&text).to_string();
        assert!(m.contains("seed"), "{m}");
    }

    #[test]
    fn bad_values_name_the_field() {
        let cases: Vec<(String, &str)> = vec![
            (
                scene_text(&GEN.replace("radius_min_m: 2.5e-4", "radius_min_m: -2.5e-4"), "", ""),
                "particles.radius_min_m",
            ),
            (
                scene_text(GEN, "", "").replace("effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3", "effective_modulus_pa: -1.0e8, stiffness_ratio: 1.5, friction: 0.3"),
                "materials[0].effective_modulus_pa",
            ),
            (
                scene_text(GEN, "", "").replace("effective_modulus_pa: 1.0e8,\n", "effective_modulus_pa: 0.0,\n"),
                "box_walls.effective_modulus_pa",
            ),
            (
                scene_text(&GEN.replace("count: 20", "count: 0"), "", ""),
                "particles.count",
            ),
            (
                scene_text(&GEN.replace("count: 20", "count: 20, material: 3"), "", ""),
                "particles.material",
            ),
            (
                with_settings(", timestep_factor: 2.0"),
                "run.settings.timestep_factor",
            ),
            (
                scene_text(GEN, "(name: \"lid\", shape: Plane(point_m: (0,0,1), inward_normal: (0,0,0)), effective_modulus_pa: 1e9, stiffness_ratio: 1.5, friction: 0.0)", ""),
                "walls[0].shape.inward_normal",
            ),
            (
                scene_text(GEN, "(name: \"x_min\", shape: Plane(point_m: (0,0,1), inward_normal: (0,0,1)), effective_modulus_pa: 1e9, stiffness_ratio: 1.5, friction: 0.0)", ""),
                "walls[0].name",
            ),
            (
                scene_text(GEN, "(name: \"c\", shape: CylinderInside(base_m: (0,0,0), axis: (0,0,1), radius_m: -1), effective_modulus_pa: 1e9, stiffness_ratio: 1.5, friction: 0.0)", ""),
                "walls[0].shape.radius_m",
            ),
            (
                scene_text(GEN, "", "").replace("target_stress_pa: 1.0e4", "target_stress_pa: -1.0e4"),
                "box_walls.motion.target_stress_pa",
            ),
            (
                scene_text(GEN, "", ", stop_requires_servo_within: 0.01"),
                "run.stop_requires_servo_within",
            ),
            (
                scene_text(GEN, "", "").replace("steps: 10", "steps: 0"),
                "run.steps",
            ),
            (
                scene_text(&GEN.replace("initial_solid_fraction: 0.3", "initial_solid_fraction: 0.7"), "", ""),
                "particles.initial_solid_fraction",
            ),
            (
                scene_text(&GEN.replace("max_m: (0.004, 0.004, 0.004)), count", "max_m: (0.004, 0.0, 0.004)), count"), "", ""),
                "particles.region.max_m.y",
            ),
            (
                with_settings(", gravity_m_s2: (0, 0, NaN)"),
                "run.settings.gravity_m_s2.z",
            ),
        ];
        for (text, field) in cases {
            let e = err(&text);
            assert!(matches!(e, GtmError::InvalidInput { .. }), "{field}: {e:?}");
            let m = e.to_string();
            assert!(m.contains(field), "expected `{field}` in: {m}");
        }
    }

    #[test]
    fn csv_particles_and_their_errors() {
        let t = TempDir::new("scene_csv");
        std::fs::write(
            t.path().join("pack.csv"),
            "x,y,z,r\n0.001,0.001,0.001,3e-4\n0.002,0.002,0.002,3e-4\n",
        )
        .unwrap();
        let text = scene_text("Csv(path: \"pack.csv\")", "", "");
        let s = parse_scene(&text, "s").unwrap();
        let sim = build_simulation(&s, t.path()).unwrap();
        assert_eq!(sim.particles.len(), 2);
        assert!((sim.particles.density(1) - 2650.0).abs() < 1e-9);
        // The resolved path is absolute and still builds.
        let r = s.resolved(t.path());
        match &r.particles {
            Particles::Csv { path, .. } => assert!(path.is_absolute()),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            build_simulation(&r, Path::new("/"))
                .unwrap()
                .particles
                .len(),
            2
        );

        std::fs::write(
            t.path().join("nan.csv"),
            "x,y,z,r\n0.001,0.001,0.001,3e-4\n0.002,NaN,0.002,3e-4\n",
        )
        .unwrap();
        let s = parse_scene(&scene_text("Csv(path: \"nan.csv\")", "", ""), "s").unwrap();
        match build_simulation(&s, t.path()).unwrap_err() {
            GtmError::Parse {
                file,
                line,
                message,
            } => {
                assert!(file.ends_with("nan.csv"), "{file}");
                assert_eq!(line, 3);
                assert!(message.contains('y'), "{message}");
            }
            other => panic!("{other:?}"),
        }
        std::fs::write(t.path().join("neg.csv"), "x,y,z,r\n0,0,0,-1e-4\n").unwrap();
        let s = parse_scene(&scene_text("Csv(path: \"neg.csv\")", "", ""), "s").unwrap();
        let m = build_simulation(&s, t.path()).unwrap_err().to_string();
        assert!(m.contains("neg.csv:2:"), "{m}");
        let s = parse_scene(&scene_text("Csv(path: \"missing.csv\")", "", ""), "s").unwrap();
        let e = build_simulation(&s, t.path()).unwrap_err();
        assert!(matches!(e, GtmError::Io { .. }), "{e:?}");
        assert!(e.to_string().contains("missing.csv"), "{e}");
    }

    /// A flat-joint rule for `materials` with the tensile strength `t` \[Pa\].
    fn fj_rule(materials: &str, t: &str) -> String {
        format!(
            "(materials: {materials}, law: FlatJoint(radial_elements: 1, \
             circumferential_elements: 3, radius_multiplier: 1.0, friction: 0.5), \
             bond_modulus_pa: 1.0e8, bond_stiffness_ratio: 1.5, tensile_strength_pa: {t}, \
             cohesion_pa: 2.0e6, friction_angle_deg: 30.0)"
        )
    }

    const PB_RULE: &str = "(materials: Pair(1, 0), law: ParallelBond(radius_multiplier: 0.8, \
        moment_factor: 0.5), bond_modulus_pa: 2.0e8, bond_stiffness_ratio: 2.0, \
        tensile_strength_pa: 3.0e6, cohesion_pa: 4.0e6, friction_angle_deg: 20.0, \
        installation_gap: Absolute(gap_m: 1.0e-6))";

    /// The base scene on `particles` with two materials and the given bond rules.
    fn bonded(particles: &str, rules: &[String]) -> String {
        scene_text(particles, "", "")
            .replace(
                "friction: 0.3)],",
                "friction: 0.3), (name: \"n\", density_kg_m3: 3000.0, effective_modulus_pa: \
                 2.0e8, stiffness_ratio: 1.5, friction: 0.4)],",
            )
            .replace(
                "    run: (",
                &format!("    bonds: [{}],\n    run: (", rules.join(", ")),
            )
    }

    /// A row of six touching spheres along x (overlap 1 µm), materials 0 0 0 1 1 1.
    fn row_csv(dir: &Path) {
        let mut text = String::from("x,y,z,r,material\n");
        for k in 0..6 {
            text.push_str(&format!(
                "{:e},2e-3,2e-3,2.5e-4,{}\n",
                5e-4 + k as f64 * 4.99e-4,
                k / 3
            ));
        }
        std::fs::write(dir.join("row.csv"), text).unwrap();
    }

    #[test]
    fn bonds_are_installed_per_material_pair() {
        let t = TempDir::new("scene_bonds");
        row_csv(t.path());
        let csv = "Csv(path: \"row.csv\")";
        // Flat joints for every pair, a parallel bond for the 0-1 pair.
        let text = bonded(csv, &[fj_rule("All", "1.0e6"), PB_RULE.to_string()]);
        let s = parse_scene(&text, "b.ron").unwrap();
        let sim = build_simulation(&s, t.path()).unwrap();
        assert_eq!(sim.particles.material, vec![0, 0, 0, 1, 1, 1]);
        assert!((sim.particles.density(4) - 3000.0).abs() < 1e-9);
        // Five contacts: 0-1, 1-2 and 3-4, 4-5 inside the materials, 2-3 between them.
        assert_eq!(sim.flat_joints().len(), 4);
        assert_eq!(sim.parallel_bonds().len(), 1);
        assert_eq!(sim.parallel_bonds().pairs[0], [2, 3]);
        assert_eq!(sim.parallel_bonds().tag, vec![1]);
        assert!(sim.flat_joints().tag.iter().all(|&t| t == 0));
        let pb = &sim.parallel_bonds().params[0];
        assert!((pb.moment_factor - 0.5).abs() < 1e-15);
        assert!((pb.radius - 0.8 * 2.5e-4).abs() < 1e-15);
        assert!((pb.kn - 2.0e8 / 5e-4).abs() < 1e-3);
        assert!((pb.strength.tensile - 3.0e6).abs() < 1e-9);
        let fj = &sim.flat_joints().params[0];
        assert!((fj.kn - 1.0e8 / 5e-4).abs() < 1e-3);
        assert!((fj.strength.tensile - 1.0e6).abs() < 1e-9);
        // Only a rule for one pair: the other contacts stay frictional.
        let text = bonded(csv, &[PB_RULE.to_string()]);
        let sim = build_simulation(&parse_scene(&text, "b.ron").unwrap(), t.path()).unwrap();
        assert_eq!(
            (sim.parallel_bonds().len(), sim.flat_joints().len()),
            (1, 0)
        );
        // The bonds run, and the resolved scene (run.ron) builds the same bonds.
        let mut sim = sim;
        for _ in 0..5 {
            sim.step().unwrap();
        }
        let r = parse_scene(&text, "b.ron").unwrap().resolved(t.path());
        let back = ron::ser::to_string_pretty(&r, ron::ser::PrettyConfig::default()).unwrap();
        let again = build_simulation(&parse_scene(&back, "run.ron").unwrap(), t.path()).unwrap();
        assert_eq!(again.parallel_bonds().pairs, vec![[2, 3]]);
        // A gap of 0.5 % of the radius bonds the touching contacts, a negative gap none.
        let gapped = |g: &str| {
            let rule = fj_rule("All", "1.0e6").replace(
                "friction_angle_deg: 30.0)",
                &format!("friction_angle_deg: 30.0, installation_gap: {g})"),
            );
            let text = bonded(csv, &[rule]);
            let sim = build_simulation(&parse_scene(&text, "b.ron").unwrap(), t.path()).unwrap();
            sim.flat_joints().len()
        };
        assert_eq!(gapped("MinRadiusRatio(ratio: 0.005)"), 5);
        assert_eq!(gapped("Absolute(gap_m: -2.0e-6)"), 0);
    }

    /// A `ContactBond` rule installs contact bonds with the strengths in newtons and the
    /// contact's linear springs; the fields it does not use are refused, by name.
    #[test]
    fn contact_bonds_from_a_scene() {
        let t = TempDir::new("scene_contact_bonds");
        row_csv(t.path());
        let csv = "Csv(path: \"row.csv\")";
        let rule = "(materials: All, law: ContactBond(tensile_strength_n: 2.0, \
                    shear_strength_n: 3.0))"
            .to_string();
        let text = bonded(csv, std::slice::from_ref(&rule));
        let sim = build_simulation(&parse_scene(&text, "b.ron").unwrap(), t.path()).unwrap();
        let cb = sim.contact_bonds();
        assert_eq!(cb.len(), 5);
        assert_eq!(sim.flat_joints().len() + sim.parallel_bonds().len(), 0);
        assert!(sim.linear_contacts().is_empty());
        let p = &cb.params[0];
        assert_eq!((p.tensile_strength, p.shear_strength), (2.0, 3.0));
        assert_eq!(p.crack_radius, 2.5e-4);
        assert!(p.linear.kn > 0.0 && p.linear.friction > 0.0);
        // The resolved scene (run.ron) builds the same bonds.
        let r = parse_scene(&text, "b.ron").unwrap().resolved(t.path());
        let back = ron::ser::to_string_pretty(&r, ron::ser::PrettyConfig::default()).unwrap();
        let again = build_simulation(&parse_scene(&back, "run.ron").unwrap(), t.path()).unwrap();
        assert_eq!(again.contact_bonds().pairs, cb.pairs);
        // Errors name the field.
        let msg = |rule: String| {
            let text = bonded(csv, &[rule]);
            match parse_scene(&text, "b.ron") {
                Ok(s) => build_simulation(&s, t.path()).unwrap_err().to_string(),
                Err(e) => e.to_string(),
            }
        };
        let m = msg(rule.replace("shear_strength_n: 3.0", "shear_strength_n: 0.0"));
        assert!(m.contains("bonds[0].law.shear_strength_n"), "{m}");
        let m = msg(rule.replace("3.0))", "3.0), cohesion_pa: 1.0e6)"));
        assert!(m.contains("bonds[0].cohesion_pa"), "{m}");
        let m = msg(fj_rule("All", "1e6").replace("bond_modulus_pa: 1.0e8, ", ""));
        assert!(m.contains("bonds[0].bond_modulus_pa"), "{m}");
    }

    #[test]
    fn bad_bonds_name_the_field_and_value() {
        let t = TempDir::new("scene_bad_bonds");
        row_csv(t.path());
        let csv = "Csv(path: \"row.csv\")";
        let cases: Vec<(String, &str, &str)> = vec![
            (
                bonded(GEN, &[fj_rule("All", "-3.0e6")]),
                "bonds[0].tensile_strength_pa",
                "-3000000",
            ),
            (
                bonded(GEN, &[fj_rule("All", "1e6"), fj_rule("Pair(0, 2)", "1e6")]),
                "bonds[1].materials",
                "Pair(0, 2)",
            ),
            (
                bonded(
                    GEN,
                    &[fj_rule("Pair(1, 0)", "1e6"), fj_rule("Pair(0, 1)", "1e6")],
                ),
                "bonds[1].materials",
                "Pair(0, 1)",
            ),
            (
                bonded(
                    GEN,
                    &[fj_rule("All", "1e6").replace("radial_elements: 1", "radial_elements: 0")],
                ),
                "bonds[0].law.radial_elements",
                "0",
            ),
            (
                bonded(GEN, &[fj_rule("All", "1e6").replace("30.0", "90.0")]),
                "bonds[0].friction_angle_deg",
                "90",
            ),
            (
                bonded(
                    GEN,
                    &[PB_RULE.replace("moment_factor: 0.5", "moment_factor: 1.5")],
                ),
                "bonds[0].law.moment_factor",
                "1.5",
            ),
            (
                bonded(
                    GEN,
                    &[PB_RULE.replace("bond_modulus_pa: 2.0e8", "bond_modulus_pa: 0.0")],
                ),
                "bonds[0].bond_modulus_pa",
                "0",
            ),
        ];
        for (text, field, value) in cases {
            let e = err(&text);
            match &e {
                GtmError::InvalidInput {
                    field: f, value: v, ..
                } => {
                    assert_eq!(f, field, "{e}");
                    assert!(v.contains(value), "{e}");
                }
                other => panic!("{field}: expected InvalidInput, got {other:?}"),
            }
        }
        // A gap beyond the Verlet skin is refused when the simulation is built.
        let rule = PB_RULE.replace("Absolute(gap_m: 1.0e-6)", "Absolute(gap_m: 1.0e-3)");
        let s = parse_scene(&bonded(csv, &[rule]), "b.ron").unwrap();
        let m = build_simulation(&s, t.path()).unwrap_err().to_string();
        assert!(
            m.contains("bonds[0].installation_gap") && m.contains("skin"),
            "{m}"
        );
        // A material column naming no material names the file and line.
        std::fs::write(
            t.path().join("bad.csv"),
            "x,y,z,r,material\n0,0,0,1e-4,0\n1e-3,0,0,1e-4,2\n",
        )
        .unwrap();
        let s = parse_scene(&bonded("Csv(path: \"bad.csv\")", &[]), "b.ron").unwrap();
        let m = build_simulation(&s, t.path()).unwrap_err().to_string();
        assert!(m.contains("bad.csv:3:") && m.contains("material"), "{m}");
    }

    #[test]
    fn a_moving_platen_without_a_stress_area_is_an_error() {
        let t = TempDir::new("scene_moving");
        row_csv(t.path());
        let platen = |area: &str| {
            format!(
                r#"Scene(name: "p", seed: 1,
    materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3),
                (name: "n", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3)],
    particles: Csv(path: "row.csv"),
    walls: [(name: "top", shape: Plane(point_m: (0, 0, 0.00225), inward_normal: (0, 0, -1)),
         effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.0,
         motion: Velocity(velocity_m_s: (0, 0, -0.01)){area})],
    run: (steps: 10),
)"#
            )
        };
        let s = parse_scene(&platen(""), "p.ron").unwrap();
        let m = build_simulation(&s, t.path()).unwrap_err().to_string();
        assert!(
            m.contains("walls[0].stress_area_m2") && m.contains("top"),
            "{m}"
        );
        let s = parse_scene(&platen(", stress_area_m2: 1e-6"), "p.ron").unwrap();
        assert!(build_simulation(&s, t.path()).is_ok());
    }

    #[test]
    fn the_example_bonded_scene_parses_and_installs_its_bonds() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/scenes/bonded_cylinder.ron");
        let s = load_scene(&path).unwrap();
        assert_eq!(s.bonds.len(), 1);
        let sim = build_simulation(&s, path.parent().unwrap()).unwrap();
        assert_eq!(sim.particles.len(), 1865);
        assert_eq!(sim.parallel_bonds().len(), 0);
        // Every contact of the packing within 0.5 % of the smaller radius.
        assert!(
            sim.flat_joints().len() > 5000,
            "{}",
            sim.flat_joints().len()
        );
        assert!(sim
            .walls
            .iter()
            .all(|w| w.area == WallArea::Fixed(1.9634954e-5)));
    }

    #[test]
    fn garbage_never_panics() {
        let good = scene_text(GEN, "", "");
        // Every prefix of a valid scene, and a few byte substitutions: errors, never a panic.
        for n in (0..good.len()).step_by(7) {
            if good.is_char_boundary(n) {
                let _ = parse_scene(&good[..n], "s");
            }
        }
        for (a, b) in [("(", "["), (":", "="), ("0.3", "\"x\""), ("2650.0", "-inf")] {
            let _ = parse_scene(&good.replacen(a, b, 1), "s");
        }
    }
}
