//! [`Guard`]: snapshots for readers, the serialised writer path, the worker's lifetime.

use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use tokio::sync::broadcast;

use super::ops::{candidate, check_probes, fingerprint, UpdateOutcome, UpdateRequest};
use super::rebuild::{self, lock, InjectedFailure, Shared};
use super::snapshot::{build_instrument, Snapshot};
use super::store::{rfc3339, unix_s, AuditEntry, RequestRecord, Store, Stored};
use super::{EngineError, Event, GuardSettings, GuardStatus, RebuildState};
use crate::model::{FieldPath, InstrumentParams};

/// The collision guard's state: see the [module](super) documentation.
pub struct Guard {
    shared: Arc<Shared>,
    /// The instrument file as loaded; its obstacle list is replaced by the store's.
    base: InstrumentParams,
    /// The writer path: every update holds this for its whole duration.
    writer: Mutex<Store>,
    worker: Mutex<Option<JoinHandle<()>>>,
    /// Size of the rebuild pool (settings resolved: never 0).
    rebuild_threads: usize,
    max_obstacles: usize,
}

/// Refuses a request id or actor that is empty, too long or does not print.
fn check_ids(req: &UpdateRequest) -> Result<(), EngineError> {
    use crate::model::limits::{check_text, ID_CHARS, OPS_PER_UPDATE, PROBE_POSES};
    let bad = |field: &'static str, message: String| EngineError::InvalidRequest {
        field: field.into(),
        message,
    };
    if let Some(id) = req.request_id.as_deref().filter(|s| !s.is_empty()) {
        check_text(id, ID_CHARS).map_err(|m| bad("request_id", m))?;
    }
    if req.ops.len() > OPS_PER_UPDATE {
        return Err(bad(
            "ops",
            format!(
                "at most {OPS_PER_UPDATE} operations per update, got {}",
                req.ops.len()
            ),
        ));
    }
    if req.probe_poses.len() > PROBE_POSES {
        return Err(bad(
            "probe_poses",
            format!(
                "at most {PROBE_POSES} probe poses per update, got {}",
                req.probe_poses.len()
            ),
        ));
    }
    Ok(())
}

fn check_settings(s: &GuardSettings) -> Result<(), EngineError> {
    let (dx, dy) = s.resolution_deg;
    if !(dx.is_finite() && dx > 0.0 && dy.is_finite() && dy > 0.0) {
        return Err(EngineError::InvalidRequest {
            field: FieldPath::of("settings").key("resolution_deg"),
            message: format!("must be two finite numbers > 0 (deg), got ({dx}, {dy})"),
        });
    }
    Ok(())
}

impl Guard {
    /// Opens the store in `settings.data_dir`: its obstacles replace the file's; with no
    /// store (first start) the file's obstacles are used at version 0 and written. Starts the
    /// rebuild worker, which builds the first map at once (see [`Guard::is_ready`]).
    pub fn open(base: InstrumentParams, settings: GuardSettings) -> Result<Guard, EngineError> {
        check_settings(&settings)?;
        let (mut store, stored) = Store::open(&settings.data_dir, &base.instrument.name)?;
        let snapshot = match stored {
            Some(st) => {
                let inst = build_instrument(&base, st.obstacles).map_err(|e| {
                    // The store is at fault when the instrument builds without its obstacles
                    // (e.g. a stored obstacle overlaps a fixed body): name the file.
                    if e.path.under_list("obstacles").is_some()
                        || build_instrument(&base, Vec::new()).is_ok()
                    {
                        EngineError::Corrupt {
                            path: store.path(),
                            message: format!("stored obstacles do not fit the instrument: {e}"),
                        }
                    } else {
                        EngineError::InvalidRequest {
                            field: e.path,
                            message: e.message,
                        }
                    }
                })?;
                Snapshot::new(inst, st.obstacles_version)
            }
            None => {
                let inst = build_instrument(&base, base.obstacles.clone()).map_err(|e| {
                    EngineError::InvalidRequest {
                        field: e.path,
                        message: e.message,
                    }
                })?;
                let snap = Snapshot::new(inst, 0);
                store.commit(&stored_of(&snap), None)?;
                snap
            }
        };
        tracing::info!(
            obstacles_version = snapshot.obstacles_version,
            etag = %snapshot.etag,
            obstacles = snapshot.obstacles().len(),
            "obstacle store opened"
        );
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        let rebuild_threads = settings.rebuild_pool_threads(cores);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(rebuild_threads)
            .thread_name(|i| format!("tasguard-rebuild-{i}"))
            .build()
            .map_err(|e| EngineError::Unavailable(format!("cannot start the rebuild pool: {e}")))?;
        let shared = Arc::new(Shared::new(
            snapshot,
            settings.resolution_deg,
            settings.debounce,
        ));
        let worker_shared = shared.clone();
        let handle = std::thread::Builder::new()
            .name("tasguard-rebuild".into())
            .spawn(move || rebuild::run(worker_shared, pool))
            .map_err(|e| {
                EngineError::Unavailable(format!("cannot start the rebuild worker: {e}"))
            })?;
        Ok(Guard {
            shared,
            base,
            writer: Mutex::new(store),
            worker: Mutex::new(Some(handle)),
            rebuild_threads,
            max_obstacles: settings.max_obstacles,
        })
    }

