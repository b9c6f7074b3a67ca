//! An independent sampler for the planner's promises: its own motion model (written apart
//! from `collision::trajectory`), walks at 0.01° steps of the fastest axis, the widest passage
//! of the grid, and the checks of [`check_path`] (see `planner_trace`).

use std::collections::BinaryHeap;

use tasguard::collision::{check_motion, DriveCommand, MotionMode, StateChecker};
use tasguard::cspace::Cell;
use tasguard::model::{Axis, Instrument, Pose};
use tasguard::planner::{PlanRequest, PlannedPath, PlannerMap};

/// One axis of the sampler's own motion model: trapezoid (or constant speed) of length
/// |to − from|, starting at `t_start`, peak speed `v`, acceleration `acc`.
#[derive(Clone, Copy, Debug)]
struct AxisMove {
    from: f64,
    to: f64,
    t_start: f64,
    /// Duration and the shape it follows: (distance, peak speed, acceleration) of the axis
    /// whose profile is followed (itself, or the slowest axis in linear mode).
    shape: (f64, f64, Option<f64>),
}

/// Time to cover `d` degrees at up to `v` deg/s with acceleration `acc`.
pub fn move_time(d: f64, v: f64, acc: Option<f64>) -> f64 {
    match acc {
        _ if d == 0.0 => 0.0,
        None => d / v,
        Some(a) => {
            let peak = v.min((a * d).sqrt());
            d / peak + peak / a
        }
    }
}

/// Fraction of the move done after `tau` seconds (integral of the speed profile).
fn done(shape: (f64, f64, Option<f64>), tau: f64) -> f64 {
    let (d, v, acc) = shape;
    if d == 0.0 {
        return 1.0;
    }
    let total = move_time(d, v, acc);
    let tau = tau.clamp(0.0, total);
    let s = match acc {
        None => v * tau,
        Some(a) => {
            let peak = v.min((a * d).sqrt());
            let ramp = peak / a;
            let up = tau.min(ramp);
            // A triangle profile has no cruise; its total can round below 2·ramp.
            let cruise = (tau - ramp).clamp(0.0, (total - 2.0 * ramp).max(0.0));
            let down = (tau - (total - ramp)).max(0.0);
            0.5 * a * up * up + peak * cruise + peak * down - 0.5 * a * down * down
        }
    };
    s / d
}

/// The sampler's model of a drive command (no wrapping axes in these instruments).
pub struct Drive {
    axes: Vec<AxisMove>,
    pub duration: f64,
    fastest: f64,
}

impl Drive {
    pub fn new(inst: &Instrument, a: &Pose, b: &Pose, req: &PlanRequest) -> Drive {
        let spec = |ax: Axis| {
            let s = inst.axis(ax);
            let v = req.speeds[ax.index()].unwrap_or(s.speed_deg_per_s);
            let acc = if req.use_acceleration {
                s.accel_deg_per_s2
            } else {
                None
            };
            ((b.get(ax) - a.get(ax)).abs(), v, acc)
        };
        let own: Vec<_> = Axis::ALL.iter().map(|&ax| spec(ax)).collect();
        let times: Vec<f64> = own.iter().map(|&(d, v, c)| move_time(d, v, c)).collect();
        let mut axes: Vec<AxisMove> = Axis::ALL
            .iter()
            .map(|&ax| AxisMove {
                from: a.get(ax),
                to: b.get(ax),
                t_start: 0.0,
                shape: own[ax.index()],
            })
            .collect();
        match &req.mode {
            MotionMode::Simultaneous => {}
            MotionMode::Linear => {
                let slow = (0..6).fold(0, |m, k| if times[k] > times[m] { k } else { m });
                for m in &mut axes {
                    m.shape = own[slow];
                }
            }
            MotionMode::Sequential(order) => {
                let mut seq: Vec<Axis> = order.clone();
                seq.extend(Axis::ALL.iter().filter(|x| !order.contains(x)));
                let mut t = 0.0;
                for ax in seq {
                    axes[ax.index()].t_start = t;
                    if own[ax.index()].0 > 0.0 {
                        t += times[ax.index()];
                    }
                }
            }
        }
        let duration = axes
            .iter()
            .map(|m| m.t_start + move_time(m.shape.0, m.shape.1, m.shape.2))
            .fold(0.0, f64::max);
        let fastest = axes
            .iter()
            .zip(&own)
            .filter(|(_, o)| o.0 > 0.0)
            .map(|(m, o)| {
                o.0 / m.shape.0
                    * m.shape
                        .1
                        .min((m.shape.2.unwrap_or(f64::INFINITY) * m.shape.0).sqrt())
            })
            .fold(0.0, f64::max);
        Drive {
            axes,
            duration,
            fastest,
        }
    }

