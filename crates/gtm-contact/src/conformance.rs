//! A conformance harness for contact laws, usable from any crate's tests.
//!
//! The harness drives a law through a *pair history*: the positions and velocities of two
//! spheres step by step. Each step runs the same chain as the simulation does (docs/physics.md §0):
//! the geometry `g_c = |x2 − x1| − R1 − R2`, `n = (x2 − x1)/|x2 − x1|` and
//! `x_c = x1 + (R1 + g_c/2) n`; then the frame is carried with [`ContactFrame::update`] (minimal
//! rotation to the new normal, then the spin `½(ω1 + ω2)·n Δt`); then [`relative_motion`] gives
//! the local increments; then the law's kernel runs. The checks are:
//!
//! * **Frame invariance** ([`check_frame_invariance`]): the same history with the whole pair
//!   rotated rigidly by `Q` (positions, velocities and the initial contact frame) must give forces
//!   and couples `Q F`, `Q M`, the same strain energy, slip and dashpot work and the same breaks.
//! * **Objectivity under rigid motion** ([`check_rigid_rotation`]): after a loading history, a
//!   rigid rotation of the loaded pair (both pieces spinning with the same `Ω`, including a twirl
//!   about `n`) produces zero relative increments; the law must then return the loaded force and
//!   couple rotated with the pair, `R(Ω t) F`. This holds only to the accuracy of the incremental
//!   frame transport (first order in the rotation per step), hence a looser tolerance.
//! * **Piece-swap symmetry** ([`check_swap_symmetry`]): the same physical history with the labels
//!   1 and 2 exchanged (normal reversed; the harness uses `s' = s`, `t' = −t`; the relative motion
//!   is then the negative of the original as seen from the other piece) must give the opposite
//!   force and couple, `F' = −F`, `M' = −M`, the same energies and breaks.
//! * **Determinism** ([`check_determinism`]): two runs from fresh states give bit-identical
//!   outputs (a law is a pure function of its inputs; the simulation's order independence needs it).
//!
//! **Newton's third law** is structural in gtm: a law returns only the force `F` and couple `M`
//! on piece 2, and the simulation applies `F` and `(x_c − x2) × F + M` to piece 2 and `−F` and
//! `(x_c − x1) × (−F) − M` to piece 1, so linear and angular momentum balance cannot be broken by a
//! law. What a law *can* get wrong is that its output, computed from piece 2's side, must be the
//! negative of what it would compute from piece 1's side; that is exactly the piece-swap check.
//!
//! The element pattern of a flat joint is measured from `s`; with `s' = s`, `t' = −t` the swapped
//! pattern is the mirror image `α → −α` of the original, which is the same set of sectors (sector
//! boundaries at multiples of `Δα`), so the swapped interface is physically identical.

use gtm_core::contact::{
    relative_motion, BreakEvent, ContactFrame, ContactGeometry, ContactLaw, PieceKinematics,
};
use gtm_core::{Quat, Real, Vec3};
use std::fmt;

/// One step of a pair history: positions at the end of the step and the (half-step) velocities
/// over it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairStep {
    /// Centre of piece 1 \[m\].
    pub x1: Vec3,
    /// Centre of piece 2 \[m\].
    pub x2: Vec3,
    /// Velocity of piece 1 \[m/s\].
    pub v1: Vec3,
    /// Angular velocity of piece 1 \[rad/s\].
    pub w1: Vec3,
    /// Velocity of piece 2 \[m/s\].
    pub v2: Vec3,
    /// Angular velocity of piece 2 \[rad/s\].
    pub w2: Vec3,
}

impl PairStep {
    fn map(&self, f: impl Fn(Vec3) -> Vec3) -> Self {
        PairStep {
            x1: f(self.x1),
            x2: f(self.x2),
            v1: f(self.v1),
            w1: f(self.w1),
            v2: f(self.v2),
            w2: f(self.w2),
        }
    }
}

