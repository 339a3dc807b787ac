//! The flat-joint model (PFC `flatjoint`, FJM; docs/physics.md §3), 3D.
//!
//! A finite-size, linear elastic interface of radius `R̄` in the contact plane, discretised into
//! `N_r × N_α` elements that are each bonded or frictional and that break independently, so that
//! the interface can be partially damaged (Potyondy 2012, 2013, 2015). Zhao et al. (2021) use
//! `N_r = 1`, `N_α = 3`; any `N_r ≥ 1`, `N_α ≥ 1` is accepted.
//!
//! # Geometry
//! `R̄ = λ min(R1, R2)` (ball–ball) or `λ R_ball` (ball–wall). Element `(i, j)`, `i < N_r`,
//! `j < N_α`, has index `i N_α + j` and spans `r ∈ [i ΔR, (i+1) ΔR]`, `α ∈ [j Δα, (j+1) Δα]`,
//! `ΔR = R̄/N_r`, `Δα = 2π/N_α`, with `α` measured from the frame axis `s` towards `t`. Its area
//! is `A = ½ Δα (r_o² − r_i²)` and its centroid lies on the mid-angle at
//! `r̂ = (2/3)(r_o³ − r_i³)/(r_o² − r_i²) · sin(Δα/2)/(Δα/2)` (1×3: `A = πR̄²/3`,
//! `r̂ = 0.5513 R̄`). Disc totals (time step): `A = πR̄²`, `I = πR̄⁴/4`, `J = πR̄⁴/2`.
//!
//! # Kinematics (local frame)
//! `g_s ← g_s + Δδn`, `θ_b ← θ_b + Δθ_b`. Gap at an in-plane point `x = (x_s, x_t)`:
//! `g(x) = g_s + (θ_b × x)·n = g_s + θ_s x_t − θ_t x_s`. Element shear increment at its centroid:
//! `Δu_s^(e) = Δu_s + Δθ_t (n × x^(e))`, `n × x = (−x_t, x_s)`.
//!
//! # Element forces
//! Pressure `p(x) = −k_n g(x)` (compression-positive). A bonded element carries `p` over its whole
//! area (tension too); an unbonded element carries only `max(0, p)`, i.e. only its closed part.
//! `F_n^(e) = ∫ p dA`; the bending moment is `∫ (x × p n) dA = ∫ p (x_t, −x_s) dA` about the
//! interface centre, which equals `x^(e) × F_n^(e) n + M_b^(e)` with `M_b^(e)` the moment about
//! the element centroid. Shear: `F_s^(e) ← F_s^(e) − k_s A^(e) Δu_s^(e)`.
//!
//! # Strength (at the centroid, tension-positive)
//! `σ^(e) = −F_n^(e)/A^(e)` (for a bonded element this is `k_n g(x^(e))`, the centroid value of
//! its linear stress field) and `τ^(e) = |F_s^(e)|/A^(e)`. Tension first: `σ^(e) > σc` breaks it in
//! tension; otherwise `τ^(e) > c − σ^(e) tan φ` breaks it in shear. Each break pushes one
//! [`BreakEvent`] (element index, offset = centroid in `(s, t)`, size `√(A^(e)/π)`, `σ`, `τ`, the
//! strength exceeded, the element's strain energy just before the break). A broken element is at
//! once treated with the unbonded rule in the same step. No moment-contribution factor, no
//! compressive failure.
//!
//! Unbonded element: `F_n^(e) ≤ 0 ⇒ F_s^(e) = 0`, otherwise `|F_s^(e)| ≤ μ F_n^(e)` (slip).
//!
//! # Resultants on piece 2, about the interface centre (applied at `x_c` by the simulation)
//! `F = Σ (F_n^(e) n + F_s^(e))`, `M = Σ x^(e) × F_s^(e) + Σ ∫ x × p n dA`: the first sum is the
//! twist (along `n`), the second the bending (in-plane). A fully broken interface still carries
//! compression, friction and a rocking moment over its closed area.
//!
//! # Energy and time step
//! Strain energy: `Σ_e [∫ p²/(2 k_n) dA + |F_s^(e)|²/(2 k_s A^(e))]` over the bonded elements and
//! the closed parts of the unbonded ones. Timestep stiffness: `(k_n A, k_s A)` translational,
//! `(k_s J, k_n I)` rotational with the disc totals, whatever the damage.
//!
//! # Which discrete quantities equal the continuous disc ones
//! Exactly (to rounding), for every `N_r × N_α` layout of bonded elements: the normal stiffness
//! `Σ k_n A^(e) = k_n A`, the shear stiffness `Σ k_s A^(e) = k_s A`, the bending stiffness
//! `k_n I` (each element's linear pressure field is integrated exactly with its second moments,
//! whose sum is the disc's `I`), and the absence of coupling between them (`Σ A^(e) x^(e) = 0`).
//! **Not** equal: the twisting stiffness. Each element carries a uniform shear force driven by its
//! centroid displacement, so `M_t = −k_s θ_t Σ A^(e) |x^(e)|²` =: `−k_s J_d θ_t`
//! ([`FlatJointParams::twist_inertia`]), and `J_d = Σ_rings π (r_o² − r_i²) r̂²` is smaller than
//! `J = πR̄⁴/2` (it lacks each element's own polar moment): 1×3 gives `J_d = 0.608 J`, and a
//! layout with `N_α = 1` has `J_d = 0` (all centroids at the centre: no twist resistance). The
//! time step still uses `J` (conservative).
//!
//! # Design choices (docs/physics.md §8 open points)
//!
//! *Initial gap g_0.* At installation the surface gap is `g_s = g_0` with `g_0 = 0` for the
//! bonded and slit microstructures and the user's `g_0 > 0` for the gapped one, whatever the
//! sphere overlap at that moment: the interface starts stress-free, as bonds do. The FJ never
//! reads the geometric gap `g_c` afterwards; `g_s` is carried incrementally by `Δδn`. (PFC might
//! instead start from `g_0 = g_c`; only a comparison with PFC output can settle it.)
//!
//! *Equal-width rings.* The `N_r` rings have equal radial width `ΔR = R̄/N_r` (not equal area), so
//! outer elements are larger; with `N_r = 1` the choice does not matter.
//!
//! *Element pattern fixed in the carried contact frame.* Sector angles are measured from the
//! contact frame axis `s`, and the frame is carried by the simulation (minimal rotation plus the
//! mean spin `½(ω1 + ω2)·n Δt`, docs/physics.md §0). The pattern therefore co-rotates with the mean
//! spin of the two pieces, not with either piece; the relative twist enters only through the
//! element shear increments. There is no separately stored twist angle (PFC lists none).
//!
//! *Partial-closure integration.* Normal force and moment of a partly closed unbonded element are
//! computed **exactly**, not by quadrature: the annular sector is clipped against the closed
//! half-plane `g(x) ≤ 0` and the area moments (order 0, 1, 2) of the clipped region are evaluated
//! in closed form with Green's theorem over its boundary (outer and inner arcs, radial edges and the
//! chord `g = 0`; arcs by trigonometric antiderivatives, straight edges by 2-point Gauss–Legendre,
//! exact for the cubic integrands). The pressure being linear, these moments give `F_n`, the
//! moment and the strain energy exactly. A fully closed element uses its precomputed moments; a
//! fully open one carries nothing.
//!
//! *Post-shear-break reset.* PFC 7 with residual mode `M_r = 0`: the element shear force is set to
//! zero when the element breaks in shear ("shear stress drops to zero") and rebuilds incrementally
//! under friction. Residual cohesion (`M_r = 1`) is not implemented. Element states use the
//! `pb_state` codes of [`BondState`] (0 never bonded, 1 tension, 2 shear, 3 bonded); PFC's own
//! `fj_state`/`fj_mtype` numbering is not reproduced.
//!
//! *Deformability length.* `k_n = E*/L`, `k_s = k_n/κ*` with `L = R1 + R2` (ball–ball) or
//! `L = R_ball` (ball–wall), as for the parallel bond; `k_n`, `k_s` are per unit area \[Pa/m\].

use crate::parallel_bond::{BondState, BondStrength};
use gtm_core::contact::{
    BreakEvent, BreakMode, ContactGeometry, ContactLaw, LawOutput, RelativeMotion,
    TimestepStiffness,
};
use gtm_core::error::{require_non_negative, require_positive, Result};
use gtm_core::{GtmError, Real, Vec2};
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;
use std::f64::consts::{PI, TAU};
use std::sync::{Arc, Mutex};

/// Microstructural type of a flat-jointed contact at installation (docs/physics.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum Microstructure {
    /// B: all elements bonded, `g_0 = 0`.
    #[default]
    Bonded,
    /// G: all elements unbonded, initial surface gap `g_0 > 0` \[m\] (open at the start).
    Gapped {
        /// Initial surface gap \[m\].
        g0: Real,
    },
    /// S: all elements unbonded, `g_0 = 0` (touching, frictional).
    Slit,
}

impl Microstructure {
    /// Surface gap at installation, `g_0`.
    pub fn initial_gap(&self) -> Real {
        match *self {
            Microstructure::Gapped { g0 } => g0,
            _ => 0.0,
        }
    }

    /// Whether the elements start bonded.
    pub fn initially_bonded(&self) -> bool {
        matches!(self, Microstructure::Bonded)
    }
}

/// Area moments of a plane region about the interface centre, in local `(s, t)` coordinates:
/// `m0 = ∫ dA`, `ms = ∫ x_s dA`, `mt = ∫ x_t dA`, `mss = ∫ x_s² dA`, `mst = ∫ x_s x_t dA`,
/// `mtt = ∫ x_t² dA`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Moments {
    /// `∫ dA` \[m²\].
    pub m0: Real,
    /// `∫ x_s dA` \[m³\].
    pub ms: Real,
    /// `∫ x_t dA` \[m³\].
    pub mt: Real,
    /// `∫ x_s² dA` \[m⁴\].
    pub mss: Real,
    /// `∫ x_s x_t dA` \[m⁴\].
    pub mst: Real,
    /// `∫ x_t² dA` \[m⁴\].
    pub mtt: Real,
}

impl Moments {
    /// `∫ q dA` for the linear field `q(x) = q0 + qv·x`.
    #[inline]
    pub fn integrate_linear(&self, q0: Real, qv: Vec2) -> Real {
        q0 * self.m0 + qv.x * self.ms + qv.y * self.mt
    }

    /// `∫ q (x_t, −x_s) dA`, i.e. the in-plane components of `∫ x × q n dA`.
    #[inline]
    pub fn integrate_couple(&self, q0: Real, qv: Vec2) -> Vec2 {
        Vec2::new(
            q0 * self.mt + qv.x * self.mst + qv.y * self.mtt,
            -(q0 * self.ms + qv.x * self.mss + qv.y * self.mst),
        )
    }

    /// `∫ q² dA`.
    #[inline]
    pub fn integrate_square(&self, q0: Real, qv: Vec2) -> Real {
        q0 * q0 * self.m0
            + 2.0 * q0 * (qv.x * self.ms + qv.y * self.mt)
            + qv.x * qv.x * self.mss
            + 2.0 * qv.x * qv.y * self.mst
            + qv.y * qv.y * self.mtt
    }

    /// The moments of the region scaled by `R̄` about the centre: `m0 R̄²`, `(ms, mt) R̄³`,
    /// `(mss, mst, mtt) R̄⁴`, given `r2 = R̄²`, `r3 = R̄³`, `r4 = R̄⁴`.
    #[inline(always)]
    pub fn scaled(&self, r2: Real, r3: Real, r4: Real) -> Moments {
        Moments {
            m0: self.m0 * r2,
            ms: self.ms * r3,
            mt: self.mt * r3,
            mss: self.mss * r4,
            mst: self.mst * r4,
            mtt: self.mtt * r4,
        }
    }

    #[inline]
    fn add(&mut self, o: &[Real; 6]) {
        self.m0 += o[0];
        self.ms += o[1];
        self.mt += o[2];
        self.mss += o[3];
        self.mst += o[4];
        self.mtt += o[5];
    }
}

