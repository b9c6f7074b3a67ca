//! Admission of `GuardService` calls: bounded work in flight, bounded bytes per call, load
//! shed with RESOURCE_EXHAUSTED. A tower layer ahead of tonic, so that a call waits or is
//! refused *before* its message is read and decoded (that is where hostile memory went).
//!
//! - **heavy** calls (`ValidateMoves`, `EvaluateTargets`, `RenderConfigSpace`,
//!   `UpdateObstacles`, and a `ValidateMove` or `PlanPath` whose inline attempt ran out of its
//!   small allowance) run on the engine's work pool. At most `heavy_slots` run at once; up to
//!   `heavy_queue` more wait (within their gRPC deadline, at most [`MAX_QUEUE_WAIT`]); the
//!   rest are refused at once.
//! - **light** calls (everything else of the service) run inline on the async workers: every
//!   one of them is provably short. At most [`LIGHT_SLOTS`] are in flight; more are refused.
//! - Each call's message is read here up to its method's byte limit ([`byte_limit`]); a
//!   larger one is refused with RESOURCE_EXHAUSTED before it is decoded.
//!
//! Health and reflection pass untouched (health must answer while the guard is busy), and
//! so does the bidirectional `MonitorMotion` stream.

use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use http_body_util::BodyExt;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tonic::Status;

/// Path prefix of the guarded service.
const SERVICE: &str = "/tasguard.v1.GuardService/";
/// Light calls in flight at once (each reads at most [`LIGHT_BYTES`]).
pub const LIGHT_SLOTS: usize = 128;
/// Longest a heavy call waits for a slot when its deadline allows.
pub const MAX_QUEUE_WAIT: Duration = Duration::from_secs(10);
/// Byte limits per call (the protobuf message plus its 5-byte gRPC frame header).
pub const HEAVY_BYTES: usize = 4 * 1024 * 1024;
pub const UPDATE_BYTES: usize = 1024 * 1024;
pub const LIGHT_BYTES: usize = 64 * 1024;

/// Which gate a method goes through.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Class {
    Heavy,
    Light,
}

/// The unary-request method of the service a path names. Streaming requests
/// (`MonitorMotion`, bidirectional) pass untouched: their bodies never end, and each of their
/// messages is small and answered at once.
fn method(path: &str) -> Option<&str> {
    path.strip_prefix(SERVICE).filter(|m| *m != "MonitorMotion")
}

/// The gate of a method of the service.
pub fn class(method: &str) -> Class {
    match method {
        "ValidateMoves" | "EvaluateTargets" | "RenderConfigSpace" | "UpdateObstacles" => {
            Class::Heavy
        }
        _ => Class::Light,
    }
}

/// The largest request message a method accepts, bytes.
pub fn byte_limit(method: &str) -> usize {
    match method {
        "ValidateMoves" | "EvaluateTargets" => HEAVY_BYTES,
        "UpdateObstacles" => UPDATE_BYTES,
        _ => LIGHT_BYTES,
    }
}

/// The shared gates (also used by handlers that move work to the pool themselves).
#[derive(Debug)]
pub struct Gates {
    heavy: Arc<Semaphore>,
    heavy_queue: usize,
    waiting: AtomicUsize,
    light: Arc<Semaphore>,
    /// Plans tried inline on the async workers at once (one per worker thread).
    inline_plans: Arc<Semaphore>,
}