/// The motion of a pair of spheres over a number of steps.
#[derive(Debug, Clone, PartialEq)]
pub struct PairHistory {
    /// Radius of piece 1 \[m\].
    pub r1: Real,
    /// Radius of piece 2 \[m\].
    pub r2: Real,
    /// Time step \[s\].
    pub dt: Real,
    /// Contact frame at the start (its normal should point from piece 1 to piece 2).
    pub frame0: ContactFrame,
    /// Centre of piece 1 at the start \[m\].
    pub x1: Vec3,
    /// Centre of piece 2 at the start \[m\].
    pub x2: Vec3,
    /// The steps.
    pub steps: Vec<PairStep>,
}

impl PairHistory {
    /// A standard history exercising every relative motion, for spheres of radii `r1`, `r2`
    /// starting with overlap `overlap` (≥ 0) along an oblique normal. With `δ = amplitude ·
    /// min(r1, r2)` and `steps` steps per phase (time step `dt`):
    /// 1. closing by `δ`;
    /// 2. shear by `δ` in an oblique in-plane direction with a relative twist of `δ/r` and a mean
    ///    spin about `n` (so that the frame spins);
    /// 3. a relative bend of `3δ/r` about an oblique in-plane axis, with both pieces spinning;
    /// 4. mixed: opening by `0.3δ`, shear back, twist and bend back partly;
    /// 5. a rigid rotation of the loaded pair by 0.3 rad about an oblique axis (zero relative
    ///    motion).
    pub fn standard(
        r1: Real,
        r2: Real,
        overlap: Real,
        amplitude: Real,
        steps: usize,
        dt: Real,
    ) -> Self {
        let r = r1.min(r2);
        let d = amplitude * r;
        let t_phase = steps as Real * dt;
        let n0 = Vec3::new(1.0, 0.4, -0.3).normalize();
        let mut frame0 = ContactFrame::from_normal(n0);
        frame0.update(n0, 0.3);
        let x1 = Vec3::new(0.1, -0.2, 0.05) * r;
        let x2 = x1 + n0 * (r1 + r2 - overlap);
        let mut h = PairHistory {
            r1,
            r2,
            dt,
            frame0,
            x1,
            x2,
            steps: Vec::new(),
        };
        let (s0, t0) = (frame0.s, frame0.t);
        let u = d / t_phase; // translational speed scale
        let w = d / (r * t_phase); // rotational speed scale
        let shear_dir = (s0 * 0.6 + t0 * 0.8).normalize();
        let bend_dir = (s0 * -0.3 + t0 * 0.95).normalize();
        let zero = Vec3::ZERO;
        h = h.then_translation(zero, zero, -n0 * u, zero, steps);
        h = h.then_translation(zero, -n0 * (0.2 * w), shear_dir * u, n0 * (0.5 * w), steps);
        h = h.then_translation(
            zero,
            -bend_dir * w + n0 * (0.1 * w),
            zero,
            bend_dir * (2.0 * w) + n0 * (0.1 * w),
            steps,
        );
        h = h.then_translation(
            zero,
            bend_dir * (0.5 * w),
            n0 * (0.3 * u) - shear_dir * (0.5 * u) + t0 * (0.2 * u),
            -n0 * (0.3 * w) - bend_dir * (0.4 * w),
            steps,
        );
        let axis = Vec3::new(-0.3, 0.8, 0.52).normalize();
        h.then_rigid_rotation(axis * (0.3 / t_phase), steps)
    }

    /// Appends `steps` steps in which both pieces move with constant velocities and spins
    /// (centres advanced by `x += v dt`; spins do not move the centres).
    pub fn then_translation(
        mut self,
        v1: Vec3,
        w1: Vec3,
        v2: Vec3,
        w2: Vec3,
        steps: usize,
    ) -> Self {
        let (mut x1, mut x2) = self.last_positions();
        for _ in 0..steps {
            x1 += v1 * self.dt;
            x2 += v2 * self.dt;
            self.steps.push(PairStep {
                x1,
                x2,
                v1,
                w1,
                v2,
                w2,
            });
        }
        self
    }

