//! What the study writes and prints: the CSV files, the charts (error against
//! wall time and cell size), the stability map as a grid, and the Markdown report.

use super::measures::{ConvergenceRow, OrderFit};
use super::problems::Problem;
use super::stability::{Class, StabilityRow, BOUND_ENERGY_GROWTH, BOUND_V1_ACCEL, BOUND_V3_CELLS, BOUND_V3_ENERGY_LOSS};
use super::StudyReport;
use crate::common::{cpu_model, csv_text, today_utc, write_file, OutputError};
use mmpm::output::chart::{encode_png, LineChart, Series};
use mmpm::output::font::{draw_text, text_width, LINE};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Adapter, CPU, date and command: the label every figure and table carries.
#[derive(Debug, Clone)]
pub struct FigureLabel {
    /// The GPU adapter's description, or "none".
    pub adapter: String,
    pub cpu: String,
    /// UTC, YYYY-MM-DD.
    pub date: String,
    pub command: String,
}

impl FigureLabel {
    /// This machine's label: `adapter`, the CPU, today's date and `command`.
    pub fn new(adapter: String, command: String) -> FigureLabel {
        FigureLabel {
            adapter,
            cpu: format!("{}, {} threads", cpu_model(), rayon::current_num_threads()),
            date: today_utc(),
            command,
        }
    }

    pub fn lines(&self) -> String {
        format!("GPU: {}\nCPU: {}; {}\n{}", self.adapter, self.cpu, self.date, self.command)
    }
}

fn csv_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6e}")
    } else {
        String::new()
    }
}

pub const RUNS_HEADER: &str = "problem,measure,method,backend,h,cells_across,particles,steps,dt_factor,value,exact,error,error_cells,wall_s,status";
pub const ORDERS_HEADER: &str = "problem,measure,method,backend,levels,order";
pub const STABILITY_HEADER: &str = "problem,method,h,dt_factor,steps,class,reason,error,energy_growth,penetration_cells,solver_penetration_cells,wall_s";

pub fn runs_csv(runs: &[ConvergenceRow]) -> String {
    let mut s = format!("{RUNS_HEADER}\n");
    for r in runs {
        let m = &r.measure;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.3},{},{},{:.4},{},{},{},{},{:.4},{}",
            csv_text(r.problem.id()),
            m.name,
            csv_text(&r.method),
            r.backend,
            csv_num(r.h),
            r.cells_across,
            r.particles,
            r.steps,
            r.dt_factor,
            csv_num(m.value),
            csv_num(m.exact),
            csv_num(m.error),
            csv_num(m.cells),
            r.wall_seconds,
            csv_text(&r.status)
        );
    }
    s
}

pub fn orders_csv(orders: &[OrderFit]) -> String {
    let mut s = format!("{ORDERS_HEADER}\n");
    for o in orders {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            csv_text(o.problem.id()),
            o.measure,
            csv_text(&o.method),
            o.backend,
            o.levels,
            csv_num(o.order)
        );
    }
    s
}

pub fn stability_csv(rows: &[StabilityRow]) -> String {
    let mut s = format!("{STABILITY_HEADER}\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{:.4}",
            csv_text(r.problem.id()),
            csv_text(&r.method),
            csv_num(r.h),
            r.factor,
            r.steps,
            r.class.name(),
            csv_text(&r.reason),
            csv_num(r.error),
            csv_num(r.energy_growth),
            csv_num(r.penetration_cells),
            csv_num(r.solver_penetration_cells),
            r.wall_seconds
        );
    }
    s
}

/// One chart group: the problems and the measures it plots.
struct ChartGroup {
    file: &'static str,
    title: &'static str,
    measures: &'static [&'static str],
    problems: &'static [Problem],
}

