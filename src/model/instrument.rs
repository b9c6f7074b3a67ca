//! The validated instrument: axes, tables, bodies and the checked pairs with their lever arms.

use std::collections::{HashMap, HashSet};

use parry3d::math::Pose as Iso;

use super::axis::{Axis, Pose, Table};
use super::body::{Body, Frame, Part};
use super::params::{AxisParams, BodyParams, InstrumentParams};
use super::{FieldPath, ModelError};
use crate::kinematics::{Kinematics, KinematicsError, Senses};
use crate::math::Planar;

/// One validated axis.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisSpec {
    pub axis: Axis,
    pub motor: String,
    /// Software limits, motor degrees (ignored for `wrap` axes).
    pub lower_deg: f64,
    pub upper_deg: f64,
    /// Maximum speed, deg/s.
    pub speed_deg_per_s: f64,
    /// Acceleration, deg/s² (`None`: full speed at once).
    pub accel_deg_per_s2: Option<f64>,
    /// Scattering sense ±1 (crystal axes carry their table's sense).
    pub sense: f64,
    /// Endless axis, driven the shorter way round.
    pub wrap: bool,
}

/// Angles within this many degrees outside a limit still count as inside (float round-off).
pub const LIMIT_EPS_DEG: f64 = 1e-9;

impl AxisSpec {
    /// Within the software limits, or for an endless axis within
    /// ±[`super::limits::ENDLESS_ABS_DEG`].
    pub fn within_limits(&self, deg: f64) -> bool {
        let (lo, hi) = self.range();
        deg >= lo - LIMIT_EPS_DEG && deg <= hi + LIMIT_EPS_DEG
    }

    /// The angles the guard accepts for this axis (see [`Self::within_limits`]), motor degrees.
    pub fn range(&self) -> (f64, f64) {
        super::limits::angle_range(self.wrap, self.lower_deg, self.upper_deg)
    }
}

/// A pair of bodies that is checked, with the lever arms that bound how fast their distance
/// can change: `|d(q') - d(q)| <= Σ_k lever_m[k] · |q'_k - q_k|` (angles in radians).
#[derive(Clone, Debug, PartialEq)]
pub struct Pair {
    pub a: usize,
    pub b: usize,
    pub lever_m: [f64; 6],
}

impl Pair {
    /// True when no axis changes the pair's relative pose.
    pub fn is_rigid(&self) -> bool {
        self.lever_m.iter().all(|l| *l == 0.0)
    }
}

/// A validated instrument. Immutable, `Send + Sync`; build a new one to change anything.
#[derive(Clone, Debug)]
pub struct Instrument {
    pub params: InstrumentParams,
    pub axes: [AxisSpec; 6],
    /// Per table: position in the previous table's outgoing frame (m), fixed in-angle (rad).
    pub tables: [([f64; 2], f64); 3],
    pub bodies: Vec<Body>,
    /// The moving pairs that are checked at every pose.
    pub pairs: Vec<Pair>,
    /// The current pose from the file (motor degrees).
    pub current: Pose,
    /// The crystal kinematics, built once with the instrument. An instrument whose kinematics
    /// parameters are unusable still checks moves in angles; (h, k, l, E) requests get the error.
    kinematics: Result<Kinematics, KinematicsError>,
}

fn check_axis(a: Axis, p: &AxisParams) -> Result<AxisSpec, ModelError> {
    let key = |k: &'static str| FieldPath::of("axes").axis(a).key(k);
    if p.motor.trim().is_empty() {
        return Err(ModelError::new(key("motor"), "must not be empty"));
    }
    for (k, v) in [("lower_deg", p.lower_deg), ("upper_deg", p.upper_deg)] {
        if !v.is_finite() {
            return Err(ModelError::new(
                key(k),
                format!("must be finite (deg), got {v}"),
            ));
        }
    }
    if p.lower_deg > p.upper_deg {
        return Err(ModelError::new(
            key("upper_deg"),
            format!("must be >= lower_deg ({} > {})", p.lower_deg, p.upper_deg),
        ));
    }
    super::limits::check_speed(p.speed_deg_per_s)
        .map_err(|m| ModelError::new(key("speed_deg_per_s"), m))?;
    if let Some(acc) = p.accel_deg_per_s2 {
        super::limits::check_accel(acc).map_err(|m| ModelError::new(key("accel_deg_per_s2"), m))?;
    }
    let sense = match p.sense {
        None => 1.0,
        Some(s @ (1 | -1)) if a.is_scattering() => s as f64,
        Some(_) if !a.is_scattering() => {
            return Err(ModelError::new(
                key("sense"),
                "only scattering axes (a2, a4, a6) have a sense; crystal axes follow their arm",
            ))
        }
        Some(s) => {
            return Err(ModelError::new(
                key("sense"),
                format!("must be 1 or -1, got {s}"),
            ))
        }
    };
    Ok(AxisSpec {
        axis: a,
        motor: p.motor.trim().to_string(),
        lower_deg: p.lower_deg,
        upper_deg: p.upper_deg,
        speed_deg_per_s: p.speed_deg_per_s,
        accel_deg_per_s2: p.accel_deg_per_s2,
        sense,
        wrap: p.wrap,
    })
}

