//! The gRPC daemon: one per instrument. `run` takes a bound listener (tests use port 0) and a
//! shutdown future; in-flight calls finish before it returns.

pub mod metrics;

use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use serde::Deserialize;
use tokio::net::TcpListener;

use crate::api::pb::guard_service_server::GuardServiceServer;
use crate::api::{auth::Auth, Service, FILE_DESCRIPTOR_SET};
use crate::engine::Guard;
use metrics::{Metrics, MetricsLayer};

/// Largest request accepted, bytes.
pub const MAX_REQUEST_BYTES: usize = 4 * 1024 * 1024;
/// Concurrent requests per connection.
pub const CONCURRENCY_PER_CONNECTION: usize = 256;

/// The daemon's settings after layering (defaults < file < environment < flags).
#[derive(Clone, Debug, PartialEq)]
pub struct ServeSettings {
    pub listen: SocketAddr,
    /// Instrument file; `None` = the embedded default.
    pub instrument: Option<PathBuf>,
    pub data_dir: PathBuf,
    pub token_file: Option<PathBuf>,
    /// `text` or `json`.
    pub log_format: String,
    /// Road-map grid (x, y) in degrees; `None` = the instrument file's `[cspace]`.
    pub resolution_deg: Option<(f64, f64)>,
    /// Threads of the rebuild pool (0 = half the cores).
    pub rebuild_threads: usize,
    /// TLS certificate chain and private key (PEM files); both or neither.
    pub tls_cert: Option<PathBuf>,
    pub tls_key: Option<PathBuf>,
    /// Prometheus text endpoint (`GET /metrics`); `None` = off.
    pub metrics_listen: Option<SocketAddr>,
}

impl Default for ServeSettings {
    fn default() -> Self {
        ServeSettings {
            listen: "127.0.0.1:50051".parse().expect("address"),
            instrument: None,
            data_dir: PathBuf::from("tasguard-data"),
            token_file: None,
            log_format: "text".into(),
            resolution_deg: None,
            rebuild_threads: 0,
            tls_cert: None,
            tls_key: None,
            metrics_listen: None,
        }
    }
}

/// `config/tasguard.toml`: every key optional.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServeFile {
    pub listen: Option<String>,
    pub instrument: Option<PathBuf>,
    pub data_dir: Option<PathBuf>,
    pub token_file: Option<PathBuf>,
    pub log_format: Option<String>,
    pub resolution_deg: Option<f64>,
    pub resolution_y_deg: Option<f64>,
    pub rebuild_threads: Option<usize>,
    pub tls_cert: Option<PathBuf>,
    pub tls_key: Option<PathBuf>,
    pub metrics_listen: Option<String>,
}

/// Command-line overrides.
#[derive(Debug, Default, Clone)]
pub struct ServeFlags {
    pub listen: Option<String>,
    pub instrument: Option<PathBuf>,
    pub data_dir: Option<PathBuf>,
    pub token_file: Option<PathBuf>,
    pub tls_cert: Option<PathBuf>,
    pub tls_key: Option<PathBuf>,
    pub metrics_listen: Option<String>,
}

fn addr(s: &str, what: &str) -> Result<SocketAddr, String> {
    s.parse()
        .map_err(|e| format!("{what}: '{s}' is not an address like 127.0.0.1:50051 ({e})"))
}