const CHARTS: [ChartGroup; 8] = [
    ChartGroup {
        file: "v1_a",
        title: "V1 sliding block (mu = 0.3, 30 deg): |relative error in a|",
        measures: &["a"],
        problems: &[Problem::V1Flat, Problem::V1Ramp],
    },
    ChartGroup {
        file: "v2_a",
        title: "V2 disk on a 30 deg slope: |relative error in a|",
        measures: &["a"],
        problems: &[Problem::V2Roll, Problem::V2Slip],
    },
    ChartGroup {
        file: "v2_alpha",
        title: "V2 disk on a 30 deg slope: |relative error in d(omega)/dt|",
        measures: &["alpha"],
        problems: &[Problem::V2Roll, Problem::V2Slip],
    },
    ChartGroup {
        file: "v3_first_contact",
        title: "V3 disk impact: |first interaction - geometric contact| / contact time",
        measures: &["first_contact"],
        problems: &[Problem::V3Contact, Problem::V3Single],
    },
    ChartGroup {
        file: "v3_energy",
        title: "V3 disk impact: largest |E/E0 - 1| of the total energy",
        measures: &["energy"],
        problems: &[Problem::V3Contact, Problem::V3Single],
    },
    ChartGroup {
        file: "v4_v5_jump",
        title: "V4 / V5 imperfect interface: |relative error in the jump| against stress / D",
        measures: &["jump"],
        problems: &[Problem::V4Tension, Problem::V5Shear],
    },
    ChartGroup {
        file: "v4_v5_load",
        title: "V4 elongation implied by the stress, V5 shear stress: |relative error|",
        measures: &["elongation", "tau"],
        problems: &[Problem::V4Tension, Problem::V5Shear],
    },
    ChartGroup {
        file: "v9_a",
        title: "V9 block on rigid ramps drawn at 15-45 deg (mu = 0.2): |relative error in a|",
        measures: &["a"],
        problems: &Problem::V9,
    },
];

/// One line of a chart.
struct ChartLine {
    name: String,
    problem: Problem,
    measure: &'static str,
    method: String,
    backend: &'static str,
    /// (h, wall seconds, |error|).
    points: Vec<(f64, f64, f64)>,
}

fn chart_series(runs: &[ConvergenceRow], g: &ChartGroup) -> Vec<ChartLine> {
    let mut out: Vec<ChartLine> = Vec::new();
    for r in runs.iter().filter(|r| g.measures.contains(&r.measure.name) && g.problems.contains(&r.problem)) {
        let short = match r.problem {
            Problem::V1Flat => "flat",
            Problem::V1Ramp => "ramp",
            Problem::V2Roll => "roll",
            Problem::V2Slip => "slip",
            Problem::V3Contact | Problem::V3Single => "",
            Problem::V4Tension => "V4",
            Problem::V5Shear => "V5",
            Problem::V9Ramp15 => "15 deg",
            Problem::V9Ramp25 => "25 deg",
            Problem::V9Ramp35 => "35 deg",
            Problem::V9Ramp45 => "45 deg",
        };
        let what = if g.measures.len() > 1 {
            format!("{} ", r.measure.name)
        } else {
            String::new()
        };
        let name = format!(
            "{}{}{what}{}",
            if r.backend == "gpu" { "GPU: " } else { "" },
            if short.is_empty() { String::new() } else { format!("{short} ") },
            r.method
        );
        let p = (r.h, r.wall_seconds, r.measure.error.abs());
        match out.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push(p),
            None => out.push(ChartLine {
                name,
                problem: r.problem,
                measure: r.measure.name,
                method: r.method.clone(),
                backend: r.backend,
                points: vec![p],
            }),
        }
    }
    out
}