    /// Appends `steps` steps of a rigid rotation of the pair with angular velocity `omega` about
    /// the midpoint of the centres: positions rotated exactly, `v_i = Ω × (x_i − c)`, `ω_i = Ω`,
    /// so the relative increments vanish.
    pub fn then_rigid_rotation(mut self, omega: Vec3, steps: usize) -> Self {
        let (x1, x2) = self.last_positions();
        let c = 0.5 * (x1 + x2);
        for k in 1..=steps {
            let q = Quat::from_scaled_axis(omega * (self.dt * k as Real));
            let (y1, y2) = (c + q * (x1 - c), c + q * (x2 - c));
            self.steps.push(PairStep {
                x1: y1,
                x2: y2,
                v1: omega.cross(y1 - c),
                w1: omega,
                v2: omega.cross(y2 - c),
                w2: omega,
            });
        }
        self
    }

    /// The same history with the whole pair rotated by `q` about the origin (frame included).
    pub fn rotated(&self, q: Quat) -> Self {
        PairHistory {
            frame0: ContactFrame {
                n: q * self.frame0.n,
                s: q * self.frame0.s,
                t: q * self.frame0.t,
            },
            x1: q * self.x1,
            x2: q * self.x2,
            steps: self.steps.iter().map(|s| s.map(|v| q * v)).collect(),
            ..self.clone()
        }
    }

    /// The same physical history with pieces 1 and 2 exchanged: `n' = −n`, `s' = s`, `t' = −t`.
    pub fn swapped(&self) -> Self {
        PairHistory {
            r1: self.r2,
            r2: self.r1,
            frame0: ContactFrame {
                n: -self.frame0.n,
                s: self.frame0.s,
                t: -self.frame0.t,
            },
            x1: self.x2,
            x2: self.x1,
            steps: self
                .steps
                .iter()
                .map(|s| PairStep {
                    x1: s.x2,
                    x2: s.x1,
                    v1: s.v2,
                    w1: s.w2,
                    v2: s.v1,
                    w2: s.w1,
                })
                .collect(),
            ..self.clone()
        }
    }

    fn last_positions(&self) -> (Vec3, Vec3) {
        match self.steps.last() {
            Some(s) => (s.x1, s.x2),
            None => (self.x1, self.x2),
        }
    }
}

/// The law's output at one step of a driven history.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Force on piece 2 \[N\].
    pub force: Vec3,
    /// Couple on piece 2 \[N m\].
    pub moment: Vec3,
    /// Strain energy after the step \[J\].
    pub energy: Real,
    /// Slip work of the step \[J\].
    pub slip_work: Real,
    /// Dashpot work of the step \[J\].
    pub dashpot_work: Real,
    /// Whether the contact was active.
    pub active: bool,
    /// Number of break events pushed during the step.
    pub events: usize,
    /// The contact frame used at the step.
    pub frame: ContactFrame,
}

/// Drive law `L` from `state` through the history `h` (see the module docs for the chain).
pub fn drive<L: ContactLaw>(
    params: &L::Params,
    state: &mut L::State,
    h: &PairHistory,
) -> (Vec<Sample>, Vec<BreakEvent>) {
    let mut frame = h.frame0;
    let mut events = Vec::new();
    let mut out = Vec::with_capacity(h.steps.len());
    for st in &h.steps {
        let d = st.x2 - st.x1;
        let dist = d.length();
        let n = d / dist;
        let gap = dist - h.r1 - h.r2;
        let xc = st.x1 + n * (h.r1 + 0.5 * gap);
        frame.update(n, 0.5 * (st.w1 + st.w2).dot(n) * h.dt);
        let p1 = PieceKinematics {
            x: st.x1,
            v: st.v1,
            w: st.w1,
        };
        let p2 = PieceKinematics {
            x: st.x2,
            v: st.v2,
            w: st.w2,
        };
        let k = relative_motion(&frame, xc, &p1, &p2, h.dt);
        let g = ContactGeometry {
            gap,
            point: xc,
            frame,
        };
        let before = events.len();
        let o = L::force(params, &g, &k, h.dt, state, &mut events);
        out.push(Sample {
            force: o.force,
            moment: o.moment,
            energy: L::strain_energy(params, state),
            slip_work: o.slip_work,
            dashpot_work: o.dashpot_work,
            active: o.active,
            events: events.len() - before,
            frame,
        });
    }
    (out, events)
}

