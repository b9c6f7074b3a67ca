//! The open connections and the rules that keep a silent crowd from locking the door.
//!
//! Every accepted connection has an entry in the [`Table`] until it closes. The entry knows
//! when the connection was accepted, whether a request has reached the services on it yet
//! ("spoken"), how many of its requests are open (a unary call until its answer is sent, a
//! stream until it ends), and when the last one ended. From that:
//!
//! - **First request** ([`Limits::first_request`], 10 s): a connection on which no request
//!   has arrived by then is closed: silent TCP, a bare HTTP/2 preface, HTTP/1.1 headers
//!   dripped byte by byte, a TLS handshake that never ends.
//! - **Idle** ([`Limits::idle`], 300 s): a connection with no open request, none ended and no
//!   byte received for that long is closed. Clients reconnect by themselves (grpcio, tonic
//!   and the console do) on their next call; no call is cut, because a connection with an
//!   open request is never idle, and one that received a byte in the last second is left
//!   alone (its next request is on its way).
//! - **Per peer** ([`Limits::per_peer`], 256): no peer address holds more. A new connection
//!   from a peer at its share closes that peer's oldest never-spoken, else its longest-idle
//!   connection; only when all of the peer's connections have open requests is the new one
//!   closed.
//! - **Cap** ([`Limits::max_connections`], 1,024): at the cap the same choice is made among
//!   all connections: the oldest never-spoken one, else the longest-idle, goes; the new one
//!   is refused only when every connection has an open request.
//!
//! Why eviction rather than refusal: refusing the newcomer lets whoever holds the slots keep
//! them, which is exactly the lock-out. All local clients (NICOS, `tasguard-ctl`, the
//! console, probes) share 127.0.0.1, and a local process may also send from any other
//! 127.x.y.z address, so a per-address limit alone can neither protect them nor stop a local
//! attacker. What keeps them in is that a new connection always gets a slot while any held
//! connection is silent or idle, and a slot can only be kept by using it (an open request).
//! What this does not cover: connections each holding an open stream (`WatchEvents`) are
//! never evicted; they count against the cap and the peer's share.

use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::os::fd::RawFd;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, Weak};
use std::time::{Duration, Instant};

/// The numbers of the door (settings keys in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Connections open at once (`max_connections`).
    pub max_connections: usize,
    /// Connections one peer address may hold (`max_connections_per_peer`).
    pub per_peer: usize,
    /// Time from accept to the first request (`first_request_timeout_s`).
    pub first_request: Duration,
    /// Time without open requests or received bytes before a connection closes
    /// (`idle_timeout_s`).
    pub idle: Duration,
}

pub const MAX_CONNECTIONS: usize = 1024;
pub const PER_PEER: usize = 256;
pub const FIRST_REQUEST: Duration = Duration::from_secs(10);
pub const IDLE: Duration = Duration::from_secs(300);
/// A connection that received a byte this recently is not closed as idle.
const RECENT_READ: Duration = Duration::from_secs(1);
/// How often the deadlines are looked at.
const SWEEP: Duration = Duration::from_millis(250);

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_connections: MAX_CONNECTIONS,
            per_peer: PER_PEER,
            first_request: FIRST_REQUEST,
            idle: IDLE,
        }
    }
}

/// One open connection.
#[derive(Debug)]
pub struct Conn {
    id: u64,
    peer: IpAddr,
    fd: RawFd,
    accepted_ms: u64,
    spoken: AtomicBool,
    open: AtomicUsize,
    /// Milliseconds since the table's epoch: the last request's end, the last byte read.
    last_done_ms: AtomicU64,
    last_read_ms: AtomicU64,
}

type Key = (SocketAddr, SocketAddr);

/// Why a connection was closed by the door.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Closed {
    NoFirstRequest,
    Idle,
    /// Made room for a new connection (the cap or the peer's share).
    Evicted,
}

