//! The validation report (`meniscus validate`): every validation case run at several
//! resolutions in this process, one run at a time, its errors against the exact answers of
//! [`crate::cases`] next to its cost (wall and CPU seconds), the measured convergence orders,
//! and plots (error against wall time, error against resolution, contact angle over time).
//!
//! [`cases`] holds the case list (full and quick), [`report`] the report format (JSON, CSV,
//! Markdown) and [`svg`] the plots. Peer codes (`bench/peers/`) write [`report::CaseReport`]s
//! in the same format; [`report::Report::merge_peers`] puts them on the same plots.

pub mod cases;
pub mod report;
pub mod stiff;
pub mod svg;

use std::collections::BTreeMap;
use std::io::Write;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::engine::diagnostics::Record;
use crate::engine::run::{not_started, run, Control, Observer, Status};
use crate::engine::Simulation;
use crate::scene::{presets, validate_scene, Limits};

pub use cases::{full_cases, quick_cases};
pub use report::{CaseReport, MetricResult, OrderFit, Report, RunReport};

/// Errors of the validation command.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    /// A case's preset or parameters were refused.
    #[error("case {case} at resolution {resolution}: the scene is refused")]
    Scene {
        /// Case id.
        case: String,
        /// Resolution.
        resolution: f64,
        /// Why.
        source: crate::scene::SceneError,
    },
    /// A case name on the command line matches no case.
    #[error("no validation case '{0}' (known: {1})")]
    UnknownCase(String, String),
    /// Reading or writing a report file.
    #[error("reading or writing {path}")]
    Io {
        /// File.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A report or peer file is not valid report JSON.
    #[error("{path} is not a valid report")]
    Json {
        /// File.
        path: String,
        /// Why.
        source: serde_json::Error,
    },
}

/// How an error metric is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    /// Relative error (measured / exact - 1).
    Relative,
    /// Absolute error in degrees (measured minus exact angle).
    Degrees,
    /// Absolute error as a fraction of the box width W.
    BoxWidth,
    /// A dimensionless number whose exact value is zero (e.g. the capillary number of spurious
    /// currents).
    Absolute,
}

impl Unit {
    /// A short label for tables.
    pub fn label(&self) -> &'static str {
        match self {
            Unit::Relative => "rel",
            Unit::Degrees => "deg",
            Unit::BoxWidth => "W",
            Unit::Absolute => "abs",
        }
    }
}

/// One error metric of a case and its accuracy target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricSpec {
    /// Key in the run summary's `errors`; `contact_angle` is the worse (larger magnitude) of
    /// `contact_angle_left` and `contact_angle_right`.
    pub key: String,
    /// How it is measured.
    pub unit: Unit,
    /// Target: met when |error| <= target (in the metric's unit).
    pub target: f64,
    /// Where the target comes from (issue and resolution it is stated at).
    pub source: String,
}

/// One validation case: a preset, fixed parameters, the resolutions to run it at, the metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSpec {
    /// Case id (`static-drop`, `sessile-60`, ...); peers use the same ids.
    pub id: String,
    /// A one-line description.
    pub title: String,
    /// Preset name.
    pub preset: String,
    /// Preset parameters besides the resolution.
    pub params: BTreeMap<String, Value>,
    /// What the preset's `resolution` parameter means (e.g. `R/dx`).
    pub resolution_name: String,
    /// Resolutions to run, ascending.
    pub resolutions: Vec<f64>,
    /// Metrics; the first is the one plotted.
    pub metrics: Vec<MetricSpec>,
    /// Record the contact angles over time (sessile sweep plot).
    pub record_angles: bool,
}

/// The value of a metric from a summary's error record (None when not computed).
pub fn metric_value(errors: &BTreeMap<String, Option<f64>>, key: &str) -> Option<f64> {
    let get = |k: &str| errors.get(k).copied().flatten().filter(|v| v.is_finite());
    if key == "contact_angle" {
        match (get("contact_angle_left"), get("contact_angle_right")) {
            (Some(l), Some(r)) => Some(if l.abs() >= r.abs() { l } else { r }),
            _ => None,
        }
    } else {
        get(key)
    }
}

