//! The validation report: order fits, the report format, the plots, one tiny end-to-end run,
//! and `GET /api/v1/report` served from what `validate` wrote.

mod stiff;

use std::collections::BTreeMap;

use meniscus::validate::report::{iso_utc, Report};
use meniscus::validate::svg::{render, PlotSpec, Series};
use meniscus::validate::{
    fit_order, metric_value, pairwise_orders, plots, relative_prefix, run_all, select,
    write_report, CaseReport, CaseSpec, MetricResult, MetricSpec, RunReport, Unit,
};
use serde_json::json;

#[test]
fn order_fit_recovers_the_exponent_of_synthetic_errors() {
    // e = 0.3 r^-2: order 2 exactly, from any three resolutions, sign ignored.
    let pts: Vec<(f64, f64)> = [8.0, 10.0, 14.0, 20.0]
        .iter()
        .map(|r: &f64| (*r, -0.3 * r.powf(-2.0)))
        .collect();
    let p = fit_order(&pts).expect("order");
    assert!((p - 2.0).abs() < 1e-12, "{p}");
    // First order with a +-5 % wobble: the least-squares order stays near 1, the pairwise
    // orders show the wobble.
    let wob = [1.05, 0.95, 1.05, 0.95];
    let pts: Vec<(f64, f64)> = [8.0, 10.0, 14.0, 20.0]
        .iter()
        .zip(wob)
        .map(|(r, w)| (*r, w * 0.1 / r))
        .collect();
    let p = fit_order(&pts).expect("order");
    assert!((p - 1.0).abs() < 0.15 && (p - 1.0).abs() > 1e-3, "{p}");
    let pw = pairwise_orders(&pts.iter().map(|&(r, e)| (r, Some(e))).collect::<Vec<_>>());
    assert_eq!(pw.len(), 3);
    let exact = (1.05f64 / 0.95 * 10.0 / 8.0).ln() / (10.0f64 / 8.0).ln();
    assert!((pw[0].expect("pairwise") - exact).abs() < 1e-12);
    // A missing error breaks the pairs next to it; one point is not a fit.
    let pw = pairwise_orders(&[(8.0, Some(0.1)), (10.0, None), (12.0, Some(0.05))]);
    assert_eq!(pw, vec![None, None]);
    assert_eq!(fit_order(&[(8.0, 0.1)]), None);
    assert_eq!(fit_order(&[(8.0, 0.1), (10.0, 0.0)]), None);
}

#[test]
fn contact_angle_metric_is_the_worse_side() {
    let mut e = BTreeMap::new();
    e.insert("contact_angle_left".to_string(), Some(1.5));
    e.insert("contact_angle_right".to_string(), Some(-3.8));
    assert_eq!(metric_value(&e, "contact_angle"), Some(-3.8));
    e.insert("contact_angle_right".to_string(), None);
    assert_eq!(metric_value(&e, "contact_angle"), None);
    assert_eq!(metric_value(&e, "contact_angle_left"), Some(1.5));
}

fn spec(id: &str, unit: Unit, target: f64) -> CaseSpec {
    CaseSpec {
        id: id.into(),
        title: format!("{id} (synthetic)"),
        preset: "static-drop".into(),
        params: BTreeMap::new(),
        resolution_name: "R/dx".into(),
        resolutions: vec![8.0, 10.0, 14.0],
        metrics: vec![MetricSpec {
            key: "pressure_jump".into(),
            unit,
            target,
            source: "test".into(),
        }],
        record_angles: false,
    }
}