/// Geometry of one element (an annular sector), in the local `(s, t)` frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ElementGeometry {
    /// Ring index `i` (0 innermost).
    pub ring: u16,
    /// Sector index `j` (0 starts at the axis `s`).
    pub sector: u16,
    /// Inner radius `r_i` \[m\].
    pub r_in: Real,
    /// Outer radius `r_o` \[m\].
    pub r_out: Real,
    /// Start angle `α0` from `s` \[rad\].
    pub alpha0: Real,
    /// End angle `α1` \[rad\].
    pub alpha1: Real,
    /// Unit vector at `α0`.
    pub e0: Vec2,
    /// Unit vector at `α1`.
    pub e1: Vec2,
    /// Whether the element is a full ring (`N_α = 1`, no radial edges).
    pub full_ring: bool,
    /// Area `A^(e)` \[m²\].
    pub area: Real,
    /// Centroid `x^(e)` \[m\].
    pub centroid: Vec2,
    /// Area moments about the interface centre.
    pub moments: Moments,
}

impl ElementGeometry {
    /// The annular sector `r ∈ [r_in, r_out]`, `α ∈ [alpha0, alpha1]` (`alpha1 − alpha0 ∈ (0, 2π]`),
    /// with moments in closed form:
    /// `m0 = Δα (r_o² − r_i²)/2`,
    /// `(ms, mt) = (r_o³ − r_i³)/3 · (sin α1 − sin α0, cos α0 − cos α1)`,
    /// `mss = (r_o⁴ − r_i⁴)/4 · [α/2 + sin 2α/4]`, `mtt = (r_o⁴ − r_i⁴)/4 · [α/2 − sin 2α/4]`,
    /// `mst = (r_o⁴ − r_i⁴)/4 · [sin²α/2]`, brackets evaluated from `α0` to `α1`.
    pub fn annular_sector(
        ring: u16,
        sector: u16,
        r_in: Real,
        r_out: Real,
        alpha0: Real,
        alpha1: Real,
    ) -> Self {
        let da = alpha1 - alpha0;
        let full_ring = da >= TAU * (1.0 - 1e-12);
        let (s0, c0) = alpha0.sin_cos();
        let (s1, c1) = alpha1.sin_cos();
        let (s0, c0, s1, c1) = if full_ring {
            (0.0, 1.0, 0.0, 1.0)
        } else {
            (s0, c0, s1, c1)
        };
        let d2 = r_out * r_out - r_in * r_in;
        let d3 = (r_out.powi(3) - r_in.powi(3)) / 3.0;
        let d4 = (r_out.powi(4) - r_in.powi(4)) / 4.0;
        let m0 = 0.5 * da * d2;
        let (ss0, ss1) = ((2.0 * alpha0).sin(), (2.0 * alpha1).sin());
        let (ss0, ss1) = if full_ring { (0.0, 0.0) } else { (ss0, ss1) };
        let moments = Moments {
            m0,
            ms: d3 * (s1 - s0),
            mt: d3 * (c0 - c1),
            mss: d4 * (0.5 * da + 0.25 * (ss1 - ss0)),
            mst: d4 * 0.5 * (s1 * s1 - s0 * s0),
            mtt: d4 * (0.5 * da - 0.25 * (ss1 - ss0)),
        };
        ElementGeometry {
            ring,
            sector,
            r_in,
            r_out,
            alpha0,
            alpha1,
            e0: Vec2::new(c0, s0),
            e1: Vec2::new(c1, s1),
            full_ring,
            area: m0,
            centroid: Vec2::new(moments.ms, moments.mt) / m0,
            moments,
        }
    }

    /// The same element of an interface `r` times larger: radii and centroid `× r`, area `× r²`,
    /// moments as [`Moments::scaled`]; angles unchanged.
    pub fn scaled(&self, r: Real) -> ElementGeometry {
        let r2 = r * r;
        ElementGeometry {
            r_in: self.r_in * r,
            r_out: self.r_out * r,
            area: self.area * r2,
            centroid: self.centroid * r,
            moments: self.moments.scaled(r2, r2 * r, r2 * r2),
            ..*self
        }
    }

    /// Whether the direction `u` lies within the sector's angular range.
    #[inline]
    fn in_sector(&self, u: Vec2) -> bool {
        self.full_ring || (self.e0.perp_dot(u) >= 0.0 && u.perp_dot(self.e1) >= 0.0)
    }

    /// Whether the point `x` lies in the element.
    #[inline]
    pub fn contains(&self, x: Vec2) -> bool {
        let r2 = x.length_squared();
        r2 >= self.r_in * self.r_in && r2 <= self.r_out * self.r_out && self.in_sector(x)
    }

    /// Minimum and maximum of `q0 + qv·x` over the element (exact: a linear field on an annular
    /// sector takes its extremes at the corners or on the arcs along `±qv`).
    pub fn field_range(&self, q0: Real, qv: Vec2) -> (Real, Real) {
        let mut lo = Real::INFINITY;
        let mut hi = Real::NEG_INFINITY;
        let mut eval = |x: Vec2| {
            let q = q0 + qv.dot(x);
            lo = lo.min(q);
            hi = hi.max(q);
        };
        if !self.full_ring {
            eval(self.e0 * self.r_in);
            eval(self.e1 * self.r_in);
            eval(self.e0 * self.r_out);
            eval(self.e1 * self.r_out);
        } else {
            eval(Vec2::new(self.r_out, 0.0));
        }
        let qn = qv.length();
        if qn > 0.0 {
            let u = qv / qn;
            for d in [u, -u] {
                if self.in_sector(d) {
                    eval(d * self.r_out);
                    eval(d * self.r_in);
                }
            }
        }
        (lo, hi)
    }

    /// Area moments of the part of the element where `q0 + qv·x ≥ 0`, exactly.
    ///
    /// The region is the annular sector clipped by a half-plane. Its moments are
    /// `∮ P dy` over its counter-clockwise boundary with `∂P/∂x` = 1, x, y, x², xy, y²
    /// (`P` = x, x²/2, xy, x³/3, x²y/2, xy²), summed over the clipped outer arc, radial edges,
    /// inner arc and the chord `q = 0` inside the element.
    pub fn clipped_moments(&self, q0: Real, qv: Vec2) -> Moments {
        let (lo, hi) = self.field_range(q0, qv);
        if lo >= 0.0 {
            return self.moments;
        }
        if hi <= 0.0 {
            return Moments::default();
        }
        let mut acc = Moments::default();
        let qn = qv.length();
        // Boundary of the sector, counter-clockwise, each piece clipped to q ≥ 0.
        clip_arc(&mut acc, self.r_out, self.alpha0, self.alpha1, q0, qv, qn);
        if !self.full_ring {
            clip_radial(&mut acc, self.e1, self.r_out, self.r_in, q0, qv);
        }
        if self.r_in > 0.0 {
            clip_arc(&mut acc, self.r_in, self.alpha1, self.alpha0, q0, qv, qn);
        }
        if !self.full_ring {
            clip_radial(&mut acc, self.e0, self.r_in, self.r_out, q0, qv);
        }
        // The chord q = 0, traversed with the closed side (increasing q) on its left.
        let x0 = qv * (-q0 / (qn * qn));
        let d = Vec2::new(qv.y, -qv.x) / qn;
        let h2 = x0.length_squared();
        let ro2 = self.r_out * self.r_out;
        if h2 >= ro2 {
            return acc;
        }
        let to = (ro2 - h2).sqrt();
        let mut taus = [0.0; 6];
        let mut m = 0;
        let mut push = |t: Real| {
            taus[m] = t;
            m += 1;
        };
        push(-to);
        push(to);
        let ri2 = self.r_in * self.r_in;
        if h2 < ri2 {
            let ti = (ri2 - h2).sqrt();
            push(-ti);
            push(ti);
        }
        if !self.full_ring {
            for e in [self.e0, self.e1] {
                let den = d.perp_dot(e);
                if den != 0.0 {
                    let t = -x0.perp_dot(e) / den;
                    if t > -to && t < to {
                        push(t);
                    }
                }
            }
        }
        let taus = &mut taus[..m];
        taus.sort_by(|a, b| a.total_cmp(b));
        for w in taus.windows(2) {
            let (ta, tb) = (w[0], w[1]);
            if tb > ta && self.contains(x0 + d * (0.5 * (ta + tb))) {
                segment(&mut acc, x0 + d * ta, x0 + d * tb);
            }
        }
        acc
    }
}

/// Green's-theorem contribution of the straight segment `p0 → p1` (exact: the integrands are at
/// most cubic along the segment and 2-point Gauss–Legendre is exact to degree 3).
fn segment(acc: &mut Moments, p0: Vec2, p1: Vec2) {
    let dy = p1.y - p0.y;
    if dy == 0.0 {
        return;
    }
    const G: Real = 0.288_675_134_594_812_9; // 1/(2√3)
    let w = 0.5 * dy;
    let mut o = [0.0; 6];
    for tau in [0.5 - G, 0.5 + G] {
        let p = p0 + (p1 - p0) * tau;
        let (x, y) = (p.x, p.y);
        o[0] += w * x;
        o[1] += w * 0.5 * x * x;
        o[2] += w * x * y;
        o[3] += w * x * x * x / 3.0;
        o[4] += w * 0.5 * x * x * y;
        o[5] += w * x * y * y;
    }
    acc.add(&o);
}

/// Antiderivatives in `α` of the Green integrands on an arc of radius `rho`
/// (`x = ρ cos α`, `y = ρ sin α`, `dy = ρ cos α dα`).
fn arc_antiderivative(rho: Real, a: Real) -> [Real; 6] {
    let (s, c) = a.sin_cos();
    let s2 = (2.0 * a).sin();
    let s4 = (4.0 * a).sin();
    let r2 = rho * rho;
    let r3 = r2 * rho;
    let r4 = r2 * r2;
    [
        r2 * (0.5 * a + 0.25 * s2),
        0.5 * r3 * (s - s * s * s / 3.0),
        -r3 * c * c * c / 3.0,
        r4 / 3.0 * (0.375 * a + 0.25 * s2 + s4 / 32.0),
        -r4 * c * c * c * c / 8.0,
        r4 * (a / 8.0 - s4 / 32.0),
    ]
}

/// Green's-theorem contribution of the arc of radius `rho` from angle `a` to `b` (either way).
fn arc(acc: &mut Moments, rho: Real, a: Real, b: Real) {
    let fa = arc_antiderivative(rho, a);
    let fb = arc_antiderivative(rho, b);
    let mut o = [0.0; 6];
    for k in 0..6 {
        o[k] = fb[k] - fa[k];
    }
    acc.add(&o);
}

/// The arc of radius `rho` from `from` to `to`, clipped to `q0 + qv·x ≥ 0`.
fn clip_arc(acc: &mut Moments, rho: Real, from: Real, to: Real, q0: Real, qv: Vec2, qn: Real) {
    // q = q0 + ρ |qv| cos(α − ψ) ≥ 0  ⇔  cos(α − ψ) ≥ c.
    let c = -q0 / (rho * qn);
    if c <= -1.0 {
        arc(acc, rho, from, to);
        return;
    }
    if c >= 1.0 {
        return;
    }
    let psi = qv.y.atan2(qv.x);
    let w = c.acos();
    let (lo, hi) = if from <= to { (from, to) } else { (to, from) };
    let kmin = ((lo - psi - w) / TAU).floor() as i64;
    let kmax = ((hi - psi + w) / TAU).ceil() as i64;
    for k in kmin..=kmax {
        let centre = psi + TAU * k as Real;
        let u = (centre - w).max(lo);
        let v = (centre + w).min(hi);
        if v > u {
            if from <= to {
                arc(acc, rho, u, v);
            } else {
                arc(acc, rho, v, u);
            }
        }
    }
}

