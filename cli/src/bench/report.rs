//! What `mmpm bench` prints and writes: Markdown tables, the sweep CSV, and
//! throughput charts.

use super::sweeps::SweepPoint;
use super::timing::{BenchResult, STAGE_NAMES};
use crate::common::csv_text;
use mmpm::output::chart::{LineChart, Series};
use std::fmt::{self, Write as _};

/// Results as Markdown tables: the measurements, then seconds per step of
/// each stage.
pub fn format_table(results: &[BenchResult]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| case | backend | adapter | method | particles | grid nodes | active nodes | fields | steps | wall s | rounds × worst s | particle-steps/s | B/particle | B/node/field | GPU B/node/field |"
    );
    let _ = writeln!(t, "|---|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|");
    for r in results {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {} × {:.3} | {} | {} | {} | {:.1} |",
            r.case,
            r.backend,
            r.adapter.as_deref().unwrap_or("—"),
            r.method,
            r.particles,
            r.grid_nodes,
            r.active_nodes,
            r.fields,
            r.steps,
            r.wall_seconds,
            r.rounds.len(),
            r.rounds.iter().cloned().fold(0.0, f64::max),
            fmt_rate(r.particle_steps_per_second),
            r.bytes_per_particle,
            r.bytes_per_node_field,
            r.gpu_bytes_per_node_field(),
        );
    }
    let _ = writeln!(t);
    let _ = writeln!(t, "Per stage, ms per step (share of the stage total):");
    let _ = writeln!(t);
    // The stages some result ran, in step order.
    let names: Vec<&str> = STAGE_NAMES
        .into_iter()
        .filter(|s| results.iter().any(|r| r.stages.iter().any(|e| e.0 == *s)))
        .collect();
    let _ = write!(t, "| case | backend | particles | grid nodes | timer |");
    for s in &names {
        let _ = write!(t, " {s} |");
    }
    let _ = writeln!(t, " sum ms | wall ms/step |");
    let _ = write!(t, "|---|---|--:|--:|---|");
    for _ in 0..names.len() + 2 {
        let _ = write!(t, "--:|");
    }
    let _ = writeln!(t);
    for r in results {
        let total: f64 = r.stages.iter().map(|s| s.1).sum();
        let _ = write!(
            t,
            "| {} | {} | {} | {} | {} |",
            r.case,
            r.label,
            r.particles,
            r.grid_nodes,
            r.stage_source.name()
        );
        for &s in &names {
            match r.stages.iter().find(|e| e.0 == s) {
                Some(e) => {
                    let _ = write!(t, " {:.3} ({:.0}%) |", e.1 * 1e3, 100.0 * e.1 / total.max(1e-30));
                }
                None => {
                    let _ = write!(t, " — |");
                }
            }
        }
        let _ = writeln!(t, " {:.3} | {:.3} |", total * 1e3, r.wall_seconds / r.steps.max(1) as f64 * 1e3);
    }
    t
}

/// "8.12 M" style rates.
pub fn fmt_rate(v: f64) -> String {
    if v >= 1e9 {
        format!("{:.2} G", v / 1e9)
    } else if v >= 1e6 {
        format!("{:.2} M", v / 1e6)
    } else if v >= 1e3 {
        format!("{:.1} k", v / 1e3)
    } else {
        format!("{v:.1}")
    }
}

