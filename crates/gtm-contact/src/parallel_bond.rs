//! The linear parallel-bond model (PFC `linearpbond`, LPBM; docs/physics.md §2).
//!
//! A point linear contact (docs/physics.md §1, [`Linear`]) acts in parallel with a finite-size elastic
//! bond of radius `R̄` that carries force and moment (Potyondy & Cundall 2004).
//!
//! # Geometry
//! `R̄ = λ̄ min(R1, R2)` (ball–ball) or `λ̄ R_ball` (ball–wall), resolved once when the bond is
//! installed (gtm has no user-area option and does not recompute `R̄` from changing radii).
//! `Ā = π R̄²`, `Ī = π R̄⁴/4`, `J̄ = 2 Ī = π R̄⁴/2`.
//!
//! # Deformability
//! `k̄n = Ē*/L`, `k̄s = k̄n/κ̄*`, with `L = R1 + R2` (ball–ball) or `L = R_ball` (ball–wall).
//! `k̄n`, `k̄s` are stiffnesses per unit area \[Pa/m\]; there is no area factor.
//!
//! # Force-displacement law per step (order as in PFC)
//! 1. Linear part and dashpots, exactly the [`Linear`] law.
//! 2. If bonded, incremental update in the local frame, `F̄n` compression-positive:
//!    `F̄n ← F̄n − k̄n Ā Δδn`, `F̄s ← F̄s − k̄s Ā Δu_s`, `M̄t ← M̄t − k̄s J̄ Δθ_t`,
//!    `M̄b ← M̄b − k̄n Ī Δθ_b`.
//! 3. Peak stresses at the bond periphery (tension-positive):
//!    `σ̄ = −F̄n/Ā + β̄ |M̄b| R̄/Ī`, `τ̄ = |F̄s|/Ā + β̄ |M̄t| R̄/J̄`.
//! 4. Tension first: `σ̄ > σ̄c` breaks the bond in tension.
//! 5. Otherwise shear: `σ̄a = min(−F̄n/Ā, σ̄c)`, `τ̄c = c̄ − σ̄a tan φ̄`; `τ̄ > τ̄c` breaks it in shear.
//! 6. On a break the bond force and moment are zeroed, one [`BreakEvent`] is pushed (element 0,
//!    offset zero, size `R̄`, `σ̄`, `τ̄`, the strength exceeded and the bond strain energy just
//!    before the break), and the contact continues as a plain linear contact.
//! 7. Force on piece 2 = linear + dashpot + `F̄n n + F̄s`; couple on piece 2 = `M̄t n + M̄b`.
//!    A compression-positive `F̄n` pushes piece 2 along `+n`.
//!
//! Bond strain energy: `F̄n²/(2 k̄n Ā) + |F̄s|²/(2 k̄s Ā) + M̄t²/(2 k̄s J̄) + |M̄b|²/(2 k̄n Ī)`.
//!
//! Timestep stiffness: translational `(kn + k̄n Ā, ks + k̄s Ā)`, rotational `(k̄s J̄, k̄n Ī)` while
//! bonded; the linear part alone after a break.
//!
//! A bonded contact is always active whatever its gap; its linear part still acts only while
//! `g_c ≤ 0`. There is no compressive failure of the bond.

use crate::linear::{Linear, LinearParams, LinearState};
use gtm_core::contact::{
    BreakEvent, BreakMode, ContactGeometry, ContactLaw, LawOutput, RelativeMotion,
    TimestepStiffness,
};
use gtm_core::error::{require_non_negative, require_positive, require_range, Result};
use gtm_core::{GtmError, Real, Vec2};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// State of a bond (LPBM) or of a flat-joint element, with PFC's `pb_state` codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum BondState {
    /// 0: never bonded (a plain frictional contact, or an unbonded FJ element).
    #[default]
    NeverBonded,
    /// 1: was bonded, broke in tension.
    BrokenTension,
    /// 2: was bonded, broke in shear.
    BrokenShear,
    /// 3: bonded.
    Bonded,
}

impl BondState {
    /// PFC's numeric code (`pb_state`): 0 never bonded, 1 tension, 2 shear, 3 bonded.
    pub const fn code(self) -> u8 {
        match self {
            BondState::NeverBonded => 0,
            BondState::BrokenTension => 1,
            BondState::BrokenShear => 2,
            BondState::Bonded => 3,
        }
    }

    /// Whether the bond is intact.
    #[inline]
    pub const fn is_bonded(self) -> bool {
        matches!(self, BondState::Bonded)
    }

    /// The state after a break in `mode`.
    #[inline]
    pub const fn broken(mode: BreakMode) -> Self {
        match mode {
            BreakMode::Tension => BondState::BrokenTension,
            BreakMode::Shear => BondState::BrokenShear,
        }
    }
}

/// Strength of a bond or of a bonded flat-joint element (SI units, tension-positive stresses).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct BondStrength {
    /// Tensile strength σc \[Pa\].
    pub tensile: Real,
    /// Cohesion c \[Pa\].
    pub cohesion: Real,
    /// tan φ of the friction angle φ \[-\].
    pub tan_friction_angle: Real,
}

