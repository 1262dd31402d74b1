//! Restart with the same data directory: finished jobs are all there, queued jobs run, and a
//! job that was running resumes from its last checkpoint without duplicated diagnostics and
//! ends exactly where an uninterrupted run ends.

use std::time::Duration;

use meniscus::service::{self, store::JobStore};

use super::api::{assert_same_run, direct_summary, preset_scene};
use super::{long, test_config, tiny, TestServer};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_crash_loses_nothing() {
    let s = TestServer::start().await;
    let done = s.submit(tiny()).await;
    let done_job = s.wait_finished(&done, Duration::from_secs(20)).await;
    assert_eq!(done_job["status"], "completed");
    let long_scene = long(3.0);
    let running = s.submit(long_scene.clone()).await;
    let queued = s.submit(tiny()).await;
    // Wait for a checkpoint (every 20 steps in tests) past step 40, then crash.
    s.wait_for(&running, Duration::from_secs(30), |j| {
        j["checkpoint_step"].as_u64() >= Some(40)
    })
    .await;
    let dir = s.dir;
    s.server.crash().await;
    {
        // The store says what a crash leaves: one job running, one queued.
        let st =
            service::sqlite::SqliteStore::open(&dir.path().join("meniscus.sqlite")).expect("open");
        assert_eq!(st.journal_mode().expect("mode"), "wal");
        let r = st.get(&running).expect("get").expect("running job");
        assert_eq!(r.status.as_str(), "running");
        assert!(r.progress < 1.0);
        let ckpt = r.checkpoint_step.expect("checkpoint step");
        assert!(ckpt >= 40 && ckpt % 20 == 0);
        assert_eq!(
            st.get(&queued)
                .expect("get")
                .expect("queued")
                .status
                .as_str(),
            "queued"
        );
        assert!(dir
            .path()
            .join("jobs")
            .join(&running)
            .join("checkpoint.bin")
            .exists());
        assert!(st.diagnostics(&running).expect("diag").len() >= 2);
    }
    // Restart on the same directory.
    let server = service::start(test_config(dir.path()))
        .await
        .expect("restart");
    let s = TestServer { server, dir };
    let before = s.job(&done).await;
    assert_eq!(
        before["summary"], done_job["summary"],
        "finished jobs are all there"
    );
    let j = s.wait_finished(&running, Duration::from_secs(60)).await;
    assert_eq!(j["status"], "completed", "{j}");
    assert_eq!(j["attempts"], 2);
    let resumed = j["resumed_from_step"]
        .as_u64()
        .expect("resumed from a checkpoint");
    assert!(resumed >= 40, "resumed from step {resumed}");
    // Diagnostics: one per output index, none duplicated, none missing.
    let d = s
        .get(&format!("/api/v1/jobs/{running}/diagnostics"))
        .await
        .json();
    let steps: Vec<u64> = d
        .as_array()
        .expect("array")
        .iter()
        .map(|r| r["step"].as_f64().expect("step") as u64)
        .collect();
    assert_eq!(steps.len(), 11, "{steps:?}");
    assert!(steps.windows(2).all(|w| w[1] > w[0]), "{steps:?}");
    let csv = s
        .get(&format!("/api/v1/jobs/{running}/diagnostics?format=csv"))
        .await
        .text();
    assert_eq!(csv.lines().count(), 12);
    // The resumed run ends exactly where an uninterrupted one ends.
    let direct = direct_summary(&preset_scene(&long_scene));
    assert_same_run(&j["summary"], &direct);
    let q = s.wait_finished(&queued, Duration::from_secs(20)).await;
    assert_eq!(q["status"], "completed");
    assert_eq!(q["attempts"], 1);
    // The checkpoint of a finished job is removed; its frames stay.
    assert!(!s
        .dir
        .path()
        .join("jobs")
        .join(&running)
        .join("checkpoint.bin")
        .exists());
    assert_eq!(
        s.get(&format!("/api/v1/jobs/{running}/frames"))
            .await
            .json()["count"],
        11
    );
    s.server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_graceful_shutdown_requeues_the_running_job() {
    let s = TestServer::start_with(|c| c.checkpoint_every = 100_000).await;
    // Long enough (500 steps, about 1 s on an idle machine) to be seen running: the store's
    // step moves with the 500 ms heartbeat, and with long(2.0) (0.4 s) the first record showing
    // step >= 20 could be the completed one, so the shutdown had nothing to give back (a CI
    // failure of session 41). The condition asks for a running job, not only for its step.
    let scene = long(5.0);
    let id = s.submit(scene.clone()).await;
    s.wait_for(&id, Duration::from_secs(30), |j| {
        j["status"] == "running" && j["step"].as_u64() >= Some(20)
    })
    .await;
    let dir = s.dir;
    s.server.shutdown().await;
    {
        let st =
            service::sqlite::SqliteStore::open(&dir.path().join("meniscus.sqlite")).expect("open");
        let r = st.get(&id).expect("get").expect("job");
        assert_eq!(r.status.as_str(), "queued", "given back to the queue");
        assert!(
            r.checkpoint_step.is_some_and(|k| k >= 20),
            "checkpointed at shutdown"
        );
    }
    let server = service::start(test_config(dir.path()))
        .await
        .expect("restart");
    let s = TestServer { server, dir };
    let j = s.wait_finished(&id, Duration::from_secs(60)).await;
    assert_eq!(j["status"], "completed");
    assert!(j["resumed_from_step"].as_u64() >= Some(20));
    assert_same_run(&j["summary"], &direct_summary(&preset_scene(&scene)));
    s.server.shutdown().await;
}