/// A failed conformance check.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// Which check (`frame_invariance`, `rigid_rotation`, `swap_symmetry`, `determinism`).
    pub check: &'static str,
    /// Step index in the history.
    pub step: usize,
    /// Which quantity (`force`, `moment`, `energy`, `slip_work`, `dashpot_work`, `active`,
    /// `events`).
    pub quantity: &'static str,
    /// Expected value (scalars in `x`).
    pub expected: Vec3,
    /// Obtained value (scalars in `x`).
    pub got: Vec3,
    /// Error relative to the history's scale of the quantity.
    pub error: Real,
    /// Tolerance.
    pub tolerance: Real,
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: step {}: {} expected {:?}, got {:?} (relative error {:e} > {:e})",
            self.check,
            self.step,
            self.quantity,
            self.expected,
            self.got,
            self.error,
            self.tolerance
        )
    }
}

impl std::error::Error for Mismatch {}

/// Largest relative errors found by a passing check.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Report {
    /// Steps compared.
    pub steps: usize,
    /// Break events in the reference run.
    pub events: usize,
    /// Largest force error relative to the force scale.
    pub force_error: Real,
    /// Largest couple error relative to the moment scale.
    pub moment_error: Real,
    /// Largest energy/work error relative to the energy scale.
    pub energy_error: Real,
    /// Force scale: the largest `|F|` in the run (or `|M|/r_min` if larger).
    pub force_scale: Real,
    /// Moment scale: the largest `|M|` in the run (or `|F| r_min` if larger).
    pub moment_scale: Real,
}

struct Comparer {
    check: &'static str,
    tol: Real,
    fscale: Real,
    mscale: Real,
    escale: Real,
    report: Report,
}

impl Comparer {
    fn new(
        check: &'static str,
        tol: Real,
        reference: &[Sample],
        r_min: Real,
        events: usize,
    ) -> Self {
        let fmax = reference
            .iter()
            .map(|s| s.force.length())
            .fold(0.0, Real::max);
        let mmax = reference
            .iter()
            .map(|s| s.moment.length())
            .fold(0.0, Real::max);
        let emax = reference
            .iter()
            .map(|s| {
                s.energy
                    .abs()
                    .max(s.slip_work.abs())
                    .max(s.dashpot_work.abs())
            })
            .fold(0.0, Real::max);
        let fscale = fmax.max(mmax / r_min).max(Real::MIN_POSITIVE);
        let mscale = mmax.max(fmax * r_min).max(Real::MIN_POSITIVE);
        Comparer {
            check,
            tol,
            fscale,
            mscale,
            escale: emax.max(Real::MIN_POSITIVE),
            report: Report {
                steps: reference.len(),
                events,
                force_scale: fscale,
                moment_scale: mscale,
                ..Default::default()
            },
        }
    }

    fn vec(&mut self, step: usize, q: &'static str, exp: Vec3, got: Vec3) -> Result<(), Mismatch> {
        let (scale, slot) = if q == "force" {
            (self.fscale, &mut self.report.force_error)
        } else {
            (self.mscale, &mut self.report.moment_error)
        };
        let e = (got - exp).length() / scale;
        *slot = slot.max(e);
        if e.is_finite() && e <= self.tol {
            Ok(())
        } else {
            Err(self.mismatch(step, q, exp, got, e))
        }
    }