impl BondStrength {
    /// Strength from `σc ≥ 0`, `c ≥ 0` and the friction angle `φ ∈ [0, π/2)` in **radians**.
    /// The error names the field (`strength.tensile`, `strength.cohesion`,
    /// `strength.friction_angle`).
    pub fn new(tensile: Real, cohesion: Real, friction_angle: Real) -> Result<Self> {
        require_non_negative("strength.tensile", tensile)?;
        require_non_negative("strength.cohesion", cohesion)?;
        if !(friction_angle.is_finite() && (0.0..FRAC_PI_2).contains(&friction_angle)) {
            return Err(GtmError::invalid(
                "strength.friction_angle",
                friction_angle,
                "must lie in [0, π/2) radians",
            ));
        }
        Ok(BondStrength {
            tensile,
            cohesion,
            tan_friction_angle: friction_angle.tan(),
        })
    }

    /// The friction angle φ \[rad\].
    pub fn friction_angle(&self) -> Real {
        self.tan_friction_angle.atan()
    }

    /// Mohr–Coulomb shear strength `c − σ tan φ` at the (tension-positive) normal stress `σ`.
    #[inline]
    pub fn shear_strength(&self, sigma: Real) -> Real {
        self.cohesion - sigma * self.tan_friction_angle
    }

    fn validate(&self) -> Result<()> {
        require_non_negative("strength.tensile", self.tensile)?;
        require_non_negative("strength.cohesion", self.cohesion)?;
        require_non_negative("strength.tan_friction_angle", self.tan_friction_angle)
    }
}

/// Parameters of a parallel-bonded contact, resolved when the bond is installed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParallelBondParams {
    /// The linear part (docs/physics.md §1).
    pub linear: LinearParams,
    /// Bond radius R̄ \[m\].
    pub radius: Real,
    /// Bond normal stiffness per unit area k̄n \[Pa/m\].
    pub kn: Real,
    /// Bond shear stiffness per unit area k̄s \[Pa/m\].
    pub ks: Real,
    /// Moment-contribution factor β̄ ∈ \[0, 1\].
    pub moment_factor: Real,
    /// Tensile strength σ̄c, cohesion c̄ and friction angle φ̄.
    pub strength: BondStrength,
}

/// What a parallel bond is made of, whatever the contact: the named inputs of
/// [`ParallelBondParams::ball_ball`] and [`ParallelBondParams::ball_wall`] (one value per contact
/// class; the radii and the linear part come per contact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParallelBondProperties {
    /// Bond effective modulus Ē* \[Pa\]: `k̄n = Ē*/L` (`L = R1 + R2`, or `R_ball`).
    pub modulus_pa: Real,
    /// Bond normal-to-shear stiffness ratio κ̄* = k̄n/k̄s \[-\].
    pub stiffness_ratio: Real,
    /// Radius multiplier λ̄: bond radius `λ̄ min(R1, R2)` (or `λ̄ R_ball`) \[-\].
    pub radius_multiplier: Real,
    /// Moment-contribution factor β̄ ∈ \[0, 1\].
    pub moment_factor: Real,
    /// Tensile strength σ̄c, cohesion c̄ and friction angle φ̄.
    pub strength: BondStrength,
}

impl ParallelBondParams {
    /// Parameters from the bond radius `R̄` and the bond stiffnesses `k̄n`, `k̄s` \[Pa/m\].
    ///
    /// Errors (naming the field) unless `R̄ > 0`, `k̄n > 0`, `k̄s > 0`, `0 ≤ β̄ ≤ 1`.
    pub fn new(
        linear: LinearParams,
        radius: Real,
        kn: Real,
        ks: Real,
        moment_factor: Real,
        strength: BondStrength,
    ) -> Result<Self> {
        let p = ParallelBondParams {
            linear,
            radius,
            kn,
            ks,
            moment_factor,
            strength,
        };
        p.validate()?;
        Ok(p)
    }

    /// Deformability method for a ball–ball contact of radii `r1`, `r2` whose linear part is
    /// `linear`, with the bond properties `props`: `R̄ = λ̄ min(R1, R2)`, `k̄n = Ē*/(R1 + R2)`,
    /// `k̄s = k̄n/κ̄*`.
    pub fn ball_ball(
        linear: LinearParams,
        props: &ParallelBondProperties,
        r1: Real,
        r2: Real,
    ) -> Result<Self> {
        require_positive("parallel_bond.r1", r1)?;
        require_positive("parallel_bond.r2", r2)?;
        Self::deformability(linear, props, r1 + r2, props.radius_multiplier * r1.min(r2))
    }

    /// Deformability method for a ball–wall contact of ball radius `r_ball` whose linear part is
    /// `linear`, with the bond properties `props`: `R̄ = λ̄ R_ball`, `k̄n = Ē*/R_ball`,
    /// `k̄s = k̄n/κ̄*`.
    pub fn ball_wall(
        linear: LinearParams,
        props: &ParallelBondProperties,
        r_ball: Real,
    ) -> Result<Self> {
        require_positive("parallel_bond.r_ball", r_ball)?;
        Self::deformability(linear, props, r_ball, props.radius_multiplier * r_ball)
    }

    /// `k̄n = Ē*/L`, `k̄s = k̄n/κ̄*` for the length `L`, with the bond radius `radius`.
    fn deformability(
        linear: LinearParams,
        props: &ParallelBondProperties,
        length: Real,
        radius: Real,
    ) -> Result<Self> {
        require_positive("parallel_bond.bond_modulus", props.modulus_pa)?;
        require_positive("parallel_bond.bond_kratio", props.stiffness_ratio)?;
        require_positive("parallel_bond.radius_multiplier", props.radius_multiplier)?;
        let kn = props.modulus_pa / length;
        Self::new(
            linear,
            radius,
            kn,
            kn / props.stiffness_ratio,
            props.moment_factor,
            props.strength,
        )
    }

