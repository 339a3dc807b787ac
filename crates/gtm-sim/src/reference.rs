//! The material and run settings of the reference benchmark packings (the relaxed box packings
//! of [`crate::reference_packings`]), shared by the benchmarks and the profiling examples so that they all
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

/// The reference box packing of `n` spheres: radii uniform in 0.35–0.58 mm in a
/// 25 × 25 × 50 mm box scaled by `(n / 36,500)^(1/3)` (the paper's specimen volume for 36,500
/// spheres), [`crate::reference_packings::relaxed_box_packing`] with seed 42 and 150 relaxation sweeps.
/// Centres and radii \[m\].
pub fn benchmark_box_packing(n: usize) -> (Vec<gtm_core::Vec3>, Vec<Real>) {
    const MM: Real = 1e-3;
    let scale = (n as Real / 36_500.0).cbrt();
    crate::reference_packings::relaxed_box_packing(
        n,
        gtm_core::Vec3::new(25.0, 25.0, 50.0) * MM * scale,
        0.35 * MM,
        0.58 * MM,
        42,
        150,
    )
}

/// Particles of density 2,650 kg/m³, material 0, at `pos` with radii `radius`, in Morton order
/// (cell 1.2 mm, [`gtm_geom::space_filling_order`]) when `morton`.
pub fn benchmark_particles(
    pos: &[gtm_core::Vec3],
    radius: &[Real],
    morton: bool,
) -> gtm_core::particles::ParticleStore {
    let mut p = gtm_core::particles::ParticleStore::new();
    for (x, r) in pos.iter().zip(radius) {
        p.push(*x, *r, 2650.0, 0)
            .expect("benchmark particles have positive radii");
    }
    if morton {
        const MM: Real = 1e-3;
        let perm = gtm_geom::space_filling_order(&p.pos, 1.2 * MM);
        p.permute(&perm);
    }
    p
}

/// The benchmark flat joint: `E* = 55 GPa`, `κ* = 1.6`, `λ = 1`, `μ = 0.6`, bonded,
/// `1 × circumferential_elements` elements, `strength`.
pub fn benchmark_flat_joint(
    strength: gtm_contact::BondStrength,
    circumferential_elements: u16,
) -> gtm_contact::FlatJointProperties {
    gtm_contact::FlatJointProperties {
        modulus_pa: 55e9,
        stiffness_ratio: 1.6,
        radius_multiplier: 1.0,
        friction: 0.6,
        strength,
        radial_elements: 1,
        circumferential_elements,
        microstructure: gtm_contact::Microstructure::Bonded,
    }
}

/// The benchmark parallel bond: `Ē* = 50 GPa`, `κ̄* = 2`, `λ̄ = 1`, `β̄ = 0`, `strength`.
pub fn benchmark_parallel_bond(
    strength: gtm_contact::BondStrength,
) -> gtm_contact::ParallelBondProperties {
    gtm_contact::ParallelBondProperties {
        modulus_pa: 50e9,
        stiffness_ratio: 2.0,
        radius_multiplier: 1.0,
        moment_factor: 0.0,
        strength,
    }
}
