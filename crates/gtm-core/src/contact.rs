//! The contact-law interface shared by every law, and the contact-frame kinematics of docs/physics.md §0.
//!
//! # Conventions
//! * Pieces 1 and 2; the unit normal `n` points from 1 to 2.
//! * Gap `g_c = |x2 − x1| − R1 − R2` (negative when overlapping); contact point
//!   `x_c = x1 + (R1 + g_c/2) n`.
//! * Every stored contact vector is kept in the local frame `(n, s, t)` of the contact, which is
//!   carried with the contact by [`ContactFrame::update`]: (i) the minimal rotation taking `n_old`
//!   to `n_new`, then (ii) a spin about `n_new` by `½(ω1 + ω2)·n Δt`. Both steps together make
//!   stored shear forces and moments objective (frame invariant).
//! * Relative motion over a step (half-step velocities):
//!   `Δu = [(v2 + ω2 × (x_c − x2)) − (v1 + ω1 × (x_c − x1))] Δt`, `Δδn = Δu·n` (positive opening),
//!   `Δu_s = Δu − Δδn n`, `Δθ = (ω2 − ω1) Δt`, `Δθ_t = Δθ·n`, `Δθ_b = Δθ − Δθ_t n`.
//! * A law returns the force on piece 2 (`F = F_n n + F_s`, `F_n` compression-positive) and a pure
//!   couple `M` on piece 2. Piece 2 receives the moment `(x_c − x2) × F + M`, piece 1 receives
//!   `−F` and `(x_c − x1) × (−F) − M`.

use crate::{Real, Vec2, Vec3};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt::Debug;

/// Orthonormal frame `(n, s, t)` of a contact, `t = n × s`. Carried along with the contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactFrame {
    /// Unit normal, from piece 1 to piece 2.
    pub n: Vec3,
    /// First in-plane axis.
    pub s: Vec3,
    /// Second in-plane axis, `t = n × s`.
    pub t: Vec3,
}

impl Default for ContactFrame {
    fn default() -> Self {
        ContactFrame {
            n: Vec3::X,
            s: Vec3::Y,
            t: Vec3::Z,
        }
    }
}

impl ContactFrame {
    /// A frame for a new contact with normal `n` (unit). The in-plane axis `s` is chosen
    /// deterministically: the projection of the global axis least aligned with `n`.
    pub fn from_normal(n: Vec3) -> Self {
        let a = n.abs();
        let helper = if a.x <= a.y && a.x <= a.z {
            Vec3::X
        } else if a.y <= a.z {
            Vec3::Y
        } else {
            Vec3::Z
        };
        let s = (helper - helper.dot(n) * n).normalize();
        ContactFrame {
            n,
            s,
            t: n.cross(s),
        }
    }

    /// Carry the frame to a new normal `n_new` (unit) and spin it about `n_new` by `spin` radians.
    ///
    /// Step (i): the minimal rotation that takes `n` to `n_new` (axis `n × n_new`), applied to `s`.
    /// Rodrigues' formula `v' = v c + k × v + k (k·v)/(1 + c)`, `k = n × n_new`, `c = n·n_new`,
    /// reduces for a vector `v ⊥ n` (as `s` is) to the parallel transport
    /// `v' = v − (v·n_new)/(1 + c) (n + n_new)`, which is what is evaluated (the same rotation
    /// with half the arithmetic).
    /// Step (ii): rotate `s` about `n_new` by `spin` = `½(ω1 + ω2)·n Δt`.
    /// `s` is re-orthonormalised against `n_new` so that round-off does not accumulate.
    #[inline(always)]
    pub fn update(&mut self, n_new: Vec3, spin: Real) {
        *self = Self::carry(self.n, self.s, n_new, spin);
    }

