//! The rebuild worker: waits for a signal, coalesces a burst, builds the road map of the
//! newest snapshot on a dedicated rayon pool inside `catch_unwind`, and swaps it in.
//!
//! A build whose obstacles were replaced while it ran is discarded (superseded); the update
//! that replaced them has signalled again, so the next round builds the newer set. The swap
//! is an `ArcSwap::rcu` that keeps whatever obstacles are current at that instant, so the
//! obstacles never regress. A failure (error or panic) keeps the last good map.

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime};

use arc_swap::ArcSwap;
use tokio::sync::broadcast;

use super::snapshot::{MapSnapshot, Snapshot};
use super::{Event, RebuildState, MAX_DEBOUNCE_FACTOR};
use crate::planner::{ArmMaps, PlannerMap, ARM_MAP_CAPACITY};

/// A failure the next build is told to have (tests of the failure path).
#[doc(hidden)]
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum InjectedFailure {
    /// The build returns an error.
    Error,
    /// The build panics.
    Panic,
}

#[derive(Debug, Default)]
pub(crate) struct Signal {
    pub pending: bool,
    pub shutdown: bool,
}

#[derive(Debug)]
pub(crate) struct StatusInner {
    pub state: RebuildState,
    pub last_build_time_s: Option<f64>,
    pub last_error: Option<String>,
    pub finished: u64,
    pub failed: u64,
    pub superseded: u64,
}

/// State shared by the guard and its worker. Field by field:
pub(crate) struct Shared {
    /// The current snapshot; replaced only through `rcu` (writer and worker race on it).
    pub current: ArcSwap<Snapshot>,
    /// "Build again" and "stop", with `wake` to tell the worker.
    pub signal: Mutex<Signal>,
    pub wake: Condvar,
    /// Set once by `shutdown`; read lock-free by `update_obstacles` and `wait_for_map`.
    pub stopped: AtomicBool,
    /// `map_ready` is notified (under `map_lock`) after every map swap and on shutdown.
    pub map_lock: Mutex<()>,
    pub map_ready: Condvar,
    pub status: Mutex<StatusInner>,
    /// Sends never block; with no subscriber the event is dropped.
    pub events: broadcast::Sender<Event>,
    pub resolution_deg: (f64, f64),
    pub debounce: Duration,
    pub inject: Mutex<VecDeque<InjectedFailure>>,
}

