//! The linear contact model (PFC `linear`, docs/physics.md §1).
//!
//! Normal force (absolute mode, compression-positive): `F_n = max(0, −kn g_s)` with `g_s = g_c`.
//! Trial shear force: `F_s* = F_s − ks c Δu_s` (local frame), `c` the fraction of the step spent in
//! contact on the cycle the contact becomes active. Coulomb limit: `|F_s| ≤ μ F_n`.
//! Dashpots in parallel: `F^d = −c_n (Δδn/Δt) n − c_s Δu_s/Δt`, `c_n = 2 β_n √(m_c kn)`,
//! `c_s = 2 β_s √(m_c ks)`; the Coulomb limit applies to the linear force only.
//! Deformability: `kn = A E*/L`, `ks = kn/κ*`, `A = π r²`, `r = min(R1, R2)`, `L = R1 + R2`
//! (ball–ball) or `r = L = R_ball` (ball–wall).

use gtm_core::contact::{
    BreakEvent, ContactGeometry, ContactLaw, LawOutput, RelativeMotion, TimestepStiffness,
};
use gtm_core::material::ContactMaterial;
use gtm_core::{Real, Vec2};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Dashpot mode `M_d` of PFC's linear model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum DashpotMode {
    /// 0: full normal and shear dashpots.
    #[default]
    Full,
    /// 1: the normal dashpot is capped so that the total normal force is not tensile.
    NoTension,
    /// 2: the shear dashpot is off while the contact slips.
    NoShearWhenSlipping,
    /// 3: both 1 and 2.
    NoTensionNoShearWhenSlipping,
}

/// Parameters of a linear contact, resolved when the contact is made.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct LinearParams {
    /// Normal stiffness kn \[N/m\].
    pub kn: Real,
    /// Shear stiffness ks \[N/m\].
    pub ks: Real,
    /// Friction coefficient μ \[-\].
    pub friction: Real,
    /// Normal dashpot ratio β_n \[-\].
    pub beta_n: Real,
    /// Shear dashpot ratio β_s \[-\].
    pub beta_s: Real,
    /// Normal dashpot coefficient c_n = 2 β_n √(m_c kn) \[N s/m\].
    pub cn: Real,
    /// Shear dashpot coefficient c_s = 2 β_s √(m_c ks) \[N s/m\].
    pub cs: Real,
    /// Dashpot mode.
    pub dashpot_mode: DashpotMode,
}

impl LinearParams {
    /// Parameters from stiffnesses, friction, dashpot ratios and the contact mass
    /// `m_c = m1 m2/(m1 + m2)` (the ball mass for a ball–wall contact).
    pub fn new(
        kn: Real,
        ks: Real,
        friction: Real,
        beta_n: Real,
        beta_s: Real,
        contact_mass: Real,
    ) -> Self {
        LinearParams {
            kn,
            ks,
            friction,
            beta_n,
            beta_s,
            cn: 2.0 * beta_n * (contact_mass * kn).sqrt(),
            cs: 2.0 * beta_s * (contact_mass * ks).sqrt(),
            dashpot_mode: DashpotMode::Full,
        }
    }

    /// Deformability method for a ball–ball contact: `kn = π min(R1,R2)² E*/(R1 + R2)`, `ks = kn/κ*`.
    pub fn ball_ball(m: &ContactMaterial, r1: Real, r2: Real, m1: Real, m2: Real) -> Self {
        let kn = ball_ball_normal_stiffness(m.effective_modulus, r1, r2);
        Self::new(
            kn,
            kn / m.stiffness_ratio,
            m.friction,
            m.normal_damping_ratio,
            m.shear_damping_ratio,
            m1 * m2 / (m1 + m2),
        )
    }

    /// Deformability method for a ball–wall contact: `kn = π R² E*/R = π R E*`, `ks = kn/κ*`.
    pub fn ball_wall(m: &ContactMaterial, r: Real, mass: Real) -> Self {
        let kn = ball_wall_normal_stiffness(m.effective_modulus, r);
        Self::new(
            kn,
            kn / m.stiffness_ratio,
            m.friction,
            m.normal_damping_ratio,
            m.shear_damping_ratio,
            mass,
        )
    }
}

/// Normal stiffness of a ball–ball contact by the deformability method,
/// `kn = π min(R1, R2)² E*/(R1 + R2)` \[N/m\].
#[inline]
pub fn ball_ball_normal_stiffness(effective_modulus: Real, r1: Real, r2: Real) -> Real {
    let r = r1.min(r2);
    PI * r * r * effective_modulus / (r1 + r2)
}

/// Normal stiffness of a ball–wall contact by the deformability method, `kn = π R E*` \[N/m\].
#[inline]
pub fn ball_wall_normal_stiffness(effective_modulus: Real, r: Real) -> Real {
    PI * r * effective_modulus
}

/// State of a linear contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct LinearState {
    /// Normal force F_n, compression-positive \[N\].
    pub normal_force: Real,
    /// Shear force on piece 2 in `(s, t)` components \[N\].
    pub shear_force: Vec2,
    /// Whether the contact was active (`g_s ≤ 0`) after the last update.
    pub active: bool,
    /// Whether the contact slipped during the last update.
    pub slipping: bool,
}

