//! Per-law contact storage (structure of arrays) and the parallel force pass over it.
//!
//! A bucket holds the contacts of one law: their particle pairs, parameters, state and carried
//! frames. The force pass computes every contact of the bucket in parallel from the particle state
//! at the start of the step and writes one [`ContactOut`] per contact; nothing is accumulated into
//! particles here (the gather does that in a fixed order).

use gtm_core::contact::{
    relative_motion_on_normal, BreakEvent, ContactFrame, ContactGeometry, ContactLaw,
    PieceKinematics, RelativeMotion, StoredFrame,
};
use gtm_core::particles::ParticleStore;
use gtm_core::{Real, Vec3};
use gtm_integrate::CHUNK;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Output of one contact for one step (80 bytes: what the gather reads, and whether the contact
/// is active; a wall's normal force `F·n` is taken from the force and the contact's frame when
/// the walls are measured).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactOut {
    /// Force on piece 2 \[N\] (piece 1 receives the opposite).
    pub force: Vec3,
    /// Moments about the pieces' centres \[N m\]: `torque[0]` on piece 1,
    /// `(x_c − x1) × (−F) − M = −a1 n × F − M`, and `torque[1]` on piece 2,
    /// `(x_c − x2) × F + M = −a2 n × F + M` (an array, so that the gather picks a side by index
    /// rather than by a branch).
    pub torque: [Vec3; 2],
    /// Whether the contact carried load this step.
    pub active: bool,
}

/// Sums over one bucket for one step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BucketSums {
    /// Energy dissipated by slip \[J\].
    pub slip: Real,
    /// Energy dissipated by dashpots \[J\].
    pub dashpot: Real,
    /// Energy dissipated by bond and flat-joint element breaks \[J\] ([`LawOutput::break_work`]).
    ///
    /// [`LawOutput::break_work`]: gtm_core::contact::LawOutput::break_work
    pub bond_break: Real,
    /// Strain energy stored after the update \[J\] (only when energy is tracked).
    pub strain: Real,
    /// Number of active contacts.
    pub active: usize,
}

impl BucketSums {
    /// The sums of two passes, field by field (`self + o`).
    pub(crate) fn add(mut self, o: BucketSums) -> BucketSums {
        self.slip += o.slip;
        self.dashpot += o.dashpot;
        self.bond_break += o.bond_break;
        self.strain += o.strain;
        self.active += o.active;
        self
    }
}

/// A law's break event tagged with the bucket-local contact index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaggedBreak {
    /// Index of the contact in its bucket.
    pub contact: usize,
    /// The contact point at the break \[m\].
    pub point: Vec3,
    /// The contact frame at the break.
    pub frame: ContactFrame,
    /// The event the law emitted.
    pub event: BreakEvent,
}

/// Contacts of one law, as arrays.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Bucket<L: ContactLaw> {
    /// Piece ids: `[i, j]` particles (`i < j`) for ball–ball buckets, `[particle, wall]` for walls.
    pub pairs: Vec<[u32; 2]>,
    /// Parameters per contact.
    pub params: Vec<L::Params>,
    /// State per contact.
    pub state: Vec<L::State>,
    /// Carried contact frames (`n`, `s`; `t = n × s`).
    pub frame: Vec<StoredFrame>,
    /// Caller-supplied class tag per contact (contact class of the grain texture; 0 if unused).
    pub tag: Vec<u32>,
}

impl<L: ContactLaw> Default for Bucket<L> {
    fn default() -> Self {
        Bucket {
            pairs: Vec::new(),
            params: Vec::new(),
            state: Vec::new(),
            frame: Vec::new(),
            tag: Vec::new(),
        }
    }
}

impl<L: ContactLaw> Bucket<L> {
    /// An empty bucket with room for `n` contacts in every array (a bucket filled by `push`
    /// alone would grow each array by doubling, up to twice the memory it needs).
    pub fn with_capacity(n: usize) -> Self {
        Bucket {
            pairs: Vec::with_capacity(n),
            params: Vec::with_capacity(n),
            state: Vec::with_capacity(n),
            frame: Vec::with_capacity(n),
            tag: Vec::with_capacity(n),
        }
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when the bucket holds no contact (and so costs nothing per step).
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Append a contact.
    pub fn push(
        &mut self,
        pair: [u32; 2],
        params: L::Params,
        state: L::State,
        frame: impl Into<StoredFrame>,
        tag: u32,
    ) {
        self.pairs.push(pair);
        self.params.push(params);
        self.state.push(state);
        self.frame.push(frame.into());
        self.tag.push(tag);
    }

    /// Bytes held by the bucket: its arrays (by capacity) and the heap of its states
    /// ([`ContactLaw::state_heap_bytes`]).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.pairs.capacity() * size_of::<[u32; 2]>()
            + self.params.capacity() * size_of::<L::Params>()
            + self.state.capacity() * size_of::<L::State>()
            + self.frame.capacity() * size_of::<StoredFrame>()
            + self.tag.capacity() * size_of::<u32>()
            + self.state.iter().map(L::state_heap_bytes).sum::<usize>()
    }

