//! The `meniscus` command line.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};

use meniscus::engine::run::{not_started, run, Status};
use meniscus::output::DirWriter;
use meniscus::scene::{presets, validate_scene, Limits, Scene};
use meniscus::Simulation;

#[derive(Parser)]
#[command(
    name = "meniscus",
    version,
    about = "Wetting and surface-tension flows with the Finite Pointset Method"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// The case lists of `meniscus validate`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Suite {
    /// The validation cases (accuracy report).
    Validation,
    /// The stability map (issue #7).
    Stiff,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scene to its end time and write summary.json, diagnostics.csv and frames.
    Run {
        /// Scene JSON file.
        scene: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// List the built-in scenes.
    Presets,
    /// Start the simulation service (HTTP + WebSocket job server with an embedded store).
    Serve {
        /// Listen address (env MENISCUS_ADDR).
        #[arg(long)]
        addr: Option<std::net::SocketAddr>,
        /// Data directory: database, frames, checkpoints (env MENISCUS_DATA_DIR).
        #[arg(long)]
        data_dir: Option<PathBuf>,
        /// Jobs that run at once (env MENISCUS_WORKERS).
        #[arg(long)]
        workers: Option<usize>,
        /// Largest request body in bytes (env MENISCUS_MAX_BODY_BYTES).
        #[arg(long)]
        max_body_bytes: Option<usize>,
        /// Largest particle count of a job (env MENISCUS_MAX_PARTICLES).
        #[arg(long)]
        max_particles: Option<usize>,
        /// Largest number of output records of a job (env MENISCUS_MAX_OUTPUTS).
        #[arg(long)]
        max_outputs: Option<usize>,
        /// Largest number of queued jobs (env MENISCUS_MAX_QUEUED).
        #[arg(long)]
        max_queued: Option<usize>,
        /// Largest number of frames stored per job (env MENISCUS_MAX_FRAMES).
        #[arg(long)]
        max_frames: Option<usize>,
        /// Largest frame rate sent to one socket client (env MENISCUS_STREAM_FPS).
        #[arg(long)]
        stream_fps: Option<f64>,
        /// Steps between checkpoints (env MENISCUS_CHECKPOINT_EVERY).
        #[arg(long)]
        checkpoint_every: Option<u64>,
    },
    /// Run the validation cases at several resolutions and write the accuracy report
    /// (report.json, report.csv, report.md, SVG plots).
    Validate {
        /// Cases by id or prefix (static-drop, square-drop, oscillating-drop, sessile,
        /// sessile-60, sessile-gravity, container, ...; with --suite stiff: map, theta, oh,
        /// bond, radius, sigma, water, theta-165, ...); every case when none is given.
        cases: Vec<String>,
        /// Which suite: `validation` (accuracy against exact answers) or `stiff` (the
        /// stability map of stiff and extreme cases, docs/STABILITY.md).
        #[arg(long, value_enum, default_value_t = Suite::Validation)]
        suite: Suite,
        /// The quick list: smaller resolutions and shorter runs (a few minutes).
        #[arg(long)]
        quick: bool,
        /// Output directory (the service serves DATA_DIR/report); default `validation`, or
        /// `stability` with --suite stiff.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also write the Markdown report here (e.g. docs/VALIDATION.md), images linked relative to it.
        #[arg(long)]
        doc: Option<PathBuf>,
        /// A peer code's results in the report format (bench/peers/...); repeatable.
        #[arg(long = "peer")]
        peers: Vec<PathBuf>,
        /// Rewrite the report from this report.json (with --peer files merged) instead of running.
        #[arg(long)]
        from: Option<PathBuf>,
        /// With --suite stiff: add the runs of these stability report.json files (a run replaces
        /// the one of the same id; totals add up), e.g. the rest of an interrupted suite. With the
        /// accuracy suite: the cases of these report.json files replace those of the same code
        /// and id (e.g. one case re-run after a change, merged into the full report with --from).
        #[arg(long = "merge")]
        merge: Vec<PathBuf>,
        /// With the accuracy suite: the runs of these report.json files replace the runs at the
        /// same resolution of the case of the same code and id, and the case's other runs are
        /// kept (e.g. one case re-run at some of its resolutions); a case not in the report is
        /// added. With --suite stiff the same as --merge.
        #[arg(long = "merge-runs")]
        merge_runs: Vec<PathBuf>,
        /// A note for the top of the Markdown report; repeatable.
        #[arg(long = "note")]
        notes: Vec<String>,
        /// Run every selected case at these resolutions instead (comma-separated).
        #[arg(long, value_delimiter = ',')]
        resolutions: Vec<f64>,
        /// Threads per run.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// List the cases (with --quick: the quick ones) and exit.
        #[arg(long)]
        list: bool,
        /// No progress lines.
        #[arg(long)]
        quiet: bool,
    },
    /// Print a built-in scene as JSON.
    Preset {
        /// Preset name.
        name: String,
        /// Override a parameter or a dotted scene path: --set resolution=40 --set time.end=0.5
        #[arg(long = "set")]
        set: Vec<String>,
    },
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn real_main() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Run { scene, out, quiet } => {
            let text = std::fs::read_to_string(&scene)
                .with_context(|| format!("reading {}", scene.display()))?;
            let sc = match Scene::from_json(&text)
                .and_then(|s| validate_scene(&s, &Limits::default()).map(|_| s))
            {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("invalid scene: {e}");
                    return Ok(ExitCode::from(2));
                }
            };
            let mut w = DirWriter::new(&out, sc.output.frames, quiet)
                .with_context(|| format!("creating {}", out.display()))?;
            let summary = match Simulation::new(&sc) {
                Ok(mut sim) => run(&mut sim, &mut w),
                Err(e) => not_started(&sc, &e),
            };
            w.finish(&summary).context("writing the summary")?;
            if !quiet {
                eprintln!(
                    "{}: {} after {} steps, t = {:.4e} s, {:.2} s wall",
                    sc.name,
                    summary.status.as_str(),
                    summary.steps,
                    summary.time,
                    summary.wall_seconds
                );
                if let Some(r) = &summary.reason {
                    eprintln!("reason: {r}");
                }
            }
            // Warnings are printed even with --quiet: they qualify the result.
            for w in &summary.warnings {
                eprintln!("warning: {w}");
            }
            Ok(match summary.status {
                Status::Completed => ExitCode::SUCCESS,
                Status::Diverged => ExitCode::from(3),
                Status::Cancelled | Status::Failed => ExitCode::from(1),
            })
        }
        Cmd::Serve {
            addr,
            data_dir,
            workers,
            max_body_bytes,
            max_particles,
            max_outputs,
            max_queued,
            max_frames,
            stream_fps,
            checkpoint_every,
        } => {
            let mut c = meniscus::service::Config::from_env()?;
            if let Some(v) = addr {
                c.addr = v;
            }
            if let Some(v) = data_dir {
                c.data_dir = v;
            }
            if let Some(v) = workers {
                c.workers = v;
            }
            if let Some(v) = max_body_bytes {
                c.max_body_bytes = v;
            }
            if let Some(v) = max_particles {
                c.max_particles = v;
            }
            if let Some(v) = max_outputs {
                c.max_outputs = v;
            }
            if let Some(v) = max_queued {
                c.max_queued = v;
            }
            if let Some(v) = max_frames {
                c.max_frames = v;
            }
            if let Some(v) = stream_fps {
                c.stream_fps = v;
            }
            if let Some(v) = checkpoint_every {
                c.checkpoint_every = v;
            }
            let rt = tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .build()
                .context("starting the async runtime")?;
            rt.block_on(meniscus::service::serve(c))?;
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Validate {
            cases,
            suite: Suite::Stiff,
            out,
            doc,
            from,
            merge,
            merge_runs,
            notes,
            threads,
            list,
            quiet,
            ..
        } => stiff_cmd(
            cases,
            &out.unwrap_or_else(|| PathBuf::from("stability")),
            doc.as_deref(),
            from.as_deref(),
            &[merge, merge_runs].concat(),
            &notes,
            threads,
            list,
            quiet,
        ),
        Cmd::Validate {
            cases,
            suite: Suite::Validation,
            quick,
            out,
            doc,
            peers,
            from,
            resolutions,
            notes,
            threads,
            list,
            quiet,
            merge,
            merge_runs,
        } => validate_cmd(
            cases,
            quick,
            &out.unwrap_or_else(|| PathBuf::from("validation")),
            doc.as_deref(),
            &[peers, merge].concat(),
            &merge_runs,
            from.as_deref(),
            &resolutions,
            &notes,
            threads,
            list,
            quiet,
        ),
        Cmd::Presets => {
            for p in presets::list() {
                println!("{:16} {}", p.name, p.description);
                for q in &p.params {
                    println!(
                        "    {:20} default {:<10} [{}, {}]  {}",
                        q.name, q.default, q.min, q.max, q.description
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Preset { name, set } => {
            let mut params = BTreeMap::new();
            for s in &set {
                match presets::parse_assignment(s) {
                    Ok((k, v)) => {
                        params.insert(k, v);
                    }
                    Err(e) => {
                        eprintln!("{e}");
                        return Ok(ExitCode::from(2));
                    }
                }
            }
            match presets::build(&name, &params)
                .and_then(|s| validate_scene(&s, &Limits::default()).map(|_| s))
            {
                Ok(s) => {
                    println!("{}", serde_json::to_string_pretty(&s)?);
                    Ok(ExitCode::SUCCESS)
                }
                Err(e) => {
                    eprintln!("invalid preset: {e}");
                    Ok(ExitCode::from(2))
                }
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn stiff_cmd(
    cases: Vec<String>,
    out: &std::path::Path,
    doc: Option<&std::path::Path>,
    from: Option<&std::path::Path>,
    merge: &[PathBuf],
    notes: &[String],
    threads: usize,
    list: bool,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    use meniscus::validate::stiff;
    let specs = stiff::select(stiff::stiff_cases(), &cases)?;
    if list {
        for s in &specs {
            println!("{:22} {}", s.id, s.command());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut report = match from {
        Some(path) => stiff::StabilityReport::read(path)?,
        None => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads.max(1))
                .build()
                .context("starting the thread pool")?;
            let mut partial = |r: &stiff::StabilityReport| {
                let mut r = r.clone();
                stiff::write_report(&mut r, out, None)
            };
            pool.install(|| stiff::run_all(&specs, threads.max(1), !quiet, &mut partial))?
        }
    };
    for m in merge {
        stiff::merge(&mut report, stiff::StabilityReport::read(m)?);
    }
    report.notes.extend(notes.iter().cloned());
    stiff::write_report(&mut report, out, doc)?;
    let done = report.runs.iter().filter(|r| r.completed()).count();
    eprintln!(
        "stability report in {}: {done} of {} runs completed, {:.0} CPU s, {:.0} s wall",
        out.display(),
        report.runs.len(),
        report.total_cpu_seconds,
        report.run.total_wall_seconds
    );
    Ok(ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
fn validate_cmd(
    cases: Vec<String>,
    quick: bool,
    out: &std::path::Path,
    doc: Option<&std::path::Path>,
    peers: &[PathBuf],
    merge_runs: &[PathBuf],
    from: Option<&std::path::Path>,
    resolutions: &[f64],
    notes: &[String],
    threads: usize,
    list: bool,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    use meniscus::validate;
    let all = if quick {
        validate::quick_cases()
    } else {
        validate::full_cases()
    };
    let mut specs = validate::select(all, &cases)?;
    if !resolutions.is_empty() {
        let mut r = resolutions.to_vec();
        r.sort_by(f64::total_cmp);
        for s in &mut specs {
            s.resolutions.clone_from(&r);
        }
    }
    if list {
        for s in &specs {
            let res: Vec<String> = s.resolutions.iter().map(|r| r.to_string()).collect();
            println!(
                "{:18} {} = {}  metrics: {}",
                s.id,
                s.resolution_name,
                res.join(", "),
                s.metrics
                    .iter()
                    .map(|m| format!("{} <= {} {}", m.key, m.target, m.unit.label()))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut report = match from {
        Some(path) => validate::Report::read(path)?,
        None => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads.max(1))
                .build()
                .context("starting the thread pool")?;
            // The report so far is written after every case: a long run interrupted keeps
            // what it measured.
            let mut partial = |r: &validate::Report| {
                let mut r = r.clone();
                validate::write_report(&mut r, out, None)
            };
            pool.install(|| validate::run_all(&specs, quick, threads.max(1), !quiet, &mut partial))?
        }
    };
    if !resolutions.is_empty() && from.is_none() {
        report.notes.push(format!(
            "resolutions set on the command line for every case: {resolutions:?}"
        ));
    }
    // A note given again (a re-render with --from) is not repeated.
    for n in notes {
        if !report.notes.contains(n) {
            report.notes.push(n.clone());
        }
    }
    let read_all = |paths: &[PathBuf]| {
        paths
            .iter()
            .map(|p| validate::Report::read(p))
            .collect::<Result<Vec<_>, _>>()
    };
    report.merge_peers(read_all(peers)?);
    report.merge_runs(read_all(merge_runs)?);
    let order: Vec<String> = validate::full_cases().into_iter().map(|c| c.id).collect();
    report.sort_cases(&order);
    validate::write_report(&mut report, out, doc)?;
    let (mut met, mut all_metrics, mut not_completed) = (0, 0, 0);
    for c in report.cases.iter().filter(|c| c.code == "meniscus") {
        for r in &c.runs {
            not_completed += usize::from(r.status != "completed");
            for m in &r.metrics {
                all_metrics += 1;
                met += usize::from(m.met);
            }
        }
    }
    eprintln!(
        "validation report in {}: {met} of {all_metrics} targets met, {not_completed} runs not completed, {:.0} s",
        out.display(),
        report.run.total_wall_seconds
    );
    Ok(ExitCode::SUCCESS)
}