    /// [`ContactFrame::update`] of the frame with axes `n`, `s` (its `t` is not needed: the
    /// carried frame is built from `n` and `s` alone).
    #[inline(always)]
    pub fn carry(n: Vec3, s_old: Vec3, n_new: Vec3, spin: Real) -> ContactFrame {
        let c = n.dot(n_new);
        let mut s = if c > -1.0 + 1e-12 {
            s_old - (n + n_new) * (s_old.dot(n_new) / (1.0 + c))
        } else {
            // Normal reversed (cannot happen for a physical contact within one step): rebuild.
            Self::from_normal(n_new).s
        };
        if spin != 0.0 {
            let tt = n_new.cross(s);
            let (sn, cs) = small_angle_sin_cos(spin);
            s = s * cs + tt * sn;
        }
        let s = (s - s.dot(n_new) * n_new).normalize();
        ContactFrame {
            n: n_new,
            s,
            t: n_new.cross(s),
        }
    }

    /// In-plane components `(v·s, v·t)` of a global vector.
    #[inline]
    pub fn to_plane(&self, v: Vec3) -> Vec2 {
        Vec2::new(v.dot(self.s), v.dot(self.t))
    }

    /// Global vector of in-plane components `(a_s, a_t)`.
    #[inline]
    pub fn from_plane(&self, a: Vec2) -> Vec3 {
        self.s * a.x + self.t * a.y
    }

    /// Global vector with normal component `a_n` and in-plane components `a`.
    #[inline]
    pub fn to_global(&self, a_n: Real, a: Vec2) -> Vec3 {
        self.n * a_n + self.s * a.x + self.t * a.y
    }
}

/// A contact frame as a contact keeps it between steps: `n` and `s` only. `t = n × s` is rebuilt
/// by [`StoredFrame::frame`], bit for bit the `t` that [`ContactFrame::update`] and
/// [`ContactFrame::from_normal`] compute, so storing two axes instead of three changes no result
/// and saves 24 bytes per contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StoredFrame {
    /// Unit normal, from piece 1 to piece 2.
    pub n: Vec3,
    /// First in-plane axis.
    pub s: Vec3,
}

impl Default for StoredFrame {
    fn default() -> Self {
        ContactFrame::default().into()
    }
}

impl From<ContactFrame> for StoredFrame {
    #[inline(always)]
    fn from(f: ContactFrame) -> Self {
        StoredFrame { n: f.n, s: f.s }
    }
}

impl StoredFrame {
    /// The full frame, `t = n × s`.
    #[inline(always)]
    pub fn frame(&self) -> ContactFrame {
        ContactFrame {
            n: self.n,
            s: self.s,
            t: self.n.cross(self.s),
        }
    }

    /// The frame carried to `n_new` and spun by `spin` ([`ContactFrame::update`]).
    #[inline(always)]
    pub fn carried(&self, n_new: Vec3, spin: Real) -> ContactFrame {
        ContactFrame::carry(self.n, self.s, n_new, spin)
    }
}

/// `(sin φ, cos φ)`, by Taylor series for the small angles of one time step (|φ| < 1e-3: the
/// truncation error is below 1e-21, i.e. exact in double precision) and by `sin_cos` otherwise.
#[inline(always)]
pub fn small_angle_sin_cos(phi: Real) -> (Real, Real) {
    if phi.abs() < 1e-3 {
        let p2 = phi * phi;
        (
            phi * (1.0 - p2 / 6.0 * (1.0 - p2 / 20.0)),
            1.0 - p2 / 2.0 * (1.0 - p2 / 12.0 * (1.0 - p2 / 30.0)),
        )
    } else {
        phi.sin_cos()
    }
}

/// Geometry of a contact at the current step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactGeometry {
    /// Contact gap `g_c` \[m\], negative when the pieces overlap.
    pub gap: Real,
    /// Contact point `x_c` \[m\].
    pub point: Vec3,
    /// The contact frame, already carried to this step's normal.
    pub frame: ContactFrame,
}

