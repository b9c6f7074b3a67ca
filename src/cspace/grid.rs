//! Grid sampling of the configuration plane. Angles are MOTOR degrees. Cell (i, j) is
//! sampled at (x0 + i·dx, y0 + j·dy): row j = 0 is the lowest y angle.
//!
//! [`Grid::compute`] gives exactly the verdicts of [`Grid::compute_brute_force`] (one limit
//! check and one exact clearance per cell) but decides whole blocks of cells at once:
//!
//! - **Limits** are intervals per axis, and in the plane every axis follows x alone, y alone
//!   or neither, so a cell is in limits iff its column and its row are: both are tabulated
//!   once, and the geometry is only looked at inside the in-limits box.
//! - **Geometry**: every checked pair carries lever arms ([`crate::model::Pair::lever_m`],
//!   metres per radian) that bound how fast its distance changes with each axis. Moving x (a4)
//!   by Δx also moves a3 by Δx/2 (`held_a3 = half_a4`); moving y (a2 or a6) moves a1 (a5) by
//!   Δy/2. So pair p's (signed) distance changes by at most `r_p = Lx_p·|Δx| + Ly_p·|Δy|` with
//!   `Lx_p = lever[a4] + ½·lever[a3]`, `Ly_p = lever[y] + ½·lever[crystal(y)]`. Measured at
//!   the centre of a block whose cells lie within (hx, hy) of it, pair p is **free over the
//!   block** when its padded distance exceeds `r_p` (the AABB lower bound first, the exact
//!   distance only when that does not suffice), and the block is all **collision** when one
//!   pair's padded signed distance (minus the penetration depth when the shapes overlap)
//!   stays <= 0 after adding `r_p`. A block all of whose pairs are free is free; otherwise it
//!   is split (a quadtree, split along the angularly longer side) and its children only look
//!   at the pairs that were not free over it. Down at one cell the same certificate (with
//!   r = 0, over those few pairs) decides the cell; only cells where a pair is within the
//!   margin of contact get the full clearance query the brute force makes.
//! - Distances for box and cylinder pairs come in closed form ([`super::blocks`]: both are
//!   vertical prisms in every pose), others from the checker (GJK) and parry's `contact`.
//! - Top-level tiles (about [`TILE_DEG`] on a side) run in parallel on rayon.
//!
//! Why it equals the brute force: a certificate needs the bound to clear the threshold by
//! [`CERT_MARGIN_M`] + [`CERT_REL`] × the distance, far above the round-off of the closed
//! forms and the convergence tolerance of the checker's GJK, so the checker evaluates every
//! certified cell the same way. (This relies on the checker's distances being exact up to
//! such tolerances: closed forms for upright shapes, GJK otherwise — not parry3d 0.31's
//! cuboid–cuboid `query::distance`, which can overestimate separations; see the test
//! `blocks::tests::parry_cuboid_distance_overestimates`.) Tests compare with the brute force
//! on the default instrument, the reference instruments and random ones.

use std::fmt;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::blocks::{prism_signed_distance, Prism};
use crate::collision::{Scratch, StateChecker};
use crate::model::params::HeldA3;
use crate::model::{Axis, Instrument, Pose};

/// State of one grid cell.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Cell {
    Free = 0,
    Collision = 1,
    OutOfLimits = 2,
}

/// Which plane is sampled, where, and how the other axes are held.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneSpec {
    /// Always a4.
    pub x_axis: Axis,
    /// a2 (fixed kf) or a6 (fixed ki).
    pub y_axis: Axis,
    pub x0_deg: f64,
    pub dx_deg: f64,
    pub nx: usize,
    pub y0_deg: f64,
    pub dy_deg: f64,
    pub ny: usize,
    /// Values of the axes that are not sampled (before the held-angle rules).
    pub base: Pose,
    pub held_a3: HeldA3,
}

