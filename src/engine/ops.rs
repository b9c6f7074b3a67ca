//! Obstacle updates: the operations, their application to a list, and errors that name the
//! operation at fault.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::EngineError;
use crate::model::params::BodyParams;
use crate::model::{FieldPath, Instrument, InstrumentParams, ModelError, Pose};

/// One change to the obstacle list. Names are unique among all bodies and obstacles.
///
/// Bodies come as the instrument file gives them ([`BodyParams`]): that is the format the
/// store keeps, the etag hashes, and the request fingerprint (kept in the store to recognise
/// a repeated request id across restarts) is computed over. Each is validated once, when the
/// candidate instrument is built ([`candidate`]), and an error is named under its op.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleOp {
    /// Appends an obstacle; its name must be new.
    Add(BodyParams),
    /// Removes the obstacle of this name.
    Remove { name: String },
    /// Replaces the obstacle `name` in place (the body may carry a new, unused name).
    Replace { name: String, body: BodyParams },
    /// Translates the obstacle's shape by `delta_m` (metres, lab frame).
    Move { name: String, delta_m: [f64; 3] },
    /// Replaces the whole list.
    SetAll(Vec<BodyParams>),
}

impl ObstacleOp {
    /// Short text for the audit trail.
    pub fn summary(&self) -> String {
        match self {
            ObstacleOp::Add(b) => format!("add '{}'", b.name),
            ObstacleOp::Remove { name } => format!("remove '{name}'"),
            ObstacleOp::Replace { name, body } if *name == body.name => {
                format!("replace '{name}'")
            }
            ObstacleOp::Replace { name, body } => format!("replace '{name}' by '{}'", body.name),
            ObstacleOp::Move { name, delta_m } => format!("move '{name}' by {delta_m:?} m"),
            ObstacleOp::SetAll(list) => format!("set_all ({} obstacles)", list.len()),
        }
    }
}

/// An update of the obstacle list.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UpdateRequest {
    /// Applied in order, all or nothing.
    pub ops: Vec<ObstacleOp>,
    /// Refuse with [`EngineError::EtagMismatch`] unless the current etag is this.
    pub expected_etag: Option<String>,
    /// Dry run: validate and report `newly_blocked`, change nothing.
    pub validate_only: bool,
    /// Idempotency key: a repeated id returns the stored outcome (kept for the last
    /// [`super::store::MAX_REQUEST_IDS`] applied updates, across restarts).
    pub request_id: Option<String>,
    /// Who asks (for the audit trail).
    pub actor: String,
    /// Poses (motor degrees) to test: which are free now and collide after the update.
    pub probe_poses: Vec<Pose>,
}

/// What an update did (or, for `validate_only`, would do).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UpdateOutcome {
    pub applied: bool,
    pub etag_before: String,
    pub etag_after: String,
    /// The version after the update (unchanged for a dry run).
    pub obstacles_version: u64,
    /// Indices into `probe_poses` of poses free before and colliding after.
    pub newly_blocked: Vec<usize>,
    /// True when this is the stored outcome of an earlier request with the same id.
    #[serde(default)]
    pub replayed: bool,
}

/// Fingerprint of the ops of a request, to refuse a reused request id with other ops.
pub(crate) fn fingerprint(ops: &[ObstacleOp]) -> String {
    let json = serde_json::to_vec(ops).expect("ops serialise");
    let digest = Sha256::digest(&json);
    digest[..16].iter().map(|b| format!("{b:02x}")).collect()
}

fn invalid(field: FieldPath, message: impl Into<String>) -> EngineError {
    EngineError::InvalidObstacle {
        field,
        message: message.into(),
    }
}

/// The list after the ops, and per entry the key path of the op that produced it.
struct Applied {
    list: Vec<BodyParams>,
    origin: Vec<Option<FieldPath>>,
}

impl Applied {
    /// The path entry `j` is named by: the op that produced it, or its place in the list.
    fn origin_of(&self, j: usize) -> FieldPath {
        self.origin
            .get(j)
            .cloned()
            .flatten()
            .unwrap_or_else(|| FieldPath::of("obstacles").index(j))
    }

    fn position(&self, name: &str) -> Option<usize> {
        self.list.iter().position(|b| b.name == name)
    }

    fn unknown(&self, name: &str, field: FieldPath, base: &InstrumentParams) -> EngineError {
        if base.bodies.iter().any(|b| b.name == name) {
            invalid(
                field,
                format!("'{name}' is an instrument body, not an obstacle; it cannot be changed"),
            )
        } else {
            invalid(field, format!("no obstacle is named '{name}'"))
        }
    }

    /// Refuses a name already used by another obstacle (index `except` aside).
    fn check_free_name(
        &self,
        name: &str,
        except: Option<usize>,
        field: FieldPath,
    ) -> Result<(), EngineError> {
        match self.position(name) {
            Some(j) if Some(j) != except => Err(invalid(
                field,
                format!("an obstacle named '{name}' already exists"),
            )),
            _ => Ok(()),
        }
    }
}