/// A held slot; released on drop.
#[derive(Debug)]
pub struct Slot(#[allow(dead_code)] OwnedSemaphorePermit);

impl Gates {
    pub fn new(heavy_slots: usize, heavy_queue: usize) -> Arc<Gates> {
        Arc::new(Gates {
            heavy: Arc::new(Semaphore::new(heavy_slots.max(1))),
            heavy_queue,
            waiting: AtomicUsize::new(0),
            light: Arc::new(Semaphore::new(LIGHT_SLOTS)),
            inline_plans: Arc::new(Semaphore::new(
                std::thread::available_parallelism().map_or(1, |n| n.get()),
            )),
        })
    }

    /// A slot to try a plan inline on an async worker, if one is free (else plan on the
    /// pool): at most one such plan per worker thread, so bounded inline work never queues.
    pub fn inline_plan(&self) -> Option<Slot> {
        self.inline_plans.clone().try_acquire_owned().ok().map(Slot)
    }

    /// A heavy slot, waiting in the bounded queue until `deadline` (at most
    /// [`MAX_QUEUE_WAIT`]); RESOURCE_EXHAUSTED when the queue is full or the wait ends.
    pub async fn heavy(&self, deadline: Option<Instant>) -> Result<Slot, Status> {
        if let Ok(p) = self.heavy.clone().try_acquire_owned() {
            return Ok(Slot(p));
        }
        if self.waiting.fetch_add(1, Ordering::SeqCst) >= self.heavy_queue {
            self.waiting.fetch_sub(1, Ordering::SeqCst);
            return Err(super::status::shed(
                "the guard is busy with heavy calls (queue full); retry with backoff",
            ));
        }
        let until = Instant::now() + MAX_QUEUE_WAIT;
        let until = deadline.map_or(until, |d| d.min(until));
        let got = tokio::time::timeout_at(until.into(), self.heavy.clone().acquire_owned()).await;
        self.waiting.fetch_sub(1, Ordering::SeqCst);
        match got {
            Ok(Ok(p)) => Ok(Slot(p)),
            _ => Err(super::status::shed(
                "the guard is busy with heavy calls (no slot within the deadline); retry with backoff",
            )),
        }
    }

    fn light(&self) -> Result<Slot, Status> {
        self.light
            .clone()
            .try_acquire_owned()
            .map(Slot)
            .map_err(|_| super::status::shed("too many calls in flight; retry with backoff"))
    }
}

/// The `grpc-timeout` of a request as the deadline for its work (`None` when absent or
/// malformed): 90% of the timeout, so that an answer (an undecided verdict, a shed call)
/// still reaches the client in time.
pub fn deadline_of(headers: &http::HeaderMap) -> Option<Instant> {
    let v = headers.get("grpc-timeout")?.to_str().ok()?;
    let (num, unit) = v.split_at(v.len().checked_sub(1)?);
    let n: u64 = num.parse().ok()?;
    let d = match unit {
        "H" => Duration::from_secs(n.saturating_mul(3600)),
        "M" => Duration::from_secs(n.saturating_mul(60)),
        "S" => Duration::from_secs(n),
        "m" => Duration::from_millis(n),
        "u" => Duration::from_micros(n),
        "n" => Duration::from_nanos(n),
        _ => return None,
    };
    Instant::now().checked_add(d.saturating_sub(d / 10))
}

/// The tower layer.
#[derive(Clone)]
pub struct AdmissionLayer(pub Arc<Gates>);

impl<S> tower::Layer<S> for AdmissionLayer {
    type Service = Admission<S>;
    fn layer(&self, inner: S) -> Self::Service {
        Admission {
            inner,
            gates: self.0.clone(),
        }
    }
}

#[derive(Clone)]
pub struct Admission<S> {
    inner: S,
    gates: Arc<Gates>,
}

type Req = http::Request<tonic::body::Body>;

impl<S, RB> tower::Service<Req> for Admission<S>
where
    S: tower::Service<Req, Response = http::Response<RB>> + Clone + Send + 'static,
    S::Future: Send + 'static,
    S::Error: Send + 'static,
    RB: Default + Send + 'static,
{
    type Response = S::Response;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<S::Response, S::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), S::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, req: Req) -> Self::Future {
        let Some(m) = method(req.uri().path()).map(str::to_string) else {
            return Box::pin(self.inner.call(req));
        };
        // The clone is ready only after poll_ready: swap it in (tower's documented idiom).
        let clone = self.inner.clone();
        let mut inner = std::mem::replace(&mut self.inner, clone);
        let gates = self.gates.clone();
        Box::pin(async move {
            let slot = match class(&m) {
                Class::Heavy => gates.heavy(deadline_of(req.headers())).await,
                Class::Light => gates.light(),
            };
            let _slot = match slot {
                Ok(s) => s,
                Err(st) => return Ok(st.into_http()),
            };
            let (parts, body) = req.into_parts();
            let limit = byte_limit(&m);
            let bytes = match http_body_util::Limited::new(body, limit + 5)
                .collect()
                .await
            {
                Ok(c) => c.to_bytes(),
                Err(e) => {
                    let st = if e.is::<http_body_util::LengthLimitError>() {
                        super::status::too_large(&m, limit)
                    } else {
                        super::status::invalid_stream(&e.to_string())
                    };
                    return Ok(st.into_http());
                }
            };
            let req = http::Request::from_parts(
                parts,
                tonic::body::Body::new(http_body_util::Full::new(bytes)),
            );
            inner.call(req).await
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grpc_timeouts_parse() {
        let mut h = http::HeaderMap::new();
        assert!(deadline_of(&h).is_none());
        h.insert("grpc-timeout", "250m".parse().unwrap());
        let d = deadline_of(&h).unwrap();
        let left = d - Instant::now();
        assert!(left <= Duration::from_millis(225) && left > Duration::from_millis(100));
        h.insert("grpc-timeout", "x".parse().unwrap());
        assert!(deadline_of(&h).is_none());
    }

    #[tokio::test]
    async fn heavy_slots_queue_then_shed() {
        let g = Gates::new(1, 1);
        let a = g.heavy(None).await.unwrap();
        // One may wait; it gets the slot when `a` is released.
        let g2 = g.clone();
        let waiter = tokio::spawn(async move { g2.heavy(None).await.map(|_| ()) });
        while g.waiting.load(Ordering::SeqCst) == 0 {
            tokio::task::yield_now().await;
        }
        // The queue is full: shed at once.
        let e = g.heavy(None).await.unwrap_err();
        assert_eq!(e.code(), tonic::Code::ResourceExhausted);
        drop(a);
        waiter.await.unwrap().unwrap();
        // A deadline that has passed sheds instead of waiting.
        let _b = g.heavy(None).await.unwrap();
        let e = g.heavy(Some(Instant::now())).await.unwrap_err();
        assert_eq!(e.code(), tonic::Code::ResourceExhausted);
    }
}
