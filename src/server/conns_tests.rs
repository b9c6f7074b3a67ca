use super::*;
use std::os::fd::AsRawFd;
use tokio::io::AsyncReadExt;
use tokio::net::{TcpListener, TcpStream};

/// A connected pair on loopback: the server side (whose fd the table gets) and the client.
async fn pair(l: &TcpListener, from: &str) -> (TcpStream, TcpStream, SocketAddr, SocketAddr) {
    let sock = tokio::net::TcpSocket::new_v4().unwrap();
    sock.bind(format!("{from}:0").parse().unwrap()).unwrap();
    let client = sock.connect(l.local_addr().unwrap()).await.unwrap();
    let (server, peer) = l.accept().await.unwrap();
    let local = server.local_addr().unwrap();
    (server, client, local, peer)
}

async fn closed(c: &mut TcpStream) -> bool {
    let mut b = [0u8; 1];
    matches!(
        tokio::time::timeout(Duration::from_millis(500), c.read(&mut b)).await,
        Ok(Ok(0) | Err(_))
    )
}

fn limits(max: usize, per_peer: usize) -> Limits {
    Limits {
        max_connections: max,
        per_peer,
        first_request: Duration::from_secs(60),
        idle: Duration::from_secs(60),
    }
}

#[tokio::test]
async fn at_the_cap_the_oldest_never_spoken_goes_then_the_longest_idle() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let t = Table::new(limits(3, 3));
    let mut held = Vec::new();
    for _ in 0..3 {
        let (s, c, local, peer) = pair(&l, "127.0.0.1").await;
        let conn = t.admit(s.as_raw_fd(), local, peer).unwrap();
        held.push((s, c, conn, local, peer));
    }
    // 0 spoke and is idle, 1 has an open request, 2 never spoke.
    drop(t.busy(held[0].2.clone()));
    let _open = t.busy(held[1].2.clone());
    let (s3, _c3, l3, p3) = pair(&l, "127.0.0.1").await;
    let c3 = t.admit(s3.as_raw_fd(), l3, p3).unwrap();
    assert!(
        closed(&mut held[2].1).await,
        "the never-spoken one goes first"
    );
    assert_eq!(t.open(), 3);
    let _open3 = t.busy(c3);
    // Then the idle one, never the busy one.
    let (s4, _c4, l4, p4) = pair(&l, "127.0.0.1").await;
    t.admit(s4.as_raw_fd(), l4, p4).unwrap();
    assert!(closed(&mut held[0].1).await, "then the idle one");
    assert!(
        !closed(&mut held[1].1).await,
        "a connection with an open request stays"
    );
    assert_eq!((t.open(), t.counts().2), (3, 2));
}

#[tokio::test]
async fn all_busy_refuses_the_newcomer() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let t = Table::new(limits(2, 2));
    let mut keep = Vec::new();
    for _ in 0..2 {
        let (s, c, local, peer) = pair(&l, "127.0.0.1").await;
        let conn = t.admit(s.as_raw_fd(), local, peer).unwrap();
        keep.push((s, c, t.busy(conn)));
    }
    let (s, _c, local, peer) = pair(&l, "127.0.0.1").await;
    assert!(t.admit(s.as_raw_fd(), local, peer).is_none());
    assert_eq!(t.counts().3, 1);
}

#[tokio::test]
async fn one_peer_holds_at_most_its_share_and_evicts_its_own() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let t = Table::new(limits(10, 2));
    let mut a = Vec::new();
    for _ in 0..2 {
        let (s, c, local, peer) = pair(&l, "127.0.0.2").await;
        let conn = t.admit(s.as_raw_fd(), local, peer).unwrap();
        a.push((s, c, conn));
    }
    let (sb, mut cb, lb, pb) = pair(&l, "127.0.0.1").await;
    let _b = t.admit(sb.as_raw_fd(), lb, pb).unwrap();
    let (s, _c, local, peer) = pair(&l, "127.0.0.2").await;
    t.admit(s.as_raw_fd(), local, peer).unwrap();
    assert!(closed(&mut a[0].1).await, "the peer's own oldest goes");
    assert!(!closed(&mut cb).await, "the other peer's connection stays");
    assert_eq!(t.open(), 3);
}

#[tokio::test]
async fn deadlines_close_silent_then_idle_connections() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let t = Table::new(Limits {
        first_request: Duration::from_millis(300),
        idle: Duration::from_millis(1500),
        ..Limits::default()
    });
    let (s1, mut c1, l1, p1) = pair(&l, "127.0.0.1").await;
    let _k1 = t.admit(s1.as_raw_fd(), l1, p1).unwrap();
    let (s2, mut c2, l2, p2) = pair(&l, "127.0.0.1").await;
    let k2 = t.admit(s2.as_raw_fd(), l2, p2).unwrap();
    drop(t.busy(k2));
    tokio::time::sleep(Duration::from_millis(700)).await;
    assert!(
        closed(&mut c1).await,
        "no first request within its deadline"
    );
    assert!(
        !closed(&mut c2).await,
        "spoken and idle less than the idle time"
    );
    tokio::time::sleep(Duration::from_millis(1500)).await;
    assert!(closed(&mut c2).await, "idle past the idle time");
    assert_eq!(t.counts(), (1, 1, 0, 0));
}