/// Relative motion increments over one step, in the contact's local frame (docs/physics.md §0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RelativeMotion {
    /// Normal increment `Δδn = Δu·n` \[m\], positive when the pieces open.
    pub dn: Real,
    /// Shear increment `Δu_s` in `(s, t)` components \[m\].
    pub ds: Vec2,
    /// Twist increment `Δθ_t = Δθ·n` \[rad\].
    pub dtwist: Real,
    /// Bend increment `Δθ_b` in `(s, t)` components \[rad\].
    pub dbend: Vec2,
}

/// Velocities of one piece used by [`relative_motion`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PieceKinematics {
    /// Centre position \[m\] (a wall passes the contact point projected on it).
    pub x: Vec3,
    /// Translational velocity \[m/s\].
    pub v: Vec3,
    /// Angular velocity \[rad/s\].
    pub w: Vec3,
}

/// Relative motion of piece 2 with respect to piece 1 over `dt`, in the local frame `f`
/// (docs/physics.md §0): `Δu = [(v2 + ω2 × (x_c − x2)) − (v1 + ω1 × (x_c − x1))] Δt`, `Δθ = (ω2 − ω1) Δt`.
#[inline(always)]
pub fn relative_motion(
    f: &ContactFrame,
    xc: Vec3,
    p1: &PieceKinematics,
    p2: &PieceKinematics,
    dt: Real,
) -> RelativeMotion {
    let u1 = p1.v + p1.w.cross(xc - p1.x);
    let u2 = p2.v + p2.w.cross(xc - p2.x);
    RelativeMotion::in_frame(f, (u2 - u1) * dt, (p2.w - p1.w) * dt)
}

/// [`relative_motion`] for a contact whose point lies on the normal line of both pieces: with
/// `x_c − x1 = a1 n` and `x_c − x2 = −a2 n` (ball–ball: `a_i = R_i + g/2`; a wall's own point
/// is the contact point, `a2 = 0`), `ω1 × (x_c − x1) = a1 ω1 × n` and `ω2 × (x_c − x2) = −a2 ω2 × n`,
/// so `Δu = [(v2 − v1) − (a1 ω1 + a2 ω2) × n] Δt` with one cross product instead of two
/// (the same relative motion to rounding), `Δθ = (ω2 − ω1) Δt`.
#[inline(always)]
pub fn relative_motion_on_normal(
    f: &ContactFrame,
    a1: Real,
    a2: Real,
    p1: &PieceKinematics,
    p2: &PieceKinematics,
    dt: Real,
) -> RelativeMotion {
    let du = ((p2.v - p1.v) - (p1.w * a1 + p2.w * a2).cross(f.n)) * dt;
    RelativeMotion::in_frame(f, du, (p2.w - p1.w) * dt)
}

impl RelativeMotion {
    /// The increments `Δu`, `Δθ` (global components) in the local frame `f`.
    #[inline(always)]
    fn in_frame(f: &ContactFrame, du: Vec3, dth: Vec3) -> Self {
        RelativeMotion {
            dn: du.dot(f.n),
            ds: f.to_plane(du),
            dtwist: dth.dot(f.n),
            dbend: f.to_plane(dth),
        }
    }
}

/// What a law returns for one contact and one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOutput {
    /// Force on piece 2, global components \[N\] (piece 1 receives the opposite).
    pub force: Vec3,
    /// Pure couple on piece 2, global components \[N m\] (piece 1 receives the opposite).
    pub moment: Vec3,
    /// Energy dissipated by frictional slip during this step \[J\] (≥ 0).
    pub slip_work: Real,
    /// Energy dissipated by the contact dashpots during this step \[J\] (≥ 0).
    pub dashpot_work: Real,
    /// Energy dissipated by the bond (or flat-joint element) breaks of this step \[J\]: for
    /// each bond or element that broke, `U_trial − U_after + ½ (F_trial − F_after)·Δx`, with
    /// `U_trial`, `F_trial` its strain energy and generalized force (force and moments, as
    /// delivered to piece 2) had it stayed intact over the step, `U_after`, `F_after` those it
    /// carries after the break (its closed, frictional part), and `Δx` the step's relative
    /// motion (`Δδn`, `Δu_s`, `Δθ_t`, `Δθ_b`). The second term is the leapfrog half-step work
    /// of the force jump (docs/energy.md); the sum is the exact drop of the conserved energy of
    /// the scheme that the break causes. 0 without a break.
    pub break_work: Real,
    /// Whether the contact carries load this step (counts as a contact).
    pub active: bool,
}