    /// Check every field; the error names it (`parallel_bond.radius`, ...).
    pub fn validate(&self) -> Result<()> {
        require_positive("parallel_bond.radius", self.radius)?;
        require_positive("parallel_bond.kn", self.kn)?;
        require_positive("parallel_bond.ks", self.ks)?;
        require_range("parallel_bond.moment_factor", self.moment_factor, 0.0, 1.0)?;
        self.strength.validate()
    }

    /// Bond cross-section area `Ā = π R̄²` \[m²\].
    #[inline]
    pub fn area(&self) -> Real {
        PI * self.radius * self.radius
    }

    /// Bond second moment of area `Ī = π R̄⁴/4` \[m⁴\].
    #[inline]
    pub fn inertia(&self) -> Real {
        0.25 * PI * self.radius.powi(4)
    }

    /// Bond polar moment of area `J̄ = π R̄⁴/2` \[m⁴\].
    #[inline]
    pub fn polar_inertia(&self) -> Real {
        0.5 * PI * self.radius.powi(4)
    }

    /// The read-only `pb_emod` for a ball–ball contact: `Ē* = k̄n (R1 + R2)`.
    pub fn bond_modulus(&self, r1: Real, r2: Real) -> Real {
        self.kn * (r1 + r2)
    }
}

/// State of a parallel-bonded contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ParallelBondState {
    /// The linear part.
    pub linear: LinearState,
    /// Bond normal force F̄n, compression-positive \[N\].
    pub normal_force: Real,
    /// Bond shear force F̄s on piece 2, `(s, t)` components \[N\].
    pub shear_force: Vec2,
    /// Bond twisting moment M̄t on piece 2, about `n` \[N m\].
    pub twist_moment: Real,
    /// Bond bending moment M̄b on piece 2, `(s, t)` components \[N m\].
    pub bend_moment: Vec2,
    /// Bond state.
    pub bond: BondState,
}

impl ParallelBondState {
    /// Install a stress-free bond on a contact whose linear part is `linear` (bonding does not
    /// touch the existing linear force).
    pub fn bonded(linear: LinearState) -> Self {
        ParallelBondState {
            linear,
            bond: BondState::Bonded,
            ..Default::default()
        }
    }

    /// Peak stresses `(σ̄, τ̄)` at the bond periphery (tension-positive `σ̄`):
    /// `σ̄ = −F̄n/Ā + β̄ |M̄b| R̄/Ī`, `τ̄ = |F̄s|/Ā + β̄ |M̄t| R̄/J̄`.
    #[inline]
    pub fn stresses(&self, p: &ParallelBondParams) -> (Real, Real) {
        let a = p.area();
        let sigma = -self.normal_force / a
            + p.moment_factor * self.bend_moment.length() * p.radius / p.inertia();
        let tau = self.shear_force.length() / a
            + p.moment_factor * self.twist_moment.abs() * p.radius / p.polar_inertia();
        (sigma, tau)
    }

    /// Current shear strength `τ̄c = c̄ − min(−F̄n/Ā, σ̄c) tan φ̄` (`pb_shear`).
    #[inline]
    pub fn shear_strength(&self, p: &ParallelBondParams) -> Real {
        let sigma_a = (-self.normal_force / p.area()).min(p.strength.tensile);
        p.strength.shear_strength(sigma_a)
    }

    /// Bond strain energy
    /// `F̄n²/(2 k̄n Ā) + |F̄s|²/(2 k̄s Ā) + M̄t²/(2 k̄s J̄) + |M̄b|²/(2 k̄n Ī)` \[J\].
    #[inline]
    pub fn bond_energy(&self, p: &ParallelBondParams) -> Real {
        let (a, i, j) = (p.area(), p.inertia(), p.polar_inertia());
        self.normal_force * self.normal_force / (2.0 * p.kn * a)
            + self.shear_force.length_squared() / (2.0 * p.ks * a)
            + self.twist_moment * self.twist_moment / (2.0 * p.ks * j)
            + self.bend_moment.length_squared() / (2.0 * p.kn * i)
    }

    /// `F̄·Δx = F̄n Δδn + F̄s·Δu_s + M̄t Δθ_t + M̄b·Δθ_b` \[J\]: the bond's force and couple on
    /// piece 2 times the step's relative motion of piece 2 (the work the bond would deliver to
    /// the pieces over a step at this force).
    #[inline]
    pub fn bond_work(&self, k: &RelativeMotion) -> Real {
        self.normal_force * k.dn
            + self.shear_force.dot(k.ds)
            + self.twist_moment * k.dtwist
            + self.bend_moment.dot(k.dbend)
    }
}

/// The linear parallel-bond law.
#[derive(Debug, Clone, Copy)]
pub struct ParallelBond;

