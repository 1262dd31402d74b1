//! The HTTP router. Built from [`ROUTES`], the one table of every path and method, which
//! `api/openapi.yaml` is checked against in the tests.

use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::Ordering;
use std::time::Duration;

use axum::body::{Body, Bytes};
use axum::extract::rejection::PathRejection;
use axum::extract::{Path, Query, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{delete, get, post, MethodRouter};
use axum::{Json, Router};
use futures_util::StreamExt;
use serde_json::{json, Value};
use tower_http::catch_panic::CatchPanicLayer;

use crate::scene::{presets, validate_scene, Scene};

use super::error::ApiError;
use super::frames::{self, valid_id};
use super::jobs::new_id;
use super::store::{JobRecord, JobStatus, NewJob};
use super::worker::status_message;
use super::{metrics, stream, web, AppState};

/// One route: method, path (in the `{param}` form shared by axum and OpenAPI) and its handler.
pub struct Route {
    /// HTTP method, upper case.
    pub method: &'static str,
    /// Path template.
    pub path: &'static str,
    /// The handler for that method.
    pub make: fn() -> MethodRouter<AppState>,
}

/// Every route of the service.
pub const ROUTES: &[Route] = &[
    Route {
        method: "GET",
        path: "/",
        make: || get(index),
    },
    Route {
        method: "GET",
        path: "/web/{file}",
        make: || get(web_file),
    },
    Route {
        method: "GET",
        path: "/healthz",
        make: || get(healthz),
    },
    Route {
        method: "GET",
        path: "/metrics",
        make: || get(metrics_text),
    },
    Route {
        method: "GET",
        path: "/api/v1/presets",
        make: || get(list_presets),
    },
    Route {
        method: "GET",
        path: "/api/v1/report",
        make: || get(report),
    },
    Route {
        method: "GET",
        path: "/api/v1/report/{file}",
        make: || get(report_file),
    },
    Route {
        method: "POST",
        path: "/api/v1/jobs",
        make: || post(create_job),
    },
    Route {
        method: "GET",
        path: "/api/v1/jobs",
        make: || get(list_jobs),
    },
    Route {
        method: "GET",
        path: "/api/v1/jobs/{id}",
        make: || get(get_job),
    },
    Route {
        method: "DELETE",
        path: "/api/v1/jobs/{id}",
        make: || delete(cancel_job),
    },
    Route {
        method: "GET",
        path: "/api/v1/jobs/{id}/diagnostics",
        make: || get(diagnostics),
    },
    Route {
        method: "GET",
        path: "/api/v1/jobs/{id}/frames",
        make: || get(list_frames),
    },
    Route {
        method: "GET",
        path: "/api/v1/jobs/{id}/frames/{n}",
        make: || get(get_frame),
    },
    Route {
        method: "GET",
        path: "/api/v1/jobs/{id}/stream",
        make: || get(stream::handler),
    },
];

/// Time a request may take before it is answered with 503 (streams are not bound by it once
/// upgraded).
const REQUEST_TIMEOUT: Duration = Duration::from_secs(30);

/// The router of the service.
pub fn router(state: AppState) -> Router {
    let mut by_path: BTreeMap<&'static str, MethodRouter<AppState>> = BTreeMap::new();
    for r in ROUTES {
        let mr = (r.make)();
        let merged = match by_path.remove(r.path) {
            Some(prev) => prev.merge(mr),
            None => mr,
        };
        by_path.insert(r.path, merged);
    }
    let mut app = Router::new();
    for (path, mr) in by_path {
        app = app.route(path, mr);
    }
    app.fallback(no_route)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        .layer(CatchPanicLayer::custom(panic_response))
        .with_state(state)
}

fn panic_response(_: Box<dyn std::any::Any + Send + 'static>) -> Response {
    ApiError::Internal("the handler panicked".into()).into_response()
}

async fn no_route() -> ApiError {
    ApiError::NotFound("no such route".into())
}

async fn method_not_allowed() -> ApiError {
    ApiError::MethodNotAllowed
}

fn token_ok(expected: &str, given: &str) -> bool {
    // Compare in constant time over the expected length.
    let (a, b) = (expected.as_bytes(), given.as_bytes());
    let mut diff = (a.len() != b.len()) as u8;
    for (k, x) in a.iter().enumerate() {
        diff |= x ^ b.get(k).copied().unwrap_or(0);
    }
    diff == 0
}

/// Bearer token on `/api/v1` (the stream also takes `?token=`, which browsers' WebSocket can
/// send) and a timeout on everything.
async fn guard(State(st): State<AppState>, req: Request, next: Next) -> Response {
    if let Some(expected) = st.config.token.as_deref() {
        if req.uri().path().starts_with("/api/") {
            let bearer = req
                .headers()
                .get(header::AUTHORIZATION)
                .and_then(|v| v.to_str().ok())
                .and_then(|v| v.strip_prefix("Bearer "))
                .map(str::trim);
            let query = req.uri().path().ends_with("/stream").then(|| {
                req.uri()
                    .query()
                    .unwrap_or("")
                    .split('&')
                    .find_map(|kv| kv.strip_prefix("token="))
                    .map(str::to_string)
            });
            let ok = bearer.is_some_and(|b| token_ok(expected, b))
                || query.flatten().is_some_and(|q| token_ok(expected, &q));
            if !ok {
                return ApiError::Unauthorized.into_response();
            }
        }
    }
    match tokio::time::timeout(REQUEST_TIMEOUT, next.run(req)).await {
        Ok(r) => r,
        Err(_) => (
            StatusCode::SERVICE_UNAVAILABLE,
            Json(json!({"error": "request timed out"})),
        )
            .into_response(),
    }
}

async fn index() -> Html<&'static str> {
    Html(web::INDEX_HTML)
}