/// Stiffness a contact contributes to the critical time step of its two pieces (docs/physics.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TimestepStiffness {
    /// Normal translational stiffness \[N/m\].
    pub kn: Real,
    /// Shear translational stiffness \[N/m\].
    pub ks: Real,
    /// Twisting stiffness \[N m/rad\].
    pub k_twist: Real,
    /// Bending stiffness \[N m/rad\].
    pub k_bend: Real,
}

/// Failure mode of a bond or a flat-joint element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BreakMode {
    /// Broke because the tensile stress exceeded the tensile strength.
    Tension,
    /// Broke because the shear stress exceeded the shear strength.
    Shear,
}

/// One bond (or flat-joint element) break, as emitted by a law. The simulation adds the
/// contact, the particles, the time and the global position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BreakEvent {
    /// Tension or shear.
    pub mode: BreakMode,
    /// Element index (0 for a parallel bond).
    pub element: u16,
    /// Offset of the break position from the contact point, in-plane `(s, t)` components \[m\].
    pub offset: Vec2,
    /// Radius of the broken area (crack disc) \[m\].
    pub size: Real,
    /// Tensile stress at failure, tension-positive \[Pa\].
    pub sigma: Real,
    /// Shear stress at failure \[Pa\].
    pub tau: Real,
    /// The strength that was exceeded \[Pa\].
    pub strength: Real,
    /// Strain energy stored in the bond (or element) just before it broke \[J\].
    pub energy: Real,
}