/// Layers defaults < file < environment (`TASGUARD_*`) < flags.
pub fn layer(
    file: Option<(&str, ServeFile)>,
    env: &dyn Fn(&str) -> Option<String>,
    flags: &ServeFlags,
) -> Result<ServeSettings, String> {
    let mut s = ServeSettings::default();
    if let Some((name, f)) = file {
        if let Some(l) = f.listen {
            s.listen = addr(&l, &format!("{name}: key 'listen'"))?;
        }
        s.instrument = f.instrument.or(s.instrument);
        s.data_dir = f.data_dir.unwrap_or(s.data_dir);
        s.token_file = f.token_file.or(s.token_file);
        s.log_format = f.log_format.unwrap_or(s.log_format);
        if let Some(r) = f.resolution_deg {
            s.resolution_deg = Some((r, f.resolution_y_deg.unwrap_or(r)));
        }
        s.rebuild_threads = f.rebuild_threads.unwrap_or(s.rebuild_threads);
        s.tls_cert = f.tls_cert.or(s.tls_cert);
        s.tls_key = f.tls_key.or(s.tls_key);
        if let Some(l) = f.metrics_listen {
            s.metrics_listen = Some(addr(&l, &format!("{name}: key 'metrics_listen'"))?);
        }
    }
    if let Some(l) = env("TASGUARD_LISTEN") {
        s.listen = addr(&l, "TASGUARD_LISTEN")?;
    }
    if let Some(v) = env("TASGUARD_INSTRUMENT") {
        s.instrument = Some(v.into());
    }
    if let Some(v) = env("TASGUARD_DATA_DIR") {
        s.data_dir = v.into();
    }
    if let Some(v) = env("TASGUARD_TOKEN_FILE") {
        s.token_file = Some(v.into());
    }
    if let Some(v) = env("TASGUARD_LOG_FORMAT") {
        s.log_format = v;
    }
    if let Some(v) = env("TASGUARD_TLS_CERT") {
        s.tls_cert = Some(v.into());
    }
    if let Some(v) = env("TASGUARD_TLS_KEY") {
        s.tls_key = Some(v.into());
    }
    if let Some(l) = env("TASGUARD_METRICS_LISTEN") {
        s.metrics_listen = Some(addr(&l, "TASGUARD_METRICS_LISTEN")?);
    }
    if let Some(l) = &flags.listen {
        s.listen = addr(l, "--listen")?;
    }
    if let Some(l) = &flags.metrics_listen {
        s.metrics_listen = Some(addr(l, "--metrics-listen")?);
    }
    s.instrument = flags.instrument.clone().or(s.instrument);
    s.data_dir = flags.data_dir.clone().unwrap_or(s.data_dir);
    s.token_file = flags.token_file.clone().or(s.token_file);
    s.tls_cert = flags.tls_cert.clone().or(s.tls_cert);
    s.tls_key = flags.tls_key.clone().or(s.tls_key);
    if s.tls_cert.is_some() != s.tls_key.is_some() {
        return Err("TLS needs both a certificate (tls_cert) and a key (tls_key)".into());
    }
    if !matches!(s.log_format.as_str(), "text" | "json") {
        return Err(format!(
            "log_format must be 'text' or 'json', got '{}'",
            s.log_format
        ));
    }
    Ok(s)
}