fn record_map(r: &Record) -> BTreeMap<String, Option<f64>> {
    r.values
        .iter()
        .map(|(k, v)| (k.to_string(), v.is_finite().then_some(*v)))
        .collect()
}

/// The observer of a validation run: a progress line on stderr (when `progress` is set) and,
/// when asked, the contact angles of every output record.
struct CaseObserver<'a> {
    label: &'a str,
    progress: bool,
    record_angles: bool,
    angles: Vec<[Option<f64>; 3]>,
    started: Instant,
    last_print: Option<Instant>,
}

impl Observer for CaseObserver<'_> {
    fn output(&mut self, sim: &Simulation, _index: u64, record: &Record) -> Result<(), String> {
        if self.record_angles {
            let f = |k: &str| record.get(k).filter(|v| v.is_finite());
            self.angles.push([
                Some(sim.time),
                f("contact_angle_left"),
                f("contact_angle_right"),
            ]);
        }
        Ok(())
    }

    fn step(&mut self, sim: &Simulation) -> Control {
        if !self.progress {
            return Control::Continue;
        }
        let now = Instant::now();
        if self
            .last_print
            .is_some_and(|t| now.duration_since(t).as_secs_f64() < 0.5)
        {
            return Control::Continue;
        }
        self.last_print = Some(now);
        eprint!(
            "\r{}: {:5.1} %  step {}  t = {:.3e} s  {:.0} s   ",
            self.label,
            100.0 * sim.progress(),
            sim.step,
            sim.time,
            self.started.elapsed().as_secs_f64()
        );
        let _ = std::io::stderr().flush();
        Control::Continue
    }
}

/// Run one case at one resolution in this process. `label` prefixes the progress line.
pub fn run_one(
    spec: &CaseSpec,
    resolution: f64,
    label: &str,
    progress: bool,
) -> Result<RunReport, ValidateError> {
    let mut params = spec.params.clone();
    params.insert("resolution".into(), serde_json::json!(resolution));
    let scene = presets::build(&spec.preset, &params)
        .and_then(|s| validate_scene(&s, &Limits::default()).map(|_| s))
        .map_err(|source| ValidateError::Scene {
            case: spec.id.clone(),
            resolution,
            source,
        })?;
    let mut obs = CaseObserver {
        label,
        progress,
        record_angles: spec.record_angles,
        angles: Vec::new(),
        started: Instant::now(),
        last_print: None,
    };
    let summary = match Simulation::new(&scene) {
        Ok(mut sim) => run(&mut sim, &mut obs),
        Err(e) => not_started(&scene, &e),
    };
    let errors = summary.errors.as_ref().map(record_map).unwrap_or_default();
    let exact = summary
        .analytic
        .as_ref()
        .map(record_map)
        .unwrap_or_default();
    let completed = summary.status == Status::Completed;
    let metrics = spec
        .metrics
        .iter()
        .map(|m| {
            let error = if completed {
                metric_value(&errors, &m.key)
            } else {
                None
            };
            MetricResult {
                key: m.key.clone(),
                error,
                met: error.is_some_and(|e| e.abs() <= m.target),
            }
        })
        .collect();
    Ok(RunReport {
        resolution,
        params,
        status: summary.status.as_str().to_string(),
        reason: summary.reason.clone(),
        particles: summary.particles,
        wall_particles: summary.wall_particles,
        steps: summary.steps,
        time: summary.time,
        wall_seconds: summary.wall_seconds,
        cpu_seconds: summary.cpu_seconds,
        metrics,
        errors,
        exact,
        measured: record_map(&summary.final_),
        angle_history: obs.angles,
        warnings: summary.warnings.clone(),
    })
}