impl PlaneSpec {
    /// The plane of an instrument over its limits plus `margin_cells`, at `dx` × `dy` degrees.
    pub fn for_instrument(inst: &Instrument, dx_deg: f64, dy_deg: f64) -> PlaneSpec {
        let (x_axis, y_axis) = inst.params.kinematics.fixed.plane_axes();
        let margin = inst.params.cspace.margin_cells as f64;
        let range = |a: Axis, d: f64| {
            let s = inst.axis(a);
            let (lo, hi) = if s.wrap {
                (-180.0, 180.0)
            } else {
                (s.lower_deg, s.upper_deg)
            };
            let lo = lo - margin * d;
            let n = ((hi + margin * d - lo) / d).floor() as usize + 1;
            (lo, n)
        };
        let (x0, nx) = range(x_axis, dx_deg);
        let (y0, ny) = range(y_axis, dy_deg);
        PlaneSpec {
            x_axis,
            y_axis,
            x0_deg: x0,
            dx_deg,
            nx,
            y0_deg: y0,
            dy_deg,
            ny,
            base: inst.current,
            held_a3: inst.params.cspace.held_a3.clone(),
        }
    }

    /// [`Self::for_instrument`] at the instrument's own `cspace` resolution
    /// (`resolution_deg` in x, `resolution_y_deg` or else `resolution_deg` in y).
    pub fn default_for(inst: &Instrument) -> PlaneSpec {
        let (dx, dy) = inst.params.cspace.resolution_xy_deg();
        PlaneSpec::for_instrument(inst, dx, dy)
    }

    pub fn x_of(&self, i: usize) -> f64 {
        self.x0_deg + i as f64 * self.dx_deg
    }

    pub fn y_of(&self, j: usize) -> f64 {
        self.y0_deg + j as f64 * self.dy_deg
    }

    /// Number of cells, `nx * ny`.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The full pose sampled at plane point (x, y): a1 = a2/2, a5 = a6/2 (for the sampled and
    /// the held arm alike), a3 = a4/2 or held, everything else from `base`.
    pub fn pose_at(&self, x_deg: f64, y_deg: f64) -> Pose {
        let mut q = self.base;
        q.set(self.x_axis, x_deg);
        q.set(self.y_axis, y_deg);
        if self.held_a3 == HeldA3::HalfA4 {
            q.set(Axis::A3, 0.5 * x_deg);
        }
        q.set(Axis::A1, 0.5 * q.get(Axis::A2));
        q.set(Axis::A5, 0.5 * q.get(Axis::A6));
        q
    }

    /// The pose sampled at cell (i, j).
    pub fn pose_of(&self, i: usize, j: usize) -> Pose {
        self.pose_at(self.x_of(i), self.y_of(j))
    }

    /// True for the planes the block algorithm handles: x = a4, y = a2 or a6.
    fn is_standard(&self) -> bool {
        self.x_axis == Axis::A4 && matches!(self.y_axis, Axis::A2 | Axis::A6)
    }

    /// The axes whose value follows x, and those that follow y (standard planes only).
    fn dependent_axes(&self) -> (Vec<Axis>, Vec<Axis>) {
        let mut xs = vec![Axis::A4];
        if self.held_a3 == HeldA3::HalfA4 {
            xs.push(Axis::A3);
        }
        let ys = match self.y_axis {
            Axis::A2 => vec![Axis::A2, Axis::A1],
            _ => vec![Axis::A6, Axis::A5],
        };
        (xs, ys)
    }
}

/// A sampled plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub spec: PlaneSpec,
    /// Row-major, index `j * nx + i`.
    pub cells: Vec<Cell>,
}

/// How a grid was computed. Every in-limits cell is counted once, in `block_free`,
/// `block_collision`, `single_free`, `single_collision` or `checked`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GridStats {
    /// All cells, `nx * ny`.
    pub cells: usize,
    /// Cells outside the axis limits (decided from the per-axis intervals, no geometry).
    pub out_of_limits: usize,
    /// In-limits cells decided free by the certificate of a block of >= 2 cells.
    pub block_free: usize,
    /// In-limits cells decided colliding by the certificate of a block of >= 2 cells.
    pub block_collision: usize,
    /// Cells decided free by the certificate at the cell itself, over the pairs that the
    /// enclosing blocks left undecided (no full clearance query).
    pub single_free: usize,
    /// Cells decided colliding by the certificate at the cell itself.
    pub single_collision: usize,
    /// Cells checked by the full exact clearance query (as the brute force does), because a
    /// pair is within the certificates' margin of contact there.
    pub checked: usize,
    /// Certificates tried on blocks of >= 2 cells.
    pub block_tests: usize,
    /// Certificates tried at single cells.
    pub cell_tests: usize,
    /// Exact pair distances computed by the certificates (closed forms for box and
    /// cylinder pairs, GJK otherwise).
    pub exact_distances: usize,
    /// Penetration depths the certificates asked parry for (`parry3d::query::contact`:
    /// balls, capsules; boxes and cylinders have closed forms).
    pub penetration_depths: usize,
    /// Top-level tiles run in parallel.
    pub tiles: usize,
    /// Checked pairs of the instrument.
    pub pairs: usize,
    /// False when the plane is not x = a4, y = a2|a6 and every cell was checked.
    pub used_blocks: bool,
    /// Wall-clock time of the computation.
    pub elapsed: Duration,
}

