//! Accepted connections, at most [`MAX_CONNECTIONS`] open at once.
//!
//! Why: every open HTTP/2 connection holds its buffers and stream state (about 16 KiB idle,
//! measured: 3,000 idle connections took the daemon from 19 to 66 MiB). With the file limit of
//! a service (tens of thousands) an attacker could open enough of them to pass the 256 MiB
//! the unit and the StatefulSet allow, with no token. A connection beyond the cap is accepted
//! and closed at once (the client sees the connection closed, not a hang), and logged.
//!
//! TCP_NODELAY is set on every accepted socket: without it small responses wait for delayed
//! ACKs (~40 ms).

use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio_stream::Stream;
use tonic::transport::server::{Connected, TcpConnectInfo};

/// Connections open at once by default (about 16 MiB idle).
pub const MAX_CONNECTIONS: usize = 1024;
/// Pause after a failed accept (e.g. out of file descriptors) before the next one.
const ACCEPT_BACKOFF: Duration = Duration::from_millis(50);

/// The listener's connections, each holding one of the slots while it is open.
pub struct Capped {
    listener: TcpListener,
    slots: Arc<Semaphore>,
    max: usize,
    refused: u64,
    backoff: Option<Pin<Box<tokio::time::Sleep>>>,
}

impl Capped {
    pub fn new(listener: TcpListener, max: usize) -> Capped {
        let max = max.max(1);
        Capped {
            listener,
            slots: Arc::new(Semaphore::new(max)),
            max,
            refused: 0,
            backoff: None,
        }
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
            let Ok(slot) = this.slots.clone().try_acquire_owned() else {
                this.refused += 1;
                if this.refused.is_power_of_two() {
                    tracing::warn!(%peer, max = this.max, refused = this.refused,
                        "connection closed: too many connections open");
                }
                drop(io);
                continue;
            };
            if let Err(e) = io.set_nodelay(true) {
                tracing::debug!(error = %e, "TCP_NODELAY");
            }
            return Poll::Ready(Some(Ok(Held { io, _slot: slot })));
        }
    }
}

/// An accepted connection and its slot (released when the connection is dropped).
pub struct Held {
    io: TcpStream,
    _slot: OwnedSemaphorePermit,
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
        Pin::new(&mut self.get_mut().io).poll_read(cx, buf)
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