/// Resolves one side of an allowed contact to body indices.
fn select(sel: &str, bodies: &[Body]) -> Option<Vec<usize>> {
    let idx: Vec<usize> = if let Some(rest) = sel.strip_prefix('@') {
        let rest = rest.trim().to_ascii_lowercase();
        if rest == "all" {
            (0..bodies.len()).collect()
        } else if let Ok(frame) = rest.parse::<Frame>() {
            (0..bodies.len())
                .filter(|i| bodies[*i].frame == frame)
                .collect()
        } else {
            let table = match rest.as_str() {
                "mono" | "monochromator" => Table::Monochromator,
                "sample" => Table::Sample,
                "analyser" | "analyzer" | "ana" => Table::Analyser,
                _ => return None,
            };
            (0..bodies.len())
                .filter(|i| bodies[*i].frame.table() == Some(table))
                .collect()
        }
    } else {
        let i = bodies.iter().position(|b| b.name == sel)?;
        vec![i]
    };
    Some(idx)
}

/// The scattering senses of the three arms (a2, a4, a6).
fn senses_of(axes: &[AxisSpec; 6]) -> Senses {
    Senses {
        mono: axes[Axis::A2.index()].sense,
        sample: axes[Axis::A4.index()].sense,
        ana: axes[Axis::A6.index()].sense,
    }
}

impl Instrument {
    /// The scattering senses of the monochromator, sample and analyser arms.
    pub fn senses(&self) -> Senses {
        senses_of(&self.axes)
    }

    /// The crystal kinematics of `params.kinematics` and the arms' senses, built with the
    /// instrument; the error says which kinematics parameter is unusable.
    pub fn kinematics(&self) -> Result<&Kinematics, &KinematicsError> {
        self.kinematics.as_ref()
    }

