//! The WebSocket stream over a real socket: meta, binary frames, diagnostics, status; late
//! joiners, slow clients and replays of finished jobs.

use std::time::Duration;

use futures_util::StreamExt;
use meniscus::service::frames;
use serde_json::{json, Value};
use tokio_tungstenite::tungstenite::Message;

use super::{long, tiny, TestServer};

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn connect(s: &TestServer, id: &str, query: &str) -> Ws {
    let url = format!("ws://{}/api/v1/jobs/{id}/stream{query}", s.addr());
    let (ws, resp) = tokio_tungstenite::connect_async(url)
        .await
        .expect("websocket connects");
    assert_eq!(resp.status(), 101);
    ws
}

/// Everything a client got until the status message.
#[derive(Default)]
struct Got {
    meta: Value,
    frames: Vec<meniscus::engine::frame::Frame>,
    frame_bytes: Vec<usize>,
    diagnostics: Vec<Value>,
    status: Value,
    order: Vec<char>,
}

async fn collect(ws: &mut Ws) -> Got {
    let mut g = Got::default();
    loop {
        let msg = tokio::time::timeout(Duration::from_secs(30), ws.next())
            .await
            .expect("a message within 30 s")
            .expect("stream open")
            .expect("message");
        match msg {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).expect("text messages are JSON");
                match v["type"].as_str() {
                    Some("meta") => {
                        assert!(g.order.is_empty(), "meta comes first");
                        g.order.push('m');
                        g.meta = v;
                    }
                    Some("diagnostics") => {
                        g.order.push('d');
                        g.diagnostics.push(v);
                    }
                    Some("status") => {
                        g.order.push('s');
                        g.status = v;
                        return g;
                    }
                    other => panic!("unknown message type {other:?}"),
                }
            }
            Message::Binary(b) => {
                g.order.push('f');
                g.frame_bytes.push(b.len());
                g.frames
                    .push(frames::decode(&b).expect("binary frames decode"));
            }
            Message::Ping(_) | Message::Pong(_) => {}
            Message::Close(c) => panic!("closed before the status message: {c:?}"),
            Message::Frame(_) => {}
        }
    }
}

