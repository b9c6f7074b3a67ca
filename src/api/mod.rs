//! The gRPC API: the only place that sees protobuf and `tonic::Status`.

/// Generated protobuf and tonic code for `tasguard.v1`.
#[allow(clippy::all, missing_docs)]
pub mod pb {
    tonic::include_proto!("tasguard.v1");
}

/// Encoded file descriptor set, for gRPC reflection.
pub const FILE_DESCRIPTOR_SET: &[u8] = tonic::include_file_descriptor_set!("tasguard_descriptor");

pub mod admission;
pub mod auth;
pub mod codec;
pub mod convert;
pub mod monitor;
pub mod ranges;
pub mod scene;
pub mod service;
pub mod shape;
pub mod status;
pub mod vocab;
pub mod wire;

pub use service::Service;

/// Where the handlers count their answers (verdicts and plan outcomes, as on the wire). The server's
/// Prometheus metrics implement it; the api itself does not know about Prometheus, so the
/// dependency points from the server down to the api and not back.
pub trait Recorder: Send + Sync {
    /// One verdict, by its outcome.
    fn verdict(&self, outcome: pb::Outcome);
    /// One plan answer, by its outcome.
    fn plan(&self, outcome: pb::PlanOutcome);
}