fn run(res: f64, error: Option<f64>, status: &str, target: f64) -> RunReport {
    RunReport {
        resolution: res,
        params: BTreeMap::from([("resolution".to_string(), json!(res))]),
        status: status.into(),
        reason: (status != "completed").then(|| "diverged (pressure_solver) at step 3".into()),
        particles: (res * res * 16.0) as usize,
        wall_particles: 0,
        steps: 20,
        time: 0.1,
        wall_seconds: res / 10.0,
        cpu_seconds: Some(res / 11.0),
        metrics: vec![MetricResult {
            key: "pressure_jump".into(),
            error,
            met: error.is_some_and(|e| e.abs() <= target),
        }],
        errors: BTreeMap::from([("pressure_jump".to_string(), error)]),
        exact: BTreeMap::from([("pressure_jump".to_string(), Some(4.0))]),
        measured: BTreeMap::new(),
        angle_history: Vec::new(),
        warnings: Vec::new(),
    }
}

/// A sessile case of `code` with one run at R/dx 8: a contact-angle error (deg) and an angle
/// history from 90 deg at t = 0 to `angle` on both sides at t = 1.
fn angle_case(id: &str, code: &str, error: f64, angle: f64) -> CaseReport {
    let mut sp = spec(id, Unit::Degrees, 2.0);
    sp.metrics[0].key = "contact_angle".into();
    let mut r = run(8.0, Some(error), "completed", 2.0);
    r.metrics[0].key = "contact_angle".into();
    r.angle_history = vec![
        [Some(0.0), Some(90.0), Some(90.0)],
        [Some(1.0), Some(angle), Some(angle)],
    ];
    CaseReport::new(&sp, code, vec![r])
}

fn synthetic_report() -> Report {
    let s = spec("static-drop", Unit::Relative, 0.01);
    let ours = CaseReport::new(
        &s,
        "meniscus",
        vec![
            run(8.0, Some(0.04), "completed", 0.01),
            run(10.0, Some(0.0256), "completed", 0.01),
            run(14.0, None, "diverged", 0.01),
        ],
    );
    Report::new(vec![ours], true, 1, 2.5)
}

#[test]
fn report_round_trips_through_json_and_shows_misses() {
    let mut r = synthetic_report();
    let order = r.cases[0].order("pressure_jump").expect("order");
    assert!((order - 2.0).abs() < 1e-9, "{order}");
    // A peer in the same format merges onto the same case id.
    let peer_spec = spec("static-drop", Unit::Relative, 0.01);
    let peer = Report::new(
        vec![CaseReport::new(
            &peer_spec,
            "gerris",
            vec![
                run(8.0, Some(0.01), "completed", 0.01),
                run(16.0, Some(0.004), "completed", 0.01),
            ],
        )],
        false,
        1,
        1.0,
    );
    let text = serde_json::to_string(&peer).expect("json");
    r.merge_peers(vec![Report::from_json(&text).expect("peer parses")]);
    assert_eq!(r.cases.len(), 2);
    let back = Report::from_json(&serde_json::to_string_pretty(&r).expect("json")).expect("parse");
    assert_eq!(back, r);
    let md = r.to_markdown("plots/");
    assert!(md.contains("QUICK"), "{md}");
    // The diverged run is in the table as diverged, not met, with its reason.
    assert!(
        md.contains("| static-drop | meniscus | R/dx = 14 |"),
        "{md}"
    );
    assert!(md.contains("diverged (pressure_solver) at step 3"), "{md}");
    assert!(md.contains("**no**"));
    // Side by side: the peer's smaller error is said plainly.
    assert!(md.contains("## Side by side with peer codes"), "{md}");
    assert!(
        md.contains("static-drop, pressure_jump: **gerris is better**"),
        "{md}"
    );
    let csv = r.to_csv();
    assert_eq!(csv.lines().count(), 1 + 5, "{csv}");
    assert!(csv
        .lines()
        .any(|l| l.starts_with("static-drop,gerris,R/dx,16,")));
}