/// The radial edge along the unit vector `e` from radius `from` to `to`, clipped to `q ≥ 0`.
fn clip_radial(acc: &mut Moments, e: Vec2, from: Real, to: Real, q0: Real, qv: Vec2) {
    let (mut lo, mut hi) = if from <= to { (from, to) } else { (to, from) };
    let qe = qv.dot(e);
    if qe > 0.0 {
        lo = lo.max(-q0 / qe);
    } else if qe < 0.0 {
        hi = hi.min(-q0 / qe);
    } else if q0 < 0.0 {
        return;
    }
    if hi > lo {
        if from <= to {
            segment(acc, e * lo, e * hi);
        } else {
            segment(acc, e * hi, e * lo);
        }
    }
}

/// The element layout of an `N_r × N_α` interface of unit radius (`R̄ = 1`), element `(i, j)` at
/// index `i N_α + j` (see the module docs). Every flat joint with that layout shares one copy
/// ([`ElementLayout::shared`]); the geometry of a joint of radius `R̄` is this one scaled
/// ([`ElementGeometry::scaled`]): lengths by `R̄`, areas by `R̄²`, first moments by `R̄³`, second
/// moments by `R̄⁴`. A contact therefore stores no element geometry of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementLayout {
    nr: u16,
    nal: u16,
    unit: Vec<ElementGeometry>,
    /// Sum of the unit elements' moments (the discrete disc: `m0 = π`, `mss = mtt = π/4`, the
    /// rest zero to rounding).
    total: Moments,
}

/// The layouts in use, one each (interned by [`ElementLayout::shared`]).
static LAYOUTS: Mutex<Vec<Arc<ElementLayout>>> = Mutex::new(Vec::new());

impl ElementLayout {
    /// The unit-radius layout: rings of equal width `1/N_r`, sectors of `2π/N_α` from `s`.
    fn build(nr: u16, nal: u16) -> Self {
        let dr = 1.0 / nr as Real;
        let da = TAU / nal as Real;
        let mut unit = Vec::with_capacity(nr as usize * nal as usize);
        for i in 0..nr {
            let r_in = dr * i as Real;
            let r_out = if i + 1 == nr {
                1.0
            } else {
                dr * (i + 1) as Real
            };
            for j in 0..nal {
                let a1 = if j + 1 == nal {
                    TAU
                } else {
                    da * (j + 1) as Real
                };
                unit.push(ElementGeometry::annular_sector(
                    i,
                    j,
                    r_in,
                    r_out,
                    da * j as Real,
                    a1,
                ));
            }
        }
        let mut total = Moments::default();
        for u in &unit {
            let m = &u.moments;
            total.add(&[m.m0, m.ms, m.mt, m.mss, m.mst, m.mtt]);
        }
        ElementLayout {
            nr,
            nal,
            unit,
            total,
        }
    }

    /// The shared layout for `N_r × N_α` (built on first use, then reused by every joint).
    /// `nr`, `nal` must be at least 1 (checked by [`FlatJointParams::new`]).
    pub fn shared(nr: u16, nal: u16) -> Arc<ElementLayout> {
        let mut all = LAYOUTS.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(l) = all.iter().find(|l| l.nr == nr && l.nal == nal) {
            return Arc::clone(l);
        }
        let l = Arc::new(ElementLayout::build(nr, nal));
        all.push(Arc::clone(&l));
        l
    }

    /// The unit-radius elements, index `i N_α + j`.
    pub fn unit_elements(&self) -> &[ElementGeometry] {
        &self.unit
    }
}

/// Parameters of a flat-jointed contact, resolved when the model is installed.
///
/// The stiffnesses, friction and strengths are public (for strength scatter); the geometry
/// (`R̄`, `N_r`, `N_α`, the element layout) and the microstructural type are fixed at
/// installation and read-only, as in PFC. The element layout is shared between contacts
/// ([`ElementLayout`]); serialised, the parameters hold `N_r` and `N_α` only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FlatJointParamsData", into = "FlatJointParamsData")]
pub struct FlatJointParams {
    /// Normal stiffness per unit area k_n \[Pa/m\].
    pub kn: Real,
    /// Shear stiffness per unit area k_s \[Pa/m\].
    pub ks: Real,
    /// Friction coefficient μ of unbonded elements \[-\].
    pub friction: Real,
    /// Bond strength of bonded elements (σc, c, φ).
    pub strength: BondStrength,
    radius: Real,
    nr: u16,
    nal: u16,
    microstructure: Microstructure,
    layout: Arc<ElementLayout>,
}

/// The serialised form of [`FlatJointParams`] (the layout is rebuilt from `nr`, `nal`).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct FlatJointParamsData {
    kn: Real,
    ks: Real,
    friction: Real,
    strength: BondStrength,
    radius: Real,
    nr: u16,
    nal: u16,
    microstructure: Microstructure,
}

impl From<FlatJointParams> for FlatJointParamsData {
    fn from(p: FlatJointParams) -> Self {
        FlatJointParamsData {
            kn: p.kn,
            ks: p.ks,
            friction: p.friction,
            strength: p.strength,
            radius: p.radius,
            nr: p.nr,
            nal: p.nal,
            microstructure: p.microstructure,
        }
    }
}

impl TryFrom<FlatJointParamsData> for FlatJointParams {
    type Error = GtmError;
    fn try_from(d: FlatJointParamsData) -> Result<Self> {
        FlatJointParams::new(
            d.kn,
            d.ks,
            d.friction,
            d.strength,
            d.radius,
            d.nr,
            d.nal,
            d.microstructure,
        )
    }
}

/// What a flat joint is made of, whatever the contact: the named inputs of
/// [`FlatJointParams::ball_ball`] and [`FlatJointParams::ball_wall`] (one value per contact
/// class; the radii come per contact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatJointProperties {
    /// Effective modulus E* \[Pa\]: `k_n = E*/L` (`L = R1 + R2`, or `R_ball`).
    pub modulus_pa: Real,
    /// Normal-to-shear stiffness ratio κ* = k_n/k_s \[-\].
    pub stiffness_ratio: Real,
    /// Radius multiplier λ: interface radius `λ min(R1, R2)` (or `λ R_ball`) \[-\].
    pub radius_multiplier: Real,
    /// Friction coefficient μ of unbonded elements \[-\].
    pub friction: Real,
    /// Strength of the bonded elements.
    pub strength: BondStrength,
    /// Elements along the radius N_r (≥ 1).
    pub radial_elements: u16,
    /// Elements around the circumference N_α (≥ 1).
    pub circumferential_elements: u16,
    /// Bonded, gapped or slit.
    pub microstructure: Microstructure,
}

impl FlatJointParams {
    /// Parameters from the stiffnesses per unit area, friction, strength, interface radius `R̄`,
    /// the element counts `N_r`, `N_α` and the microstructural type.
    ///
    /// Errors (naming the field `flat_joint.*`) unless `k_n, k_s, R̄ > 0`, `μ ≥ 0`,
    /// `N_r, N_α ≥ 1`, `N_r N_α ≤ 65535`, and `g_0 > 0` for [`Microstructure::Gapped`].
    pub fn new(
        kn: Real,
        ks: Real,
        friction: Real,
        strength: BondStrength,
        radius: Real,
        nr: u16,
        nal: u16,
        microstructure: Microstructure,
    ) -> Result<Self> {
        require_positive("flat_joint.radius", radius)?;
        if nr == 0 {
            return Err(GtmError::invalid("flat_joint.nr", nr, "must be at least 1"));
        }
        if nal == 0 {
            return Err(GtmError::invalid(
                "flat_joint.nal",
                nal,
                "must be at least 1",
            ));
        }
        if nr as u32 * nal as u32 > u16::MAX as u32 {
            return Err(GtmError::invalid(
                "flat_joint.nal",
                nal,
                format!("nr × nal must not exceed {} (nr = {nr})", u16::MAX),
            ));
        }
        let p = FlatJointParams {
            kn,
            ks,
            friction,
            strength,
            radius,
            nr,
            nal,
            microstructure,
            layout: ElementLayout::shared(nr, nal),
        };
        p.validate()?;
        Ok(p)
    }

    /// Deformability method for a ball–ball contact of radii `r1`, `r2` with the properties
    /// `props`: `R̄ = λ min(R1, R2)`, `k_n = E*/(R1 + R2)`, `k_s = k_n/κ*`.
    pub fn ball_ball(props: &FlatJointProperties, r1: Real, r2: Real) -> Result<Self> {
        require_positive("flat_joint.r1", r1)?;
        require_positive("flat_joint.r2", r2)?;
        Self::deformability(props, r1 + r2, r1.min(r2))
    }

    /// Deformability method for a ball–wall contact of ball radius `r_ball` with the properties
    /// `props`: `R̄ = λ R_ball`, `k_n = E*/R_ball`, `k_s = k_n/κ*`.
    pub fn ball_wall(props: &FlatJointProperties, r_ball: Real) -> Result<Self> {
        require_positive("flat_joint.r_ball", r_ball)?;
        Self::deformability(props, r_ball, r_ball)
    }

    /// `k_n = E*/L`, `k_s = k_n/κ*` for the length `L`; interface radius `λ r`.
    fn deformability(props: &FlatJointProperties, length: Real, r: Real) -> Result<Self> {
        require_positive("flat_joint.modulus", props.modulus_pa)?;
        require_positive("flat_joint.kratio", props.stiffness_ratio)?;
        require_positive("flat_joint.radius_multiplier", props.radius_multiplier)?;
        let kn = props.modulus_pa / length;
        Self::new(
            kn,
            kn / props.stiffness_ratio,
            props.friction,
            props.strength,
            props.radius_multiplier * r,
            props.radial_elements,
            props.circumferential_elements,
            props.microstructure,
        )
    }

    /// The same parameters with another microstructural type (validated).
    pub fn with_microstructure(&self, m: Microstructure) -> Result<Self> {
        let p = FlatJointParams {
            microstructure: m,
            ..self.clone()
        };
        p.validate()?;
        Ok(p)
    }

    /// Check every field; the error names it.
    pub fn validate(&self) -> Result<()> {
        require_positive("flat_joint.kn", self.kn)?;
        require_positive("flat_joint.ks", self.ks)?;
        require_non_negative("flat_joint.friction", self.friction)?;
        require_positive("flat_joint.radius", self.radius)?;
        require_non_negative("flat_joint.strength.tensile", self.strength.tensile)?;
        require_non_negative("flat_joint.strength.cohesion", self.strength.cohesion)?;
        require_non_negative(
            "flat_joint.strength.tan_friction_angle",
            self.strength.tan_friction_angle,
        )?;
        if let Microstructure::Gapped { g0 } = self.microstructure {
            require_positive("flat_joint.microstructure.g0", g0)?;
        }
        if self.layout.nr != self.nr || self.layout.nal != self.nal {
            return Err(GtmError::invalid(
                "flat_joint.nal",
                self.nal,
                format!(
                    "the element layout is {} × {}, not nr × nal",
                    self.layout.nr, self.layout.nal
                ),
            ));
        }
        Ok(())
    }

    /// Interface radius R̄ \[m\].
    pub fn radius(&self) -> Real {
        self.radius
    }

    /// Number of rings N_r.
    pub fn nr(&self) -> u16 {
        self.nr
    }

    /// Number of sectors N_α.
    pub fn nal(&self) -> u16 {
        self.nal
    }

    /// Microstructural type at installation.
    pub fn microstructure(&self) -> Microstructure {
        self.microstructure
    }

    /// Number of elements `N_r N_α`.
    pub fn element_count(&self) -> usize {
        self.layout.unit.len()
    }

    /// The shared unit-radius element layout.
    pub fn layout(&self) -> &ElementLayout {
        &self.layout
    }

    /// Geometry of element `e` (index `i N_α + j`) of this interface: the unit layout scaled by `R̄`.
    pub fn element(&self, e: usize) -> ElementGeometry {
        self.layout.unit[e].scaled(self.radius)
    }