    /// Validates parameters into an instrument. Errors name the key path at fault.
    pub fn from_params(params: InstrumentParams) -> Result<Instrument, ModelError> {
        if params.instrument.name.trim().is_empty() {
            return Err(ModelError::new(
                FieldPath::of("instrument").key("name"),
                "must not be empty",
            ));
        }
        if let Some((key, why)) = params.monitor.problem() {
            return Err(ModelError::new(key, why));
        }
        let mut axes = Vec::with_capacity(6);
        for a in Axis::ALL {
            axes.push(check_axis(a, params.axes.by_index(a.index()))?);
        }
        // Crystal axes carry the sense of their arm.
        for t in Table::ALL {
            axes[t.internal_axis().index()].sense = axes[t.out_axis().index()].sense;
        }
        let axes: [AxisSpec; 6] = axes.try_into().expect("six axes");

        let mut tables = [([0.0; 2], 0.0); 3];
        for (t, tp) in Table::ALL.iter().zip([
            &params.tables.monochromator,
            &params.tables.sample,
            &params.tables.analyser,
        ]) {
            let name = ["monochromator", "sample", "analyser"][t.index()];
            if !tp.pos_m.iter().all(|x| x.is_finite()) {
                return Err(ModelError::new(
                    FieldPath::of("tables").key(name).key("pos_m"),
                    "must be finite (m)",
                ));
            }
            if !tp.angle_in_deg.is_finite() {
                return Err(ModelError::new(
                    FieldPath::of("tables").key(name).key("angle_in_deg"),
                    "must be finite (deg)",
                ));
            }
            tables[t.index()] = (tp.pos_m, tp.angle_in_deg.to_radians());
        }

        // Current pose: given values, else the middle of the limits for arms, half the arm
        // angle for the monochromator and analyser crystals, a4/2 for the sample.
        let given = params.pose.as_array();
        let mut current = Pose::default();
        for a in [Axis::A2, Axis::A4, Axis::A6] {
            let s = &axes[a.index()];
            current.set(
                a,
                given[a.index()].unwrap_or(0.5 * (s.lower_deg + s.upper_deg)),
            );
        }
        for (c, arm) in [
            (Axis::A1, Axis::A2),
            (Axis::A3, Axis::A4),
            (Axis::A5, Axis::A6),
        ] {
            current.set(c, given[c.index()].unwrap_or(0.5 * current.get(arm)));
        }
        if let Some(a) = current.first_non_finite() {
            return Err(ModelError::new(
                FieldPath::of("pose").axis(a),
                "must be finite (deg)",
            ));
        }

        let mut bodies = Vec::new();
        let mut seen = HashMap::new();
        for (list, is_obstacle, key) in [
            (&params.bodies, false, "bodies"),
            (&params.obstacles, true, "obstacles"),
        ] {
            for (i, bp) in list.iter().enumerate() {
                let path = FieldPath::of(key).index(i);
                let body = Body::from_params(bp, is_obstacle, &path)?;
                if let Some(prev) = seen.insert(body.name.clone(), path.clone()) {
                    return Err(ModelError::new(
                        path.key("name"),
                        format!("'{}' is already the name of {prev}", body.name),
                    ));
                }
                bodies.push(body);
            }
        }
        super::meshes::check_obstacle_total(&params.obstacles)?;

        let mut allowed = HashSet::new();
        for (i, pair) in params.allowed_contacts.iter().enumerate() {
            let mut sides = Vec::new();
            for (j, sel) in pair.iter().enumerate() {
                let set = select(sel, &bodies).ok_or_else(|| {
                    ModelError::new(
                        FieldPath::of("allowed_contacts").index(i).index(j),
                        format!("'{sel}' names no body and is not a selector (@floor, @mono, @sample.out, ...)"),
                    )
                })?;
                sides.push(set);
            }
            for &x in &sides[0] {
                for &y in &sides[1] {
                    if x != y {
                        allowed.insert((x.min(y), x.max(y)));
                    }
                }
            }
        }

        let reach_between = |from: Table, to: Table| -> f64 {
            (from.index() + 1..=to.index())
                .map(|t| tables[t].0[0].hypot(tables[t].0[1]))
                .sum()
        };
        let lever = |body: &Body, skip: usize| -> [f64; 6] {
            let mut l = [0.0; 6];
            let table = body.frame.table();
            for &k in &body.frame.chain()[skip..] {
                let t = table.expect("a body with a chain is on a table");
                l[k.index()] = reach_between(k.table(), t) + body.reach_m;
            }
            l
        };

        let senses = senses_of(&axes);
        let kinematics = Kinematics::new(&params.kinematics, senses);
        let mut inst = Instrument {
            params,
            axes,
            tables,
            bodies,
            pairs: Vec::new(),
            current,
            kinematics,
        };
        let frames = inst.frame_poses(&inst.current);
        let mut pairs = Vec::new();
        for a in 0..inst.bodies.len() {
            for b in a + 1..inst.bodies.len() {
                let (ba, bb) = (&inst.bodies[a], &inst.bodies[b]);
                if allowed.contains(&(a, b))
                    || (ba.frame == Frame::Floor && bb.frame == Frame::Floor)
                {
                    continue;
                }
                let (ca, cb) = (ba.frame.chain(), bb.frame.chain());
                let common = ca.iter().zip(cb).take_while(|(x, y)| x == y).count();
                let (la, lb) = (lever(ba, common), lever(bb, common));
                let mut lever_m = [0.0; 6];
                for k in 0..6 {
                    lever_m[k] = la[k] + lb[k];
                }
                let pair = Pair { a, b, lever_m };
                if pair.is_rigid() {
                    // Never moves: check once, here.
                    let d = inst.pair_distance(&pair, &frames);
                    if d <= 0.0 {
                        let mut e = ModelError::new(
                            FieldPath::of("allowed_contacts"),
                            format!(
                                "bodies '{}' ({}) and '{}' ({}) never move relative to each other and overlap: list them in allowed_contacts",
                                ba.name, ba.frame, bb.name, bb.frame
                            ),
                        );
                        e.entries = vec![inst.entry_path(a), inst.entry_path(b)];
                        return Err(e);
                    }
                } else {
                    pairs.push(pair);
                }
            }
        }
        inst.pairs = pairs;
        Ok(inst)
    }