/// The sweep points as CSV: one row per point, stage seconds per step in
/// [`STAGE_NAMES`] columns (empty where the step has no such stage or no timer).
pub fn scaling_csv(points: &[SweepPoint]) -> String {
    let mut t = String::from(
        "sweep,case,backend,adapter,method,particles,grid_scale,grid_nodes,active_nodes,fields,steps,wall_seconds,rounds,worst_wall_seconds,particle_steps_per_second,bytes_per_particle,bytes_per_node_field,stage_timer",
    );
    for s in STAGE_NAMES {
        let _ = write!(t, ",{s}_s");
    }
    t.push('\n');
    for p in points {
        let r = &p.result;
        let _ = write!(
            t,
            "{},{},{},{},{},{},{},{},{},{},{},{:.6e},{},{:.6e},{:.6e},{},{},{}",
            p.sweep,
            csv_text(&r.case),
            csv_text(&r.label),
            csv_text(r.adapter.as_deref().unwrap_or("")),
            r.method,
            r.particles,
            p.grid_scale,
            r.grid_nodes,
            r.active_nodes,
            r.fields,
            r.steps,
            r.wall_seconds,
            r.rounds.len(),
            r.rounds.iter().cloned().fold(0.0, f64::max),
            r.particle_steps_per_second,
            r.bytes_per_particle,
            r.bytes_per_node_field,
            r.stage_source.name(),
        );
        for s in STAGE_NAMES {
            match r.stages.iter().find(|e| e.0 == s) {
                Some(e) => {
                    let _ = write!(t, ",{:.6e}", e.1);
                }
                None => t.push(','),
            }
        }
        t.push('\n');
    }
    t
}

/// Series "label case" of one sweep, x chosen by `x`.
fn sweep_series(points: &[SweepPoint], sweep: &str, x: impl Fn(&BenchResult) -> f64) -> Vec<Series> {
    let mut series: Vec<Series> = Vec::new();
    for p in points.iter().filter(|p| p.sweep == sweep) {
        let name = format!("{} {}", p.result.label, p.result.case);
        let pt = (x(&p.result), p.result.particle_steps_per_second);
        match series.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push(pt),
            None => series.push(Series::new(name, vec![pt])),
        }
    }
    series
}

/// At least one decade of throughput on the log axis, so that noise of a few
/// percent does not fill the chart's height and read as a trend.
fn decade_range(series: &[Series]) -> Option<(f64, f64)> {
    let ys = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(|y| *y > 0.0 && y.is_finite());
    let (lo, hi) = ys.fold((f64::INFINITY, 0.0f64), |(lo, hi), y| (lo.min(y), hi.max(y)));
    if !(lo > 0.0 && hi.is_finite()) || hi / lo >= 10.0 {
        return None;
    }
    let mid = (lo * hi).sqrt();
    Some((mid / 10f64.sqrt(), mid * 10f64.sqrt()))
}

/// Throughput against particles, one line per backend and case.
pub fn scaling_chart(points: &[SweepPoint], title: &str) -> LineChart {
    let series = sweep_series(points, "particles", |r| r.particles as f64);
    LineChart {
        title: title.to_string(),
        x_label: "particles".into(),
        y_label: "particle-steps per second".into(),
        x_log: true,
        y_log: true,
        y_range: decade_range(&series),
        series,
        ..Default::default()
    }
}

/// Throughput against grid nodes at a fixed particle count.
pub fn grid_chart(points: &[SweepPoint], title: &str) -> LineChart {
    let series = sweep_series(points, "grid", |r| r.grid_nodes as f64);
    LineChart {
        title: title.to_string(),
        x_label: "grid nodes (particles fixed)".into(),
        y_label: "particle-steps per second".into(),
        x_log: true,
        y_log: true,
        y_range: decade_range(&series),
        series,
        ..Default::default()
    }
}

/// What `mmpm bench` found: the table (Display prints it as Markdown).
#[derive(Debug, Clone)]
pub struct BenchReport {
    pub results: Vec<BenchResult>,
    pub sweep: Vec<SweepPoint>,
    /// Backends left out and files written.
    pub notes: Vec<String>,
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.results.is_empty() {
            write!(f, "{}", format_table(&self.results))?;
        }
        if !self.sweep.is_empty() {
            let rs: Vec<BenchResult> = self.sweep.iter().map(|p| p.result.clone()).collect();
            writeln!(f)?;
            writeln!(f, "Scaling sweeps:")?;
            writeln!(f)?;
            write!(f, "{}", format_table(&rs))?;
        }
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        Ok(())
    }
}
