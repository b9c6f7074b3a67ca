//! `tasguard serve`: the daemon.

use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;

use super::output::Failure;
use crate::api::auth::Auth;
use crate::engine::{Guard, GuardSettings};
use crate::server::{self, ServeFile, ServeFlags};

#[derive(Args, Debug)]
pub struct ServeArgs {
    /// Daemon config file (TOML, see config/tasguard.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Instrument file (TOML or .taspaths); default: the embedded instrument.
    #[arg(long)]
    pub instrument: Option<PathBuf>,
    /// Listen address (default 127.0.0.1:50051).
    #[arg(long)]
    pub listen: Option<String>,
    /// Data directory for the obstacle store and audit log (default ./tasguard-data).
    #[arg(long)]
    pub data_dir: Option<PathBuf>,
    /// File holding the bearer token for mutating calls.
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// TLS certificate chain (PEM); with --tls-key the daemon speaks TLS.
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// TLS private key (PEM).
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// Prometheus metrics endpoint, http://ADDR/metrics (default: off).
    #[arg(long)]
    pub metrics_listen: Option<String>,
}

pub fn run_serve(a: ServeArgs) -> Result<i32, Failure> {
    let env = |k: &str| std::env::var(k).ok();
    let file = match &a.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| Failure::input("config", format!("{}: {e}", p.display())))?;
            let f: ServeFile = toml::from_str(&text).map_err(|e| {
                let line = e.span().map(|s| text[..s.start].lines().count().max(1));
                Failure::input(
                    "config",
                    format!("{}:{}: {}", p.display(), line.unwrap_or(0), e.message()),
                )
            })?;
            Some((p.display().to_string(), f))
        }
        None => None,
    };
    let flags = ServeFlags {
        listen: a.listen,
        instrument: a.instrument,
        data_dir: a.data_dir,
        token_file: a.token_file,
        tls_cert: a.tls_cert,
        tls_key: a.tls_key,
        metrics_listen: a.metrics_listen,
    };
    let settings = server::layer(
        file.as_ref().map(|(n, f)| (n.as_str(), f.clone())),
        &env,
        &flags,
    )
    .map_err(|e| Failure::input("serve", e))?;
    let _log_flush = crate::telemetry::init_daemon(settings.log_format == "json");
    let auth =
        Auth::new(server::token(&settings, &env).map_err(|e| Failure::input("token_file", e))?);
    server::check_exposure(&settings.listen, &auth).map_err(|e| Failure::input("listen", e))?;
    let (params, _) = match &settings.instrument {
        Some(p) => crate::instrument_file::read_params(p)?,
        None => (
            crate::instrument_file::parse_instrument_toml(
                crate::instrument_file::DEFAULT_INSTRUMENT_TOML,
                crate::instrument_file::DEFAULT_INSTRUMENT_NAME,
            )?,
            None,
        ),
    };
    let mut gs = GuardSettings::new(&settings.data_dir).with_resolution_of(&params);
    if let Some(r) = settings.resolution_deg {
        gs.resolution_deg = r;
    }
    if settings.rebuild_threads > 0 {
        gs.rebuild_threads = settings.rebuild_threads;
    }
    let tls = match (&settings.tls_cert, &settings.tls_key) {
        (Some(c), Some(k)) => {
            Some(server::tls_identity(c, k).map_err(|e| Failure::input("tls_cert", e))?)
        }
        _ => None,
    };
    let guard =
        Arc::new(Guard::open(params, gs).map_err(|e| Failure::input("data_dir", e.to_string()))?);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| Failure::input("serve", e.to_string()))?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(settings.listen)
            .await
            .map_err(|e| Failure::input("listen", format!("cannot bind {}: {e}", settings.listen)))?;
        let local = listener.local_addr().map_err(|e| Failure::input("listen", e.to_string()))?;
        tracing::info!(address = %local, instrument = %guard.snapshot().instrument.name(), data_dir = %settings.data_dir.display(), token = auth.has_token(), "tasguard listening");
        eprintln!("tasguard listening on {local}");
        let shutdown = async {
            let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).expect("SIGTERM handler");
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            tracing::warn!("shutting down: finishing in-flight calls");
        };
        let metrics_listener = match settings.metrics_listen {
            Some(a) => {
                let l = tokio::net::TcpListener::bind(a)
                    .await
                    .map_err(|e| Failure::input("metrics_listen", format!("cannot bind {a}: {e}")))?;
                let local = l.local_addr().map_err(|e| Failure::input("metrics_listen", e.to_string()))?;
                tracing::info!(address = %local, "metrics on http://{local}/metrics");
                eprintln!("tasguard metrics on http://{local}/metrics");
                Some(l)
            }
            None => None,
        };
        let opts = server::RunOptions { tls, metrics_listener };
        server::run_with(listener, guard.clone(), auth, opts, shutdown).await.map_err(|e| Failure::input("serve", e))?;
        guard.shutdown();
        Ok(0)
    })
}
