//! The engine: the only place with concurrency. A [`Guard`] owns
//!
//! - the current [`Snapshot`] in an `ArcSwap`: readers load it lock-free and use one snapshot
//!   for a whole request (instrument, exact checker, obstacle version and etag, newest map);
//! - the durable obstacle store in `data_dir` ([`store`]): `obstacles.json` (written to a
//!   temporary file, fsynced, renamed, directory fsynced) and the append-only `audit.jsonl`;
//! - the rebuild worker ([`rebuild`]): a thread that coalesces bursts of updates, builds the
//!   road map on a dedicated rayon pool and swaps it in without ever regressing the obstacles;
//! - an event channel (`tokio::sync::broadcast`, usable without a runtime) and a status.
//!
//! Validation never waits for the road map: an accepted update publishes a snapshot with the
//! new checker at once and keeps the old map until the new one is built. Updates are
//! serialised by one mutex around the writer path; readers never block.

mod audit;
mod guard;
mod ops;
mod picture;
mod query;
mod ranges;
mod rebuild;
mod snapshot;
pub mod store;
pub mod work;

use std::path::PathBuf;

use crate::model::FieldPath;
use std::time::Duration;

/// Limits the edges use ([`crate::model::limits`]).
pub use crate::model::limits::{BATCH, DEFAULT_MAX_OBSTACLES};
pub use guard::Guard;
pub use ops::{ObstacleOp, UpdateOutcome, UpdateRequest};
pub use picture::MapPicture;
pub use query::{MappedSnapshot, TargetEvaluation, Versions};
#[doc(hidden)]
pub use rebuild::InjectedFailure;
pub use snapshot::{etag_of, MapSnapshot, Snapshot};
pub use store::AuditEntry;
pub use work::WorkPool;

/// How a guard runs.
#[derive(Clone, Debug, PartialEq)]
pub struct GuardSettings {
    /// Directory of `obstacles.json` and `audit.jsonl` (created if missing).
    pub data_dir: PathBuf,
    /// Road-map grid step (x, y) in degrees (> 0).
    pub resolution_deg: (f64, f64),
    /// Threads of the dedicated rebuild pool; 0 = automatic: half the available cores, at
    /// least one (the other half stays with the answers and the instrument control). See
    /// [`GuardSettings::rebuild_pool_threads`].
    pub rebuild_threads: usize,
    /// Coalescing window: a rebuild starts once no update came for this long (bounded by
    /// [`MAX_DEBOUNCE_FACTOR`] windows in a continuous burst).
    pub debounce: Duration,
    /// Most obstacles the store may hold: an update that would leave more is refused
    /// ([`EngineError::LimitReached`]). Default [`crate::model::limits::DEFAULT_MAX_OBSTACLES`].
    pub max_obstacles: usize,
}

/// A continuous burst delays a rebuild by at most this many debounce windows.
pub const MAX_DEBOUNCE_FACTOR: u32 = 10;

impl GuardSettings {
    /// Defaults: 0.5° × 0.5°, automatic rebuild threads (half the cores, at least one),
    /// 50 ms debounce.
    pub fn new(data_dir: impl Into<PathBuf>) -> Self {
        GuardSettings {
            data_dir: data_dir.into(),
            resolution_deg: (0.5, 0.5),
            rebuild_threads: 0,
            debounce: Duration::from_millis(50),
            max_obstacles: crate::model::limits::DEFAULT_MAX_OBSTACLES,
        }
    }

    /// The rebuild pool's size: `rebuild_threads`, or for 0 half of `available` cores (at
    /// least one). The one place that gives 0 its meaning.
    pub fn rebuild_pool_threads(&self, available: usize) -> usize {
        match self.rebuild_threads {
            0 => (available / 2).max(1),
            n => n,
        }
    }

    /// The grid step of the instrument file's `[cspace]` section.
    pub fn with_resolution_of(mut self, params: &crate::model::InstrumentParams) -> Self {
        self.resolution_deg = params.cspace.resolution_xy_deg();
        self
    }
}

/// Errors of the engine. A refused move is not an error; these are.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// An operation of an update is invalid. `field` names it, e.g. `ops[2].add.box.size_m`,
    /// `ops[0].remove.name` (unknown name), `ops[1].replace.body.frame`,
    /// `ops[3].set_all[4].name`, `ops[0].move.delta_m`.
    #[error("{field}: {message}")]
    InvalidObstacle { field: FieldPath, message: String },
    /// Some other part of a request or of the settings is invalid (`probe_poses[1].a4`,
    /// `request_id`, `ops`, `settings.resolution_deg`, or a key of the instrument file).
    #[error("{field}: {message}")]
    InvalidRequest { field: FieldPath, message: String },
    /// A plan request the planner refuses: a pose out of limits or not finite, a speed out of
    /// range, a bad order; the error names its field (`goal.a2`, `speeds.a4`).
    #[error(transparent)]
    Motion(#[from] crate::collision::MotionError),
    /// `expected_etag` is not the current obstacle-set etag.
    #[error("obstacle set changed: expected etag {expected}, current etag {actual}")]
    EtagMismatch { expected: String, actual: String },
    /// The store cannot be trusted; the guard refuses to start rather than serve a wrong map.
    #[error("corrupt store {}: {message}", path.display())]
    Corrupt { path: PathBuf, message: String },
    /// Reading or writing the store failed; the update was not applied.
    #[error("store i/o: {0}")]
    Io(String),
    /// The guard cannot serve this now (shut down, writer broken).
    #[error("unavailable: {0}")]
    Unavailable(String),
    /// No road map serves the request yet (the first build, or a rebuild after the obstacles
    /// changed, is running or failed); the message says which and when to retry.
    #[error("not ready: {0}")]
    NotReady(String),
    /// A step that should not fail did (e.g. drawing a picture); logged where it is mapped.
    #[error("internal: {0}")]
    Internal(String),
    /// A limit of the store is reached: the obstacle count (`field` = `ops`) or the version
    /// counter (`obstacles_version`). Nothing changed.
    #[error("{field}: {message}")]
    LimitReached { field: FieldPath, message: String },
}

/// What the rebuild worker is doing.
#[derive(Clone, Debug, PartialEq)]
pub enum RebuildState {
    Idle,
    Building {
        obstacles_version: u64,
    },
    /// The last build failed; the last good map (if any) is still served.
    Failed {
        obstacles_version: u64,
        message: String,
    },
}

/// A picture of the guard for health and monitoring.
#[derive(Clone, Debug, PartialEq)]
pub struct GuardStatus {
    pub obstacles_version: u64,
    pub etag: String,
    pub obstacle_count: usize,
    /// Newest map: its version, the obstacle version it was built from, its age (s).
    pub map_version: Option<u64>,
    pub map_obstacles_version: Option<u64>,
    pub map_age_s: Option<f64>,
    pub rebuild: RebuildState,
    /// Duration of the last successful build, seconds.
    pub last_build_time_s: Option<f64>,
    /// The last build error, kept after later successes.
    pub last_error: Option<String>,
    pub rebuilds_finished: u64,
    pub rebuilds_failed: u64,
    /// Builds discarded because the obstacles changed while they ran.
    pub rebuilds_superseded: u64,
}

/// Things that happen, in order, to every subscriber.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    ObstaclesChanged {
        version: u64,
        etag: String,
        actor: String,
    },
    RebuildStarted {
        obstacles_version: u64,
    },
    RebuildFinished {
        map_version: u64,
        obstacles_version: u64,
        build_time_s: f64,
    },
    RebuildFailed {
        obstacles_version: u64,
        message: String,
    },
}
