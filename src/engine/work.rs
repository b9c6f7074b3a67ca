//! The work pool: CPU-heavy requests (batches, plans, pictures, updates with probes) run here,
//! off the async workers that answer health, status and short checks.
//!
//! A dedicated rayon pool whose threads run at a lower scheduling priority (nice +10 on
//! Linux): when heavy work and a short check compete for the CPU, the short check wins, so
//! its latency holds under load. Admission (how many heavy calls run and wait) is the api's
//! business ([`crate::api::admission`]); the pool only runs what it is given.
//!
//! [`WorkPool::stop`] sets a flag that every budget made with [`WorkPool::budget`] watches:
//! at shutdown, running work ends at its next look at the flag (sub-millisecond), and the
//! daemon exits promptly instead of finishing worst-case plans.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::collision::Budget;

/// Nice value of the pool's threads.
const NICE: i32 = 10;
/// The most time one request's work may take, whatever its deadline.
pub const MAX_WORK: Duration = Duration::from_secs(10);

pub struct WorkPool {
    pool: rayon::ThreadPool,
    stopping: Arc<AtomicBool>,
}

impl std::fmt::Debug for WorkPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WorkPool")
            .field("threads", &self.pool.current_num_threads())
            .finish()
    }
}

/// Lowers the calling thread's priority (best effort; Linux applies nice per thread).
fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority on the calling thread id only changes its own scheduling weight.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, NICE);
    }
}

/// The work was dropped (the pool stopped, or the job panicked).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the work pool dropped the job (shutting down, or the job panicked)")]
pub struct Dropped;

impl WorkPool {
    /// A pool of `threads` threads (0: one per core).
    pub fn new(threads: usize) -> Result<WorkPool, String> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("tasguard-work-{i}"))
            .start_handler(|_| lower_priority())
            // Without a handler a panicking job aborts the process; with it the caller sees
            // `Dropped` and answers INTERNAL.
            .panic_handler(|_| tracing::error!("a job of the work pool panicked"))
            .build()
            .map_err(|e| format!("cannot start the work pool: {e}"))?;
        Ok(WorkPool {
            pool,
            stopping: Arc::new(AtomicBool::new(false)),
        })
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Makes every budget of this pool stop (shutdown).
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::SeqCst);
    }

    pub fn is_stopping(&self) -> bool {
        self.stopping.load(Ordering::SeqCst)
    }

    /// A budget for one request: the default step allowances, the earlier of `deadline` and
    /// [`MAX_WORK`] from now, the request's `cancel` flag and the pool's stop flag.
    pub fn budget(&self, deadline: Option<Instant>, cancel: Arc<AtomicBool>) -> Budget {
        let cap = Instant::now() + MAX_WORK;
        Budget::default()
            .with_deadline(deadline.map_or(cap, |d| d.min(cap)))
            .with_cancel(cancel)
            .with_cancel(self.stopping.clone())
    }

    /// Runs `f` on the pool (inside it, so its rayon `par_iter`s use the pool too) and waits
    /// for the result without blocking an async worker.
    pub async fn run<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, Dropped> {
        let (tx, rx) = tokio::sync::oneshot::channel();
        self.pool.spawn(move || {
            let _ = tx.send(f());
        });
        rx.await.map_err(|_| Dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn runs_off_the_caller_and_stops_budgets() {
        let pool = WorkPool::new(1).unwrap();
        let name = pool
            .run(|| std::thread::current().name().map(str::to_string))
            .await
            .unwrap();
        assert_eq!(name.as_deref(), Some("tasguard-work-0"));
        let b = pool.budget(None, Arc::new(AtomicBool::new(false)));
        assert!(b.interrupted().is_none());
        pool.stop();
        assert_eq!(b.interrupted(), Some(crate::collision::Stop::Cancelled));
        // A panicking job is reported, not propagated into the caller.
        assert_eq!(pool.run(|| panic!("boom")).await, Err::<(), _>(Dropped));
    }
}
