//! `gtm`: the front door of the gtm workspace, a discrete element engine for crystalline rock
//! after the Grain Texture Model of Zhao et al. (2021).
//!
//! One dependency gives the whole library; [`prelude`] names what a model builder uses, and
//! every crate of the workspace is re-exported under its short name for the rest:
//!
//! | module | crate | what is in it |
//! |---|---|---|
//! | [`core`] | `gtm-core` | `Real`, `Vec3`, particles (SoA), materials, the error type |
//! | [`geom`] | `gtm-geom` | neighbour search, Morton order, wall shapes |
//! | [`contact`] | `gtm-contact` | the contact laws: linear, contact bond, parallel bond, flat joint |
//! | [`integrate`] | `gtm-integrate` | leapfrog, damping, critical time step, wall motion |
//! | [`sim`] | `gtm-sim` | the [`Simulation`](prelude::Simulation), bonding, walls, checkpoints |
//! | [`texture`] | `gtm-texture` | rock files, specimen genesis, the grain texture |
//! | [`lab`] | `gtm-lab` | the four tests as resumable protocols, the analysis, reports |
//! | [`io`] | `gtm-io` | scene RON, particle CSV, VTU/PVD, history CSV, JSON, atomic writes |
//! | [`jobs`] | `gtm-jobs` | run directories: the `gtm run` driver, lab jobs, specimen cache |
//!
//! The examples of this crate are the ones to copy (`cargo run --release --example NAME`):
//!
//! * `bond_packing_ucs`: read a packing from a particle CSV, bond every contact with a flat
//!   joint, run a uniaxial compression test and write its report, history and particles;
//! * `textured_triaxial`: build a small textured Lac du Bonnet granite specimen in code and run
//!   a triaxial test at 10 MPa into a run directory;
//! * `custom_bond_rule`: a bond rule of one's own (a type implementing
//!   [`BondRule`](prelude::BondRule)): linear contact bonds between small particles, flat joints
//!   elsewhere, with an error for contacts the rule cannot bond; then a direct tension test.
//!
//! Units are SI throughout; names in files carry their unit (`_pa`, `_m`, `_m_s`).

#![warn(missing_docs)]

pub use gtm_contact as contact;
pub use gtm_core as core;
pub use gtm_geom as geom;
pub use gtm_integrate as integrate;
pub use gtm_io as io;
pub use gtm_jobs as jobs;
pub use gtm_lab as lab;
pub use gtm_sim as sim;
pub use gtm_texture as texture;

pub use gtm_core::{GtmError, Result};

/// What a model builder uses: `use gtm::prelude::*;`.
pub mod prelude {
    pub use gtm_core::material::{ContactMaterial, Material};
    pub use gtm_core::particles::ParticleStore;
    pub use gtm_core::{GtmError, Real, Result, Vec3};

    pub use gtm_contact::{
        BondStrength, ContactBondParams, FlatJointParams, FlatJointProperties, LinearParams,
        Microstructure, ParallelBondParams, ParallelBondProperties,
    };

    pub use gtm_sim::{
        BondCandidate, BondChoice, BondCounts, BondLaw, BondRule, CrackRecord, SimSettings,
        Simulation, Wall, WallMotion, WallShape,
    };

    pub use gtm_texture::{generate, Rock, Specimen, SpecimenSpec, Vessel};

    pub use gtm_lab::{
        BrazilianRun, BrazilianSettings, Confinement, LabResult, LabTest, Protocol, ReportContext,
        ReportOptions, StressArea, TensionRun, TensionSettings, TestReport, TriaxialRun,
        TriaxialSettings, UniaxialRun, UniaxialSettings,
    };

    pub use gtm_io::{read_packing_csv, write_json_atomic, write_points_vtu, HistoryWriter};
}