impl GridStats {
    /// In-limits cells.
    pub fn inside(&self) -> usize {
        self.block_free
            + self.block_collision
            + self.single_free
            + self.single_collision
            + self.checked
    }

    /// Fraction of the in-limits cells decided by blocks of >= 2 cells.
    pub fn block_fraction(&self) -> f64 {
        let inside = self.inside();
        if inside == 0 {
            1.0
        } else {
            (self.block_free + self.block_collision) as f64 / inside as f64
        }
    }

    /// Fraction of the in-limits cells that needed the full clearance query.
    pub fn checked_fraction(&self) -> f64 {
        self.checked as f64 / self.inside().max(1) as f64
    }
}

impl fmt::Display for GridStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} cells ({} out of limits) in {:.1} ms: blocks {} free + {} collision ({:.2}% of in-limits), single-cell certificates {} free + {} collision, {} full checks ({:.3}%); {} block + {} cell tests, {} exact distances, {} parry depths; {} tiles, {} pairs",
            self.cells,
            self.out_of_limits,
            self.elapsed.as_secs_f64() * 1e3,
            self.block_free,
            self.block_collision,
            100.0 * self.block_fraction(),
            self.single_free,
            self.single_collision,
            self.checked,
            100.0 * self.checked_fraction(),
            self.block_tests,
            self.cell_tests,
            self.exact_distances,
            self.penetration_depths,
            self.tiles,
            self.pairs,
        )
    }
}

/// Angular size of the top-level tiles, degrees per side (at least 1 cell).
pub const TILE_DEG: f64 = 16.0;
/// Safety margin of the block certificates, metres: a block is decided only when the bound
/// clears the threshold by this much plus [`CERT_REL`] times the distance involved, so that
/// the checker's own distances at the cells (GJK converges to a relative tolerance; we saw
/// errors of 5e-6 relative on cylinders) cannot decide a cell differently.
pub const CERT_MARGIN_M: f64 = 1e-6;
/// Relative part of the certificates' margin (see [`CERT_MARGIN_M`]).
pub const CERT_REL: f64 = 1e-4;
/// Penetration-depth queries by parry (EPA) per block test at most (prisms have closed forms).
const MAX_DEPTH_QUERIES: usize = 2;

/// Per-thread counters.
#[derive(Default, Clone, Copy)]
struct Counts {
    block_free: usize,
    block_collision: usize,
    single_free: usize,
    single_collision: usize,
    cell_tests: usize,
    checked: usize,
    block_tests: usize,
    exact: usize,
    depth: usize,
}

impl Counts {
    fn add(mut self, o: Counts) -> Counts {
        self.block_free += o.block_free;
        self.block_collision += o.block_collision;
        self.single_free += o.single_free;
        self.single_collision += o.single_collision;
        self.cell_tests += o.cell_tests;
        self.checked += o.checked;
        self.block_tests += o.block_tests;
        self.exact += o.exact;
        self.depth += o.depth;
        self
    }
}

enum Verdict {
    Free,
    Collision,
    Unknown,
}