/// Locks ignoring poisoning: the data behind these locks is plain and stays consistent.
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    pub fn new(snapshot: Snapshot, resolution_deg: (f64, f64), debounce: Duration) -> Shared {
        Shared {
            current: ArcSwap::from_pointee(snapshot),
            signal: Mutex::new(Signal::default()),
            wake: Condvar::new(),
            stopped: AtomicBool::new(false),
            map_lock: Mutex::new(()),
            map_ready: Condvar::new(),
            status: Mutex::new(StatusInner {
                state: RebuildState::Idle,
                last_build_time_s: None,
                last_error: None,
                finished: 0,
                failed: 0,
                superseded: 0,
            }),
            events: broadcast::channel(1024).0,
            resolution_deg,
            debounce,
            inject: Mutex::new(VecDeque::new()),
        }
    }

    pub fn emit(&self, e: Event) {
        let _ = self.events.send(e);
    }

    /// Asks the worker for a build.
    pub fn poke(&self) {
        {
            // A new build is coming: a failed one no longer describes the worker.
            let mut st = lock(&self.status);
            if matches!(st.state, RebuildState::Failed { .. }) {
                st.state = RebuildState::Idle;
            }
        }
        lock(&self.signal).pending = true;
        self.wake.notify_all();
    }

    pub fn stop(&self) {
        self.stopped.store(true, Ordering::SeqCst);
        lock(&self.signal).shutdown = true;
        self.wake.notify_all();
        let _g = lock(&self.map_lock);
        self.map_ready.notify_all();
    }

    fn notify_map(&self) {
        let _g = lock(&self.map_lock);
        self.map_ready.notify_all();
    }

    /// Waits for a signal (unless `immediate`), then for a quiet `debounce` window. False
    /// on shutdown.
    fn wait_for_work(&self, immediate: bool) -> bool {
        let mut g = lock(&self.signal);
        while !immediate && !g.pending && !g.shutdown {
            g = self.wake.wait(g).unwrap_or_else(|e| e.into_inner());
        }
        if g.shutdown {
            return false;
        }
        g.pending = false;
        if immediate || self.debounce.is_zero() {
            return true;
        }
        let start = Instant::now();
        let longest = self.debounce * MAX_DEBOUNCE_FACTOR;
        loop {
            let (g2, timeout) = self
                .wake
                .wait_timeout(g, self.debounce)
                .unwrap_or_else(|e| e.into_inner());
            g = g2;
            if g.shutdown {
                return false;
            }
            if g.pending {
                g.pending = false;
                if start.elapsed() >= longest {
                    return true;
                }
            } else if timeout.timed_out() {
                return true;
            }
        }
    }

    fn set_state(&self, state: RebuildState) {
        lock(&self.status).state = state;
    }

    fn build(&self, pool: &rayon::ThreadPool, snap: &Snapshot) -> Result<PlannerMap, String> {
        let injected = lock(&self.inject).pop_front();
        let (dx, dy) = self.resolution_deg;
        let run = || {
            pool.install(|| {
                match injected {
                    Some(InjectedFailure::Panic) => panic!("injected rebuild panic"),
                    Some(InjectedFailure::Error) => return Err("injected rebuild failure".into()),
                    None => {}
                }
                PlannerMap::build(&snap.checker, dx, dy).map_err(|e| e.to_string())
            })
        };
        match catch_unwind(AssertUnwindSafe(run)) {
            Ok(r) => r,
            Err(payload) => {
                let text = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                Err(format!("road-map build panicked: {text}"))
            }
        }
    }

    fn fail(&self, obstacles_version: u64, message: String) {
        tracing::error!(obstacles_version, %message, "road-map rebuild failed; keeping the last good map");
        {
            let mut st = lock(&self.status);
            st.state = RebuildState::Failed {
                obstacles_version,
                message: message.clone(),
            };
            st.last_error = Some(message.clone());
            st.failed += 1;
        }
        self.emit(Event::RebuildFailed {
            obstacles_version,
            message,
        });
        // Waiters for this version's map need not wait out their timeout.
        self.notify_map();
    }
}

/// The worker's loop; returns on shutdown.
pub(crate) fn run(shared: Arc<Shared>, pool: rayon::ThreadPool) {
    let mut map_version = 0u64;
    let mut immediate = true;
    while shared.wait_for_work(immediate) {
        immediate = false;
        let snap = shared.current.load_full();
        if snap.map_is_current() {
            continue;
        }
        let v = snap.obstacles_version;
        shared.set_state(RebuildState::Building {
            obstacles_version: v,
        });
        shared.emit(Event::RebuildStarted {
            obstacles_version: v,
        });
        let t = Instant::now();
        let result = shared.build(&pool, &snap);
        let build_time_s = t.elapsed().as_secs_f64();
        let map = match result {
            Ok(map) => map,
            Err(message) => {
                shared.fail(v, message);
                continue;
            }
        };
        if shared.current.load().obstacles_version != v {
            tracing::debug!(obstacles_version = v, "road map superseded while building");
            let mut st = lock(&shared.status);
            st.superseded += 1;
            st.state = RebuildState::Idle;
            continue;
        }
        map_version += 1;
        let ms = Arc::new(MapSnapshot {
            map,
            version: map_version,
            obstacles_version: v,
            etag: snap.etag.clone(),
            built_at: SystemTime::now(),
            build_time_s,
            arm_maps: ArmMaps::new(ARM_MAP_CAPACITY),
        });
        shared.current.rcu(|cur| {
            let mut next = Snapshot::clone(cur);
            next.map = Some(ms.clone());
            next
        });
        {
            let mut st = lock(&shared.status);
            st.state = RebuildState::Idle;
            st.last_build_time_s = Some(build_time_s);
            st.finished += 1;
        }
        tracing::info!(
            map_version,
            obstacles_version = v,
            build_time_s,
            "road map swapped in"
        );
        shared.emit(Event::RebuildFinished {
            map_version,
            obstacles_version: v,
            build_time_s,
        });
        shared.notify_map();
    }
}