/// The kernel behind [`ContactLaw`] (its one public name).
impl ParallelBond {
    /// The force-displacement update of docs/physics.md §2, steps 1–7 (see the module docs).
    #[inline]
    fn update(
        p: &ParallelBondParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        dt: Real,
        s: &mut ParallelBondState,
        events: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        // Step 1: the linear part with its dashpots.
        let mut out = Linear::update(&p.linear, g, k, dt, &mut s.linear);
        if !s.bond.is_bonded() {
            return out;
        }
        // Step 2: incremental bond update (restoring).
        let (a, i, j) = (p.area(), p.inertia(), p.polar_inertia());
        s.normal_force -= p.kn * a * k.dn;
        s.shear_force -= k.ds * (p.ks * a);
        s.twist_moment -= p.ks * j * k.dtwist;
        s.bend_moment -= k.dbend * (p.kn * i);
        // Step 3: peak stresses.
        let (sigma, tau) = s.stresses(p);
        // Steps 4–5: tension first, then shear with the capped average normal stress.
        let failure = if sigma > p.strength.tensile {
            Some((BreakMode::Tension, p.strength.tensile))
        } else {
            let tau_c = s.shear_strength(p);
            (tau > tau_c).then_some((BreakMode::Shear, tau_c))
        };
        if let Some((mode, strength)) = failure {
            // Step 6: one event, then a plain linear contact.
            let energy = s.bond_energy(p);
            events.push(BreakEvent {
                mode,
                element: 0,
                offset: Vec2::ZERO,
                size: p.radius,
                sigma,
                tau,
                strength,
                energy,
            });
            // The bond's share of the step's energy balance: its trial energy and the half-step
            // work of the trial force it no longer delivers (docs/energy.md, "A break").
            out.break_work = energy + 0.5 * s.bond_work(k);
            s.normal_force = 0.0;
            s.shear_force = Vec2::ZERO;
            s.twist_moment = 0.0;
            s.bend_moment = Vec2::ZERO;
            s.bond = BondState::broken(mode);
            return out;
        }
        // Step 7: linear + dashpot + bond; the bond couple.
        let f = &g.frame;
        out.force += f.to_global(s.normal_force, s.shear_force);
        out.moment += f.to_global(s.twist_moment, s.bend_moment);
        out.active = true;
        out
    }

    /// Time-step stiffness: the linear part plus `(k̄n Ā, k̄s Ā)` and `(k̄s J̄, k̄n Ī)` while bonded.
    #[inline]
    fn timestep_stiffness(p: &ParallelBondParams, s: &ParallelBondState) -> TimestepStiffness {
        let mut ts = Linear::timestep_stiffness(&p.linear);
        if s.bond.is_bonded() {
            ts.kn += p.kn * p.area();
            ts.ks += p.ks * p.area();
            ts.k_twist += p.ks * p.polar_inertia();
            ts.k_bend += p.kn * p.inertia();
        }
        ts
    }
}

impl ContactLaw for ParallelBond {
    const NAME: &'static str = "parallel_bond";
    type Params = ParallelBondParams;
    type State = ParallelBondState;

    #[inline]
    fn force(
        p: &ParallelBondParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        dt: Real,
        s: &mut ParallelBondState,
        events: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        ParallelBond::update(p, g, k, dt, s, events)
    }

    fn stiffness(p: &ParallelBondParams, s: &ParallelBondState) -> TimestepStiffness {
        ParallelBond::timestep_stiffness(p, s)
    }

    /// Linear springs plus bond energy.
    fn strain_energy(p: &ParallelBondParams, s: &ParallelBondState) -> Real {
        let bond = if s.bond.is_bonded() {
            s.bond_energy(p)
        } else {
            0.0
        };
        Linear::energy(&p.linear, &s.linear) + bond
    }

    fn is_bonded(_p: &ParallelBondParams, s: &ParallelBondState) -> bool {
        s.bond.is_bonded()
    }
}

impl crate::bonded::BondedLaw for ParallelBond {
    fn validate(p: &ParallelBondParams) -> Result<()> {
        p.validate()
    }

    /// A stress-free bond beside the existing linear part ([`ParallelBondState::bonded`]).
    fn install(_p: &ParallelBondParams, linear: LinearState, _gap: Real) -> ParallelBondState {
        ParallelBondState::bonded(linear)
    }

