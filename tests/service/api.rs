//! REST behaviour: submit, poll, summary, diagnostics, frames, cancel, limits and errors.

use std::collections::BTreeMap;
use std::time::Duration;

use meniscus::engine::diagnostics::Record;
use meniscus::engine::run::{run, Observer, Summary};
use meniscus::scene::{presets, Scene};
use meniscus::service::frames;
use meniscus::Simulation;
use serde_json::{json, Value};

use super::{long, tiny, TestServer};

struct Null;
impl Observer for Null {
    fn output(&mut self, _: &Simulation, _: u64, _: &Record) -> Result<(), String> {
        Ok(())
    }
}

/// The summary `meniscus run` would write for a preset, computed here with the engine directly.
pub fn direct_summary(scene: &Scene) -> Summary {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut sim = Simulation::new(scene).expect("simulation");
        run(&mut sim, &mut Null)
    })
}

pub fn preset_scene(v: &Value) -> Scene {
    let params: BTreeMap<String, Value> = v["params"]
        .as_object()
        .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
        .unwrap_or_default();
    presets::build(v["preset"].as_str().expect("preset"), &params).expect("preset builds")
}

/// Compare the deterministic parts of two summaries (not the wall-clock ones).
pub fn assert_same_run(served: &Value, direct: &Summary) {
    let d = serde_json::to_value(direct).expect("summary json");
    for key in [
        "name",
        "status",
        "steps",
        "time",
        "particles",
        "wall_particles",
        "stages",
        "pressure_scheme",
        "final",
        "analytic",
        "errors",
        "warnings",
    ] {
        assert_eq!(served[key], d[key], "summary field {key} differs");
    }
    assert!(served["wall_seconds"].as_f64().is_some());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn submit_poll_and_read_everything() {
    let s = TestServer::start().await;
    let id = s.submit(tiny()).await;
    let job = s.wait_finished(&id, Duration::from_secs(20)).await;
    assert_eq!(job["status"], "completed", "{job}");
    assert_eq!(job["progress"], 1.0);
    for k in ["created_at", "started_at", "finished_at"] {
        let t = job[k].as_str().unwrap_or_else(|| panic!("{k} missing"));
        assert!(t.ends_with('Z') && t.len() == 24, "{k} = {t}");
    }
    assert!(job["created_at"].as_str() <= job["finished_at"].as_str());
    assert_eq!(job["scene"]["name"], "hydrostatic");
    // The summary is the one `meniscus run` writes for the same scene.
    let scene = preset_scene(&tiny());
    let direct = direct_summary(&scene);
    assert_same_run(&job["summary"], &direct);
    assert_eq!(job["summary"]["steps"], 10);

    // Diagnostics: one record per output, in order, JSON and CSV.
    let d = s.get(&format!("/api/v1/jobs/{id}/diagnostics")).await;
    assert_eq!(d.status, 200);
    let recs = d.json();
    let recs = recs.as_array().expect("array");
    assert_eq!(recs.len(), 11);
    let times: Vec<f64> = recs
        .iter()
        .map(|r| r["time"].as_f64().expect("time"))
        .collect();
    assert!(times.windows(2).all(|w| w[1] > w[0]), "{times:?}");
    assert_eq!(recs[10], job["summary"]["final"]);
    let csv = s
        .get(&format!("/api/v1/jobs/{id}/diagnostics?format=csv"))
        .await;
    assert_eq!(csv.status, 200);
    assert!(csv
        .header("content-type")
        .unwrap_or("")
        .starts_with("text/csv"));
    let text = csv.text();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 12);
    assert!(lines[0].starts_with("time,step,dt"), "{}", lines[0]);
    let cols = lines[0].split(',').count();
    assert!(lines[1..].iter().all(|l| l.split(',').count() == cols));
    assert_eq!(
        s.get(&format!("/api/v1/jobs/{id}/diagnostics?format=xml"))
            .await
            .status,
        400
    );

    // Frames: listed, binary as on the socket, VTU for ParaView.
    let fl = s.get(&format!("/api/v1/jobs/{id}/frames")).await.json();
    assert_eq!(fl["count"], 11, "{fl}");
    let n_particles = job["summary"]["particles"].as_u64().expect("particles");
    assert_eq!(fl["frames"][3]["particles"], n_particles);
    let f = s.get(&format!("/api/v1/jobs/{id}/frames/10")).await;
    assert_eq!(f.status, 200);
    assert_eq!(f.header("content-type"), Some("application/octet-stream"));
    let frame = frames::decode(&f.body).expect("decodes");
    assert_eq!(frame.index, 10);
    assert_eq!(frame.len() as u64, n_particles);
    assert_eq!(frame.step, 10);
    assert!(frame.phase.is_none(), "one phase: no phase array");
    assert_eq!(
        frame.fields.iter().map(|f| f.name).collect::<Vec<_>>(),
        ["velocity", "pressure"]
    );
    assert!((frame.time - job["summary"]["time"].as_f64().expect("t")).abs() < 1e-12);
    // Pressure grows with depth in a hydrostatic tank: the frame carries real data.
    let p = &frame.fields[1].values;
    let (mut top, mut bottom) = (0usize, 0usize);
    for i in 0..frame.len() {
        if frame.positions[2 * i + 1] > frame.positions[2 * top + 1] {
            top = i;
        }
        if frame.positions[2 * i + 1] < frame.positions[2 * bottom + 1] {
            bottom = i;
        }
    }
    assert!(
        p[bottom] > p[top] + 1000.0,
        "p bottom {} top {}",
        p[bottom],
        p[top]
    );
    let vtu = s
        .get(&format!("/api/v1/jobs/{id}/frames/10?format=vtu"))
        .await;
    assert_eq!(vtu.status, 200);
    let t = vtu.text();
    assert!(t.contains("<VTKFile type=\"UnstructuredGrid\""));
    assert!(t.contains(&format!("NumberOfPoints=\"{n_particles}\"")));
    assert!(t.contains("Name=\"pressure\""));
    assert_eq!(
        s.get(&format!("/api/v1/jobs/{id}/frames/99")).await.status,
        404
    );
    assert_eq!(
        s.get(&format!("/api/v1/jobs/{id}/frames/x")).await.status,
        404
    );

    // Deleting a finished job is a conflict.
    let del = s
        .req("DELETE", &format!("/api/v1/jobs/{id}"), &[], b"")
        .await;
    assert_eq!(del.status, 409);
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_warned_run_serves_its_warnings() {
    // Bond 100 at R0/dx 8 (the capillary length is 0.82 spacings where the drop meets the
    // floor), two steps: completed, and the job's summary says it is not a result.
    let s = TestServer::start().await;
    let body = json!({"preset": "sessile-drop", "params": {"bond": 100, "density_out": 0.1,
        "resolution": 8, "time.end": 2e-3, "output.interval": 1e-3}});
    let id = s.submit(body.clone()).await;
    let job = s.wait_finished(&id, Duration::from_secs(60)).await;
    assert_eq!(job["status"], "completed", "{job}");
    let w = &job["summary"]["warnings"];
    assert_eq!(w.as_array().map(Vec::len), Some(1), "{w}");
    assert_eq!(w[0]["code"], "capillary_length_unresolved");
    assert_eq!(w[0]["time"], 0.0);
    assert!(w[0]["message"]
        .as_str()
        .is_some_and(|m| m.contains("0.82 spacings")));
    assert_same_run(&job["summary"], &direct_summary(&preset_scene(&body)));
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_requests_answer_with_json_errors() {
    let s = TestServer::start_with(|c| {
        c.max_body_bytes = 4096;
        c.max_particles = 2000;
    })
    .await;
    let jobs = "/api/v1/jobs";
    let ct = [("content-type", "application/json")];
    // 400 malformed JSON.
    let r = s.req("POST", jobs, &ct, b"{\"preset\": ").await;
    assert_eq!(r.status, 400);
    assert!(r.error().contains("malformed JSON"), "{}", r.error());
    // 400 deep nesting (no stack overflow, no hang).
    let deep = format!("{}{}", "[".repeat(1500), "]".repeat(1500));
    let r = s.req("POST", jobs, &ct, deep.as_bytes()).await;
    assert_eq!(r.status, 400, "{}", r.text());
    r.error();
    // 415 wrong content type.
    let r = s
        .req("POST", jobs, &[("content-type", "text/plain")], b"{}")
        .await;
    assert_eq!(r.status, 415);
    r.error();
    let r = s.req("POST", jobs, &[], b"{}").await;
    assert_eq!(r.status, 415);
    // 413 body over the limit, announced or not.
    let big = format!("{{\"name\": \"{}\"}}", "x".repeat(5000));
    let r = s.req("POST", jobs, &ct, big.as_bytes()).await;
    assert_eq!(r.status, 413);
    assert!(r.error().contains("4096"));
    let chunked_head = [
        ("content-type", "application/json"),
        ("transfer-encoding", "chunked"),
    ];
    let mut body = format!("{:x}\r\n{big}\r\n0\r\n\r\n", big.len()).into_bytes();
    let r = s.req("POST", jobs, &chunked_head, &body).await;
    assert_eq!(r.status, 413, "{}", r.text());
    body.clear();
    // 422 invalid scenes name the field.
    let mut scene: Value = serde_json::to_value(super::api::preset_scene(&tiny())).expect("scene");
    scene["spacing"] = json!(-1.0);
    let r = s.post_json(jobs, &scene).await;
    assert_eq!(r.status, 422, "{}", r.text());
    assert_eq!(r.json()["field"], "spacing");
    scene["spacing"] = json!(0.1);
    scene["phases"][0]["density"] = json!("heavy");
    let r = s.post_json(jobs, &scene).await;
    assert_eq!(r.status, 422);
    assert_eq!(r.json()["field"], "phases[0].density");
    let r = s
        .post_json(
            jobs,
            &json!({"preset": "hydrostatic", "params": {"bogus": 1}}),
        )
        .await;
    assert_eq!(r.status, 422);
    // The field names the offending parameter (as a parameter, or as a scene path once the
    // engine treats unknown names as scene paths).
    let field = r.json()["field"].as_str().unwrap_or("").to_string();
    assert!(field.ends_with("bogus"), "{field}");
    let r = s.post_json(jobs, &json!({"preset": "no-such"})).await;
    assert_eq!(r.status, 422);
    assert_eq!(r.json()["field"], "preset");
    let r = s
        .post_json(jobs, &json!({"preset": "hydrostatic", "extra": 1}))
        .await;
    assert_eq!(r.status, 422);
    let r = s.post_json(jobs, &json!([1, 2])).await;
    assert_eq!(r.status, 422);
    // 422 over the particle limit of this server (resolution 100: about 10^4 particles).
    let r = s
        .post_json(
            jobs,
            &json!({"preset": "hydrostatic", "params": {"resolution": 100}}),
        )
        .await;
    assert_eq!(r.status, 422, "{}", r.text());
    r.error();
    // 422 over the output limit (names the field).
    let r = s
        .post_json(
            jobs,
            &json!({"preset": "hydrostatic", "params": {"output.interval": 1e-7}}),
        )
        .await;
    assert_eq!(r.status, 422, "{}", r.text());
    assert_eq!(r.json()["field"], "output.interval");
    // 404: unknown ids and ids that try to leave the data directory.
    for path in [
        "/api/v1/jobs/0123456789abcdef0123",
        "/api/v1/jobs/..%2F..%2Fmeniscus.sqlite",
        "/api/v1/jobs/../x",
        "/api/v1/jobs/%2e%2e/frames",
        "/api/v1/jobs/ABC/diagnostics",
        "/api/v1/jobs/..%2Fx/frames/0",
        "/api/v1/jobs/%00/stream",
        "/nope",
    ] {
        let r = s.get(path).await;
        assert_eq!(r.status, 404, "{path}: {}", r.text());
        r.error();
    }
    let r = s.req("DELETE", "/api/v1/jobs/..%2Fx", &[], b"").await;
    assert_eq!(r.status, 404);
    // 405 with a JSON body.
    let r = s.req("PUT", jobs, &ct, b"{}").await;
    assert_eq!(r.status, 405);
    r.error();
    // 400 bad query.
    assert_eq!(s.get("/api/v1/jobs?limit=abc").await.status, 400);
    // A stream of a non-upgrade request.
    let id = s.submit(tiny()).await;
    let r = s.get(&format!("/api/v1/jobs/{id}/stream")).await;
    assert_eq!(r.status, 400);
    r.error();
    s.wait_finished(&id, Duration::from_secs(20)).await;
    // Nothing above broke the server.
    assert_eq!(s.get("/healthz").await.json()["status"], "ok");
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn token_is_required_when_configured() {
    let s = TestServer::start_with(|c| c.token = Some("s3cret".into())).await;
    let body = serde_json::to_vec(&tiny()).expect("json");
    let r = s
        .req(
            "POST",
            "/api/v1/jobs",
            &[("content-type", "application/json")],
            &body,
        )
        .await;
    assert_eq!(r.status, 401);
    assert_eq!(r.header("www-authenticate"), Some("Bearer"));
    r.error();
    let r = s
        .req(
            "POST",
            "/api/v1/jobs",
            &[
                ("content-type", "application/json"),
                ("authorization", "Bearer wrong"),
            ],
            &body,
        )
        .await;
    assert_eq!(r.status, 401);
    let r = s
        .req(
            "POST",
            "/api/v1/jobs",
            &[
                ("content-type", "application/json"),
                ("authorization", "Bearer s3cret"),
            ],
            &body,
        )
        .await;
    assert_eq!(r.status, 201, "{}", r.text());
    assert_eq!(s.get("/api/v1/jobs").await.status, 401);
    assert_eq!(
        s.req(
            "GET",
            "/api/v1/jobs",
            &[("authorization", "Bearer s3cret")],
            b""
        )
        .await
        .status,
        200
    );
    // Health, metrics and the page stay open.
    assert_eq!(s.get("/healthz").await.status, 200);
    assert_eq!(s.get("/metrics").await.status, 200);
    assert_eq!(s.get("/").await.status, 200);
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn queue_limit_cancel_and_pagination() {
    let s = TestServer::start_with(|c| c.max_queued = 2).await;
    // About 1000 steps of 1024 particles (several seconds): the store's step moves with the
    // 500 ms heartbeat, so the job is seen running about 0.5 s in, and `long(5.0)` (about 1 s)
    // could complete before the cancel below.
    let running = s
        .submit(json!({"preset": "taylor-green", "params": {"resolution": 32, "end_decay": 5.0}}))
        .await;
    s.wait_for(&running, Duration::from_secs(20), |j| {
        j["status"] == "running" && j["step"].as_u64() > Some(0)
    })
    .await;
    let q1 = s.submit(tiny()).await;
    let q2 = s.submit(tiny()).await;
    // 429 with Retry-After once two are queued.
    let r = s.post_json("/api/v1/jobs", &tiny()).await;
    assert_eq!(r.status, 429, "{}", r.text());
    assert!(r.header("retry-after").is_some());
    assert!(r.error().contains("queue is full"));
    // Newest first, paginated.
    let page = s.get("/api/v1/jobs?limit=2&offset=0").await.json();
    assert_eq!(page["total"], 3);
    let ids: Vec<&str> = page["jobs"]
        .as_array()
        .expect("jobs")
        .iter()
        .map(|j| j["id"].as_str().expect("id"))
        .collect();
    assert_eq!(ids, [q2.as_str(), q1.as_str()]);
    let page2 = s.get("/api/v1/jobs?limit=2&offset=2").await.json();
    assert_eq!(page2["jobs"][0]["id"], running.as_str());
    assert_eq!(page2["jobs"].as_array().map(Vec::len), Some(1));
    // Cancel a queued job: at once.
    let r = s
        .req("DELETE", &format!("/api/v1/jobs/{q1}"), &[], b"")
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(r.json()["status"], "cancelled");
    // Cancel the running job: it stops within a step, well before step 500.
    let r = s
        .req("DELETE", &format!("/api/v1/jobs/{running}"), &[], b"")
        .await;
    assert_eq!(r.status, 202, "{}", r.text());
    let t_cancel = std::time::Instant::now();
    let j = s.wait_finished(&running, Duration::from_secs(20)).await;
    assert_eq!(j["status"], "cancelled", "{j}");
    assert_eq!(j["summary"]["status"], "cancelled");
    let steps = j["summary"]["steps"].as_u64().expect("steps");
    assert!(steps < 500, "stopped at {steps}");
    assert!(
        t_cancel.elapsed() < Duration::from_secs(2),
        "cancel took {:?}",
        t_cancel.elapsed()
    );
    // The other queued job still runs to completion.
    let j2 = s.wait_finished(&q2, Duration::from_secs(20)).await;
    assert_eq!(j2["status"], "completed");
    let q1j = s.job(&q1).await;
    assert_eq!(q1j["status"], "cancelled");
    assert_eq!(q1j["started_at"], Value::Null);
    // Metrics reflect the jobs.
    let m = s.get("/metrics").await.text();
    for line in [
        "meniscus_jobs{status=\"cancelled\"} 2",
        "meniscus_jobs{status=\"completed\"} 1",
        "meniscus_queue_length 0",
        "meniscus_jobs_submitted_total 3",
    ] {
        assert!(m.lines().any(|l| l == line), "{line} not in\n{m}");
    }
    let steps_total: f64 = m
        .lines()
        .find_map(|l| l.strip_prefix("meniscus_steps_total "))
        .and_then(|v| v.parse().ok())
        .expect("steps_total");
    assert!(steps_total >= (steps + 10) as f64);
    for name in ["meniscus_steps_per_second", "meniscus_socket_clients"] {
        assert!(m.contains(&format!("# TYPE {name} gauge")), "{name}");
    }
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn presets_health_report_and_page() {
    let s = TestServer::start().await;
    let p = s.get("/api/v1/presets").await.json();
    let list = p["presets"].as_array().expect("presets");
    let hydro = list
        .iter()
        .find(|x| x["name"] == "hydrostatic")
        .expect("hydrostatic");
    let res = hydro["params"]
        .as_array()
        .expect("params")
        .iter()
        .find(|q| q["name"] == "resolution")
        .expect("resolution");
    assert_eq!(res["default"], 20.0);
    assert_eq!(res["min"], 8.0);
    assert_eq!(list.len(), presets::list().len());
    assert_eq!(s.get("/healthz").await.json()["status"], "ok");
    // No report yet, then the file in DATA_DIR/report is served as it is (tests/validate/
    // checks a real report).
    let r = s.get("/api/v1/report").await;
    assert_eq!(r.status, 404);
    std::fs::create_dir_all(s.dir.path().join("report")).expect("mkdir");
    std::fs::write(
        s.dir.path().join("report").join("report.json"),
        br#"{"cases": [1, 2]}"#,
    )
    .expect("write");
    let r = s.get("/api/v1/report").await;
    assert_eq!(r.status, 200);
    assert_eq!(r.json(), json!({"cases": [1, 2]}));
    // The page and its assets.
    let page = s.get("/").await;
    assert_eq!(page.status, 200);
    assert!(page.text().contains("/web/app.js"));
    let js = s.get("/web/uPlot.iife.min.js").await;
    assert_eq!(js.status, 200);
    assert!(js.body.len() > 40_000);
    assert_eq!(s.get("/web/..%2Fmeniscus.sqlite").await.status, 404);
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_workers_run_two_jobs_at_once() {
    let s = TestServer::start_with(|c| c.workers = 2).await;
    // 500 steps each (about 1 s), so neither can finish before the other is claimed.
    let a = s.submit(long(5.0)).await;
    let b = s.submit(long(5.0)).await;
    let t0 = std::time::Instant::now();
    loop {
        let (ja, jb) = (s.job(&a).await, s.job(&b).await);
        if ja["status"] == "running" && jb["status"] == "running" {
            break;
        }
        assert!(
            ja["status"] != "completed" && jb["status"] != "completed",
            "one finished before the other started"
        );
        assert!(t0.elapsed() < Duration::from_secs(20));
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let m = s.get("/metrics").await.text();
    assert!(
        m.lines()
            .any(|l| l == "meniscus_jobs{status=\"running\"} 2"),
        "{m}"
    );
    assert!(m.lines().any(|l| l == "meniscus_workers 2"));
    for id in [&a, &b] {
        assert_eq!(
            s.wait_finished(id, Duration::from_secs(30)).await["status"],
            "completed"
        );
    }
    s.server.shutdown().await;
}
