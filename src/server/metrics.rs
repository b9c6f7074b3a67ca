//! Prometheus metrics (prometheus-client): requests by method and status, latency histograms,
//! verdicts and plan outcomes, and the engine's rebuild and road-map state. Recording is a few
//! atomic operations; the text endpoint (`--metrics-listen`) is off by default.
//!
//! Engine figures (rebuild counts, road-map version and age, obstacle count) are read from
//! [`Guard::status`] when scraped, so they cannot drift from what `GetStatus` reports.

use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::metrics::info::Info;
use prometheus_client::registry::Registry;

use crate::api::vocab::Word;
use crate::api::{pb, Recorder};
use crate::engine::{Event, Guard, RebuildState};
use crate::server::log_summary::LogSummary;

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RequestLabels {
    method: &'static str,
    code: &'static str,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct MethodLabels {
    method: &'static str,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct OutcomeLabels {
    outcome: &'static str,
}

/// Every metric the daemon exports.
pub struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    latency: Family<MethodLabels, Histogram>,
    verdicts: Family<OutcomeLabels, Counter>,
    plans: Family<OutcomeLabels, Counter>,
    rebuild_duration: Histogram,
    rebuilds: Counter,
    rebuild_failures: Counter,
    rebuilds_superseded: Counter,
    rebuilding: Gauge,
    roadmap_version: Gauge,
    roadmap_age: Gauge<f64, std::sync::atomic::AtomicU64>,
    roadmap_stale: Gauge,
    obstacles: Gauge,
    obstacles_version: Gauge,
    /// Serialises scrapes (the engine counters are brought up to date under it).
    scrape: Mutex<()>,
    /// Failed and shed calls for the log's summary line ([`LogSummary`]).
    pub summary: LogSummary,
}

/// gRPC methods we label by name; anything else is `other`, so a client cannot grow the label
/// set without bound.
const KNOWN_SERVICES: [&str; 4] = [
    "/tasguard.v1.GuardService/",
    "/grpc.health.v1.Health/",
    "/grpc.reflection.v1.ServerReflection/",
    "/grpc.reflection.v1alpha.ServerReflection/",
];
const KNOWN_METHODS: [&str; 19] = [
    "ValidateMove",
    "ValidateMoves",
    "PlanPath",
    "EvaluateTargets",
    "ComputeAngles",
    "GetObstacles",
    "UpdateObstacles",
    "GetStatus",
    "WatchEvents",
    "RenderConfigSpace",
    "MonitorMotion",
    "GetScene",
    "GetMap",
    "GetAuditLog",
    "GetAxisRanges",
    "Check",
    "Watch",
    "List",
    "ServerReflectionInfo",
];

/// The label for a request path: `ValidateMove`, `Check`, … or `other`.
pub fn method_label(path: &str) -> &'static str {
    for s in KNOWN_SERVICES {
        if let Some(m) = path.strip_prefix(s) {
            if let Some(k) = KNOWN_METHODS.iter().find(|k| **k == m) {
                return k;
            }
        }
    }
    "other"
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

