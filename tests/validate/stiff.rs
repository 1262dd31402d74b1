//! The stability suite (`meniscus validate --suite stiff`): the case list covers the ranges of
//! issue #7, every case's printed command builds exactly its scene, the per-step statistics,
//! and one tiny run written as the report (table, map, plots).

use std::collections::BTreeMap;

use meniscus::scene::{presets, validate_scene, Limits};
use meniscus::validate::stiff::{
    run_all, select, stiff_cases, write_report, StabilityReport, StepStats, StiffRun,
};

fn values(group: &str) -> Vec<f64> {
    stiff_cases()
        .iter()
        .filter(|c| c.group == group)
        .map(|c| c.value)
        .collect()
}

#[test]
fn stiff_cases_cover_the_ranges_of_the_issue() {
    let all = stiff_cases();
    let mut ids: Vec<&str> = all.iter().map(|c| c.id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), all.len(), "case ids are unique");
    let span = |v: &[f64]| {
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    // The 4 x 4 map: every (density ratio, viscosity ratio) pair of 1, 10, 100, 1000.
    let map: Vec<(f64, f64)> = all
        .iter()
        .filter(|c| c.group == "density-viscosity")
        .map(|c| (c.value, c.value2.expect("viscosity ratio")))
        .collect();
    assert_eq!(map.len(), 16);
    for d in [1.0, 10.0, 100.0, 1000.0] {
        for m in [1.0, 10.0, 100.0, 1000.0] {
            assert!(map.contains(&(d, m)), "map misses ({d}, {m})");
        }
    }
    assert_eq!(span(&values("theta")), (5.0, 175.0));
    assert_eq!(span(&values("ohnesorge")), (1e-3, 10.0));
    assert_eq!(span(&values("bond")), (0.0, 100.0));
    assert_eq!(span(&values("radius")), (4.0, 40.0));
    assert_eq!(span(&values("sigma")), (1e-4, 10.0));
    assert!(values("water-air").len() >= 4);
    // Every case is a preset and parameters that the scene validator accepts, and the
    // printed command (`meniscus preset NAME --set k=v ...`) builds the same scene.
    for c in &all {
        let scene =
            presets::build(&c.preset, &c.params).unwrap_or_else(|e| panic!("{}: {e}", c.id));
        validate_scene(&scene, &Limits::default()).unwrap_or_else(|e| panic!("{}: {e}", c.id));
        let cmd = c.command();
        let rest = cmd
            .strip_prefix(&format!("meniscus preset {} ", c.preset))
            .expect("command form");
        let mut p = BTreeMap::new();
        for a in rest.split(" --set ") {
            let (k, v) =
                presets::parse_assignment(a.trim_start_matches("--set ")).expect("assignment");
            p.insert(k, v);
        }
        let again = presets::build(&c.preset, &p).expect("command scene");
        assert_eq!(
            serde_json::to_value(&again).unwrap(),
            serde_json::to_value(&scene).unwrap(),
            "{}: the command builds another scene",
            c.id
        );
    }
    // The Ohnesorge number is what the viscosity says: nu = Oh sqrt(sigma R / rho).
    for c in all.iter().filter(|c| c.group == "ohnesorge") {
        let nu = c.params["kinematic_viscosity"].as_f64().unwrap();
        let oh = nu / (1.0f64 * 0.2).sqrt();
        assert!((oh / c.value - 1.0).abs() < 1e-6, "{}: Oh {oh}", c.id);
    }
    // Selection by prefix and by group.
    assert_eq!(select(stiff_cases(), &["theta".into()]).unwrap().len(), 7);
    assert_eq!(select(stiff_cases(), &["map".into()]).unwrap().len(), 16);
    assert!(select(stiff_cases(), &["nope".into()]).is_err());
}

#[test]
fn step_stats_give_the_dominant_limit_and_the_median_dt() {
    let mut s = StepStats::default();
    assert_eq!(s.dominant(), None);
    assert_eq!(s.dt_min_median(), (None, None));
    for (dt, lim) in [
        (4e-3, "capillary"),
        (1e-3, "cfl"),
        (3e-3, "capillary"),
        (2e-3, "output"),
    ] {
        s.add_step(dt, lim);
    }
    assert_eq!(s.dominant().as_deref(), Some("capillary"));
    assert_eq!(s.dt_min_median(), (Some(1e-3), Some(2.5e-3)));
    s.add_state(2.0, 1.0);
    s.add_state(f64::NAN, f64::INFINITY);
    s.add_state(1.0, 3.0);
    assert_eq!((s.max_ke, s.last_ke, s.max_speed), (2.0, 1.0, 3.0));
}