    /// The current snapshot (lock-free). Use one snapshot for a whole request.
    pub fn snapshot(&self) -> Arc<Snapshot> {
        self.shared.current.load_full()
    }

    /// Threads of the rebuild pool (see [`GuardSettings::rebuild_threads`]).
    pub fn rebuild_threads(&self) -> usize {
        self.rebuild_threads
    }

    /// The instrument file the guard was opened with (its `obstacles` are the file's, not
    /// the current ones: see [`Snapshot::obstacles`]).
    pub fn base_params(&self) -> &InstrumentParams {
        &self.base
    }

    /// Validates and applies an update, all or nothing. Order: request-id replay, expected
    /// etag, probe poses, ops. An applied update is on disk (fsynced) before this returns and
    /// visible to [`Guard::snapshot`] at once; the road map follows in the background.
    pub fn update_obstacles(&self, req: UpdateRequest) -> Result<UpdateOutcome, EngineError> {
        if self.shared.stopped.load(Ordering::SeqCst) {
            return Err(EngineError::Unavailable("the guard is shut down".into()));
        }
        let mut store = self.writer.lock().map_err(|_| {
            EngineError::Unavailable("the obstacle writer failed earlier; restart the guard".into())
        })?;
        let cur = self.snapshot();
        check_ids(&req)?;
        let request_id = req.request_id.as_deref().filter(|s| !s.is_empty());
        let print = fingerprint(&req.ops);
        if let Some(id) = request_id {
            if let Some(rec) = store.find(id) {
                if rec.fingerprint != print {
                    return Err(EngineError::InvalidRequest {
                        field: "request_id".into(),
                        message: format!("'{id}' was already used for a different update"),
                    });
                }
                return Ok(UpdateOutcome {
                    replayed: true,
                    ..rec.outcome.clone()
                });
            }
        }
        if let Some(expected) = &req.expected_etag {
            if *expected != cur.etag {
                return Err(EngineError::EtagMismatch {
                    expected: expected.clone(),
                    actual: cur.etag.clone(),
                });
            }
        }
        check_probes(&req.probe_poses)?;
        let inst = candidate(&self.base, cur.obstacles(), &req.ops)?;
        let count = inst.params.obstacles.len();
        if count > self.max_obstacles && count > cur.obstacles().len() {
            return Err(EngineError::LimitReached {
                field: "ops".into(),
                message: format!(
                    "the update would leave {count} obstacles, more than the {} the guard holds (setting max_obstacles)",
                    self.max_obstacles
                ),
            });
        }
        let version = cur.obstacles_version.checked_add(1).ok_or_else(|| {
            EngineError::LimitReached {
                field: "obstacles_version".into(),
                message: format!(
                    "the version counter is at its maximum ({}); versions never wrap: move the store away to start a new history",
                    cur.obstacles_version
                ),
            }
        })?;
        let next = Snapshot::new(inst, version);
        let newly_blocked = req
            .probe_poses
            .iter()
            .enumerate()
            .filter(|(_, q)| {
                !cur.checker.check_pose(q).collides && next.checker.check_pose(q).collides
            })
            .map(|(k, _)| k)
            .collect();
        let mut outcome = UpdateOutcome {
            applied: !req.validate_only,
            etag_before: cur.etag.clone(),
            etag_after: next.etag.clone(),
            obstacles_version: next.obstacles_version,
            newly_blocked,
            replayed: false,
        };
        if req.validate_only {
            outcome.obstacles_version = cur.obstacles_version;
            return Ok(outcome);
        }

        let record = request_id.map(|id| RequestRecord {
            request_id: id.to_string(),
            fingerprint: print,
            outcome: outcome.clone(),
        });
        let now = SystemTime::now();
        let mut entry = AuditEntry {
            time: rfc3339(now),
            time_unix_s: unix_s(now),
            actor: req.actor.clone(),
            request_id: request_id.map(str::to_string),
            ops: req.ops.iter().map(|o| o.summary()).collect(),
            etag_before: outcome.etag_before.clone(),
            etag_after: outcome.etag_after.clone(),
            obstacles_version: outcome.obstacles_version,
            aborted: false,
        };
        // The audit line first: an update that cannot be audited is refused, unchanged.
        store.append_audit(&entry)?;
        if let Err(e) = store.commit(&stored_of(&next), record) {
            entry.aborted = true;
            if let Err(a) = store.append_audit(&entry) {
                tracing::error!(error = %a, version = entry.obstacles_version, "cannot mark the audit entry aborted");
            }
            return Err(e);
        }
        self.shared.current.rcu(|c| {
            let mut s = next.clone();
            s.map = c.map.clone();
            s
        });
        tracing::info!(
            actor = %req.actor,
            version_before = cur.obstacles_version,
            version = outcome.obstacles_version,
            etag_before = %outcome.etag_before,
            etag = %outcome.etag_after,
            ops = %ops_line(&entry.ops),
            "obstacles updated"
        );
        self.shared.emit(Event::ObstaclesChanged {
            version: outcome.obstacles_version,
            etag: outcome.etag_after.clone(),
            actor: req.actor,
        });
        self.shared.poke();
        drop(store);
        Ok(outcome)
    }