fn write_charts(report: &StudyReport, dir: &Path, files: &mut Vec<PathBuf>) -> Result<(), OutputError> {
    for g in &CHARTS {
        let ss = chart_series(&report.runs, g);
        if ss.is_empty() {
            continue;
        }
        let order = |l: &ChartLine| {
            report
                .orders
                .iter()
                .find(|o| o.problem == l.problem && o.measure == l.measure && o.method == l.method && o.backend == l.backend)
                .map(|o| o.order)
        };
        let time = LineChart {
            title: format!("{}\nagainst wall time (uGIMP unless marked linear)\n{}", g.title, report.label.lines()),
            x_label: "wall time per run (s)".into(),
            y_label: "|error|".into(),
            x_log: true,
            y_log: true,
            series: ss
                .iter()
                .map(|s| Series::new(s.name.clone(), s.points.iter().map(|p| (p.1, p.2)).collect()))
                .collect(),
            ..Default::default()
        };
        let cell = LineChart {
            title: format!(
                "{}\nagainst cell size (p: fitted order; uGIMP unless marked linear)\n{}",
                g.title,
                report.label.lines()
            ),
            x_label: "cell size h (m)".into(),
            y_label: "|error|".into(),
            x_log: true,
            y_log: true,
            series: ss
                .iter()
                .map(|s| {
                    let name = match order(s) {
                        Some(p) if p.is_finite() => format!("{} (p = {p:.2})", s.name),
                        _ => s.name.clone(),
                    };
                    Series::new(name, s.points.iter().map(|p| (p.0, p.2)).collect())
                })
                .collect(),
            ..Default::default()
        };
        for (chart, suffix) in [(time, "time"), (cell, "h")] {
            let path = dir.join(format!("study_{}_{suffix}.png", g.file));
            chart.save(&path, 1600, 800).map_err(|e| OutputError::new(&path, e))?;
            files.push(path);
        }
    }
    for (file, problems) in [("v1", [Problem::V1Flat, Problem::V1Ramp]), ("v3", [Problem::V3Contact, Problem::V3Single])] {
        let rows: Vec<&StabilityRow> = report.stability.iter().filter(|r| problems.contains(&r.problem)).collect();
        if rows.is_empty() {
            continue;
        }
        let img = stability_grid(&rows, &report.label);
        let path = dir.join(format!("study_stability_{file}.png"));
        let bytes = encode_png(&img).map_err(|e| OutputError::new(&path, e))?;
        write_file(&path, &bytes)?;
        files.push(path);
    }
    Ok(())
}

const STABLE_COLOR: [u8; 3] = [0, 158, 115];
const INACCURATE_COLOR: [u8; 3] = [240, 228, 66];
const FAILED_COLOR: [u8; 3] = [213, 94, 0];

fn class_color(c: Class) -> [u8; 3] {
    match c {
        Class::Stable => STABLE_COLOR,
        Class::Inaccurate => INACCURATE_COLOR,
        Class::Failed => FAILED_COLOR,
    }
}

/// "V3 contact, h = 1/20 | avggrad, linear".
fn map_row_name(r: &StabilityRow) -> String {
    let h = if r.problem.is_v3() {
        format!("1/{}", (1.0 / r.h).round())
    } else {
        format!("{} mm", r.h * 1e3)
    };
    format!("{}, h = {h} | {}", r.problem.id(), r.method)
}