fn fake(base: &StiffRun, id: &str, rho: f64, mu: f64, status: &str) -> StiffRun {
    let mut r = base.clone();
    r.id = id.into();
    r.group = "density-viscosity".into();
    r.value = rho;
    r.value2 = Some(mu);
    r.status = status.into();
    if status != "completed" {
        r.reason = Some("diverged (pressure_solver) at step 7, t = 1e-3 s: synthetic".into());
        r.errors.clear();
    }
    r
}

#[test]
fn a_tiny_stiff_run_is_written_as_table_map_and_plots() {
    let cases = select(stiff_cases(), &["radius-4".into()]).unwrap();
    let mut seen = 0;
    let mut rep = run_all(&cases, 1, false, &mut |_| {
        seen += 1;
        Ok(())
    })
    .expect("run");
    assert_eq!(seen, 1);
    let r = rep.runs[0].clone();
    assert_eq!(r.status, "completed", "{:?}", r.reason);
    assert!(r.steps > 0 && r.particles > 0);
    assert_eq!(r.dt_limits.values().sum::<u64>(), r.steps);
    assert!(r.dt_limit.is_some() && r.dt_min.unwrap() <= r.dt_median.unwrap());
    assert!(r.max_kinetic_energy.is_some_and(f64::is_finite));
    assert!(r.max_speed.is_some_and(f64::is_finite));
    assert!(r.error("capillary_number").is_some());
    assert!(r
        .command
        .starts_with("meniscus preset static-drop --set resolution=4"));
    // A synthetic map around it: one diverged cell.
    rep.runs
        .push(fake(&r, "map-rho1-mu1", 1.0, 1.0, "completed"));
    rep.runs
        .push(fake(&r, "map-rho1000-mu1", 1000.0, 1.0, "diverged"));
    rep.runs
        .push(fake(&r, "map-rho1-mu1000", 1.0, 1000.0, "step_cap"));
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("stability");
    let doc = dir.path().join("STABILITY.md");
    write_report(&mut rep, &out, Some(&doc)).expect("write");
    let md = std::fs::read_to_string(&doc).unwrap();
    assert!(md.contains("| radius-4 |"), "{md}");
    assert!(md.contains("synthetic"), "the reason is shown");
    assert!(md.contains("meniscus preset static-drop --set resolution=4"));
    assert!(
        md.contains("](stability/map_density_viscosity.svg)"),
        "{md}"
    );
    let svg = std::fs::read_to_string(out.join("map_density_viscosity.svg")).unwrap();
    let doc_svg = roxmltree::Document::parse(&svg).expect("SVG parses");
    let classes: Vec<&str> = doc_svg
        .descendants()
        .filter(|n| n.attribute("class") == Some("cell"))
        .filter_map(|n| n.attribute("data-class"))
        .collect();
    assert_eq!(classes.len(), 3);
    assert!(classes.contains(&"diverged") && classes.contains(&"step_cap"));
    for f in ["speed_radius.svg", "error_radius.svg"] {
        roxmltree::Document::parse(&std::fs::read_to_string(out.join(f)).unwrap())
            .unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    let csv = std::fs::read_to_string(out.join("report.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + rep.runs.len());
    let back = StabilityReport::read(&out.join("report.json")).expect("read back");
    assert_eq!(back, rep);
}

fn bare(id: &str, cpu: f64) -> StiffRun {
    serde_json::from_value(serde_json::json!({
        "id": id, "group": "theta", "factor": "theta", "value": 1.0, "title": id,
        "preset": "sessile-drop", "params": {}, "command": "", "status": "completed",
        "particles": 1, "steps": 1, "time": 1.0, "end_time": 1.0, "wall_seconds": 2.0 * cpu,
        "cpu_seconds": cpu, "error_keys": []
    }))
    .expect("run")
}

#[test]
fn merged_reports_replace_by_id_and_keep_the_case_order() {
    let mut a = StabilityReport::new(1);
    a.runs = vec![
        bare("theta-5", 1.0),
        bare("map-rho1-mu1", 2.0),
        bare("oh-1", 4.0),
    ];
    a.total_cpu_seconds = 7.0;
    let mut b = StabilityReport::new(1);
    b.runs = vec![bare("oh-1", 8.0), bare("sigma-1", 16.0)];
    meniscus::validate::stiff::merge(&mut a, b);
    let ids: Vec<&str> = a.runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["map-rho1-mu1", "theta-5", "oh-1", "sigma-1"]);
    assert_eq!(a.runs[2].cpu_seconds, Some(8.0));
    assert_eq!(a.total_cpu_seconds, 27.0);
}
