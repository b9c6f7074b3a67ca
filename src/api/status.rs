//! The one place that maps errors to gRPC status codes. Bad input names its field in the
//! message (`field: why`) and in the `tasguard-field` metadata entry.

use tonic::{Code, Status};

use crate::collision::MotionError;
use crate::engine::EngineError;

/// Metadata key carrying the request field at fault.
pub const FIELD_KEY: &str = "tasguard-field";

/// A status naming the field at fault.
pub fn field_status(code: Code, field: &str, message: impl std::fmt::Display) -> Status {
    let mut s = Status::new(code, format!("{field}: {message}"));
    if let Ok(v) = field.parse() {
        s.metadata_mut().insert(FIELD_KEY, v);
    }
    s
}

pub fn invalid(field: &str, message: impl std::fmt::Display) -> Status {
    field_status(Code::InvalidArgument, field, message)
}

pub fn out_of_range(field: &str, message: impl std::fmt::Display) -> Status {
    field_status(Code::OutOfRange, field, message)
}

/// Drive-command errors: limits and ranges are OUT_OF_RANGE, everything else
/// INVALID_ARGUMENT. The message is the core's without its field (the status names it once).
pub fn motion(prefix: &str, e: &MotionError) -> Status {
    let field = format!("{prefix}{}", proto_field(e.field()));
    match e {
        MotionError::OutOfLimits { .. } | MotionError::OutOfRange { .. } => {
            out_of_range(&field, e.message())
        }
        MotionError::NotFinite { .. } | MotionError::BadCommand { .. } => {
            invalid(&field, e.message())
        }
    }
}

/// `start.a2` → `start.a2_deg` (the proto's field names).
pub fn proto_field(core: &str) -> String {
    let mut out = String::new();
    for (i, part) in core.split('.').enumerate() {
        if i > 0 {
            out.push('.');
        }
        out.push_str(part);
        if part.len() == 2 && part.starts_with('a') && part.as_bytes()[1].is_ascii_digit() {
            out.push_str("_deg");
        }
    }
    out.replace("speeds.", "speeds_deg_per_s.")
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

/// The request stream broke while it was read.
pub fn invalid_stream(why: &str) -> Status {
    Status::invalid_argument(format!("cannot read the request: {why}"))
}

/// INTERNAL, logged once here.
pub fn internal(e: &dyn std::fmt::Display) -> Status {
    tracing::error!(error = %e, "internal failure");
    Status::internal(e.to_string())
}

/// Engine errors; internal ones are logged once here.
pub fn engine(e: EngineError) -> Status {
    match &e {
        EngineError::InvalidObstacle { field, message }
        | EngineError::InvalidRequest { field, message } => invalid(
            &proto_field(field).replace(".replace.body", ".replace.obstacle"),
            message,
        ),
        EngineError::EtagMismatch { .. } => Status::failed_precondition(e.to_string()),
        EngineError::Unavailable(_) => Status::unavailable(e.to_string()),
        EngineError::NotReady(m) => Status::unavailable(m.clone()),
        EngineError::LimitReached { field, message } => {
            field_status(Code::ResourceExhausted, field, message)
        }
        EngineError::Corrupt { .. } | EngineError::Io(_) | EngineError::Internal(_) => {
            tracing::error!(error = %e, "engine failure");
            Status::internal(e.to_string())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_names_follow_the_proto() {
        assert_eq!(proto_field("target.a4"), "target.a4_deg");
        assert_eq!(proto_field("speeds.a2"), "speeds_deg_per_s.a2_deg");
        assert_eq!(proto_field("order[1]"), "order[1]");
        let s = invalid("command.target.a4_deg", "NaN");
        assert_eq!(s.code(), Code::InvalidArgument);
        assert_eq!(
            s.metadata().get(FIELD_KEY).unwrap(),
            "command.target.a4_deg"
        );
    }
}
