//! The report format: `report.json` (this module's types, serde both ways, so peers' files and
//! earlier reports read back), `report.csv` (one line per run and metric) and `report.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::{fit_order, pairwise_orders, CaseSpec, MetricSpec, ValidateError};

/// Version of the report format.
pub const FORMAT: u32 = 1;

/// The machine a report was measured on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// CPU model (`/proc/cpuinfo`).
    pub cpu: String,
    /// Logical cores available to the process.
    pub cores: usize,
    /// Operating system (`/etc/os-release`) and kernel.
    pub os: String,
}

impl Machine {
    /// Describe this machine (fields unknown on this OS are "unknown").
    pub fn this() -> Machine {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".into());
        let os = std::fs::read_to_string("/etc/os-release")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find_map(|l| l.strip_prefix("PRETTY_NAME="))
                    .map(|v| v.trim_matches('"').to_string())
            })
            .unwrap_or_else(|| std::env::consts::OS.to_string());
        let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .map(|s| format!(", Linux {}", s.trim()))
            .unwrap_or_default();
        Machine {
            cpu,
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            os: format!("{os}{kernel}"),
        }
    }
}

/// One metric of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricResult {
    /// Metric key (see [`MetricSpec::key`]).
    pub key: String,
    /// Signed error in the metric's unit; None when the run did not complete or the quantity
    /// could not be measured.
    pub error: Option<f64>,
    /// |error| <= target.
    pub met: bool,
}

/// One run: a case at one resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// The preset's resolution parameter.
    pub resolution: f64,
    /// Every preset parameter given (resolution included).
    pub params: BTreeMap<String, Value>,
    /// `completed`, `diverged`, `failed` or `cancelled`.
    pub status: String,
    /// Why it did not complete.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Fluid particles (grid cells for a grid code).
    pub particles: usize,
    /// Wall particles.
    #[serde(default)]
    pub wall_particles: usize,
    /// Time steps taken.
    pub steps: u64,
    /// Simulated time reached (s).
    pub time: f64,
    /// Wall-clock seconds of the run.
    pub wall_seconds: f64,
    /// CPU seconds of the run (user + system), where known.
    #[serde(default)]
    pub cpu_seconds: Option<f64>,
    /// The case's metrics.
    pub metrics: Vec<MetricResult>,
    /// Every error of the summary (relative unless stated in the case's metrics).
    #[serde(default)]
    pub errors: BTreeMap<String, Option<f64>>,
    /// Exact values.
    #[serde(default)]
    pub exact: BTreeMap<String, Option<f64>>,
    /// The final diagnostics record.
    #[serde(default)]
    pub measured: BTreeMap<String, Option<f64>>,
    /// (t in s, left angle, right angle in degrees) at every output record, for cases that
    /// record angles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub angle_history: Vec<[Option<f64>; 3]>,
    /// The summary's warnings (`engine::quality`): why a completed run's numbers are doubtful.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<crate::engine::quality::Warning>,
}

impl RunReport {
    /// The error of a metric (None when missing).
    pub fn error(&self, key: &str) -> Option<f64> {
        self.metrics.iter().find(|m| m.key == key)?.error
    }

    /// The status with the codes of its warnings, for the tables.
    pub fn status_cell(&self) -> String {
        match crate::engine::quality::warned_cell(&self.warnings) {
            Some(w) => format!("{} ({w})", self.status),
            None => self.status.clone(),
        }
    }
}

/// The measured order of one metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrderFit {
    /// Metric key.
    pub metric: String,
    /// Least-squares order (minus the slope of ln|error| against ln resolution).
    pub order: Option<f64>,
    /// Orders between consecutive resolutions.
    pub pairwise: Vec<Option<f64>>,
    /// Points used by the least-squares fit.
    pub points: usize,
}

/// One case of one code.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseReport {
    /// Case id; the same id for every code.
    pub id: String,
    /// A one-line description.
    pub title: String,
    /// `meniscus`, or the peer code's name.
    pub code: String,
    /// Preset (ours) or setup (peer) used.
    #[serde(default)]
    pub setup: String,
    /// What the resolution counts.
    pub resolution_name: String,
    /// Metrics and targets; the first is plotted.
    pub metrics: Vec<MetricSpec>,
    /// Runs, ascending resolution.
    pub runs: Vec<RunReport>,
    /// Measured orders, one per metric.
    pub orders: Vec<OrderFit>,
}