async fn web_file(path: Result<Path<String>, PathRejection>) -> Result<Response, ApiError> {
    let Path(file) = path.map_err(|_| ApiError::NotFound("no such file".into()))?;
    let (ctype, body) =
        web::asset(&file).ok_or_else(|| ApiError::NotFound("no such file".into()))?;
    Ok((
        [
            (header::CONTENT_TYPE, ctype),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response())
}

async fn healthz(State(st): State<AppState>) -> Json<Value> {
    Json(
        json!({"status": "ok", "version": env!("CARGO_PKG_VERSION"), "workers": st.config.workers}),
    )
}

async fn metrics_text(State(st): State<AppState>) -> Result<Response, ApiError> {
    let counts = st.store.counts()?;
    let text = metrics::render(&st.metrics, &counts, st.config.workers);
    Ok(([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text).into_response())
}

async fn list_presets() -> Json<Value> {
    Json(json!({"presets": presets::list()}))
}

/// The latest validation report: `report.json` of the report directory
/// ([`super::Config::report_dir`]), 404 when there is none.
async fn report(State(st): State<AppState>) -> Result<Response, ApiError> {
    let path = st.config.report_dir().join("report.json");
    match tokio::fs::read(&path).await {
        Ok(bytes) => Ok(([(header::CONTENT_TYPE, "application/json")], bytes).into_response()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(ApiError::NotFound(
            "no validation report: run `meniscus validate --out DATA_DIR/report` (or set MENISCUS_REPORT_DIR)".into(),
        )),
        Err(e) => Err(ApiError::Internal(format!("reading the report: {e}"))),
    }
}

/// A plot of the report (`NAME.svg`, letters, digits, `_`, `-` and `.` only, no path).
async fn report_file(
    State(st): State<AppState>,
    path: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let Path(name) = path.map_err(|_| ApiError::NotFound("no such plot".into()))?;
    let ok = name.ends_with(".svg")
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if !ok {
        return Err(ApiError::NotFound(format!(
            "no plot '{name}' (plots are NAME.svg)"
        )));
    }
    match tokio::fs::read(st.config.report_dir().join(&name)).await {
        Ok(bytes) => Ok(([(header::CONTENT_TYPE, "image/svg+xml")], bytes).into_response()),
        Err(_) => Err(ApiError::NotFound(format!(
            "no plot '{name}' in the report"
        ))),
    }
}

/// Read a body up to `limit` bytes: 413 past it, without reading the rest.
async fn read_body(headers: &HeaderMap, body: Body, limit: usize) -> Result<Bytes, ApiError> {
    if let Some(len) = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok())
    {
        if len > limit as u64 {
            return Err(ApiError::TooLarge(limit));
        }
    }
    let mut out = Vec::new();
    let mut s = body.into_data_stream();
    while let Some(chunk) = s.next().await {
        let chunk = chunk.map_err(|e| ApiError::BadRequest(format!("reading the body: {e}")))?;
        if out.len() + chunk.len() > limit {
            return Err(ApiError::TooLarge(limit));
        }
        out.extend_from_slice(&chunk);
    }
    Ok(Bytes::from(out))
}

fn is_json(headers: &HeaderMap) -> bool {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .is_some_and(|m| {
            let m = m.trim().to_ascii_lowercase();
            m == "application/json" || (m.starts_with("application/") && m.ends_with("+json"))
        })
}

/// A scene from a submitted document: a scene, or `{"preset": NAME, "params": {...}}`.
fn scene_of(doc: Value) -> Result<(Scene, Option<String>), ApiError> {
    if let Some(obj) = doc.as_object().filter(|o| o.contains_key("preset")) {
        if let Some(k) = obj.keys().find(|k| *k != "preset" && *k != "params") {
            return Err(ApiError::Invalid {
                field: k.clone(),
                reason: "unknown field next to preset (only preset and params)".into(),
            });
        }
        let name = obj
            .get("preset")
            .and_then(Value::as_str)
            .ok_or_else(|| ApiError::Invalid {
                field: "preset".into(),
                reason: "must be a string".into(),
            })?
            .to_string();
        let params: BTreeMap<String, Value> = match obj.get("params") {
            None | Some(Value::Null) => BTreeMap::new(),
            Some(Value::Object(m)) => m.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
            Some(_) => {
                return Err(ApiError::Invalid {
                    field: "params".into(),
                    reason: "must be an object".into(),
                })
            }
        };
        let scene = presets::build(&name, &params)?;
        return Ok((scene, Some(name)));
    }
    Ok((Scene::from_value(doc)?, None))
}

async fn create_job(
    State(st): State<AppState>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    if !is_json(&headers) {
        return Err(ApiError::UnsupportedMediaType);
    }
    let bytes = read_body(&headers, body, st.config.max_body_bytes).await?;
    let doc: Value = serde_json::from_slice(&bytes)
        .map_err(|e| ApiError::BadRequest(format!("malformed JSON: {e}")))?;
    let (scene, preset) = scene_of(doc)?;
    validate_scene(&scene, &st.config.scene_limits())?;
    let text = serde_json::to_string(&scene).map_err(|e| ApiError::Internal(e.to_string()))?;
    let id = new_id();
    // The live entry exists before the record: a worker may claim, run and finish the job
    // before this handler runs again, and an entry made after that would never be finished.
    st.hub.ensure(&id);
    let rec = st
        .store
        .insert(
            NewJob {
                id: id.clone(),
                name: scene.name.clone(),
                scene: text,
                preset,
            },
            st.config.max_queued,
        )
        .inspect_err(|_| st.hub.remove(&id))?;
    st.metrics.jobs_submitted.fetch_add(1, Ordering::Relaxed);
    st.wake.notify();
    let location = format!("/api/v1/jobs/{id}");
    let mut resp = (
        StatusCode::CREATED,
        Json(json!({"id": id, "status": rec.status.as_str(), "url": location, "stream": format!("{location}/stream")})),
    )
        .into_response();
    if let Ok(v) = HeaderValue::from_str(&location) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    Ok(resp)
}

fn query_usize(
    q: &HashMap<String, String>,
    key: &str,
    default: usize,
    max: usize,
) -> Result<usize, ApiError> {
    match q.get(key) {
        None => Ok(default),
        Some(v) => v
            .parse::<usize>()
            .ok()
            .filter(|n| *n <= max)
            .ok_or_else(|| ApiError::BadRequest(format!("{key} must be an integer in 0..={max}"))),
    }
}

/// Query parameters as a map; a malformed query string is a 400 with a JSON body.
pub(crate) fn query_map(
    q: Result<Query<HashMap<String, String>>, axum::extract::rejection::QueryRejection>,
) -> Result<HashMap<String, String>, ApiError> {
    q.map(|Query(m)| m)
        .map_err(|e| ApiError::BadRequest(format!("query: {e}")))
}

async fn list_jobs(
    State(st): State<AppState>,
    q: Result<Query<HashMap<String, String>>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let q = query_map(q)?;
    let limit = query_usize(&q, "limit", 20, 100)?.max(1);
    let offset = query_usize(&q, "offset", 0, usize::MAX / 2)?;
    let (jobs, total) = st.store.list(limit, offset)?;
    let items: Vec<Value> = jobs.iter().map(|j| j.to_json(false)).collect();
    Ok(Json(
        json!({"jobs": items, "total": total, "limit": limit, "offset": offset}),
    ))
}

/// The job of a path id: 404 for anything that is not an id we could have made.
pub(crate) fn job_of(st: &AppState, id: &str) -> Result<JobRecord, ApiError> {
    if !valid_id(id) {
        return Err(ApiError::NotFound("no such job".into()));
    }
    st.store
        .get(id)?
        .ok_or_else(|| ApiError::NotFound("no such job".into()))
}

/// The `{id}` of a path; a path that does not decode is a 404.
pub(crate) fn path_id(p: Result<Path<String>, PathRejection>) -> Result<String, ApiError> {
    p.map(|Path(id)| id)
        .map_err(|_| ApiError::NotFound("no such job".into()))
}

async fn get_job(
    State(st): State<AppState>,
    p: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let id = path_id(p)?;
    let text = job_of(&st, &id)?.to_json_text(true);
    Ok(([(header::CONTENT_TYPE, "application/json")], text).into_response())
}

async fn cancel_job(
    State(st): State<AppState>,
    p: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let id = path_id(p)?;
    let before = job_of(&st, &id)?;
    if before.status.is_finished() {
        return Err(ApiError::Conflict(format!(
            "job already {}",
            before.status.as_str()
        )));
    }
    let rec = st
        .store
        .cancel(&id)?
        .ok_or_else(|| ApiError::NotFound("no such job".into()))?;
    let code = match rec.status {
        JobStatus::Running => {
            if let Some(live) = st.hub.get(&id) {
                live.cancel.store(true, Ordering::Release);
            }
            StatusCode::ACCEPTED
        }
        JobStatus::Cancelled => {
            if let Some(live) = st.hub.get(&id) {
                live.publish_status(status_message(&rec).into());
            }
            st.hub.remove(&id);
            StatusCode::OK
        }
        _ => StatusCode::CONFLICT,
    };
    Ok((code, Json(rec.to_json(false))).into_response())
}

async fn diagnostics(
    State(st): State<AppState>,
    p: Result<Path<String>, PathRejection>,
    q: Result<Query<HashMap<String, String>>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let id = path_id(p)?;
    let q = query_map(q)?;
    job_of(&st, &id)?;
    let rows = st.store.diagnostics(&id)?;
    match q.get("format").map(String::as_str) {
        None | Some("json") => {
            let mut body = String::from("[");
            for (k, r) in rows.iter().enumerate() {
                if k > 0 {
                    body.push(',');
                }
                body.push_str(&r.record);
            }
            body.push(']');
            Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
        }
        Some("csv") => {
            let mut body = String::new();
            if let Some(first) = rows.first() {
                body.push_str(&first.columns);
                body.push('\n');
            }
            for r in &rows {
                body.push_str(&r.csv);
                body.push('\n');
            }
            Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], body).into_response())
        }
        Some(other) => Err(ApiError::BadRequest(format!(
            "format must be json or csv, got {other}"
        ))),
    }
}