    /// Release all memory.
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// How the pieces of a bucket's contacts are found.
pub(crate) trait PieceSource: Sync {
    /// [`PieceSource::gap_normal`], or `None` when the pieces are certainly apart (`gap > 0`,
    /// decided before any square root: most frictional candidates). `None` is never returned
    /// for a pair whose gap `gap_normal` gives as `≤ 0`.
    #[inline(always)]
    fn gap_normal_unless_apart(&self, pair: [u32; 2]) -> Option<(Real, Vec3)> {
        Some(self.gap_normal(pair))
    }
    /// Gap and unit normal (piece 1 → piece 2) of a pair: the cheap test done for every
    /// candidate.
    fn gap_normal(&self, pair: [u32; 2]) -> (Real, Vec3);
    /// For a pair whose gap and normal are known: the contact point `x_c`, the lever arms
    /// `a1`, `a2` along the normal (`x_c − x1 = a1 n`, `x_c − x2 = −a2 n`), the kinematics of
    /// both pieces, and the frame spin rate `½(ω1 + ω2)·n`.
    fn kinematics(&self, pair: [u32; 2], gap: Real, n: Vec3) -> PairKinematics;
}

/// What [`PieceSource::kinematics`] gives for one contact.
pub(crate) struct PairKinematics {
    /// Contact point \[m\].
    pub xc: Vec3,
    /// `x_c − x1 = a1 n` \[m\].
    pub a1: Real,
    /// `x_c − x2 = −a2 n` \[m\].
    pub a2: Real,
    /// Piece 1.
    pub p1: PieceKinematics,
    /// Piece 2.
    pub p2: PieceKinematics,
    /// Frame spin rate `½(ω1 + ω2)·n` \[rad/s\].
    pub spin: Real,
}

/// Ball–ball pieces from the particle store.
pub(crate) struct Balls<'a>(pub &'a ParticleStore);

/// Relative margin of [`PieceSource::gap_normal_unless_apart`] on `|d|² > (R1 + R2)²`: far above
/// the rounding of `|d| − R1 − R2`, so the quick test never disagrees with the gap's sign.
const APART_MARGIN: Real = 1e-9;

/// Gap `|d| − R1 − R2` and unit normal `d/|d|` (`z` for coincident centres) from the centre
/// offset `d` and its squared length.
#[inline(always)]
fn ball_gap_normal(d: Vec3, d2: Real, r1: Real, r2: Real) -> (Real, Vec3) {
    let dist = d2.sqrt();
    let n = if dist > 0.0 {
        d * (1.0 / dist)
    } else {
        Vec3::Z
    };
    (dist - r1 - r2, n)
}

impl PieceSource for Balls<'_> {
    #[inline(always)]
    fn gap_normal_unless_apart(&self, pair: [u32; 2]) -> Option<(Real, Vec3)> {
        let p = self.0;
        let (i, j) = (pair[0] as usize, pair[1] as usize);
        let d = p.pos[j] - p.pos[i];
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let rs = ri + rj;
        let d2 = d.length_squared();
        if d2 > rs * rs * (1.0 + APART_MARGIN) {
            return None;
        }
        Some(ball_gap_normal(d, d2, ri, rj))
    }

    #[inline(always)]
    fn gap_normal(&self, pair: [u32; 2]) -> (Real, Vec3) {
        let p = self.0;
        let (i, j) = (pair[0] as usize, pair[1] as usize);
        let d = p.pos[j] - p.pos[i];
        // `length()` is `sqrt(length_squared())`: the same arithmetic as before.
        ball_gap_normal(d, d.length_squared(), p.radius[i], p.radius[j])
    }

    #[inline(always)]
    fn kinematics(&self, pair: [u32; 2], gap: Real, n: Vec3) -> PairKinematics {
        let p = self.0;
        let (i, j) = (pair[0] as usize, pair[1] as usize);
        let x1 = p.pos[i];
        let a1 = p.radius[i] + 0.5 * gap;
        let (w1, w2) = (p.omega[i], p.omega[j]);
        PairKinematics {
            xc: x1 + n * a1,
            a1,
            a2: p.radius[j] + 0.5 * gap,
            p1: PieceKinematics {
                x: x1,
                v: p.vel[i],
                w: w1,
            },
            p2: PieceKinematics {
                x: p.pos[j],
                v: p.vel[j],
                w: w2,
            },
            spin: 0.5 * (w1 + w2).dot(n),
        }
    }
}