impl Metrics {
    pub fn new() -> Metrics {
        let mut r = Registry::default();
        let requests = Family::<RequestLabels, Counter>::default();
        r.register(
            "tasguard_requests",
            "gRPC requests by method and status code",
            requests.clone(),
        );
        // 10 µs .. ~10 s.
        let latency = Family::<MethodLabels, Histogram>::new_with_constructor(|| {
            Histogram::new(exponential_buckets(1e-5, 2.0, 21))
        });
        r.register(
            "tasguard_request_duration_seconds",
            "gRPC request latency (until the response headers), seconds",
            latency.clone(),
        );
        let verdicts = Family::<OutcomeLabels, Counter>::default();
        r.register(
            "tasguard_verdicts",
            format!(
                "ValidateMove(s) verdicts by outcome ({})",
                words::<pb::Outcome>()
            ),
            verdicts.clone(),
        );
        let plans = Family::<OutcomeLabels, Counter>::default();
        r.register(
            "tasguard_plans",
            format!(
                "PlanPath answers by outcome ({})",
                words::<pb::PlanOutcome>()
            ),
            plans.clone(),
        );
        let rebuild_duration = Histogram::new(exponential_buckets(1e-3, 2.0, 16));
        r.register(
            "tasguard_rebuild_duration_seconds",
            "road-map build time (grid, contours, Voronoi, graph), seconds",
            rebuild_duration.clone(),
        );
        let rebuilds = Counter::default();
        r.register(
            "tasguard_rebuilds",
            "road maps built and swapped in",
            rebuilds.clone(),
        );
        let rebuild_failures = Counter::default();
        r.register(
            "tasguard_rebuild_failures",
            "road-map builds that failed (the last good map keeps serving)",
            rebuild_failures.clone(),
        );
        let rebuilds_superseded = Counter::default();
        r.register(
            "tasguard_rebuilds_superseded",
            "builds discarded because the obstacles changed while they ran",
            rebuilds_superseded.clone(),
        );
        let rebuilding = Gauge::default();
        r.register(
            "tasguard_rebuilding",
            "1 while a road-map build runs",
            rebuilding.clone(),
        );
        let roadmap_version = Gauge::default();
        r.register(
            "tasguard_roadmap_version",
            "version of the road map serving (0 = none yet)",
            roadmap_version.clone(),
        );
        let roadmap_age = Gauge::<f64, std::sync::atomic::AtomicU64>::default();
        r.register(
            "tasguard_roadmap_age_seconds",
            "age of the road map serving, seconds",
            roadmap_age.clone(),
        );
        let roadmap_stale = Gauge::default();
        r.register(
            "tasguard_roadmap_stale",
            "1 when the road map was built from older obstacles than those serving",
            roadmap_stale.clone(),
        );
        let obstacles = Gauge::default();
        r.register(
            "tasguard_obstacles",
            "obstacles in the accepted list",
            obstacles.clone(),
        );
        let obstacles_version = Gauge::default();
        r.register(
            "tasguard_obstacles_version",
            "version of the accepted obstacle list",
            obstacles_version.clone(),
        );
        r.register(
            "tasguard_build",
            "tasguard build information",
            Info::new(vec![("version", env!("CARGO_PKG_VERSION"))]),
        );
        Metrics {
            registry: r,
            requests,
            latency,
            verdicts,
            plans,
            rebuild_duration,
            rebuilds,
            rebuild_failures,
            rebuilds_superseded,
            rebuilding,
            roadmap_version,
            roadmap_age,
            roadmap_stale,
            obstacles,
            obstacles_version,
            scrape: Mutex::new(()),
            summary: LogSummary::default(),
        }
    }

    /// One finished request.
    pub fn request(&self, method: &'static str, code: &'static str, latency: Duration) {
        self.requests
            .get_or_create(&RequestLabels { method, code })
            .inc();
        self.latency
            .get_or_create(&MethodLabels { method })
            .observe(latency.as_secs_f64());
    }

    /// A rebuild event from the engine (build durations are only known from events).
    pub fn event(&self, e: &Event) {
        if let Event::RebuildFinished { build_time_s, .. } = e {
            self.rebuild_duration.observe(*build_time_s);
        }
    }

    /// The Prometheus text exposition, with the engine's figures read now.
    pub fn render(&self, guard: &Guard) -> String {
        let _one = self.scrape.lock().unwrap_or_else(|p| p.into_inner());
        let st = guard.status();
        let catch_up = |c: &Counter, total: u64| c.inc_by(total.saturating_sub(c.get()));
        catch_up(&self.rebuilds, st.rebuilds_finished);
        catch_up(&self.rebuild_failures, st.rebuilds_failed);
        catch_up(&self.rebuilds_superseded, st.rebuilds_superseded);
        self.rebuilding
            .set(matches!(st.rebuild, RebuildState::Building { .. }) as i64);
        self.roadmap_version.set(st.map_version.unwrap_or(0) as i64);
        self.roadmap_age.set(st.map_age_s.unwrap_or(0.0));
        self.roadmap_stale
            .set((st.map_obstacles_version != Some(st.obstacles_version)) as i64);
        self.obstacles.set(st.obstacle_count as i64);
        self.obstacles_version.set(st.obstacles_version as i64);
        let mut out = String::new();
        prometheus_client::encoding::text::encode(&mut out, &self.registry)
            .expect("writing to a String cannot fail");
        out
    }
}

/// The words of an enum, for a help text (`safe, contact, ...`).
fn words<E: Word>() -> String {
    E::words().named().collect::<Vec<_>>().join(", ")
}

impl Recorder for Metrics {
    /// One verdict, labelled with the proto's word (`api::vocab`).
    fn verdict(&self, outcome: pb::Outcome) {
        let outcome = outcome.word();
        self.verdicts
            .get_or_create(&OutcomeLabels { outcome })
            .inc();
    }