/// `meniscus validate --from base --FLAG rerun --out DIR` on the two reports written to a
/// temporary directory; the report it writes.
fn merge_on_the_command_line(base: &Report, rerun: &Report, flag: &str) -> Report {
    let dir = tempfile::tempdir().expect("tempdir");
    let (b, m) = (dir.path().join("base.json"), dir.path().join("rerun.json"));
    std::fs::write(&b, serde_json::to_string(base).expect("json")).expect("write");
    std::fs::write(&m, serde_json::to_string(rerun).expect("json")).expect("write");
    let out = dir.path().join("out");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_meniscus"))
        .args(["validate", "--quiet", "--from"])
        .arg(&b)
        .arg(flag)
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .status()
        .expect("meniscus runs");
    assert!(st.success());
    Report::read(&out.join("report.json")).expect("merged report")
}

/// The static-drop case of a merged report.
fn static_drop(r: &Report) -> &CaseReport {
    r.cases
        .iter()
        .find(|c| c.id == "static-drop")
        .expect("static-drop")
}

#[test]
fn validate_merge_replaces_a_re_run_case_in_the_full_report() {
    // `meniscus validate --from report.json --merge rerun.json`: the re-run case replaces the
    // one of the same code and id (not added beside it), the others are kept.
    let mut base = synthetic_report();
    let other = spec("square-drop", Unit::Relative, 0.01);
    base.cases.push(CaseReport::new(
        &other,
        "meniscus",
        vec![run(6.0, Some(0.005), "completed", 0.01)],
    ));
    let s = spec("static-drop", Unit::Relative, 0.01);
    let rerun = Report::new(
        vec![CaseReport::new(
            &s,
            "meniscus",
            vec![
                run(8.0, Some(0.004), "completed", 0.01),
                run(10.0, Some(0.00256), "completed", 0.01),
                run(14.0, Some(0.0013), "completed", 0.01),
            ],
        )],
        false,
        1,
        1.0,
    );
    let r = merge_on_the_command_line(&base, &rerun, "--merge");
    assert_eq!(r.cases.len(), 2, "{:?}", r.case_ids());
    let sd = static_drop(&r);
    assert!(sd.runs.iter().all(|x| x.status == "completed"));
    assert_eq!(sd.runs[2].error("pressure_jump"), Some(0.0013));
    assert!(r.cases.iter().any(|c| c.id == "square-drop"));
}

#[test]
fn validate_merge_runs_replaces_only_the_re_run_resolutions() {
    // `meniscus validate --from report.json --merge-runs rerun.json`: the re-run at R/dx 10
    // and 20 replaces the run at 10 and adds 20; the runs at 8 and 14 are kept, ascending, and
    // the orders are refitted over all four; a case new to the report is added.
    let base = synthetic_report();
    let s = spec("static-drop", Unit::Relative, 0.01);
    let rerun = Report::new(
        vec![
            CaseReport::new(
                &s,
                "meniscus",
                vec![
                    run(10.0, Some(0.03), "completed", 0.01),
                    run(20.0, Some(0.005), "completed", 0.01),
                ],
            ),
            CaseReport::new(
                &spec("square-drop", Unit::Relative, 0.01),
                "meniscus",
                vec![run(6.0, Some(0.005), "completed", 0.01)],
            ),
        ],
        false,
        1,
        1.0,
    );
    let r = merge_on_the_command_line(&base, &rerun, "--merge-runs");
    assert_eq!(r.cases.len(), 2, "{:?}", r.case_ids());
    let sd = static_drop(&r);
    let res: Vec<f64> = sd.runs.iter().map(|x| x.resolution).collect();
    assert_eq!(res, [8.0, 10.0, 14.0, 20.0]);
    let errs: Vec<Option<f64>> = sd.runs.iter().map(|x| x.error("pressure_jump")).collect();
    assert_eq!(errs, [Some(0.04), Some(0.03), None, Some(0.005)]);
    assert_eq!(sd.runs[2].status, "diverged");
    // The order over 8, 10, 20 (the diverged run has no error): from the three points, not
    // from the two of the re-run.
    let pts = [(8.0, 0.04), (10.0, 0.03), (20.0, 0.005)];
    let want = fit_order(&pts).expect("order");
    let got = sd.orders[0].order.expect("fitted order");
    assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    assert!(r.cases.iter().any(|c| c.id == "square-drop"));
}

