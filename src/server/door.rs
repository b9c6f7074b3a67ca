//! The door: which `Host` and `Origin` a browser request may carry, checked before any
//! service runs (the way Jupyter, Vite and webpack-dev-server protect a local server from
//! DNS rebinding).
//!
//! A web page controls both `Host` and `Origin` once its own name resolves to 127.0.0.1, so
//! comparing the two proves nothing. The names are checked against an allow-list instead:
//!
//! - built in: `localhost`, `127.0.0.1`, `[::1]` and the listen address, each with the
//!   listen port; on an unspecified listen address (`0.0.0.0`, `[::]`) any IP literal with
//!   the listen port (a rebinding page always has a DNS name, never an IP literal);
//! - from the daemon file, `allowed_hosts = ["guard.example", "proxy.lab:8443",
//!   "https://guard.example"]`: a name alone allows that name on any port (and without one);
//!   `name:port` only that port; `scheme://name[:port]` also allows that scheme in `Origin`
//!   (a TLS-terminating reverse proxy in front of a plain listener).
//!
//! Which requests are checked: every HTTP/1.x request (the page, gRPC-web from a browser),
//! every request carrying `Origin` (browsers send it on every POST), every gRPC-web request
//! and everything that is not gRPC. Native gRPC over HTTP/2 without `Origin` (grpcio, tonic,
//! `buf curl`, NICOS, `tasguard-ctl`) is not: a browser cannot send it to a plain listener
//! (browsers speak HTTP/2 only over TLS, where the daemon's certificate does not name the
//! rebinding page's host), and such clients may dial the daemon by any name.
//!
//! `Origin`, when present, must be one header holding `scheme://host[:port]` (nothing after
//! it), the scheme `http` on a plain listener and `https` on TLS (or the scheme an entry
//! names), and the host and port on the list. `null` is refused. A refused request gets 403
//! with a reason in the body and in `grpc-message`; it never reaches a service, admission or
//! the metrics of RPCs.

use std::future::Future;
use std::net::{IpAddr, SocketAddr};
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::task::{Context, Poll};

use http::{header, HeaderMap, HeaderValue, Request, Response, StatusCode};

/// One allowed name.
#[derive(Clone, Debug, PartialEq)]
struct Rule {
    /// Lower case; IPv6 in brackets.
    host: String,
    /// `None` = any port.
    port: Option<u16>,
    /// `None` = the listener's scheme.
    scheme: Option<String>,
}

/// The allow-list of one listener.
#[derive(Debug)]
pub struct Door {
    rules: Vec<Rule>,
    /// `http` or `https`.
    scheme: &'static str,
    /// The listen port: with an unspecified listen address, any IP literal on it.
    any_ip_port: Option<u16>,
    refused: AtomicU64,
}

/// Splits `host[:port]` (IPv6 in brackets); the host lower-cased. `None` when malformed.
fn split_authority(a: &str) -> Option<(String, Option<u16>)> {
    let a = a.trim();
    let (host, port) = if let Some(rest) = a.strip_prefix('[') {
        let end = rest.find(']')?;
        let host = &a[..end + 2];
        match &rest[end + 1..] {
            "" => (host, None),
            p => (host, Some(p.strip_prefix(':')?)),
        }
    } else {
        match a.rsplit_once(':') {
            Some((h, p)) if !h.contains(':') => (h, Some(p)),
            Some(_) => return None,
            None => (a, None),
        }
    };
    let ok = |c: char| c.is_ascii_alphanumeric() || "-._[]:".contains(c);
    if host.is_empty() || !host.chars().all(ok) {
        return None;
    }
    let port = match port {
        Some(p) => Some(p.parse::<u16>().ok()?),
        None => None,
    };
    Some((host.to_ascii_lowercase(), port))
}

fn default_port(scheme: &str) -> u16 {
    if scheme == "https" {
        443
    } else {
        80
    }
}

fn is_ip_literal(host: &str) -> bool {
    let bare = host.trim_start_matches('[').trim_end_matches(']');
    bare.parse::<IpAddr>().is_ok()
}