/// All open connections of one listener.
#[derive(Debug)]
pub struct Table {
    epoch: Instant,
    limits: Limits,
    conns: Mutex<HashMap<Key, Arc<Conn>>>,
    next_id: AtomicU64,
    /// Closed by the door, by reason; refused newcomers.
    no_first_request: AtomicU64,
    idle: AtomicU64,
    evicted: AtomicU64,
    refused: AtomicU64,
}

impl Table {
    /// A table, with the task that enforces the deadlines (it ends with the table).
    pub fn new(limits: Limits) -> Arc<Table> {
        let t = Arc::new(Table {
            epoch: Instant::now(),
            limits: Limits {
                max_connections: limits.max_connections.max(1),
                per_peer: limits.per_peer.max(1),
                ..limits
            },
            conns: Mutex::new(HashMap::new()),
            next_id: AtomicU64::new(0),
            no_first_request: AtomicU64::new(0),
            idle: AtomicU64::new(0),
            evicted: AtomicU64::new(0),
            refused: AtomicU64::new(0),
        });
        tokio::spawn(sweeper(Arc::downgrade(&t)));
        t
    }

    pub fn limits(&self) -> Limits {
        self.limits
    }

    fn now_ms(&self) -> u64 {
        self.epoch.elapsed().as_millis() as u64
    }

    /// Open connections now.
    pub fn open(&self) -> usize {
        self.lock().len()
    }

