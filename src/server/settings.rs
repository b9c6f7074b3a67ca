//! The daemon's settings, all in one place: the layering defaults < daemon file (e.g.
//! `config/tasguard.toml`) < environment (`TASGUARD_*`) < flags, the bearer token, TLS, the
//! instrument file, and the engine's [`GuardSettings`] derived from them. [`super::run`]
//! takes the result.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::conns::Limits;
use std::time::Duration;

use crate::api::auth::Auth;
use crate::engine::GuardSettings;
use crate::instrument_file::{
    parse_instrument_toml, read_params, ConfigError, DEFAULT_INSTRUMENT_NAME,
    DEFAULT_INSTRUMENT_TOML,
};
use crate::model::InstrumentParams;

/// Why the daemon cannot start: a setting (the flag or key at fault, and why) or the
/// instrument file (file, line, key).
#[derive(Clone, Debug, PartialEq)]
pub enum ServeError {
    Setting {
        field: &'static str,
        message: String,
    },
    Instrument(ConfigError),
}

impl ServeError {
    pub fn setting(field: &'static str, message: impl Into<String>) -> ServeError {
        ServeError::Setting {
            field,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for ServeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ServeError::Setting { field, message } => write!(f, "{field}: {message}"),
            ServeError::Instrument(e) => write!(f, "{e}"),
        }
    }
}

impl From<ConfigError> for ServeError {
    fn from(e: ConfigError) -> Self {
        ServeError::Instrument(e)
    }
}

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
    /// Threads of the rebuild pool; 0 = automatic (half the cores, at least one), the
    /// meaning [`GuardSettings::rebuild_threads`] gives it.
    pub rebuild_threads: usize,
    /// TLS certificate chain and private key (PEM files); both or neither.
    pub tls_cert: Option<PathBuf>,
    pub tls_key: Option<PathBuf>,
    /// Prometheus text endpoint (`GET /metrics`); `None` = off.
    pub metrics_listen: Option<SocketAddr>,
    /// Most obstacles the store holds (updates beyond are RESOURCE_EXHAUSTED).
    pub max_obstacles: usize,
    /// Interval of the log's summary line of failed and shed calls (1 s … 1 day).
    pub log_summary: std::time::Duration,
    /// Names a browser may reach the daemon by, beside the built-in ones
    /// ([`super::door`]).
    pub allowed_hosts: Vec<String>,
    /// Connection limits and deadlines ([`super::conns`]).
    pub limits: Limits,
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
            max_obstacles: crate::engine::DEFAULT_MAX_OBSTACLES,
            log_summary: crate::server::log_summary::INTERVAL,
            allowed_hosts: Vec::new(),
            limits: Limits::default(),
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
    pub max_obstacles: Option<usize>,
    pub log_summary_s: Option<u64>,
    pub allowed_hosts: Option<Vec<String>>,
    pub max_connections: Option<usize>,
    pub max_connections_per_peer: Option<usize>,
    pub first_request_timeout_s: Option<f64>,
    pub idle_timeout_s: Option<f64>,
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

fn summary_interval(s: u64, what: &str) -> Result<std::time::Duration, String> {
    if !(1..=86_400).contains(&s) {
        return Err(format!("{what}: must be 1 … 86400 s, got {s}"));
    }
    Ok(std::time::Duration::from_secs(s))
}

