//! The gRPC daemon: one per instrument. [`run`] takes a bound listener (tests use port 0),
//! the layered [`settings`] and a shutdown future; in-flight calls finish before it returns.
//! [`serve`] / [`serve_with`] serve a guard the caller opened.

pub mod conns;
pub mod console;
pub mod door;
pub mod incoming;
pub mod log_summary;
pub mod metrics;
pub mod settings;

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use tokio::net::TcpListener;

use crate::api::pb::guard_service_server::GuardServiceServer;
use crate::api::{auth::Auth, Service, FILE_DESCRIPTOR_SET};
use crate::engine::Guard;
use metrics::{Metrics, MetricsLayer};
use settings::{ServeError, ServeSettings};

/// Largest request accepted, bytes (per method: [`crate::api::admission::byte_limit`]).
pub const MAX_REQUEST_BYTES: usize = crate::api::admission::HEAVY_BYTES;
/// Heavy calls that wait for a slot (beyond those running) before more are shed.
pub const HEAVY_QUEUE: usize = 32;
/// Concurrent requests (HTTP/2 streams) per connection.
pub const CONCURRENCY_PER_CONNECTION: usize = 256;
/// HTTP/2 flow control: bytes a stream may send before its request is read. A call waiting
/// for a heavy slot is not read; were the connection's window smaller than all its streams'
/// windows, waiting calls would fill it and stall the running call on the same connection
/// (head-of-line) until they timed out. So each stream gets a small window and the
/// connection room for all of them: unread requests hold at most 64 KiB each.
pub const STREAM_WINDOW: u32 = 64 * 1024;
pub const CONNECTION_WINDOW: u32 = STREAM_WINDOW * CONCURRENCY_PER_CONNECTION as u32;
/// After the shutdown signal, how long open connections may take to finish their calls
/// (running heavy work is cancelled at once and answers within milliseconds); the rest are
/// dropped, so the daemon exits within this plus the engine's stop.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(3);

/// The daemon: reads the token and the instrument file, refuses a non-loopback listener
/// without a token, opens the guard on the data directory, binds the metrics endpoint if
/// asked, and serves on `listener` until `shutdown` completes (then stops the guard).
pub async fn run(
    listener: TcpListener,
    settings: ServeSettings,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), ServeError> {
    let env = |k: &str| std::env::var(k).ok();
    let local = listener
        .local_addr()
        .map_err(|e| ServeError::setting("listen", e.to_string()))?;
    let field = match settings.token_file {
        Some(_) => "token_file",
        None => "TASGUARD_TOKEN",
    };
    let auth =
        Auth::new(settings::token(&settings, &env).map_err(|e| ServeError::setting(field, e))?);
    settings::check_exposure(&local, &auth).map_err(|e| ServeError::setting("listen", e))?;
    let params = settings::instrument_params(&settings)?;
    let gs = settings::guard_settings(&settings, &params);
    let tls = match (&settings.tls_cert, &settings.tls_key) {
        (Some(c), Some(k)) => {
            Some(settings::tls_identity(c, k).map_err(|e| ServeError::setting("tls_cert", e))?)
        }
        _ => None,
    };
    let guard = Arc::new(
        Guard::open(params, gs).map_err(|e| ServeError::setting("data_dir", e.to_string()))?,
    );
    tracing::info!(address = %local, instrument = %guard.snapshot().instrument.name(),
        data_dir = %settings.data_dir.display(), token = auth.has_token(),
        rebuild_threads = guard.rebuild_threads(), "tasguard listening");
    eprintln!("tasguard listening on {local}");
    let page = console::url(local, tls.is_some());
    tracing::info!(url = %page, "operator console");
    eprintln!("tasguard console: open {page} in a browser");
    let metrics_listener = match settings.metrics_listen {
        Some(a) => {
            let l = TcpListener::bind(a).await.map_err(|e| {
                ServeError::setting("metrics_listen", format!("cannot bind {a}: {e}"))
            })?;
            let local = l
                .local_addr()
                .map_err(|e| ServeError::setting("metrics_listen", e.to_string()))?;
            tracing::info!(address = %local, "metrics on http://{local}/metrics");
            eprintln!("tasguard metrics on http://{local}/metrics");
            Some(l)
        }
        None => None,
    };
    let opts = RunOptions {
        tls,
        metrics_listener,
        log_summary: Some(settings.log_summary),
        limits: Some(settings.limits),
        allowed_hosts: settings.allowed_hosts.clone(),
    };
    let result = serve_with(listener, guard.clone(), auth, opts, shutdown)
        .await
        .map_err(|e| ServeError::setting("serve", e));
    guard.shutdown();
    result
}

/// What [`serve_with`] serves besides the gRPC service.
#[derive(Default)]
pub struct RunOptions {
    /// TLS identity: with it, connections are TLS (rustls).
    pub tls: Option<tonic::transport::Identity>,
    /// A bound listener for the Prometheus text endpoint (`GET /metrics`); `None` = off.
    pub metrics_listener: Option<TcpListener>,
    /// Interval of the failed/shed summary line; `None` = [`log_summary::INTERVAL`].
    pub log_summary: Option<Duration>,
    /// The connection limits and deadlines; `None` = [`conns::Limits::default`].
    pub limits: Option<conns::Limits>,
    /// Names beside the built-in ones that `Host` and `Origin` may carry ([`door`]).
    pub allowed_hosts: Vec<String>,
}