    /// The elements of this interface, index `i N_α + j` (computed from the shared layout).
    pub fn elements(&self) -> Vec<ElementGeometry> {
        self.layout
            .unit
            .iter()
            .map(|u| u.scaled(self.radius))
            .collect()
    }

    /// Disc area `A = π R̄²`.
    pub fn area(&self) -> Real {
        PI * self.radius * self.radius
    }

    /// Disc second moment `I = π R̄⁴/4`.
    pub fn inertia(&self) -> Real {
        0.25 * PI * self.radius.powi(4)
    }

    /// Disc polar moment `J = π R̄⁴/2`.
    pub fn polar_inertia(&self) -> Real {
        0.5 * PI * self.radius.powi(4)
    }

    /// Discrete twist moment `J_d = Σ A^(e) |x^(e)|²`: the twisting stiffness of a fully bonded
    /// interface is `k_s J_d` (not `k_s J`; see the module docs).
    pub fn twist_inertia(&self) -> Real {
        self.elements()
            .iter()
            .map(|e| e.area * e.centroid.length_squared())
            .sum()
    }
}

/// State of one flat-joint element.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct FlatJointElement {
    /// Bond state of the element (codes as `pb_state`).
    pub bond: BondState,
    /// Shear force on piece 2, `(s, t)` components \[N\].
    pub shear_force: Vec2,
    /// Whether the (unbonded) element slipped in the last update.
    pub slipping: bool,
}

/// Element states kept inside the contact's state without a heap allocation: up to this many
/// (the paper's `1 × 3` and the `1 × 1` of other codes); larger layouts allocate once.
pub const INLINE_ELEMENTS: usize = 3;

/// The element states of one flat joint, index `i N_α + j` (inline up to [`INLINE_ELEMENTS`];
/// serialised as a sequence, like a `Vec`).
pub type ElementStates = SmallVec<[FlatJointElement; INLINE_ELEMENTS]>;

/// State of a flat-jointed contact. A default state has no elements; it is installed (per the
/// parameters' microstructure) on its first update.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct FlatJointState {
    /// Surface gap at the interface centre g_s \[m\] (negative when closed).
    pub gap: Real,
    /// Relative bend rotation θ_b, `(s, t)` components \[rad\].
    pub bend: Vec2,
    /// Element states, index `i N_α + j`.
    pub elements: ElementStates,
}

impl FlatJointState {
    /// The state at installation: `g_s = g_0`, `θ_b = 0`, zero shear forces, every element bonded
    /// (B) or never bonded (G, S). Allocates only for more than [`INLINE_ELEMENTS`] elements.
    pub fn install(p: &FlatJointParams) -> Self {
        let bond = if p.microstructure.initially_bonded() {
            BondState::Bonded
        } else {
            BondState::NeverBonded
        };
        FlatJointState {
            gap: p.microstructure.initial_gap(),
            bend: Vec2::ZERO,
            elements: smallvec::smallvec![
                FlatJointElement {
                    bond,
                    ..Default::default()
                };
                p.element_count()
            ],
        }
    }

    /// Gap at the in-plane point `x`: `g(x) = g_s + θ_s x_t − θ_t x_s`.
    #[inline]
    pub fn gap_at(&self, x: Vec2) -> Real {
        self.gap + self.bend.x * x.y - self.bend.y * x.x
    }

    /// The closure field `q(x) = −g(x) = q0 + qv·x` as `(q0, qv)`.
    #[inline]
    fn closure(&self) -> (Real, Vec2) {
        (-self.gap, Vec2::new(self.bend.y, -self.bend.x))
    }

    /// Number of bonded elements.
    pub fn bonded_count(&self) -> usize {
        self.elements.iter().filter(|e| e.bond.is_bonded()).count()
    }

    /// Normal force `F_n^(e)` (compression-positive) and bending moment about the interface centre
    /// `∫ x × p n dA` (in-plane components) of element `e` in the current state.
    pub fn element_normal(&self, p: &FlatJointParams, e: usize) -> (Real, Vec2) {
        let (q0, qv) = self.closure();
        let sc = Scale::of(p.radius);
        let (f, m, _) = element_load(
            p,
            &p.layout.unit[e],
            &sc,
            self.elements[e].bond.is_bonded(),
            q0,
            qv,
        );
        (f, m)
    }

    /// `(σ^(e), τ^(e)) = (−F_n^(e)/A^(e), |F_s^(e)|/A^(e))` of element `e`.
    pub fn element_stresses(&self, p: &FlatJointParams, e: usize) -> (Real, Real) {
        let a = p.element(e).area;
        let (f, _) = self.element_normal(p, e);
        (-f / a, self.elements[e].shear_force.length() / a)
    }
}

/// Powers of the interface radius `R̄` that scale the unit layout ([`ElementLayout`]).
#[derive(Debug, Clone, Copy)]
struct Scale {
    r: Real,
    r2: Real,
    r3: Real,
    r4: Real,
}

impl Scale {
    #[inline(always)]
    fn of(r: Real) -> Scale {
        let r2 = r * r;
        Scale {
            r,
            r2,
            r3: r2 * r,
            r4: r2 * r2,
        }
    }
}

/// Normal force `F_n^(e) = k_n ∫ q dA`, moment about the centre `k_n ∫ q (x_t, −x_s) dA` and the
/// moments of the loaded region of one element, from its unit geometry `u` scaled by `R̄`: the
/// whole element when bonded, else its closed part `q ≥ 0`, clipped in unit coordinates
/// (`q = q0 + (R̄ qv)·u`) and scaled ([`Moments::scaled`]).
#[inline(always)]
fn element_load(
    p: &FlatJointParams,
    u: &ElementGeometry,
    sc: &Scale,
    bonded: bool,
    q0: Real,
    qv: Vec2,
) -> (Real, Vec2, Moments) {
    let m = if bonded {
        u.moments
    } else {
        u.clipped_moments(q0, qv * sc.r)
    }
    .scaled(sc.r2, sc.r3, sc.r4);
    (
        p.kn * m.integrate_linear(q0, qv),
        m.integrate_couple(q0, qv) * p.kn,
        m,
    )
}

/// Strain energy of one element of area `area`: `k_n/2 ∫ q² dA` over the loaded region (moments
/// `m`) plus `|F_s|²/(2 k_s A)`.
#[inline]
fn element_energy(
    p: &FlatJointParams,
    area: Real,
    m: &Moments,
    q0: Real,
    qv: Vec2,
    fs: Vec2,
) -> Real {
    0.5 * p.kn * m.integrate_square(q0, qv) + fs.length_squared() / (2.0 * p.ks * area)
}

/// The flat-joint law.
#[derive(Debug, Clone, Copy)]
pub struct FlatJoint;

/// The kernel behind [`ContactLaw`] (its one public name).
impl FlatJoint {
    /// The force-displacement update of docs/physics.md §3 (see the module docs). The geometric gap
    /// `g.gap` is not used: the surface gap is carried incrementally. Inlined into the force
    /// pass (the intact path is short); the damaged path is a call.
    #[inline(always)]
    fn update(
        p: &FlatJointParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        _dt: Real,
        s: &mut FlatJointState,
        events: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        if s.elements.len() != p.element_count() {
            debug_assert!(
                s.elements.is_empty(),
                "flat-joint state has {} elements, params {}",
                s.elements.len(),
                p.element_count()
            );
            *s = FlatJointState::install(p);
        }
        // Kinematics.
        s.gap += k.dn;
        s.bend += k.dbend;
        let (q0, qv) = s.closure();
        let sc = Scale::of(p.radius);
        if let Some(out) = Self::intact_update(p, g, k, s, &sc, q0, qv) {
            return out;
        }
        Self::general_update(p, g, k, s, &sc, q0, qv, events)
    }

    /// The element-by-element update (any damage, any layout) after the kinematics of
    /// [`FlatJoint::update`]; `(q0, qv)` is the closure field of the updated state.
    #[inline(never)]
    fn general_update(
        p: &FlatJointParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        s: &mut FlatJointState,
        sc: &Scale,
        q0: Real,
        qv: Vec2,
        events: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        let sc = *sc;
        let mut f_n = 0.0;
        let mut f_s = Vec2::ZERO;
        let mut twist = 0.0;
        let mut bend = Vec2::ZERO;
        let mut slip_work = 0.0;
        let mut break_work = 0.0;
        let mut any_bonded = false;
        for (idx, (u, el)) in p.layout.unit.iter().zip(s.elements.iter_mut()).enumerate() {
            let x = u.centroid * sc.r;
            let area = u.area * sc.r2;
            let ksa = p.ks * area;
            let du = k.ds + x.perp() * k.dtwist;
            let was_bonded = el.bond.is_bonded();
            let fs_old = el.shear_force;
            el.shear_force -= du * ksa;
            el.slipping = false;
            let (mut fne, mut mbe, mut region) = element_load(p, u, &sc, was_bonded, q0, qv);
            // A break: the element's trial energy and normal force, moment and shear force
            // (bonded over the whole step), for its share of the energy balance below.
            let mut broke = None;
            if was_bonded {
                let sigma = -fne / area;
                // τ > τc with τ = |F_s|/A, decided without a square root: τc < 0, or
                // |F_s|² > (τc A)².
                let failure = if sigma > p.strength.tensile {
                    Some((BreakMode::Tension, p.strength.tensile))
                } else {
                    let tau_c = p.strength.shear_strength(sigma);
                    let limit = tau_c * area;
                    (limit < 0.0 || el.shear_force.length_squared() > limit * limit)
                        .then_some((BreakMode::Shear, tau_c))
                };
                if let Some((mode, strength)) = failure {
                    let energy = element_energy(p, area, &region, q0, qv, el.shear_force);
                    events.push(BreakEvent {
                        mode,
                        element: idx as u16,
                        offset: x,
                        size: (area / PI).sqrt(),
                        sigma,
                        tau: el.shear_force.length() / area,
                        strength,
                        energy,
                    });
                    broke = Some((energy, fne, mbe, el.shear_force));
                    el.bond = BondState::broken(mode);
                    if mode == BreakMode::Shear {
                        // PFC 7, M_r = 0: the shear stress drops to zero.
                        el.shear_force = Vec2::ZERO;
                    }
                    (fne, mbe, region) = element_load(p, u, &sc, false, q0, qv);
                }
            }
            if el.bond.is_bonded() {
                any_bonded = true;
            } else if fne <= 0.0 {
                el.shear_force = Vec2::ZERO;
            } else {
                let limit = p.friction * fne;
                let mag = el.shear_force.length();
                if mag > limit {
                    let fs_new = el.shear_force * (limit / mag);
                    el.shear_force = fs_new;
                    el.slipping = true;
                    if !was_bonded && ksa > 0.0 {
                        let du_slip = du + (fs_new - fs_old) / ksa;
                        slip_work -= 0.5 * (fs_old + fs_new).dot(du_slip);
                    }
                }
            }
            if let Some((u_trial, fn_trial, mb_trial, fs_trial)) = broke {
                // U_trial − U_after + ½ (F_trial − F_after)·Δx: the element's energy drop at
                // the break, its shear reset and its first friction limit included.
                let u_after = element_energy(p, area, &region, q0, qv, el.shear_force);
                let work = (fn_trial - fne) * k.dn
                    + (mb_trial - mbe).dot(k.dbend)
                    + (fs_trial - el.shear_force).dot(du);
                break_work += u_trial - u_after + 0.5 * work;
            }
            f_n += fne;
            f_s += el.shear_force;
            twist += x.perp_dot(el.shear_force);
            bend += mbe;
        }
        let closed = s.gap - s.bend.length() * p.radius < 0.0;
        let f = &g.frame;
        LawOutput {
            force: f.to_global(f_n, f_s),
            moment: f.to_global(twist, bend),
            slip_work,
            dashpot_work: 0.0,
            break_work,
            active: any_bonded || closed,
        }
    }