/// Run every resolution of a case and fit the orders. `index`/`total` count runs for the
/// progress lines.
pub fn run_case(
    spec: &CaseSpec,
    index: &mut usize,
    total: usize,
    progress: bool,
) -> Result<CaseReport, ValidateError> {
    let mut runs = Vec::new();
    for &res in &spec.resolutions {
        *index += 1;
        let label = format!(
            "[{}/{}] {} {} = {}",
            index, total, spec.id, spec.resolution_name, res
        );
        let r = run_one(spec, res, &label, progress)?;
        if progress {
            let err = r
                .metrics
                .first()
                .and_then(|m| m.error)
                .map_or("-".to_string(), |e| format!("{e:+.3e}"));
            eprintln!(
                "\r{label}: {} in {:.1} s wall, {} particles, {} = {err}{}          ",
                r.status,
                r.wall_seconds,
                r.particles,
                spec.metrics.first().map_or("", |m| m.key.as_str()),
                r.reason
                    .as_ref()
                    .map(|s| format!(" ({s})"))
                    .unwrap_or_default()
            );
        }
        runs.push(r);
    }
    Ok(CaseReport::new(spec, "meniscus", runs))
}

/// Select cases by id or prefix (`sessile` picks every `sessile-*`); all when `names` is empty.
pub fn select(all: Vec<CaseSpec>, names: &[String]) -> Result<Vec<CaseSpec>, ValidateError> {
    if names.is_empty() {
        return Ok(all);
    }
    let known = all
        .iter()
        .map(|c| c.id.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    let mut out: Vec<CaseSpec> = Vec::new();
    for n in names {
        let hits: Vec<&CaseSpec> = all
            .iter()
            .filter(|c| c.id == *n || c.id.starts_with(&format!("{n}-")))
            .collect();
        if hits.is_empty() {
            return Err(ValidateError::UnknownCase(n.clone(), known));
        }
        for h in hits {
            if !out.iter().any(|c| c.id == h.id) {
                out.push(h.clone());
            }
        }
    }
    Ok(out)
}

/// Least-squares order of convergence: minus the slope of ln|error| against ln(resolution)
/// over the points with a finite, nonzero error; None with fewer than two such points.
pub fn fit_order(points: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(r, e)| *r > 0.0 && e.is_finite() && *e != 0.0)
        .map(|(r, e)| (r.ln(), e.abs().ln()))
        .collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    (sxx > 0.0).then(|| -sxy / sxx)
}

/// Orders between consecutive points, ln(|e1| / |e2|) / ln(r2 / r1) (None where an error is
/// missing or zero).
pub fn pairwise_orders(points: &[(f64, Option<f64>)]) -> Vec<Option<f64>> {
    points
        .windows(2)
        .map(|w| match (w[0], w[1]) {
            ((r1, Some(e1)), (r2, Some(e2)))
                if r1 > 0.0 && r2 > 0.0 && r1 != r2 && e1 != 0.0 && e2 != 0.0 =>
            {
                Some((e1.abs() / e2.abs()).ln() / (r2 / r1).ln())
            }
            _ => None,
        })
        .collect()
}

/// Run the given cases one after another and assemble the report. `after_case` sees the
/// report so far after every case (to write partial results as they come).
pub fn run_all(
    specs: &[CaseSpec],
    quick: bool,
    threads: usize,
    progress: bool,
    after_case: &mut dyn FnMut(&Report) -> Result<(), ValidateError>,
) -> Result<Report, ValidateError> {
    let t0 = Instant::now();
    let total: usize = specs.iter().map(|s| s.resolutions.len()).sum();
    let mut index = 0;
    let mut report = Report::new(Vec::new(), quick, threads, 0.0);
    for s in specs {
        report.cases.push(run_case(s, &mut index, total, progress)?);
        report.run.total_wall_seconds = t0.elapsed().as_secs_f64();
        after_case(&report)?;
    }
    Ok(report)
}

fn unit_title(u: Unit) -> &'static str {
    match u {
        Unit::Relative => "relative error",
        Unit::Degrees => "contact-angle error (deg)",
        Unit::BoxWidth => "error (fraction of W)",
        Unit::Absolute => "absolute value",
    }
}

fn series_name(c: &CaseReport) -> String {
    if c.code == "meniscus" {
        c.id.clone()
    } else {
        format!("{} ({})", c.id, c.code)
    }
}