    /// One plan answer, labelled with the proto's word.
    fn plan(&self, outcome: pb::PlanOutcome) {
        let outcome = outcome.word();
        self.plans.get_or_create(&OutcomeLabels { outcome }).inc();
    }
}

/// Serves `GET /metrics` (Prometheus text format) until `shutdown`.
pub async fn serve(
    listener: tokio::net::TcpListener,
    metrics: Arc<Metrics>,
    guard: Arc<Guard>,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    use axum::routing::get;
    let app = axum::Router::new().route(
        "/metrics",
        get(move || {
            let (m, g) = (metrics.clone(), guard.clone());
            async move {
                (
                    [(
                        http::header::CONTENT_TYPE,
                        "application/openmetrics-text; version=1.0.0; charset=utf-8",
                    )],
                    m.render(&g),
                )
            }
        }),
    );
    axum::serve(listener, app)
        .with_graceful_shutdown(shutdown)
        .await
}

/// A tower layer that counts every gRPC request by method and `grpc-status`, with its latency
/// until the response headers. Unary errors are trailers-only responses, so their code is in
/// the headers; a response without one is `OK` (streams count when they start).
#[derive(Clone)]
pub struct MetricsLayer(pub Arc<Metrics>);

impl<S> tower::Layer<S> for MetricsLayer {
    type Service = MetricsService<S>;
    fn layer(&self, inner: S) -> Self::Service {
        MetricsService {
            inner,
            metrics: self.0.clone(),
        }
    }
}

#[derive(Clone)]
pub struct MetricsService<S> {
    inner: S,
    metrics: Arc<Metrics>,
}

/// The gRPC status name of a code (`INVALID_ARGUMENT`, …).
pub fn code_name(code: tonic::Code) -> &'static str {
    use tonic::Code;
    match code {
        Code::Ok => "OK",
        Code::Cancelled => "CANCELLED",
        Code::Unknown => "UNKNOWN",
        Code::InvalidArgument => "INVALID_ARGUMENT",
        Code::DeadlineExceeded => "DEADLINE_EXCEEDED",
        Code::NotFound => "NOT_FOUND",
        Code::AlreadyExists => "ALREADY_EXISTS",
        Code::PermissionDenied => "PERMISSION_DENIED",
        Code::ResourceExhausted => "RESOURCE_EXHAUSTED",
        Code::FailedPrecondition => "FAILED_PRECONDITION",
        Code::Aborted => "ABORTED",
        Code::OutOfRange => "OUT_OF_RANGE",
        Code::Unimplemented => "UNIMPLEMENTED",
        Code::Internal => "INTERNAL",
        Code::Unavailable => "UNAVAILABLE",
        Code::DataLoss => "DATA_LOSS",
        Code::Unauthenticated => "UNAUTHENTICATED",
    }
}

impl<S, B, RB> tower::Service<http::Request<B>> for MetricsService<S>
where
    S: tower::Service<http::Request<B>, Response = http::Response<RB>>,
    S::Future: Send + 'static,
{
    type Response = S::Response;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<S::Response, S::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), S::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, req: http::Request<B>) -> Self::Future {
        let method = method_label(req.uri().path());
        let start = Instant::now();
        let fut = self.inner.call(req);
        let metrics = self.metrics.clone();
        Box::pin(async move {
            let res = fut.await;
            let code = match &res {
                Ok(r) => r
                    .headers()
                    .get("grpc-status")
                    .and_then(|v| v.to_str().ok()?.parse::<i32>().ok())
                    .map_or(tonic::Code::Ok, tonic::Code::from),
                Err(_) => tonic::Code::Unavailable,
            };
            metrics.request(method, code_name(code), start.elapsed());
            metrics.summary.record(code);
            res
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_bounded() {
        assert_eq!(
            method_label("/tasguard.v1.GuardService/ValidateMove"),
            "ValidateMove"
        );
        assert_eq!(method_label("/grpc.health.v1.Health/Check"), "Check");
        assert_eq!(method_label("/tasguard.v1.GuardService/Nope"), "other");
        assert_eq!(method_label("/x/ValidateMove"), "other");
        assert_eq!(code_name(tonic::Code::from(3)), "INVALID_ARGUMENT");
        assert_eq!(code_name(tonic::Code::Ok), "OK");
        assert_eq!(code_name(tonic::Code::from(99)), "UNKNOWN");
    }
}