impl Door {
    /// The list for a listener on `listen` (`tls`: https) plus the configured `names`.
    /// A malformed name is an error naming it.
    pub fn new(listen: SocketAddr, tls: bool, names: &[String]) -> Result<Door, String> {
        let port = Some(listen.port());
        let mut rules: Vec<Rule> = ["localhost", "127.0.0.1", "[::1]"]
            .iter()
            .map(|h| Rule {
                host: h.to_string(),
                port,
                scheme: None,
            })
            .collect();
        let ip = listen.ip();
        if !ip.is_unspecified() {
            let host = match ip {
                IpAddr::V6(v6) => format!("[{v6}]"),
                v4 => v4.to_string(),
            };
            rules.push(Rule {
                host,
                port,
                scheme: None,
            });
        }
        for n in names {
            rules.push(parse_rule(n)?);
        }
        Ok(Door {
            rules,
            scheme: if tls { "https" } else { "http" },
            any_ip_port: ip.is_unspecified().then_some(listen.port()),
            refused: AtomicU64::new(0),
        })
    }

    /// True when `host` (lower case) and `port` match a rule allowing `scheme`.
    fn allows(&self, host: &str, port: u16, scheme: &str) -> bool {
        let by_rule = self.rules.iter().any(|r| {
            r.host == host
                && r.port.is_none_or(|p| p == port)
                && r.scheme.as_deref().unwrap_or(self.scheme) == scheme
        });
        by_rule || (self.any_ip_port == Some(port) && scheme == self.scheme && is_ip_literal(host))
    }

    /// Checks a `Host` value (or HTTP/2 `:authority`): the reason when refused. A host
    /// allowed under any scheme passes (a proxy entry names the browser's scheme).
    pub fn check_host(&self, authority: &str) -> Result<(), String> {
        let refuse = || format!("Host '{authority}' is not one of this daemon's names");
        let (host, port) = split_authority(authority).ok_or_else(refuse)?;
        let mut schemes = vec![self.scheme];
        for r in &self.rules {
            if let Some(s) = r.scheme.as_deref() {
                schemes.push(if s == "https" { "https" } else { "http" });
            }
        }
        let ok = schemes
            .iter()
            .any(|s| self.allows(&host, port.unwrap_or(default_port(s)), s));
        if ok {
            Ok(())
        } else {
            Err(refuse())
        }
    }

    /// Checks the `Origin` headers: none, or exactly one allowed origin.
    pub fn check_origin(&self, headers: &HeaderMap) -> Result<(), String> {
        let mut all = headers.get_all(header::ORIGIN).iter();
        let Some(first) = all.next() else {
            return Ok(());
        };
        if all.next().is_some() {
            return Err("more than one Origin header".into());
        }
        let origin = first.to_str().unwrap_or("");
        let refuse = || format!("Origin '{origin}' is not this daemon's page");
        let (scheme, rest) = origin.split_once("://").ok_or_else(refuse)?;
        let scheme = scheme.to_ascii_lowercase();
        if !matches!(scheme.as_str(), "http" | "https") || rest.contains(['/', '?', '#', '@']) {
            return Err(refuse());
        }
        let (host, port) = split_authority(rest).ok_or_else(refuse)?;
        if self.allows(&host, port.unwrap_or(default_port(&scheme)), &scheme) {
            Ok(())
        } else if scheme != self.scheme && self.allows(&host, port.unwrap_or(0), self.scheme) {
            Err(format!(
                "Origin '{origin}': this listener speaks {}, not {scheme}",
                self.scheme
            ))
        } else {
            Err(refuse())
        }
    }

