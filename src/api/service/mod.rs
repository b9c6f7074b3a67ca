//! The gRPC service: thin handlers, decode → engine → encode, by concept: `moves.rs`
//! (validate, plan, evaluate, angles), `obstacles.rs` (obstacles and their audit trail),
//! `ranges.rs` (each axis' free range),
//! `read.rs` (status, events, pictures and the console's scene and map). This file holds the
//! service's state, where heavy work runs, and the table of handlers.

mod moves;
mod obstacles;
mod ranges;
mod read;

pub use read::status_of;

use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use tokio_stream::Stream;
use tonic::{Request, Response, Status};

use super::admission::{deadline_of, Gates};
use super::auth::Auth;
use super::pb::{self, guard_service_server::GuardService};
use crate::collision::{Budget, CancelOnDrop};
use crate::engine::{Guard, WorkPool};

/// Longest a planning request waits for a road map that matches the obstacles.
const MAP_WAIT: Duration = Duration::from_secs(2);

pub struct Service {
    pub(crate) guard: Arc<Guard>,
    pub(crate) auth: Auth,
    pub(crate) metrics: Arc<dyn super::Recorder>,
    /// Where heavy work runs, and the slots that bound it.
    pub(crate) pool: Arc<WorkPool>,
    pub(crate) gates: Arc<Gates>,
}

/// Steps a `ValidateMove` may take inline on an async worker (well under a millisecond);
/// a check that needs more moves to the work pool with the full budget.
pub const INLINE_STEPS: u64 = 2_000;
/// A `PlanPath` is first tried inline on an async worker (at most one per worker thread at
/// once), with this many sweep steps in all and [`INLINE_PLAN_TIME`], when its maps are built
/// and need no wait; one that needs more (or a map) goes to the work pool with the full
/// budget. Most plans take about a millisecond.
pub const INLINE_PLAN_STEPS: u64 = 20_000;
pub const INLINE_PLAN_TIME: Duration = Duration::from_millis(5);
/// Commands converted, checked and encoded together in a `ValidateMoves` call.
const CHUNK: usize = 256;

impl Service {
    pub fn new(
        guard: Arc<Guard>,
        auth: Auth,
        metrics: Arc<dyn super::Recorder>,
        pool: Arc<WorkPool>,
        gates: Arc<Gates>,
    ) -> Service {
        Service {
            guard,
            auth,
            metrics,
            pool,
            gates,
        }
    }

    /// Runs `f` on the work pool with a budget for this call: its gRPC deadline (at most
    /// [`crate::engine::work::MAX_WORK`]), cancelled when the call is dropped (client gone,
    /// deadline passed) or the daemon stops.
    async fn work<T: Send + 'static>(
        &self,
        deadline: Option<std::time::Instant>,
        f: impl FnOnce(&Budget) -> Result<T, Status> + Send + 'static,
    ) -> Result<T, Status> {
        let flag = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let _cancel = CancelOnDrop(flag.clone());
        let budget = self.pool.budget(deadline, flag);
        self.pool
            .run(move || f(&budget))
            .await
            .map_err(|e| super::status::internal(&e))?
    }
}

/// Short blocking reads of the console's calls (a file, a wait for the map) on tokio's
/// blocking pool; CPU-heavy work goes to the work pool ([`Service::work`]) instead.
async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, Status> + Send + 'static,
) -> Result<T, Status> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| super::status::internal(&format!("worker failed: {e}")))?
}

type EventStream = Pin<Box<dyn Stream<Item = Result<pb::WatchEventsResponse, Status>> + Send>>;

#[tonic::async_trait]
impl GuardService for Service {
    async fn validate_move(
        &self,
        req: Request<pb::ValidateMoveRequest>,
    ) -> Result<Response<pb::ValidateMoveResponse>, Status> {
        moves::validate_move(self, req).await
    }

    async fn validate_moves(
        &self,
        req: Request<pb::ValidateMovesRequest>,
    ) -> Result<Response<pb::ValidateMovesResponse>, Status> {
        moves::validate_moves(self, req).await
    }

    async fn plan_path(
        &self,
        req: Request<pb::PlanPathRequest>,
    ) -> Result<Response<pb::PlanPathResponse>, Status> {
        moves::plan_path(self, req).await
    }

    async fn evaluate_targets(
        &self,
        req: Request<pb::EvaluateTargetsRequest>,
    ) -> Result<Response<pb::EvaluateTargetsResponse>, Status> {
        moves::evaluate_targets(self, req).await
    }

    async fn compute_angles(
        &self,
        req: Request<pb::ComputeAnglesRequest>,
    ) -> Result<Response<pb::ComputeAnglesResponse>, Status> {
        moves::compute_angles(self, req).await
    }

    async fn get_obstacles(
        &self,
        req: Request<pb::GetObstaclesRequest>,
    ) -> Result<Response<pb::GetObstaclesResponse>, Status> {
        obstacles::get_obstacles(self, req).await
    }

    async fn update_obstacles(
        &self,
        req: Request<pb::UpdateObstaclesRequest>,
    ) -> Result<Response<pb::UpdateObstaclesResponse>, Status> {
        obstacles::update_obstacles(self, req).await
    }

    async fn get_status(
        &self,
        _req: Request<pb::GetStatusRequest>,
    ) -> Result<Response<pb::GetStatusResponse>, Status> {
        Ok(Response::new(status_of(&self.guard)))
    }

    type WatchEventsStream = EventStream;

    async fn watch_events(
        &self,
        req: Request<pb::WatchEventsRequest>,
    ) -> Result<Response<EventStream>, Status> {
        read::watch_events(self, req).await
    }

    type MonitorMotionStream = super::monitor::MonitorStream;

    async fn monitor_motion(
        &self,
        req: Request<tonic::Streaming<pb::MonitorMotionRequest>>,
    ) -> Result<Response<Self::MonitorMotionStream>, Status> {
        Ok(Response::new(super::monitor::serve(
            self.guard.clone(),
            req.into_inner(),
        )))
    }

    async fn render_config_space(
        &self,
        req: Request<pb::RenderConfigSpaceRequest>,
    ) -> Result<Response<pb::RenderConfigSpaceResponse>, Status> {
        read::render_config_space(self, req).await
    }

    async fn get_scene(
        &self,
        req: Request<pb::GetSceneRequest>,
    ) -> Result<Response<pb::GetSceneResponse>, Status> {
        read::get_scene(self, req).await
    }

    async fn get_map(
        &self,
        req: Request<pb::GetMapRequest>,
    ) -> Result<Response<pb::GetMapResponse>, Status> {
        read::get_map(self, req).await
    }

    async fn get_audit_log(
        &self,
        req: Request<pb::GetAuditLogRequest>,
    ) -> Result<Response<pb::GetAuditLogResponse>, Status> {
        obstacles::get_audit_log(self, req).await
    }

    async fn get_axis_ranges(
        &self,
        req: Request<pb::GetAxisRangesRequest>,
    ) -> Result<Response<pb::GetAxisRangesResponse>, Status> {
        ranges::get_axis_ranges(self, req).await
    }
}
