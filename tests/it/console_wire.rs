//! The console's answers on the wire: the map (and the other unary reads the page makes) is
//! gzip-compressed over HTTP for gRPC-web when the browser accepts gzip, and decodes to the
//! same message native gRPC returns; other calls and requests without gzip stay as they are.
//! The real server on 127.0.0.1:0, spoken to over HTTP/1.1 by hand as a browser would.

use std::io::Read;

use tasguard::api::pb;

use crate::console_e2e::{client, header, http1, start};

/// The first message of a gRPC-web answer body and the trailer frame's text.
fn unframe<M: prost::Message + Default>(body: &[u8]) -> (M, String) {
    assert_eq!(body[0], 0, "a data frame first");
    let n = u32::from_be_bytes(body[1..5].try_into().unwrap()) as usize;
    let msg = M::decode(&body[5..5 + n]).unwrap();
    let rest = &body[5 + n..];
    assert_eq!(rest[0], 0x80, "then the trailer frame");
    (
        msg,
        String::from_utf8_lossy(&rest[5..]).to_ascii_lowercase(),
    )
}

const WEB: &str = "Content-Type: application/grpc-web+proto\r\nX-Grpc-Web: 1";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn map_is_gzipped_for_grpc_web_and_equals_the_native_answer() {
    let d = start().await;
    let native = client(&d)
        .await
        .get_map(pb::GetMapRequest {})
        .await
        .unwrap()
        .into_inner();
    let empty = [0u8, 0, 0, 0, 0];
    let call = format!("POST /tasguard.v1.GuardService/GetMap HTTP/1.1\r\n{WEB}");

    let (st, h, plain) = http1(d.addr, &call, &empty).await;
    assert_eq!((st, header(&h, "content-encoding")), (200, None));
    let (m, trailer): (pb::GetMapResponse, _) = unframe(&plain);
    assert_eq!(m, native);
    assert!(trailer.contains("grpc-status:0"), "{trailer}");

    let (st, h, gz) = http1(
        d.addr,
        &format!("{call}\r\nAccept-Encoding: gzip, br"),
        &empty,
    )
    .await;
    assert_eq!((st, header(&h, "content-encoding")), (200, Some("gzip")));
    assert_eq!(
        header(&h, "content-type"),
        Some("application/grpc-web+proto")
    );
    let mut body = Vec::new();
    flate2::read::GzDecoder::new(&gz[..])
        .read_to_end(&mut body)
        .unwrap();
    assert_eq!(body, plain, "the same answer, compressed");
    // (The test's 2° map is small; the page's 0.5° map shrinks more, see tests/web.)
    assert!(
        gz.len() < plain.len(),
        "{} -> {} bytes",
        plain.len(),
        gz.len()
    );

    // A call not in the list (GetStatus) is not buffered or compressed.
    let (st, h, _) = http1(
        d.addr,
        &format!(
            "POST /tasguard.v1.GuardService/GetStatus HTTP/1.1\r\n{WEB}\r\nAccept-Encoding: gzip"
        ),
        &empty,
    )
    .await;
    assert_eq!((st, header(&h, "content-encoding")), (200, None));
}