/// The stability map as a grid: one row per (problem, method), one column per
/// time-step factor, each cell coloured and lettered by its class.
pub fn stability_grid(rows: &[&StabilityRow], label: &FigureLabel) -> image::RgbImage {
    let k = 2u32;
    let line = (LINE * k) as i64;
    let mut factors: Vec<f64> = rows.iter().map(|r| r.factor).collect();
    factors.sort_by(f64::total_cmp);
    factors.dedup();
    let mut names: Vec<String> = Vec::new();
    for r in rows {
        let n = map_row_name(r);
        if !names.contains(&n) {
            names.push(n);
        }
    }
    let title = format!(
        "Stability map: time-step factor (dt = factor * h / c) against method (uGIMP unless marked linear)\n{}",
        label.lines()
    );
    let legend = [
        (Class::Stable, "S stable".to_string()),
        (
            Class::Inaccurate,
            format!(
                "I inaccurate: V1 |error in a| > {:.0}%, V3 first contact > {} cell off or > {:.0}% energy lost",
                100.0 * BOUND_V1_ACCEL,
                BOUND_V3_CELLS,
                100.0 * BOUND_V3_ENERGY_LOSS
            ),
        ),
        (
            Class::Failed,
            format!(
                "F failed: solver stopped (non-finite, inverted, left the grid), energy grew > {:.0}%, or interpenetration > 1 cell",
                100.0 * BOUND_ENERGY_GROWTH
            ),
        ),
    ];
    let margin = 16i64;
    let name_w = names.iter().map(|n| text_width(n, k)).max().unwrap_or(0) as i64;
    let (cw, ch) = (64i64, 28i64);
    let title_lines: Vec<&str> = title.lines().collect();
    let grid_x = margin + name_w + 12;
    let grid_y = margin + line * title_lines.len() as i64 + 8 + line;
    let legend_w = legend.iter().map(|l| text_width(&l.1, k) as i64 + 28).max().unwrap_or(0);
    let title_w = title_lines.iter().map(|l| text_width(l, k) as i64).max().unwrap_or(0);
    let width = (grid_x + cw * factors.len() as i64 + margin)
        .max(margin * 2 + legend_w)
        .max(margin * 2 + title_w);
    let height = grid_y + ch * names.len() as i64 + 12 + line * legend.len() as i64 + margin;
    let mut img = image::RgbImage::from_pixel(width as u32, height as u32, image::Rgb([255, 255, 255]));
    let text = [30u8, 30, 30];
    for (i, l) in title_lines.iter().enumerate() {
        draw_text(&mut img, margin, margin + line * i as i64, l, k, text);
    }
    let fill = |img: &mut image::RgbImage, x: i64, y: i64, w: i64, h: i64, c: [u8; 3]| {
        for yy in y.max(0)..(y + h).min(img.height() as i64) {
            for xx in x.max(0)..(x + w).min(img.width() as i64) {
                img.put_pixel(xx as u32, yy as u32, image::Rgb(c));
            }
        }
    };
    for (j, f) in factors.iter().enumerate() {
        let s = format!("{f}");
        let x = grid_x + cw * j as i64 + (cw - text_width(&s, k) as i64) / 2;
        draw_text(&mut img, x, grid_y - line, &s, k, text);
    }
    for (i, n) in names.iter().enumerate() {
        let y = grid_y + ch * i as i64;
        draw_text(&mut img, margin, y + (ch - 7 * k as i64) / 2, n, k, text);
        for (j, f) in factors.iter().enumerate() {
            let x = grid_x + cw * j as i64;
            let Some(r) = rows.iter().find(|r| map_row_name(r) == *n && r.factor == *f) else {
                fill(&mut img, x + 1, y + 1, cw - 2, ch - 2, [235, 235, 235]);
                continue;
            };
            fill(&mut img, x + 1, y + 1, cw - 2, ch - 2, class_color(r.class));
            let s = &r.class.name()[..1].to_uppercase();
            let ink = if r.class == Class::Inaccurate { text } else { [255, 255, 255] };
            draw_text(&mut img, x + (cw - text_width(s, k) as i64) / 2, y + (ch - 7 * k as i64) / 2, s, k, ink);
        }
    }
    let ly = grid_y + ch * names.len() as i64 + 12;
    for (i, (c, s)) in legend.iter().enumerate() {
        let y = ly + line * i as i64;
        fill(&mut img, margin, y, 18, 7 * k as i64, class_color(*c));
        draw_text(&mut img, margin + 26, y, s, k, text);
    }
    img
}

/// The CSV files and charts in `dir`, listed in `report.files`.
pub fn write_files(report: &mut StudyReport, dir: &Path) -> Result<(), OutputError> {
    let mut files = Vec::new();
    for (name, text) in [
        ("study_runs.csv", runs_csv(&report.runs)),
        ("study_orders.csv", orders_csv(&report.orders)),
        ("study_stability.csv", stability_csv(&report.stability)),
    ] {
        let path = dir.join(name);
        write_file(&path, text.as_bytes())?;
        files.push(path);
    }
    write_charts(report, dir, &mut files)?;
    report.files = files;
    Ok(())
}

fn sci(v: f64) -> String {
    if v.is_finite() {
        format!("{v:+.2e}")
    } else {
        "—".into()
    }
}

