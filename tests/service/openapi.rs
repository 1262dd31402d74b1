//! `api/openapi.yaml` against the router: every route documented, every documented route exists.

use std::collections::BTreeSet;

use axum::body::Body;
use axum::http::Request;
use meniscus::service::ROUTES;
use tower::ServiceExt;

/// (METHOD, path) pairs of the `paths:` section (a small reader for this file's layout: paths
/// indented by two spaces, methods by four).
fn documented() -> BTreeSet<(String, String)> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/api/openapi.yaml"))
        .expect("api/openapi.yaml");
    let mut out = BTreeSet::new();
    let mut in_paths = false;
    let mut path: Option<String> = None;
    for line in text.lines() {
        if !line.starts_with(' ') && !line.trim().is_empty() {
            in_paths = line.trim_end() == "paths:";
            continue;
        }
        if !in_paths {
            continue;
        }
        if let Some(p) = line.strip_prefix("  ").filter(|l| !l.starts_with(' ')) {
            path = Some(
                p.trim_end()
                    .trim_end_matches(':')
                    .trim_matches(|c| c == '"' || c == '\'')
                    .to_string(),
            );
        } else if let Some(m) = line.strip_prefix("    ").filter(|l| !l.starts_with(' ')) {
            let m = m.trim_end().trim_end_matches(':');
            if ["get", "post", "put", "delete", "patch"].contains(&m) {
                out.insert((
                    m.to_uppercase(),
                    path.clone().expect("a method under a path"),
                ));
            }
        }
    }
    out
}

#[test]
fn every_route_is_documented_and_every_documented_route_exists() {
    let doc = documented();
    assert!(doc.len() >= 10, "{doc:?}");
    let code: BTreeSet<(String, String)> = ROUTES
        .iter()
        .map(|r| (r.method.to_string(), r.path.to_string()))
        .collect();
    let undocumented: Vec<_> = code.difference(&doc).collect();
    let missing: Vec<_> = doc.difference(&code).collect();
    assert!(
        undocumented.is_empty(),
        "routes missing from api/openapi.yaml: {undocumented:?}"
    );
    assert!(missing.is_empty(), "documented but not routed: {missing:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_router_answers_every_documented_route() {
    let dir = tempfile::tempdir().expect("tempdir");
    let server = meniscus::service::start(super::test_config(dir.path()))
        .await
        .expect("start");
    let app = meniscus::service::http::router(server.state.clone());
    for (method, path) in documented() {
        let uri = path
            .replace("{id}", "0123456789abcdef0123")
            .replace("{n}", "0")
            .replace("{file}", "app.js");
        let req = Request::builder()
            .method(method.as_str())
            .uri(&uri)
            .body(Body::empty())
            .expect("request");
        let resp = app.clone().oneshot(req).await.expect("response");
        let status = resp.status().as_u16();
        let body = axum::body::to_bytes(resp.into_body(), 1 << 20)
            .await
            .expect("body");
        let text = String::from_utf8_lossy(&body);
        assert_ne!(status, 405, "{method} {path}");
        assert!(
            !text.contains("no such route"),
            "{method} {path} is not routed: {status} {text}"
        );
    }
    server.shutdown().await;
}

/// Every run-warning code the engine can write is listed where users look it up: the summary's
/// schema in `api/openapi.yaml` and the README; and each is written under its documented name.
#[test]
fn every_warning_code_is_documented() {
    use meniscus::engine::quality::WarningCode;
    let root = env!("CARGO_MANIFEST_DIR");
    for file in ["api/openapi.yaml", "README.md"] {
        let text = std::fs::read_to_string(format!("{root}/{file}")).expect("doc");
        for code in WarningCode::ALL {
            assert!(
                text.contains(&format!("`{code}`")),
                "{file} does not list the warning code `{code}`"
            );
        }
    }
    for code in WarningCode::ALL {
        let json = serde_json::to_value(code).expect("code to JSON");
        assert_eq!(json, serde_json::json!(code.as_str()));
        assert_eq!(WarningCode::from_name(code.as_str()), Some(code));
    }
    assert_eq!(WarningCode::from_name("settled"), None);
}