    fn at(&self, ax: Axis, t: f64) -> f64 {
        let m = &self.axes[ax.index()];
        m.from + (m.to - m.from) * done(m.shape, t - m.t_start)
    }

    /// Plane points at 0.01° steps of the fastest axis.
    fn samples(&self, x: Axis, y: Axis) -> Vec<[f64; 2]> {
        if self.fastest == 0.0 {
            return vec![[self.at(x, 0.0), self.at(y, 0.0)]];
        }
        let n = (self.duration * self.fastest / 0.01).ceil().max(1.0) as usize;
        (0..=n)
            .map(|k| {
                let t = self.duration * k as f64 / n as f64;
                [self.at(x, t), self.at(y, t)]
            })
            .collect()
    }
}

/// Walks the whole path; returns (sample, clearance) for every sample that moved at least
/// 0.002° from the last measured one (the clearance is 1-Lipschitz, so skipped samples lie
/// within 0.002° of a measured value).
pub fn walk(
    inst: &Instrument,
    map: &PlannerMap,
    req: &PlanRequest,
    waypoints: &[Pose],
) -> Vec<([f64; 2], f64)> {
    let (x, y) = (map.spec().x_axis, map.spec().y_axis);
    let mut out: Vec<([f64; 2], f64)> = Vec::new();
    for w in waypoints.windows(2) {
        for s in Drive::new(inst, &w[0], &w[1], req).samples(x, y) {
            if let Some((q, _)) = out.last() {
                if (s[0] - q[0]).hypot(s[1] - q[1]) < 0.002 {
                    continue;
                }
            }
            out.push((s, map.roadmap.clearance_at(s[0], s[1])));
        }
    }
    out
}

/// Bottleneck of the widest 4-connected chain of free cells from the cell of `a` to that of
/// `b` (clearances of the cell centres), from the grid alone.
pub fn widest_passage(map: &PlannerMap, a: [f64; 2], b: [f64; 2]) -> f64 {
    let g = &map.grid;
    let (nx, ny) = (g.spec.nx, g.spec.ny);
    let cell = |p: [f64; 2]| {
        let i = ((p[0] - g.spec.x0_deg) / g.spec.dx_deg).round() as usize;
        let j = ((p[1] - g.spec.y0_deg) / g.spec.dy_deg).round() as usize;
        j * nx + i
    };
    let clear = |k: usize| {
        let (i, j) = (k % nx, k / nx);
        map.roadmap.clearance_at(
            g.spec.x0_deg + i as f64 * g.spec.dx_deg,
            g.spec.y0_deg + j as f64 * g.spec.dy_deg,
        )
    };
    let (from, to) = (cell(a), cell(b));
    let mut best = vec![f64::NEG_INFINITY; nx * ny];
    let mut heap = BinaryHeap::new();
    best[from] = clear(from);
    heap.push((ordered(best[from]), from));
    while let Some((w, k)) = heap.pop() {
        let w = f64::from_bits(w ^ (1 << 63));
        if k == to {
            return w;
        }
        if w < best[k] {
            continue;
        }
        let (i, j) = (k % nx, k / nx);
        let mut next = Vec::with_capacity(4);
        if i > 0 {
            next.push(k - 1);
        }
        if i + 1 < nx {
            next.push(k + 1);
        }
        if j > 0 {
            next.push(k - nx);
        }
        if j + 1 < ny {
            next.push(k + nx);
        }
        for n in next {
            if g.cells[n] != Cell::Free {
                continue;
            }
            let m = w.min(clear(n));
            if m > best[n] {
                best[n] = m;
                heap.push((ordered(m), n));
            }
        }
    }
    f64::NEG_INFINITY
}