/// The linear contact law.
#[derive(Debug, Clone, Copy)]
pub struct Linear;

/// The kernel, crate-internal: [`ContactLaw`] is the one public name of each function. The
/// bonded laws call these directly for their linear part (`update` without an events vector and
/// always inlined, `timestep_stiffness` without a state).
impl Linear {
    /// The force-displacement update of docs/physics.md §1, steps 1–5.
    ///
    /// Returns the force on piece 2 (linear + dashpot), no moment; `slip_work` is
    /// `−½(F_s,old + F_s,new)·Δu_s^slip`, `Δu_s^slip = Δu_s + (F_s,new − F_s,old)/ks`;
    /// `dashpot_work` is `−F^d·Δu`.
    #[inline(always)]
    pub(crate) fn update(
        p: &LinearParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        dt: Real,
        s: &mut LinearState,
    ) -> LawOutput {
        let gap = g.gap;
        if gap > 0.0 {
            *s = LinearState::default();
            return LawOutput::default();
        }
        // Step 1: normal force (absolute mode), no tension.
        let fnrm = (-p.kn * gap).max(0.0);
        // Step 2: trial shear; c = fraction of the step in contact on the activation cycle.
        let mut c = 1.0;
        if !s.active && k.dn < 0.0 {
            c = gap / k.dn; // = −overlap/Δδn, overlap = −g_c
            if !(0.0..=1.0).contains(&c) {
                c = 1.0;
            }
        }
        let fs_old = s.shear_force;
        let mut fs = fs_old - k.ds * (p.ks * c);
        // Step 3: Coulomb limit on the linear force.
        let limit = p.friction * fnrm;
        let mag = fs.length();
        let slipping = mag > limit;
        if slipping {
            fs = if mag > 0.0 {
                fs * (limit / mag)
            } else {
                Vec2::ZERO
            };
        }
        let mut slip_work = 0.0;
        if slipping && p.ks > 0.0 {
            let du_slip = k.ds + (fs - fs_old) / p.ks;
            slip_work = -0.5 * (fs_old + fs).dot(du_slip);
        }
        s.normal_force = fnrm;
        s.shear_force = fs;
        s.active = true;
        s.slipping = slipping;
        // Step 4: dashpots.
        let mut fnd = 0.0;
        let mut fsd = Vec2::ZERO;
        if p.cn > 0.0 || p.cs > 0.0 {
            fnd = -p.cn * k.dn / dt;
            if matches!(
                p.dashpot_mode,
                DashpotMode::NoTension | DashpotMode::NoTensionNoShearWhenSlipping
            ) && fnrm + fnd < 0.0
            {
                fnd = -fnrm;
            }
            let shear_off = slipping
                && matches!(
                    p.dashpot_mode,
                    DashpotMode::NoShearWhenSlipping | DashpotMode::NoTensionNoShearWhenSlipping
                );
            if !shear_off {
                fsd = -k.ds * (p.cs / dt);
            }
        }
        // Dashpot force on 2 is fnd n + fsd; relative displacement of 2 is dn n + ds.
        let dashpot_work = -(fnd * k.dn + fsd.dot(k.ds));
        // Step 5: total force on piece 2.
        LawOutput {
            force: g.frame.to_global(fnrm + fnd, fs + fsd),
            moment: gtm_core::Vec3::ZERO,
            slip_work,
            dashpot_work,
            break_work: 0.0,
            active: true,
        }
    }

    /// Elastic energy of the linear springs: `F_n²/(2 kn) + |F_s|²/(2 ks)`.
    #[inline]
    pub(crate) fn energy(p: &LinearParams, s: &LinearState) -> Real {
        let mut e = 0.0;
        if p.kn > 0.0 {
            e += s.normal_force * s.normal_force / (2.0 * p.kn);
        }
        if p.ks > 0.0 {
            e += s.shear_force.length_squared() / (2.0 * p.ks);
        }
        e
    }

    /// Time-step stiffness `(kn, ks)`, each divided by `(√(1+β²) − β)²` when dashpots are on.
    #[inline]
    pub(crate) fn timestep_stiffness(p: &LinearParams) -> TimestepStiffness {
        let f = |b: Real| {
            let d = (1.0 + b * b).sqrt() - b;
            1.0 / (d * d)
        };
        TimestepStiffness {
            kn: p.kn * f(p.beta_n),
            ks: p.ks * f(p.beta_s),
            k_twist: 0.0,
            k_bend: 0.0,
        }
    }
}

impl ContactLaw for Linear {
    const NAME: &'static str = "linear";
    type Params = LinearParams;
    type State = LinearState;

    #[inline]
    fn force(
        p: &LinearParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        dt: Real,
        s: &mut LinearState,
        _events: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        Linear::update(p, g, k, dt, s)
    }

    fn stiffness(p: &LinearParams, _s: &LinearState) -> TimestepStiffness {
        Linear::timestep_stiffness(p)
    }

    fn strain_energy(p: &LinearParams, s: &LinearState) -> Real {
        Linear::energy(p, s)
    }