#[test]
fn validate_merge_runs_keeps_a_case_split_over_two_files() {
    // One case run at two resolutions in one file and a third in another (two processes, one
    // per core): merged into a report that lacks it, and into one that holds it, every run is
    // kept; where both files hold a resolution, the later file's run wins.
    let s = spec("square-drop", Unit::Relative, 0.01);
    let file = |runs: Vec<RunReport>| {
        Report::new(vec![CaseReport::new(&s, "meniscus", runs)], false, 1, 1.0)
    };
    let first = file(vec![
        run(4.0, Some(0.02), "completed", 0.01),
        run(5.0, Some(0.01), "completed", 0.01),
    ]);
    let second = file(vec![
        run(5.0, Some(0.009), "completed", 0.01),
        run(6.0, Some(0.005), "completed", 0.01),
    ]);
    let errors = |r: &Report| -> Vec<(f64, Option<f64>)> {
        let c = r
            .cases
            .iter()
            .find(|c| c.id == "square-drop")
            .expect("square-drop");
        c.runs
            .iter()
            .map(|x| (x.resolution, x.error("pressure_jump")))
            .collect()
    };
    let mut base = synthetic_report();
    base.merge_runs(vec![first.clone(), second.clone()]);
    assert_eq!(
        errors(&base),
        [(4.0, Some(0.02)), (5.0, Some(0.009)), (6.0, Some(0.005))]
    );
    assert_eq!(static_drop(&base).runs.len(), 3, "the other case untouched");
    // Into a report that already holds the case at 3 and 4: 3 kept, 4 and 5 replaced.
    let mut base = synthetic_report();
    base.cases.push(CaseReport::new(
        &s,
        "meniscus",
        vec![
            run(3.0, Some(0.04), "completed", 0.01),
            run(4.0, Some(0.03), "completed", 0.01),
        ],
    ));
    base.merge_runs(vec![first, second]);
    assert_eq!(
        errors(&base),
        [
            (3.0, Some(0.04)),
            (4.0, Some(0.02)),
            (5.0, Some(0.009)),
            (6.0, Some(0.005))
        ]
    );
}

#[test]
fn side_by_side_states_noise_cost_and_peer_angle_histories() {
    let mut r = synthetic_report();
    // A noisy peer (two schemes as two codes): the best error is within its noise.
    let mut noisy = run(12.5, Some(0.005), "completed", 0.01);
    noisy
        .errors
        .insert("pressure_jump_noise".into(), Some(0.12));
    let a = CaseReport::new(
        &spec("static-drop", Unit::Relative, 0.01),
        "pysph-adami",
        vec![run(6.25, Some(0.05), "completed", 0.01), noisy],
    );
    let b = CaseReport::new(
        &spec("static-drop", Unit::Relative, 0.01),
        "pysph-morris",
        vec![run(12.5, Some(-0.2), "completed", 0.01)],
    );
    // A peer's sessile case with an angle history.
    let ses = angle_case("sessile-60", "gerris", 0.7, 61.0);
    r.merge_peers(vec![Report::new(vec![a, b, ses], false, 1, 1.0)]);
    let md = r.to_markdown("");
    assert!(md.contains("+5.00e-3 ± 1.2e-1"), "{md}");
    assert!(
        md.contains("pysph-adami's best error is within its noise ± 1.2e-1: not resolved"),
        "{md}"
    );
    // No run of ours meets 1 %; the adami run at 12.5 does.
    assert!(
        md.contains("static-drop, pressure_jump within its target: **only pysph-adami meets it**"),
        "{md}"
    );
    assert!(
        md.contains("neither meniscus nor pysph-morris meets it"),
        "{md}"
    );
    assert!(md.contains("How each peer ran:"), "{md}");
    let all = plots(&r);
    let (_, _, svg) = all
        .iter()
        .find(|p| p.0 == "contact_angle_time_peers.svg")
        .expect("peer angle plot");
    assert_eq!(
        parse_series(svg),
        vec![("sessile-60 (gerris) R/dx = 8".to_string(), 0)]
    );
    assert!(all.iter().any(|p| p.0 == "time_static-drop.svg"));
}

