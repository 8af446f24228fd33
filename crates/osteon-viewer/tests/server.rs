//! The server as an attacker and a careless client see it: raw HTTP over loopback.
//! Path traversal, absolute paths, foreign Host headers (DNS rebinding), oversized and
//! broken uploads, garbage bytes: each refused, and the server still answers after.

use osteon_viewer::{Loaded, Options, Viewer};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::time::Duration;

fn robot_bvh() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("osteon-viewer-server-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("robot.bvh");
    osteon::io::bvh::write_bvh(&path, &osteon::builtin::robot()).unwrap();
    path
}

fn viewer(max_upload: usize) -> Viewer {
    let v = Viewer::start(
        &[robot_bvh()],
        &Options {
            max_upload,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(matches!(v.wait_loaded()[0], Loaded::Ready { .. }));
    v
}

/// Sends raw bytes, returns (status, body).
fn raw(v: &Viewer, request: &[u8]) -> (u16, String) {
    let mut s = TcpStream::connect(v.addr()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    s.write_all(request).unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_string();
    (status, body)
}

fn get(v: &Viewer, path: &str, host: &str) -> (u16, String) {
    raw(
        v,
        format!("GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
}

fn host(v: &Viewer) -> String {
    format!("127.0.0.1:{}", v.addr().port())
}

#[test]
fn serves_its_page_and_scenes() {
    let v = viewer(1 << 20);
    let (status, body) = get(&v, "/", &host(&v));
    assert_eq!(status, 200);
    assert!(body.contains("osteon viewer"));
    let (status, body) = get(&v, "/api/scenes", &format!("localhost:{}", v.addr().port()));
    assert_eq!(status, 200);
    assert!(
        body.contains("robot.bvh") && body.contains("ready"),
        "{body}"
    );
    assert_eq!(get(&v, "/vendor/three.module.min.js", &host(&v)).0, 200);
}

#[test]
fn refuses_paths_that_climb_and_files_that_are_not_its_own() {
    let v = viewer(1 << 20);
    let h = host(&v);
    for path in [
        "/../Cargo.toml",
        "/../../../../etc/passwd",
        "/vendor/../../Cargo.toml",
        "/%2e%2e/Cargo.toml",
        "/%2E%2E%2F%2E%2E%2Fetc%2Fpasswd",
        "//etc/passwd",
        "/..%5c..%5cCargo.toml",
    ] {
        let (status, body) = get(&v, path, &h);
        assert!(status == 400 || status == 404, "{path}: {status}");
        assert!(
            !body.contains("[package]") && !body.contains("root:"),
            "{path}: {body}"
        );
    }
    for path in [
        "/etc/passwd",
        "/Cargo.toml",
        "/src/main.js",
        "/node_modules/three/package.json",
    ] {
        assert_eq!(get(&v, path, &h).0, 404, "{path}");
    }
    // Scene routes take numbers only.
    assert_eq!(get(&v, "/api/scene/..%2f..%2fetc", &h).0, 400);
    assert_eq!(get(&v, "/api/scene/7", &h).0, 404);
    assert_eq!(get(&v, "/api/scene/0/clip/9", &h).0, 404);
    assert_eq!(get(&v, "/api/scene/0/clip/0/joint/999", &h).0, 404);
    assert_eq!(
        get(&v, "/api/scene/0/clip/0/skinned/0?method=magic", &h).0,
        400
    );
    // The files it was given are served as scenes, never by path.
    assert_eq!(get(&v, "/robot.bvh", &h).0, 404);
}

#[test]
fn refuses_foreign_host_headers() {
    let v = viewer(1 << 20);
    let port = v.addr().port();
    for host in [
        "evil.example".to_string(),
        format!("evil.example:{port}"),
        format!("127.0.0.1:{}", port.wrapping_add(1)),
        "127.0.0.1".to_string(),
        format!("192.168.1.2:{port}"),
    ] {
        let (status, _) = get(&v, "/api/scenes", &host);
        assert_eq!(status, 403, "{host}");
    }
    let (status, _) = raw(&v, b"GET / HTTP/1.1\r\nConnection: close\r\n\r\n");
    assert_eq!(status, 400, "no Host header");
    // An absolute-form request naming another host.
    let (status, _) = raw(
        &v,
        b"GET http://evil.example/ HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(status, 403);
    assert_eq!(get(&v, "/", &format!("[::1]:{port}")).0, 200);
}

fn post(v: &Viewer, path: &str, body: &[u8]) -> (u16, String) {
    let mut req = format!(
        "POST {path} HTTP/1.1\r\nHost: {}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        host(v),
        body.len()
    )
    .into_bytes();
    req.extend_from_slice(body);
    raw(v, &req)
}

#[test]
fn uploads_are_limited_checked_and_never_fatal() {
    let v = viewer(1 << 16);
    let (status, body) = post(&v, "/api/upload?name=big.bvh", &vec![b'x'; 1 << 17]);
    assert_eq!(status, 413, "{body}");
    let (status, body) = post(
        &v,
        "/api/upload?name=../../bad.bvh",
        b"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n",
    );
    assert_eq!(status, 422);
    assert!(
        body.contains("bad.bvh:4:") && !body.contains(".."),
        "{body}"
    );
    let (status, body) = post(
        &v,
        "/api/upload?name=x.glb",
        b"glTF\x02\0\0\0\xff\xff\xff\xff",
    );
    assert_eq!(status, 422, "{body}");
    let robot = std::fs::read(robot_bvh()).unwrap();
    let (status, body) = post(&v, "/api/upload?name=again.bvh", &robot);
    assert_eq!(status, 200, "{body}");
    assert!(body.contains("\"id\":1"), "{body}");
    // No screenshot was asked for: the page cannot post one.
    assert_eq!(post(&v, "/api/screenshot", b"\x89PNG\r\n\x1a\n....").0, 404);
    // Garbage on the wire, then a normal request.
    let (status, _) = raw(&v, b"\x00\x01\x02 nonsense\r\n\r\n");
    assert_eq!(status, 400);
    // A request cut short: the client goes away.
    let mut s = TcpStream::connect(v.addr()).unwrap();
    s.write_all(b"GET / HT").unwrap();
    drop(s);
    assert_eq!(get(&v, "/api/scenes", &host(&v)).0, 200);
}

#[test]
fn a_file_that_fails_is_an_error_in_the_page_not_a_dead_server() {
    let dir = std::env::temp_dir().join(format!("osteon-viewer-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT A\n{\n OFFSET 1 2\n}\n").unwrap();
    let v = Viewer::start(&[bad, robot_bvh()], &Options::default()).unwrap();
    let loaded = v.wait_loaded();
    match &loaded[0] {
        Loaded::Failed { error, .. } => assert!(error.contains("broken.bvh:"), "{error}"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(loaded[1], Loaded::Ready { .. }));
    let (status, body) = get(&v, "/api/scenes", &host(&v));
    assert_eq!(status, 200);
    assert!(
        body.contains("\"status\":\"error\"") && body.contains("broken.bvh:5:"),
        "{body}"
    );
    assert_eq!(get(&v, "/api/scene/0", &host(&v)).0, 422);
    assert_eq!(get(&v, "/api/scene/1", &host(&v)).0, 200);
}

#[test]
fn a_clip_comes_whole_or_by_a_range_of_frames() {
    let v = viewer(1 << 20);
    let h = host(&v);
    let length = |path: &str| {
        let mut s = TcpStream::connect(v.addr()).unwrap();
        write!(
            s,
            "GET {path} HTTP/1.1\r\nHost: {h}\r\nConnection: close\r\n\r\n"
        )
        .unwrap();
        let mut out = Vec::new();
        s.read_to_end(&mut out).unwrap();
        let head = String::from_utf8_lossy(&out).to_ascii_lowercase();
        let status: u16 = head.split(' ').nth(1).unwrap().parse().unwrap();
        let len = head
            .lines()
            .find_map(|l| l.strip_prefix("content-length: "))
            .map(|n| n.trim().parse::<usize>().unwrap());
        (status, len)
    };
    // A frame is 3 floats a joint of positions and 4 floats a texel of palette, then
    // (when the scene has them) an amplitude a wrinkle and 3 floats a control point
    // of the lattice.
    let meta: serde_json::Value = serde_json::from_str(&get(&v, "/api/scene/0", &h).1).unwrap();
    let joints = meta["joints"].as_array().unwrap().len();
    let frames = meta["clips"][0]["frames"].as_u64().unwrap() as usize;
    let texels = meta["clips"][0]["texels"].as_u64().unwrap() as usize;
    let wrinkles = meta["mesh"]["wrinkles"].as_u64().unwrap_or(0) as usize;
    let control: usize = meta["mesh"]["lattice"]["divisions"]
        .as_array()
        .map_or(0, |d| {
            d.iter().map(|x| x.as_u64().unwrap() as usize + 1).product()
        });
    let frame = 4 * (joints * (3 + 4 * texels) + wrinkles + 3 * control);
    assert_eq!(length("/api/scene/0/clip/0"), (200, Some(frames * frame)));
    assert_eq!(
        length("/api/scene/0/clip/0?from=0&count=1"),
        (200, Some(frame))
    );
    assert_eq!(
        length(&format!("/api/scene/0/clip/0?from={}&count=2", frames - 2)),
        (200, Some(2 * frame))
    );
    for bad in [
        "from=0",
        "count=3",
        "from=0&count=0",
        &format!("from={frames}&count=1"),
        "from=18446744073709551615&count=2",
    ] {
        assert_eq!(
            length(&format!("/api/scene/0/clip/0?{bad}")).0,
            400,
            "{bad}"
        );
    }
}
