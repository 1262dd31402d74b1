//! Line plots as standalone SVG (no dependencies): linear or log axes, one polyline with
//! markers per series, a legend. Every series is a `<g class="series" data-name=...>` so tests
//! and users can find it.

use std::fmt::Write as _;

/// One line of a plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points; non-finite ones (and non-positive ones on a log axis) are skipped.
    pub points: Vec<(f64, f64)>,
    /// Dashed line (peers, reference lines).
    pub dashed: bool,
    /// No markers (dense time series).
    pub line_only: bool,
    /// Palette index (series of one group share a colour); None: the series' position.
    pub colour: Option<usize>,
}

/// A plot.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSpec {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Logarithmic x axis.
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
    /// The lines.
    pub series: Vec<Series>,
}

const PALETTE: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
    "#7f7f7f", "#bcbd22",
];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Axis range and ticks (in axis units: log10 of the value on a log axis).
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Axis {
    fn of(values: &[f64], log: bool) -> Option<Axis> {
        let v: Vec<f64> = values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .map(|v| if log { v.log10() } else { v })
            .collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            return None;
        }
        let span = hi - lo;
        let (lo, hi) = if log {
            let pad = 0.06 * span.max(0.3);
            (lo - pad, hi + pad)
        } else {
            let span = if span > 0.0 { span } else { lo.abs().max(1.0) };
            (lo - 0.05 * span, hi + 0.05 * span)
        };
        Some(Axis { lo, hi, log })
    }

    fn map(&self, v: f64) -> Option<f64> {
        if !v.is_finite() || (self.log && v <= 0.0) {
            return None;
        }
        let a = if self.log { v.log10() } else { v };
        Some((a - self.lo) / (self.hi - self.lo))
    }

    /// (position in [0, 1], label).
    fn ticks(&self) -> Vec<(f64, String)> {
        if self.log {
            let decades = self.hi - self.lo;
            let mantissas: &[f64] = if decades > 3.0 {
                &[1.0]
            } else if decades > 1.2 {
                &[1.0, 2.0, 5.0]
            } else {
                &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
            };
            let step = (decades / 8.0).ceil().max(1.0) as i64;
            let mut t = Vec::new();
            let mut e = self.lo.floor() as i64;
            while (e as f64) <= self.hi.ceil() {
                if e.rem_euclid(step) == 0 {
                    for m in mantissas {
                        let v = m * 10f64.powi(e as i32);
                        let a = v.log10();
                        if a >= self.lo && a <= self.hi {
                            t.push(((a - self.lo) / decades, log_label(v)));
                        }
                    }
                }
                e += 1;
            }
            t
        } else {
            let span = self.hi - self.lo;
            let raw = span / 6.0;
            let mag = 10f64.powf(raw.log10().floor());
            let step = [1.0, 2.0, 5.0, 10.0]
                .iter()
                .map(|m| m * mag)
                .find(|s| *s >= raw)
                .unwrap_or(10.0 * mag);
            let mut t = Vec::new();
            let mut v = (self.lo / step).ceil() * step;
            while v <= self.hi + 1e-12 * span {
                if v.abs() < 1e-9 * step {
                    v = 0.0;
                }
                let label = if step >= 1.0 {
                    format!("{v:.0}")
                } else {
                    format!("{:.*}", (-step.log10().floor()) as usize, v)
                };
                t.push(((v - self.lo) / span, label));
                v += step;
            }
            t
        }
    }
}

/// A compact label of a tick value: plain below 1e4 and down to 0.01, else m e n.
/// The x label centred at `x_at` and the y label rotated -90 deg about `y_at`.
fn axis_labels(s: &mut String, x_at: [f64; 2], y_at: [f64; 2], x_label: &str, y_label: &str) {
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        x_at[0],
        x_at[1],
        esc(x_label)
    );
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle" transform="rotate(-90 {} {})">{}</text>"#,
        y_at[0],
        y_at[1],
        y_at[0],
        y_at[1],
        esc(y_label)
    );
}

fn log_label(v: f64) -> String {
    if (0.01..1e4).contains(&v) {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let e = v.log10().floor();
        let m = (v / 10f64.powf(e)).round();
        if m == 1.0 {
            format!("1e{}", e as i64)
        } else {
            format!("{m}e{}", e as i64)
        }
    }
}