/// The plots of a report: for each unit of the plotted metrics, |error| against wall time
/// (log-log) and against resolution with the measured order; one |error| against wall time
/// per case that has a peer (against CPU time); the contact angle over time of the cases that recorded it
/// (finest run of each; ours and the peers' on separate plots). Returns (file name, title, SVG text).
pub fn plots(r: &Report) -> Vec<(String, String, String)> {
    use svg::{render, PlotSpec, Series};
    let mut out = Vec::new();
    let mut units: Vec<Unit> = Vec::new();
    for c in &r.cases {
        if let Some(m) = c.metrics.first() {
            if !units.contains(&m.unit) {
                units.push(m.unit);
            }
        }
    }
    let primary = |c: &CaseReport, x: &dyn Fn(&RunReport) -> Option<f64>| -> Vec<(f64, f64)> {
        let Some(m) = c.metrics.first() else {
            return Vec::new();
        };
        c.runs
            .iter()
            .filter_map(|run| Some((x(run)?, run.error(&m.key)?.abs())))
            .collect()
    };
    for u in units {
        let of_unit: Vec<&CaseReport> = r
            .cases
            .iter()
            .filter(|c| c.metrics.first().is_some_and(|m| m.unit == u))
            .collect();
        let keys: Vec<String> = {
            let mut k: Vec<String> = Vec::new();
            for c in &of_unit {
                if let Some(m) = c.metrics.first() {
                    if !k.contains(&m.key) {
                        k.push(m.key.clone());
                    }
                }
            }
            k
        };
        let label = u.label().to_lowercase();
        for (file, what, cost) in [
            (
                "time",
                "wall time",
                &(|run: &RunReport| Some(run.wall_seconds)) as &dyn Fn(&RunReport) -> Option<f64>,
            ),
            ("cpu", "CPU time", &|run: &RunReport| run.cpu_seconds),
        ] {
            let p = PlotSpec {
                title: format!("|error| against {what}: {}", keys.join(", ")),
                x_label: format!("{what} of the run (s)"),
                y_label: format!("|{}|", unit_title(u)),
                x_log: true,
                y_log: true,
                series: of_unit
                    .iter()
                    .map(|c| Series {
                        name: series_name(c),
                        points: primary(c, cost),
                        dashed: c.code != "meniscus",
                        line_only: false,
                        colour: None,
                    })
                    .collect(),
            };
            out.push((
                format!("error_vs_{file}_{label}.svg"),
                p.title.clone(),
                render(&p),
            ));
        }
        let res = PlotSpec {
            title: format!("|error| against resolution: {}", keys.join(", ")),
            x_label: "resolution (particles or cells per length, see the table)".into(),
            y_label: format!("|{}|", unit_title(u)),
            x_log: true,
            y_log: true,
            series: of_unit
                .iter()
                .map(|c| {
                    let key = c.metrics.first().map_or("", |m| m.key.as_str());
                    let order = c
                        .order(key)
                        .map_or("order -".to_string(), |o| format!("order {o:.2}"));
                    Series {
                        name: format!("{} ({order})", series_name(c)),
                        points: primary(c, &|run| Some(run.resolution)),
                        dashed: c.code != "meniscus",
                        line_only: false,
                        colour: None,
                    }
                })
                .collect(),
        };
        out.push((
            format!("error_vs_resolution_{label}.svg"),
            res.title.clone(),
            render(&res),
        ));
    }
    for id in r.case_ids() {
        let codes: Vec<&CaseReport> = r.cases.iter().filter(|c| c.id == id).collect();
        if codes.len() < 2 {
            continue;
        }
        let u = codes[0].metrics.first().map_or(Unit::Relative, |m| m.unit);
        let p = PlotSpec {
            title: format!("{id}: |error| against CPU time, every code"),
            x_label: "CPU time of the run (s; wall where CPU is unknown)".into(),
            y_label: format!(
                "|{}| of {}",
                unit_title(u),
                codes[0].metrics.first().map_or("", |m| m.key.as_str())
            ),
            x_log: true,
            y_log: true,
            series: codes
                .iter()
                .map(|c| Series {
                    name: c.code.clone(),
                    points: primary(c, &|run| Some(run.cpu_seconds.unwrap_or(run.wall_seconds))),
                    dashed: c.code != "meniscus",
                    line_only: false,
                    colour: None,
                })
                .collect(),
        };
        out.push((format!("time_{id}.svg"), p.title.clone(), render(&p)));
    }
    // Cases whose angle is a metric (under gravity the shape is no circle: its circle-fit angle
    // is not the contact angle), each with its finest run that has a history.
    let angle_cases: Vec<AngleCase> = r
        .cases
        .iter()
        .filter(|c| c.code == "meniscus" && c.metrics.iter().any(|m| m.key == "contact_angle"))
        .filter_map(|c| {
            Some((
                c,
                c.runs.iter().rev().find(|x| !x.angle_history.is_empty())?,
            ))
        })
        .collect();
    for (file, what, cases) in angle_plot_groups(&angle_cases) {
        let mut series = Vec::new();
        for (group, (c, run)) in cases.iter().enumerate() {
            for (side, k, dashed) in [("left", 1, false), ("right", 2, true)] {
                series.push(Series {
                    name: format!(
                        "{} {} = {} {side}{}",
                        c.id,
                        c.resolution_name,
                        run.resolution,
                        if run.status == "completed" {
                            String::new()
                        } else {
                            format!(" ({})", run.status)
                        }
                    ),
                    points: run
                        .angle_history
                        .iter()
                        .filter_map(|h| Some((h[0]?, h[k]?)))
                        .collect(),
                    dashed,
                    line_only: true,
                    colour: Some(group),
                });
            }
        }
        let p = PlotSpec {
            title: if what.is_empty() {
                "Contact angle over time (circle fit; finest resolution of each case)".into()
            } else {
                format!("Contact angle over time{what} (circle fit, finest runs)")
            },
            x_label: "time (s)".into(),
            y_label: "contact angle (deg)".into(),
            x_log: false,
            y_log: false,
            series,
        };
        out.push((file, p.title.clone(), render(&p)));
    }
    // The peers' angle histories (finest run of each case), on a plot of their own.
    let peer_series: Vec<Series> = r
        .cases
        .iter()
        .filter(|c| c.code != "meniscus" && c.metrics.iter().any(|m| m.key == "contact_angle"))
        .filter_map(|c| {
            let run = c.runs.iter().rev().find(|x| !x.angle_history.is_empty())?;
            Some(Series {
                name: format!(
                    "{} ({}) {} = {}",
                    c.id, c.code, c.resolution_name, run.resolution
                ),
                points: run
                    .angle_history
                    .iter()
                    .filter_map(|h| Some((h[0]?, h[1]?)))
                    .collect(),
                dashed: false,
                line_only: true,
                colour: None,
            })
        })
        .collect();
    if !peer_series.is_empty() {
        let p = PlotSpec {
            title: "Contact angle over time, peer codes (finest resolution of each case)".into(),
            x_label: "time (s)".into(),
            y_label: "contact angle (deg)".into(),
            x_log: false,
            y_log: false,
            series: peer_series,
        };
        out.push((
            "contact_angle_time_peers.svg".into(),
            p.title.clone(),
            render(&p),
        ));
    }
    out
}