#[test]
fn contact_angle_histories_are_plotted_by_family_when_they_do_not_fit_one_plot() {
    // Eight sessile cases of ours: two families of three angles and two of one.
    let ids = [
        "sessile-30",
        "sessile-60",
        "sessile-90",
        "sessile-force-30",
        "sessile-force-60",
        "sessile-force-90",
        "sessile-xmin-60",
        "sessile-ceiling-60",
    ];
    let cases = ids.iter().map(|id| angle_case(id, "meniscus", 0.5, 61.0));
    let r = Report::new(cases.collect(), true, 1, 1.0);
    let all = plots(&r);
    let angle: Vec<&str> = all
        .iter()
        .map(|p| p.0.as_str())
        .filter(|f| f.starts_with("contact_angle_time"))
        .collect();
    assert_eq!(
        angle,
        [
            "contact_angle_time_sessile.svg",
            "contact_angle_time_sessile-force.svg",
            "contact_angle_time_other.svg"
        ]
    );
    let series = |file: &str| {
        let (_, _, svg) = all.iter().find(|p| p.0 == file).expect("plot");
        parse_series(svg)
    };
    let force = series("contact_angle_time_sessile-force.svg");
    assert_eq!(force.len(), 6, "{force:?}");
    assert!(
        force[0].0.starts_with("sessile-force-30 R/dx = 8 left"),
        "{force:?}"
    );
    let other = series("contact_angle_time_other.svg");
    let names: Vec<&str> = other.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "sessile-xmin-60 R/dx = 8 left",
            "sessile-xmin-60 R/dx = 8 right",
            "sessile-ceiling-60 R/dx = 8 left",
            "sessile-ceiling-60 R/dx = 8 right"
        ]
    );
}