impl CaseReport {
    /// A case report from its runs, with the orders fitted.
    pub fn new(spec: &CaseSpec, code: &str, runs: Vec<RunReport>) -> CaseReport {
        let mut c = CaseReport {
            id: spec.id.clone(),
            title: spec.title.clone(),
            code: code.to_string(),
            setup: spec.preset.clone(),
            resolution_name: spec.resolution_name.clone(),
            metrics: spec.metrics.clone(),
            runs,
            orders: Vec::new(),
        };
        c.fit_orders();
        c
    }

    /// (Re)compute the orders from the runs.
    pub fn fit_orders(&mut self) {
        self.orders = self
            .metrics
            .iter()
            .map(|m| {
                let pts: Vec<(f64, Option<f64>)> = self
                    .runs
                    .iter()
                    .map(|r| (r.resolution, r.error(&m.key)))
                    .collect();
                let ok: Vec<(f64, f64)> = pts
                    .iter()
                    .filter_map(|(r, e)| e.filter(|v| *v != 0.0).map(|v| (*r, v)))
                    .collect();
                OrderFit {
                    metric: m.key.clone(),
                    order: fit_order(&ok),
                    pairwise: pairwise_orders(&pts),
                    points: ok.len(),
                }
            })
            .collect();
    }

    /// The order of a metric.
    pub fn order(&self, key: &str) -> Option<f64> {
        self.orders.iter().find(|o| o.metric == key)?.order
    }
}

/// A plot of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plot {
    /// File name next to report.json.
    pub file: String,
    /// Caption.
    pub title: String,
}

/// Where, when and with what a report was measured: the part the accuracy report and the
/// stability report share (flattened into both, so their JSON keeps these as top-level keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// When it was measured (UTC, ISO 8601).
    pub generated: String,
    /// Where.
    pub machine: Machine,
    /// Our version.
    pub version: String,
    /// Rayon threads per run.
    pub threads: usize,
    /// Wall seconds of the whole run of the suite.
    pub total_wall_seconds: f64,
}

impl Provenance {
    /// Measured now, on this machine, by this version.
    pub fn now(threads: usize, total_wall_seconds: f64) -> Provenance {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        Provenance {
            generated: iso_utc(now),
            machine: Machine::this(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            threads,
            total_wall_seconds,
        }
    }

    /// "DATE on CPU (N cores; OS), meniscus VERSION, T rayon thread(s) per run" for a report's
    /// first line.
    pub fn describe(&self) -> String {
        format!(
            "{} on {} ({} cores; {}), meniscus {}, {} rayon thread(s) per run",
            self.generated,
            self.machine.cpu,
            self.machine.cores,
            self.machine.os,
            self.version,
            self.threads
        )
    }
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// [`FORMAT`].
    pub format: u32,
    /// When, where, by which version (top-level keys in the JSON).
    #[serde(flatten)]
    pub run: Provenance,
    /// The quick case list (small resolutions) rather than the full one.
    pub quick: bool,
    /// Cases of every code.
    pub cases: Vec<CaseReport>,
    /// Plots (filled in when written).
    #[serde(default)]
    pub plots: Vec<Plot>,
    /// Notes shown at the top of the Markdown report (e.g. why this is the quick report).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// The UTC date and time of a Unix time in seconds, as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn iso_utc(unix_seconds: u64) -> String {
    format!("{}Z", crate::utc::date_time(unix_seconds as i64))
}

/// The best (smallest |error|) completed run of a case's plotted metric, and the cheapest run
/// (CPU seconds, else wall seconds) that meets the target.
fn best_and_cheapest(c: &CaseReport) -> (Option<&RunReport>, Option<&RunReport>) {
    let Some(m) = c.metrics.first() else {
        return (None, None);
    };
    let cost = |r: &RunReport| r.cpu_seconds.unwrap_or(r.wall_seconds);
    let best = c
        .runs
        .iter()
        .filter(|r| r.error(&m.key).is_some())
        .min_by(|a, b| {
            let e = |r: &RunReport| r.error(&m.key).map_or(f64::INFINITY, f64::abs);
            e(a).total_cmp(&e(b))
        });
    let cheapest = c
        .runs
        .iter()
        .filter(|r| r.metrics.first().is_some_and(|x| x.met))
        .min_by(|a, b| cost(a).total_cmp(&cost(b)));
    (best, cheapest)
}

/// The noise of a run's metric: `errors["{key}_noise"]` where the peer's output fluctuates.
fn noise(r: &RunReport, key: &str) -> Option<f64> {
    r.errors.get(&format!("{key}_noise")).copied().flatten()
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:+.digits$e}"))
}

