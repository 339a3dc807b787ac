//! The linear contact bond model (PFC `linearcbond`): the linear contact of docs/physics.md §1 glued
//! at its contact point by a bond of no size.
//!
//! # Springs
//! The springs are the contact's linear ones, `k_n`, `k_s` of [`LinearParams`] (from the
//! materials' effective modulus and stiffness ratio, `k_n = π min(R1,R2)² E*/(R1 + R2)`,
//! `k_s = k_n/κ*`, as every frictional contact has them). The bond carries no moment and no
//! twist: a relative rotation of the pieces gives no couple.
//!
//! # Force-displacement law while bonded
//! * Normal force, compression-positive and possibly tensile:
//!   `F_n = −k_n (g_c − g_r)`, with the reference gap `g_r = max(g_0, 0)` set from the gap `g_0`
//!   at installation (PFC's `rgap`), so that a bond installed across a small gap starts
//!   stress-free and one installed in overlap keeps its linear compression.
//! * Shear force, incremental without slip: `F_s ← F_s − k_s Δu_s`.
//! * Dashpots of the linear part, full (no tension cap, no slip): `F^d = −c_n (Δδn/Δt) n −
//!   c_s Δu_s/Δt`.
//! * Strengths are forces. Tension is checked first: the bond breaks in tension when
//!   `−F_n ≥ F_n,c`; otherwise in shear when `|F_s| ≥ F_s,c`.
//!
//! # After a break
//! The contact is the linear frictional contact ([`Linear`]): `F_n = max(0, −k_n g_c)`, Coulomb
//! slip `|F_s| ≤ μ F_n`, no tension. The break step itself is redone as that contact, from the
//! state at the start of the step. One [`BreakEvent`] is pushed (element 0, offset zero): its
//! `energy` is the trial spring energy `U_trial = F_n²/(2k_n) + |F_s|²/(2k_s)`, and, the bond
//! having no area, its stresses are the nominal ones over the crack disc of radius
//! `r_c` ([`ContactBondParams::crack_radius`]): `σ = −F_n/(π r_c²)`, `τ = |F_s|/(π r_c²)`,
//! `strength = F_c/(π r_c²)`.
//!
//! # Energy of a break (docs/energy.md, "A break")
//! `break_work = U_trial − U_after + ½ [(F_n,trial − F_n,after) Δδn + (F_s,trial − F_s,after)·Δu_s]`,
//! with `U_after`, `F_after` those of the frictional contact at the end of the break step; the
//! slip of the break step is part of it (its `slip_work` is 0).
//!
//! Strain energy (bonded or not): `F_n²/(2 k_n) + |F_s|²/(2 k_s)`, that of the linear springs.
//! Time-step stiffness: that of the linear part, bonded or not.