/// Serves until `shutdown` completes; health is SERVING once the first road map is ready.
/// With `tls`, connections are TLS (rustls).
pub async fn serve(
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
    serve_with(listener, guard, auth, opts, shutdown).await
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

/// As [`serve`], with the metrics endpoint and other options. Sends systemd `READY=1` once the
/// first road map serves, `STATUS=` on changes, `WATCHDOG=1` when asked, `STOPPING=1` at the
/// end.
pub async fn serve_with(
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
    let summary_task = {
        let (m, mut rx) = (metrics.clone(), stop_rx.clone());
        let every = opts.log_summary.unwrap_or(log_summary::INTERVAL);
        tokio::spawn(async move {
            let stop = async move {
                let _ = rx.wait_for(|stop| *stop).await;
            };
            log_summary::run(m, every, stop).await;
        })
    };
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
    let pool = Arc::new(crate::engine::WorkPool::new(0)?);
    let gates = crate::api::admission::Gates::new(pool.threads(), HEAVY_QUEUE);
    let stop_pool = pool.clone();
    let (stopping_tx, stopping_rx) = tokio::sync::oneshot::channel::<()>();
    let shutdown = async move {
        shutdown.await;
        // Running heavy work ends at its next look at the flag: in-flight calls answer now.
        stop_pool.stop();
        let _ = stopping_tx.send(());
    };
    // Graceful shutdown waits for every connection to close; one that never speaks HTTP/2
    // (or stalls mid-request) would hold it for ever. Past the grace period, the rest drop.
    let grace = async move {
        match stopping_rx.await {
            Ok(()) => tokio::time::sleep(SHUTDOWN_GRACE).await,
            Err(_) => std::future::pending().await,
        }
    };
    let svc = GuardServiceServer::new(Service::new(
        guard,
        auth,
        metrics.clone(),
        pool,
        gates.clone(),
    ))
    .max_decoding_message_size(MAX_REQUEST_BYTES);
    // One line per RPC (method, status class, latency) at `debug` only: at the default
    // level, failed and shed calls are counted into one summary line per interval
    // (`log_summary`), and per-request figures are the metrics endpoint's.
    let trace = tower_http::trace::TraceLayer::new_for_grpc()
        .make_span_with(
            |req: &http::Request<_>| tracing::debug_span!("rpc", method = %req.uri().path()),
        )
        .on_request(())
        .on_response(
            tower_http::trace::DefaultOnResponse::new()
                .level(tracing::Level::DEBUG)
                .latency_unit(tower_http::LatencyUnit::Micros),
        )
        .on_failure(
            tower_http::trace::DefaultOnFailure::new()
                .level(tracing::Level::DEBUG)
                .latency_unit(tower_http::LatencyUnit::Micros),
        );
    let local = listener.local_addr().map_err(|e| e.to_string())?;
    let door = door::Door::new(local, opts.tls.is_some(), &opts.allowed_hosts)?;
    // At most max_connections open (the table makes room); TCP_NODELAY on each.
    let incoming = incoming::Capped::new(listener, opts.limits.unwrap_or_default());
    // Outermost the connection tracking, then the door (Host, Origin) before anything runs.
    let layers = tower::ServiceBuilder::new()
        .layer(incoming::TrackLayer(incoming.table()))
        .layer(trace)
        .layer(door::DoorLayer(Arc::new(door)))
        .layer(MetricsLayer(metrics))
        .layer(crate::api::admission::AdmissionLayer(gates))
        .into_inner();
    let mut builder = tonic::transport::Server::builder();
    if let Some(id) = opts.tls {
        builder = builder
            .tls_config(tonic::transport::ServerTlsConfig::new().identity(id))
            .map_err(|e| format!("TLS: {e}"))?;
    }
    // gRPC-web (the console) for the guard and health services; the page on the same port
    // needs HTTP/1.1 accepted beside HTTP/2.
    let web = tonic_web::GrpcWebLayer::new();
    let mut routes = tonic::service::Routes::builder();
    routes
        .add_service(tower::Layer::layer(&web, health))
        .add_service(reflection_v1)
        .add_service(reflection_v1alpha)
        .add_service(tower::Layer::layer(&web, svc));
    let routes = console::with_console(routes.routes());
    let serve = builder
        .accept_http1(true)
        .concurrency_limit_per_connection(CONCURRENCY_PER_CONNECTION)
        .max_concurrent_streams(CONCURRENCY_PER_CONNECTION as u32)
        .initial_stream_window_size(STREAM_WINDOW)
        .initial_connection_window_size(CONNECTION_WINDOW)
        .layer(layers)
        .add_routes(routes)
        .serve_with_incoming_shutdown(incoming, shutdown);
    let result = tokio::select! {
        r = serve => r.map_err(|e| e.to_string()),
        () = grace => {
            tracing::warn!(grace_s = SHUTDOWN_GRACE.as_secs_f64(),
                "shutting down: connections still open after the grace period are dropped");
            Ok(())
        }
    };
    health_task.abort();
    if let Some(t) = watchdog_task {
        t.abort();
    }
    if let Some(t) = metrics_task {
        let _ = t.await;
    }
    // Its last line is written once the shutdown was signalled; after a serve error, it waits
    // for nothing.
    let _ = tokio::time::timeout(Duration::from_millis(500), summary_task).await;
    result
}