fn indices(g: &Got) -> Vec<u64> {
    g.diagnostics
        .iter()
        .map(|d| d["index"].as_u64().expect("index"))
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_stream_of_a_one_phase_job() {
    let s = TestServer::start().await;
    let id = s.submit(long(1.0)).await;
    let mut ws = connect(&s, &id, "").await;
    let g = collect(&mut ws).await;
    // Meta describes the frames.
    let m = &g.meta;
    assert_eq!(m["job"], id.as_str());
    let n = m["particles"].as_u64().expect("particles");
    assert_eq!(n, 16 * 16);
    assert_eq!(m["phase"], false);
    assert_eq!(
        m["fields"],
        json!([{"name": "velocity", "components": 2}, {"name": "pressure", "components": 1}])
    );
    assert_eq!(m["walls"], json!([]), "a periodic box has no walls");
    assert_eq!(m["domain"]["periodic"], json!([true, true]));
    // Every output record, once, in order; then the status.
    assert_eq!(indices(&g), (0..=10).collect::<Vec<u64>>());
    assert_eq!(*g.order.last().expect("order"), 's');
    assert_eq!(g.status["status"], "completed");
    assert_eq!(g.status["summary"]["steps"], 100);
    let d = &g.diagnostics[5];
    for k in [
        "time",
        "step",
        "dt",
        "max_speed",
        "kinetic_energy",
        "pressure_iterations",
    ] {
        assert!(d[k].is_number(), "diagnostics field {k}: {d}");
    }
    // Binary frames: header counts match, no phase array, speeds decay.
    assert!(!g.frames.is_empty());
    let expected = frames::HEADER_LEN + 2 * frames::FIELD_DESC_LEN + 4 * 5 * n as usize;
    assert!(
        g.frame_bytes.iter().all(|b| *b == expected),
        "{:?} vs {expected}",
        g.frame_bytes
    );
    for f in &g.frames {
        assert_eq!(f.len() as u64, n);
        assert!(f.phase.is_none());
        assert!(f.positions.iter().all(|x| (0.0..=1.0).contains(x)));
    }
    let vmax = |f: &meniscus::engine::frame::Frame| {
        f.fields[0]
            .values
            .chunks(2)
            .map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt())
            .fold(0.0f32, f32::max)
    };
    let (first, last) = (g.frames.first().expect("f"), g.frames.last().expect("f"));
    assert!(last.time > first.time || g.frames.len() == 1);
    assert!(vmax(first) > 0.5 && vmax(last) <= vmax(first));
    assert!(
        (last.time - g.status["summary"]["time"].as_f64().expect("t")).abs() < 1e-9,
        "the final frame comes before the status"
    );
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_phases_and_walls_are_in_meta_and_frames() {
    let s = TestServer::start().await;
    let id = s
        .submit(
            json!({"preset": "stratified", "params": {"resolution": 10, "end": 0.05,
            "boundaries.y_min.contact_angle_deg": 60}}),
        )
        .await;
    let mut ws = connect(&s, &id, "").await;
    let g = collect(&mut ws).await;
    assert_eq!(g.meta["phase"], true);
    assert_eq!(g.meta["walls"].as_array().map(Vec::len), Some(4));
    assert_eq!(g.meta["phases"][1]["name"], "heavy");
    let walls = g.meta["walls"].as_array().expect("walls");
    let y_min = walls
        .iter()
        .find(|w| w["side"] == "y_min")
        .expect("y_min wall");
    assert_eq!(y_min["contact_angle_deg"], 60.0);
    let x_max = walls
        .iter()
        .find(|w| w["side"] == "x_max")
        .expect("x_max wall");
    assert_eq!(x_max["contact_angle_deg"], Value::Null);
    assert_eq!(g.status["status"], "completed");
    assert_eq!(
        g.meta["fields"],
        json!([{"name": "velocity", "components": 2}, {"name": "pressure", "components": 1},
            {"name": "level_set", "components": 1}])
    );
    let f = g.frames.last().expect("a frame");
    let ph = f.phase.as_ref().expect("phase array in a two-phase frame");
    assert_eq!(ph.len(), f.len());
    let phi = &f.fields[2];
    assert_eq!((phi.name, phi.values.len()), ("level_set", f.len()));
    // Heavy (1) below, light (0) above; the level set is positive in the heavy phase and,
    // away from the interface (y = 0.5 m), the distance to it (measured: 0 to f32 round-off
    // after 0.05 s).
    for ((xy, p), l) in f.positions.chunks(2).zip(ph).zip(&phi.values) {
        let y = xy[1];
        // (A particle on the interface itself has a level set of zero.)
        assert!(
            if *p == 1 { *l >= 0.0 } else { *l <= 0.0 },
            "particle at y = {y}: phase {p}, level set {l}"
        );
        if y < 0.4 {
            assert_eq!(*p, 1, "particle at y = {y}");
        } else if y > 0.6 {
            assert_eq!(*p, 0, "particle at y = {y}");
        }
        if (y - 0.5).abs() > 0.2 {
            assert!(
                (l - (0.5 - y)).abs() < 1e-3,
                "particle at y = {y}: level set {l}"
            );
        }
    }
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn late_and_slow_clients_get_every_record() {
    let s = TestServer::start_with(|c| c.stream_fps = 5.0).await;
    // 500 steps, about 1 s: the store's progress moves with the 500 ms heartbeat, so on a
    // shorter job the first record past 0.3 could be the completed one, and the "late" client
    // would get the stored replay instead of the live stream.
    let id = s.submit(long(5.0)).await;
    // A client that reads nothing until the job is over.
    let mut slow = connect(&s, &id, "").await;
    // A client joining half way, while the job still runs.
    s.wait_for(&id, Duration::from_secs(20), |j| {
        j["status"] == "running" && j["progress"].as_f64() > Some(0.3)
    })
    .await;
    let mut late = connect(&s, &id, "").await;
    let gl = collect(&mut late).await;
    assert_eq!(
        indices(&gl),
        (0..=10).collect::<Vec<u64>>(),
        "the late client gets the whole history"
    );
    assert_eq!(
        gl.order[1], 'f',
        "the late client gets the latest frame right after meta"
    );
    assert!(gl.frames[0].time > 0.0);
    s.wait_finished(&id, Duration::from_secs(20)).await;
    let gs = collect(&mut slow).await;
    assert_eq!(
        indices(&gs),
        (0..=10).collect::<Vec<u64>>(),
        "diagnostics are never dropped"
    );
    assert_eq!(gs.status["status"], "completed");
    // 5 frames per second at most: a 1-3 s run cannot send 500 steps' worth.
    assert!(gs.frames.len() < 40, "{} frames", gs.frames.len());
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn finished_jobs_replay_from_stored_frames() {
    let s = TestServer::start().await;
    let id = s.submit(tiny()).await;
    s.wait_finished(&id, Duration::from_secs(20)).await;
    let mut ws = connect(&s, &id, "").await;
    let g = collect(&mut ws).await;
    assert_eq!(g.meta["particles"], 81);
    assert_eq!(indices(&g), (0..=10).collect::<Vec<u64>>());
    assert_eq!(
        g.frames.iter().map(|f| f.index).collect::<Vec<_>>(),
        (0..=10).collect::<Vec<u64>>()
    );
    assert_eq!(g.status["status"], "completed");
    let mut ws = connect(&s, &id, "?frames=false").await;
    let g = collect(&mut ws).await;
    assert!(g.frames.is_empty());
    // A worker records the end in the store before it publishes the final status to its live
    // entry. A client that comes in between still gets the stored replay, not a live stream.
    let live = s.server.state.hub.ensure(&id);
    live.publish_diagnostics(10, "{\"type\":\"diagnostics\",\"index\":10}".into());
    let mut ws = connect(&s, &id, "").await;
    let g = collect(&mut ws).await;
    assert_eq!(indices(&g), (0..=10).collect::<Vec<u64>>());
    assert_eq!(g.frames.len(), 11);
    assert_eq!(g.status["status"], "completed");
    s.server.state.hub.remove(&id);
    // Absurd frame rates are clamped, never a panic; a malformed one is a 400.
    let mut ws = connect(&s, &id, "?frames=false&fps=1e-300").await;
    assert_eq!(collect(&mut ws).await.diagnostics.len(), 11);
    let mut ws = connect(&s, &id, "?fps=1e300").await;
    assert_eq!(collect(&mut ws).await.frames.len(), 11);
    let url = format!("ws://{}/api/v1/jobs/{id}/stream?fps=abc", s.addr());
    match tokio_tungstenite::connect_async(url)
        .await
        .expect_err("400")
    {
        tokio_tungstenite::tungstenite::Error::Http(r) => assert_eq!(r.status(), 400),
        other => panic!("{other}"),
    }
    // A stream of an unknown job is refused before the upgrade.
    let url = format!("ws://{}/api/v1/jobs/0000000000000000dead/stream", s.addr());
    let err = tokio_tungstenite::connect_async(url)
        .await
        .expect_err("404");
    match err {
        tokio_tungstenite::tungstenite::Error::Http(r) => assert_eq!(r.status(), 404),
        other => panic!("{other}"),
    }
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_stored_per_job_are_limited() {
    let s = TestServer::start_with(|c| c.max_frames = 4).await;
    let id = s.submit(tiny()).await;
    s.wait_finished(&id, Duration::from_secs(20)).await;
    let fl = s.get(&format!("/api/v1/jobs/{id}/frames")).await.json();
    let idx: Vec<u64> = fl["frames"]
        .as_array()
        .expect("frames")
        .iter()
        .map(|f| f["index"].as_u64().expect("i"))
        .collect();
    // 11 outputs, at most 4 stored: every third one.
    assert_eq!(idx, [0, 3, 6, 9]);
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_client_with_a_small_event_channel_gets_every_record() {
    // 401 output records, an event channel of 8, a client that reads nothing until the job is
    // over: every record still arrives, once, in order.
    let s = TestServer::start_with(|c| {
        c.event_capacity = 8;
        c.max_frames = 20;
    })
    .await;
    let id = s
        .submit(
            json!({"preset": "hydrostatic", "params": {"resolution": 8, "end": 0.04,
            "output.interval": 0.0001}}),
        )
        .await;
    // A small receive buffer, so that the server's sends block while the client sleeps.
    let sock = tokio::net::TcpSocket::new_v4().expect("socket");
    sock.set_recv_buffer_size(4096).expect("rcvbuf");
    let tcp = sock.connect(s.addr()).await.expect("connect");
    let url = format!("ws://{}/api/v1/jobs/{id}/stream", s.addr());
    let (mut slow, _) =
        tokio_tungstenite::client_async(url, tokio_tungstenite::MaybeTlsStream::Plain(tcp))
            .await
            .expect("websocket");
    let j = s.wait_finished(&id, Duration::from_secs(60)).await;
    assert_eq!(j["status"], "completed", "{j}");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let g = collect(&mut slow).await;
    let m = s.get("/metrics").await.text();
    let catchups: f64 = m
        .lines()
        .find_map(|l| l.strip_prefix("meniscus_stream_catchups_total "))
        .and_then(|v| v.parse().ok())
        .expect("catchups metric");
    let dropped: f64 = m
        .lines()
        .find_map(|l| l.strip_prefix("meniscus_frames_dropped_total "))
        .and_then(|v| v.parse().ok())
        .expect("dropped metric");
    eprintln!(
        "catchups {catchups}, frames dropped {dropped}, frames received {}",
        g.frames.len()
    );
    // Whether this client fell behind the channel depends on the kernel's socket buffers (it
    // usually does not: loopback buffers take megabytes); the catch-up itself is unit-tested in
    // `service::jobs`. What must hold either way: every record, once, in order.
    let idx = indices(&g);
    assert_eq!(
        idx,
        (0..=400).collect::<Vec<u64>>(),
        "no record lost or repeated"
    );
    assert_eq!(g.status["status"], "completed");
    // At most 20 frames stored here: every 21st one of 401 (0, 21, ..., 399).
    let fl = s.get(&format!("/api/v1/jobs/{id}/frames")).await.json();
    assert_eq!(fl["count"], 20, "{}", fl["count"]);
    assert_eq!(fl["frames"][19]["index"], 399);
    s.server.shutdown().await;
}