/// Render a plot as SVG text (an empty plot with a note when no series has a point).
pub fn render(p: &PlotSpec) -> String {
    let (w, h) = (800.0, 460.0);
    let (left, right, top, bottom) = (80.0, 290.0, 40.0, 60.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let xs: Vec<f64> = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .collect();
    let ys: Vec<f64> = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .collect();
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(s, r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
    let _ = write!(
        s,
        r#"<text class="title" x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        left + pw / 2.0,
        esc(&p.title)
    );
    let (Some(ax), Some(ay)) = (Axis::of(&xs, p.x_log), Axis::of(&ys, p.y_log)) else {
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">no data</text></svg>"#,
            left + pw / 2.0,
            top + ph / 2.0
        );
        return s;
    };
    let px = |v: f64| ax.map(v).map(|f| left + f * pw);
    let py = |v: f64| ay.map(v).map(|f| top + (1.0 - f) * ph);
    // Frame, grid and ticks.
    let _ = write!(
        s,
        r##"<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="#333"/>"##
    );
    for (f, label) in ax.ticks() {
        let x = left + f * pw;
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{top}" x2="{x:.1}" y2="{}" stroke="#ddd"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
            top + ph,
            top + ph + 16.0,
            esc(&label)
        );
    }
    for (f, label) in ay.ticks() {
        let y = top + (1.0 - f) * ph;
        let _ = write!(
            s,
            r##"<line x1="{left}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            left + pw,
            left - 6.0,
            y + 4.0,
            esc(&label)
        );
    }
    axis_labels(
        &mut s,
        [left + pw / 2.0, h - 18.0],
        [18.0, top + ph / 2.0],
        &p.x_label,
        &p.y_label,
    );
    // Series.
    for (k, ser) in p.series.iter().enumerate() {
        let colour = PALETTE[ser.colour.unwrap_or(k) % PALETTE.len()];
        let pts: Vec<(f64, f64)> = ser
            .points
            .iter()
            .filter_map(|&(x, y)| Some((px(x)?, py(y)?)))
            .collect();
        let _ = write!(
            s,
            r#"<g class="series" data-name="{}" data-points="{}">"#,
            esc(&ser.name),
            pts.len()
        );
        if pts.len() > 1 {
            let d: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
            let _ = write!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.8"{}/>"#,
                d.join(" "),
                if ser.dashed {
                    r#" stroke-dasharray="6 4""#
                } else {
                    ""
                }
            );
        }
        if !ser.line_only || pts.len() == 1 {
            for (x, y) in &pts {
                let _ = write!(
                    s,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="3.5" fill="{}" stroke="{colour}" stroke-width="1.5"/>"#,
                    if ser.dashed { "#ffffff" } else { colour }
                );
            }
        }
        // Legend entry.
        let ly = top + 8.0 + 18.0 * k as f64;
        let lx = left + pw + 12.0;
        let _ = write!(
            s,
            r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="2"{}/><text x="{}" y="{}">{}</text></g>"#,
            lx + 22.0,
            if ser.dashed {
                r#" stroke-dasharray="6 4""#
            } else {
                ""
            },
            lx + 28.0,
            ly + 4.0,
            esc(&ser.name)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// One cell of a [`GridSpec`].
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Column value (columns are the distinct values, ascending).
    pub x: f64,
    /// Row value (rows ascending upwards).
    pub y: f64,
    /// Outcome: `completed` (green), `diverged` (red), `step_cap` (orange), else grey.
    pub class: String,
    /// Text lines in the cell.
    pub lines: Vec<String>,
}

/// A map of outcomes over two factors: one coloured cell per (x, y).
#[derive(Debug, Clone, PartialEq)]
pub struct GridSpec {
    /// Title.
    pub title: String,
    /// Column axis label.
    pub x_label: String,
    /// Row axis label.
    pub y_label: String,
    /// The cells.
    pub cells: Vec<Cell>,
}

fn class_colour(class: &str) -> &'static str {
    match class {
        "completed" => "#a6dba0",
        "diverged" => "#f4a582",
        "step_cap" => "#fee090",
        _ => "#d9d9d9",
    }
}

/// Render an outcome map as SVG text; each cell is a `<g class="cell" data-x data-y
/// data-class>`.
pub fn render_grid(g: &GridSpec) -> String {
    let distinct = |f: &dyn Fn(&Cell) -> f64| {
        let mut v: Vec<f64> = g.cells.iter().map(f).filter(|v| v.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let xs = distinct(&|c| c.x);
    let ys = distinct(&|c| c.y);
    let (cw, ch) = (130.0, 64.0);
    let (left, top, right, bottom) = (110.0, 44.0, 170.0, 56.0);
    let (pw, ph) = (cw * xs.len().max(1) as f64, ch * ys.len().max(1) as f64);
    let (w, h) = (left + pw + right, top + ph + bottom);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(s, r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
    let _ = write!(
        s,
        r#"<text class="title" x="{}" y="24" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        esc(&g.title)
    );
    for c in &g.cells {
        let (Some(i), Some(j)) = (
            xs.iter().position(|v| *v == c.x),
            ys.iter().position(|v| *v == c.y),
        ) else {
            continue;
        };
        let x = left + cw * i as f64;
        let y = top + ph - ch * (j + 1) as f64;
        let _ = write!(
            s,
            r##"<g class="cell" data-x="{}" data-y="{}" data-class="{}"><rect x="{x}" y="{y}" width="{cw}" height="{ch}" fill="{}" stroke="#555"/>"##,
            c.x,
            c.y,
            esc(&c.class),
            class_colour(&c.class)
        );
        for (k, line) in c.lines.iter().enumerate() {
            let _ = write!(
                s,
                r#"<text x="{}" y="{}" text-anchor="middle"{}>{}</text>"#,
                x + cw / 2.0,
                y + 18.0 + 16.0 * k as f64,
                if k == 0 { r#" font-weight="bold""# } else { "" },
                esc(line)
            );
        }
        s.push_str("</g>");
    }
    for (i, v) in xs.iter().enumerate() {
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{v}</text>"#,
            left + cw * (i as f64 + 0.5),
            top + ph + 16.0
        );
    }
    for (j, v) in ys.iter().enumerate() {
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{v}</text>"#,
            left - 8.0,
            top + ph - ch * (j as f64 + 0.5) + 4.0
        );
    }
    axis_labels(
        &mut s,
        [left + pw / 2.0, h - 14.0],
        [22.0, top + ph / 2.0],
        &g.x_label,
        &g.y_label,
    );
    for (k, class) in ["completed", "diverged", "step_cap", "failed"]
        .iter()
        .enumerate()
    {
        let ly = top + 10.0 + 22.0 * k as f64;
        let lx = left + pw + 16.0;
        let _ = write!(
            s,
            r##"<rect x="{lx}" y="{}" width="16" height="14" fill="{}" stroke="#555"/><text x="{}" y="{}">{class}</text>"##,
            ly - 11.0,
            class_colour(class),
            lx + 22.0,
            ly
        );
    }
    s.push_str("</svg>\n");
    s
}