    fn scalar(
        &mut self,
        step: usize,
        q: &'static str,
        exp: Real,
        got: Real,
    ) -> Result<(), Mismatch> {
        let e = (got - exp).abs() / self.escale;
        self.report.energy_error = self.report.energy_error.max(e);
        if e.is_finite() && e <= self.tol {
            Ok(())
        } else {
            Err(self.mismatch(
                step,
                q,
                Vec3::new(exp, 0.0, 0.0),
                Vec3::new(got, 0.0, 0.0),
                e,
            ))
        }
    }

    fn exact(&self, step: usize, q: &'static str, exp: Real, got: Real) -> Result<(), Mismatch> {
        if exp == got {
            Ok(())
        } else {
            Err(self.mismatch(
                step,
                q,
                Vec3::new(exp, 0.0, 0.0),
                Vec3::new(got, 0.0, 0.0),
                Real::INFINITY,
            ))
        }
    }

    fn mismatch(
        &self,
        step: usize,
        q: &'static str,
        expected: Vec3,
        got: Vec3,
        error: Real,
    ) -> Mismatch {
        Mismatch {
            check: self.check,
            step,
            quantity: q,
            expected,
            got,
            error,
            tolerance: self.tol,
        }
    }

    /// Compare `got` with the reference mapped by `f` (vectors) at every step.
    fn run(
        &mut self,
        reference: &[Sample],
        got: &[Sample],
        f: impl Fn(Vec3) -> Vec3,
    ) -> Result<Report, Mismatch> {
        for (i, (a, b)) in reference.iter().zip(got).enumerate() {
            self.exact(i, "events", a.events as Real, b.events as Real)?;
            self.exact(i, "active", a.active as u8 as Real, b.active as u8 as Real)?;
            self.vec(i, "force", f(a.force), b.force)?;
            self.vec(i, "moment", f(a.moment), b.moment)?;
            self.scalar(i, "energy", a.energy, b.energy)?;
            self.scalar(i, "slip_work", a.slip_work, b.slip_work)?;
            self.scalar(i, "dashpot_work", a.dashpot_work, b.dashpot_work)?;
        }
        Ok(self.report)
    }
}

/// Frame invariance: the history rotated rigidly by `q` must give `q F`, `q M`, and the same
/// scalars and breaks, to `tol` relative to the run's force/moment/energy scales.
pub fn check_frame_invariance<L: ContactLaw>(
    params: &L::Params,
    new_state: impl Fn() -> L::State,
    h: &PairHistory,
    q: Quat,
    tol: Real,
) -> Result<Report, Mismatch> {
    let (a, ev) = drive::<L>(params, &mut new_state(), h);
    let (b, _) = drive::<L>(params, &mut new_state(), &h.rotated(q));
    Comparer::new("frame_invariance", tol, &a, h.r1.min(h.r2), ev.len()).run(&a, &b, |v| q * v)
}

/// Piece-swap symmetry: the history with pieces 1 and 2 exchanged must give `−F`, `−M`, and the
/// same scalars and breaks. `new_state` must build the state as seen from either side (laws here
/// start symmetric).
pub fn check_swap_symmetry<L: ContactLaw>(
    params: &L::Params,
    new_state: impl Fn() -> L::State,
    h: &PairHistory,
    tol: Real,
) -> Result<Report, Mismatch> {
    let (a, ev) = drive::<L>(params, &mut new_state(), h);
    let (b, _) = drive::<L>(params, &mut new_state(), &h.swapped());
    Comparer::new("swap_symmetry", tol, &a, h.r1.min(h.r2), ev.len()).run(&a, &b, |v| -v)
}