    /// The update of an interface whose elements are all bonded and stay bonded this step (at
    /// most [`INLINE_ELEMENTS`] elements), or `None` (nothing changed) when some element is not
    /// bonded or would break: the general path of [`FlatJoint::update`] then runs.
    ///
    /// The same equations as the general path, arranged for the common case: element `e` at
    /// `x^(e) = R̄ x̂^(e)` with `A^(e) = R̄² Â^(e)` takes
    /// `F_s^(e) ← F_s^(e) − k_s A^(e) (Δu_s + Δθ_t (n × x^(e)))`, its centroid stress is
    /// `σ^(e) = −F_n^(e)/A^(e) = −k_n (q0 + qv·x^(e))` (a bonded element's pressure is linear), and
    /// it breaks when `σ^(e) > σc` or `τ^(e) = |F_s^(e)|/A^(e) > c − σ^(e) tan φ`. The normal force
    /// and the bending moment of bonded elements are linear in the moments of their areas, so
    /// their sums over the elements are those of the summed moments ([`ElementLayout`]'s total):
    /// `F_n = k_n ∫ q dA`, `M_b = k_n ∫ q (x_t, −x_s) dA` over the whole interface.
    #[inline(always)]
    fn intact_update(
        p: &FlatJointParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        s: &mut FlatJointState,
        sc: &Scale,
        q0: Real,
        qv: Vec2,
    ) -> Option<LawOutput> {
        let n = s.elements.len();
        if n > INLINE_ELEMENTS || !s.elements.iter().all(|e| e.bond.is_bonded()) {
            return None;
        }
        let unit = &p.layout.unit[..n];
        let mut fs_new = [Vec2::ZERO; INLINE_ELEMENTS];
        for (e, (u, el)) in unit.iter().zip(s.elements.iter()).enumerate() {
            let x = u.centroid * sc.r;
            let area = u.area * sc.r2;
            let du = k.ds + x.perp() * k.dtwist;
            let fs = el.shear_force - du * (p.ks * area);
            let sigma = -p.kn * (q0 + qv.dot(x));
            if sigma > p.strength.tensile {
                return None;
            }
            let limit = p.strength.shear_strength(sigma) * area;
            if limit < 0.0 || fs.length_squared() > limit * limit {
                return None;
            }
            fs_new[e] = fs;
        }
        let mut f_s = Vec2::ZERO;
        let mut twist = 0.0;
        for ((u, el), fs) in unit.iter().zip(s.elements.iter_mut()).zip(fs_new) {
            el.shear_force = fs;
            el.slipping = false;
            f_s += fs;
            twist += (u.centroid * sc.r).perp_dot(fs);
        }
        let m = p.layout.total.scaled(sc.r2, sc.r3, sc.r4);
        let f_n = p.kn * m.integrate_linear(q0, qv);
        let bend = m.integrate_couple(q0, qv) * p.kn;
        let f = &g.frame;
        Some(LawOutput {
            force: f.to_global(f_n, f_s),
            moment: f.to_global(twist, bend),
            slip_work: 0.0,
            dashpot_work: 0.0,
            break_work: 0.0,
            active: true,
        })
    }

    /// Strain energy of the bonded elements and of the closed parts of the unbonded ones.
    fn energy(p: &FlatJointParams, s: &FlatJointState) -> Real {
        if s.elements.len() != p.element_count() {
            return 0.0;
        }
        let (q0, qv) = s.closure();
        let sc = Scale::of(p.radius);
        p.layout
            .unit
            .iter()
            .zip(&s.elements)
            .map(|(u, el)| {
                let (_, _, m) = element_load(p, u, &sc, el.bond.is_bonded(), q0, qv);
                element_energy(p, u.area * sc.r2, &m, q0, qv, el.shear_force)
            })
            .sum()
    }
}

impl ContactLaw for FlatJoint {
    const NAME: &'static str = "flat_joint";
    type Params = FlatJointParams;
    type State = FlatJointState;

    #[inline]
    fn force(
        p: &FlatJointParams,
        g: &ContactGeometry,
        k: &RelativeMotion,
        dt: Real,
        s: &mut FlatJointState,
        events: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        FlatJoint::update(p, g, k, dt, s, events)
    }

    /// `(k_n A, k_s A)` and `(k_s J, k_n I)` with the disc totals.
    fn stiffness(p: &FlatJointParams, _s: &FlatJointState) -> TimestepStiffness {
        TimestepStiffness {
            kn: p.kn * p.area(),
            ks: p.ks * p.area(),
            k_twist: p.ks * p.polar_inertia(),
            k_bend: p.kn * p.inertia(),
        }
    }

    fn strain_energy(p: &FlatJointParams, s: &FlatJointState) -> Real {
        FlatJoint::energy(p, s)
    }

    /// True while any element is bonded.
    fn is_bonded(_p: &FlatJointParams, s: &FlatJointState) -> bool {
        s.elements.iter().any(|e| e.bond.is_bonded())
    }

    /// The element states of layouts larger than [`INLINE_ELEMENTS`] (inline ones hold none).
    fn state_heap_bytes(s: &FlatJointState) -> usize {
        if s.elements.spilled() {
            s.elements.capacity() * std::mem::size_of::<FlatJointElement>()
        } else {
            0
        }
    }
}

impl crate::bonded::BondedLaw for FlatJoint {
    fn validate(p: &FlatJointParams) -> Result<()> {
        p.validate()
    }

    /// [`FlatJointState::install`] (the interface has its own gap; the frictional part is not
    /// kept).
    fn install(
        p: &FlatJointParams,
        _linear: crate::linear::LinearState,
        _gap: Real,
    ) -> FlatJointState {
        FlatJointState::install(p)
    }

