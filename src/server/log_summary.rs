//! The log keeps what an operator needs, not one line per request.
//!
//! At the default level (`info`) the daemon logs its lifecycle (start, listen, map swaps,
//! shutdown), every obstacle change and every refused mutation (rate-limited), and failed or
//! shed calls as **one summary line per interval** while there were any: the counts by gRPC
//! status code. Per-request lines (method, status, latency) are at `debug`
//! (`RUST_LOG=tower_http=debug`); per-request figures belong to the metrics endpoint.
//!
//! Counting is one relaxed atomic add per call, beside the metrics' own counters.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::server::metrics::{code_name, Metrics};

/// The default interval of the summary line (`log_summary_s`).
pub const INTERVAL: Duration = Duration::from_secs(60);

/// gRPC status codes 0..=16.
const CODES: usize = 17;

/// Calls counted since the last summary line.
#[derive(Default)]
pub struct LogSummary {
    calls: AtomicU64,
    by_code: [AtomicU64; CODES],
}

/// What one interval saw; `None` from [`LogSummary::take`] when nothing failed.
#[derive(Debug, PartialEq, Eq)]
pub struct Interval {
    /// Every call that finished, OK included.
    pub calls: u64,
    /// Calls that ended with a status other than OK.
    pub failed: u64,
    /// RESOURCE_EXHAUSTED answers: load shed at the door or the work queue.
    pub shed: u64,
    /// `CODE=count` for every non-OK code seen, in code order.
    pub by_code: String,
    /// INTERNAL, UNKNOWN or DATA_LOSS seen: the daemon's fault, not the client's.
    pub internal: bool,
}

impl LogSummary {
    /// One finished call.
    pub fn record(&self, code: tonic::Code) {
        self.calls.fetch_add(1, Ordering::Relaxed);
        if let Some(c) = self.by_code.get(code as usize) {
            c.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Takes the counts since the last take; `None` if no call failed or was shed.
    pub fn take(&self) -> Option<Interval> {
        let calls = self.calls.swap(0, Ordering::Relaxed);
        let counts: Vec<u64> = self
            .by_code
            .iter()
            .map(|c| c.swap(0, Ordering::Relaxed))
            .collect();
        let failed: u64 = counts.iter().skip(1).sum();
        if failed == 0 {
            return None;
        }
        let by_code = counts
            .iter()
            .enumerate()
            .skip(1)
            .filter(|(_, n)| **n > 0)
            .map(|(i, n)| format!("{}={n}", code_name(tonic::Code::from(i as i32))))
            .collect::<Vec<_>>()
            .join(" ");
        let code = |c: tonic::Code| counts[c as usize];
        Some(Interval {
            calls,
            failed,
            shed: code(tonic::Code::ResourceExhausted),
            by_code,
            internal: code(tonic::Code::Internal)
                + code(tonic::Code::Unknown)
                + code(tonic::Code::DataLoss)
                > 0,
        })
    }

    /// Writes the summary line for the counts since the last one, if any call failed.
    pub fn log(&self, interval: Duration) {
        let Some(i) = self.take() else { return };
        let interval_s = interval.as_secs_f64();
        if i.internal || i.shed > 0 {
            tracing::warn!(interval_s, calls = i.calls, failed = i.failed, shed = i.shed,
                by_code = %i.by_code, "calls failed or shed in the last interval");
        } else {
            tracing::info!(interval_s, calls = i.calls, failed = i.failed, shed = i.shed,
                by_code = %i.by_code, "calls failed in the last interval");
        }
    }
}

/// Logs a summary every `every` until `stop` completes, and once more then (so the last
/// interval before a shutdown is not lost).
pub async fn run(metrics: Arc<Metrics>, every: Duration, stop: impl std::future::Future) {
    let summary = &metrics.summary;
    let mut tick = tokio::time::interval_at(tokio::time::Instant::now() + every, every);
    tokio::pin!(stop);
    loop {
        tokio::select! {
            _ = tick.tick() => summary.log(every),
            _ = &mut stop => {
                summary.log(every);
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tonic::Code;

    #[test]
    fn an_interval_without_failures_says_nothing() {
        let s = LogSummary::default();
        for _ in 0..1000 {
            s.record(Code::Ok);
        }
        assert_eq!(s.take(), None);
    }

    #[test]
    fn failures_and_shed_calls_are_counted_by_code_and_reset() {
        let s = LogSummary::default();
        s.record(Code::Ok);
        s.record(Code::InvalidArgument);
        s.record(Code::ResourceExhausted);
        s.record(Code::ResourceExhausted);
        let i = s.take().expect("failures");
        assert_eq!((i.calls, i.failed, i.shed), (4, 3, 2));
        assert_eq!(i.by_code, "INVALID_ARGUMENT=1 RESOURCE_EXHAUSTED=2");
        assert!(!i.internal);
        assert_eq!(s.take(), None, "taken counts start again from zero");
        s.record(Code::Internal);
        assert!(s.take().expect("internal").internal);
    }
}
