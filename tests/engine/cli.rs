//! The command line and everything a run writes.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_meniscus"))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("meniscus-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn run_writes_summary_csv_and_frames() {
    let dir = tmp("run");
    let out = bin()
        .args([
            "preset",
            "stratified",
            "--set",
            "resolution=8",
            "--set",
            "end=0.04",
            "--set",
            "jitter=0.1",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let scene = dir.join("scene.json");
    std::fs::write(&scene, &out.stdout).unwrap();
    let st = bin()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
            "--quiet",
        ])
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(0));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    for k in [
        "status",
        "steps",
        "time",
        "wall_seconds",
        "particles",
        "stages",
        "final",
        "analytic",
        "errors",
    ] {
        assert!(summary.get(k).is_some(), "summary lacks {k}");
    }
    assert_eq!(summary["status"], "completed");
    for k in ["max_speed", "kinetic_energy", "divergence_rms"] {
        assert!(summary["final"][k].is_number(), "final lacks {k}");
    }
    let n = summary["particles"].as_u64().unwrap() as usize;
    let csv = std::fs::read_to_string(dir.join("out/diagnostics.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for k in [
        "time",
        "step",
        "dt",
        "max_speed",
        "kinetic_energy",
        "divergence_rms",
        "pressure_iterations",
    ] {
        assert!(header.contains(&k), "CSV header lacks {k}");
    }
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 11);
    assert!(rows.iter().all(|r| r.split(',').count() == header.len()));
    let vtu = std::fs::read_to_string(dir.join("out/frames/frame_00010.vtu")).unwrap();
    let doc = roxmltree::Document::parse(&vtu).expect("VTU is XML");
    let piece = doc.descendants().find(|n| n.has_tag_name("Piece")).unwrap();
    assert_eq!(
        piece
            .attribute("NumberOfPoints")
            .unwrap()
            .parse::<usize>()
            .unwrap(),
        n
    );
    let names: Vec<&str> = doc
        .descendants()
        .filter_map(|n| n.attribute("Name"))
        .collect();
    for k in ["velocity", "pressure", "phase"] {
        assert!(names.contains(&k), "VTU lacks {k}");
    }
    let points = doc
        .descendants()
        .find(|n| n.has_tag_name("Points"))
        .unwrap();
    let coords = points
        .descendants()
        .find(|n| n.has_tag_name("DataArray"))
        .unwrap()
        .text()
        .unwrap();
    assert_eq!(coords.split_whitespace().count(), 3 * n);
    assert!(dir.join("out/frames.pvd").exists());
}

#[test]
fn invalid_scene_exits_2_and_names_the_field() {
    let dir = tmp("bad");
    let scene = dir.join("bad.json");
    std::fs::write(&scene, r#"{"domain": {"min": [0,0], "max": [1,1]}, "spacing": 0.1, "phases": [{"name": "a", "density": -1}], "time": {"end": 1}}"#).unwrap();
    let out = bin()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("phases[0].density"));
}

#[test]
fn presets_are_listed() {
    let out = bin().arg("presets").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for p in ["hydrostatic", "stratified", "poiseuille", "taylor-green"] {
        assert!(text.contains(p));
    }
}

#[test]
fn validate_lists_the_stiff_suite_with_a_command_per_case() {
    let out = bin()
        .args(["validate", "--suite", "stiff", "--list"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), meniscus::validate::stiff::stiff_cases().len());
    assert!(lines
        .iter()
        .all(|l| l.split_whitespace().nth(1) == Some("meniscus")));
    assert!(text.contains("map-rho1000-mu1000"));
    // The default suite is still the validation list.
    let out = bin().args(["validate", "--list"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("static-drop"), "{text}");
    assert!(!text.contains("map-rho"));
}
