//! The material and run settings of the reference benchmark packings (the relaxed box packings
//! of [`crate::samples`]), shared by the benchmarks and the profiling examples so that they all
//! measure the same scene.

use gtm_core::material::Material;
use gtm_core::Real;

use crate::SimSettings;

/// The benchmark granite: density 2,650 kg/m³, effective modulus 58 GPa, stiffness ratio 1,
/// friction 0.6, no dashpots.
pub fn benchmark_granite() -> Material {
    Material {
        name: "granite".into(),
        density_kg_m3: 2650.0,
        effective_modulus_pa: 58e9,
        stiffness_ratio: 1.0,
        friction: 0.6,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    }
}

/// The benchmark run settings: local damping 0.7, a Verlet skin of 0.05 mm, the rest default.
pub fn benchmark_settings() -> SimSettings {
    const MM: Real = 1e-3;
    SimSettings {
        local_damping: 0.7,
        skin_m: Some(0.05 * MM),
        ..Default::default()
    }
}