/// Layers defaults < file < environment (`TASGUARD_*`) < flags.
pub fn layer(
    file: Option<(&str, ServeFile)>,
    env: &dyn Fn(&str) -> Option<String>,
    flags: &ServeFlags,
) -> Result<ServeSettings, String> {
    let mut s = ServeSettings::default();
    if let Some((name, f)) = file {
        s.limits = file_limits(name, &f, s.limits)?;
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
        s.max_obstacles = f.max_obstacles.unwrap_or(s.max_obstacles);
        if let Some(v) = f.log_summary_s {
            s.log_summary = summary_interval(v, &format!("{name}: key 'log_summary_s'"))?;
        }
        s.tls_cert = f.tls_cert.or(s.tls_cert);
        s.tls_key = f.tls_key.or(s.tls_key);
        if let Some(l) = f.metrics_listen {
            s.metrics_listen = Some(addr(&l, &format!("{name}: key 'metrics_listen'"))?);
        }
        s.allowed_hosts = f.allowed_hosts.unwrap_or(s.allowed_hosts);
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
    if let Some(v) = env("TASGUARD_LOG_SUMMARY_S") {
        let n = v.trim().parse().map_err(|_| {
            format!("TASGUARD_LOG_SUMMARY_S: '{v}' is not a whole number of seconds")
        })?;
        s.log_summary = summary_interval(n, "TASGUARD_LOG_SUMMARY_S")?;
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

/// The connection keys of the daemon file over `base`; each must be positive (timeouts at
/// most a day), and the per-peer share at most the cap.
fn file_limits(name: &str, f: &ServeFile, base: Limits) -> Result<Limits, String> {
    let count = |key: &str, v: Option<usize>, d: usize| match v {
        Some(0) => Err(format!("{name}: key '{key}' must be at least 1")),
        Some(n) => Ok(n),
        None => Ok(d),
    };
    let secs = |key: &str, v: Option<f64>, d: Duration| match v {
        Some(x) if x.is_finite() && x > 0.0 && x <= 86_400.0 => Ok(Duration::from_secs_f64(x)),
        Some(x) => Err(format!(
            "{name}: key '{key}' must be a number of seconds in (0, 86400], got {x}"
        )),
        None => Ok(d),
    };
    let l = Limits {
        max_connections: count("max_connections", f.max_connections, base.max_connections)?,
        per_peer: count(
            "max_connections_per_peer",
            f.max_connections_per_peer,
            base.per_peer,
        )?,
        first_request: secs(
            "first_request_timeout_s",
            f.first_request_timeout_s,
            base.first_request,
        )?,
        idle: secs("idle_timeout_s", f.idle_timeout_s, base.idle)?,
    };
    if l.per_peer > l.max_connections {
        return Err(format!(
            "{name}: key 'max_connections_per_peer' ({}) is above max_connections ({})",
            l.per_peer, l.max_connections
        ));
    }
    Ok(l)
}

/// The token from `token_file`, else `TASGUARD_TOKEN`. Never logged. An empty (or white-space
/// only) token file, or a set but blank `TASGUARD_TOKEN`, is an error: the operator meant to
/// protect mutations and did not.
pub fn token(
    s: &ServeSettings,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Option<String>, String> {
    if let Some(f) = &s.token_file {
        let t =
            std::fs::read_to_string(f).map_err(|e| format!("token file {}: {e}", f.display()))?;
        let t = t.trim();
        if t.is_empty() {
            return Err(format!(
                "token file {} is empty: write the token into it (refusing to start with mutations open)",
                f.display()
            ));
        }
        return Ok(Some(t.to_string()));
    }
    // Set but blank is the same mistake as a blank file: refuse rather than open mutations.
    match env("TASGUARD_TOKEN") {
        None => Ok(None),
        Some(t) if t.trim().is_empty() => Err(
            "TASGUARD_TOKEN is set but blank: put the token in it, or unset it to run without \
             one (refusing to start with mutations open)"
                .into(),
        ),
        Some(t) => Ok(Some(t.trim().to_string())),
    }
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

/// Reads the daemon file; errors name the file and line.
pub fn read_file(path: &Path) -> Result<ServeFile, ServeError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ServeError::setting("config", format!("{}: {e}", path.display())))?;
    toml::from_str(&text).map_err(|e| {
        let line = e.span().map(|s| text[..s.start].lines().count().max(1));
        ServeError::setting(
            "config",
            format!("{}:{}: {}", path.display(), line.unwrap_or(0), e.message()),
        )
    })
}

/// The instrument file of the settings, or the embedded default.
pub fn instrument_params(s: &ServeSettings) -> Result<InstrumentParams, ConfigError> {
    match &s.instrument {
        Some(p) => Ok(read_params(p)?.0),
        None => parse_instrument_toml(DEFAULT_INSTRUMENT_TOML, DEFAULT_INSTRUMENT_NAME),
    }
}

/// The engine's settings: the data directory, the grid step (the settings', else the
/// instrument file's `[cspace]`), and the rebuild threads (0 passes through as automatic).
pub fn guard_settings(s: &ServeSettings, params: &InstrumentParams) -> GuardSettings {
    let mut gs = GuardSettings::new(&s.data_dir).with_resolution_of(params);
    if let Some(r) = s.resolution_deg {
        gs.resolution_deg = r;
    }
    gs.rebuild_threads = s.rebuild_threads;
    gs.max_obstacles = s.max_obstacles;
    gs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env_of(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let v: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| v.iter().find(|(n, _)| n == k).map(|(_, x)| x.clone())
    }

    #[test]
    fn layers_defaults_file_environment_flags() {
        let file: ServeFile = toml::from_str(
            "listen = \"127.0.0.1:6000\"\ndata_dir = \"/f\"\nresolution_deg = 1.0\nrebuild_threads = 3\n",
        )
        .unwrap();
        let env = env_of(&[("TASGUARD_LISTEN", "127.0.0.1:7000")]);
        let flags = ServeFlags {
            data_dir: Some("/flag".into()),
            ..ServeFlags::default()
        };
        let s = layer(Some(("d.toml", file)), &env, &flags).unwrap();
        assert_eq!(s.listen, "127.0.0.1:7000".parse().unwrap());
        assert_eq!(s.data_dir, PathBuf::from("/flag"));
        assert_eq!(s.resolution_deg, Some((1.0, 1.0)));
        assert_eq!(s.rebuild_threads, 3);
        let none = env_of(&[]);
        let d = layer(None, &none, &ServeFlags::default()).unwrap();
        assert_eq!(d, ServeSettings::default());
        let bad = layer(
            None,
            &env_of(&[("TASGUARD_LISTEN", "nowhere")]),
            &ServeFlags::default(),
        );
        assert!(bad.unwrap_err().starts_with("TASGUARD_LISTEN"));
    }

    #[test]
    fn guard_settings_keep_zero_rebuild_threads_automatic() {
        let params = instrument_params(&ServeSettings::default()).unwrap();
        let s = ServeSettings::default();
        assert_eq!(s.rebuild_threads, 0);
        let g = guard_settings(&s, &params);
        // 0 reaches the engine, which alone decides what it means (half the cores).
        assert_eq!(g.rebuild_threads, 0);
        assert_eq!(g.rebuild_pool_threads(8), 4);
        assert_eq!(g.resolution_deg, params.cspace.resolution_xy_deg());
        let s = ServeSettings {
            rebuild_threads: 5,
            resolution_deg: Some((1.0, 2.0)),
            ..ServeSettings::default()
        };
        let g = guard_settings(&s, &params);
        assert_eq!((g.rebuild_threads, g.resolution_deg), (5, (1.0, 2.0)));
    }
}