fn parse_series(svg: &str) -> Vec<(String, usize)> {
    let doc = roxmltree::Document::parse(svg).expect("SVG is XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| n.attribute("class") == Some("series"))
        .map(|n| {
            let circles = n.children().filter(|c| c.has_tag_name("circle")).count();
            (n.attribute("data-name").unwrap_or("").to_string(), circles)
        })
        .collect()
}

#[test]
fn svg_plots_parse_and_carry_their_series() {
    let p = PlotSpec {
        title: "a <title> & more".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        x_log: true,
        y_log: true,
        series: vec![
            Series {
                name: "one".into(),
                points: vec![(1.0, 1e-3), (10.0, 1e-4), (100.0, 1e-5)],
                dashed: false,
                line_only: false,
                colour: None,
            },
            Series {
                // Non-positive and non-finite points have no place on a log axis.
                name: "two".into(),
                points: vec![(1.0, 0.0), (2.0, f64::NAN), (3.0, 2e-4), (-1.0, 1.0)],
                dashed: true,
                line_only: false,
                colour: None,
            },
        ],
    };
    let s = parse_series(&render(&p));
    assert_eq!(s, vec![("one".to_string(), 3), ("two".to_string(), 1)]);
    // Every plot of a report parses; the report plots carry the cases and peers.
    let mut r = synthetic_report();
    let peer = CaseReport::new(
        &spec("static-drop", Unit::Relative, 0.01),
        "pysph",
        vec![run(12.5, Some(0.032), "completed", 0.01)],
    );
    r.merge_peers(vec![Report::new(vec![peer], false, 1, 1.0)]);
    let all = plots(&r);
    let names: Vec<&str> = all.iter().map(|p| p.0.as_str()).collect();
    assert!(names.contains(&"error_vs_time_rel.svg"), "{names:?}");
    assert!(names.contains(&"error_vs_resolution_rel.svg"), "{names:?}");
    assert!(names.contains(&"time_static-drop.svg"), "{names:?}");
    for (name, _, svg) in &all {
        let s = parse_series(svg);
        assert!(!s.is_empty(), "{name}");
        if name == "error_vs_time_rel.svg" {
            // Ours: two completed runs (the diverged one has no error); the peer: one.
            assert_eq!(
                s,
                vec![
                    ("static-drop".to_string(), 2),
                    ("static-drop (pysph)".to_string(), 1)
                ]
            );
        }
        if name == "error_vs_resolution_rel.svg" {
            assert_eq!(s[0].0, "static-drop (order 2.00)");
        }
    }
}

#[test]
fn case_selection_dates_and_link_prefixes() {
    let all = meniscus::validate::full_cases();
    // Every case at three resolutions or more, ascending, each with a target.
    for c in &all {
        assert!(c.resolutions.len() >= 3, "{}", c.id);
        assert!(c.resolutions.windows(2).all(|w| w[0] < w[1]), "{}", c.id);
        assert!(!c.metrics.is_empty() && c.metrics.iter().all(|m| m.target > 0.0));
    }
    // The container sweep spans the 15 .. 165 deg, its angle bound 4 deg at the ends and
    // 2 deg between; so do the settled sessile drops.
    let angle_target = |id: &str| {
        let c = all.iter().find(|c| c.id == id).expect(id);
        c.metrics
            .iter()
            .find(|m| m.key == "contact_angle")
            .expect("angle")
            .target
    };
    assert_eq!(angle_target("container-15"), 4.0);
    assert_eq!(angle_target("container-30"), 2.0);
    assert_eq!(angle_target("container-150"), 2.0);
    assert_eq!(angle_target("container-165"), 4.0);
    assert_eq!(angle_target("sessile-settled-15"), 4.0);
    assert_eq!(angle_target("sessile-settled-30"), 2.0);
    assert_eq!(angle_target("sessile-checked-165"), 4.0);
    assert_eq!(angle_target("sessile-150"), 2.0);
    let sessile = select(all.clone(), &["sessile".into()]).expect("select");
    assert!(sessile.len() >= 6 && sessile.iter().all(|c| c.id.starts_with("sessile-")));
    assert!(select(all.clone(), &["nope".into()]).is_err());
    assert_eq!(select(all.clone(), &[]).expect("all").len(), all.len());
    assert_eq!(iso_utc(0), "1970-01-01T00:00:00Z");
    assert_eq!(iso_utc(1_797_219_005), "2026-12-14T03:30:05Z");
    assert_eq!(iso_utc(951_782_400), "2000-02-29T00:00:00Z");
    let d = tempfile::tempdir().expect("tempdir");
    let doc = d.path().join("VALIDATION.md");
    assert_eq!(
        relative_prefix(&doc, &d.path().join("validation")),
        "validation/"
    );
    assert_eq!(relative_prefix(&doc, d.path()), "");
}

/// A tiny end-to-end run: a static drop at three small resolutions for half a viscous time and
/// a short sessile drop that records its angles, through the real engine; then the files.
#[test]
fn tiny_validate_run_writes_a_complete_report() {
    let mut static_drop = meniscus::validate::full_cases()
        .into_iter()
        .find(|c| c.id == "static-drop")
        .expect("static-drop case");
    static_drop.resolutions = vec![6.0, 7.0, 8.0];
    static_drop
        .params
        .insert("viscous_times".into(), json!(0.5));
    let mut sessile = meniscus::validate::full_cases()
        .into_iter()
        .find(|c| c.id == "sessile-90")
        .expect("sessile-90 case");
    sessile.resolutions = vec![8.0];
    sessile.params.insert("end_times".into(), json!(0.2));
    let mut seen = 0;
    let mut after = |r: &Report| {
        seen = r.cases.len();
        Ok(())
    };
    let mut r = run_all(&[static_drop, sessile], false, 1, false, &mut after).expect("runs");
    assert_eq!(seen, 2);
    let sd = &r.cases[0];
    assert_eq!(sd.runs.len(), 3);
    for run in &sd.runs {
        assert_eq!(run.status, "completed", "{:?}", run.reason);
        assert!(run.particles > 100 && run.steps > 0 && run.wall_seconds > 0.0);
        assert_eq!(run.params["resolution"], json!(run.resolution));
        assert!(run.exact.get("pressure_jump").copied().flatten() == Some(4.0));
    }
    // Particles grow with the resolution; R/dx = 8 measures the jump within 2 %.
    assert!(sd.runs[0].particles < sd.runs[2].particles);
    let e8 = sd.runs[2].error("pressure_jump").expect("jump error at 8");
    assert!(e8.abs() < 0.02, "{e8}");
    let ses = &r.cases[1].runs[0];
    assert_eq!(ses.status, "completed", "{:?}", ses.reason);
    assert!(ses.angle_history.len() >= 2, "{:?}", ses.angle_history);
    assert!(ses
        .angle_history
        .iter()
        .any(|h| h[1].is_some_and(|a| (a - 90.0).abs() < 10.0)));
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("report");
    let doc = dir.path().join("VALIDATION.md");
    write_report(&mut r, &out, Some(&doc)).expect("write");
    for f in [
        "report.json",
        "report.csv",
        "report.md",
        "contact_angle_time.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let back = Report::read(&out.join("report.json")).expect("read back");
    assert_eq!(back, r);
    for p in &back.plots {
        let text = std::fs::read_to_string(out.join(&p.file)).expect("plot");
        roxmltree::Document::parse(&text).expect("plot is XML");
    }
    let md = std::fs::read_to_string(&doc).expect("doc");
    assert!(md.contains("](report/error_vs_time_rel.svg)"), "{md}");
    let angles = std::fs::read_to_string(out.join("contact_angle_time.svg")).expect("svg");
    let s = parse_series(&angles);
    assert_eq!(s.len(), 2, "{s:?}");
    assert!(s[0].0.starts_with("sessile-90 R0/dx = 8 left"), "{s:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn report_route_serves_the_latest_report_and_404s_without() {
    use crate::service::TestServer;
    let srv = TestServer::start().await;
    let r = srv.get("/api/v1/report").await;
    assert_eq!(r.status, 404, "{}", r.text());
    assert!(r.error().contains("meniscus validate"), "{}", r.text());
    let r = srv.get("/api/v1/report/error_vs_time_rel.svg").await;
    assert_eq!(r.status, 404);
    // Write a report where the server looks (DATA_DIR/report).
    let mut rep = synthetic_report();
    write_report(&mut rep, &srv.dir.path().join("report"), None).expect("write");
    let r = srv.get("/api/v1/report").await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert!(r.header("content-type").unwrap_or("").contains("json"));
    let got = Report::from_json(&r.text()).expect("served report parses");
    assert_eq!(got, rep);
    let r = srv.get("/api/v1/report/error_vs_time_rel.svg").await;
    assert_eq!(r.status, 200);
    assert_eq!(r.header("content-type"), Some("image/svg+xml"));
    assert_eq!(parse_series(&r.text())[0].0, "static-drop");
    // Only plot names: no other files, no path tricks.
    for bad in [
        "/api/v1/report/report.json",
        "/api/v1/report/..%2Freport.json",
        "/api/v1/report/..%2F..%2Fjobs.sqlite.svg",
        "/api/v1/report/.hidden.svg",
    ] {
        let r = srv.get(bad).await;
        assert_eq!(r.status, 404, "{bad}: {}", r.text());
    }
    srv.server.shutdown().await;
}