use crate::bonded::{BondedLaw, ScatteredStrengths};
use crate::linear::{Linear, LinearParams, LinearState};
use crate::parallel_bond::BondState;
use gtm_core::contact::{
    BreakEvent, BreakMode, ContactGeometry, ContactLaw, LawOutput, RelativeMotion,
    TimestepStiffness,
};
use gtm_core::error::{require_non_negative, require_positive, Result};
use gtm_core::{Real, Vec2, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Parameters of a contact bond, resolved when the bond is installed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactBondParams {
    /// The linear springs, friction and dashpots (docs/physics.md §1), bonded or not.
    pub linear: LinearParams,
    /// Tensile strength F_n,c \[N\].
    pub tensile_strength: Real,
    /// Shear strength F_s,c \[N\].
    pub shear_strength: Real,
    /// Radius r_c of the crack disc recorded at a break \[m\] (the bond itself has no size).
    pub crack_radius: Real,
}

impl ContactBondParams {
    /// Parameters from the linear part, the tensile strength F_n,c \[N\], the shear strength
    /// F_s,c \[N\] and the crack-disc radius r_c \[m\].
    ///
    /// # Errors
    /// [`gtm_core::GtmError::InvalidInput`] naming the field (`contact_bond.tensile_strength`,
    /// ...) unless `k_n > 0`, `k_s > 0`, `μ ≥ 0`, `F_n,c > 0`, `F_s,c > 0`, `r_c > 0`.
    pub fn new(
        linear: LinearParams,
        tensile_strength_n: Real,
        shear_strength_n: Real,
        crack_radius_m: Real,
    ) -> Result<Self> {
        let p = ContactBondParams {
            linear,
            tensile_strength: tensile_strength_n,
            shear_strength: shear_strength_n,
            crack_radius: crack_radius_m,
        };
        p.validate()?;
        Ok(p)
    }

    /// A ball–ball contact bond of radii `r1`, `r2`: the crack disc has radius `min(R1, R2)`.
    ///
    /// # Errors
    /// As [`ContactBondParams::new`]; `contact_bond.r1`, `contact_bond.r2` unless positive.
    pub fn ball_ball(
        linear: LinearParams,
        r1: Real,
        r2: Real,
        tensile_strength_n: Real,
        shear_strength_n: Real,
    ) -> Result<Self> {
        require_positive("contact_bond.r1", r1)?;
        require_positive("contact_bond.r2", r2)?;
        Self::new(linear, tensile_strength_n, shear_strength_n, r1.min(r2))
    }

    /// Check every field; the error names it (`contact_bond.shear_strength`, ...).
    pub fn validate(&self) -> Result<()> {
        require_positive("contact_bond.kn", self.linear.kn)?;
        require_positive("contact_bond.ks", self.linear.ks)?;
        require_non_negative("contact_bond.friction", self.linear.friction)?;
        require_positive("contact_bond.tensile_strength", self.tensile_strength)?;
        require_positive("contact_bond.shear_strength", self.shear_strength)?;
        require_positive("contact_bond.crack_radius", self.crack_radius)
    }

    /// Area of the crack disc `π r_c²` \[m²\], over which a break reports nominal stresses.
    #[inline]
    pub fn crack_area(&self) -> Real {
        PI * self.crack_radius * self.crack_radius
    }
}

/// State of a contact bond.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ContactBondState {
    /// The spring forces: while bonded, `normal_force` may be negative (tension).
    pub linear: LinearState,
    /// Reference gap g_r \[m\] of the bonded normal spring, `max(g_0, 0)` at installation.
    pub reference_gap: Real,
    /// Bond state (bonded, broken in tension or in shear; never bonded for a default state).
    pub bond: BondState,
}

/// The linear contact bond law (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct ContactBond;

impl ContactLaw for ContactBond {
    const NAME: &'static str = "contact_bond";
    type Params = ContactBondParams;
    type State = ContactBondState;

    /// The update of the module docs: bonded springs and the strength check, or the linear
    /// frictional contact once broken.
    #[inline]
    fn force(
        p: &ContactBondParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        dt: Real,
        s: &mut ContactBondState,
        events: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        if !s.bond.is_bonded() {
            return Linear::update(&p.linear, g, k, dt, &mut s.linear);
        }
        let l = &p.linear;
        // Trial: F_n = −k_n (g_c − g_r) (tension allowed), F_s ← F_s − k_s Δu_s (no slip).
        let fn_trial = -l.kn * (g.gap - s.reference_gap);
        let fs_trial = s.linear.shear_force - k.ds * l.ks;
        let failure = if -fn_trial >= p.tensile_strength {
            Some((BreakMode::Tension, p.tensile_strength))
        } else if fs_trial.length() >= p.shear_strength {
            Some((BreakMode::Shear, p.shear_strength))
        } else {
            None
        };
        if let Some((mode, strength)) = failure {
            let trial = LinearState {
                normal_force: fn_trial,
                shear_force: fs_trial,
                active: true,
                slipping: false,
            };
            let u_trial = Linear::energy(l, &trial);
            let area = p.crack_area();
            events.push(BreakEvent {
                mode,
                element: 0,
                offset: Vec2::ZERO,
                size: p.crack_radius,
                sigma: -fn_trial / area,
                tau: fs_trial.length() / area,
                strength: strength / area,
                energy: u_trial,
            });
            s.bond = BondState::broken(mode);
            // The step again as the frictional contact, from the state at its start.
            let mut out = Linear::update(l, g, k, dt, &mut s.linear);
            let after = &s.linear;
            out.break_work = u_trial - Linear::energy(l, after)
                + 0.5
                    * ((fn_trial - after.normal_force) * k.dn
                        + (fs_trial - after.shear_force).dot(k.ds));
            out.slip_work = 0.0;
            return out;
        }
        s.linear = LinearState {
            normal_force: fn_trial,
            shear_force: fs_trial,
            active: true,
            slipping: false,
        };
        // Dashpots in full: a bonded contact may be in tension and does not slip.
        let mut fnd = 0.0;
        let mut fsd = Vec2::ZERO;
        if l.cn > 0.0 || l.cs > 0.0 {
            fnd = -l.cn * k.dn / dt;
            fsd = -k.ds * (l.cs / dt);
        }
        LawOutput {
            force: g.frame.to_global(fn_trial + fnd, fs_trial + fsd),
            moment: Vec3::ZERO,
            slip_work: 0.0,
            dashpot_work: -(fnd * k.dn + fsd.dot(k.ds)),
            break_work: 0.0,
            active: true,
        }
    }

