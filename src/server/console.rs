//! The operator console: the page built in `web/` (the committed bundle `web/dist/`, embedded
//! in the binary) served on the gRPC port next to gRPC-web.
//!
//! - `GET /`, `/app.js`, `/app.css`, `/view3d.js`: the page, gzip-compressed when the browser
//!   accepts it, with a content ETag (`If-None-Match` answers 304) and `Cache-Control:
//!   no-cache`, so a new daemon serves its own page at once.
//! - Same origin only: no CORS headers are ever sent (a cross-origin page cannot read an
//!   answer, and its preflight fails); `Host` and `Origin` are checked against the daemon's
//!   own names before any of this runs ([`super::door`]).
//! - Unknown paths answer 404 (gRPC requests to an unknown method: UNIMPLEMENTED).
//! - A content security policy keeps the page to its own origin (scripts, styles and
//!   `connect-src`), and forbids framing.
//! - The large unary reads the page makes (the map above all) are gzip-compressed over HTTP
//!   (`Content-Encoding`, which the browser undoes itself) when the request is gRPC-web and
//!   accepts gzip. Streams (`WatchEvents`, `MonitorMotion`) are never buffered or compressed.

use std::io::Write;
use std::sync::OnceLock;

use axum::body::{Body, Bytes};
use axum::extract::Request;
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};

/// One embedded file.
struct Asset {
    path: &'static str,
    mime: &'static str,
    bytes: &'static [u8],
}

const HTML: &str = "text/html; charset=utf-8";
const JS: &str = "text/javascript; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";

const ASSETS: [Asset; 4] = [
    asset("/", HTML, include_bytes!("../../web/dist/index.html")),
    asset("/app.js", JS, include_bytes!("../../web/dist/app.js")),
    asset("/app.css", CSS, include_bytes!("../../web/dist/app.css")),
    asset("/view3d.js", JS, include_bytes!("../../web/dist/view3d.js")),
];

const fn asset(path: &'static str, mime: &'static str, bytes: &'static [u8]) -> Asset {
    Asset { path, mime, bytes }
}

/// The policy for the page: everything from this origin only.
const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; \
    connect-src 'self'; img-src 'self' data: blob:; base-uri 'none'; form-action 'none'; \
    frame-ancestors 'none'";

/// gzip of `bytes` in memory (the one encoder for the page and the compressed reads).
fn gzip(bytes: &[u8], level: flate2::Compression) -> std::io::Result<Vec<u8>> {
    let mut gz = flate2::write::GzEncoder::new(Vec::with_capacity(bytes.len() / 3), level);
    gz.write_all(bytes)?;
    gz.finish()
}

/// Compressed bodies and ETags, computed once. `Bytes` and `HeaderValue` share their buffer
/// when cloned, so a request copies neither.
struct Prepared {
    gzip: Bytes,
    etag: HeaderValue,
}

fn prepared() -> &'static [Prepared] {
    static P: OnceLock<Vec<Prepared>> = OnceLock::new();
    P.get_or_init(|| {
        ASSETS
            .iter()
            .map(|a| {
                let digest = Sha256::digest(a.bytes);
                let tag: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
                Prepared {
                    gzip: gzip(a.bytes, flate2::Compression::best())
                        .expect("gzip into memory")
                        .into(),
                    etag: HeaderValue::from_str(&format!("\"{tag}\"")).expect("hex etag"),
                }
            })
            .collect()
    })
}

/// Sizes of the first load (index, script, style): raw bytes and gzip bytes.
pub fn first_load_bytes() -> (usize, usize) {
    let p = prepared();
    (0..3).fold((0, 0), |(r, g), i| {
        (r + ASSETS[i].bytes.len(), g + p[i].gzip.len())
    })
}

fn accepts_gzip(h: &HeaderMap) -> bool {
    h.get_all(header::ACCEPT_ENCODING)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|e| {
            let mut parts = e.split(';');
            let name = parts.next().unwrap_or("").trim();
            let refused = parts.any(|q| q.trim().replace(' ', "") == "q=0");
            (name.eq_ignore_ascii_case("gzip") || name == "*") && !refused
        })
}