/// Everything the block recursion reads.
struct Ctx<'a> {
    checker: &'a StateChecker,
    spec: &'a PlaneSpec,
    /// Per pair: (Lx, Ly) in metres per radian of x and y.
    lever: Vec<(f64, f64)>,
    /// Largest Lx, Ly over pairs (for the split direction).
    lmax: (f64, f64),
    /// Per pair: the sum of both bodies' paddings, metres.
    pad: Vec<f64>,
    /// Per body: its shape as a vertical prism, when it is one (closed-form distances).
    prisms: Vec<Option<Prism>>,
    col_ok: Vec<bool>,
    row_ok: Vec<bool>,
    /// Prefix counts of `col_ok` / `row_ok` (`n[k]` = in-limits columns below k).
    col_n: Vec<usize>,
    row_n: Vec<usize>,
    /// |dx|, |dy| in radians.
    step_rad: (f64, f64),
}

/// A tile's result, in its own row-major layout.
enum TileCells {
    Uniform(Cell),
    Cells(Vec<Cell>),
}

struct Tile {
    i0: usize,
    j0: usize,
    w: usize,
    h: usize,
}

/// Scratch of one recursion: the checker's buffers and the candidate lists.
#[derive(Default)]
struct Work {
    s: Scratch,
    cand: Vec<(f64, u32)>,
    /// Overlapping pairs for parry's depth: (box bound - depth needed, depth needed, pair).
    deep: Vec<(f64, f64, u32)>,
    /// Stack of active-pair lists: a block's list is a range of it, its children's lists
    /// are pushed behind it.
    active: Vec<u32>,
    counts: Counts,
}

/// A block of cells [i0, i1) × [j0, j1).
#[derive(Copy, Clone)]
struct Block {
    i0: usize,
    i1: usize,
    j0: usize,
    j1: usize,
}

impl<'a> Ctx<'a> {
    fn new(checker: &'a StateChecker, spec: &'a PlaneSpec) -> Ctx<'a> {
        let inst = checker.instrument();
        let half_a3 = spec.held_a3 == HeldA3::HalfA4;
        let crystal = if spec.y_axis == Axis::A2 {
            Axis::A1
        } else {
            Axis::A5
        };
        let lever: Vec<(f64, f64)> = inst
            .pairs
            .iter()
            .map(|p| {
                let l = &p.lever_m;
                let lx = l[Axis::A4.index()]
                    + if half_a3 {
                        0.5 * l[Axis::A3.index()]
                    } else {
                        0.0
                    };
                let ly = l[spec.y_axis.index()] + 0.5 * l[crystal.index()];
                (lx, ly)
            })
            .collect();
        let lmax = lever
            .iter()
            .fold((0.0f64, 0.0f64), |m, l| (m.0.max(l.0), m.1.max(l.1)));
        let pad = inst
            .pairs
            .iter()
            .map(|p| inst.bodies[p.a].padding_m + inst.bodies[p.b].padding_m)
            .collect();

