//! Accepted connections, at most [`MAX_CONNECTIONS`] open at once, each in the
//! [`conns::Table`] (which closes silent and idle ones and makes room at the cap), and the
//! layer that tells the table when requests start and end on a connection ([`TrackLayer`]).
//!
//! Why a cap: every open HTTP/2 connection holds its buffers and stream state (about 16 KiB
//! idle, measured: 3,000 idle connections took the daemon from 19 to 66 MiB). With the file
//! limit of a service (tens of thousands) an attacker could open enough of them to pass the
//! 256 MiB the unit and the StatefulSet allow, with no token. A connection the table refuses
//! is accepted and closed at once (the client sees the connection closed, not a hang).
//!
//! TCP_NODELAY is set on every accepted socket: without it small responses wait for delayed
//! ACKs (~40 ms).

use std::future::Future;
use std::io;
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;

use std::os::fd::AsRawFd;

use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio_stream::Stream;
use tonic::transport::server::{Connected, TcpConnectInfo};

use super::conns::{self, Conn, Limits, Table};

/// Connections open at once by default (about 16 MiB idle).
pub const MAX_CONNECTIONS: usize = conns::MAX_CONNECTIONS;
/// Pause after a failed accept (e.g. out of file descriptors) before the next one.
const ACCEPT_BACKOFF: Duration = Duration::from_millis(50);

/// The listener's connections, each holding one of the slots while it is open.
pub struct Capped {
    listener: TcpListener,
    table: Arc<Table>,
    refused: u64,
    backoff: Option<Pin<Box<tokio::time::Sleep>>>,
}

impl Capped {
    /// The listener's connections under `limits` (needs a Tokio runtime: the table's
    /// deadlines run on it).
    pub fn new(listener: TcpListener, limits: Limits) -> Capped {
        Capped {
            listener,
            table: Table::new(limits),
            refused: 0,
            backoff: None,
        }
    }

    /// The table, for [`TrackLayer`].
    pub fn table(&self) -> Arc<Table> {
        self.table.clone()
    }
}

impl Stream for Capped {
    type Item = io::Result<Held>;

    fn poll_next(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Self::Item>> {
        let this = self.get_mut();
        loop {
            if let Some(b) = &mut this.backoff {
                if b.as_mut().poll(cx).is_pending() {
                    return Poll::Pending;
                }
                this.backoff = None;
            }
            let (io, peer) = match this.listener.poll_accept(cx) {
                Poll::Pending => return Poll::Pending,
                Poll::Ready(Ok(accepted)) => accepted,
                Poll::Ready(Err(e)) => {
                    tracing::warn!(error = %e, "accepting a connection failed");
                    this.backoff = Some(Box::pin(tokio::time::sleep(ACCEPT_BACKOFF)));
                    continue;
                }
            };
            let Ok(local) = io.local_addr() else {
                continue;
            };
            let Some(conn) = this.table.admit(io.as_raw_fd(), local, peer) else {
                this.refused += 1;
                if this.refused.is_power_of_two() {
                    let l = this.table.limits();
                    tracing::warn!(%peer, max = l.max_connections, per_peer = l.per_peer,
                        refused = this.refused,
                        "connection closed: too many connections open, all of them busy");
                }
                drop(io);
                continue;
            };
            if let Err(e) = io.set_nodelay(true) {
                tracing::debug!(error = %e, "TCP_NODELAY");
            }
            return Poll::Ready(Some(Ok(Held {
                io,
                local,
                peer,
                conn,
                table: this.table.clone(),
            })));
        }
    }
}

/// An accepted connection and its entry in the table (removed when the connection is
/// dropped, before its socket is closed).
pub struct Held {
    io: TcpStream,
    local: SocketAddr,
    peer: SocketAddr,
    conn: Arc<Conn>,
    table: Arc<Table>,
}

impl Drop for Held {
    fn drop(&mut self) {
        self.table.remove(self.local, self.peer, self.conn.id());
    }
}

impl Connected for Held {
    type ConnectInfo = TcpConnectInfo;
    fn connect_info(&self) -> TcpConnectInfo {
        self.io.connect_info()
    }
}

impl AsyncRead for Held {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let before = buf.filled().len();
        let r = Pin::new(&mut this.io).poll_read(cx, buf);
        if buf.filled().len() > before {
            this.table.read(&this.conn);
        }
        r
    }
}

impl AsyncWrite for Held {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write(cx, buf)
    }
    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write_vectored(cx, bufs)
    }
    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }
    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_flush(cx)
    }
    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_shutdown(cx)
    }
}

/// Tells the table when each request starts and ends on its connection (found by the
/// addresses tonic puts in the request's extensions); outermost, so a request counts as open
/// until its whole answer (or stream) is sent or dropped.
#[derive(Clone)]
pub struct TrackLayer(pub Arc<Table>);

impl<S> tower::Layer<S> for TrackLayer {
    type Service = Track<S>;
    fn layer(&self, inner: S) -> Self::Service {
        Track {
            inner,
            table: self.0.clone(),
        }
    }
}

#[derive(Clone)]
pub struct Track<S> {
    inner: S,
    table: Arc<Table>,
}

fn addresses<B>(req: &http::Request<B>) -> Option<(SocketAddr, SocketAddr)> {
    let e = req.extensions();
    let tcp = e.get::<TcpConnectInfo>().cloned().or_else(|| {
        e.get::<tonic::transport::server::TlsConnectInfo<TcpConnectInfo>>()
            .map(|t| t.get_ref().clone())
    })?;
    Some((tcp.local_addr()?, tcp.remote_addr()?))
}

impl<S, B, RB> tower::Service<http::Request<B>> for Track<S>
where
    S: tower::Service<http::Request<B>, Response = http::Response<RB>>,
    S::Future: Send + 'static,
    RB: http_body::Body + Unpin,
{
    type Response = http::Response<Tracked<RB>>;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<Self::Response, S::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), S::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, req: http::Request<B>) -> Self::Future {
        let busy = addresses(&req)
            .and_then(|(l, p)| self.table.find(l, p))
            .map(|c| self.table.busy(c));
        let fut = self.inner.call(req);
        Box::pin(async move {
            let res = fut.await?;
            Ok(res.map(|inner| Tracked { inner, _busy: busy }))
        })
    }
}

/// An answer's body that keeps its request open until it is sent or dropped.
pub struct Tracked<B> {
    inner: B,
    _busy: Option<conns::Busy>,
}

impl<B: http_body::Body + Unpin> http_body::Body for Tracked<B> {
    type Data = B::Data;
    type Error = B::Error;
    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<B::Data>, B::Error>>> {
        Pin::new(&mut self.get_mut().inner).poll_frame(cx)
    }
    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }
    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}
