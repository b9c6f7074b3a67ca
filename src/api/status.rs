//! The one place that maps errors to gRPC status codes. Bad input names its field in the
//! message (`field: why`) and in the `tasguard-field` metadata entry.

use tonic::{Code, Status};

use crate::collision::MotionError;
use crate::engine::EngineError;
use crate::kinematics::KinematicsError;
use crate::model::{FieldPath, Segment};
use crate::monitor::SampleError;

/// Metadata key carrying the request field at fault.
pub const FIELD_KEY: &str = "tasguard-field";

/// A status naming the field at fault, rendered once here with [`grpc_field`].
pub fn field_status(
    code: Code,
    field: impl Into<FieldPath>,
    message: impl std::fmt::Display,
) -> Status {
    let field = grpc_field(&field.into());
    let mut s = Status::new(code, format!("{field}: {message}"));
    if let Ok(v) = field.parse() {
        s.metadata_mut().insert(FIELD_KEY, v);
    }
    s
}

/// INVALID_ARGUMENT naming `field` (`"mode".into()`, or a path built by a decoder).
pub fn invalid(field: impl Into<FieldPath>, message: impl std::fmt::Display) -> Status {
    field_status(Code::InvalidArgument, field, message)
}

/// OUT_OF_RANGE naming `field`.
pub fn out_of_range(field: impl Into<FieldPath>, message: impl std::fmt::Display) -> Status {
    field_status(Code::OutOfRange, field, message)
}

/// Drive-command errors: limits and ranges are OUT_OF_RANGE, everything else
/// INVALID_ARGUMENT. `at` is where the command sits in the request (`command`,
/// `commands[2]`, the root for a plan request). The message is the core's without its field
/// (the status names it once).
pub fn motion(at: &FieldPath, e: &MotionError) -> Status {
    let field = at.clone().join(e.field());
    match e {
        MotionError::OutOfLimits { .. } | MotionError::OutOfRange { .. } => {
            out_of_range(field, e.message())
        }
        MotionError::NotFinite { .. } | MotionError::BadCommand { .. } => {
            invalid(field, e.message())
        }
    }
}

/// A drive command that is the whole request.
impl From<MotionError> for Status {
    fn from(e: MotionError) -> Status {
        motion(&FieldPath::root(), &e)
    }
}

/// A kinematics error about the (h, k, l, E) or the angles at `at` (`hkle`,
/// `targets[1].hkle`, `angles`): a component is named inside it (`hkle.h`,
/// `angles.a2_deg`), the wave number a ComputeAngles request holds at its own field
/// (`kf_per_angstrom`), a Q that cannot be reached at `at`. NaN is INVALID_ARGUMENT, the rest
/// OUT_OF_RANGE.
pub fn kinematics(at: &FieldPath, e: &KinematicsError) -> Status {
    let field = match e.field() {
        None => at.clone(),
        Some(f) => match f.segments() {
            [Segment::Key(k)] if k == "ki" || k == "kf" => {
                FieldPath::of(format!("{k}_per_angstrom"))
            }
            _ => at.clone().join(&f),
        },
    };
    match e {
        KinematicsError::NotFinite { .. } | KinematicsError::BothFixed { .. } => {
            invalid(field, e.message())
        }
        _ => out_of_range(field, e.message()),
    }
}

/// The gRPC spelling of a core field path: axes as `aN_deg`, and the proto's names where the
/// core's differ (`speeds` → `speeds_deg_per_s`, an op's `replace.body` → `replace.obstacle`).
pub fn grpc_field(path: &FieldPath) -> String {
    path.render(|before, seg| match seg {
        Segment::Axis(a) => format!("{a}_deg").into(),
        Segment::Key(k) => match (before, k.as_ref()) {
            (_, "speeds") => "speeds_deg_per_s".into(),
            (Some(Segment::Key(op)), "body") if op == "replace" => "obstacle".into(),
            _ => k.clone(),
        },
        Segment::Index(i) => i.to_string().into(),
    })
}

/// A bad live-motion sample, named inside the request's `sample`: `t_s` → `sample.t_s`,
/// `a4` → `sample.angles.a4_deg`, `velocity.a4` → `sample.velocities_deg_per_s.a4_deg`.
impl From<SampleError> for Status {
    fn from(e: SampleError) -> Status {
        let sample = FieldPath::of("sample");
        let field = match e.field.segments() {
            [Segment::Axis(a)] => sample.key("angles").axis(*a),
            [Segment::Key(k), Segment::Axis(a)] if k == "velocity" => {
                sample.key("velocities_deg_per_s").axis(*a)
            }
            _ => sample.join(&e.field),
        };
        invalid(field, e.message)
    }
}

