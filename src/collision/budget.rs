//! A work budget for the sweep check and the planner: a step allowance, a deadline and
//! cancellation flags, checked in their loops. Running out is an answer (not safe, with the
//! reason), never a hang and never a guess.
//!
//! The input bounds of [`crate::model::limits`] keep ordinary work small (a short move takes
//! tens to hundreds of steps); the budget is the second line: whatever an input does, a check
//! ends within its step allowance, at its deadline, or when someone cancels it (the client
//! went away, its gRPC deadline passed, the daemon is stopping).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Why work stopped before it was done.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The step allowance is used up.
    Steps(u64),
    /// The deadline passed.
    Deadline,
    /// A cancellation flag was set.
    Cancelled,
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Steps(n) => write!(f, "the work budget of {n} steps is used up"),
            Stop::Deadline => write!(f, "the request's deadline passed"),
            Stop::Cancelled => write!(f, "the request was cancelled"),
        }
    }
}

/// Limits on the work of one request. Shared by reference between the checks of a plan or a
/// batch (which may run in parallel).
#[derive(Debug)]
pub struct Budget {
    /// Steps (conservative-advancement steps) one sweep check may take.
    pub steps_per_check: u64,
    /// Steps all checks under this budget may take together.
    pub total_steps: u64,
    spent: AtomicU64,
    deadline: Option<Instant>,
    cancel: Vec<Arc<AtomicBool>>,
}

/// Steps one sweep check may take by default. An ordinary move takes tens to a few hundred;
/// a full-range move of every axis of the default instrument near a wall takes a few
/// thousand. At about 1 µs a step this is well under a second.
pub const STEPS_PER_CHECK: u64 = 200_000;
/// Steps a whole plan (hundreds of checks) may take by default.
pub const STEPS_PER_PLAN: u64 = 4_000_000;

impl Default for Budget {
    fn default() -> Self {
        Budget::new(STEPS_PER_CHECK, STEPS_PER_PLAN)
    }
}

impl Budget {
    pub fn new(steps_per_check: u64, total_steps: u64) -> Budget {
        Budget {
            steps_per_check,
            total_steps,
            spent: AtomicU64::new(0),
            deadline: None,
            cancel: Vec::new(),
        }
    }

    /// Stops at `deadline` (the earlier one wins when called twice).
    pub fn with_deadline(mut self, deadline: Instant) -> Budget {
        self.deadline = Some(self.deadline.map_or(deadline, |d| d.min(deadline)));
        self
    }

    /// Stops once `flag` is set.
    pub fn with_cancel(mut self, flag: Arc<AtomicBool>) -> Budget {
        self.cancel.push(flag);
        self
    }

    /// Steps spent so far by every check under this budget.
    pub fn spent(&self) -> u64 {
        self.spent.load(Ordering::Relaxed)
    }

    /// Deadline passed or cancelled (cheap: a few atomic loads and one clock read).
    pub fn interrupted(&self) -> Option<Stop> {
        if self.cancel.iter().any(|c| c.load(Ordering::Relaxed)) {
            return Some(Stop::Cancelled);
        }
        match self.deadline {
            Some(d) if Instant::now() >= d => Some(Stop::Deadline),
            _ => None,
        }
    }

    /// Any reason to stop, including the total step allowance.
    pub fn stopped(&self) -> Option<Stop> {
        if self.spent() >= self.total_steps {
            return Some(Stop::Steps(self.total_steps));
        }
        self.interrupted()
    }

    /// Books `n` steps of one check; the reason to stop, if any.
    pub(crate) fn charge(&self, n: u64) -> Option<Stop> {
        let total = self.spent.fetch_add(n, Ordering::Relaxed) + n;
        if total > self.total_steps {
            return Some(Stop::Steps(self.total_steps));
        }
        self.interrupted()
    }
}

/// Sets a flag when dropped: hand it to a future so that dropping the future (a cancelled or
/// timed-out call) cancels the work it started.
#[derive(Debug)]
pub struct CancelOnDrop(pub Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_limit_stops() {
        let b = Budget::new(10, 100);
        assert_eq!(b.charge(60), None);
        assert_eq!(b.charge(60), Some(Stop::Steps(100)));
        assert_eq!(b.stopped(), Some(Stop::Steps(100)));

        let past = Budget::default().with_deadline(Instant::now());
        assert_eq!(past.interrupted(), Some(Stop::Deadline));

        let flag = Arc::new(AtomicBool::new(false));
        let c = Budget::default().with_cancel(flag.clone());
        assert_eq!(c.interrupted(), None);
        drop(CancelOnDrop(flag));
        assert_eq!(c.interrupted(), Some(Stop::Cancelled));
    }
}