fn serve(i: usize, h: &HeaderMap) -> Response {
    let (a, p) = (&ASSETS[i], &prepared()[i]);
    let mut res = if h
        .get(header::IF_NONE_MATCH)
        .is_some_and(|v| v.as_bytes() == p.etag.as_bytes())
    {
        StatusCode::NOT_MODIFIED.into_response()
    } else if accepts_gzip(h) {
        let mut r = Body::from(p.gzip.clone()).into_response();
        r.headers_mut()
            .insert(header::CONTENT_ENCODING, HeaderValue::from_static("gzip"));
        r
    } else {
        Body::from(Bytes::from_static(a.bytes)).into_response()
    };
    let hs = res.headers_mut();
    hs.insert(header::CONTENT_TYPE, HeaderValue::from_static(a.mime));
    hs.insert(header::ETAG, p.etag.clone());
    hs.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    hs.insert(header::VARY, HeaderValue::from_static("Accept-Encoding"));
    hs.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    hs.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    hs.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    hs.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CSP),
    );
    res
}

/// Paths no route serves: gRPC (`application/grpc*`) gets UNIMPLEMENTED from tonic's own
/// fallback, as the gRPC protocol asks; anything else (`/favicon.ico`, `/.git/config`) 404.
async fn not_found(req: Request, next: Next) -> Response {
    let known = ASSETS.iter().any(|a| a.path == req.uri().path())
        || req.uri().path().starts_with("/tasguard.v1.")
        || req.uri().path().starts_with("/grpc.");
    let grpc = req
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/grpc"));
    if known || grpc {
        return next.run(req).await;
    }
    (StatusCode::NOT_FOUND, "not found\n").into_response()
}

/// Unary reads whose gRPC-web answers are gzip-compressed (whole answers, so never a stream).
const COMPRESSED_RPCS: [&str; 4] = [
    "/tasguard.v1.GuardService/GetMap",
    "/tasguard.v1.GuardService/GetScene",
    "/tasguard.v1.GuardService/GetAuditLog",
    "/tasguard.v1.GuardService/GetObstacles",
];

/// Largest answer compressed; a bigger one goes out as it is.
const MAX_COMPRESSED_BYTES: usize = 64 << 20;

/// Answers up to this size are compressed on the async worker (tens of microseconds); larger
/// ones (a fine map is megabytes, milliseconds of deflate) on the blocking pool, so they never
/// hold up the other connections on that worker.
const INLINE_COMPRESS_BYTES: usize = 64 << 10;

fn is_grpc_web(h: &HeaderMap) -> bool {
    h.get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/grpc-web"))
}

/// A fast gzip of an answer: inline when small, on the blocking pool when large.
async fn gzip_answer(bytes: Bytes) -> std::io::Result<Vec<u8>> {
    if bytes.len() <= INLINE_COMPRESS_BYTES {
        return gzip(&bytes, flate2::Compression::fast());
    }
    tokio::task::spawn_blocking(move || gzip(&bytes, flate2::Compression::fast()))
        .await
        .unwrap_or_else(|e| Err(std::io::Error::other(e)))
}

