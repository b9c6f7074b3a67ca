//! The instrument file, as plain serde types (`*Params`). Units are in the key names:
//! `_deg` degrees, `_m` metres, `_deg_per_s` degrees per second, `_deg_per_s2` degrees per
//! second squared. [`crate::model::Instrument::from_params`] validates them; `crate::instrument_file`
//! reads them from TOML (or imports TAS-Paths XML) and maps errors to file, line and key.

use serde::{Deserialize, Serialize};

/// One instrument file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstrumentParams {
    pub instrument: InfoParams,
    pub axes: AxesParams,
    pub tables: TablesParams,
    /// Current pose (motor angles, degrees); missing axes default as documented in the README.
    #[serde(default)]
    pub pose: PoseParams,
    /// Bodies attached to a frame of an axis (or to the floor).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bodies: Vec<BodyParams>,
    /// Obstacles: named floor bodies (walls, cryostats, sample environment).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<BodyParams>,
    /// Pairs that touch by design; each side is a body name or a selector (`@floor`,
    /// `@mono`, `@sample.out`, ...). Every other pair is checked.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub allowed_contacts: Vec<[String; 2]>,
    #[serde(default)]
    pub motion: MotionParams,
    #[serde(default)]
    pub cspace: CspaceParams,
    #[serde(default)]
    pub kinematics: KinematicsParams,
    /// Live motion monitor settings (`crate::monitor`).
    #[serde(default)]
    pub monitor: MonitorParams,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InfoParams {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxesParams {
    pub a1: AxisParams,
    pub a2: AxisParams,
    pub a3: AxisParams,
    pub a4: AxisParams,
    pub a5: AxisParams,
    pub a6: AxisParams,
}

impl AxesParams {
    pub fn by_index(&self, i: usize) -> &AxisParams {
        [&self.a1, &self.a2, &self.a3, &self.a4, &self.a5, &self.a6][i]
    }
}

/// One motor axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisParams {
    /// Name of the motor in the control system (NICOS `mtt`, `stt`, ... or `a2`, `a4`).
    pub motor: String,
    /// Lower software limit, motor degrees.
    pub lower_deg: f64,
    /// Upper software limit, motor degrees.
    pub upper_deg: f64,
    /// Maximum speed, degrees per second (> 0).
    pub speed_deg_per_s: f64,
    /// Acceleration, degrees per second squared; absent = reaches speed at once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_deg_per_s2: Option<f64>,
    /// Scattering sense, +1 counter-clockwise or -1 clockwise (scattering axes a2, a4, a6 only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sense: Option<i32>,
    /// Endless rotation: the axis has no limits and drives the shorter way round (see README).
    #[serde(default, skip_serializing_if = "is_false")]
    pub wrap: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TablesParams {
    pub monochromator: TableParams,
    pub sample: TableParams,
    pub analyser: TableParams,
}

/// Where a table sits: `pos_m` in the previous table's outgoing frame (lab frame for the
/// monochromator), then a fixed rotation `angle_in_deg` about +z.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableParams {
    pub pos_m: [f64; 2],
    #[serde(default)]
    pub angle_in_deg: f64,
}

/// Current motor angles, degrees.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseParams {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a1: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a3: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a4: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a5: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a6: Option<f64>,
}

impl PoseParams {
    pub fn as_array(&self) -> [Option<f64>; 6] {
        [self.a1, self.a2, self.a3, self.a4, self.a5, self.a6]
    }
}

/// A body: a name, the frame it is fixed to, an optional padding and exactly one shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyParams {
    pub name: String,
    /// `floor`, or `<table>.<part>` with table `mono|sample|analyser` and part
    /// `in|internal|out`. Obstacles may omit it (they are always on the floor).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
    /// Safety padding added around the shape, metres (>= 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub padding_m: f64,
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub cuboid: Option<BoxParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cylinder: Option<CylinderParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sphere: Option<SphereParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub capsule: Option<CapsuleParams>,
    /// A closed triangle mesh (file or inline; [`super::mesh::MeshParams`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<super::mesh::MeshParams>,
    /// The convex hull of given points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hull: Option<super::mesh::HullParams>,
}

impl BodyParams {
    /// A body with this name and nothing else yet: no frame (the floor for an obstacle), no
    /// padding, no shape. Set one shape before it is validated.
    pub fn named(name: impl Into<String>) -> BodyParams {
        BodyParams {
            name: name.into(),
            frame: None,
            padding_m: 0.0,
            cuboid: None,
            cylinder: None,
            sphere: None,
            capsule: None,
            mesh: None,
            hull: None,
        }
    }
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// A box: centre, full edge lengths (x, y, z in the frame before the yaw), yaw about +z.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxParams {
    pub center_m: [f64; 3],
    pub size_m: [f64; 3],
    #[serde(default, skip_serializing_if = "is_zero")]
    pub yaw_deg: f64,
}

