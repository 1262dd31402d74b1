//! The WebSocket stream of a job: a `meta` text message, then binary frames, `diagnostics` text
//! messages and a final `status` message.
//!
//! A live job: the latest frame first (if any), the whole diagnostics history, then what follows.
//! Frames come from a `watch` channel, so a slow client only ever misses frames (the newest one
//! wins); diagnostics and status come from a `broadcast` channel and, when a client lags behind
//! it, from the job's history: they are never dropped. A finished job is replayed from the store.

use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::rejection::{PathRejection, QueryRejection};
use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, Query, State};
use axum::response::Response;
use futures_util::stream::SplitSink;
use futures_util::{SinkExt, StreamExt};
use serde_json::json;
use tokio::sync::broadcast::error::RecvError;
use tokio::time::{timeout, Instant};

use super::error::ApiError;
use super::http::{job_of, path_id, query_map};
use super::jobs::{Event, LiveJob};
use super::metrics::ClientGuard;
use super::store::JobRecord;
use super::worker::{diagnostics_message, status_message};
use super::AppState;

/// A send that takes longer than this closes the client.
const SEND_TIMEOUT: Duration = Duration::from_secs(10);
/// Smallest frame rate a client may ask for.
pub const MIN_FPS: f64 = 0.01;
/// Ping period.
const PING_EVERY: Duration = Duration::from_secs(20);

type Tx = SplitSink<WebSocket, Message>;

/// A send failed or timed out: the client is gone.
struct Gone;

async fn send(tx: &mut Tx, m: Message) -> Result<(), Gone> {
    match timeout(SEND_TIMEOUT, tx.send(m)).await {
        Ok(Ok(())) => Ok(()),
        _ => Err(Gone),
    }
}

async fn text(tx: &mut Tx, s: &str) -> Result<(), Gone> {
    send(tx, Message::Text(s.into())).await
}

/// `GET /api/v1/jobs/{id}/stream` (`?fps=N` lowers the frame rate, `?frames=false` skips the
/// replay of stored frames of a finished job).
pub async fn handler(
    State(st): State<AppState>,
    p: Result<Path<String>, PathRejection>,
    q: Result<Query<HashMap<String, String>>, QueryRejection>,
    ws: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let id = path_id(p)?;
    let q = query_map(q)?;
    job_of(&st, &id)?;
    let fps = match q.get("fps") {
        None => st.config.stream_fps,
        Some(v) => v
            .parse::<f64>()
            .ok()
            .filter(|f| f.is_finite() && *f > 0.0)
            .ok_or_else(|| ApiError::BadRequest("fps must be a positive number".into()))?
            .min(st.config.stream_fps)
            // A period of at most 100 s: Duration::from_secs_f64 must never see an overflow.
            .max(MIN_FPS),
    };
    let replay = q.get("frames").is_none_or(|v| v != "false" && v != "0");
    let ws = ws.map_err(|e| ApiError::BadRequest(format!("expected a WebSocket upgrade: {e}")))?;
    Ok(ws
        .max_message_size(64 * 1024)
        .on_upgrade(move |socket| async move {
            let _guard = ClientGuard::new(&st.metrics);
            session(st.clone(), id, socket, fps, replay).await;
        }))
}

async fn session(st: AppState, id: String, socket: WebSocket, fps: f64, replay: bool) {
    let (mut tx, mut rx) = socket.split();
    // Reads only to notice a close; everything a client sends is ignored.
    let (closed_tx, mut closed) = tokio::sync::oneshot::channel::<()>();
    let reader = tokio::spawn(async move {
        while let Some(Ok(m)) = rx.next().await {
            if matches!(m, Message::Close(_)) {
                break;
            }
        }
        let _ = closed_tx.send(());
    });
    let result = loop {
        // The store decides: a worker records the end there before it publishes the final
        // status to the hub, so a job that has just ended may still look live in the hub. Such
        // a job is replayed from the store (every stored frame), never streamed as live (only
        // the latest frame).
        match st.store.get(&id) {
            Ok(Some(rec)) if rec.status.is_finished() => {
                break stored_session(&st, &rec, &mut tx, &mut closed, fps, replay).await;
            }
            Ok(Some(_)) => {
                if let Some(live) = st.hub.get(&id).filter(|l| !l.is_finished()) {
                    break live_session(&st, &live, &mut tx, &mut closed, fps).await;
                }
                // Queued or running elsewhere (another process sharing the store): wait.
                tokio::select! {
                    _ = tokio::time::sleep(Duration::from_millis(250)) => {}
                    _ = &mut closed => break Err(Gone),
                    _ = st.shutdown.cancelled() => break Ok(()),
                }
            }
            _ => break Ok(()),
        }
    };
    if result.is_ok() {
        let _ = send(
            &mut tx,
            Message::Close(Some(CloseFrame {
                code: 1000,
                reason: "done".into(),
            })),
        )
        .await;
    }
    reader.abort();
}