    /// The linear part's stiffness, bonded or not.
    fn stiffness(p: &ContactBondParams, _s: &ContactBondState) -> TimestepStiffness {
        Linear::timestep_stiffness(&p.linear)
    }

    /// `F_n²/(2 k_n) + |F_s|²/(2 k_s)`.
    fn strain_energy(p: &ContactBondParams, s: &ContactBondState) -> Real {
        Linear::energy(&p.linear, &s.linear)
    }

    fn is_bonded(_p: &ContactBondParams, s: &ContactBondState) -> bool {
        s.bond.is_bonded()
    }
}

impl BondedLaw for ContactBond {
    fn validate(p: &ContactBondParams) -> Result<()> {
        p.validate()
    }

    /// Bonded, the linear forces kept, the reference gap `max(gap, 0)`.
    fn install(_p: &ContactBondParams, linear: LinearState, gap: Real) -> ContactBondState {
        ContactBondState {
            linear,
            reference_gap: gap.max(0.0),
            bond: BondState::Bonded,
        }
    }

    /// `F_n,c` and `F_s,c`.
    fn strengths_mut(p: &mut ContactBondParams) -> ScatteredStrengths<'_> {
        ScatteredStrengths {
            tensile: &mut p.tensile_strength,
            shear: &mut p.shear_strength,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conformance::{check_all, PairHistory};
    use crate::parallel_bond::tests::{frame, geom};

    const R1: Real = 1e-3;
    const R2: Real = 1.3e-3;
    const DT: Real = 1e-7;

    fn linear() -> LinearParams {
        LinearParams::new(2e6, 1e6, 0.5, 0.0, 0.0, 1e-5)
    }

    fn params(tensile: Real, shear: Real) -> ContactBondParams {
        ContactBondParams::ball_ball(linear(), R1, R2, tensile, shear).unwrap()
    }

    fn bonded(p: &ContactBondParams, gap: Real) -> ContactBondState {
        ContactBond::install(p, LinearState::default(), gap)
    }

    fn close(a: Real, b: Real, tol: Real, what: &str) {
        let e = (a - b).abs() / b.abs().max(Real::MIN_POSITIVE);
        assert!(e <= tol, "{what}: got {a:e}, expected {b:e} (rel {e:e})");
    }

    #[test]
    fn conforms_intact_and_breaking() {
        let h = PairHistory::standard(R1, R2, 1e-7, 1e-4, 200, DT);
        let p = params(1e12, 1e12);
        let r = check_all::<ContactBond>(&p, || bonded(&p, -1e-7), &h, 1e-10, 1e-7)
            .unwrap_or_else(|m| panic!("{m}"));
        assert_eq!(r[0].events, 0);
        assert!(r[0].force_scale > 0.0);
        // No couple: the moment scale is the force scale times the smaller radius.
        assert!((r[0].moment_scale - r[0].force_scale * R1).abs() <= 1e-12 * r[0].moment_scale);
        // Weak enough to break during the history (the shear phase).
        let w = params(1e-1, 5e-2);
        let r = check_all::<ContactBond>(&w, || bonded(&w, -1e-7), &h, 1e-10, 1e-7)
            .unwrap_or_else(|m| panic!("{m}"));
        assert_eq!(r[0].events, 1);
    }

    /// Pulled open from touching: `F = −k_n δ` (tensile, on piece 2 along −n) up to `F_n,c`, then
    /// broken in tension and, apart, no force at all.
    #[test]
    fn tension_is_kn_delta_up_to_the_tensile_strength_then_nothing() {
        let fc = 3.0;
        let p = params(fc, 1e12);
        let kn = p.linear.kn;
        let mut s = bonded(&p, 0.0);
        let mut ev = Vec::new();
        let d = 1e-8;
        let k = RelativeMotion {
            dn: d,
            ..Default::default()
        };
        let mut n = 0;
        while s.bond.is_bonded() {
            n += 1;
            let gap = n as Real * d;
            let out = ContactBond::force(&p, &geom(gap), &k, DT, &mut s, &mut ev);
            if s.bond.is_bonded() {
                assert!(kn * gap < fc);
                let want = -frame().n * (kn * gap);
                assert!((out.force - want).length() <= 1e-12 * want.length());
                assert!(out.active);
            } else {
                assert!(
                    kn * gap >= fc && kn * (gap - d) < fc,
                    "breaks as it reaches F_n,c"
                );
                assert_eq!(out.force, Vec3::ZERO);
                assert!(!out.active);
            }
            assert!(n < 1000, "never broke");
        }
        assert_eq!(s.bond, BondState::BrokenTension);
        assert_eq!(ev.len(), 1);
        assert_eq!(ev[0].mode, BreakMode::Tension);
        close(
            ev[0].strength * p.crack_area(),
            fc,
            1e-14,
            "strength as a force",
        );
        close(ev[0].size, R1, 0.0, "crack radius min(R1, R2)");
        // Broken: pulled further, nothing; pushed into overlap, the linear compression only.
        let out = ContactBond::force(&p, &geom(2e-6), &k, DT, &mut s, &mut ev);
        assert_eq!(out, LawOutput::default());
        let out = ContactBond::force(&p, &geom(-1e-7), &k, DT, &mut s, &mut ev);
        assert!((out.force - frame().n * (kn * 1e-7)).length() <= 1e-12 * kn * 1e-7);
        assert_eq!(ev.len(), 1);
        assert!(!ContactBond::is_bonded(&p, &s));
    }

    /// Sheared under a fixed compression: `F_s = k_s δ_s` (restoring) up to `F_s,c`, then broken in
    /// shear and slipping at `μ F_n`.
    #[test]
    fn shear_is_ks_delta_up_to_the_shear_strength_then_slip() {
        let p = params(1e12, 0.4005);
        let (kn, ks, mu) = (p.linear.kn, p.linear.ks, p.linear.friction);
        let overlap = 1e-7; // F_n = 0.2 N, μ F_n = 0.1 N < F_s,c
        let fnrm = kn * overlap;
        let mut s = bonded(&p, -overlap);
        let mut ev = Vec::new();
        let u = Vec2::new(0.6, -0.8) * 1e-9;
        let k = RelativeMotion {
            ds: u,
            ..Default::default()
        };
        let mut n = 0;
        while s.bond.is_bonded() {
            n += 1;
            let out = ContactBond::force(&p, &geom(-overlap), &k, DT, &mut s, &mut ev);
            let fs = frame().from_plane(u) * (-ks * n as Real);
            if s.bond.is_bonded() {
                let want = frame().n * fnrm + fs;
                assert!(
                    (out.force - want).length() <= 1e-10 * want.length(),
                    "step {n}"
                );
                assert!(fs.length() < p.shear_strength);
            } else {
                assert!(fs.length() >= p.shear_strength * (1.0 - 1e-12));
                close(
                    s.linear.shear_force.length(),
                    mu * fnrm,
                    1e-12,
                    "slip at μF_n",
                );
                assert!(s.linear.slipping);
            }
            assert!(n < 1000, "never broke");
        }
        assert_eq!(s.bond, BondState::BrokenShear);
        assert_eq!(ev[0].mode, BreakMode::Shear);
        // Further shear slides at μ F_n and books slip work μ F_n |Δu|.
        let out = ContactBond::force(&p, &geom(-overlap), &k, DT, &mut s, &mut ev);
        close(s.linear.shear_force.length(), mu * fnrm, 1e-12, "sliding");
        close(out.slip_work, mu * fnrm * u.length(), 1e-9, "slip work");
        assert_eq!(ev.len(), 1);
    }

    /// A relative twist and bend give no moment and change no force.
    #[test]
    fn pure_relative_rotation_gives_no_moment() {
        let p = params(1e12, 1e12);
        let mut s = bonded(&p, 0.0);
        let mut ev = Vec::new();
        let load = RelativeMotion {
            dn: 1e-9,
            ds: Vec2::new(1e-9, 2e-9),
            ..Default::default()
        };
        let before = ContactBond::force(&p, &geom(1e-9), &load, DT, &mut s, &mut ev);
        for _ in 0..10 {
            let out = ContactBond::force(
                &p,
                &geom(1e-9),
                &RelativeMotion {
                    dtwist: 1e-3,
                    dbend: Vec2::new(-2e-3, 5e-4),
                    ..Default::default()
                },
                DT,
                &mut s,
                &mut ev,
            );
            assert_eq!(out.moment, Vec3::ZERO);
            assert_eq!(out.force, before.force);
        }
        assert!(ev.is_empty());
    }

    /// A bond installed across a gap starts stress-free (reference gap); one installed in
    /// overlap keeps the linear compression.
    #[test]
    fn installation_is_stress_free_across_a_gap() {
        let p = params(1e12, 1e12);
        let mut ev = Vec::new();
        let mut s = bonded(&p, 2e-7);
        let out = ContactBond::force(&p, &geom(2e-7), &Default::default(), DT, &mut s, &mut ev);
        assert_eq!(out.force, Vec3::ZERO);
        assert!(out.active);
        let mut s = bonded(&p, -1e-7);
        assert_eq!(s.reference_gap, 0.0);
        let out = ContactBond::force(&p, &geom(-1e-7), &Default::default(), DT, &mut s, &mut ev);
        close(out.force.dot(frame().n), p.linear.kn * 1e-7, 1e-14, "kept");
    }

    /// At every step of a loading that breaks the bond, in tension and in shear (with friction
    /// afterwards), `U^{n−1} − U^n − ½ (F^{n−1} + F^n)·Δx^n` is what the law books:
    /// `break_work + slip_work`.
    #[test]
    fn a_break_books_the_exact_energy_drop() {
        let f = frame();
        for (p, k, gap0) in [
            (
                params(2.0, 1e12),
                RelativeMotion {
                    dn: 2e-7,
                    ds: Vec2::new(1e-7, -3e-8),
                    ..Default::default()
                },
                -3e-7,
            ),
            (
                params(1e12, 0.5),
                RelativeMotion {
                    dn: -1e-8,
                    ds: Vec2::new(2e-7, 1e-7),
                    ..Default::default()
                },
                -2e-7,
            ),
        ] {
            let mut s = bonded(&p, gap0);
            let mut ev = Vec::new();
            let mut gap = gap0;
            let first =
                ContactBond::force(&p, &geom(gap), &Default::default(), DT, &mut s, &mut ev);
            let (mut u_prev, mut f_prev) = (ContactBond::strain_energy(&p, &s), first.force);
            let mut booked_break = 0.0;
            for n in 0..40 {
                gap += k.dn;
                let out = ContactBond::force(&p, &geom(gap), &k, DT, &mut s, &mut ev);
                let u = ContactBond::strain_energy(&p, &s);
                let dx = f.to_global(k.dn, k.ds);
                let dissipated = u_prev - u - 0.5 * (f_prev + out.force).dot(dx);
                let booked = out.break_work + out.slip_work;
                assert!(
                    (dissipated - booked).abs() <= 1e-9 * u_prev.max(u).max(1e-30),
                    "step {n}: dissipated {dissipated:e}, booked {booked:e}"
                );
                booked_break += out.break_work;
                (u_prev, f_prev) = (u, out.force);
            }
            assert_eq!(ev.len(), 1, "one break");
            assert!(booked_break > 0.0);
        }
    }

    #[test]
    fn invalid_inputs_name_the_field() {
        let m = |r: Result<ContactBondParams>| r.unwrap_err().to_string();
        assert!(m(ContactBondParams::ball_ball(linear(), R1, R2, 0.0, 1.0))
            .contains("contact_bond.tensile_strength"));
        assert!(m(ContactBondParams::ball_ball(linear(), R1, R2, 1.0, -1.0))
            .contains("contact_bond.shear_strength"));
        assert!(m(ContactBondParams::ball_ball(linear(), -R1, R2, 1.0, 1.0))
            .contains("contact_bond.r1"));
        let no_kn = LinearParams {
            kn: 0.0,
            ..linear()
        };
        assert!(m(ContactBondParams::new(no_kn, 1.0, 1.0, R1)).contains("contact_bond.kn"));
        assert!(m(ContactBondParams::new(linear(), 1.0, Real::NAN, R1))
            .contains("contact_bond.shear_strength"));
    }

    #[test]
    fn stiffness_and_energy_are_the_linear_springs() {
        let p = params(1e12, 1e12);
        let s = ContactBondState {
            linear: LinearState {
                normal_force: -2.0,
                shear_force: Vec2::new(1.0, 0.0),
                active: true,
                slipping: false,
            },
            ..bonded(&p, 0.0)
        };
        close(
            ContactBond::strain_energy(&p, &s),
            4.0 / (2.0 * p.linear.kn) + 1.0 / (2.0 * p.linear.ks),
            1e-14,
            "energy with tension",
        );
        assert_eq!(
            ContactBond::stiffness(&p, &s),
            Linear::timestep_stiffness(&p.linear)
        );
        let mut q = p;
        let st = ContactBond::strengths_mut(&mut q);
        *st.tensile = 7.0;
        *st.shear = 9.0;
        assert_eq!((q.tensile_strength, q.shear_strength), (7.0, 9.0));
    }
}