impl std::fmt::Display for StudyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "# mmpm study\n")?;
        writeln!(f, "{}\n", self.label.lines().replace('\n', "  \n"))?;
        for n in &self.notes {
            writeln!(f, "- {n}")?;
        }
        writeln!(f, "\n## Convergence: relative error (wall seconds) per cell size\n")?;
        let mut groups: Vec<(Problem, &'static str)> = Vec::new();
        for r in &self.runs {
            if r.measure.name != "none" && !groups.contains(&(r.problem, r.measure.name)) {
                groups.push((r.problem, r.measure.name));
            }
        }
        for (p, m) in groups {
            let rs: Vec<&ConvergenceRow> = self.runs.iter().filter(|r| r.problem == p && r.measure.name == m).collect();
            let mut hs: Vec<f64> = rs.iter().map(|r| r.h).collect();
            hs.sort_by(|a, b| b.total_cmp(a));
            hs.dedup();
            writeln!(f, "### {} — {m} ({})\n", p.id(), p.describe())?;
            write!(f, "| method | backend |")?;
            for h in &hs {
                write!(f, " h = {:.3e} m ({:.1} cells) |", h, p.cells_across(*h))?;
            }
            writeln!(f, " order p |")?;
            writeln!(f, "|---|---|{}---|", "---|".repeat(hs.len()))?;
            let mut keys: Vec<(String, &'static str)> = Vec::new();
            for r in &rs {
                if !keys.contains(&(r.method.clone(), r.backend)) {
                    keys.push((r.method.clone(), r.backend));
                }
            }
            for (method, backend) in keys {
                write!(f, "| {method} | {backend} |")?;
                for h in &hs {
                    match rs.iter().find(|r| r.method == method && r.backend == backend && r.h == *h) {
                        Some(r) if m == "restitution" => write!(f, " {:.3} ({:.2} s) |", r.measure.value, r.wall_seconds)?,
                        Some(r) if m == "first_contact" => write!(f, " {} = {:+.2} cells ({:.2} s) |", sci(r.measure.error), r.measure.cells, r.wall_seconds)?,
                        Some(r) if r.status != "ok" => write!(f, " {} ({:.2} s, {}) |", sci(r.measure.error), r.wall_seconds, r.status)?,
                        Some(r) => write!(f, " {} ({:.2} s) |", sci(r.measure.error), r.wall_seconds)?,
                        None => write!(f, " |")?,
                    }
                }
                let o = self
                    .orders
                    .iter()
                    .find(|o| o.problem == p && o.measure == m && o.method == method && o.backend == backend);
                writeln!(f, " {} |", o.map_or("—".to_string(), |o| format!("{:.2}", o.order)))?;
            }
            writeln!(f)?;
        }
        writeln!(f, "## Stability map (S stable, I inaccurate, F failed)\n")?;
        let mut factors: Vec<f64> = self.stability.iter().map(|r| r.factor).collect();
        factors.sort_by(f64::total_cmp);
        factors.dedup();
        write!(f, "| problem | method | h (m) |")?;
        for x in &factors {
            write!(f, " {x} |")?;
        }
        writeln!(f)?;
        writeln!(f, "|---|---|---|{}", "---|".repeat(factors.len()))?;
        let mut keys: Vec<(Problem, String, f64)> = Vec::new();
        for r in &self.stability {
            if !keys.iter().any(|k| k.0 == r.problem && k.1 == r.method && k.2 == r.h) {
                keys.push((r.problem, r.method.clone(), r.h));
            }
        }
        for (p, method, h) in &keys {
            write!(f, "| {} | {method} | {h} |", p.id())?;
            for x in &factors {
                match self
                    .stability
                    .iter()
                    .find(|r| r.problem == *p && r.method == *method && r.h == *h && r.factor == *x)
                {
                    Some(r) => write!(f, " {} |", &r.class.name()[..1].to_uppercase())?,
                    None => write!(f, " |")?,
                }
            }
            writeln!(f)?;
        }
        writeln!(f, "\nWhy each run that is not stable was classified so:\n")?;
        for r in self.stability.iter().filter(|r| r.class != Class::Stable) {
            writeln!(
                f,
                "- {} | {} | factor {}: {} — {}",
                r.problem.id(),
                r.method,
                r.factor,
                r.class.name(),
                r.reason
            )?;
        }
        writeln!(f, "\nFiles:")?;
        for p in &self.files {
            writeln!(f, "- {}", p.display())?;
        }
        writeln!(f, "\nStudy wall time: {:.1} s", self.wall_seconds)
    }
}