/// A vertical cylinder standing on `base_m` (centre of its bottom face).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderParams {
    pub base_m: [f64; 3],
    pub radius_m: f64,
    pub height_m: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereParams {
    pub center_m: [f64; 3],
    pub radius_m: f64,
}

/// A capsule: the segment `a_m` → `b_m` swept by a ball of `radius_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleParams {
    pub a_m: [f64; 3],
    pub b_m: [f64; 3],
    pub radius_m: f64,
}

/// Sweep-check settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionParams {
    /// Two bodies closer than this count as touching, metres (> 0).
    #[serde(default = "default_tolerance")]
    pub contact_tolerance_m: f64,
    /// Allow a move that starts in collision if it strictly separates the touching bodies.
    #[serde(default)]
    pub allow_escape_from_collision: bool,
}

fn default_tolerance() -> f64 {
    1e-4
}

impl Default for MotionParams {
    fn default() -> Self {
        MotionParams {
            contact_tolerance_m: default_tolerance(),
            allow_escape_from_collision: false,
        }
    }
}

/// Live motion monitor settings (`[monitor]`); every key optional.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MonitorParams {
    /// Delay between a STOP advice reaching the control system and the motors starting to
    /// decelerate, seconds (>= 0).
    pub reaction_time_s: f64,
    /// Deceleration of axes without `accel_deg_per_s2`, deg/s² (> 0).
    pub default_decel_deg_per_s2: f64,
    /// A CONTINUE promises that braking started up to this long after the sample still stops
    /// collision-free, seconds (> 0). Covers the time to the next answer.
    pub decision_window_s: f64,
    /// A stream with moving axes that sends no sample for this long gets a STOP, seconds
    /// (> 0, at most `decision_window_s`).
    pub silence_timeout_s: f64,
    /// Deviation from the validated trajectory reported as leaving it, degrees (> 0).
    pub deviation_tolerance_deg: f64,
    /// How far ahead the prediction looks, seconds (> 0).
    pub horizon_s: f64,
    /// A position change larger than this between two samples counts as motion even when the
    /// axis is not reported moving, degrees (> 0).
    pub position_noise_deg: f64,
}

impl Default for MonitorParams {
    fn default() -> Self {
        MonitorParams {
            reaction_time_s: 0.1,
            default_decel_deg_per_s2: 2.0,
            decision_window_s: 0.3,
            silence_timeout_s: 0.25,
            deviation_tolerance_deg: 0.5,
            horizon_s: 10.0,
            position_noise_deg: 0.01,
        }
    }
}

impl MonitorParams {
    /// The first key (`monitor.<key>`) whose value is out of range, with why.
    pub fn problem(&self) -> Option<(super::FieldPath, String)> {
        let checks: [(&'static str, f64, bool); 7] = [
            (
                "reaction_time_s",
                self.reaction_time_s,
                self.reaction_time_s >= 0.0,
            ),
            (
                "default_decel_deg_per_s2",
                self.default_decel_deg_per_s2,
                self.default_decel_deg_per_s2 > 0.0,
            ),
            (
                "decision_window_s",
                self.decision_window_s,
                self.decision_window_s > 0.0,
            ),
            (
                "silence_timeout_s",
                self.silence_timeout_s,
                self.silence_timeout_s > 0.0 && self.silence_timeout_s <= self.decision_window_s,
            ),
            (
                "deviation_tolerance_deg",
                self.deviation_tolerance_deg,
                self.deviation_tolerance_deg > 0.0,
            ),
            (
                "horizon_s",
                self.horizon_s,
                self.horizon_s > 0.0 && self.horizon_s <= 3600.0,
            ),
            (
                "position_noise_deg",
                self.position_noise_deg,
                self.position_noise_deg > 0.0,
            ),
        ];
        checks
            .into_iter()
            .find(|(_, v, ok)| !(v.is_finite() && *ok))
            .map(|(k, v, _)| {
                let why = match k {
                    "reaction_time_s" => "must be a finite number >= 0",
                    "silence_timeout_s" => "must be > 0 and at most decision_window_s",
                    "horizon_s" => "must be > 0 and at most 3600",
                    _ => "must be a finite number > 0",
                };
                (
                    super::FieldPath::of("monitor").key(k),
                    format!("{why}, got {v}"),
                )
            })
    }
}

/// Which k is held fixed: selects the configuration plane (a4 × a2 for kf, a4 × a6 for ki).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FixedK {
    #[default]
    Kf,
    Ki,
}