fn fmt_order(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.2}"))
}

impl Report {
    /// A report of these cases measured now on this machine.
    pub fn new(cases: Vec<CaseReport>, quick: bool, threads: usize, total: f64) -> Report {
        Report {
            format: FORMAT,
            run: Provenance::now(threads, total),
            quick,
            cases,
            plots: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Parse a report (or a peer's file in the same format).
    pub fn from_json(text: &str) -> Result<Report, serde_json::Error> {
        serde_json::from_str(text)
    }

    /// Read a report file.
    pub fn read(path: &Path) -> Result<Report, ValidateError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ValidateError::Io {
            path: p.clone(),
            source,
        })?;
        Report::from_json(&text).map_err(|source| ValidateError::Json { path: p, source })
    }

    /// Add the cases of peer reports (their code names are kept; a peer case replaces an
    /// earlier one of the same code and id).
    pub fn merge_peers(&mut self, peers: Vec<Report>) {
        for p in peers {
            for mut c in p.cases {
                c.fit_orders();
                self.cases.retain(|o| !(o.code == c.code && o.id == c.id));
                self.cases.push(c);
            }
        }
    }

    /// Merge re-runs by resolution: each case of `others` replaces, in the case of the same
    /// code and id, the runs at its resolutions (its title, setup and metrics replace the
    /// case's); the case's runs at other resolutions are kept, ascending, and the orders are
    /// refitted (`merge_peers`). A case not in the report is added. The reports are merged one
    /// after the other, so a case split over several of them (runs at different resolutions)
    /// keeps every run, the later report winning at a resolution both hold.
    pub fn merge_runs(&mut self, others: Vec<Report>) {
        for mut other in others {
            for c in other.cases.iter_mut() {
                if let Some(old) = self
                    .cases
                    .iter_mut()
                    .find(|x| x.code == c.code && x.id == c.id)
                {
                    let fresh: Vec<f64> = c.runs.iter().map(|r| r.resolution).collect();
                    c.runs.extend(
                        old.runs
                            .drain(..)
                            .filter(|r| !fresh.contains(&r.resolution)),
                    );
                    c.runs.sort_by(|a, b| a.resolution.total_cmp(&b.resolution));
                }
            }
            self.merge_peers(vec![other]);
        }
    }

    /// Order the cases as `ids` lists them (unknown ids last, in their order), ours before
    /// peers within a case.
    pub fn sort_cases(&mut self, ids: &[String]) {
        let rank = |c: &CaseReport| {
            (
                ids.iter().position(|i| *i == c.id).unwrap_or(ids.len()),
                c.code != "meniscus",
            )
        };
        self.cases.sort_by_key(rank);
    }

    /// Case ids in first-seen order.
    pub fn case_ids(&self) -> Vec<String> {
        let mut ids: Vec<String> = Vec::new();
        for c in &self.cases {
            if !ids.contains(&c.id) {
                ids.push(c.id.clone());
            }
        }
        ids
    }

    /// The side-by-side section of the cases that peers ran too (empty without peers).
    pub fn peer_markdown(&self) -> String {
        let mut s = String::new();
        let shared: Vec<String> = self
            .case_ids()
            .into_iter()
            .filter(|id| self.cases.iter().filter(|c| &c.id == id).count() > 1)
            .collect();
        if shared.is_empty() {
            return s;
        }
        let _ = writeln!(s, "## Side by side with peer codes\n");
        let _ = writeln!(
            s,
            "Same case, same machine; cost in CPU seconds (wall where CPU is unknown). `best` = the smallest |error| of any resolution (`± n` = that run's noise, where the code's output fluctuates: the standard deviation over the averaged outputs); `cheapest met` = the least costly run within the target.\n"
        );
        let _ = writeln!(
            s,
            "| case | code | metric | best error | at resolution | its CPU s | cheapest met (CPU s) |"
        );
        let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|");
        let mut verdicts = Vec::new();
        let best_of = |c: &CaseReport, key: &str| -> Option<f64> {
            c.runs
                .iter()
                .filter_map(|r| r.error(key).map(f64::abs))
                .min_by(f64::total_cmp)
        };
        for id in &shared {
            let codes: Vec<&CaseReport> = self.cases.iter().filter(|c| &c.id == id).collect();
            for c in &codes {
                let key = c.metrics.first().map_or("", |m| m.key.as_str());
                let (best, cheap) = best_and_cheapest(c);
                let cost = |r: &RunReport| r.cpu_seconds.unwrap_or(r.wall_seconds);
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} |",
                    id,
                    c.code,
                    key,
                    fmt_opt(best.and_then(|r| r.error(key)), 2)
                        + &best
                            .and_then(|r| noise(r, key))
                            .map_or(String::new(), |n| format!(" ± {n:.1e}")),
                    best.map_or("-".into(), |r| r.resolution.to_string()),
                    best.map_or("-".into(), |r| format!("{:.2}", cost(r))),
                    cheap.map_or("none".into(), |r| format!("{:.2}", cost(r)))
                );
            }
            // Every metric both codes measured: who reaches the smaller error.
            let Some(ours) = codes.iter().find(|c| c.code == "meniscus") else {
                continue;
            };
            for peer in codes.iter().filter(|c| c.code != "meniscus") {
                for m in &peer.metrics {
                    if !ours.metrics.iter().any(|o| o.key == m.key) {
                        continue;
                    }
                    let (o, t) = (best_of(ours, &m.key), best_of(peer, &m.key));
                    // A peer's best error below its own noise is luck of the average.
                    let within_noise = peer
                        .runs
                        .iter()
                        .filter(|r| r.error(&m.key).is_some_and(|e| Some(e.abs()) == t))
                        .find_map(|r| noise(r, &m.key))
                        .filter(|n| t.is_some_and(|t| *n > t))
                        .map_or(String::new(), |n| {
                            format!(
                                "; {}'s best error is within its noise ± {n:.1e}: not resolved",
                                peer.code
                            )
                        });
                    verdicts.push(match (o, t) {
                        (Some(o), Some(t)) if t < o => format!(
                            "{id}, {}: **{} is better** (best |error| {t:.2e} against our {o:.2e})",
                            m.key, peer.code
                        ),
                        (Some(o), Some(t)) => format!(
                            "{id}, {}: meniscus reaches the smaller error ({o:.2e} against {} {t:.2e})",
                            m.key, peer.code
                        ),
                        (None, Some(t)) => format!(
                            "{id}, {}: **{} is better**: it measured {t:.2e}, we measured nothing",
                            m.key, peer.code
                        ),
                        (_, None) => format!("{id}, {}: {} measured nothing", m.key, peer.code),
                    } + &within_noise
                        + ".");
                    // Cost: who meets the target (the plotted metric) for less CPU.
                    if ours.metrics.first().map(|x| &x.key) == Some(&m.key) {
                        let cost = |r: &RunReport| r.cpu_seconds.unwrap_or(r.wall_seconds);
                        let (oc, pc) = (best_and_cheapest(ours).1, best_and_cheapest(peer).1);
                        verdicts.push(match (oc, pc) {
                            (Some(o), Some(p)) if cost(p) < cost(o) => format!(
                                "{id}, {} within its target: **{} is cheaper** ({:.2} CPU s against our {:.2}).",
                                m.key, peer.code, cost(p), cost(o)
                            ),
                            (Some(o), Some(p)) => format!(
                                "{id}, {} within its target: meniscus is cheaper ({:.2} CPU s against {} {:.2}).",
                                m.key, cost(o), peer.code, cost(p)
                            ),
                            (None, Some(p)) => format!(
                                "{id}, {} within its target: **only {} meets it** ({:.2} CPU s); no run of ours does.",
                                m.key, peer.code, cost(p)
                            ),
                            (Some(o), None) => format!(
                                "{id}, {} within its target: only meniscus meets it ({:.2} CPU s); no run of {} does.",
                                m.key, cost(o), peer.code
                            ),
                            (None, None) => format!(
                                "{id}, {} within its target: neither meniscus nor {} meets it at the resolutions run.",
                                m.key, peer.code
                            ),
                        });
                    }
                }
            }
        }
        s.push('\n');
        for v in verdicts {
            let _ = writeln!(s, "- {v}");
        }
        s.push('\n');
        let _ = writeln!(s, "How each peer ran:\n");
        for id in &shared {
            for c in self
                .cases
                .iter()
                .filter(|c| &c.id == id && c.code != "meniscus")
            {
                let _ = writeln!(s, "- {id} ({}): {} — {}", c.code, c.title, c.setup);
            }
        }
        s.push('\n');
        s
    }

    /// The CSV: one line per run and metric.
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "case,code,resolution_name,resolution,status,particles,steps,time_s,wall_seconds,cpu_seconds,metric,unit,error,target,met,order,reason\n",
        );
        for c in &self.cases {
            for r in &c.runs {
                for (m, spec) in r.metrics.iter().zip(&c.metrics) {
                    let reason = r
                        .reason
                        .as_deref()
                        .unwrap_or("")
                        .replace('"', "'")
                        .replace('\n', " ");
                    let _ = writeln!(
                        s,
                        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
                        c.id,
                        c.code,
                        c.resolution_name,
                        r.resolution,
                        r.status,
                        r.particles,
                        r.steps,
                        r.time,
                        r.wall_seconds,
                        r.cpu_seconds.map_or(String::new(), |v| v.to_string()),
                        m.key,
                        spec.unit.label(),
                        m.error.map_or(String::new(), |v| v.to_string()),
                        spec.target,
                        m.met,
                        c.order(&m.key).map_or(String::new(), |v| v.to_string()),
                        reason
                    );
                }
            }
        }
        s
    }

    /// The Markdown report; images are linked as `{image_prefix}{file}`.
    pub fn to_markdown(&self, image_prefix: &str) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Validation report\n");
        let _ = writeln!(
            s,
            "Measured {}, {} case list, {:.0} s wall in all.\n",
            self.run.describe(),
            if self.quick {
                "the QUICK (small-resolution)"
            } else {
                "the full"
            },
            self.run.total_wall_seconds
        );
        let _ = writeln!(
            s,
            "`met` = |error| <= target at that resolution. Errors are signed: relative (`rel`), degrees (`deg`), fractions of the box width (`W`) or absolute (`abs`). A run that did not complete shows its status and reason and has no error.\n"
        );
        for n in &self.notes {
            let _ = writeln!(s, "> **Note:** {n}\n");
        }
        let _ = writeln!(s, "## Cases, resolutions and parameters\n");
        let _ = writeln!(
            s,
            "| case | code | resolutions | parameters | description |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|");
        for c in &self.cases {
            let res: Vec<String> = c.runs.iter().map(|r| r.resolution.to_string()).collect();
            let params = c.runs.first().map_or(String::new(), |r| {
                r.params
                    .iter()
                    .filter(|(k, _)| k.as_str() != "resolution")
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            });
            let _ = writeln!(
                s,
                "| {} | {} | {} = {} | {} | {} |",
                c.id,
                c.code,
                c.resolution_name,
                res.join(", "),
                if params.is_empty() {
                    "preset defaults".into()
                } else {
                    params
                },
                c.title
            );
        }
        s.push('\n');
        s.push_str(&self.peer_markdown());
        let _ = writeln!(s, "## Summary (the plotted metric of each case)\n");
        let _ = writeln!(
            s,
            "| case | code | resolution | particles | steps | wall s | CPU s | status | metric | error | target | met |"
        );
        let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---|---|---:|---:|---|");
        for c in &self.cases {
            let Some(spec) = c.metrics.first() else {
                continue;
            };
            for r in &c.runs {
                let m = r.metrics.first();
                let _ =
                    writeln!(
                    s,
                    "| {} | {} | {} = {} | {} | {} | {:.2} | {} | {} | {} ({}) | {} | {} | {} |",
                    c.id,
                    c.code,
                    c.resolution_name,
                    r.resolution,
                    r.particles,
                    r.steps,
                    r.wall_seconds,
                    r.cpu_seconds.map_or("-".into(), |v| format!("{v:.2}")),
                    r.status_cell(),
                    spec.key,
                    spec.unit.label(),
                    fmt_opt(m.and_then(|m| m.error), 2),
                    spec.target,
                    if m.is_some_and(|m| m.met) { "yes" } else { "**no**" }
                );
            }
        }
        let _ = writeln!(s, "\n## Convergence orders\n");
        let _ = writeln!(
            s,
            "Least-squares order = minus the slope of ln|error| against ln(resolution) over the completed runs; pairwise = between consecutive resolutions. An order is only meaningful while the error is above its noise floor.\n"
        );
        let _ = writeln!(
            s,
            "| case | code | metric | resolutions | order (LS) | pairwise |"
        );
        let _ = writeln!(s, "|---|---|---|---|---:|---|");
        for c in &self.cases {
            for o in &c.orders {
                let res: Vec<String> = c.runs.iter().map(|r| r.resolution.to_string()).collect();
                let pw: Vec<String> = o.pairwise.iter().map(|v| fmt_order(*v)).collect();
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} |",
                    c.id,
                    c.code,
                    o.metric,
                    res.join(", "),
                    fmt_order(o.order),
                    pw.join(", ")
                );
            }
        }
        if !self.plots.is_empty() {
            let _ = writeln!(s, "\n## Plots\n");
            for p in &self.plots {
                let _ = writeln!(
                    s,
                    "### {}\n\n![{}]({}{})\n",
                    p.title, p.title, image_prefix, p.file
                );
            }
        }
        let _ = writeln!(s, "## Every metric\n");
        let _ = writeln!(
            s,
            "| case | code | resolution | status | metric | unit | error | target | met | target source |"
        );
        let _ = writeln!(s, "|---|---|---:|---|---|---|---:|---:|---|---|");
        for c in &self.cases {
            for r in &c.runs {
                for (m, spec) in r.metrics.iter().zip(&c.metrics) {
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                        c.id,
                        c.code,
                        r.resolution,
                        r.status_cell(),
                        m.key,
                        spec.unit.label(),
                        fmt_opt(m.error, 3),
                        spec.target,
                        if m.met { "yes" } else { "**no**" },
                        spec.source
                    );
                }
            }
        }
        let failed: Vec<String> = self
            .cases
            .iter()
            .flat_map(|c| {
                c.runs
                    .iter()
                    .filter(|r| r.status != "completed")
                    .map(move |r| {
                        format!(
                            "- {} ({}) at {} = {}: {}: {}",
                            c.id,
                            c.code,
                            c.resolution_name,
                            r.resolution,
                            r.status,
                            r.reason.as_deref().unwrap_or("no reason given")
                        )
                    })
            })
            .collect();
        if !failed.is_empty() {
            let _ = writeln!(s, "\n## Runs that did not complete\n");
            for f in failed {
                let _ = writeln!(s, "{f}");
            }
        }
        let mut warned = String::new();
        for c in &self.cases {
            for r in c.runs.iter().filter(|r| !r.warnings.is_empty()) {
                let _ = writeln!(
                    warned,
                    "- {} ({}) at {} = {}, {}:",
                    c.id, c.code, c.resolution_name, r.resolution, r.status
                );
                for w in &r.warnings {
                    let _ = writeln!(warned, "  - {}", w.markdown());
                }
            }
        }
        if !warned.is_empty() {
            let _ = writeln!(s, "\n## Runs with warnings\n\nsummary.json `warnings` (src/engine/quality.rs): why a run's numbers are not to be read as a result (t: first seen).\n\n{warned}");
        }
        s
    }
}
