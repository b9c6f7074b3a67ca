//! GetAxisRanges: decode the pose, ask the engine, encode the free interval of every axis.

use tonic::{Request, Response, Status};

use super::{deadline_of, Service, INLINE_STEPS};
use crate::api::convert::{self, partial};
use crate::api::pb;
use crate::api::ranges::response;
use crate::collision::Budget;
use crate::model::FieldPath;

/// Sweep steps the inline attempt may take in all (a few hundred microseconds); ranges that
/// need more are computed on the work pool with the call's full budget.
const INLINE_RANGE_STEPS: u64 = 12 * INLINE_STEPS;

pub(super) async fn get_axis_ranges(
    svc: &Service,
    req: Request<pb::GetAxisRangesRequest>,
) -> Result<Response<pb::GetAxisRangesResponse>, Status> {
    let inst = svc.guard.snapshot().instrument.clone();
    let at = FieldPath::of("pose");
    let given = partial(req.get_ref().pose.as_ref(), &at)?;
    let q = convert::completed(&inst, &inst.current, &given, &at)?;
    let inline = Budget::new(INLINE_STEPS, INLINE_RANGE_STEPS);
    let (mut r, mut ver) = svc.guard.axis_ranges(&q, &inline);
    if r.undecided() {
        let deadline = deadline_of(req.metadata().as_ref());
        let _slot = svc.gates.heavy(deadline).await?;
        let guard = svc.guard.clone();
        (r, ver) = svc
            .work(deadline, move |b| Ok(guard.axis_ranges(&q, b)))
            .await?;
    }
    Ok(Response::new(response(&inst, &r, &ver)))
}
