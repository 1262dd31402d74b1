//! Writing a run to a directory: `diagnostics.csv`, `frames/frame_NNNNN.vtu` with a
//! `frames.pvd` time series for ParaView, and `summary.json`; a progress line on stderr.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::engine::diagnostics::Record;
use crate::engine::frame::Frame;
use crate::engine::run::{Control, Observer, Summary};
use crate::engine::Simulation;

/// An observer that writes a run into a directory.
pub struct DirWriter {
    dir: PathBuf,
    csv: Option<BufWriter<File>>,
    columns: Vec<&'static str>,
    frames: bool,
    frame_list: Vec<(f64, String)>,
    quiet: bool,
    started: Instant,
    last_print: Option<Instant>,
    start_step: u64,
}

impl DirWriter {
    /// Create (or reuse) the directory.
    pub fn new(dir: &Path, frames: bool, quiet: bool) -> std::io::Result<Self> {
        fs::create_dir_all(dir)?;
        if frames {
            fs::create_dir_all(dir.join("frames"))?;
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            csv: None,
            columns: Vec::new(),
            frames,
            frame_list: Vec::new(),
            quiet,
            started: Instant::now(),
            last_print: None,
            start_step: 0,
        })
    }

    /// Finish: the ParaView series file and the summary.
    pub fn finish(&mut self, summary: &Summary) -> std::io::Result<()> {
        if let Some(csv) = self.csv.as_mut() {
            csv.flush()?;
        }
        if self.frames && !self.frame_list.is_empty() {
            let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
            for (t, f) in &self.frame_list {
                s.push_str(&format!(
                    "<DataSet timestep=\"{t}\" part=\"0\" file=\"frames/{f}\"/>\n"
                ));
            }
            s.push_str("</Collection>\n</VTKFile>\n");
            fs::write(self.dir.join("frames.pvd"), s)?;
        }
        let text = serde_json::to_string_pretty(summary).map_err(std::io::Error::other)?;
        fs::write(self.dir.join("summary.json"), text + "\n")?;
        if !self.quiet {
            eprintln!();
        }
        Ok(())
    }
}

/// One CSV line of a record (non-finite values as empty cells).
pub fn csv_line(rec: &Record) -> String {
    rec.values
        .iter()
        .map(|(_, v)| {
            if v.is_finite() {
                format!("{v}")
            } else {
                String::new()
            }
        })
        .collect::<Vec<_>>()
        .join(",")
}

/// The CSV header of a record.
pub fn csv_header(rec: &Record) -> String {
    rec.values
        .iter()
        .map(|(k, _)| *k)
        .collect::<Vec<_>>()
        .join(",")
}

impl Observer for DirWriter {
    fn output(&mut self, sim: &Simulation, index: u64, rec: &Record) -> Result<(), String> {
        let io = |e: std::io::Error| format!("writing output: {e}");
        if self.csv.is_none() {
            let f = File::create(self.dir.join("diagnostics.csv")).map_err(io)?;
            let mut w = BufWriter::new(f);
            writeln!(w, "{}", csv_header(rec)).map_err(io)?;
            self.csv = Some(w);
            self.columns = rec.values.iter().map(|(k, _)| *k).collect();
            self.start_step = sim.step;
        }
        if let Some(w) = self.csv.as_mut() {
            // By the header's columns: a value a later record lacks is an empty cell.
            let line = self
                .columns
                .iter()
                .map(|k| match rec.get(k) {
                    Some(v) if v.is_finite() => format!("{v}"),
                    _ => String::new(),
                })
                .collect::<Vec<_>>()
                .join(",");
            writeln!(w, "{line}").map_err(io)?;
        }
        if self.frames {
            let name = format!("frame_{index:05}.vtu");
            let frame = Frame::of(sim, index);
            fs::write(self.dir.join("frames").join(&name), frame.to_vtu()).map_err(io)?;
            self.frame_list.push((sim.time, name));
        }
        Ok(())
    }

    fn step(&mut self, sim: &Simulation) -> Control {
        if self.quiet {
            return Control::Continue;
        }
        let now = Instant::now();
        if self
            .last_print
            .is_some_and(|t| now.duration_since(t).as_secs_f64() < 0.25)
        {
            return Control::Continue;
        }
        self.last_print = Some(now);
        let el = self.started.elapsed().as_secs_f64();
        let prog = sim.progress();
        let rate = (sim.step - self.start_step) as f64 / el.max(1e-9);
        let eta = if prog > 0.0 {
            el * (1.0 - prog) / prog
        } else {
            f64::NAN
        };
        let width = 30;
        let fill = (prog * width as f64) as usize;
        eprint!(
            "\r[{}{}] {:5.1}%  t = {:.4e} s  step {}  {:.1} steps/s  ETA {:.0} s   ",
            "#".repeat(fill),
            " ".repeat(width - fill),
            100.0 * prog,
            sim.time,
            sim.step,
            rate,
            eta
        );
        Control::Continue
    }
}