/// A call that changes state came without a token: UNAUTHENTICATED.
pub fn no_token() -> Status {
    Status::unauthenticated("this call needs 'authorization: Bearer <token>'")
}

/// A call that changes state came with a token that is not the daemon's: PERMISSION_DENIED.
pub fn bad_token() -> Status {
    Status::permission_denied("the bearer token is not valid")
}

/// Load shed: RESOURCE_EXHAUSTED (the client should back off and retry).
pub fn shed(why: &str) -> Status {
    Status::resource_exhausted(why.to_string())
}

/// A request message over its method's byte limit: RESOURCE_EXHAUSTED, before decoding.
pub fn too_large(method: &str, limit: usize) -> Status {
    Status::resource_exhausted(format!(
        "the {method} request is larger than the {limit} bytes it may have"
    ))
}

/// A message that does not decode: the caller's fault, INVALID_ARGUMENT (prost says INTERNAL).
pub fn malformed(why: &str) -> Status {
    Status::invalid_argument(format!(
        "the request is not a valid protobuf message for this call: {why}"
    ))
}

/// The instrument's kinematics parameters cannot be used (the instrument file's fault, not
/// the request's): FAILED_PRECONDITION in the file's words (`invalid
/// kinematics.mono_d_angstrom: ...`).
pub fn unusable_kinematics(e: &KinematicsError) -> Status {
    Status::failed_precondition(format!("instrument kinematics: {e}"))
}

/// The request stream broke while it was read.
pub fn invalid_stream(why: &str) -> Status {
    Status::invalid_argument(format!("cannot read the request: {why}"))
}

/// Internal failures are logged here, at most 10 a minute (a failing disk fails every
/// request); the next line let through counts the rest (`suppressed`).
static INTERNAL_LOG: crate::telemetry::RateLimit = crate::telemetry::RateLimit::new(10, 60);

/// INTERNAL, logged once here (rate-limited).
pub fn internal(e: &dyn std::fmt::Display) -> Status {
    if let Some(suppressed) = INTERNAL_LOG.allow() {
        tracing::error!(error = %e, suppressed, "internal failure");
    }
    Status::internal(e.to_string())
}

/// Engine errors; internal ones are logged once here.
impl From<EngineError> for Status {
    fn from(e: EngineError) -> Status {
        match &e {
            EngineError::InvalidObstacle { field, message }
            | EngineError::InvalidRequest { field, message } => invalid(field, message),
            EngineError::Motion(m) => motion(&FieldPath::root(), m),
            EngineError::EtagMismatch { .. } => Status::failed_precondition(e.to_string()),
            EngineError::Unavailable(_) => Status::unavailable(e.to_string()),
            EngineError::NotReady(m) => Status::unavailable(m.clone()),
            EngineError::LimitReached { field, message } => {
                field_status(Code::ResourceExhausted, field, message)
            }
            EngineError::Corrupt { .. } | EngineError::Io(_) | EngineError::Internal(_) => {
                if let Some(suppressed) = INTERNAL_LOG.allow() {
                    tracing::error!(error = %e, suppressed, "engine failure");
                }
                Status::internal(e.to_string())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Axis;

    #[test]
    fn field_names_follow_the_proto() {
        let target = FieldPath::of("target").axis(Axis::A4);
        assert_eq!(grpc_field(&target), "target.a4_deg");
        let speed = FieldPath::of("speeds").axis(Axis::A2);
        assert_eq!(grpc_field(&speed), "speeds_deg_per_s.a2_deg");
        assert_eq!(grpc_field(&FieldPath::of("order").index(1)), "order[1]");
        let op = FieldPath::of("ops").index(0).key("replace").key("body");
        assert_eq!(
            grpc_field(&op.key("frame")),
            "ops[0].replace.obstacle.frame"
        );
        let cmd = FieldPath::of("commands").index(2);
        let e = MotionError::NotFinite {
            field: FieldPath::of("start").axis(Axis::A6),
            value: f64::NAN,
        };
        let s = motion(&cmd, &e);
        assert_eq!(
            s.metadata().get(FIELD_KEY).unwrap(),
            "commands[2].start.a6_deg"
        );
        let s = invalid(FieldPath::of("command").key("target").axis(Axis::A4), "NaN");
        assert_eq!(s.code(), Code::InvalidArgument);
        assert_eq!(
            s.metadata().get(FIELD_KEY).unwrap(),
            "command.target.a4_deg"
        );
    }
}