    /// The reason a request is refused, or `None` when it may pass.
    pub fn check<B>(&self, req: &Request<B>) -> Option<String> {
        let h = req.headers();
        let grpc_native = req.version() == http::Version::HTTP_2
            && h.get(header::CONTENT_TYPE)
                .and_then(|v| v.to_str().ok())
                .is_some_and(|v| v.starts_with("application/grpc") && !v.contains("grpc-web"));
        let has_origin = h.contains_key(header::ORIGIN);
        if grpc_native && !has_origin {
            return None;
        }
        let mut hosts = h.get_all(header::HOST).iter();
        let authority = match (req.uri().authority(), hosts.next(), hosts.next()) {
            (_, Some(_), Some(_)) => return Some("more than one Host header".into()),
            (Some(a), _, _) => a.as_str().to_string(),
            (None, Some(v), None) => v.to_str().unwrap_or("\u{fffd}").to_string(),
            (None, None, _) => return Some("no Host header".into()),
        };
        self.check_host(&authority)
            .and_then(|()| self.check_origin(h))
            .err()
    }

    /// Refused requests so far.
    pub fn refused(&self) -> u64 {
        self.refused.load(Ordering::Relaxed)
    }
}

/// Parses one `allowed_hosts` entry.
fn parse_rule(entry: &str) -> Result<Rule, String> {
    let bad = || {
        format!(
            "allowed_hosts: '{entry}' is not a name like guard.example, guard.example:8443 or https://guard.example"
        )
    };
    let (scheme, rest) = match entry.split_once("://") {
        Some((s, r)) => {
            let s = s.to_ascii_lowercase();
            if !matches!(s.as_str(), "http" | "https") {
                return Err(bad());
            }
            (Some(s), r.trim_end_matches('/'))
        }
        None => (None, entry),
    };
    if rest.contains(['/', '?', '#', '@', '*']) {
        return Err(bad());
    }
    let (host, port) = split_authority(rest).ok_or_else(bad)?;
    Ok(Rule { host, port, scheme })
}

/// The tower layer: refuses requests the [`Door`] does not allow with 403.
#[derive(Clone)]
pub struct DoorLayer(pub Arc<Door>);

impl<S> tower::Layer<S> for DoorLayer {
    type Service = DoorService<S>;
    fn layer(&self, inner: S) -> Self::Service {
        DoorService {
            inner,
            door: self.0.clone(),
        }
    }
}

#[derive(Clone)]
pub struct DoorService<S> {
    inner: S,
    door: Arc<Door>,
}

/// The 403 answer: the reason in `grpc-message` (gRPC-web clients show it) and a header for
/// people; the body is empty (the inner services' body type).
fn refusal<RB: Default>(reason: &str) -> Response<RB> {
    let mut res = Response::new(RB::default());
    *res.status_mut() = StatusCode::FORBIDDEN;
    let text = format!(
        "{reason}: open the console at this daemon's own address, or add the name to allowed_hosts"
    );
    let value =
        HeaderValue::from_str(&text.replace(|c: char| !c.is_ascii_graphic() && c != ' ', "?"))
            .unwrap_or(HeaderValue::from_static("refused"));
    let h = res.headers_mut();
    h.insert("grpc-status", HeaderValue::from_static("7"));
    h.insert("grpc-message", value.clone());
    h.insert("x-tasguard-refused", value);
    res
}

impl<S, B, RB> tower::Service<Request<B>> for DoorService<S>
where
    S: tower::Service<Request<B>, Response = Response<RB>>,
    S::Future: Send + 'static,
    S::Error: Send + 'static,
    RB: Default + Send + 'static,
{
    type Response = Response<RB>;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<Response<RB>, S::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), S::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, req: Request<B>) -> Self::Future {
        if let Some(reason) = self.door.check(&req) {
            let n = self.door.refused.fetch_add(1, Ordering::Relaxed) + 1;
            if n.is_power_of_two() {
                tracing::warn!(path = %req.uri().path(), %reason, refused = n,
                    "request refused at the door (Host/Origin)");
            }
            return Box::pin(std::future::ready(Ok(refusal(&reason))));
        }
        Box::pin(self.inner.call(req))
    }
}

#[cfg(test)]
#[path = "door_tests.rs"]
mod tests;
