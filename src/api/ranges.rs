//! GetAxisRanges' answer on the wire ([`crate::collision::ranges`] → protobuf).

use super::convert::{angles, versions};
use super::pb;
use crate::collision::{ranges::RESOLUTION_DEG, AxisRanges, EndBound, RangeEnd};
use crate::engine::Versions;
use crate::model::Instrument;

/// The wire value of what bounds an end.
pub fn bound(b: &EndBound) -> pb::RangeBound {
    match b {
        EndBound::Limit => pb::RangeBound::Limit,
        EndBound::Endless => pb::RangeBound::Endless,
        EndBound::Contact { .. } => pb::RangeBound::Contact,
        EndBound::Collision { .. } => pb::RangeBound::Collision,
        EndBound::Undecided { .. } => pb::RangeBound::Undecided,
    }
}

/// The bodies that bound an end (contact, collision) and why it is undecided.
pub fn bodies_and_reason(b: &EndBound) -> (Vec<String>, String) {
    match b {
        EndBound::Contact { bodies } | EndBound::Collision { bodies } => {
            (bodies.clone(), String::new())
        }
        EndBound::Undecided { reason } => (Vec::new(), reason.clone()),
        EndBound::Limit | EndBound::Endless => (Vec::new(), String::new()),
    }
}

fn end(e: &RangeEnd) -> pb::RangeEnd {
    let (bodies, reason) = bodies_and_reason(&e.bound);
    pb::RangeEnd {
        deg: e.deg,
        bound: bound(&e.bound) as i32,
        bodies,
        reason,
    }
}

pub fn response(inst: &Instrument, r: &AxisRanges, ver: &Versions) -> pb::GetAxisRangesResponse {
    pb::GetAxisRangesResponse {
        pose: Some(angles(&r.pose)),
        ranges: r
            .ranges
            .iter()
            .map(|x| pb::AxisRange {
                axis: x.axis.name().to_string(),
                motor: inst.axis(x.axis).motor.clone(),
                value_deg: x.value_deg,
                lower: Some(end(&x.lower)),
                upper: Some(end(&x.upper)),
            })
            .collect(),
        resolution_deg: RESOLUTION_DEG,
        tolerance_m: r.tolerance_m,
        collides: r.collides,
        reason: r.reason.clone(),
        versions: Some(versions(ver)),
    }
}
