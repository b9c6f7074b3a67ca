//! Logging: tracing to stderr, text or JSON, filtered by `RUST_LOG` (default `info` for the
//! daemon, `warn` for one-shot commands). Secrets are never passed to the logger.

use tracing_subscriber::fmt::MakeWriter;

fn install<W>(json: bool, default_level: &str, writer: W)
where
    W: for<'a> MakeWriter<'a> + Send + Sync + 'static,
{
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| default_level.into());
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(writer);
    let _ = if json {
        builder.json().try_init()
    } else {
        builder.with_ansi(false).try_init()
    };
}

/// Installs the global subscriber once, writing to stderr directly; later calls are ignored.
pub fn init(json: bool, default_level: &str) {
    install(json, default_level, std::io::stderr);
}

/// The daemon's logger (level `info`): lines go to stderr from a background thread, so a slow
/// reader of the log (a full journald or container pipe) never stalls a request. If more
/// than 128,000 lines are waiting, new ones are dropped rather than blocking. Keep the guard
/// alive while serving; dropping it flushes what is queued.
pub fn init_daemon(json: bool) -> tracing_appender::non_blocking::WorkerGuard {
    let (writer, guard) = tracing_appender::non_blocking(std::io::stderr());
    install(json, "info", writer);
    guard
}

/// At most `per_window` lines per `window` from one call site; the rest are counted and the
/// count is reported with the next line let through (`suppressed = N`). For warnings that a
/// client can repeat at will (a refused update, a failing peer), so that the log keeps the
/// lines that matter instead of drowning in copies.
pub struct RateLimit {
    per_window: u32,
    window: std::time::Duration,
    state: std::sync::Mutex<RateState>,
}

struct RateState {
    start: Option<std::time::Instant>,
    let_through: u32,
    suppressed: u64,
}

impl RateLimit {
    /// A limit of `per_window` lines per `window_s` seconds.
    pub const fn new(per_window: u32, window_s: u64) -> RateLimit {
        RateLimit {
            per_window,
            window: std::time::Duration::from_secs(window_s),
            state: std::sync::Mutex::new(RateState {
                start: None,
                let_through: 0,
                suppressed: 0,
            }),
        }
    }

    /// `Some(suppressed)` when a line may be written now (with the number of lines dropped
    /// since the last one let through), `None` when it is to be dropped.
    pub fn allow(&self) -> Option<u64> {
        self.allow_at(std::time::Instant::now())
    }

    fn allow_at(&self, now: std::time::Instant) -> Option<u64> {
        let mut s = self.state.lock().unwrap_or_else(|p| p.into_inner());
        let fresh = s.start.is_none_or(|t| now.duration_since(t) >= self.window);
        if fresh {
            s.start = Some(now);
            s.let_through = 0;
        }
        if s.let_through < self.per_window {
            s.let_through += 1;
            Some(std::mem::take(&mut s.suppressed))
        } else {
            s.suppressed += 1;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::RateLimit;
    use std::time::{Duration, Instant};

    #[test]
    fn a_rate_limit_lets_a_few_through_and_counts_the_rest() {
        let limit = RateLimit::new(2, 60);
        let t0 = Instant::now();
        assert_eq!(limit.allow_at(t0), Some(0));
        assert_eq!(limit.allow_at(t0), Some(0));
        for _ in 0..5 {
            assert_eq!(limit.allow_at(t0 + Duration::from_secs(1)), None);
        }
        // A new window: the first line carries the count of what was dropped.
        assert_eq!(limit.allow_at(t0 + Duration::from_secs(61)), Some(5));
        assert_eq!(limit.allow_at(t0 + Duration::from_secs(61)), Some(0));
        assert_eq!(limit.allow_at(t0 + Duration::from_secs(62)), None);
    }
}