    /// The newest `limit` audit entries (oldest first) and the trail's length.
    pub fn audit(&self, limit: usize) -> Result<(Vec<AuditEntry>, usize), EngineError> {
        let store = self.writer.lock().map_err(|_| {
            EngineError::Unavailable("the obstacle writer failed earlier; restart the guard".into())
        })?;
        store.read_audit(limit)
    }

    /// Versions, map age and the rebuild worker's state.
    pub fn status(&self) -> GuardStatus {
        let snap = self.snapshot();
        let st = lock(&self.shared.status);
        let map = snap.map.as_ref();
        GuardStatus {
            obstacles_version: snap.obstacles_version,
            etag: snap.etag.clone(),
            obstacle_count: snap.obstacles().len(),
            map_version: map.map(|m| m.version),
            map_obstacles_version: map.map(|m| m.obstacles_version),
            map_age_s: map.map(|m| {
                SystemTime::now()
                    .duration_since(m.built_at)
                    .map_or(0.0, |d| d.as_secs_f64())
            }),
            rebuild: st.state.clone(),
            last_build_time_s: st.last_build_time_s,
            last_error: st.last_error.clone(),
            rebuilds_finished: st.finished,
            rebuilds_failed: st.failed,
            rebuilds_superseded: st.superseded,
        }
    }

    /// Events from now on. Usable without a runtime (`blocking_recv`, `try_recv`) and in
    /// async code (`recv().await`); a slow subscriber sees `Lagged` after 1024 events.
    pub fn subscribe(&self) -> broadcast::Receiver<Event> {
        self.shared.events.subscribe()
    }

    /// Blocks until the snapshot's map was built from `obstacles_version` or a newer set.
    /// `None` on timeout, on shutdown, or as soon as the build for that version (or a newer
    /// one) has failed and no new build is asked for (see [`Guard::status`] for the error).
    pub fn wait_for_map(&self, obstacles_version: u64, timeout: Duration) -> Option<Arc<Snapshot>> {
        let deadline = Instant::now() + timeout;
        let mut g = lock(&self.shared.map_lock);
        loop {
            let snap = self.snapshot();
            if snap
                .map
                .as_ref()
                .is_some_and(|m| m.obstacles_version >= obstacles_version)
            {
                return Some(snap);
            }
            {
                let st = lock(&self.shared.status);
                if let RebuildState::Failed {
                    obstacles_version: v,
                    ..
                } = st.state
                {
                    if v >= obstacles_version {
                        return None;
                    }
                }
            }
            let now = Instant::now();
            if now >= deadline || self.shared.stopped.load(Ordering::SeqCst) {
                return None;
            }
            g = self
                .shared
                .map_ready
                .wait_timeout(g, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }

    /// True once a road map exists (health: SERVING).
    pub fn is_ready(&self) -> bool {
        !self.shared.stopped.load(Ordering::SeqCst) && self.snapshot().map.is_some()
    }

    /// Asks for a rebuild (e.g. to retry after a failure); a no-op when the map is current.
    pub fn request_rebuild(&self) {
        self.shared.poke();
    }

    /// Stops the worker (waiting for a build in progress) and refuses further updates.
    /// Idempotent; also done on drop.
    pub fn shutdown(&self) {
        self.shared.stop();
        let handle = lock(&self.worker).take();
        if let Some(h) = handle {
            if h.join().is_err() {
                tracing::error!("the rebuild worker panicked");
            }
        }
    }

    /// Test hook: the next build fails this way.
    #[doc(hidden)]
    pub fn inject_rebuild_failure(&self, kind: InjectedFailure) {
        lock(&self.shared.inject).push_back(kind);
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn stored_of(s: &Snapshot) -> Stored {
    Stored {
        obstacles_version: s.obstacles_version,
        etag: s.etag.clone(),
        obstacles: s.obstacles().to_vec(),
    }
}

/// The ops of an update for its log line: the first ten, then how many more (the audit trail
/// has them all).
fn ops_line(ops: &[String]) -> String {
    const SHOWN: usize = 10;
    let mut line = ops
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join("; ");
    if ops.len() > SHOWN {
        line.push_str(&format!("; … and {} more", ops.len() - SHOWN));
    }
    line
}