/// Ball–wall pieces: the wall surface geometry and velocity at the contact point.
pub(crate) struct BallsAndWalls<'a> {
    pub particles: &'a ParticleStore,
    pub walls: &'a [crate::wall::Wall],
}

impl PieceSource for BallsAndWalls<'_> {
    #[inline]
    fn gap_normal(&self, pair: [u32; 2]) -> (Real, Vec3) {
        let i = pair[0] as usize;
        let w = &self.walls[pair[1] as usize];
        let g = w
            .shape
            .geometry(self.particles.pos[i], self.particles.radius[i]);
        (g.gap, g.normal)
    }

    #[inline]
    fn kinematics(&self, pair: [u32; 2], gap: Real, n: Vec3) -> PairKinematics {
        let p = self.particles;
        let i = pair[0] as usize;
        let w = &self.walls[pair[1] as usize];
        let a1 = p.radius[i] + 0.5 * gap;
        let xc = p.pos[i] + n * a1;
        // A wall does not spin: the frame spins with half the ball's spin about n. The wall's
        // piece is its surface point at the contact point: no lever arm (`a2 = 0`).
        PairKinematics {
            xc,
            a1,
            a2: 0.0,
            p1: PieceKinematics {
                x: p.pos[i],
                v: p.vel[i],
                w: p.omega[i],
            },
            p2: PieceKinematics {
                x: xc,
                v: w.surface_velocity(n),
                w: Vec3::ZERO,
            },
            spin: 0.5 * p.omega[i].dot(n),
        }
    }
}

/// Per-chunk partial results of a force pass, kept between steps so that a pass allocates
/// nothing (the break vectors stay empty unless something breaks).
pub(crate) type ChunkSums = Vec<(BucketSums, Vec<TaggedBreak>)>;

/// Contacts of a bonded bucket whose geometry is evaluated together before their laws run
/// ([`force_pass`]).
const BATCH: usize = 16;

/// What the geometry phases of a bonded batch hand to its law phase.
#[derive(Clone, Copy, Default)]
struct Prepared {
    geometry: ContactGeometry,
    motion: RelativeMotion,
    a1: Real,
    a2: Real,
}

impl Prepared {
    /// The geometry of a contact with gap `gap`, pair kinematics `pk` and frame `fr` (already
    /// carried onto the new normal), and the relative motion on that frame over `dt`.
    #[inline(always)]
    fn new(gap: Real, pk: &PairKinematics, fr: ContactFrame, dt: Real) -> Self {
        Prepared {
            geometry: ContactGeometry {
                gap,
                point: pk.xc,
                frame: fr,
            },
            motion: relative_motion_on_normal(&fr, pk.a1, pk.a2, &pk.p1, &pk.p2, dt),
            a1: pk.a1,
            a2: pk.a2,
        }
    }
}

/// The law of one contact whose geometry and relative motion are known, and its output: the
/// break events (tagged with the contact), the output the gather reads, and the sums.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn run_law<L: ContactLaw>(
    idx: usize,
    params: &L::Params,
    state: &mut L::State,
    prep: &Prepared,
    dt: Real,
    track_energy: bool,
    out: &mut ContactOut,
    events: &mut Vec<BreakEvent>,
    tagged: &mut Vec<TaggedBreak>,
    sums: &mut BucketSums,
) {
    let Prepared {
        geometry: ref g,
        motion: ref kin,
        a1,
        a2,
    } = *prep;
    let lo = L::force(params, g, kin, dt, state, events);
    for ev in events.drain(..) {
        tagged.push(TaggedBreak {
            contact: idx,
            point: g.point,
            frame: g.frame,
            event: ev,
        });
    }
    let f = lo.force;
    let nf = g.frame.n.cross(f);
    *out = ContactOut {
        force: f,
        torque: [-(nf * a1) - lo.moment, lo.moment - nf * a2],
        active: lo.active,
    };
    sums.slip += lo.slip_work;
    sums.dashpot += lo.dashpot_work;
    sums.bond_break += lo.break_work;
    if lo.active {
        sums.active += 1;
    }
    if track_energy {
        sums.strain += L::strain_energy(params, state);
    }
}