        // Limits: each axis follows x, y or neither.
        let (xs, ys) = spec.dependent_axes();
        let ok =
            |q: &Pose, axes: &[Axis]| axes.iter().all(|a| inst.axis(*a).within_limits(q.get(*a)));
        let others: Vec<Axis> = Axis::ALL
            .into_iter()
            .filter(|a| !xs.contains(a) && !ys.contains(a))
            .collect();
        let (x_ref, y_ref) = (spec.x_of(0), spec.y_of(0));
        let base_ok = ok(&spec.pose_at(x_ref, y_ref), &others);
        let col_ok: Vec<bool> = (0..spec.nx)
            .map(|i| base_ok && ok(&spec.pose_at(spec.x_of(i), y_ref), &xs))
            .collect();
        let row_ok: Vec<bool> = (0..spec.ny)
            .map(|j| base_ok && ok(&spec.pose_at(x_ref, spec.y_of(j)), &ys))
            .collect();
        let prefix = |v: &[bool]| {
            std::iter::once(0)
                .chain(v.iter().scan(0, |n, b| {
                    *n += *b as usize;
                    Some(*n)
                }))
                .collect::<Vec<usize>>()
        };
        let (col_n, row_n) = (prefix(&col_ok), prefix(&row_ok));
        Ctx {
            checker,
            spec,
            lever,
            lmax,
            pad,
            prisms: inst.bodies.iter().map(Prism::of).collect(),
            col_ok,
            row_ok,
            col_n,
            row_n,
            step_rad: (
                spec.dx_deg.abs().to_radians(),
                spec.dy_deg.abs().to_radians(),
            ),
        }
    }

    fn in_limits(&self, i: usize, j: usize) -> bool {
        self.col_ok[i] && self.row_ok[j]
    }

    /// The exact verdict of one cell (as the brute force computes it), limits aside.
    fn check_cell(&self, i: usize, j: usize, w: &mut Work) -> Cell {
        w.counts.checked += 1;
        let q = self.spec.pose_of(i, j);
        if self.checker.clearance(&q, &mut w.s).collides() {
            Cell::Collision
        } else {
            Cell::Free
        }
    }

    /// Certificate for every pose within (hx, hy) radians of `q` in x and y, looking only at
    /// the pairs `w.active[act.0..act.1]` (the others are free over an enclosing block).
    /// On `Unknown`, the pairs that are not proven free over this block are pushed onto
    /// `w.active` for the children.
    fn block_test(&self, q: &Pose, hx: f64, hy: f64, act: (usize, usize), w: &mut Work) -> Verdict {
        let checker = self.checker;
        let inst = checker.instrument();
        let frames = inst.frame_poses(q);
        let s = &mut w.s;
        checker.set_frames_lazy(&frames, s);
        // The round-off of the sampled angles (x0 + i·dx) against the exact offsets.
        let slack = 1e-12 * (1.0 + hx + hy);
        let reach = |p: usize| {
            let (lx, ly) = self.lever[p];
            lx * (hx + slack) + ly * (hy + slack)
        };
        let cand = &mut w.cand;
        cand.clear();
        for &p in &w.active[act.0..act.1] {
            let p = p as usize;
            checker.ensure_pair(p, s);
            let lb = checker.pair_bound(p, s);
            if lb <= reach(p) + CERT_MARGIN_M {
                cand.push((lb, p as u32));
            }
        }
        if cand.is_empty() {
            return Verdict::Free;
        }
        cand.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let deep = &mut w.deep;
        deep.clear();
        let survivors = w.active.len();
        let mut free = true;
        for (k, &(lb, p)) in cand.iter().enumerate() {
            // A padded AABB gap > 0 means the padded shapes are apart: no collision proof.
            if !free && lb > 0.0 {
                w.active.extend(cand[k..].iter().map(|c| c.1));
                break;
            }
            let p = p as usize;
            let r = reach(p);
            let pad = self.pad[p];
            let pair = &inst.pairs[p];
            w.counts.exact += 1;
            // Closed forms for two prisms (signed: minus the depth when overlapping), else
            // the checker's distance (GJK, 0 when overlapping).
            let sd = match (&self.prisms[pair.a], &self.prisms[pair.b]) {
                (Some(a), Some(b)) => {
                    prism_signed_distance(a, &s.poses[pair.a], b, &s.poses[pair.b])
                }
                _ => None,
            };
            let raw = match sd {
                Some(sd) => sd.max(0.0),
                None => checker.pair_exact(p, s) + pad,
            };
            let d = raw - pad;
            if d > r + CERT_MARGIN_M + CERT_REL * raw {
                continue;
            }
            free = false;
            w.active.push(p as u32);
            // Contact within the padding at every cell (the checker's distance there errs
            // by far less than the margin).
            let band = CERT_MARGIN_M + CERT_REL * pad;
            if d + r + band <= 0.0 {
                w.active.truncate(survivors);
                return Verdict::Collision;
            }
            if raw > 0.0 {
                continue;
            }
            // Overlapping shapes: a depth that exceeds the reach less the padding proves the
            // block.
            let need = r + band - pad;
            match sd {
                Some(sd) => {
                    if -sd >= need {
                        w.active.truncate(survivors);
                        return Verdict::Collision;
                    }
                }
                None => {
                    // Along ±e_k the depth is at most max a_k - min b_k (resp. max b_k -
                    // min a_k), bounded by the (padded) boxes: skip hopeless EPA queries.
                    let (a, b) = (&s.aabbs[pair.a], &s.aabbs[pair.b]);
                    let bound = (a.maxs - b.mins).min(b.maxs - a.mins).min_element() - pad;
                    if bound >= need {
                        deep.push((bound - need, need, p as u32));
                    }
                }
            }
        }
        if free {
            return Verdict::Free;
        }
        // Parry's penetration depth (EPA for general convex pairs) is the expensive part: the
        // most promising overlaps first, a few at most.
        deep.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
        for &(_, need, p) in deep.iter().take(MAX_DEPTH_QUERIES) {
            let pair = &inst.pairs[p as usize];
            let (a, b) = (&inst.bodies[pair.a], &inst.bodies[pair.b]);
            // Meshes have no depth (their distance is 0 when overlapping).
            let (Some(sa), Some(sb)) = (a.shape.as_shape(), b.shape.as_shape()) else {
                continue;
            };
            w.counts.depth += 1;
            if let Ok(Some(c)) =
                parry3d::query::contact(&s.poses[pair.a], sa, &s.poses[pair.b], sb, 0.0)
            {
                // EPA's depth is that of a polytope inside the Minkowski difference (SAT and
                // the ball cases are exact): a lower bound of the true depth.
                if c.dist.is_finite() && -c.dist >= need {
                    w.active.truncate(survivors);
                    return Verdict::Collision;
                }
            }
        }
        Verdict::Unknown
    }

    /// Decides block `b` into `out` (the tile's buffer), with the pairs `w.active[act]`.
    fn solve(&self, t: &Tile, out: &mut [Cell], b: Block, act: (usize, usize), w: &mut Work) {
        let (bw, bh) = (b.i1 - b.i0, b.j1 - b.j0);
        if bw == 0 || bh == 0 {
            return;
        }
        let inside = (self.col_n[b.i1] - self.col_n[b.i0]) * (self.row_n[b.j1] - self.row_n[b.j0]);
        if inside == 0 {
            return;
        }
        if bw * bh == 1 {
            // One cell: the certificate at the cell itself over the few pairs still active,
            // the full check only when a pair is within the margin of contact.
            let (i, j) = (b.i0, b.j0);
            w.counts.cell_tests += 1;
            let c = match self.block_test(&self.spec.pose_of(i, j), 0.0, 0.0, act, w) {
                Verdict::Free => {
                    w.counts.single_free += 1;
                    Cell::Free
                }
                Verdict::Collision => {
                    w.counts.single_collision += 1;
                    Cell::Collision
                }
                Verdict::Unknown => self.check_cell(i, j, w),
            };
            out[(j - t.j0) * t.w + (i - t.i0)] = c;
            return;
        }
        let ci = (b.i0 + b.i1 - 1) as f64 * 0.5;
        let cj = (b.j0 + b.j1 - 1) as f64 * 0.5;
        let q = self.spec.pose_at(
            self.spec.x0_deg + ci * self.spec.dx_deg,
            self.spec.y0_deg + cj * self.spec.dy_deg,
        );
        let hx = (bw - 1) as f64 * 0.5 * self.step_rad.0;
        let hy = (bh - 1) as f64 * 0.5 * self.step_rad.1;
        let start = w.active.len();
        w.counts.block_tests += 1;
        let fill = match self.block_test(&q, hx, hy, act, w) {
            Verdict::Free => Some(Cell::Free),
            Verdict::Collision => Some(Cell::Collision),
            Verdict::Unknown => None,
        };
        if let Some(c) = fill {
            for j in b.j0..b.j1 {
                out[(j - t.j0) * t.w..][b.i0 - t.i0..b.i1 - t.i0].fill(c);
            }
            if c == Cell::Free {
                w.counts.block_free += inside;
            } else {
                w.counts.block_collision += inside;
            }
            return;
        }
        let child = (start, w.active.len());
        // Split along the side whose angular reach is larger (both when comparable).
        let ex = self.lmax.0 * bw as f64 * self.step_rad.0;
        let ey = self.lmax.1 * bh as f64 * self.step_rad.1;
        let split_x = bw > 1 && (bh == 1 || ex * 2.0 >= ey);
        let split_y = bh > 1 && (bw == 1 || ey * 2.0 >= ex);
        let im = if split_x { b.i0 + bw / 2 } else { b.i1 };
        let jm = if split_y { b.j0 + bh / 2 } else { b.j1 };
        for (i0, i1, j0, j1) in [
            (b.i0, im, b.j0, jm),
            (im, b.i1, b.j0, jm),
            (b.i0, im, jm, b.j1),
            (im, b.i1, jm, b.j1),
        ] {
            self.solve(t, out, Block { i0, i1, j0, j1 }, child, w);
        }
        w.active.truncate(start);
    }

    /// Decides one top-level tile.
    fn tile(&self, t: &Tile, w: &mut Work) -> TileCells {
        let mut out = vec![Cell::Free; t.w * t.h];
        w.active.clear();
        w.active.extend(0..self.lever.len() as u32);
        let all = (0, w.active.len());
        let b = Block {
            i0: t.i0,
            i1: t.i0 + t.w,
            j0: t.j0,
            j1: t.j0 + t.h,
        };
        self.solve(t, &mut out, b, all, w);
        let first = out[0];
        if out.iter().all(|c| *c == first) {
            TileCells::Uniform(first)
        } else {
            TileCells::Cells(out)
        }
    }
}