impl FixedK {
    /// The configuration plane's axes (x, y): a4 × a2 for fixed kf, a4 × a6 for fixed ki.
    pub fn plane_axes(self) -> (super::Axis, super::Axis) {
        match self {
            FixedK::Kf => (super::Axis::A4, super::Axis::A2),
            FixedK::Ki => (super::Axis::A4, super::Axis::A6),
        }
    }
}

/// How a held crystal angle follows while the configuration plane is sampled.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeldA3 {
    /// a3 = a4 / 2 (the TAS-Paths convention).
    #[default]
    HalfA4,
    /// a3 stays at the current pose's value.
    Current,
}

/// Configuration-space map settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CspaceParams {
    /// Grid step, degrees (both axes unless `resolution_y_deg` is given).
    #[serde(default = "default_resolution")]
    pub resolution_deg: f64,
    /// Grid step along the y axis (a2 or a6), degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resolution_y_deg: Option<f64>,
    /// Cells of margin beyond the axis limits.
    #[serde(default = "default_margin")]
    pub margin_cells: u32,
    /// Held a3 while sampling.
    #[serde(default)]
    pub held_a3: HeldA3,
    /// Minimum distance a planned path keeps from forbidden cells, degrees.
    #[serde(default = "default_min_clearance")]
    pub min_clearance_deg: f64,
}

fn default_resolution() -> f64 {
    0.5
}
fn default_margin() -> u32 {
    4
}
fn default_min_clearance() -> f64 {
    5.0
}

impl CspaceParams {
    /// The grid steps (x, y), degrees: `resolution_y_deg` falls back to `resolution_deg`.
    pub fn resolution_xy_deg(&self) -> (f64, f64) {
        (
            self.resolution_deg,
            self.resolution_y_deg.unwrap_or(self.resolution_deg),
        )
    }
}

impl Default for CspaceParams {
    fn default() -> Self {
        CspaceParams {
            resolution_deg: default_resolution(),
            resolution_y_deg: None,
            margin_cells: default_margin(),
            held_a3: HeldA3::default(),
            min_clearance_deg: default_min_clearance(),
        }
    }
}

/// Crystal settings for (h, k, l, E) ↔ angles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicsParams {
    /// Which wave vector is fixed; also chooses the configuration plane.
    #[serde(default)]
    pub fixed: FixedK,
    /// The fixed wave number, inverse Ångström.
    #[serde(default = "default_k")]
    pub k_fixed_per_angstrom: f64,
    /// Monochromator d-spacing, Ångström (PG(002): 3.355).
    #[serde(default = "default_d")]
    pub mono_d_angstrom: f64,
    /// Analyser d-spacing, Ångström.
    #[serde(default = "default_d")]
    pub ana_d_angstrom: f64,
    /// Lattice constants a, b, c, Ångström.
    #[serde(default = "default_lattice")]
    pub lattice_angstrom: [f64; 3],
    /// Lattice angles alpha, beta, gamma, degrees.
    #[serde(default = "default_lattice_angles")]
    pub lattice_angles_deg: [f64; 3],
    /// First scattering-plane vector (h, k, l).
    #[serde(default = "default_plane_a")]
    pub plane_a: [f64; 3],
    /// Second scattering-plane vector (h, k, l).
    #[serde(default = "default_plane_b")]
    pub plane_b: [f64; 3],
    /// a3 offset, degrees: a3 = angle(Q, plane_a) + offset (see README).
    #[serde(default = "default_a3_offset")]
    pub a3_offset_deg: f64,
}

fn default_k() -> f64 {
    1.4
}
fn default_d() -> f64 {
    3.355
}
fn default_lattice() -> [f64; 3] {
    [5.0, 5.0, 5.0]
}
fn default_lattice_angles() -> [f64; 3] {
    [90.0, 90.0, 90.0]
}
fn default_plane_a() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}
fn default_plane_b() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_a3_offset() -> f64 {
    90.0
}

impl Default for KinematicsParams {
    fn default() -> Self {
        KinematicsParams {
            fixed: FixedK::default(),
            k_fixed_per_angstrom: default_k(),
            mono_d_angstrom: default_d(),
            ana_d_angstrom: default_d(),
            lattice_angstrom: default_lattice(),
            lattice_angles_deg: default_lattice_angles(),
            plane_a: default_plane_a(),
            plane_b: default_plane_b(),
            a3_offset_deg: default_a3_offset(),
        }
    }
}