async fn list_frames(
    State(st): State<AppState>,
    p: Result<Path<String>, PathRejection>,
) -> Result<Json<Value>, ApiError> {
    let id = path_id(p)?;
    job_of(&st, &id)?;
    let files = st.files.clone();
    let fid = id.clone();
    let list = tokio::task::spawn_blocking(move || -> std::io::Result<Vec<Value>> {
        let mut out = Vec::new();
        for k in files.frame_indices(&fid)? {
            let head = files.frame_header(&fid, k)?;
            out.push(json!({"index": k, "step": head.map(|h| h.0), "time": head.map(|h| h.1), "particles": head.map(|h| h.2)}));
        }
        Ok(out)
    })
    .await
    .map_err(|e| ApiError::Internal(e.to_string()))?
    .map_err(|e| ApiError::Internal(e.to_string()))?;
    Ok(Json(
        json!({"job": id, "count": list.len(), "frames": list}),
    ))
}

async fn get_frame(
    State(st): State<AppState>,
    p: Result<Path<(String, String)>, PathRejection>,
    q: Result<Query<HashMap<String, String>>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let Path((id, n)) = p.map_err(|_| ApiError::NotFound("no such frame".into()))?;
    let q = query_map(q)?;
    job_of(&st, &id)?;
    let n: u64 = n
        .parse()
        .map_err(|_| ApiError::NotFound("no such frame".into()))?;
    let files = st.files.clone();
    let fid = id.clone();
    let bytes = tokio::task::spawn_blocking(move || files.frame(&fid, n))
        .await
        .map_err(|e| ApiError::Internal(e.to_string()))?
        .map_err(|e| ApiError::Internal(e.to_string()))?
        .ok_or_else(|| ApiError::NotFound(format!("no stored frame {n}")))?;
    match q.get("format").map(String::as_str) {
        None | Some("binary") => {
            Ok(([(header::CONTENT_TYPE, "application/octet-stream")], bytes).into_response())
        }
        Some("vtu") => {
            let frame = frames::decode(&bytes).map_err(|e| ApiError::Internal(e.to_string()))?;
            let disp = format!("attachment; filename=\"{id}_{n:06}.vtu\"");
            let mut resp =
                ([(header::CONTENT_TYPE, "application/xml")], frame.to_vtu()).into_response();
            if let Ok(v) = HeaderValue::from_str(&disp) {
                resp.headers_mut().insert(header::CONTENT_DISPOSITION, v);
            }
            Ok(resp)
        }
        Some(other) => Err(ApiError::BadRequest(format!(
            "format must be binary or vtu, got {other}"
        ))),
    }
}