fn apply(
    base: &InstrumentParams,
    current: &[BodyParams],
    ops: &[ObstacleOp],
) -> Result<Applied, EngineError> {
    let mut a = Applied {
        list: current.to_vec(),
        origin: vec![None; current.len()],
    };
    for (i, op) in ops.iter().enumerate() {
        match op {
            ObstacleOp::Add(body) => {
                let at = op_path(i).key("add");
                a.check_free_name(&body.name, None, at.clone().key("name"))?;
                a.list.push(body.clone());
                a.origin.push(Some(at));
            }
            ObstacleOp::Remove { name } => {
                let field = op_path(i).key("remove").key("name");
                let j = a
                    .position(name)
                    .ok_or_else(|| a.unknown(name, field, base))?;
                a.list.remove(j);
                a.origin.remove(j);
            }
            ObstacleOp::Replace { name, body } => {
                let field = op_path(i).key("replace").key("name");
                let j = a
                    .position(name)
                    .ok_or_else(|| a.unknown(name, field, base))?;
                let at = op_path(i).key("replace").key("body");
                a.check_free_name(&body.name, Some(j), at.clone().key("name"))?;
                a.list[j] = body.clone();
                a.origin[j] = Some(at);
            }
            ObstacleOp::Move { name, delta_m } => {
                let field = op_path(i).key("move").key("name");
                let j = a
                    .position(name)
                    .ok_or_else(|| a.unknown(name, field, base))?;
                let span = crate::model::extent::SIZE_M;
                if !delta_m.iter().all(|x| x.is_finite() && x.abs() <= span) {
                    return Err(invalid(
                        op_path(i).key("move").key("delta_m"),
                        format!("must be three finite numbers within ±{span} m, got {delta_m:?}"),
                    ));
                }
                // An entry an earlier op of this request brought without one shape is that
                // op's fault.
                let shape = a.list[j]
                    .shape(&a.origin_of(j))
                    .map_err(|e| invalid(e.path, e.message))?;
                a.list[j].set_shape(shape.translated(*delta_m));
                a.origin[j] = Some(op_path(i).key("move"));
            }
            ObstacleOp::SetAll(list) => {
                a.list.clear();
                a.origin.clear();
                for (k, body) in list.iter().enumerate() {
                    let at = op_path(i).key("set_all").index(k);
                    a.check_free_name(&body.name, None, at.clone().key("name"))?;
                    a.list.push(body.clone());
                    a.origin.push(Some(at));
                }
            }
        }
    }
    Ok(a)
}

/// The path of operation `i` of a request.
fn op_path(i: usize) -> FieldPath {
    FieldPath::of("ops").index(i)
}

/// Maps a model error on the candidate instrument back to the op that produced the entry:
/// an error inside `obstacles[j]` is named under that op's path; an error elsewhere that is
/// about obstacles (a fixed body overlapping a new obstacle) names the first op whose
/// obstacle it is about.
fn map_model_error(e: ModelError, a: &Applied) -> EngineError {
    let origin = |j: usize| a.origin.get(j).cloned().flatten();
    if let Some((j, tail)) = e.path.under_list("obstacles") {
        return invalid(a.origin_of(j).join(&tail), e.message);
    }
    let mut about: Vec<usize> = e
        .entries
        .iter()
        .filter_map(|p| p.under_list("obstacles").map(|(j, _)| j))
        .collect();
    about.sort_unstable();
    if let Some(prefix) = about.into_iter().find_map(origin) {
        return invalid(prefix, e.message);
    }
    invalid("ops".into(), format!("key '{}': {}", e.path, e.message))
}

/// Validates `ops` against the current list: the candidate instrument.
pub(crate) fn candidate(
    base: &InstrumentParams,
    current: &[BodyParams],
    ops: &[ObstacleOp],
) -> Result<Instrument, EngineError> {
    if ops.is_empty() {
        return Err(EngineError::InvalidRequest {
            field: "ops".into(),
            message: "must contain at least one operation".into(),
        });
    }
    let a = apply(base, current, ops)?;
    super::snapshot::build_instrument(base, a.list.clone()).map_err(|e| map_model_error(e, &a))
}

/// Refuses probe poses with non-finite angles.
pub(crate) fn check_probes(poses: &[Pose]) -> Result<(), EngineError> {
    for (k, q) in poses.iter().enumerate() {
        if let Some(axis) = q.first_non_finite() {
            return Err(EngineError::InvalidRequest {
                field: FieldPath::of("probe_poses").index(k).axis(axis),
                message: format!("must be a finite angle (deg), got {}", q.get(axis)),
            });
        }
    }
    Ok(())
}