/// Objectivity: run `h`, then rotate the loaded pair rigidly with `omega` for `steps` steps;
/// the output must be the loaded output rotated by `R(Ω steps dt)`, with unchanged energy and no
/// breaks or slip.
pub fn check_rigid_rotation<L: ContactLaw>(
    params: &L::Params,
    new_state: impl Fn() -> L::State,
    h: &PairHistory,
    omega: Vec3,
    steps: usize,
    tol: Real,
) -> Result<Report, Mismatch> {
    let loaded = h.steps.len();
    let full = h.clone().then_rigid_rotation(omega, steps);
    let (a, ev) = drive::<L>(params, &mut new_state(), &full);
    let mut c = Comparer::new(
        "rigid_rotation",
        tol,
        &a[..loaded],
        h.r1.min(h.r2),
        ev.len(),
    );
    let last = a[loaded - 1];
    for (k, s) in a[loaded..].iter().enumerate() {
        let q = Quat::from_scaled_axis(omega * (h.dt * (k + 1) as Real));
        let i = loaded + k;
        c.exact(i, "events", 0.0, s.events as Real)?;
        c.vec(i, "force", q * last.force, s.force)?;
        c.vec(i, "moment", q * last.moment, s.moment)?;
        c.scalar(i, "energy", last.energy, s.energy)?;
        c.scalar(i, "slip_work", 0.0, s.slip_work)?;
    }
    Ok(c.report)
}

/// Determinism: two runs from fresh states must be bit-identical.
pub fn check_determinism<L: ContactLaw>(
    params: &L::Params,
    new_state: impl Fn() -> L::State,
    h: &PairHistory,
) -> Result<Report, Mismatch> {
    let (a, ev) = drive::<L>(params, &mut new_state(), h);
    let (b, _) = drive::<L>(params, &mut new_state(), h);
    Comparer::new("determinism", 0.0, &a, h.r1.min(h.r2), ev.len()).run(&a, &b, |v| v)
}