/// A case of a contact-angle plot with the run it plots.
type AngleCase<'a> = (&'a report::CaseReport, &'a report::RunReport);

/// Most cases on one contact-angle-over-time plot (two lines each: more and its legend
/// overflows).
const ANGLE_PLOT_CASES: usize = 6;

/// The contact-angle-over-time plots as (file, title part, cases): one plot while the cases fit
/// ([`ANGLE_PLOT_CASES`]); otherwise one per family (the id without its trailing `-<angle>`:
/// `sessile-force-60` is of `sessile-force`), the families of a single case together on one
/// more plot, in the report's order.
fn angle_plot_groups<'a>(cases: &[AngleCase<'a>]) -> Vec<(String, String, Vec<AngleCase<'a>>)> {
    if cases.is_empty() {
        return Vec::new();
    }
    if cases.len() <= ANGLE_PLOT_CASES {
        return vec![(
            "contact_angle_time.svg".into(),
            String::new(),
            cases.to_vec(),
        )];
    }
    let family = |id: &str| -> String {
        match id.rsplit_once('-') {
            Some((head, tail))
                if !tail.is_empty() && tail.chars().all(|ch| ch.is_ascii_digit()) =>
            {
                head.to_string()
            }
            _ => id.to_string(),
        }
    };
    let mut families: Vec<(String, Vec<AngleCase<'a>>)> = Vec::new();
    for &(c, run) in cases {
        let f = family(&c.id);
        match families.iter_mut().find(|(name, _)| *name == f) {
            Some((_, members)) => members.push((c, run)),
            None => families.push((f, vec![(c, run)])),
        }
    }
    let mut groups = Vec::new();
    let mut single = Vec::new();
    for (f, members) in families {
        if members.len() == 1 {
            single.extend(members);
        } else {
            // A family larger than a plot still gets one: its legend is the cost of keeping
            // the family's lines together.
            groups.push((
                format!("contact_angle_time_{f}.svg"),
                format!(": {f}-*"),
                members,
            ));
        }
    }
    if !single.is_empty() {
        groups.push((
            "contact_angle_time_other.svg".into(),
            ": the other cases".into(),
            single,
        ));
    }
    groups
}

fn write_file(path: &std::path::Path, text: &str) -> Result<(), ValidateError> {
    std::fs::write(path, text).map_err(|source| ValidateError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// A report written as a directory: `report.json` (the serialised report), `report.csv`,
/// `report.md` and its SVG plots. The validation [`Report`] and the stability report share it.
pub trait ReportFiles: Serialize {
    /// The plots as (file name, title, SVG text).
    fn svg_plots(&self) -> Vec<(String, String, String)>;
    /// Record the plots written (file and title), so report.json and the Markdown list them.
    fn set_plots(&mut self, plots: Vec<report::Plot>);
    /// The CSV table.
    fn csv(&self) -> String;
    /// The Markdown report, images linked as `image_prefix` + file.
    fn markdown(&self, image_prefix: &str) -> String;
}

impl ReportFiles for Report {
    fn svg_plots(&self) -> Vec<(String, String, String)> {
        plots(self)
    }
    fn set_plots(&mut self, p: Vec<report::Plot>) {
        self.plots = p;
    }
    fn csv(&self) -> String {
        self.to_csv()
    }
    fn markdown(&self, image_prefix: &str) -> String {
        self.to_markdown(image_prefix)
    }
}

/// Write `report.json`, `report.csv`, `report.md` and the plots into `dir` (created), and,
/// when `doc` is given, the Markdown report there too with image links relative to it.
pub fn write_report<R: ReportFiles>(
    report: &mut R,
    dir: &std::path::Path,
    doc: Option<&std::path::Path>,
) -> Result<(), ValidateError> {
    std::fs::create_dir_all(dir).map_err(|source| ValidateError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let svgs = report.svg_plots();
    report.set_plots(
        svgs.iter()
            .map(|(f, t, _)| report::Plot {
                file: f.clone(),
                title: t.clone(),
            })
            .collect(),
    );
    for (f, _, text) in &svgs {
        write_file(&dir.join(f), text)?;
    }
    let json = serde_json::to_string_pretty(report).map_err(|source| ValidateError::Json {
        path: "report.json".into(),
        source,
    })?;
    write_file(&dir.join("report.json"), &(json + "\n"))?;
    write_file(&dir.join("report.csv"), &report.csv())?;
    write_file(&dir.join("report.md"), &report.markdown(""))?;
    if let Some(doc) = doc {
        let prefix = relative_prefix(doc, dir);
        write_file(doc, &report.markdown(&prefix))?;
    }
    Ok(())
}

/// The link prefix from the directory of `doc` to `dir` (`validation/` for docs/VALIDATION.md
/// and docs/validation); the absolute path of `dir` when it is not below the document's
/// directory.
pub fn relative_prefix(doc: &std::path::Path, dir: &std::path::Path) -> String {
    let base = doc.parent().unwrap_or(std::path::Path::new(""));
    let abs = |p: &std::path::Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (base, d) = (abs(base), abs(dir));
    match d.strip_prefix(&base) {
        Ok(rel) if rel.as_os_str().is_empty() => String::new(),
        Ok(rel) => format!("{}/", rel.display()),
        Err(_) => format!("{}/", d.display()),
    }
}