    /// `σc` and `c` of the elements (one draw per joint).
    fn strengths_mut(p: &mut FlatJointParams) -> crate::bonded::ScatteredStrengths<'_> {
        crate::bonded::ScatteredStrengths {
            tensile: &mut p.strength.tensile,
            shear: &mut p.strength.cohesion,
        }
    }

    /// One element state per element of the layout (`elements`).
    fn check_state(p: &FlatJointParams, s: &FlatJointState) -> Result<()> {
        let have = s.elements.len();
        if have != p.element_count() {
            return Err(gtm_core::GtmError::invalid(
                "elements",
                have,
                format!(
                    "must hold one state per element of its parameters ({})",
                    p.element_count()
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gtm_core::contact::ContactFrame;
    use gtm_core::Vec3;

    const R: Real = 1e-3;
    const LAYOUTS: [(u16, u16); 6] = [(1, 1), (1, 3), (2, 4), (3, 8), (4, 5), (2, 2)];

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

    fn assert_moments(a: &Moments, b: &Moments, scale4: Real, tol: Real, what: &str) {
        let s2 = scale4.sqrt();
        let s3 = scale4.powf(0.75);
        let pairs = [
            (a.m0, b.m0, s2),
            (a.ms, b.ms, s3),
            (a.mt, b.mt, s3),
            (a.mss, b.mss, scale4),
            (a.mst, b.mst, scale4),
            (a.mtt, b.mtt, scale4),
        ];
        for (k, (x, y, sc)) in pairs.iter().enumerate() {
            assert!(
                (x - y).abs() <= tol * sc,
                "{what}: moment {k}: got {x:e}, expected {y:e}"
            );
        }
    }

    fn frame() -> ContactFrame {
        let mut f = ContactFrame::from_normal(Vec3::new(-0.2, 0.9, 0.4).normalize());
        f.update(f.n, -1.1);
        f
    }

    fn geom() -> ContactGeometry {
        ContactGeometry {
            gap: -1e-7,
            point: Vec3::ZERO,
            frame: frame(),
        }
    }

    fn strong() -> BondStrength {
        BondStrength::new(1e15, 1e15, 0.5).unwrap()
    }

    fn params(nr: u16, nal: u16, strength: BondStrength, m: Microstructure) -> FlatJointParams {
        FlatJointParams::ball_ball(
            &FlatJointProperties {
                modulus_pa: 60e9,
                stiffness_ratio: 2.0,
                radius_multiplier: 1.0,
                friction: 0.6,
                strength,
                radial_elements: nr,
                circumferential_elements: nal,
                microstructure: m,
            },
            R,
            1.4 * R,
        )
        .unwrap()
    }

    fn step(
        p: &FlatJointParams,
        s: &mut FlatJointState,
        k: RelativeMotion,
        ev: &mut Vec<BreakEvent>,
    ) -> LawOutput {
        FlatJoint::update(p, &geom(), &k, 1e-7, s, ev)
    }

    fn dn(d: Real) -> RelativeMotion {
        RelativeMotion {
            dn: d,
            ..Default::default()
        }
    }

    /// Brute-force polar midpoint quadrature of the moments of the element's part where q ≥ 0,
    /// and of ∫ max(0, q) and ∫ max(0, q) (x_t, −x_s).
    fn quadrature(geo: &ElementGeometry, q0: Real, qv: Vec2, n: usize) -> (Moments, Real, Vec2) {
        let dr = (geo.r_out - geo.r_in) / n as Real;
        let da = (geo.alpha1 - geo.alpha0) / n as Real;
        let mut m = Moments::default();
        let mut f = 0.0;
        let mut c = Vec2::ZERO;
        for i in 0..n {
            let r = geo.r_in + (i as Real + 0.5) * dr;
            for j in 0..n {
                let a = geo.alpha0 + (j as Real + 0.5) * da;
                let x = Vec2::new(a.cos(), a.sin()) * r;
                let q = q0 + qv.dot(x);
                if q >= 0.0 {
                    let w = r * dr * da;
                    m.add(&[
                        w,
                        w * x.x,
                        w * x.y,
                        w * x.x * x.x,
                        w * x.x * x.y,
                        w * x.y * x.y,
                    ]);
                    f += w * q;
                    c += Vec2::new(x.y, -x.x) * (w * q);
                }
            }
        }
        (m, f, c)
    }

    /// Moments of the disc segment {x : u·x ≥ h} of a disc of radius ρ centred at the origin.
    fn disc_segment(rho: Real, u: Vec2, h: Real) -> Moments {
        if h >= rho {
            return Moments::default();
        }
        let (h, full) = if h <= -rho { (-rho, true) } else { (h, false) };
        let _ = full;
        let sq = (rho * rho - h * h).max(0.0).sqrt();
        let ac = (h / rho).clamp(-1.0, 1.0).acos();
        let area = rho * rho * ac - h * sq;
        let first = 2.0 / 3.0 * (rho * rho - h * h).max(0.0).powf(1.5);
        let bb = rho.powi(4) / 4.0 * ac - h / 4.0 * (2.0 * h * h - rho * rho) * sq; // ∫ b²
        let aa = rho.powi(4) / 4.0 * ac - h / 12.0 * (5.0 * rho * rho - 2.0 * h * h) * sq; // ∫ a²
        let w = Vec2::new(u.y, -u.x);
        Moments {
            m0: area,
            ms: first * u.x,
            mt: first * u.y,
            mss: w.x * w.x * aa + u.x * u.x * bb,
            mst: w.x * w.y * aa + u.x * u.y * bb,
            mtt: w.y * w.y * aa + u.y * u.y * bb,
        }
    }

    fn sub(a: &Moments, b: &Moments) -> Moments {
        Moments {
            m0: a.m0 - b.m0,
            ms: a.ms - b.ms,
            mt: a.mt - b.mt,
            mss: a.mss - b.mss,
            mst: a.mst - b.mst,
            mtt: a.mtt - b.mtt,
        }
    }

    fn plus(a: &Moments, b: &Moments) -> Moments {
        let mut c = *a;
        c.add(&[b.m0, b.ms, b.mt, b.mss, b.mst, b.mtt]);
        c
    }

    #[test]
    fn layout_1x3_area_and_centroid() {
        let p = params(1, 3, strong(), Microstructure::Bonded);
        assert_eq!(p.elements().len(), 3);
        let rhat = 2.0 / 3.0 * (PI / 3.0).sin() / (PI / 3.0) * R;
        assert_rel(rhat / R, 0.5513, 1e-4, "r̂ ≈ 0.5513 R̄");
        for (j, e) in p.elements().iter().enumerate() {
            assert_rel(e.area, PI * R * R / 3.0, 1e-14, "A = πR̄²/3");
            assert_rel(e.centroid.length(), rhat, 1e-13, "r̂");
            let mid = (2 * j + 1) as Real * PI / 3.0;
            let c = Vec2::new(mid.cos(), mid.sin()) * rhat;
            assert!(
                (e.centroid - c).length() < 1e-13 * R,
                "centroid angle of {j}"
            );
        }
        // General ring formula, 3×8 ring 2.
        let p = params(3, 8, strong(), Microstructure::Bonded);
        let e = &p.elements()[2 * 8 + 5];
        let (ri, ro, da) = (2.0 * R / 3.0, R, PI / 4.0);
        assert_rel(e.area, 0.5 * da * (ro * ro - ri * ri), 1e-14, "A ring");
        let rh = 2.0 / 3.0 * (ro.powi(3) - ri.powi(3)) / (ro * ro - ri * ri) * (da / 2.0).sin()
            / (da / 2.0);
        assert_rel(e.centroid.length(), rh, 1e-13, "r̂ ring");
        assert_eq!((e.ring, e.sector), (2, 5));
    }

    /// Element sums equal the disc integrals for A, first and second moments (and J as the polar
    /// sum of second moments); the discrete twist inertia J_d does not equal J.
    #[test]
    fn element_sums_equal_disc_integrals_but_not_twist() {
        for (nr, nal) in LAYOUTS {
            let p = params(nr, nal, strong(), Microstructure::Bonded);
            let tot = p
                .elements()
                .iter()
                .fold(Moments::default(), |a, e| plus(&a, &e.moments));
            let disc = Moments {
                m0: PI * R * R,
                ms: 0.0,
                mt: 0.0,
                mss: PI * R.powi(4) / 4.0,
                mst: 0.0,
                mtt: PI * R.powi(4) / 4.0,
            };
            assert_moments(&tot, &disc, R.powi(4), 1e-14, "disc totals");
            assert_rel(tot.mss + tot.mtt, p.polar_inertia(), 1e-14, "Σ polar = J");
            let area_sum: Real = p.elements().iter().map(|e| e.area).sum();
            assert_rel(area_sum, p.area(), 1e-14, "Σ A = A");
            // J_d = Σ_rings π (r_o² − r_i²) r̂².
            let da = TAU / nal as Real;
            let sinc = if nal == 1 {
                0.0
            } else {
                (da / 2.0).sin() / (da / 2.0)
            };
            let jd: Real = (0..nr)
                .map(|i| {
                    let (ri, ro) = (R * i as Real / nr as Real, R * (i + 1) as Real / nr as Real);
                    let rh = 2.0 / 3.0 * (ro.powi(3) - ri.powi(3)) / (ro * ro - ri * ri) * sinc;
                    PI * (ro * ro - ri * ri) * rh * rh
                })
                .sum();
            assert!(
                (p.twist_inertia() - jd).abs() <= 1e-13 * p.polar_inertia(),
                "J_d {nr}×{nal}"
            );
            assert!(p.twist_inertia() < p.polar_inertia());
        }
        let p13 = params(1, 3, strong(), Microstructure::Bonded);
        let ratio = p13.twist_inertia() / p13.polar_inertia();
        let expected = 2.0 * (2.0 / 3.0 * (PI / 3.0).sin() / (PI / 3.0)).powi(2);
        assert_rel(ratio, expected, 1e-13, "1×3 J_d/J");
        assert!((ratio - 0.6079).abs() < 1e-4);
        let p11 = params(1, 1, strong(), Microstructure::Bonded);
        assert!(p11.twist_inertia() < 1e-25 * p11.polar_inertia());
    }

    /// The Green's-theorem clip reproduces exact references: whole and empty elements, a sector
    /// cut by a ray through the centre (a smaller sector), disc and annulus cut by a chord (circular
    /// segments), and the complementarity clip(q) + clip(−q) = whole.
    #[test]
    fn clipped_moments_are_exact() {
        let r4 = R.powi(4);
        // Sector [0, 2π/3] cut along the ray at π/3 (closed side towards larger angles).
        let e = ElementGeometry::annular_sector(0, 0, 0.25 * R, R, 0.0, TAU / 3.0);
        let a = PI / 3.0;
        let qv = Vec2::new(-a.sin(), a.cos()); // q ≥ 0 ⇔ angle in [π/3, 4π/3]
        let got = e.clipped_moments(0.0, qv);
        let want = ElementGeometry::annular_sector(0, 0, 0.25 * R, R, a, TAU / 3.0).moments;
        assert_moments(&got, &want, r4, 1e-14, "sector cut by a ray");
        // Whole and empty.
        assert_eq!(e.clipped_moments(1.0, Vec2::new(1.0, 2.0)), e.moments);
        assert_eq!(
            e.clipped_moments(-1.0, Vec2::new(1.0, 2.0)),
            Moments::default()
        );
        // Full disc (1×1) and outer ring (2×1) cut by chords at several heights and directions.
        for beta in [0.0, 0.4, 1.9, -2.7] {
            let u = Vec2::new(Real::cos(beta), Real::sin(beta));
            for h in [-0.9, -0.3, 0.0, 0.2, 0.45, 0.7, 0.95] {
                let h = h * R;
                let disc = ElementGeometry::annular_sector(0, 0, 0.0, R, 0.0, TAU);
                let got = disc.clipped_moments(-h, u);
                assert_moments(&got, &disc_segment(R, u, h), r4, 1e-13, "disc segment");
                let ring = ElementGeometry::annular_sector(1, 0, 0.5 * R, R, 0.0, TAU);
                let got = ring.clipped_moments(-h, u);
                let want = sub(&disc_segment(R, u, h), &disc_segment(0.5 * R, u, h));
                assert_moments(&got, &want, r4, 1e-13, "annulus segment");
            }
        }
        // Complementarity on every element of several layouts for many lines.
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as Real / (1u64 << 53) as Real) * 2.0 - 1.0
        };
        for (nr, nal) in LAYOUTS {
            let p = params(nr, nal, strong(), Microstructure::Slit);
            for e in &p.elements() {
                for _ in 0..40 {
                    let qv = Vec2::new(rnd(), rnd());
                    let q0 = 1.2 * R * qv.length() * rnd();
                    let a = e.clipped_moments(q0, qv);
                    let b = e.clipped_moments(-q0, -qv);
                    assert_moments(&plus(&a, &b), &e.moments, r4, 1e-13, "complement");
                }
            }
        }
    }

    /// The clipped pressure integrals agree with brute-force quadrature.
    #[test]
    fn clipped_loads_match_quadrature() {
        let p = params(2, 3, strong(), Microstructure::Slit);
        let cases = [
            (0.1 * R, Vec2::new(0.3, -1.0)),
            (-0.2 * R, Vec2::new(-0.8, 0.5)),
            (0.0, Vec2::new(1.0, 1.0)),
            (0.6 * R, Vec2::new(0.0, -1.0)),
        ];
        for e in &p.elements() {
            for (q0, qv) in cases {
                let m = e.clipped_moments(q0, qv);
                let (mq, fq, cq) = quadrature(e, q0, qv, 800);
                assert_moments(&m, &mq, R.powi(4), 3e-3, "quadrature moments");
                let scale = (q0.abs() + qv.length() * R) * e.area;
                assert!(
                    (m.integrate_linear(q0, qv) - fq).abs() < 1e-5 * scale,
                    "∫ max(0,q)"
                );
                let c = m.integrate_couple(q0, qv);
                assert!((c - cq).length() < 1e-5 * scale * R, "∫ max(0,q) x×n");
            }
        }
    }

    /// Each action alone on a fully bonded interface, through many increments, for several
    /// layouts: tension/compression `k_n A δ`, shear `k_s A u`, bending `k_n I θ` (exact), twist
    /// `k_s J_d θ` (exact for the discrete elements, not `k_s J`).
    #[test]
    fn bonded_actions_alone_match_closed_forms() {
        let f = frame();
        let n_steps = 50;
        let total = n_steps as Real;
        for (nr, nal) in LAYOUTS {
            let p = params(nr, nal, strong(), Microstructure::Bonded);
            let run = |k: RelativeMotion| {
                let mut s = FlatJointState::install(&p);
                let mut ev = Vec::new();
                let mut out = LawOutput::default();
                for _ in 0..n_steps {
                    out = step(&p, &mut s, k, &mut ev);
                }
                assert!(ev.is_empty());
                (out, s)
            };
            let tag = format!("{nr}×{nal}");
            let d = 1e-10;
            let (out, s) = run(dn(d));
            assert_vec_rel(out.force, -f.n * (p.kn * p.area() * d * total), 1e-10, &tag);
            assert!(
                out.moment.length() < 1e-12 * p.kn * p.area() * d * total * R,
                "{tag}"
            );
            assert_rel(
                FlatJoint::energy(&p, &s),
                0.5 * p.kn * p.area() * (d * total).powi(2),
                1e-10,
                "tension energy",
            );
            let (out, _) = run(dn(-d));
            assert_vec_rel(out.force, f.n * (p.kn * p.area() * d * total), 1e-10, &tag);
            let u = Vec2::new(4e-11, -9e-11);
            let (out, s) = run(RelativeMotion {
                ds: u,
                ..Default::default()
            });
            assert_vec_rel(
                out.force,
                -f.from_plane(u) * (p.ks * p.area() * total),
                1e-10,
                &tag,
            );
            assert!(out.moment.length() < 1e-12 * p.ks * p.area() * u.length() * total * R);
            assert_rel(
                FlatJoint::energy(&p, &s),
                0.5 * p.ks * p.area() * (u * total).length_squared(),
                1e-10,
                "shear energy",
            );
            for tb in [
                Vec2::new(1e-7, 0.0),
                Vec2::new(0.0, -1e-7),
                Vec2::new(3e-8, 7e-8),
            ] {
                let (out, s) = run(RelativeMotion {
                    dbend: tb,
                    ..Default::default()
                });
                let m = -f.from_plane(tb) * (p.kn * p.inertia() * total);
                assert_vec_rel(out.moment, m, 1e-10, &format!("bend {tag}"));
                assert!(
                    out.force.length() < 1e-12 * m.length() / R,
                    "bend force {tag}"
                );
                assert_rel(
                    FlatJoint::energy(&p, &s),
                    0.5 * p.kn * p.inertia() * (tb * total).length_squared(),
                    1e-10,
                    "bend energy",
                );
            }
            let th = 1e-7;
            let (out, _) = run(RelativeMotion {
                dtwist: th,
                ..Default::default()
            });
            let mt = -f.n * (p.ks * p.twist_inertia() * th * total);
            let scale = p.ks * p.polar_inertia() * th * total;
            assert!((out.moment - mt).length() <= 1e-10 * scale, "twist {tag}");
            assert!(out.force.length() < 1e-12 * scale / R, "twist force {tag}");
            if nal > 1 {
                // The discrete twist stiffness is strictly below k_s J.
                assert!(out.moment.length() < 0.99 * scale, "twist < k_s J {tag}");
            }
        }
    }

    /// Slowly ramped tension breaks every element (uniform stress) at σc within one increment,
    /// one tension event per element.
    #[test]
    fn ramped_tension_breaks_every_element_at_sigma_c() {
        let sc = 15e6;
        for (nr, nal) in [(1, 3), (2, 4)] {
            let p = params(
                nr,
                nal,
                BondStrength::new(sc, 1e15, 0.5).unwrap(),
                Microstructure::Bonded,
            );
            let mut s = FlatJointState::install(&p);
            let mut ev = Vec::new();
            let d = 1e-12;
            let dsig = p.kn * d;
            let mut n = 0;
            while FlatJoint::is_bonded(&p, &s) {
                step(&p, &mut s, dn(d), &mut ev);
                n += 1;
                assert!(n < 1_000_000);
            }
            assert_eq!(ev.len(), p.elements().len());
            let mut seen = vec![false; ev.len()];
            for e in &ev {
                let geo = &p.elements()[e.element as usize];
                assert_eq!(e.mode, BreakMode::Tension);
                assert!(!seen[e.element as usize]);
                seen[e.element as usize] = true;
                assert!(
                    e.sigma > sc && e.sigma <= sc + dsig * (1.0 + 1e-9),
                    "σ {}",
                    e.sigma
                );
                assert_rel(e.strength, sc, 1e-15, "strength");
                assert_eq!(e.offset, geo.centroid);
                assert_rel(e.size, (geo.area / PI).sqrt(), 1e-15, "size");
                assert_rel(
                    e.energy,
                    0.5 * e.sigma * e.sigma * geo.area / p.kn,
                    1e-10,
                    "energy",
                );
                assert_eq!(
                    s.elements[e.element as usize].bond,
                    BondState::BrokenTension
                );
            }
            // Open afterwards: nothing transmitted, not active.
            let out = step(&p, &mut s, dn(d), &mut ev);
            assert_eq!(out.force, Vec3::ZERO);
            assert!(!out.active);
            assert_eq!(ev.len(), p.elements().len());
        }
    }

    /// Shear under compression breaks every element in shear at c + σ0 tan φ; the shear force is
    /// reset and then rebuilds under friction up to μ F_n.
    #[test]
    fn shear_under_compression_breaks_at_mohr_coulomb() {
        let (c, phi) = (12e6, 0.5);
        let p = params(
            1,
            3,
            BondStrength::new(5e6, c, phi).unwrap(),
            Microstructure::Bonded,
        );
        let mut s = FlatJointState::install(&p);
        let mut ev = Vec::new();
        let sigma0 = 10e6;
        step(&p, &mut s, dn(-sigma0 / p.kn), &mut ev);
        for e in 0..3 {
            assert_rel(s.element_stresses(&p, e).0, -sigma0, 1e-12, "σ0");
        }
        let tau_c = c + sigma0 * phi.tan();
        let du = 1e-12;
        let dtau = p.ks * du;
        let k = RelativeMotion {
            ds: Vec2::new(-0.8, 0.6) * du,
            ..Default::default()
        };
        while FlatJoint::is_bonded(&p, &s) {
            step(&p, &mut s, k, &mut ev);
        }
        assert_eq!(ev.len(), 3);
        for e in &ev {
            assert_eq!(e.mode, BreakMode::Shear);
            assert_rel(e.strength, tau_c, 1e-12, "τc");
            assert!(e.tau > tau_c && e.tau <= tau_c + dtau * (1.0 + 1e-9));
            assert_rel(e.sigma, -sigma0, 1e-12, "σ");
            assert_eq!(s.elements[e.element as usize].bond, BondState::BrokenShear);
            assert_eq!(s.elements[e.element as usize].shear_force, Vec2::ZERO);
        }
        // Rebuild under friction: capped at μ F_n per element.
        let big = RelativeMotion {
            ds: Vec2::new(-0.8, 0.6) * 1e-5,
            ..Default::default()
        };
        let out = step(&p, &mut s, big, &mut ev);
        let fn_tot = sigma0 * p.area();
        let fs = out.force - frame().n * out.force.dot(frame().n);
        assert_rel(out.force.dot(frame().n), fn_tot, 1e-12, "F_n after break");
        assert_rel(fs.length(), p.friction * fn_tot, 1e-12, "μ F_n");
        assert!(s.elements.iter().all(|e| e.slipping));
        assert!(out.slip_work > 0.0);
        assert_eq!(ev.len(), 3);
    }

    /// When both strengths are exceeded in one step, an element breaks in tension; the broken
    /// elements are treated as unbonded in the same step (open: no force).
    #[test]
    fn tension_is_checked_before_shear_and_applies_at_once() {
        let p = params(
            2,
            4,
            BondStrength::new(1e6, 1e6, 0.3).unwrap(),
            Microstructure::Bonded,
        );
        let mut s = FlatJointState::install(&p);
        let mut ev = Vec::new();
        let k = RelativeMotion {
            dn: 10.0 * 1e6 / p.kn,
            ds: Vec2::new(0.0, 10.0 * 1e6 / p.ks),
            ..Default::default()
        };
        let out = step(&p, &mut s, k, &mut ev);
        assert_eq!(ev.len(), 8);
        assert!(ev.iter().all(|e| e.mode == BreakMode::Tension));
        assert_eq!(out.force, Vec3::ZERO);
        assert_eq!(out.moment, Vec3::ZERO);
        assert!(!out.active);
    }

    /// Increasing bending breaks the tension-side elements first, in the order of their centroid
    /// gap; a partly broken joint has a reduced bending stiffness.
    #[test]
    fn bending_damage_starts_on_the_tension_side() {
        let sc = 5e6;
        for (nr, nal, axis) in [(1u16, 3u16, 0.0), (2, 4, 0.17), (3, 8, 0.31)] {
            let p = params(
                nr,
                nal,
                BondStrength::new(sc, 1e15, 0.5).unwrap(),
                Microstructure::Bonded,
            );
            let mut s = FlatJointState::install(&p);
            let mut ev = Vec::new();
            let dir = Vec2::new(Real::cos(axis), Real::sin(axis));
            let dth = dir * 1e-6;
            let k = RelativeMotion {
                dbend: dth,
                ..Default::default()
            };
            // Unit centroid gaps g^(e)/|θ|.
            let unit = FlatJointState {
                gap: 0.0,
                bend: dir,
                elements: Default::default(),
            };
            let gaps: Vec<Real> = p
                .elements()
                .iter()
                .map(|e| unit.gap_at(e.centroid))
                .collect();
            let gmax = gaps.iter().cloned().fold(Real::NEG_INFINITY, Real::max);
            let mut n = 0;
            while ev.is_empty() {
                step(&p, &mut s, k, &mut ev);
                n += 1;
                assert!(n < 1_000_000);
            }
            let first = ev[0];
            assert_eq!(first.mode, BreakMode::Tension);
            assert_rel(
                gaps[first.element as usize],
                gmax,
                1e-12,
                "first break at max gap",
            );
            // Tangent bending stiffness after the first break is reduced.
            let m0 = step(&p, &mut s, RelativeMotion::default(), &mut ev).moment;
            let m1 = step(&p, &mut s, k, &mut ev).moment;
            let kt = (m1 - m0).length() / dth.length();
            assert!(
                kt < (1.0 - 1e-3) * p.kn * p.inertia(),
                "reduced stiffness {nr}×{nal}"
            );
            assert!(kt > 0.0);
            // Keep bending: breaks continue in order of decreasing centroid gap, all tension;
            // elements with a non-positive centroid gap never break.
            for _ in 0..(20 * n) {
                step(&p, &mut s, k, &mut ev);
            }
            for w in ev.windows(2) {
                assert!(gaps[w[0].element as usize] >= gaps[w[1].element as usize] - 1e-12 * R);
            }
            for e in &ev {
                assert_eq!(e.mode, BreakMode::Tension);
                assert!(gaps[e.element as usize] > 0.0);
            }
            for (i, el) in s.elements.iter().enumerate() {
                if gaps[i] <= 0.0 {
                    assert_eq!(el.bond, BondState::Bonded, "compression side stays bonded");
                }
            }
            let mut idx: Vec<u16> = ev.iter().map(|e| e.element).collect();
            idx.sort();
            idx.dedup();
            assert_eq!(idx.len(), ev.len(), "one event per element break");
        }
    }

    /// A fully broken interface transmits no tension, but compression, friction and a rocking
    /// moment over its closed area (checked against the circular-segment integrals on 1×1).
    #[test]
    fn fully_broken_interface_carries_compression_friction_and_rocking() {
        for (nr, nal) in [(1u16, 1u16), (1, 3), (2, 4)] {
            let p = params(
                nr,
                nal,
                BondStrength::new(1e6, 1e6, 0.3).unwrap(),
                Microstructure::Bonded,
            );
            let mut s = FlatJointState::install(&p);
            let mut ev = Vec::new();
            step(&p, &mut s, dn(1e-7), &mut ev);
            assert!(!FlatJoint::is_bonded(&p, &s));
            assert_eq!(ev.len(), p.elements().len());
            // Opening further: nothing.
            let out = step(&p, &mut s, dn(1e-9), &mut ev);
            assert_eq!(out.force, Vec3::ZERO);
            assert_eq!(out.moment, Vec3::ZERO);
            // Close to g_s = −δ: full-area compression.
            let delta = 2e-9;
            let close = dn(-s.gap - delta);
            let out = step(&p, &mut s, close, &mut ev);
            assert_vec_rel(
                out.force,
                frame().n * (p.kn * p.area() * delta),
                1e-9,
                "compression",
            );
            assert!(out.active);
            // Friction: capped at μ F_n.
            let out = step(
                &p,
                &mut s,
                RelativeMotion {
                    ds: Vec2::new(1e-6, 0.0),
                    ..Default::default()
                },
                &mut ev,
            );
            let fs = out.force - frame().n * out.force.dot(frame().n);
            assert_rel(
                fs.length(),
                p.friction * p.kn * p.area() * delta,
                1e-9,
                "friction",
            );
            assert!(fs.dot(frame().s) < 0.0, "friction opposes the slip");
            // Rocking: bend so that the interface is partly open.
            let th = 3.0 * delta / R;
            let out = step(
                &p,
                &mut s,
                RelativeMotion {
                    dbend: Vec2::new(th, 0.0),
                    ..Default::default()
                },
                &mut ev,
            );
            let m = frame().to_plane(out.moment);
            assert!(m.x < 0.0, "restoring rocking moment");
            assert!(m.length() < p.kn * p.inertia() * th);
            if nal == 1 {
                // Closed where q = δ − θ x_t ≥ 0, i.e. u·x ≥ −δ/θ with u = (0, −1).
                let (q0, qv) = (delta, Vec2::new(0.0, -th));
                let seg = disc_segment(R, Vec2::new(0.0, -1.0), -delta / th);
                let fn_exact = p.kn * seg.integrate_linear(q0, qv);
                let m_exact = seg.integrate_couple(q0, qv) * p.kn;
                assert_rel(out.force.dot(frame().n), fn_exact, 1e-12, "rocking F_n");
                assert!(
                    (m - m_exact).length() < 1e-12 * m_exact.length(),
                    "rocking M"
                );
                assert!(
                    (FlatJoint::energy(&p, &s)
                        - 0.5 * p.kn * seg.integrate_square(q0, qv)
                        - s.elements
                            .iter()
                            .map(|e| e.shear_force.length_squared())
                            .sum::<Real>()
                            / (2.0 * p.ks * p.area()))
                    .abs()
                        < 1e-12 * FlatJoint::energy(&p, &s)
                );
            }
            assert_eq!(ev.len(), p.elements().len(), "no further events");
        }
    }

    #[test]
    fn gapped_and_slit_microstructures() {
        let g0 = 1e-8;
        let p = params(1, 3, strong(), Microstructure::Gapped { g0 });
        let mut s = FlatJointState::install(&p);
        assert_eq!(s.gap, g0);
        assert!(!FlatJoint::is_bonded(&p, &s));
        let mut ev = Vec::new();
        let out = step(&p, &mut s, dn(-0.5 * g0), &mut ev);
        assert_eq!(out.force, Vec3::ZERO);
        assert!(!out.active);
        let out = step(&p, &mut s, dn(-0.6 * g0), &mut ev);
        assert_vec_rel(
            out.force,
            frame().n * (p.kn * p.area() * 0.1 * g0),
            1e-6,
            "gapped closure",
        );
        // Slit: touching, compression at once, no tension.
        let p = params(1, 3, strong(), Microstructure::Slit);
        let mut s = FlatJointState::install(&p);
        assert_eq!(s.gap, 0.0);
        let out = step(&p, &mut s, dn(-1e-9), &mut ev);
        assert_vec_rel(
            out.force,
            frame().n * (p.kn * p.area() * 1e-9),
            1e-12,
            "slit",
        );
        let out = step(&p, &mut s, dn(2e-9), &mut ev);
        assert_eq!(out.force, Vec3::ZERO);
        assert!(ev.is_empty());
        assert!(p
            .with_microstructure(Microstructure::Gapped { g0: 0.0 })
            .is_err());
    }

    #[test]
    fn default_state_is_installed_on_first_update() {
        let p = params(2, 4, strong(), Microstructure::Bonded);
        let mut s = FlatJointState::default();
        let mut ev = Vec::new();
        let out = step(&p, &mut s, dn(1e-10), &mut ev);
        assert_eq!(s.elements.len(), 8);
        assert_eq!(s.bonded_count(), 8);
        assert_vec_rel(
            out.force,
            -frame().n * (p.kn * p.area() * 1e-10),
            1e-12,
            "installed",
        );
        assert_eq!(
            FlatJoint::strain_energy(&p, &FlatJointState::default()),
            0.0
        );
    }

    #[test]
    fn timestep_stiffness_uses_disc_totals() {
        let p = params(1, 3, strong(), Microstructure::Bonded);
        assert_rel(p.kn, 60e9 / (2.4 * R), 1e-15, "k_n = E/(R1+R2)");
        assert_rel(p.ks, p.kn / 2.0, 1e-15, "k_s");
        assert_rel(p.radius(), R, 1e-15, "R̄ = λ min");
        let ts = FlatJoint::stiffness(&p, &FlatJointState::install(&p));
        assert_rel(ts.kn, p.kn * PI * R * R, 1e-15, "kn A");
        assert_rel(ts.ks, p.ks * PI * R * R, 1e-15, "ks A");
        assert_rel(ts.k_twist, p.ks * PI * R.powi(4) / 2.0, 1e-15, "ks J");
        assert_rel(ts.k_bend, p.kn * PI * R.powi(4) / 4.0, 1e-15, "kn I");
        let w = FlatJointParams::ball_wall(
            &FlatJointProperties {
                modulus_pa: 60e9,
                stiffness_ratio: 2.0,
                radius_multiplier: 0.5,
                friction: 0.6,
                strength: strong(),
                radial_elements: 1,
                circumferential_elements: 3,
                microstructure: Microstructure::Slit,
            },
            R,
        )
        .unwrap();
        assert_rel(w.kn, 60e9 / R, 1e-15, "wall k_n");
        assert_rel(w.radius(), 0.5 * R, 1e-15, "wall R̄");
    }

    #[test]
    fn invalid_inputs_name_the_field() {
        let m = |r: Result<FlatJointParams>| r.unwrap_err().to_string();
        let ms = Microstructure::Bonded;
        let e = m(FlatJointParams::new(1.0, 1.0, 0.5, strong(), R, 0, 3, ms));
        assert!(e.contains("flat_joint.nr"), "{e}");
        let e = m(FlatJointParams::new(1.0, 1.0, 0.5, strong(), R, 1, 0, ms));
        assert!(e.contains("flat_joint.nal"), "{e}");
        let e = m(FlatJointParams::new(1.0, 1.0, 0.5, strong(), -R, 1, 3, ms));
        assert!(e.contains("flat_joint.radius"), "{e}");
        let e = m(FlatJointParams::new(0.0, 1.0, 0.5, strong(), R, 1, 3, ms));
        assert!(e.contains("flat_joint.kn"), "{e}");
        let e = m(FlatJointParams::new(1.0, 1.0, -0.5, strong(), R, 1, 3, ms));
        assert!(e.contains("flat_joint.friction"), "{e}");
        let e = m(FlatJointParams::new(
            1.0,
            1.0,
            0.5,
            strong(),
            R,
            1,
            3,
            Microstructure::Gapped { g0: -1.0 },
        ));
        assert!(e.contains("flat_joint.microstructure.g0"), "{e}");
        let e = m(FlatJointParams::ball_ball(
            &FlatJointProperties {
                modulus_pa: -1.0,
                stiffness_ratio: 2.0,
                radius_multiplier: 1.0,
                friction: 0.5,
                strength: strong(),
                radial_elements: 1,
                circumferential_elements: 3,
                microstructure: ms,
            },
            R,
            R,
        ));
        assert!(e.contains("flat_joint.modulus"), "{e}");
        let e = m(FlatJointParams::new(
            1.0,
            1.0,
            0.5,
            strong(),
            R,
            300,
            300,
            ms,
        ));
        assert!(e.contains("flat_joint.nal"), "{e}");
    }

    /// The intact fast path gives the general element-by-element result (forces, moments,
    /// element shear forces) for every inline layout, under mixed loading, step after step.
    #[test]
    fn intact_fast_path_matches_general_path() {
        for (nr, nal) in [(1, 1), (1, 2), (1, 3), (3, 1)] {
            let p = params(nr, nal, strong(), Microstructure::Bonded);
            let g = geom();
            let mut fast = FlatJointState::install(&p);
            let mut slow = fast.clone();
            let sc = Scale::of(p.radius);
            for step in 0..50 {
                let a = step as Real * 0.37;
                let k = RelativeMotion {
                    dn: -2e-9 * a.cos(),
                    ds: Vec2::new(1e-9 * a.sin(), -0.7e-9),
                    dtwist: 3e-6 * (1.3 * a).cos(),
                    dbend: Vec2::new(2e-6 * a.sin(), 1e-6),
                };
                for st in [&mut fast, &mut slow] {
                    st.gap += k.dn;
                    st.bend += k.dbend;
                }
                let (q0, qv) = fast.closure();
                let of = FlatJoint::intact_update(&p, &g, &k, &mut fast, &sc, q0, qv)
                    .expect("intact and strong: the fast path applies");
                let mut ev = Vec::new();
                let os = FlatJoint::general_update(&p, &g, &k, &mut slow, &sc, q0, qv, &mut ev);
                assert!(ev.is_empty());
                let what = format!("{nr}x{nal} step {step}");
                assert_vec_rel(of.force, os.force, 1e-12, &format!("{what}: force"));
                assert_vec_rel(of.moment, os.moment, 1e-12, &format!("{what}: moment"));
                assert_eq!(of.active, os.active);
                for (a, b) in fast.elements.iter().zip(&slow.elements) {
                    assert_eq!(a.bond, b.bond);
                    assert!(
                        (a.shear_force - b.shear_force).length() <= 1e-12 * b.shear_force.length()
                    );
                }
            }
        }
    }

    /// Power of a law's output over a step's relative motion: `F·Δu + M·Δθ` (global).
    fn work(out: &LawOutput, k: &RelativeMotion) -> Real {
        let f = frame();
        out.force.dot(f.to_global(k.dn, k.ds)) + out.moment.dot(f.to_global(k.dtwist, k.dbend))
    }

    /// Drives a joint through `path` and checks the energy identity of one contact under
    /// leapfrog at every step, `U^{n−1} − U^n − ½ (F^{n−1} + F^n)·Δx^n = slip + break_work`
    /// (docs/energy.md), to rounding. Returns, over the steps with a break, the largest
    /// error of the old booking (the broken elements' strain energy `BreakEvent::energy` in
    /// place of `break_work`) relative to that energy, and the breaks.
    fn energy_identity(p: &FlatJointParams, path: &[RelativeMotion]) -> (Real, Vec<BreakEvent>) {
        let mut s = FlatJointState::install(p);
        let mut ev = Vec::new();
        let (mut u_prev, mut out_prev) = (0.0, LawOutput::default());
        let mut old_error: Real = 0.0;
        for (n, k) in path.iter().enumerate() {
            let before = ev.len();
            let out = step(p, &mut s, *k, &mut ev);
            let u = FlatJoint::energy(p, &s);
            let w = 0.5 * (work(&out_prev, k) + work(&out, k));
            let dissipated = u_prev - u - w;
            let booked = out.slip_work + out.break_work;
            let scale = u_prev.max(u).max(w.abs());
            assert!(
                (dissipated - booked).abs() <= 1e-10 * scale,
                "step {n}: dissipated {dissipated:e}, booked {booked:e} (slip {:e}, break {:e})",
                out.slip_work,
                out.break_work
            );
            if ev.len() > before {
                let released: Real = ev[before..].iter().map(|e| e.energy).sum();
                assert!(out.break_work > 0.0, "step {n}");
                let old = out.slip_work + released;
                old_error = old_error.max((old - dissipated).abs() / released);
            } else {
                assert_eq!(out.break_work, 0.0, "step {n}");
            }
            (u_prev, out_prev) = (u, out);
        }
        (old_error, ev)
    }

    /// Shear with twist and bending under compression breaks the elements of `1 × 3` and
    /// `2 × 4` joints one after another in shear (a partly broken interface; the shear force
    /// drops to zero, the normal force stays, friction then slips): at every step, bonded,
    /// breaking or slipping, the joint's energy drop equals its booked dissipation. The old
    /// booking (the elements' whole strain energy at the break) is off by far more.
    #[test]
    fn breaks_in_shear_book_the_exact_energy_drop() {
        for (nr, nal) in [(1, 3), (2, 4)] {
            let p = params(
                nr,
                nal,
                BondStrength::new(5e6, 12e6, 0.5).unwrap(),
                Microstructure::Bonded,
            );
            let gap = 10e6 / p.kn;
            let mut path = vec![dn(-gap)];
            // Large increments (about a tenth of the strength a step) make the half-step term
            // of the break large.
            let du = 1.5e6 / p.ks;
            for k in 0..40 {
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                path.push(RelativeMotion {
                    dn: 0.0,
                    ds: Vec2::new(-0.8, 0.6) * du,
                    dtwist: 0.4 * du / p.radius(),
                    dbend: Vec2::new(1.0, -0.5) * (0.02 * sign * gap / p.radius()),
                });
            }
            let (old_error, ev) = energy_identity(&p, &path);
            assert_eq!(ev.len(), p.element_count(), "{nr} x {nal}: all broke");
            assert!(ev.iter().all(|e| e.mode == BreakMode::Shear));
            assert!(
                old_error > 0.05,
                "{nr} x {nal}: old booking error {old_error}"
            );
        }
    }

    /// An opening with a shear force on the joint breaks every element in tension at once; the
    /// interface is then open and carries nothing: the break books the trial energy and the
    /// half-step work of the trial forces, nothing more.
    #[test]
    fn breaks_in_tension_book_the_exact_energy_drop() {
        let p = params(
            1,
            3,
            BondStrength::new(5e6, 50e6, 0.5).unwrap(),
            Microstructure::Bonded,
        );
        let mut path = vec![RelativeMotion {
            ds: Vec2::new(0.3, 0.7) * (5e6 / p.ks),
            ..Default::default()
        }];
        path.extend((0..6).map(|_| dn(1.2e6 / p.kn)));
        let (old_error, ev) = energy_identity(&p, &path);
        assert_eq!(ev.len(), 3);
        assert!(ev.iter().all(|e| e.mode == BreakMode::Tension));
        assert!(old_error > 0.01, "old booking error {old_error}");
    }

    /// A joint about to break leaves the fast path untouched (`None`, no state change), so the
    /// general path breaks it; larger layouts never take the fast path.
    #[test]
    fn fast_path_declines_breaks_and_large_layouts() {
        let weak = BondStrength::new(1.0, 1.0, 0.5).unwrap();
        let p = params(1, 3, weak, Microstructure::Bonded);
        let g = geom();
        let mut s = FlatJointState::install(&p);
        s.gap = 1e-9;
        let before = s.clone();
        let (q0, qv) = s.closure();
        let sc = Scale::of(p.radius);
        let k = RelativeMotion::default();
        assert!(FlatJoint::intact_update(&p, &g, &k, &mut s, &sc, q0, qv).is_none());
        assert_eq!(s, before);
        let p = params(2, 4, strong(), Microstructure::Bonded);
        let mut s = FlatJointState::install(&p);
        let (q0, qv) = s.closure();
        assert!(
            FlatJoint::intact_update(&p, &g, &k, &mut s, &Scale::of(p.radius), q0, qv).is_none()
        );
    }
}