    /// The key path of body `i` of [`Self::bodies`] in the parameters (`bodies[i]`, or
    /// `obstacles[j]` for the obstacles that follow the bodies).
    fn entry_path(&self, i: usize) -> FieldPath {
        let nb = self.params.bodies.len();
        if i < nb {
            FieldPath::of("bodies").index(i)
        } else {
            FieldPath::of("obstacles").index(i - nb)
        }
    }

    /// The same instrument with a new obstacle list.
    pub fn with_obstacles(&self, obstacles: Vec<BodyParams>) -> Result<Instrument, ModelError> {
        let mut p = self.params.clone();
        p.obstacles = obstacles;
        Instrument::from_params(p)
    }

    pub fn name(&self) -> &str {
        &self.params.instrument.name
    }

    pub fn axis(&self, a: Axis) -> &AxisSpec {
        &self.axes[a.index()]
    }

    /// Finds an axis by its name (`a1`..`a6`) or its motor name.
    pub fn lookup_axis(&self, name: &str) -> Option<Axis> {
        name.parse::<Axis>().ok().or_else(|| {
            self.axes
                .iter()
                .find(|s| s.motor.eq_ignore_ascii_case(name.trim()))
                .map(|s| s.axis)
        })
    }

    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// A full pose from a partial one: the current pose with the given axes replaced; a1
    /// follows a2/2 and a5 follows a6/2 unless given.
    pub fn complete_pose(&self, given: &super::axis::PartialPose) -> Pose {
        self.complete_from(&self.current, given)
    }

    /// As [`Self::complete_pose`], starting from `base` instead of the current pose.
    pub fn complete_from(&self, base: &Pose, given: &super::axis::PartialPose) -> Pose {
        let mut q = given.apply_to(base);
        for (crystal, arm) in [(Axis::A1, Axis::A2), (Axis::A5, Axis::A6)] {
            if given.get(crystal).is_none() {
                if let Some(v) = given.get(arm) {
                    q.set(crystal, 0.5 * v);
                }
            }
        }
        q
    }

    /// Planar frames at a pose (motor degrees), indexed by [`Frame::index`].
    pub fn planar_frames(&self, q: &Pose) -> [Planar; Frame::COUNT] {
        let mut out = [Planar::IDENTITY; Frame::COUNT];
        let mut prev = Planar::IDENTITY;
        for t in Table::ALL {
            let (pos, ang_in) = self.tables[t.index()];
            let f_in = prev.translate(pos[0], pos[1]).rotate(ang_in);
            let f_int = f_in.rotate(q.get(t.internal_axis()).to_radians());
            let f_out = f_in.rotate(q.get(t.out_axis()).to_radians());
            out[Frame::Table(t, Part::In).index()] = f_in;
            out[Frame::Table(t, Part::Internal).index()] = f_int;
            out[Frame::Table(t, Part::Out).index()] = f_out;
            prev = f_out;
        }
        out
    }

    /// Frames at a pose as parry poses.
    pub fn frame_poses(&self, q: &Pose) -> [Iso; Frame::COUNT] {
        self.planar_frames(q).map(Planar::to_iso)
    }

    /// World pose of a body given the frame poses.
    pub fn body_pose(&self, body: usize, frames: &[Iso; Frame::COUNT]) -> Iso {
        let b = &self.bodies[body];
        frames[b.frame.index()] * b.local
    }

    /// Padded distance of a pair (m); <= 0 means contact.
    pub fn pair_distance(&self, pair: &Pair, frames: &[Iso; Frame::COUNT]) -> f64 {
        let (a, b) = (&self.bodies[pair.a], &self.bodies[pair.b]);
        let (fa, fb) = (&frames[a.frame.index()], &frames[b.frame.index()]);
        let d = match (a.upright, b.upright) {
            (Some(ua), Some(ub)) => super::upright::distance(&ua.place(fa), &ub.place(fb)),
            _ => {
                super::body::shape_distance(&(*fa * a.local), &a.shape, &(*fb * b.local), &b.shape)
            }
        };
        d - a.padding_m - b.padding_m
    }

    /// First axis outside its limits, with its value.
    pub fn limit_violation(&self, q: &Pose) -> Option<(Axis, f64)> {
        Axis::ALL
            .into_iter()
            .find(|a| !self.axis(*a).within_limits(q.get(*a)))
            .map(|a| (a, q.get(a)))
    }
}