    fn is_bonded(_p: &LinearParams, _s: &LinearState) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use gtm_core::contact::ContactFrame;
    use gtm_core::Vec3;

    fn geom(gap: Real) -> ContactGeometry {
        ContactGeometry {
            gap,
            point: Vec3::ZERO,
            frame: ContactFrame::from_normal(Vec3::X),
        }
    }

    fn params() -> LinearParams {
        LinearParams::new(1e6, 5e5, 0.5, 0.0, 0.0, 1.0)
    }

    #[test]
    fn deformability_method() {
        let m = ContactMaterial {
            effective_modulus: 10e9,
            stiffness_ratio: 2.0,
            friction: 0.3,
            normal_damping_ratio: 0.0,
            shear_damping_ratio: 0.0,
        };
        let p = LinearParams::ball_ball(&m, 1e-3, 2e-3, 1.0, 1.0);
        assert_relative_eq!(p.kn, PI * 1e-6 * 10e9 / 3e-3, max_relative = 1e-14);
        assert_relative_eq!(p.ks, p.kn / 2.0, max_relative = 1e-14);
        let w = LinearParams::ball_wall(&m, 1e-3, 1.0);
        assert_relative_eq!(w.kn, PI * 1e-3 * 10e9, max_relative = 1e-14);
    }

    #[test]
    fn normal_force_is_kn_times_overlap_and_never_tensile() {
        let p = params();
        let mut s = LinearState {
            active: true,
            ..Default::default()
        };
        let k = RelativeMotion::default();
        let out = Linear::update(&p, &geom(-1e-6), &k, 1e-6, &mut s);
        assert_relative_eq!(out.force.x, 1.0, max_relative = 1e-14); // pushes piece 2 along +n
        let out = Linear::update(&p, &geom(1e-9), &k, 1e-6, &mut s);
        assert_eq!(out.force, Vec3::ZERO);
        assert!(!s.active);
    }

    #[test]
    fn shear_is_incremental_restoring_and_capped() {
        let p = params();
        let mut s = LinearState {
            active: true,
            ..Default::default()
        };
        let k = RelativeMotion {
            ds: Vec2::new(1e-7, 0.0),
            ..Default::default()
        };
        let g = geom(-1e-5); // F_n = 10 N, cap = 5 N
        let out = Linear::update(&p, &g, &k, 1e-6, &mut s);
        assert_relative_eq!(s.shear_force.x, -0.05, max_relative = 1e-12);
        let fs_global = g.frame.from_plane(s.shear_force);
        assert_relative_eq!((out.force - 10.0 * Vec3::X).length(), fs_global.length());
        for _ in 0..200 {
            Linear::update(&p, &g, &k, 1e-6, &mut s);
        }
        // Sliding: exactly at the Coulomb cap.
        assert!(s.slipping);
        assert_relative_eq!(s.shear_force.length(), 5.0, max_relative = 1e-14);
        // Slip dissipation equals cap times slip distance once fully sliding.
        let out = Linear::update(&p, &g, &k, 1e-6, &mut s);
        assert_relative_eq!(out.slip_work, 5.0 * 1e-7, max_relative = 1e-9);
    }

    #[test]
    fn activation_fraction() {
        let p = params();
        let mut s = LinearState::default();
        // Closing by 4e-7 over the step, ending at overlap 1e-7: in contact 1/4 of the step.
        let k = RelativeMotion {
            dn: -4e-7,
            ds: Vec2::new(1e-8, 0.0),
            ..Default::default()
        };
        Linear::update(&p, &geom(-1e-7), &k, 1e-6, &mut s);
        assert_relative_eq!(s.shear_force.x, -p.ks * 0.25 * 1e-8, max_relative = 1e-12);
    }

    #[test]
    fn dashpot_opposes_relative_velocity_and_dissipates() {
        let p = LinearParams::new(1e6, 5e5, 0.5, 0.2, 0.2, 1e-3);
        assert_relative_eq!(p.cn, 2.0 * 0.2 * (1e-3f64 * 1e6).sqrt());
        let mut s = LinearState {
            active: true,
            ..Default::default()
        };
        let k = RelativeMotion {
            dn: -1e-8,
            ..Default::default()
        };
        let out = Linear::update(&p, &geom(-1e-6), &k, 1e-6, &mut s);
        let fnd = p.cn * 1e-8 / 1e-6;
        assert_relative_eq!(out.force.x, 1.0 + fnd, max_relative = 1e-12);
        assert_relative_eq!(out.dashpot_work, fnd * 1e-8, max_relative = 1e-12);
        let ts = Linear::timestep_stiffness(&p);
        let d = (1.04f64).sqrt() - 0.2;
        assert_relative_eq!(ts.kn, 1e6 / (d * d), max_relative = 1e-12);
    }

    #[test]
    fn energy_of_springs() {
        let p = params();
        let s = LinearState {
            normal_force: 2.0,
            shear_force: Vec2::new(1.0, 0.0),
            active: true,
            slipping: false,
        };
        assert_relative_eq!(Linear::energy(&p, &s), 4.0 / 2e6 + 1.0 / 1e6);
    }
}