    /// `σ̄c` and `c̄`.
    fn strengths_mut(p: &mut ParallelBondParams) -> crate::bonded::ScatteredStrengths<'_> {
        crate::bonded::ScatteredStrengths {
            tensile: &mut p.strength.tensile,
            shear: &mut p.strength.cohesion,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use gtm_core::contact::ContactFrame;
    use gtm_core::Vec3;

    const R1: Real = 1e-3;
    const R2: Real = 1.5e-3;

    fn rel(a: Real, b: Real) -> Real {
        (a - b).abs() / b.abs().max(Real::MIN_POSITIVE)
    }

    fn assert_rel(a: Real, b: Real, tol: Real, what: &str) {
        assert!(
            rel(a, b) <= tol,
            "{what}: got {a:e}, expected {b:e} (rel {:e})",
            rel(a, b)
        );
    }

    fn assert_vec_rel(a: Vec3, b: Vec3, tol: Real, what: &str) {
        let e = (a - b).length() / b.length().max(Real::MIN_POSITIVE);
        assert!(e <= tol, "{what}: got {a:?}, expected {b:?} (rel {e:e})");
    }

    /// An oblique frame so that global components mix all local ones.
    pub(crate) fn frame() -> ContactFrame {
        let mut f = ContactFrame::from_normal(Vec3::new(0.3, -0.5, 0.8).normalize());
        f.update(f.n, 0.7);
        f
    }

    pub(crate) fn geom(gap: Real) -> ContactGeometry {
        ContactGeometry {
            gap,
            point: Vec3::ZERO,
            frame: frame(),
        }
    }

    fn linear() -> LinearParams {
        LinearParams::new(2e6, 1e6, 0.5, 0.0, 0.0, 1e-5)
    }

    fn strong() -> BondStrength {
        BondStrength::new(1e12, 1e12, 0.5).unwrap()
    }

    fn params(beta: Real, strength: BondStrength) -> ParallelBondParams {
        ParallelBondParams::ball_ball(
            linear(),
            &ParallelBondProperties {
                modulus_pa: 40e9,
                stiffness_ratio: 2.5,
                radius_multiplier: 1.0,
                moment_factor: beta,
                strength,
            },
            R1,
            R2,
        )
        .unwrap()
    }

    fn step(
        p: &ParallelBondParams,
        s: &mut ParallelBondState,
        gap: Real,
        k: RelativeMotion,
        ev: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        ParallelBond::update(p, &geom(gap), &k, 1e-7, s, ev)
    }

    /// A bond pulled open while sheared, twisted and bent in large steps (its linear part
    /// apart) breaks; at every step the contact's energy identity under leapfrog,
    /// `U^{n−1} − U^n − ½ (F^{n−1} + F^n)·Δx^n = break_work`, holds to rounding, while the
    /// old booking (the bond energy `BreakEvent::energy` alone) misses the half-step work.
    #[test]
    fn a_break_books_the_exact_energy_drop() {
        let p = params(0.5, BondStrength::new(20e6, 40e6, 0.5).unwrap());
        let mut s = ParallelBondState::bonded(LinearState::default());
        let f = frame();
        let work = |o: &LawOutput, k: &RelativeMotion| {
            o.force.dot(f.to_global(k.dn, k.ds)) + o.moment.dot(f.to_global(k.dtwist, k.dbend))
        };
        let k = RelativeMotion {
            dn: 2e6 / p.kn,
            ds: Vec2::new(0.5, -0.2) * (2e6 / p.ks),
            dtwist: 1e6 * p.radius / (p.ks * p.polar_inertia()) * p.area(),
            dbend: Vec2::new(0.1, 0.3) * (1e6 * p.radius / (p.kn * p.inertia()) * p.area()),
        };
        let mut ev = Vec::new();
        let (mut u_prev, mut out_prev) = (0.0, LawOutput::default());
        let mut n = 0;
        while s.bond.is_bonded() {
            let out = step(&p, &mut s, 1e-6, k, &mut ev);
            let u = ParallelBond::strain_energy(&p, &s);
            let dissipated = u_prev - u - 0.5 * (work(&out_prev, &k) + work(&out, &k));
            assert!(
                (dissipated - out.break_work).abs() <= 1e-10 * u_prev.max(u),
                "step {n}: dissipated {dissipated:e}, booked {:e}",
                out.break_work
            );
            (u_prev, out_prev) = (u, out);
            n += 1;
            assert!(n < 100, "the bond must break");
        }
        assert_eq!(ev.len(), 1);
        let e = ev[0].energy;
        let half_step = out_prev.break_work - e;
        assert!(
            half_step.abs() > 0.05 * e,
            "half-step work {half_step:e} of {e:e}"
        );
    }

    #[test]
    fn deformability_and_geometry() {
        let p = ParallelBondParams::ball_ball(
            linear(),
            &ParallelBondProperties {
                modulus_pa: 40e9,
                stiffness_ratio: 2.5,
                radius_multiplier: 0.8,
                moment_factor: 0.3,
                strength: strong(),
            },
            R1,
            R2,
        )
        .unwrap();
        assert_rel(p.radius, 0.8 * R1, 1e-15, "R̄");
        assert_rel(p.kn, 40e9 / (R1 + R2), 1e-15, "k̄n");
        assert_rel(p.ks, p.kn / 2.5, 1e-15, "k̄s");
        assert_rel(p.area(), PI * (0.8 * R1).powi(2), 1e-15, "Ā");
        assert_rel(
            p.inertia(),
            p.area() * p.radius * p.radius / 4.0,
            1e-14,
            "Ī",
        );
        assert_rel(p.polar_inertia(), 2.0 * p.inertia(), 1e-15, "J̄");
        assert_rel(p.bond_modulus(R1, R2), 40e9, 1e-15, "Ē");
        let w = ParallelBondParams::ball_wall(
            linear(),
            &ParallelBondProperties {
                modulus_pa: 40e9,
                stiffness_ratio: 2.5,
                radius_multiplier: 1.0,
                moment_factor: 0.3,
                strength: strong(),
            },
            R2,
        )
        .unwrap();
        assert_rel(w.kn, 40e9 / R2, 1e-15, "k̄n wall");
        assert_rel(w.radius, R2, 1e-15, "R̄ wall");
    }

    #[test]
    fn invalid_inputs_name_the_field() {
        let msg = |r: Result<ParallelBondParams>| r.unwrap_err().to_string();
        let m = msg(ParallelBondParams::ball_ball(
            linear(),
            &ParallelBondProperties {
                modulus_pa: -1.0,
                stiffness_ratio: 2.5,
                radius_multiplier: 1.0,
                moment_factor: 0.0,
                strength: strong(),
            },
            R1,
            R2,
        ));
        assert!(m.contains("parallel_bond.bond_modulus"), "{m}");
        let m = msg(ParallelBondParams::ball_ball(
            linear(),
            &ParallelBondProperties {
                modulus_pa: 1.0,
                stiffness_ratio: 2.5,
                radius_multiplier: 1.0,
                moment_factor: 1.5,
                strength: strong(),
            },
            R1,
            R2,
        ));
        assert!(m.contains("parallel_bond.moment_factor"), "{m}");
        let m = msg(ParallelBondParams::new(
            linear(),
            0.0,
            1.0,
            1.0,
            0.0,
            strong(),
        ));
        assert!(m.contains("parallel_bond.radius"), "{m}");
        let m = BondStrength::new(1.0, 1.0, 1.6).unwrap_err().to_string();
        assert!(m.contains("strength.friction_angle"), "{m}");
        let m = BondStrength::new(-1.0, 1.0, 0.1).unwrap_err().to_string();
        assert!(m.contains("strength.tensile"), "{m}");
    }

    /// Each action alone, through many increments, against the closed form to 1e-10 relative.
    /// The pieces are apart (g_c > 0) so that the linear part carries nothing.
    #[test]
    fn each_action_alone_matches_the_closed_form() {
        let p = params(1.0, strong());
        let (a, i, j) = (p.area(), p.inertia(), p.polar_inertia());
        let f = frame();
        let n_steps = 100;
        let run = |k: RelativeMotion| {
            let mut s = ParallelBondState::bonded(LinearState::default());
            let mut ev = Vec::new();
            let mut out = LawOutput::default();
            for _ in 0..n_steps {
                out = step(&p, &mut s, 1e-6, k, &mut ev);
            }
            assert!(ev.is_empty());
            assert!(s.bond.is_bonded());
            (out, s)
        };
        let total = n_steps as Real;
        // Axial tension: opening δ pulls piece 2 back along −n with k̄n Ā δ.
        let d = 1e-9;
        let (out, _) = run(RelativeMotion {
            dn: d,
            ..Default::default()
        });
        assert_vec_rel(out.force, -f.n * (p.kn * a * d * total), 1e-10, "tension");
        assert_eq!(out.moment, Vec3::ZERO);
        // Axial compression (pieces still apart, bond only).
        let (out, s) = run(RelativeMotion {
            dn: -d,
            ..Default::default()
        });
        assert_vec_rel(
            out.force,
            f.n * (p.kn * a * d * total),
            1e-10,
            "compression",
        );
        assert_rel(
            s.normal_force,
            p.kn * a * d * total,
            1e-10,
            "F̄n compression-positive",
        );
        // Shear: restoring k̄s Ā u.
        let u = Vec2::new(3e-10, -7e-10);
        let (out, _) = run(RelativeMotion {
            ds: u,
            ..Default::default()
        });
        assert_vec_rel(
            out.force,
            -f.from_plane(u) * (p.ks * a * total),
            1e-10,
            "shear",
        );
        assert_eq!(out.moment, Vec3::ZERO);
        // Twist: M = −k̄s J̄ θ n.
        let th = 1e-7;
        let (out, _) = run(RelativeMotion {
            dtwist: th,
            ..Default::default()
        });
        assert_vec_rel(out.moment, -f.n * (p.ks * j * th * total), 1e-10, "twist");
        assert_eq!(out.force, Vec3::ZERO);
        // Bending: M = −k̄n Ī θ_b.
        let tb = Vec2::new(-2e-7, 5e-8);
        let (out, _) = run(RelativeMotion {
            dbend: tb,
            ..Default::default()
        });
        assert_vec_rel(
            out.moment,
            -f.from_plane(tb) * (p.kn * i * total),
            1e-10,
            "bend",
        );
        assert_eq!(out.force, Vec3::ZERO);
    }

    #[test]
    fn linear_part_acts_in_parallel_and_only_in_overlap() {
        let p = params(1.0, strong());
        let mut s = ParallelBondState::bonded(LinearState {
            active: true,
            ..Default::default()
        });
        let mut ev = Vec::new();
        let d = 1e-9;
        let out = step(
            &p,
            &mut s,
            -2e-7,
            RelativeMotion {
                dn: -d,
                ..Default::default()
            },
            &mut ev,
        );
        let expected = p.linear.kn * 2e-7 + p.kn * p.area() * d;
        assert_vec_rel(out.force, frame().n * expected, 1e-12, "linear + bond");
        // Apart: bond only, contact still active.
        let out = step(&p, &mut s, 1e-7, RelativeMotion::default(), &mut ev);
        assert!(out.active);
        assert_vec_rel(
            out.force,
            frame().n * (p.kn * p.area() * d),
            1e-12,
            "bond only",
        );
    }

    #[test]
    fn strain_energy_formula_and_stiffness() {
        let p = params(1.0, strong());
        let s = ParallelBondState {
            normal_force: 3.0,
            shear_force: Vec2::new(1.0, -2.0),
            twist_moment: 1e-3,
            bend_moment: Vec2::new(2e-3, 1e-3),
            ..ParallelBondState::bonded(LinearState::default())
        };
        let (a, i, j) = (p.area(), p.inertia(), p.polar_inertia());
        let e = 9.0 / (2.0 * p.kn * a)
            + 5.0 / (2.0 * p.ks * a)
            + 1e-6 / (2.0 * p.ks * j)
            + 5e-6 / (2.0 * p.kn * i);
        assert_rel(ParallelBond::strain_energy(&p, &s), e, 1e-14, "energy");
        // Work of a linear ramp equals the stored energy (½ k x²).
        let mut s2 = ParallelBondState::bonded(LinearState::default());
        let mut ev = Vec::new();
        let k = RelativeMotion {
            dn: 1e-10,
            ds: Vec2::new(2e-10, 1e-10),
            dtwist: 3e-8,
            dbend: Vec2::new(1e-8, -4e-8),
        };
        for _ in 0..10 {
            step(&p, &mut s2, 1e-6, k, &mut ev);
        }
        // Totals after 10 steps: δn = 1e-9, |u|² = 5e-18, θt = 3e-7, |θb|² = 1.7e-13.
        let w = 0.5 * (p.kn * a * 1e-18 + p.ks * a * 5e-18 + p.ks * j * 9e-14 + p.kn * i * 1.7e-13);
        assert_rel(
            ParallelBond::strain_energy(&p, &s2),
            w,
            1e-12,
            "ramp energy",
        );
        let ts = ParallelBond::stiffness(&p, &s2);
        assert_rel(ts.kn, p.linear.kn + p.kn * a, 1e-15, "kn");
        assert_rel(ts.ks, p.linear.ks + p.ks * a, 1e-15, "ks");
        assert_rel(ts.k_twist, p.ks * j, 1e-15, "k_twist");
        assert_rel(ts.k_bend, p.kn * i, 1e-15, "k_bend");
        let broken = ParallelBondState {
            bond: BondState::BrokenShear,
            ..s2
        };
        let ts = ParallelBond::stiffness(&p, &broken);
        assert_eq!((ts.kn, ts.k_twist, ts.k_bend), (p.linear.kn, 0.0, 0.0));
    }

    /// Slowly ramped tension breaks on the first increment with σ̄ > σ̄c.
    #[test]
    fn ramped_tension_breaks_at_the_tensile_strength() {
        let sc = 20e6;
        let p = params(0.0, BondStrength::new(sc, 1e12, 0.5).unwrap());
        let a = p.area();
        let d = 1e-12;
        let dsig = p.kn * d; // stress increment per step
        let mut s = ParallelBondState::bonded(LinearState::default());
        let mut ev = Vec::new();
        let k = RelativeMotion {
            dn: d,
            ..Default::default()
        };
        let mut steps = 0usize;
        let mut last_sigma = 0.0;
        while s.bond.is_bonded() {
            last_sigma = -s.normal_force / a;
            step(&p, &mut s, 1e-6, k, &mut ev);
            steps += 1;
            assert!(steps < 10_000_000, "never broke");
        }
        assert_eq!(ev.len(), 1);
        let e = ev[0];
        assert_eq!(e.mode, BreakMode::Tension);
        assert_eq!(s.bond, BondState::BrokenTension);
        assert_eq!(e.element, 0);
        assert_eq!(e.offset, Vec2::ZERO);
        assert_rel(e.size, p.radius, 1e-15, "size");
        assert_rel(e.strength, sc, 1e-15, "strength");
        assert!(
            e.sigma > sc && e.sigma <= sc + dsig * (1.0 + 1e-9),
            "σ {}",
            e.sigma
        );
        assert!(last_sigma <= sc);
        let fnb = -e.sigma * a;
        assert_rel(e.energy, fnb * fnb / (2.0 * p.kn * a), 1e-12, "energy");
        // Afterwards: plain linear, apart → nothing; no further events.
        let out = step(&p, &mut s, 1e-6, k, &mut ev);
        assert_eq!(out.force, Vec3::ZERO);
        assert!(!out.active);
        assert!(!ParallelBond::is_bonded(&p, &s));
        assert_eq!(ev.len(), 1);
        assert_eq!(ParallelBond::strain_energy(&p, &s), 0.0);
    }

    /// Shear under compression breaks at τ̄c = c̄ + σ0 tan φ̄.
    #[test]
    fn shear_under_compression_breaks_at_mohr_coulomb() {
        let (c, phi) = (10e6, 0.6);
        let p = params(0.0, BondStrength::new(5e6, c, phi).unwrap());
        let a = p.area();
        let mut s = ParallelBondState::bonded(LinearState::default());
        let mut ev = Vec::new();
        // Compress to σ0 = 8 MPa in one step (pieces kept apart for the linear part).
        let sigma0 = 8e6;
        step(
            &p,
            &mut s,
            1e-6,
            RelativeMotion {
                dn: -sigma0 / p.kn,
                ..Default::default()
            },
            &mut ev,
        );
        assert_rel(-s.normal_force / a, -sigma0, 1e-12, "σ̄a");
        let tau_c = c + sigma0 * phi.tan();
        assert_rel(s.shear_strength(&p), tau_c, 1e-12, "τ̄c");
        let du = 1e-12;
        let dtau = p.ks * du;
        let k = RelativeMotion {
            ds: Vec2::new(0.6, 0.8) * du,
            ..Default::default()
        };
        while s.bond.is_bonded() {
            step(&p, &mut s, 1e-6, k, &mut ev);
        }
        assert_eq!(ev.len(), 1);
        assert_eq!(ev[0].mode, BreakMode::Shear);
        assert_eq!(s.bond, BondState::BrokenShear);
        assert_rel(ev[0].strength, tau_c, 1e-12, "strength");
        assert!(ev[0].tau > tau_c && ev[0].tau <= tau_c + dtau * (1.0 + 1e-9));
        assert_rel(ev[0].sigma, -sigma0, 1e-12, "σ at break");
    }

    /// Under tension the average normal stress lowers the shear strength, capped at σ̄c.
    #[test]
    fn tension_lowers_shear_strength_with_cap() {
        let (sc, c, phi) = (5e6, 10e6, 0.6);
        let p = params(0.0, BondStrength::new(sc, c, phi).unwrap());
        let s = ParallelBondState {
            normal_force: -3e6 * p.area(),
            ..ParallelBondState::bonded(LinearState::default())
        };
        assert_rel(
            s.shear_strength(&p),
            c - 3e6 * phi.tan(),
            1e-12,
            "τ̄c tension",
        );
        let s = ParallelBondState {
            normal_force: -9e6 * p.area(),
            ..s
        };
        assert_rel(s.shear_strength(&p), c - sc * phi.tan(), 1e-12, "τ̄c capped");
    }

    /// β̄ = 0 ignores the moments in the strength check; β̄ = 1 includes them.
    #[test]
    fn moment_factor_switches_moment_terms() {
        let sc = 10e6;
        let strength = BondStrength::new(sc, 10e6, 0.0).unwrap();
        let bend_to = |beta: Real| {
            let p = params(beta, strength);
            // Bending rotation whose peak stress k̄n θ R̄ is 1.5 σ̄c.
            let th = 1.5 * sc / (p.kn * p.radius);
            let mut s = ParallelBondState::bonded(LinearState::default());
            let mut ev = Vec::new();
            step(
                &p,
                &mut s,
                1e-6,
                RelativeMotion {
                    dbend: Vec2::new(th, 0.0),
                    ..Default::default()
                },
                &mut ev,
            );
            (s, ev)
        };
        let (s, ev) = bend_to(0.0);
        assert!(
            ev.is_empty() && s.bond.is_bonded(),
            "β̄=0 must ignore bending"
        );
        let (s, ev) = bend_to(1.0);
        assert_eq!(ev.len(), 1);
        assert_eq!(ev[0].mode, BreakMode::Tension);
        assert_eq!(s.bond, BondState::BrokenTension);
        assert_rel(ev[0].sigma, 1.5 * sc, 1e-12, "σ̄ from bending");
        // Twist: peak shear k̄s θ R̄ = 1.5 c̄.
        let twist_to = |beta: Real| {
            let p = params(beta, strength);
            let th = 1.5 * 10e6 / (p.ks * p.radius);
            let mut s = ParallelBondState::bonded(LinearState::default());
            let mut ev = Vec::new();
            step(
                &p,
                &mut s,
                1e-6,
                RelativeMotion {
                    dtwist: th,
                    ..Default::default()
                },
                &mut ev,
            );
            (s, ev)
        };
        let (s, ev) = twist_to(0.0);
        assert!(ev.is_empty() && s.bond.is_bonded(), "β̄=0 must ignore twist");
        let (s, ev) = twist_to(1.0);
        assert_eq!(ev.len(), 1);
        assert_eq!(ev[0].mode, BreakMode::Shear);
        assert_eq!(s.bond, BondState::BrokenShear);
        assert_rel(ev[0].tau, 1.5 * 10e6, 1e-12, "τ̄ from twist");
    }

    /// When both strengths are exceeded in one step, the bond breaks in tension (checked first).
    #[test]
    fn tension_is_checked_before_shear() {
        let p = params(0.0, BondStrength::new(1e6, 1e6, 0.3).unwrap());
        let mut s = ParallelBondState::bonded(LinearState::default());
        let mut ev = Vec::new();
        let k = RelativeMotion {
            dn: 10.0 * 1e6 / p.kn,
            ds: Vec2::new(10.0 * 1e6 / p.ks, 0.0),
            ..Default::default()
        };
        step(&p, &mut s, 1e-6, k, &mut ev);
        assert_eq!(ev.len(), 1);
        assert_eq!(ev[0].mode, BreakMode::Tension);
        assert!(ev[0].tau > s.shear_strength(&p));
    }

    /// After a break the contact is a plain linear one: compression and friction, no tension, no
    /// moment.
    #[test]
    fn broken_bond_is_plain_linear() {
        let p = params(0.0, BondStrength::new(1e6, 1e6, 0.0).unwrap());
        let mut s = ParallelBondState::bonded(LinearState::default());
        let mut ev = Vec::new();
        step(
            &p,
            &mut s,
            1e-6,
            RelativeMotion {
                dn: 1e-6,
                ..Default::default()
            },
            &mut ev,
        );
        assert_eq!(ev.len(), 1);
        let lin_params = p.linear;
        let mut lin_state = s.linear;
        let k = RelativeMotion {
            dn: -1e-8,
            ds: Vec2::new(1e-8, 2e-8),
            dtwist: 1e-5,
            dbend: Vec2::new(1e-5, 0.0),
        };
        for gap in [-1e-7, -2e-7, 1e-7] {
            let out = step(&p, &mut s, gap, k, &mut ev);
            let lin = Linear::update(&lin_params, &geom(gap), &k, 1e-7, &mut lin_state);
            assert_eq!(out, lin);
            assert_eq!(out.moment, Vec3::ZERO);
        }
        assert_eq!(ev.len(), 1);
    }

    #[test]
    fn never_bonded_is_plain_linear() {
        let p = params(0.0, strong());
        let mut s = ParallelBondState::default();
        assert_eq!(s.bond.code(), 0);
        let mut ev = Vec::new();
        let out = step(
            &p,
            &mut s,
            1e-7,
            RelativeMotion {
                dn: 1e-6,
                ..Default::default()
            },
            &mut ev,
        );
        assert_eq!(out, LawOutput::default());
        assert!(ev.is_empty());
        assert_eq!(BondState::Bonded.code(), 3);
        assert_eq!(BondState::BrokenTension.code(), 1);
        assert_eq!(BondState::BrokenShear.code(), 2);
    }
}
