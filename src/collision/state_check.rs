//! Exact collision check at one pose: every checked pair (all pairs minus allowed contacts),
//! with padding, plus the axis limits.
//!
//! Broad phase: world-space AABBs give a lower bound of each pair's distance; pairs are
//! visited from the smallest bound up and the exact (GJK) distance is computed only while the
//! bound is below the best distance found. The hot path ([`StateChecker::clearance`]) allocates
//! nothing once its [`Scratch`] has grown to the instrument's size.

use std::cell::RefCell;
use std::sync::Arc;

use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::math::Pose as Iso;

use crate::math::aabb_distance;
use crate::model::upright::{self, Upright};
use crate::model::{Axis, Body, Frame, Instrument, Pose};

/// Reusable buffers for the checks (one per thread).
#[derive(Default, Clone, Debug)]
pub struct Scratch {
    pub(crate) poses: Vec<Iso>,
    pub(crate) aabbs: Vec<Aabb>,
    /// `stamp[i] == epoch` when body i is placed for the current frames.
    stamp: Vec<u64>,
    epoch: u64,
    upright: Vec<Option<Upright>>,
    frames: Vec<Iso>,
    order: Vec<(f64, u32)>,
}

/// The closest checked pair at a pose.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Clearance {
    /// Padded distance in metres; <= 0 means the pair touches or overlaps. `f64::INFINITY`
    /// when the instrument has no moving pairs.
    pub distance_m: f64,
    /// Index into [`Instrument::pairs`].
    pub pair: Option<usize>,
}

impl Clearance {
    pub fn collides(&self) -> bool {
        self.distance_m <= 0.0
    }
}

/// An axis outside its limits.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitViolation {
    pub axis: Axis,
    pub value_deg: f64,
    pub lower_deg: f64,
    pub upper_deg: f64,
}

/// Full answer for one pose.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseReport {
    pub pose: Pose,
    /// Some checked pair touches or overlaps.
    pub collides: bool,
    pub limits_ok: bool,
    pub limit_violations: Vec<LimitViolation>,
    /// Names of every touching pair.
    pub contacts: Vec<[String; 2]>,
    /// Minimum padded distance over checked pairs, metres (0 when colliding).
    pub clearance_m: f64,
    /// The pair that sets the clearance.
    pub closest: Option<[String; 2]>,
}

impl PoseReport {
    /// The touching pairs as `'a' touches 'b', ...`.
    pub fn contacts_text(&self) -> String {
        let pairs: Vec<String> = self
            .contacts
            .iter()
            .map(|[a, b]| format!("'{a}' touches '{b}'"))
            .collect();
        pairs.join(", ")
    }
}

