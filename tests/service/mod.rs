//! Service tests: the real server (real engine, real SQLite in a temp dir) on 127.0.0.1:0,
//! driven over real TCP with a small HTTP/1.1 client and tokio-tungstenite.

mod api;
mod openapi;
mod restart;
mod stream;

use std::time::{Duration, Instant};

use meniscus::service::{self, Config, Server};
use serde_json::Value;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// A server in a temp data directory.
pub struct TestServer {
    pub server: Server,
    pub dir: tempfile::TempDir,
}

/// The configuration of test servers: small limits, fast streaming.
pub fn test_config(dir: &std::path::Path) -> Config {
    Config {
        addr: "127.0.0.1:0".parse().expect("addr"),
        data_dir: dir.to_path_buf(),
        workers: 1,
        threads_per_job: 1,
        stream_fps: 500.0,
        checkpoint_every: 20,
        ..Config::default()
    }
}

impl TestServer {
    pub async fn start() -> TestServer {
        Self::start_with(|_| {}).await
    }

    pub async fn start_with(tweak: impl FnOnce(&mut Config)) -> TestServer {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut c = test_config(dir.path());
        tweak(&mut c);
        let server = service::start(c).await.expect("server starts");
        TestServer { server, dir }
    }

    pub fn addr(&self) -> std::net::SocketAddr {
        self.server.addr
    }

    pub async fn req(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: &[u8],
    ) -> Resp {
        request(self.addr(), method, path, headers, body).await
    }

    pub async fn get(&self, path: &str) -> Resp {
        self.req("GET", path, &[], b"").await
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> Resp {
        let b = serde_json::to_vec(body).expect("json");
        self.req("POST", path, &[("content-type", "application/json")], &b)
            .await
    }

    /// Submit and return the id (asserting 201).
    pub async fn submit(&self, body: Value) -> String {
        let r = self.post_json("/api/v1/jobs", &body).await;
        assert_eq!(r.status, 201, "submit: {}", r.text());
        let v = r.json();
        assert_eq!(v["status"], "queued");
        v["id"].as_str().expect("id").to_string()
    }

    pub async fn job(&self, id: &str) -> Value {
        let r = self.get(&format!("/api/v1/jobs/{id}")).await;
        assert_eq!(r.status, 200, "{}", r.text());
        r.json()
    }

    /// Poll until the job is finished.
    pub async fn wait_finished(&self, id: &str, limit: Duration) -> Value {
        let t0 = Instant::now();
        loop {
            let j = self.job(id).await;
            let s = j["status"].as_str().unwrap_or("");
            if !matches!(s, "queued" | "running") {
                return j;
            }
            assert!(t0.elapsed() < limit, "job {id} still {s} after {limit:?}");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// Poll until `f` holds for the job.
    pub async fn wait_for(&self, id: &str, limit: Duration, f: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        loop {
            let j = self.job(id).await;
            if f(&j) {
                return j;
            }
            assert!(
                t0.elapsed() < limit,
                "condition on job {id} not met after {limit:?}: {j}"
            );
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
}

/// A tiny one-phase scene: hydrostatic tank, 11 outputs, 10 steps.
pub fn tiny() -> Value {
    serde_json::json!({"preset": "hydrostatic", "params": {"resolution": 10, "end": 0.05}})
}

/// A job of a few hundred steps (about 1-3 s): Taylor-Green at resolution 16.
pub fn long(end_decay: f64) -> Value {
    serde_json::json!({"preset": "taylor-green", "params": {"resolution": 16, "end_decay": end_decay}})
}

/// An HTTP response.
pub struct Resp {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Resp {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", self.text()))
    }
    /// A JSON error body with an `error` string.
    pub fn error(&self) -> String {
        let v = self.json();
        v["error"]
            .as_str()
            .unwrap_or_else(|| panic!("no error field: {v}"))
            .to_string()
    }
}

/// One HTTP/1.1 request over a fresh connection (`Connection: close`).
pub async fn request(
    addr: std::net::SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> Resp {
    let mut s = TcpStream::connect(addr).await.expect("connect");
    let mut head = format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
    let has_len = headers
        .iter()
        .any(|(k, _)| k.eq_ignore_ascii_case("content-length"));
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    if !has_len && (!body.is_empty() || method == "POST") {
        head.push_str(&format!("Content-Length: {}\r\n", body.len()));
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes()).await.expect("write head");
    // The server may answer (413) before reading the whole body: a failed write is fine.
    let _ = s.write_all(body).await;
    let mut raw = Vec::new();
    let _ = tokio::time::timeout(Duration::from_secs(30), s.read_to_end(&mut raw))
        .await
        .expect("response within 30 s");
    parse_response(&raw)
}

fn parse_response(raw: &[u8]) -> Resp {
    let end = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no header end in {:?}", String::from_utf8_lossy(raw)));
    let head = String::from_utf8_lossy(&raw[..end]).into_owned();
    let mut lines = head.split("\r\n");
    let status_line = lines.next().expect("status line");
    let status: u16 = status_line
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .expect("status code");
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let mut body = raw[end + 4..].to_vec();
    let chunked = headers
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("transfer-encoding") && v.contains("chunked"));
    if chunked {
        let mut out = Vec::new();
        let mut rest = &body[..];
        while let Some(p) = rest.windows(2).position(|w| w == b"\r\n") {
            let n =
                usize::from_str_radix(String::from_utf8_lossy(&rest[..p]).trim(), 16).unwrap_or(0);
            if n == 0 {
                break;
            }
            out.extend_from_slice(&rest[p + 2..p + 2 + n]);
            rest = &rest[p + 2 + n + 2..];
        }
        body = out;
    }
    Resp {
        status,
        headers,
        body,
    }
}