async fn live_session(
    st: &AppState,
    live: &Arc<LiveJob>,
    tx: &mut Tx,
    closed: &mut tokio::sync::oneshot::Receiver<()>,
    fps: f64,
) -> Result<(), Gone> {
    // The meta message exists once a worker has built the simulation; until then only a final
    // status (a job cancelled while queued) matters. The history is complete, so subscribing
    // after the meta loses nothing.
    let (_, status, mut early) = live.subscribe();
    let mut meta_rx = live.meta.subscribe();
    let meta = loop {
        let current = meta_rx.borrow_and_update().clone();
        if let Some(m) = current {
            break Some(m);
        }
        if let Some(s) = &status {
            text(tx, s).await?;
            return Ok(());
        }
        tokio::select! {
            r = meta_rx.changed() => if r.is_err() { break None },
            ev = early.recv() => if let Ok(Event::Status(s)) = ev {
                text(tx, &s).await?;
                return Ok(());
            },
            _ = &mut *closed => return Err(Gone),
            _ = st.shutdown.cancelled() => return Ok(()),
        }
    };
    drop(early);
    if let Some(m) = meta {
        text(tx, &m).await?;
    }
    let (history, status, mut events) = live.subscribe();
    let mut frames = live.frame.subscribe();
    let latest = frames.borrow_and_update().clone();
    if let Some(f) = latest {
        send(tx, Message::Binary(f)).await?;
        st.metrics.frames_sent.fetch_add(1, Ordering::Relaxed);
    }
    let mut last: Option<u64> = None;
    for (k, t) in history {
        text(tx, &t).await?;
        last = Some(k);
    }
    if let Some(s) = status {
        text(tx, &s).await?;
        return Ok(());
    }
    let period = Duration::from_secs_f64(1.0 / fps.max(MIN_FPS));
    let mut next_frame = Instant::now();
    let mut pending = false;
    let mut ping = tokio::time::interval_at(Instant::now() + PING_EVERY, PING_EVERY);
    loop {
        tokio::select! {
            ev = events.recv() => match ev {
                Ok(Event::Diagnostics { index, text: t }) => {
                    if last.is_none_or(|l| index > l) {
                        text(tx, &t).await?;
                        last = Some(index);
                    }
                }
                Ok(Event::Status(s)) => {
                    let unsent = pending || frames.has_changed().unwrap_or(false);
                    let latest = frames.borrow_and_update().clone().filter(|_| unsent);
                    if let Some(f) = latest {
                        send(tx, Message::Binary(f)).await?;
                    }
                    text(tx, &s).await?;
                    return Ok(());
                }
                Err(RecvError::Lagged(_)) => {
                    st.metrics.stream_catchups.fetch_add(1, Ordering::Relaxed);
                    for (k, t) in live.history_after(last) {
                        text(tx, &t).await?;
                        last = Some(k);
                    }
                }
                Err(RecvError::Closed) => return Ok(()),
            },
            r = frames.changed() => {
                if r.is_err() {
                    return Ok(());
                }
                if pending {
                    st.metrics.frames_dropped.fetch_add(1, Ordering::Relaxed);
                } else if Instant::now() >= next_frame {
                    let latest = frames.borrow_and_update().clone();
                    if let Some(f) = latest {
                        send(tx, Message::Binary(f)).await?;
                        st.metrics.frames_sent.fetch_add(1, Ordering::Relaxed);
                    }
                    next_frame = Instant::now() + period;
                } else {
                    pending = true;
                }
            },
            _ = tokio::time::sleep_until(next_frame), if pending => {
                pending = false;
                let latest = frames.borrow_and_update().clone();
                if let Some(f) = latest {
                    send(tx, Message::Binary(f)).await?;
                    st.metrics.frames_sent.fetch_add(1, Ordering::Relaxed);
                }
                next_frame = Instant::now() + period;
            },
            _ = ping.tick() => send(tx, Message::Ping(Default::default())).await?,
            _ = &mut *closed => return Err(Gone),
            _ = st.shutdown.cancelled() => return Ok(()),
        }
    }
}

/// Replay a finished job from its store record `rec` (already read by `session`): meta, every
/// stored diagnostics row, the stored frames when `replay`, then the final status.
async fn stored_session(
    st: &AppState,
    rec: &JobRecord,
    tx: &mut Tx,
    closed: &mut tokio::sync::oneshot::Receiver<()>,
    fps: f64,
    replay: bool,
) -> Result<(), Gone> {
    let id = rec.id.as_str();
    let meta = rec.meta.clone().unwrap_or_else(|| {
        json!({"type": "meta", "job": id, "particles": null, "fields": [], "phase": false})
            .to_string()
    });
    text(tx, &meta).await?;
    for row in st.store.diagnostics(id).unwrap_or_default() {
        text(tx, &diagnostics_message(row.index, &row.record)).await?;
    }
    if replay {
        let period = Duration::from_secs_f64(1.0 / fps.max(MIN_FPS));
        let indices = st.files.frame_indices(id).unwrap_or_default();
        for k in indices {
            let files = st.files.clone();
            let fid = id.to_string();
            let bytes = tokio::task::spawn_blocking(move || files.frame(&fid, k)).await;
            if let Ok(Ok(Some(b))) = bytes {
                send(tx, Message::Binary(b.into())).await?;
                st.metrics.frames_sent.fetch_add(1, Ordering::Relaxed);
            }
            tokio::select! {
                _ = tokio::time::sleep(period) => {}
                _ = &mut *closed => return Err(Gone),
                _ = st.shutdown.cancelled() => return Ok(()),
            }
        }
    }
    text(tx, &status_message(rec)).await
}