/// gzip over HTTP for the unary reads in [`COMPRESSED_RPCS`] (gRPC-web only: native gRPC
/// clients negotiate gRPC compression themselves).
async fn compress_reads(req: Request, next: Next) -> Response {
    let h = req.headers();
    let wanted = COMPRESSED_RPCS.contains(&req.uri().path()) && is_grpc_web(h) && accepts_gzip(h);
    let res = next.run(req).await;
    if !wanted || res.headers().contains_key(header::CONTENT_ENCODING) {
        return res;
    }
    let (mut parts, body) = res.into_parts();
    let bytes = match axum::body::to_bytes(body, MAX_COMPRESSED_BYTES).await {
        Ok(b) => b,
        Err(e) => {
            tracing::warn!(error = %e, "cannot read an answer to compress it");
            return (StatusCode::INTERNAL_SERVER_ERROR, "answer too large\n").into_response();
        }
    };
    let Ok(gz) = gzip_answer(bytes.clone()).await else {
        return Response::from_parts(parts, Body::from(bytes));
    };
    parts.headers.remove(header::CONTENT_LENGTH);
    parts
        .headers
        .insert(header::CONTENT_ENCODING, HeaderValue::from_static("gzip"));
    parts
        .headers
        .insert(header::VARY, HeaderValue::from_static("Accept-Encoding"));
    Response::from_parts(parts, Body::from(gz))
}

/// The gRPC routes plus the page (Host and Origin are checked before, by [`super::door`]).
pub fn with_console(routes: tonic::service::Routes) -> tonic::service::Routes {
    // Compress the page now, off the async workers, rather than on the first request.
    std::thread::spawn(prepared);
    let mut router = routes.into_axum_router();
    for (i, a) in ASSETS.iter().enumerate() {
        router = router.route(
            a.path,
            axum::routing::get(move |h: HeaderMap| async move { serve(i, &h) }),
        );
    }
    router
        .layer(axum::middleware::from_fn(compress_reads))
        .layer(axum::middleware::from_fn(not_found))
        .into()
}

/// The address to print for people: `http(s)://host:port/` (an unspecified listen address
/// is shown as localhost).
pub fn url(listen: std::net::SocketAddr, tls: bool) -> String {
    let scheme = if tls { "https" } else { "http" };
    let host = match listen.ip() {
        ip if ip.is_unspecified() => "localhost".to_string(),
        std::net::IpAddr::V6(ip) => format!("[{ip}]"),
        ip => ip.to_string(),
    };
    format!("{scheme}://{host}:{}/", listen.port())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gzip_negotiation() {
        let mut h = HeaderMap::new();
        assert!(!accepts_gzip(&h));
        h.insert(header::ACCEPT_ENCODING, "br, gzip;q=0.8".parse().unwrap());
        assert!(accepts_gzip(&h));
        h.insert(header::ACCEPT_ENCODING, "gzip;q=0, br".parse().unwrap());
        assert!(!accepts_gzip(&h));
    }

    /// Small answers (inline) and large ones (the blocking pool) decode to what went in.
    #[tokio::test]
    async fn answers_compress_on_either_side_of_the_threshold() {
        use std::io::Read;
        for n in [100, INLINE_COMPRESS_BYTES + 1, 3 << 20] {
            let plain: Vec<u8> = (0..n).map(|i| (i % 251) as u8 ^ (i / 4096) as u8).collect();
            let gz = gzip_answer(Bytes::from(plain.clone())).await.unwrap();
            let mut back = Vec::new();
            flate2::read::GzDecoder::new(&gz[..])
                .read_to_end(&mut back)
                .unwrap();
            assert_eq!(back, plain, "{n} bytes");
        }
    }

    #[test]
    fn static_assets_are_prepared_once_and_shared() {
        let (a, b) = (prepared(), prepared());
        assert!(std::ptr::eq(a, b));
        for (asset, p) in ASSETS.iter().zip(a) {
            let mut back = Vec::new();
            std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(&p.gzip[..]), &mut back)
                .unwrap();
            assert_eq!(back, asset.bytes, "{}", asset.path);
            // A response body clones the handle, not the bytes.
            assert_eq!(p.gzip.clone().as_ptr(), p.gzip.as_ptr());
        }
    }

    #[test]
    fn urls() {
        let u = |s: &str, tls| url(s.parse().unwrap(), tls);
        assert_eq!(u("127.0.0.1:50051", false), "http://127.0.0.1:50051/");
        assert_eq!(u("0.0.0.0:50051", true), "https://localhost:50051/");
        assert_eq!(u("[::1]:9", false), "http://[::1]:9/");
    }
}