/// All four checks with the tolerances `tol` (frame invariance, swap, determinism is exact) and
/// `rigid_tol` (objectivity under a rigid rotation of 0.3 rad about an oblique axis in
/// `h.steps.len()/4` steps, plus at least 50).
pub fn check_all<L: ContactLaw>(
    params: &L::Params,
    new_state: impl Fn() -> L::State,
    h: &PairHistory,
    tol: Real,
    rigid_tol: Real,
) -> Result<[Report; 4], Mismatch> {
    let q = Quat::from_scaled_axis(Vec3::new(0.7, -1.9, 2.4));
    let a = check_frame_invariance::<L>(params, &new_state, h, q, tol)?;
    let b = check_swap_symmetry::<L>(params, &new_state, h, tol)?;
    let steps = (h.steps.len() / 4).max(50);
    let omega = Vec3::new(0.4, 0.25, -0.8).normalize() * (0.3 / (steps as Real * h.dt));
    let c = check_rigid_rotation::<L>(params, &new_state, h, omega, steps, rigid_tol)?;
    let d = check_determinism::<L>(params, &new_state, h)?;
    Ok([a, b, c, d])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flat_joint::{FlatJoint, FlatJointParams, FlatJointState, Microstructure};
    use crate::linear::{Linear, LinearParams, LinearState};
    use crate::parallel_bond::{BondStrength, ParallelBond, ParallelBondParams, ParallelBondState};
    use gtm_core::contact::{LawOutput, RelativeMotion};

    const R1: Real = 1e-3;
    const R2: Real = 1.3e-3;
    const TOL: Real = 1e-10;
    const RIGID_TOL: Real = 1e-7;

    fn history() -> PairHistory {
        PairHistory::standard(R1, R2, 1e-7, 1e-4, 200, 1e-7)
    }

    fn linear() -> LinearParams {
        LinearParams::new(1e6, 4e5, 0.4, 0.1, 0.1, 1e-5)
    }

    fn show(r: Result<[Report; 4], Mismatch>) -> [Report; 4] {
        match r {
            Ok(x) => x,
            Err(m) => panic!("{m}"),
        }
    }

    #[test]
    fn history_is_consistent() {
        let h = history();
        assert_eq!(h.steps.len(), 1000);
        // The last phase is rigid: zero relative motion.
        let (a, _) = drive::<Linear>(&linear(), &mut LinearState::default(), &h);
        assert!(a.iter().all(|s| s.active));
        let sw = h.swapped().swapped();
        assert_eq!(sw, h);
        // Rigid steps give zero increments (to rounding).
        let st = h.steps[999];
        let f = ContactFrame::from_normal((st.x2 - st.x1).normalize());
        let d = st.x2 - st.x1;
        let n = d.normalize();
        let xc = st.x1 + n * (R1 + 0.5 * (d.length() - R1 - R2));
        let p = |x, v, w| PieceKinematics { x, v, w };
        let k = relative_motion(
            &f,
            xc,
            &p(st.x1, st.v1, st.w1),
            &p(st.x2, st.v2, st.w2),
            h.dt,
        );
        assert!(k.dn.abs() < 1e-20 && k.ds.length() < 1e-20);
        assert!(k.dtwist.abs() < 1e-18 && k.dbend.length() < 1e-18);
    }

    #[test]
    fn linear_conforms() {
        let r = show(check_all::<Linear>(
            &linear(),
            LinearState::default,
            &history(),
            TOL,
            RIGID_TOL,
        ));
        assert!(r[0].force_scale > 0.0);
    }

    #[test]
    fn parallel_bond_conforms_intact_and_breaking() {
        let strong = BondStrength::new(1e12, 1e12, 0.5).unwrap();
        let p = ParallelBondParams::ball_ball(
            linear(),
            &crate::parallel_bond::ParallelBondProperties {
                modulus_pa: 30e9,
                stiffness_ratio: 2.0,
                radius_multiplier: 1.0,
                moment_factor: 1.0,
                strength: strong,
            },
            R1,
            R2,
        )
        .unwrap();
        let new = || ParallelBondState::bonded(LinearState::default());
        let r = show(check_all::<ParallelBond>(
            &p,
            new,
            &history(),
            TOL,
            RIGID_TOL,
        ));
        assert_eq!(r[0].events, 0);
        assert!(r[0].moment_scale > 0.0);
        // Weak enough to break during the bending phase.
        let weak = BondStrength::new(2e6, 4e6, 0.5).unwrap();
        let p = ParallelBondParams {
            strength: weak,
            ..p
        };
        let r = show(check_all::<ParallelBond>(
            &p,
            new,
            &history(),
            TOL,
            RIGID_TOL,
        ));
        assert_eq!(r[0].events, 1);
    }

    #[test]
    fn flat_joint_conforms_bonded_damaged_and_slit() {
        let strong = BondStrength::new(1e12, 1e12, 0.5).unwrap();
        for (nr, nal) in [(1, 3), (2, 4), (1, 1)] {
            let p = FlatJointParams::ball_ball(
                &crate::flat_joint::FlatJointProperties {
                    modulus_pa: 30e9,
                    stiffness_ratio: 2.0,
                    radius_multiplier: 1.0,
                    friction: 0.5,
                    strength: strong,
                    radial_elements: nr,
                    circumferential_elements: nal,
                    microstructure: Microstructure::Bonded,
                },
                R1,
                R2,
            )
            .unwrap();
            let new = || FlatJointState::install(&p);
            show(check_all::<FlatJoint>(&p, new, &history(), TOL, RIGID_TOL));
            // Partial damage: some but not all elements break.
            let weak = BondStrength::new(4e5, 1e6, 0.5).unwrap();
            let mut pw = p.clone();
            pw.strength = weak;
            let neww = || FlatJointState::install(&pw);
            let r = show(check_all::<FlatJoint>(
                &pw,
                neww,
                &history(),
                TOL,
                RIGID_TOL,
            ));
            // (1×1: the only centroid is the disc centre, which stays compressed here.)
            if nal > 1 {
                assert!(r[0].events > 0, "{nr}×{nal}: no break");
                assert!(r[0].events < p.elements().len(), "{nr}×{nal}: not partial");
            }
            // Slit: frictional, partly open while rocking (exercises the clipped integration).
            let ps = p.with_microstructure(Microstructure::Slit).unwrap();
            let news = || FlatJointState::install(&ps);
            let r = show(check_all::<FlatJoint>(
                &ps,
                news,
                &history(),
                TOL,
                RIGID_TOL,
            ));
            assert!(r[0].force_scale > 0.0);
            // The history does rock the slit interface partly open: replay it through
            // `drive` one prefix at a time and inspect the state at each step.
            let h = history();
            let mut partly_open = false;
            for len in (10..=h.steps.len()).step_by(10) {
                let mut st = news();
                let prefix = PairHistory {
                    steps: h.steps[..len].to_vec(),
                    ..h.clone()
                };
                drive::<FlatJoint>(&ps, &mut st, &prefix);
                let (q0, qv) = (-st.gap, gtm_core::Vec2::new(st.bend.y, -st.bend.x));
                partly_open |= ps.elements().iter().any(|e| {
                    let (lo, hi) = e.field_range(q0, qv);
                    lo < 0.0 && hi > 0.0
                });
            }
            assert!(partly_open, "{nr}×{nal}: never partly open");
        }
    }

    /// A law that stores its shear force in global components is not frame invariant; the
    /// harness must catch it (a check on the checker).
    #[test]
    fn harness_catches_a_non_objective_law() {
        struct Global;
        impl ContactLaw for Global {
            const NAME: &'static str = "global";
            type Params = ();
            type State = (f64, f64, f64);
            fn force(
                _p: &(),
                g: &ContactGeometry,
                k: &RelativeMotion,
                _dt: Real,
                s: &mut (f64, f64, f64),
                _e: &mut Vec<BreakEvent>,
            ) -> LawOutput {
                // Wrong: accumulates the global shear displacement without co-rotation.
                let du = g.frame.from_plane(k.ds);
                s.0 -= 1e6 * du.x;
                s.1 -= 1e6 * du.y;
                s.2 -= 1e6 * du.z;
                LawOutput {
                    force: Vec3::new(s.0, s.1, s.2) + g.frame.n * (-1e6 * g.gap).max(0.0),
                    active: true,
                    ..Default::default()
                }
            }
            fn stiffness(_p: &(), _s: &Self::State) -> gtm_core::contact::TimestepStiffness {
                Default::default()
            }
            fn strain_energy(_p: &(), _s: &Self::State) -> Real {
                0.0
            }
            fn is_bonded(_p: &(), _s: &Self::State) -> bool {
                false
            }
        }
        let h = history();
        // A rotated copy is fine (the stored vector rotates with the inputs) ...
        assert!(check_frame_invariance::<Global>(
            &(),
            Default::default,
            &h,
            Quat::from_rotation_x(1.0),
            TOL
        )
        .is_ok());
        // ... but a rigid rotation of the loaded pair is not.
        let omega = Vec3::new(0.0, 0.0, 0.3 / (100.0 * h.dt));
        let e = check_rigid_rotation::<Global>(&(), Default::default, &h, omega, 100, RIGID_TOL)
            .unwrap_err();
        assert_eq!(e.quantity, "force");
        // And a law that forgets to negate on the swapped side fails the swap check.
        struct OneSided;
        impl ContactLaw for OneSided {
            const NAME: &'static str = "one_sided";
            type Params = ();
            type State = ();
            fn force(
                _p: &(),
                g: &ContactGeometry,
                _k: &RelativeMotion,
                _dt: Real,
                _s: &mut (),
                _e: &mut Vec<BreakEvent>,
            ) -> LawOutput {
                // Wrong: a force fixed in global space, not along the contact normal.
                LawOutput {
                    force: Vec3::X * (-1e6 * g.gap).max(0.0),
                    active: true,
                    ..Default::default()
                }
            }
            fn stiffness(_p: &(), _s: &()) -> gtm_core::contact::TimestepStiffness {
                Default::default()
            }
            fn strain_energy(_p: &(), _s: &()) -> Real {
                0.0
            }
            fn is_bonded(_p: &(), _s: &()) -> bool {
                false
            }
        }
        assert!(check_swap_symmetry::<OneSided>(&(), Default::default, &h, TOL).is_err());
        assert!(check_frame_invariance::<OneSided>(
            &(),
            Default::default,
            &h,
            Quat::from_rotation_y(0.5),
            TOL
        )
        .is_err());
    }
}