/// Non-negative floats as integers in the same order (for the heap).
fn ordered(v: f64) -> u64 {
    v.max(0.0).to_bits() ^ (1 << 63)
}

/// The checks of the module doc on one returned path.
pub fn check_path(
    checker: &StateChecker,
    map: &PlannerMap,
    req: &PlanRequest,
    p: &PlannedPath,
) -> Result<(), String> {
    sweeps_pass(checker, req, &p.waypoints)?;
    // The direct move promises the sweep check only (it is taken whenever that passes it,
    // issue 26); a planned path also keeps the plane clearance.
    let sampled_min = if p.direct {
        walk(checker.instrument(), map, req, &p.waypoints)
            .iter()
            .map(|s| s.1)
            .fold(f64::INFINITY, f64::min)
    } else {
        leg_keeps(checker.instrument(), map, req, &p.waypoints)?
    };
    let cell = map.spec().dx_deg.max(map.spec().dy_deg);
    if (p.min_clearance_deg - sampled_min).abs() > cell {
        return Err(format!(
            "reported min_clearance_deg {:.3} but the sampled minimum is {sampled_min:.3}",
            p.min_clearance_deg
        ));
    }
    Ok(())
}

/// Every segment passes the exact sweep check in the request's mode, speeds and ramps.
pub fn sweeps_pass(
    checker: &StateChecker,
    req: &PlanRequest,
    waypoints: &[Pose],
) -> Result<(), String> {
    for w in waypoints.windows(2) {
        let mut cmd = DriveCommand::to_pose(w[0], &w[1]);
        cmd.mode = req.mode.clone();
        cmd.speeds = req.speeds;
        cmd.use_acceleration = req.use_acceleration;
        let v = check_motion(checker, &cmd).unwrap();
        if !v.safe() {
            return Err(format!("segment {} -> {}: {}", w[0], w[1], v.reason));
        }
    }
    Ok(())
}

/// Walks the leg `waypoints` (planned in `map` from its first point to its last) and checks
/// that away from its two ends (more than one cell) the driven clearance is at least
/// min(required, clearance of the ends, widest passage between them) − one cell. Returns the
/// sampled minimum.
pub fn leg_keeps(
    inst: &Instrument,
    map: &PlannerMap,
    req: &PlanRequest,
    waypoints: &[Pose],
) -> Result<f64, String> {
    let cell = map.spec().dx_deg.max(map.spec().dy_deg);
    let (s, g) = (
        map.plane_of(&waypoints[0]),
        map.plane_of(waypoints.last().expect("a waypoint")),
    );
    let ends = map
        .roadmap
        .clearance_at(s[0], s[1])
        .min(map.roadmap.clearance_at(g[0], g[1]));
    let required = inst.params.cspace.min_clearance_deg;
    let bound = required.min(ends).min(widest_passage(map, s, g)) - cell;
    let mut sampled_min = f64::INFINITY;
    for (q, c) in walk(inst, map, req, waypoints) {
        sampled_min = sampled_min.min(c);
        let away = (q[0] - s[0])
            .hypot(q[1] - s[1])
            .min((q[0] - g[0]).hypot(q[1] - g[1]));
        if away > cell && c < bound {
            return Err(format!(
                "driven clearance {c:.3} deg at ({:.3}, {:.3}) is below {bound:.3} deg",
                q[0], q[1]
            ));
        }
    }
    Ok(sampled_min)
}

/// Travel time of a path driven in the request's mode and speeds (sum of the segments'
/// sampler durations), seconds.
pub fn drive_time(inst: &Instrument, req: &PlanRequest, waypoints: &[Pose]) -> f64 {
    waypoints
        .windows(2)
        .map(|w| Drive::new(inst, &w[0], &w[1], req).duration)
        .sum()
}