/// The force pass over one bucket. `ALWAYS`: run the law even when the pieces are apart (bonded
/// laws); otherwise a contact with positive gap is reset and skipped (frictional contacts).
/// Returns the sums; break events are appended to `breaks` in contact order.
///
/// A bonded bucket runs in batches of [`BATCH`] contacts, each in three loops: the gaps and
/// normals of the batch, then the kinematics, the carried frames and the relative motions, then
/// the laws. Each contact's arithmetic is exactly that of one loop over everything (the results
/// are bit for bit the same); the split only shortens the dependency chain of a loop body (a
/// square root and divisions, then the frame's normalisation, then the law), so that the
/// processor overlaps the chains of neighbouring contacts instead of waiting on each.
pub(crate) fn force_pass<L: ContactLaw, S: PieceSource, const ALWAYS: bool>(
    b: &mut Bucket<L>,
    src: &S,
    dt: Real,
    track_energy: bool,
    out: &mut [ContactOut],
    breaks: &mut Vec<TaggedBreak>,
    results: &mut ChunkSums,
) -> BucketSums {
    debug_assert_eq!(out.len(), b.len());
    b.state
        .par_chunks_mut(CHUNK)
        .zip(b.frame.par_chunks_mut(CHUNK))
        .zip(out.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, ((state, frame), out))| {
            let base = c * CHUNK;
            let mut sums = BucketSums::default();
            let mut tagged = Vec::new();
            let mut events: Vec<BreakEvent> = Vec::new();
            // Every array of the chunk with the same length: the loop indexes them unchecked.
            let len = state.len();
            let pairs = &b.pairs[base..base + len];
            let params = &b.params[base..base + len];
            let (frame, out) = (&mut frame[..len], &mut out[..len]);
            if ALWAYS {
                let mut gn = [(0.0, Vec3::ZERO); BATCH];
                let mut prep = [Prepared::default(); BATCH];
                let mut k0 = 0;
                while k0 < len {
                    let m = BATCH.min(len - k0);
                    let (pairs, frame) = (&pairs[k0..k0 + m], &mut frame[k0..k0 + m]);
                    let (gn, prep) = (&mut gn[..m], &mut prep[..m]);
                    for q in 0..m {
                        gn[q] = src.gap_normal(pairs[q]);
                    }
                    for q in 0..m {
                        let (gap, n) = gn[q];
                        let pk = src.kinematics(pairs[q], gap, n);
                        let fr = frame[q].carried(n, pk.spin * dt);
                        frame[q] = fr.into();
                        prep[q] = Prepared::new(gap, &pk, fr, dt);
                    }
                    let (params, state, out) = (
                        &params[k0..k0 + m],
                        &mut state[k0..k0 + m],
                        &mut out[k0..k0 + m],
                    );
                    for q in 0..m {
                        run_law::<L>(
                            base + k0 + q,
                            &params[q],
                            &mut state[q],
                            &prep[q],
                            dt,
                            track_energy,
                            &mut out[q],
                            &mut events,
                            &mut tagged,
                            &mut sums,
                        );
                    }
                    k0 += m;
                }
                return (sums, tagged);
            }
            for k in 0..len {
                let idx = base + k;
                let pair = pairs[k];
                let touching = src
                    .gap_normal_unless_apart(pair)
                    .filter(|&(gap, _)| gap <= 0.0 || gap.is_nan());
                let Some((gap, n)) = touching else {
                    // Apart: a frictional contact carries nothing and forgets its history (the
                    // state and output are written only when they are not already reset, so
                    // that the many candidates that stay apart cost no stores).
                    if state[k] != L::State::default() {
                        state[k] = L::State::default();
                    }
                    if out[k].active {
                        out[k] = ContactOut::default();
                    }
                    continue;
                };
                let pk = src.kinematics(pair, gap, n);
                let params = &params[k];
                let stored = &mut frame[k];
                let fr = if !L::is_bonded(params, &state[k]) && stored.n.dot(n) < 0.5 {
                    // Fresh frame for a (re)activated frictional contact.
                    ContactFrame::from_normal(n)
                } else {
                    stored.carried(n, pk.spin * dt)
                };
                *stored = fr.into();
                run_law::<L>(
                    idx,
                    params,
                    &mut state[k],
                    &Prepared::new(gap, &pk, fr, dt),
                    dt,
                    track_energy,
                    &mut out[k],
                    &mut events,
                    &mut tagged,
                    &mut sums,
                );
            }
            (sums, tagged)
        })
        .collect_into_vec(results);
    let mut total = BucketSums::default();
    for (s, t) in results.iter_mut() {
        total = total.add(*s);
        breaks.append(t);
    }
    total
}