impl Grid {
    /// Samples every cell: exactly the verdicts of [`Grid::compute_brute_force`], computed by
    /// block certificates on rayon (see the module documentation).
    pub fn compute(checker: &StateChecker, spec: PlaneSpec) -> Grid {
        Grid::compute_with_stats(checker, spec).0
    }

    /// [`Grid::compute`] and how it went.
    pub fn compute_with_stats(checker: &StateChecker, spec: PlaneSpec) -> (Grid, GridStats) {
        let start = Instant::now();
        let pairs = checker.instrument().pairs.len();
        if !spec.is_standard() {
            let grid = Grid::compute_brute_force(checker, spec);
            let out_of_limits = grid.count(Cell::OutOfLimits);
            let stats = GridStats {
                cells: grid.cells.len(),
                out_of_limits,
                checked: grid.cells.len() - out_of_limits,
                pairs,
                used_blocks: false,
                elapsed: start.elapsed(),
                ..GridStats::default()
            };
            return (grid, stats);
        }
        let (nx, ny) = (spec.nx, spec.ny);
        let mut cells = vec![Cell::OutOfLimits; nx * ny];
        let ctx = Ctx::new(checker, &spec);

        // The in-limits box; outside it every cell is out of limits.
        let span = |v: &[bool]| -> Option<(usize, usize)> {
            let a = v.iter().position(|x| *x)?;
            let b = v.iter().rposition(|x| *x)?;
            Some((a, b + 1))
        };
        let mut counts = Counts::default();
        let mut tiles = 0;
        if let (Some((ia, ib)), Some((ja, jb))) = (span(&ctx.col_ok), span(&ctx.row_ok)) {
            let side = |d: f64| ((TILE_DEG / d.abs()).round() as usize).max(1);
            let (tw, th) = (side(spec.dx_deg), side(spec.dy_deg));
            let ntx = (ib - ia).div_ceil(tw);
            let nty = (jb - ja).div_ceil(th);
            tiles = ntx * nty;
            let ctx = &ctx;
            // One band of tile rows per task; its tiles run in parallel too, then the band
            // copies them into its own rows of the grid.
            let band_counts: Vec<Counts> = cells[ja * nx..jb * nx]
                .par_chunks_mut(th * nx)
                .enumerate()
                .map(|(tj, band)| {
                    let j0 = ja + tj * th;
                    let h = band.len() / nx;
                    let results: Vec<(Tile, TileCells, Counts)> = (0..ntx)
                        .into_par_iter()
                        .map_init(Work::default, |w, ti| {
                            let i0 = ia + ti * tw;
                            let t = Tile {
                                i0,
                                j0,
                                w: tw.min(ib - i0),
                                h,
                            };
                            w.counts = Counts::default();
                            let r = ctx.tile(&t, w);
                            (t, r, w.counts)
                        })
                        .collect();
                    let mut c = Counts::default();
                    for (t, r, n) in results {
                        c = c.add(n);
                        for dj in 0..t.h {
                            let j = t.j0 + dj;
                            let row = &mut band[dj * nx..(dj + 1) * nx];
                            for di in 0..t.w {
                                let i = t.i0 + di;
                                row[i] = if ctx.in_limits(i, j) {
                                    match &r {
                                        TileCells::Uniform(u) => *u,
                                        TileCells::Cells(v) => v[dj * t.w + di],
                                    }
                                } else {
                                    Cell::OutOfLimits
                                };
                            }
                        }
                    }
                    c
                })
                .collect();
            counts = band_counts.into_iter().fold(counts, Counts::add);
        }
        let cells_n = cells.len();
        let inside = counts.block_free
            + counts.block_collision
            + counts.single_free
            + counts.single_collision
            + counts.checked;
        let stats = GridStats {
            cells: cells_n,
            out_of_limits: cells_n - inside,
            block_free: counts.block_free,
            block_collision: counts.block_collision,
            single_free: counts.single_free,
            single_collision: counts.single_collision,
            checked: counts.checked,
            block_tests: counts.block_tests,
            cell_tests: counts.cell_tests,
            exact_distances: counts.exact,
            penetration_depths: counts.depth,
            tiles,
            pairs,
            used_blocks: true,
            elapsed: start.elapsed(),
        };
        (Grid { spec, cells }, stats)
    }

