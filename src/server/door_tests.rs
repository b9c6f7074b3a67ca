use super::*;

fn door(listen: &str, tls: bool, names: &[&str]) -> Door {
    let names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    Door::new(listen.parse().unwrap(), tls, &names).unwrap()
}

fn req(version: http::Version, headers: &[(&str, &str)]) -> Request<()> {
    let mut b = Request::builder()
        .version(version)
        .uri("/tasguard.v1.GuardService/UpdateObstacles");
    for (k, v) in headers {
        b = b.header(*k, *v);
    }
    b.body(()).unwrap()
}

#[test]
fn built_in_names_carry_the_listen_port() {
    let d = door("127.0.0.1:50051", false, &[]);
    for ok in [
        "127.0.0.1:50051",
        "localhost:50051",
        "LOCALHOST:50051",
        "[::1]:50051",
    ] {
        assert_eq!(d.check_host(ok), Ok(()), "{ok}");
    }
    for bad in [
        "evil.example:50051",
        "127.0.0.1:50052",
        "localhost",
        "127.0.0.2:50051",
        "localhost.evil.example:50051",
        "",
        "a b:50051",
        "[::1:50051",
    ] {
        assert!(d.check_host(bad).is_err(), "{bad}");
    }
}

#[test]
fn an_unspecified_listen_address_allows_ip_literals_on_its_port_only() {
    let d = door("0.0.0.0:9000", false, &[]);
    assert_eq!(d.check_host("10.1.2.3:9000"), Ok(()));
    assert_eq!(d.check_host("[fe80::1]:9000"), Ok(()));
    assert!(d.check_host("10.1.2.3:9001").is_err());
    assert!(d.check_host("guard.example:9000").is_err());
}

#[test]
fn configured_names_with_and_without_port_and_scheme() {
    let d = door(
        "127.0.0.1:50051",
        false,
        &["Guard.example", "lab:8443", "https://proxy.example"],
    );
    assert_eq!(d.check_host("guard.example:50051"), Ok(()));
    assert_eq!(d.check_host("guard.example"), Ok(()));
    assert_eq!(d.check_host("lab:8443"), Ok(()));
    assert!(d.check_host("lab:8444").is_err());
    assert_eq!(d.check_host("proxy.example"), Ok(()));
    let o = |v: &str| {
        let mut h = HeaderMap::new();
        h.insert(header::ORIGIN, v.parse().unwrap());
        d.check_origin(&h)
    };
    assert_eq!(o("http://guard.example:50051"), Ok(()));
    assert!(o("https://guard.example:50051").is_err());
    assert_eq!(o("https://proxy.example"), Ok(()));
    assert!(o("http://proxy.example").is_err());
    assert!(Door::new("127.0.0.1:1".parse().unwrap(), false, &["*.example".into()]).is_err());
    assert!(Door::new("127.0.0.1:1".parse().unwrap(), false, &["ftp://x".into()]).is_err());
}

#[test]
fn origin_is_one_allowed_value_with_the_listeners_scheme() {
    let d = door("127.0.0.1:50051", false, &[]);
    let check = |vals: &[&str]| {
        let mut h = HeaderMap::new();
        for v in vals {
            h.append(header::ORIGIN, v.parse().unwrap());
        }
        d.check_origin(&h)
    };
    assert_eq!(check(&[]), Ok(()));
    assert_eq!(check(&["http://127.0.0.1:50051"]), Ok(()));
    assert_eq!(check(&["http://localhost:50051"]), Ok(()));
    let https = check(&["https://127.0.0.1:50051"]).unwrap_err();
    assert!(https.contains("speaks http"), "{https}");
    for bad in [
        "null",
        "http://evil.example:50051",
        "http://127.0.0.1:50051/x",
        "http://127.0.0.1",
        "http://user@127.0.0.1:50051",
        "file://127.0.0.1:50051",
    ] {
        assert!(check(&[bad]).is_err(), "{bad}");
    }
    let two = check(&["http://127.0.0.1:50051", "http://127.0.0.1:50051"]).unwrap_err();
    assert!(two.contains("more than one"), "{two}");
    let tls = door("127.0.0.1:50051", true, &[]);
    let mut h = HeaderMap::new();
    h.insert(header::ORIGIN, "https://localhost:50051".parse().unwrap());
    assert_eq!(tls.check_origin(&h), Ok(()));
}

#[test]
fn native_grpc_over_http2_passes_browser_shaped_requests_are_checked() {
    let d = door("127.0.0.1:50051", false, &[]);
    let v2 = http::Version::HTTP_2;
    let v11 = http::Version::HTTP_11;
    let grpc = ("content-type", "application/grpc");
    let web = ("content-type", "application/grpc-web+proto");
    let evil = ("host", "evil.example:50051");
    // NICOS dialling the daemon by any name over HTTP/2.
    assert_eq!(d.check(&req(v2, &[grpc, evil])), None);
    // The rebinding request: foreign Host with the matching Origin.
    let rebind = [web, evil, ("origin", "http://evil.example:50051")];
    assert!(d.check(&req(v11, &rebind)).is_some());
    assert!(d.check(&req(v2, &rebind)).is_some());
    // Native gRPC content type but an Origin (a browser): checked.
    assert!(d
        .check(&req(
            v2,
            &[grpc, evil, ("origin", "http://evil.example:50051")]
        ))
        .is_some());
    // HTTP/1.1 with a foreign Host, with no Host, with two.
    assert!(d.check(&req(v11, &[evil])).is_some());
    assert!(d.check(&req(v11, &[])).is_some());
    let two = req(
        v11,
        &[("host", "127.0.0.1:50051"), ("host", "127.0.0.1:50051")],
    );
    assert!(d.check(&two).is_some());
    assert_eq!(
        d.check(&req(v11, &[web, ("host", "127.0.0.1:50051")])),
        None
    );
}

#[test]
fn a_refusal_is_403_with_the_reason() {
    let r: Response<String> = refusal("Host 'x' is not one of this daemon's names");
    assert_eq!(r.status(), StatusCode::FORBIDDEN);
    assert!(r.headers()["grpc-message"]
        .to_str()
        .unwrap()
        .starts_with("Host 'x'"));
}