/// A contact law: a pure kernel plus its per-contact parameters and state.
///
/// Each law lives in its own bucket of structure-of-arrays storage; the simulation calls
/// [`ContactLaw::force`] once per contact per step with the kernel inlined (no dynamic dispatch).
pub trait ContactLaw: Send + Sync + 'static {
    /// Name used in outputs (`linear`, `parallel_bond`, `flat_joint`).
    const NAME: &'static str;
    /// Parameters, resolved once when the contact is made.
    type Params: Clone + Send + Sync + Debug + Serialize + DeserializeOwned;
    /// Mutable per-contact state (stored forces and moments, element states). `PartialEq` lets
    /// the force pass skip rewriting a state that is already the default (contacts apart).
    type State: Clone + Default + PartialEq + Send + Sync + Debug + Serialize + DeserializeOwned;

    /// Update the state over one step and return the force and couple on piece 2.
    /// Break events are pushed to `events`.
    fn force(
        p: &Self::Params,
        g: &ContactGeometry,
        k: &RelativeMotion,
        dt: Real,
        s: &mut Self::State,
        events: &mut Vec<BreakEvent>,
    ) -> LawOutput;

    /// Stiffness contributed to the critical time step.
    fn stiffness(p: &Self::Params, s: &Self::State) -> TimestepStiffness;

    /// Elastic strain energy stored in the contact \[J\].
    fn strain_energy(p: &Self::Params, s: &Self::State) -> Real;

    /// Whether the contact must persist even when its pieces are apart (an intact bond).
    fn is_bonded(p: &Self::Params, s: &Self::State) -> bool;

    /// Heap bytes a state holds beyond its own size (0 for fixed-size states).
    fn state_heap_bytes(_s: &Self::State) -> usize {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3::X,
            Vec3::new(1.0, 2.0, 3.0).normalize(),
            -Vec3::Z,
            Vec3::new(-0.3, 0.01, 0.9).normalize(),
        ] {
            let f = ContactFrame::from_normal(n);
            assert_abs_diff_eq!(f.s.length(), 1.0, epsilon = 1e-15);
            assert_abs_diff_eq!(f.s.dot(f.n), 0.0, epsilon = 1e-15);
            assert_abs_diff_eq!(f.t.dot(f.n.cross(f.s)), 1.0, epsilon = 1e-15);
        }
    }

    #[test]
    fn update_follows_a_rigid_rotation() {
        // Rotate the normal about z in small steps: s must turn with it, as a rigid body would.
        let mut f = ContactFrame::from_normal(Vec3::X);
        let s0 = f.s;
        let steps = 1000;
        let dphi = std::f64::consts::FRAC_PI_2 / steps as f64;
        for k in 1..=steps {
            let phi = dphi * k as f64;
            let n = Vec3::new(phi.cos(), phi.sin(), 0.0);
            f.update(n, 0.0);
        }
        let q = crate::Quat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        assert_abs_diff_eq!(f.n, q * Vec3::X, epsilon = 1e-12);
        assert_abs_diff_eq!(f.s, q * s0, epsilon = 1e-9);
    }

    #[test]
    fn small_angle_sin_cos_is_exact() {
        for phi in [0.0, 1e-9, -3e-7, 2e-5, 9.99e-4, -9.99e-4, 1e-3, 0.3] {
            let (s, c) = small_angle_sin_cos(phi);
            assert!(
                (s - phi.sin()).abs() <= 2e-16 * phi.abs().max(1e-300),
                "{phi}"
            );
            assert!((c - phi.cos()).abs() <= 2.3e-16, "{phi}");
        }
    }

    /// The stored two-axis frame rebuilds the three-axis one bit for bit, default included,
    /// after `from_normal` and after updates.
    #[test]
    fn stored_frame_round_trips_exactly() {
        let d = ContactFrame::default();
        assert_eq!(StoredFrame::default().frame(), d);
        let mut f = ContactFrame::from_normal(Vec3::new(0.3, -0.2, 0.9).normalize());
        for k in 0..100 {
            let st = StoredFrame::from(f);
            assert_eq!(st.frame(), f);
            let n = Vec3::new(0.3 + 1e-3 * k as Real, -0.2, 0.9).normalize();
            let via_store = st.carried(n, 1e-4);
            f.update(n, 1e-4);
            assert_eq!(via_store, f);
        }
    }

    #[test]
    fn spin_about_normal() {
        let mut f = ContactFrame::from_normal(Vec3::Z);
        let s0 = f.s;
        f.update(Vec3::Z, 0.3);
        let q = crate::Quat::from_rotation_z(0.3);
        assert_abs_diff_eq!(f.s, q * s0, epsilon = 1e-14);
    }

    #[test]
    fn relative_motion_components() {
        let f = ContactFrame::from_normal(Vec3::X);
        let p1 = PieceKinematics {
            x: Vec3::new(-1.0, 0.0, 0.0),
            v: Vec3::ZERO,
            w: Vec3::ZERO,
        };
        let p2 = PieceKinematics {
            x: Vec3::new(1.0, 0.0, 0.0),
            v: Vec3::new(2.0, 0.0, 0.0),
            w: Vec3::new(0.5, 0.0, 0.0),
        };
        let k = relative_motion(&f, Vec3::ZERO, &p1, &p2, 0.1);
        assert_abs_diff_eq!(k.dn, 0.2, epsilon = 1e-15);
        assert_abs_diff_eq!(k.ds.length(), 0.0, epsilon = 1e-15);
        assert_abs_diff_eq!(k.dtwist, 0.05, epsilon = 1e-15);
        // Spin of piece 2 about y moves its contact point (at -1 from its centre along x) along +z.
        let p2b = PieceKinematics {
            w: Vec3::new(0.0, 1.0, 0.0),
            ..p2
        };
        let p2b = PieceKinematics {
            v: Vec3::ZERO,
            ..p2b
        };
        let k = relative_motion(&f, Vec3::ZERO, &p1, &p2b, 1.0);
        let du = f.from_plane(k.ds);
        assert_abs_diff_eq!(du, Vec3::new(0.0, 0.0, 1.0), epsilon = 1e-15);
        assert_abs_diff_eq!(f.from_plane(k.dbend), Vec3::Y, epsilon = 1e-15);
    }

    #[test]
    fn relative_motion_on_normal_agrees_with_the_general_form() {
        // Two spheres of radii 0.7 and 1.3 with an overlap: x_c = x1 + (R1 + g/2) n.
        let (r1, r2) = (0.7, 1.3);
        let x1 = Vec3::new(0.1, -0.2, 0.3);
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let gap = -0.01;
        let x2 = x1 + n * (r1 + r2 + gap);
        let xc = x1 + n * (r1 + 0.5 * gap);
        let f = ContactFrame::from_normal(n);
        let p1 = PieceKinematics {
            x: x1,
            v: Vec3::new(0.4, 1.1, -0.7),
            w: Vec3::new(-3.0, 2.0, 5.0),
        };
        let p2 = PieceKinematics {
            x: x2,
            v: Vec3::new(-0.2, 0.3, 0.9),
            w: Vec3::new(1.5, -4.0, 0.5),
        };
        let a = relative_motion(&f, xc, &p1, &p2, 1e-3);
        let b = relative_motion_on_normal(&f, r1 + 0.5 * gap, r2 + 0.5 * gap, &p1, &p2, 1e-3);
        assert_abs_diff_eq!(a.dn, b.dn, epsilon = 1e-16);
        assert_abs_diff_eq!(a.ds, b.ds, epsilon = 1e-16);
        assert_abs_diff_eq!(a.dtwist, b.dtwist, epsilon = 1e-16);
        assert_abs_diff_eq!(a.dbend, b.dbend, epsilon = 1e-16);
        // The spin terms matter: without them the shear increment differs.
        let c = relative_motion_on_normal(&f, 0.0, 0.0, &p1, &p2, 1e-3);
        assert!((a.ds - c.ds).length() > 1e-4);
        // A wall (piece 2 at the contact point, not spinning): a2 = 0.
        let pw = PieceKinematics {
            x: xc,
            v: Vec3::new(0.0, 0.0, -0.02),
            w: Vec3::ZERO,
        };
        let a = relative_motion(&f, xc, &p1, &pw, 1e-3);
        let b = relative_motion_on_normal(&f, r1 + 0.5 * gap, 0.0, &p1, &pw, 1e-3);
        assert_abs_diff_eq!(a.ds, b.ds, epsilon = 1e-16);
        assert_abs_diff_eq!(a.dn, b.dn, epsilon = 1e-16);
    }

    #[test]
    fn parallel_transport_is_the_rodrigues_rotation() {
        // For s ⊥ n the transport v − (v·m)/(1 + c)(n + m) is the minimal rotation n → m.
        let n = Vec3::new(0.2, 0.9, -0.4).normalize();
        let f0 = ContactFrame::from_normal(n);
        for m in [
            Vec3::new(0.25, 0.88, -0.41).normalize(),
            Vec3::new(-0.6, 0.5, 0.6).normalize(),
            Vec3::new(0.9, -0.1, 0.2).normalize(),
        ] {
            let k = n.cross(m);
            let c = n.dot(m);
            let rodrigues = f0.s * c + k.cross(f0.s) + k * (k.dot(f0.s) / (1.0 + c));
            let f = ContactFrame::carry(n, f0.s, m, 0.0);
            assert_abs_diff_eq!(f.s, rodrigues.normalize(), epsilon = 1e-14);
            // And the rotation takes t along too (t = n × s is carried by the same rotation).
            let t_rot = f0.t * c + k.cross(f0.t) + k * (k.dot(f0.t) / (1.0 + c));
            assert_abs_diff_eq!(f.t, t_rot, epsilon = 1e-14);
            assert_abs_diff_eq!(f.n, m, epsilon = 0.0);
        }
    }
}