/// The token from `token_file`, else `TASGUARD_TOKEN`. Never logged.
pub fn token(
    s: &ServeSettings,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Option<String>, String> {
    if let Some(f) = &s.token_file {
        let t =
            std::fs::read_to_string(f).map_err(|e| format!("token file {}: {e}", f.display()))?;
        return Ok(Some(t.trim().to_string()).filter(|t| !t.is_empty()));
    }
    Ok(env("TASGUARD_TOKEN")
        .map(|t| t.trim().to_string())
        .filter(|t| !t.is_empty()))
}

/// Refuses to serve mutations without a token on a non-loopback address.
pub fn check_exposure(listen: &SocketAddr, auth: &Auth) -> Result<(), String> {
    if !listen.ip().is_loopback() && !auth.has_token() {
        return Err(format!(
            "refusing to listen on {listen} without a token: set --token-file or TASGUARD_TOKEN (without a token only loopback is allowed)"
        ));
    }
    Ok(())
}

/// Reads a TLS identity (PEM certificate chain and key).
pub fn tls_identity(
    cert: &std::path::Path,
    key: &std::path::Path,
) -> Result<tonic::transport::Identity, String> {
    let c = std::fs::read(cert).map_err(|e| format!("tls_cert {}: {e}", cert.display()))?;
    let k = std::fs::read(key).map_err(|e| format!("tls_key {}: {e}", key.display()))?;
    Ok(tonic::transport::Identity::from_pem(c, k))
}

/// What `run_with` serves besides the gRPC service.
#[derive(Default)]
pub struct RunOptions {
    /// TLS identity: with it, connections are TLS (rustls).
    pub tls: Option<tonic::transport::Identity>,
    /// A bound listener for the Prometheus text endpoint (`GET /metrics`); `None` = off.
    pub metrics_listener: Option<TcpListener>,
}

/// Serves until `shutdown` completes; health is SERVING once the first road map is ready.
/// With `tls`, connections are TLS (rustls).
pub async fn run(
    listener: TcpListener,
    guard: Arc<Guard>,
    auth: Auth,
    tls: Option<tonic::transport::Identity>,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), String> {
    let opts = RunOptions {
        tls,
        ..RunOptions::default()
    };
    run_with(listener, guard, auth, opts, shutdown).await
}

/// Tells systemd (when `NOTIFY_SOCKET` is set; otherwise nothing happens).
fn notify(states: &[sd_notify::NotifyState]) {
    if let Err(e) = sd_notify::notify(states) {
        tracing::warn!(error = %e, "systemd notification failed");
    }
}

/// Keeps the systemd watchdog fed at half its period while the engine answers: each ping
/// first loads a snapshot on the blocking pool, so a stalled runtime or worker pool stops
/// the pings and systemd restarts the daemon.
async fn watchdog(guard: Arc<Guard>, period: Duration) {
    let mut tick = tokio::time::interval(period / 2);
    loop {
        tick.tick().await;
        let g = guard.clone();
        let alive = tokio::task::spawn_blocking(move || g.snapshot().obstacles_version)
            .await
            .is_ok();
        if alive {
            notify(&[sd_notify::NotifyState::Watchdog]);
        }
    }
}

/// As [`run`], with the metrics endpoint and other options. Sends systemd `READY=1` once the
/// first road map serves, `STATUS=` on changes, `WATCHDOG=1` when asked, `STOPPING=1` at the
/// end.
pub async fn run_with(
    listener: TcpListener,
    guard: Arc<Guard>,
    auth: Auth,
    opts: RunOptions,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), String> {
    let metrics = Arc::new(Metrics::new());
    let (reporter, health) = tonic_health::server::health_reporter();
    reporter
        .set_not_serving::<GuardServiceServer<Service>>()
        .await;
    notify(&[sd_notify::NotifyState::Status(
        "building the first road map",
    )]);
    let watch_guard = guard.clone();
    let watch_metrics = metrics.clone();
    let health_task = tokio::spawn(async move {
        let mut rx = watch_guard.subscribe();
        let mut serving = false;
        let mut announced = false;
        loop {
            let ready = watch_guard.is_ready();
            if ready != serving {
                serving = ready;
                if ready {
                    reporter.set_serving::<GuardServiceServer<Service>>().await;
                    tracing::info!("serving: road map ready");
                    if !announced {
                        announced = true;
                        notify(&[
                            sd_notify::NotifyState::Ready,
                            sd_notify::NotifyState::Status("serving"),
                        ]);
                    }
                } else {
                    reporter
                        .set_not_serving::<GuardServiceServer<Service>>()
                        .await;
                    notify(&[sd_notify::NotifyState::Status("not serving")]);
                }
            }
            // Wake on any engine event, or re-check every second.
            if let Ok(Ok(e)) = tokio::time::timeout(Duration::from_secs(1), rx.recv()).await {
                watch_metrics.event(&e);
            }
        }
    });
    let watchdog_task = sd_notify::watchdog_enabled().map(|period| {
        tracing::info!(period_s = period.as_secs_f64(), "systemd watchdog enabled");
        tokio::spawn(watchdog(guard.clone(), period))
    });
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let metrics_task = opts.metrics_listener.map(|l| {
        let (m, g, mut rx) = (metrics.clone(), guard.clone(), stop_rx.clone());
        tokio::spawn(async move {
            let stop = async move {
                let _ = rx.wait_for(|stop| *stop).await;
            };
            if let Err(e) = metrics::serve(l, m, g, stop).await {
                tracing::error!(error = %e, "metrics endpoint failed");
            }
        })
    });
    let shutdown = async move {
        shutdown.await;
        notify(&[sd_notify::NotifyState::Stopping]);
        let _ = stop_tx.send(true);
    };
    let reflection_v1 = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()
        .map_err(|e| e.to_string())?;
    let reflection_v1alpha = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1alpha()
        .map_err(|e| e.to_string())?;
    let svc = GuardServiceServer::new(Service {
        guard,
        auth,
        metrics: metrics.clone(),
    })
    .max_decoding_message_size(MAX_REQUEST_BYTES);
    // One line per RPC: method (span), gRPC status class and latency.
    let trace = tower_http::trace::TraceLayer::new_for_grpc()
        .make_span_with(
            |req: &http::Request<_>| tracing::info_span!("rpc", method = %req.uri().path()),
        )
        .on_request(())
        .on_response(
            tower_http::trace::DefaultOnResponse::new()
                .level(tracing::Level::INFO)
                .latency_unit(tower_http::LatencyUnit::Micros),
        )
        .on_failure(
            tower_http::trace::DefaultOnFailure::new()
                .level(tracing::Level::WARN)
                .latency_unit(tower_http::LatencyUnit::Micros),
        );
    let layers = tower::ServiceBuilder::new()
        .layer(trace)
        .layer(MetricsLayer(metrics))
        .into_inner();
    let mut builder = tonic::transport::Server::builder();
    if let Some(id) = opts.tls {
        builder = builder
            .tls_config(tonic::transport::ServerTlsConfig::new().identity(id))
            .map_err(|e| format!("TLS: {e}"))?;
    }
    let result = builder
        .concurrency_limit_per_connection(CONCURRENCY_PER_CONNECTION)
        .layer(layers)
        .add_service(health)
        .add_service(reflection_v1)
        .add_service(reflection_v1alpha)
        .add_service(svc)
        .serve_with_incoming_shutdown(
            // TCP_NODELAY: without it small responses wait for delayed ACKs (~40 ms).
            tonic::transport::server::TcpIncoming::from(listener).with_nodelay(Some(true)),
            shutdown,
        )
        .await
        .map_err(|e| e.to_string());
    health_task.abort();
    if let Some(t) = watchdog_task {
        t.abort();
    }
    if let Some(t) = metrics_task {
        let _ = t.await;
    }
    result
}