/// Pose checks on one instrument. Cheap to clone, `Send + Sync`.
#[derive(Clone, Debug)]
pub struct StateChecker {
    inst: Arc<Instrument>,
    /// Placement of bodies on frames no axis moves (floor, mono.in).
    fixed: Vec<Option<Placed>>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl StateChecker {
    pub fn new(inst: Arc<Instrument>) -> StateChecker {
        let frames = inst.frame_poses(&inst.current);
        let fixed = (0..inst.bodies.len())
            .map(|i| {
                let b = &inst.bodies[i];
                b.frame
                    .chain()
                    .is_empty()
                    .then(|| place(b, &frames[b.frame.index()]))
            })
            .collect();
        StateChecker { inst, fixed }
    }

    pub fn instrument(&self) -> &Instrument {
        &self.inst
    }

    pub fn instrument_arc(&self) -> &Arc<Instrument> {
        &self.inst
    }

    /// Places every body at the pose into the scratch buffers.
    pub(crate) fn place(&self, q: &Pose, s: &mut Scratch) {
        let frames = self.inst.frame_poses(q);
        self.place_frames(&frames, s);
    }

    pub(crate) fn place_frames(&self, frames: &[Iso; Frame::COUNT], s: &mut Scratch) {
        self.set_frames_lazy(frames, s);
        for i in 0..self.inst.bodies.len() {
            self.ensure_placed(i, s);
        }
    }

    /// Sets the frames; bodies are placed on demand by [`Self::ensure_placed`].
    pub(crate) fn set_frames_lazy(&self, frames: &[Iso; Frame::COUNT], s: &mut Scratch) {
        let n = self.inst.bodies.len();
        s.poses.resize(n, Iso::IDENTITY);
        s.aabbs.resize(n, Aabb::new_invalid());
        s.stamp.resize(n, 0);
        s.upright.resize(n, None);
        s.epoch += 1;
        s.frames.clear();
        s.frames.extend_from_slice(frames);
    }

    /// Places body `i` for the current frames if it is not placed yet.
    #[inline]
    pub(crate) fn ensure_placed(&self, i: usize, s: &mut Scratch) {
        if s.stamp[i] == s.epoch {
            return;
        }
        s.stamp[i] = s.epoch;
        let p = match &self.fixed[i] {
            Some(p) => *p,
            None => {
                let b = &self.inst.bodies[i];
                place(b, &s.frames[b.frame.index()])
            }
        };
        s.poses[i] = p.iso;
        s.aabbs[i] = p.aabb;
        s.upright[i] = p.upright;
    }

    /// Places the two bodies of a pair (lazy mode).
    #[inline]
    pub(crate) fn ensure_pair(&self, pair: usize, s: &mut Scratch) {
        let p = &self.inst.pairs[pair];
        self.ensure_placed(p.a, s);
        self.ensure_placed(p.b, s);
    }

    /// Lower bound of a pair's padded distance from the placed AABBs.
    pub(crate) fn pair_bound(&self, pair: usize, s: &Scratch) -> f64 {
        let p = &self.inst.pairs[pair];
        aabb_distance(&s.aabbs[p.a], &s.aabbs[p.b])
    }

    /// Exact padded distance of a pair at the placed pose (<= 0: contact).
    pub(crate) fn pair_exact(&self, pair: usize, s: &Scratch) -> f64 {
        let p = &self.inst.pairs[pair];
        let (a, b) = (&self.inst.bodies[p.a], &self.inst.bodies[p.b]);
        let d = match (&s.upright[p.a], &s.upright[p.b]) {
            (Some(ua), Some(ub)) => upright::distance(ua, ub),
            _ => crate::model::shape_distance(&s.poses[p.a], &a.shape, &s.poses[p.b], &b.shape),
        };
        d - a.padding_m - b.padding_m
    }

    /// The exact minimum padded distance over all checked pairs at a placed pose: the pair
    /// with the smallest AABB bound is measured first, then only pairs whose bound is below
    /// the best distance so far (no sorting: O(pairs) bounds, few exact queries).
    pub(crate) fn clearance_placed(&self, s: &mut Scratch) -> Clearance {
        let np = self.inst.pairs.len();
        let mut order = std::mem::take(&mut s.order);
        order.clear();
        let mut first = (f64::INFINITY, usize::MAX);
        for i in 0..np {
            let b = self.pair_bound(i, s);
            order.push((b, i as u32));
            if b < first.0 {
                first = (b, i);
            }
        }
        let mut best = Clearance {
            distance_m: f64::INFINITY,
            pair: None,
        };
        if first.1 != usize::MAX {
            best = Clearance {
                distance_m: self.pair_exact(first.1, s),
                pair: Some(first.1),
            };
            for &(bound, i) in &order {
                if best.distance_m <= 0.0 {
                    break;
                }
                if bound >= best.distance_m || i as usize == first.1 {
                    continue;
                }
                let d = self.pair_exact(i as usize, s);
                if d < best.distance_m {
                    best = Clearance {
                        distance_m: d,
                        pair: Some(i as usize),
                    };
                }
            }
        }
        s.order = order;
        best
    }

    /// Minimum padded distance at a pose (no limit check). Allocation-free with a warm scratch.
    pub fn clearance(&self, q: &Pose, s: &mut Scratch) -> Clearance {
        self.place(q, s);
        self.clearance_placed(s)
    }

    /// Free of collisions and within limits.
    pub fn is_free(&self, q: &Pose, s: &mut Scratch) -> bool {
        self.inst.limit_violation(q).is_none() && !self.clearance(q, s).collides()
    }

    /// Every limit violation at a pose.
    pub fn limit_violations(&self, q: &Pose) -> Vec<LimitViolation> {
        Axis::ALL
            .into_iter()
            .filter(|a| !self.inst.axis(*a).within_limits(q.get(*a)))
            .map(|a| {
                let s = self.inst.axis(a);
                LimitViolation {
                    axis: a,
                    value_deg: q.get(a),
                    lower_deg: s.lower_deg,
                    upper_deg: s.upper_deg,
                }
            })
            .collect()
    }

    /// Names of a pair's bodies.
    pub fn pair_names(&self, pair: usize) -> [String; 2] {
        let p = &self.inst.pairs[pair];
        [
            self.inst.bodies[p.a].name.clone(),
            self.inst.bodies[p.b].name.clone(),
        ]
    }

    /// The full report for one pose: limits, every touching pair, the clearance.
    pub fn check_pose(&self, q: &Pose) -> PoseReport {
        SCRATCH.with(|cell| {
            let s = &mut cell.borrow_mut();
            let c = self.clearance(q, s);
            let mut contacts = Vec::new();
            if c.collides() {
                for i in 0..self.inst.pairs.len() {
                    if self.pair_bound(i, s) <= 0.0 && self.pair_exact(i, s) <= 0.0 {
                        contacts.push(self.pair_names(i));
                    }
                }
            }
            let limit_violations = self.limit_violations(q);
            PoseReport {
                pose: *q,
                collides: c.collides(),
                limits_ok: limit_violations.is_empty(),
                limit_violations,
                contacts,
                clearance_m: c.distance_m.max(0.0),
                closest: c.pair.map(|p| self.pair_names(p)),
            }
        })
    }
}

/// A body placed in the world.
#[derive(Copy, Clone, Debug)]
struct Placed {
    iso: Iso,
    aabb: Aabb,
    upright: Option<Upright>,
}

/// Places a body by its frame's pose; the AABB includes the padding.
fn place(b: &Body, frame: &Iso) -> Placed {
    let iso = *frame * b.local;
    let upright = b.upright.map(|u| u.place(frame));
    let aabb = match upright {
        Some(u) => upright_aabb(&u),
        None => b.shape.aabb(&iso),
    };
    let aabb = if b.padding_m > 0.0 {
        aabb.loosened(b.padding_m)
    } else {
        aabb
    };
    Placed { iso, aabb, upright }
}

fn upright_aabb(u: &Upright) -> Aabb {
    use parry3d::math::Vector;
    let (x, y, ex, ey, z0, z1) = match *u {
        Upright::Rect {
            x,
            y,
            c,
            s,
            hx,
            hy,
            z0,
            z1,
        } => (
            x,
            y,
            c.abs() * hx + s.abs() * hy,
            s.abs() * hx + c.abs() * hy,
            z0,
            z1,
        ),
        Upright::Disk { x, y, r, z0, z1 } => (x, y, r, r, z0, z1),
        Upright::Ball { x, y, z, r } => (x, y, r, r, z - r, z + r),
    };
    Aabb::new(
        Vector::new(x - ex, y - ey, z0),
        Vector::new(x + ex, y + ey, z1),
    )
}