    /// Counts: (closed without a first request, closed idle, evicted, refused).
    pub fn counts(&self) -> (u64, u64, u64, u64) {
        let l = |a: &AtomicU64| a.load(Ordering::Relaxed);
        (
            l(&self.no_first_request),
            l(&self.idle),
            l(&self.evicted),
            l(&self.refused),
        )
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<Key, Arc<Conn>>> {
        self.conns.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Takes a new connection (its socket `fd`, addresses `local` and `peer`), making room
    /// as the module says; `None` = refused (every candidate has open requests).
    pub fn admit(&self, fd: RawFd, local: SocketAddr, peer: SocketAddr) -> Option<Arc<Conn>> {
        let now = self.now_ms();
        let mut conns = self.lock();
        let ip = peer.ip();
        let of_peer = conns.values().filter(|c| c.peer == ip).count();
        if of_peer >= self.limits.per_peer && !self.evict_one(&mut conns, Some(ip)) {
            self.refused.fetch_add(1, Ordering::Relaxed);
            return None;
        }
        if conns.len() >= self.limits.max_connections && !self.evict_one(&mut conns, None) {
            self.refused.fetch_add(1, Ordering::Relaxed);
            return None;
        }
        let c = Arc::new(Conn {
            id: self.next_id.fetch_add(1, Ordering::Relaxed),
            peer: ip,
            fd,
            accepted_ms: now,
            spoken: AtomicBool::new(false),
            open: AtomicUsize::new(0),
            last_done_ms: AtomicU64::new(now),
            last_read_ms: AtomicU64::new(now),
        });
        conns.insert((local, peer), c.clone());
        Some(c)
    }

    /// Closes the best candidate (of `peer`, or of all): the oldest never-spoken, else the
    /// longest idle. False when every one has open requests.
    fn evict_one(&self, conns: &mut HashMap<Key, Arc<Conn>>, peer: Option<IpAddr>) -> bool {
        let rank = |c: &Conn| {
            if !c.spoken.load(Ordering::Relaxed) {
                Some((0, c.accepted_ms, c.id))
            } else if c.open.load(Ordering::Relaxed) == 0 {
                Some((1, c.last_done_ms.load(Ordering::Relaxed), c.id))
            } else {
                None
            }
        };
        let victim = conns
            .iter()
            .filter(|(_, c)| peer.is_none_or(|p| c.peer == p))
            .filter_map(|(k, c)| rank(c).map(|r| (r, *k)))
            .min_by_key(|(r, _)| *r)
            .map(|(_, k)| k);
        let Some(k) = victim else {
            return false;
        };
        self.close(conns, &k, Closed::Evicted);
        true
    }

    /// Shuts the socket down (the connection's task then sees it closed) and forgets it.
    fn close(&self, conns: &mut HashMap<Key, Arc<Conn>>, key: &Key, why: Closed) {
        let Some(c) = conns.remove(key) else {
            return;
        };
        // SAFETY: `c.fd` is the socket of a connection still in the table: its `Held` removes
        // the entry under this same lock before its socket is closed, so the descriptor is
        // open and still that socket. shutdown() only ends the TCP streams; the descriptor
        // stays owned by the `Held`, which closes it when the connection's task ends.
        unsafe {
            libc::shutdown(c.fd, libc::SHUT_RDWR);
        }
        let counter = match why {
            Closed::NoFirstRequest => &self.no_first_request,
            Closed::Idle => &self.idle,
            Closed::Evicted => &self.evicted,
        };
        let n = counter.fetch_add(1, Ordering::Relaxed) + 1;
        if n.is_power_of_two() {
            tracing::warn!(peer = %key.1, reason = ?why, count = n, "connection closed by the door");
        }
    }

    /// Forgets a connection that closed (its `Held` dropped).
    pub fn remove(&self, local: SocketAddr, peer: SocketAddr, id: u64) {
        let mut conns = self.lock();
        if conns.get(&(local, peer)).is_some_and(|c| c.id == id) {
            conns.remove(&(local, peer));
        }
    }

    /// The connection a request came on (by its addresses), if it is open.
    pub fn find(&self, local: SocketAddr, peer: SocketAddr) -> Option<Arc<Conn>> {
        self.lock().get(&(local, peer)).cloned()
    }

    /// Marks a request started on `c`; the guard ends it when dropped.
    pub fn busy(self: &Arc<Table>, c: Arc<Conn>) -> Busy {
        c.spoken.store(true, Ordering::Relaxed);
        c.open.fetch_add(1, Ordering::Relaxed);
        Busy {
            table: self.clone(),
            conn: c,
        }
    }

    /// Records bytes read on `c`.
    pub fn read(&self, c: &Conn) {
        c.last_read_ms.store(self.now_ms(), Ordering::Relaxed);
    }

    /// Closes connections past their deadlines.
    fn sweep(&self) {
        let now = self.now_ms();
        let first = self.limits.first_request.as_millis() as u64;
        let idle = self.limits.idle.as_millis() as u64;
        let recent = RECENT_READ.as_millis() as u64;
        let mut conns = self.lock();
        let due: Vec<(Key, Closed)> = conns
            .iter()
            .filter_map(|(k, c)| {
                if !c.spoken.load(Ordering::Relaxed) {
                    (now.saturating_sub(c.accepted_ms) >= first)
                        .then_some((*k, Closed::NoFirstRequest))
                } else {
                    let quiet = c.open.load(Ordering::Relaxed) == 0
                        && now.saturating_sub(c.last_done_ms.load(Ordering::Relaxed)) >= idle
                        && now.saturating_sub(c.last_read_ms.load(Ordering::Relaxed)) >= recent;
                    quiet.then_some((*k, Closed::Idle))
                }
            })
            .collect();
        for (k, why) in due {
            self.close(&mut conns, &k, why);
        }
    }
}

impl Conn {
    pub fn id(&self) -> u64 {
        self.id
    }
}

async fn sweeper(table: Weak<Table>) {
    let mut tick = tokio::time::interval(SWEEP);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tick.tick().await;
        match table.upgrade() {
            Some(t) => t.sweep(),
            None => return,
        }
    }
}

/// An open request on a connection; dropping it ends the request.
pub struct Busy {
    table: Arc<Table>,
    conn: Arc<Conn>,
}

impl Drop for Busy {
    fn drop(&mut self) {
        self.conn
            .last_done_ms
            .store(self.table.now_ms(), Ordering::Relaxed);
        self.conn.open.fetch_sub(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
#[path = "conns_tests.rs"]
mod tests;