    /// Samples every cell one by one (parallel over rows): one limit check and one exact
    /// clearance per cell. The reference [`Grid::compute`] must reproduce.
    pub fn compute_brute_force(checker: &StateChecker, spec: PlaneSpec) -> Grid {
        let inst = checker.instrument();
        let cells: Vec<Cell> = (0..spec.ny)
            .into_par_iter()
            .flat_map_iter(|j| {
                let mut s = Scratch::default();
                let spec = &spec;
                (0..spec.nx)
                    .map(|i| {
                        let q = spec.pose_at(spec.x_of(i), spec.y_of(j));
                        if inst.limit_violation(&q).is_some() {
                            Cell::OutOfLimits
                        } else if checker.clearance(&q, &mut s).collides() {
                            Cell::Collision
                        } else {
                            Cell::Free
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        Grid { spec, cells }
    }

    pub fn get(&self, i: usize, j: usize) -> Cell {
        self.cells[j * self.spec.nx + i]
    }

    pub fn count(&self, c: Cell) -> usize {
        self.cells.iter().filter(|x| **x == c).count()
    }

    /// Cells where two grids of the same shape differ: `(i, j, self, other)`.
    pub fn differences(&self, other: &Grid) -> Vec<(usize, usize, Cell, Cell)> {
        let nx = self.spec.nx.max(1);
        self.cells
            .iter()
            .zip(&other.cells)
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .map(|(k, (a, b))| (k % nx, k / nx, *a, *b))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    fn default_checker() -> StateChecker {
        let inst = crate::instrument_file::load_instrument(None).expect("default instrument");
        StateChecker::new(Arc::new(inst))
    }

    #[test]
    fn fast_equals_brute_force_on_default_coarse() {
        let checker = default_checker();
        let spec = PlaneSpec::for_instrument(checker.instrument(), 2.0, 1.5);
        let (fast, stats) = Grid::compute_with_stats(&checker, spec.clone());
        let brute = Grid::compute_brute_force(&checker, spec);
        assert_eq!(fast.differences(&brute), vec![]);
        assert!(stats.used_blocks);
        assert_eq!(stats.cells, stats.out_of_limits + stats.inside());
        assert_eq!(stats.out_of_limits, brute.count(Cell::OutOfLimits));
        assert!(stats.block_free > 0 && stats.block_collision > 0, "{stats}");
    }

    #[test]
    fn non_standard_plane_falls_back_to_brute_force() {
        let checker = default_checker();
        let mut spec = PlaneSpec::for_instrument(checker.instrument(), 10.0, 10.0);
        spec.y_axis = Axis::A3;
        let (fast, stats) = Grid::compute_with_stats(&checker, spec.clone());
        assert!(!stats.used_blocks);
        assert_eq!(fast, Grid::compute_brute_force(&checker, spec));
    }

    #[test]
    fn negative_steps_and_empty_planes() {
        let checker = default_checker();
        let mut spec = PlaneSpec::for_instrument(checker.instrument(), 3.0, 3.0);
        spec.x0_deg += (spec.nx - 1) as f64 * spec.dx_deg;
        spec.dx_deg = -spec.dx_deg;
        let fast = Grid::compute(&checker, spec.clone());
        assert_eq!(fast, Grid::compute_brute_force(&checker, spec.clone()));
        spec.ny = 0;
        assert!(Grid::compute(&checker, spec).cells.is_empty());
    }
}
