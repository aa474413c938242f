//! The run driver: steps a solver to the end time, reads back only at output
//! times, and writes history.csv, summary.json and snapshots.
//!
//! With an output folder, a run first makes the folder ready (creates it,
//! removes an earlier run's outputs: [`crate::output::run_dir`]) and writes
//! summary.json with `"status": "running"` and the header of history.csv, so an
//! unwritable folder is found before the first step; history.csv then grows by
//! each output time's rows, and summary.json is rewritten at the end with
//! `ok`, `failed` or `interrupted` (a stop flag set between steps).

use crate::error::SolverError;
use crate::model::Model;
use crate::output::history::{self, ContactColumns, HistoryRow};
use crate::output::run_dir::{self, HistoryFile};
use crate::output::snapshot::{self, SnapshotStyle};
use crate::output::vtk;
use crate::output::write_atomic;
use crate::physics::ContactTally;
use crate::solver::Solver;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Progress reporting that the CLI passes in; the library never prints.
pub trait Progress {
    fn start(&self, _total_steps: u64) {}
    fn advance(&self, _steps_done: u64) {}
    fn finish(&self) {}
}

pub struct NoProgress;
impl Progress for NoProgress {}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{path}: cannot write output: {message}\n  fix: check that the folder exists and is writable, or pass another --out")]
    Output { path: String, message: String },
    /// The output folder cannot be created or written (found before the first step).
    #[error("{dir}: the output folder cannot be written ({message})\n  fix: pass an --out folder that can be created and written (no step was run)")]
    OutDir { dir: String, message: String },
}

/// What a caller adds to a run beyond [`RunOptions`].
#[derive(Debug, Clone, Copy, Default)]
pub struct RunControl<'a> {
    /// Checked at every step boundary: once set, the run stops there, keeps
    /// its outputs so far and says `interrupted` (the CLI's SIGINT/SIGTERM
    /// handler sets it).
    pub stop: Option<&'a AtomicBool>,
    /// How the backend was chosen ([`crate::backend::Opened::note`]), for
    /// summary.json's `backend_choice`.
    pub backend_note: Option<&'a str>,
}

pub struct RunOptions<'a> {
    /// Where outputs go; `None` keeps everything in memory.
    pub out_dir: Option<&'a Path>,
    pub snapshots: bool,
    /// Write ParaView files even if the scene's [output] does not ask for them.
    pub vtk: bool,
    /// Stop after this many steps (benchmarks, tests); `None` runs to end_time.
    pub max_steps: Option<u64>,
}

#[derive(Debug)]
pub struct RunOutcome {
    pub history: Vec<HistoryRow>,
    /// Per velocity field, with `[output] body_history` (else empty).
    pub body_history: Vec<history::BodyRow>,
    pub steps: u64,
    pub wall_seconds: f64,
    pub snapshots: Vec<PathBuf>,
    /// The `.pvd` collections written (particles, and contact nodes in multimaterial scenes).
    pub vtk: Vec<PathBuf>,
    pub contact: ContactTally,
    /// The solver's failure, if the run stopped early (outputs up to it are kept).
    pub failure: Option<SolverError>,
    /// Stopped early by [`RunControl::stop`] (outputs up to it are kept).
    pub interrupted: bool,
    /// Files of an earlier run removed from the output folder at the start.
    pub cleared: usize,
    /// What the run did that the method does not cover, each once, with the
    /// output step it was first seen by (also in summary.json).
    pub warnings: Vec<String>,
}

impl RunOutcome {
    pub fn particle_steps_per_second(&self, model: &Model) -> f64 {
        model.particles.len() as f64 * self.steps as f64 / self.wall_seconds.max(1e-12)
    }
    /// Rows of one material, in time order.
    pub fn material_rows(&self, material: usize) -> Vec<&HistoryRow> {
        self.history.iter().filter(|r| r.material == material).collect()
    }
    /// summary.json's `status`: `failed`, `interrupted` or `ok`.
    pub fn status(&self) -> &'static str {
        if self.failure.is_some() {
            "failed"
        } else if self.interrupted {
            "interrupted"
        } else {
            "ok"
        }
    }
}

pub fn run(model: &Model, solver: &mut dyn Solver, opts: &RunOptions, progress: &dyn Progress) -> Result<RunOutcome, RunError> {
    drive(model, solver, opts, &RunControl::default(), progress, &mut |_| {})
}

/// `run` with a stop flag and a note for summary.json ([`RunControl`]).
pub fn run_with(model: &Model, solver: &mut dyn Solver, opts: &RunOptions, control: &RunControl, progress: &dyn Progress) -> Result<RunOutcome, RunError> {
    drive(model, solver, opts, control, progress, &mut |_| {})
}

/// `run`, also handing the particles read back at each output time to `watch`
/// (the accuracy study measures overlaps on them).
pub fn run_watched(
    model: &Model,
    solver: &mut dyn Solver,
    opts: &RunOptions,
    progress: &dyn Progress,
    watch: &mut dyn FnMut(&[crate::model::Particle]),
) -> Result<RunOutcome, RunError> {
    drive(model, solver, opts, &RunControl::default(), progress, watch)
}

fn drive(
    model: &Model,
    solver: &mut dyn Solver,
    opts: &RunOptions,
    control: &RunControl,
    progress: &dyn Progress,
    watch: &mut dyn FnMut(&[crate::model::Particle]),
) -> Result<RunOutcome, RunError> {
    let n_steps = opts.max_steps.unwrap_or(model.n_steps).min(model.n_steps);
    let style = SnapshotStyle::from_output(&model.scene.output);
    let snapshots = opts.snapshots && model.scene.output.snapshots && opts.out_dir.is_some();
    let mut out = RunOutcome {
        history: Vec::new(),
        body_history: Vec::new(),
        steps: 0,
        wall_seconds: 0.0,
        snapshots: Vec::new(),
        vtk: Vec::new(),
        contact: ContactTally::default(),
        failure: None,
        interrupted: false,
        cleared: 0,
        warnings: Vec::new(),
    };
    // The folder is made ready, and shown writable, before anything else.
    let mut hist = match opts.out_dir {
        Some(dir) => {
            let unusable = |what: &str, e: std::io::Error| RunError::OutDir {
                dir: dir.display().to_string(),
                message: format!("{what}: {e}"),
            };
            std::fs::create_dir_all(dir).map_err(|e| unusable("cannot create it", e))?;
            out.cleared = run_dir::clear_run_outputs(dir).map_err(|e| unusable("cannot remove an earlier run's outputs", e))?;
            let hist = HistoryFile::create(dir).map_err(|e| unusable(run_dir::HISTORY, e))?;
            let bodies = if model.scene.output.body_history {
                Some(HistoryFile::create_named(dir, run_dir::BODY_HISTORY, history::BODY_HEADER).map_err(|e| unusable(run_dir::BODY_HISTORY, e))?)
            } else {
                None
            };
            write_summary(dir, model, solver, &out, "running", None, control.backend_note).map_err(|e| unusable(run_dir::SUMMARY, e))?;
            Some((hist, bodies))
        }
        None => None,
    };
    let mut series = match opts.out_dir.filter(|_| opts.vtk || model.scene.output.vtk) {
        Some(dir) => {
            let sub = dir.join(vtk::VTK_DIR);
            std::fs::create_dir_all(&sub).map_err(|e| RunError::Output {
                path: sub.display().to_string(),
                message: e.to_string(),
            })?;
            let nodes = model.config.contact.is_some().then(|| vtk::Collection::new(dir.join(vtk::NODES_PVD), model));
            Some((vtk::Collection::new(dir.join(vtk::PARTICLES_PVD), model), nodes))
        }
        None => None,
    };
    let mut last_output_step = 0u64;
    // Snapshots (PNG, VTK) at the outputs nearest each multiple of output.interval.
    let snap_k = |step: u64| {
        model
            .scene
            .output
            .interval
            .map_or(step as f64, |iv| ((step as f64 + 0.5) * model.dt / iv).floor())
    };
    let mut last_snap_k = -1.0f64;
    progress.start(n_steps);
    let start = Instant::now();
    let mut frame = 0usize;
    let mut steps = || -> Result<(), RunError> {
        loop {
            let step = solver.steps_done();
            let is_output = model.is_output_step(step, n_steps);
            if is_output {
                let time = step as f64 * model.dt;
                let read = solver
                    .particles()
                    .and_then(|p| solver.plastic().and_then(|s| solver.take_tally().map(|t| (p, s, t))));
                let (particles, plastic, tally) = match read {
                    Ok(v) => v,
                    Err(e) => {
                        out.failure = Some(e);
                        break;
                    }
                };
                // Tallies are sums over the steps since the last output: report per-step means.
                let span = (step - last_output_step).max(1) as f64;
                let reaction: Vec<[f64; 2]> = tally.reaction.iter().map(|f| [f[0] / span, f[1] / span]).collect();
                if tally.interface_thin_nodes > 0 && out.contact.interface_thin_nodes == 0 {
                    out.warnings.push(interface_thin_warning(step, time, &tally, span));
                }
                if tally.slot_overflow_nodes > 0 && out.contact.slot_overflow_nodes == 0 {
                    out.warnings.push(slot_overflow_warning(model, step, time, &tally, span));
                }
                out.contact.add(&tally);
                let columns = ContactColumns {
                    contact_nodes: tally.contact_nodes as f64 / span,
                    no_normal_nodes: tally.no_normal_nodes as f64 / span,
                    low_mass_nodes: tally.low_mass_nodes as f64 / span,
                    friction_work: out.contact.friction_work,
                    penetration: tally.max_penetration as f64,
                    interface_energy: tally.interface_energy / span,
                    interface_fallback_nodes: tally.interface_fallback_nodes as f64 / span,
                    slot_overflow_nodes: tally.slot_overflow_nodes as f64 / span,
                };
                let rows = history::measure(model, &particles, &plastic, step, time, &reaction, columns);
                let body_rows = if model.scene.output.body_history {
                    history::measure_bodies(model, &particles, step, time)
                } else {
                    Vec::new()
                };
                if let Some((h, bodies)) = hist.as_mut() {
                    h.append(model, &rows).map_err(|e| RunError::Output {
                        path: h.path().display().to_string(),
                        message: e.to_string(),
                    })?;
                    if let Some(b) = bodies.as_mut() {
                        b.append_text(&history::body_rows_csv(model, &body_rows)).map_err(|e| RunError::Output {
                            path: b.path().display().to_string(),
                            message: e.to_string(),
                        })?;
                    }
                }
                out.body_history.extend(body_rows);
                out.history.extend(rows);
                watch(&particles);
                last_output_step = step;
                let snap = step == n_steps || snap_k(step) > last_snap_k;
                if snap {
                    last_snap_k = snap_k(step);
                }
                if snap && snapshots {
                    let dir = opts.out_dir.expect("checked above");
                    let path = dir.join(format!("snap_{frame:05}.png"));
                    let img = snapshot::render(model, &particles, &plastic, time, &style);
                    snapshot::write_png(&path, &img).map_err(|e| RunError::Output {
                        path: path.display().to_string(),
                        message: e.to_string(),
                    })?;
                    out.snapshots.push(path);
                }
                if let Some((parts, nodes_pvd)) = series.as_mut().filter(|_| snap) {
                    write_vtk(
                        model,
                        solver,
                        opts.out_dir.expect("checked above"),
                        frame,
                        time,
                        &particles,
                        &plastic,
                        parts,
                        nodes_pvd.as_mut(),
                    )?;
                }
                if snap {
                    frame += 1;
                }
            }
            if step >= n_steps {
                break;
            }
            if control.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                out.interrupted = true;
                break;
            }
            if let Err(e) = solver.step() {
                out.failure = Some(e);
                break;
            }
            progress.advance(solver.steps_done());
        }
        Ok(())
    };
    let result = steps();
    if let Some((parts, nodes_pvd)) = series {
        out.vtk.push(parts.path().to_path_buf());
        out.vtk.extend(nodes_pvd.map(|c| c.path().to_path_buf()));
    }
    out.steps = solver.steps_done();
    out.wall_seconds = start.elapsed().as_secs_f64();
    progress.finish();
    drop(hist);
    if let Some(dir) = opts.out_dir {
        match &result {
            // The summary says why the run stopped; the output error is the one reported.
            Err(e) => {
                let _ = write_summary(dir, model, solver, &out, "failed", Some(e.to_string()), control.backend_note);
            }
            Ok(()) => {
                let failure = out.failure.as_ref().map(|e| e.to_string());
                write_summary(dir, model, solver, &out, out.status(), failure, control.backend_note).map_err(|e| RunError::Output {
                    path: dir.join(run_dir::SUMMARY).display().to_string(),
                    message: e.to_string(),
                })?;
            }
        }
    }
    result.map(|()| out)
}

/// One output time's `.vtp` files, added to their collections. The node state is
/// that of the last step (a GPU readback, only in multimaterial scenes).
#[allow(clippy::too_many_arguments)]
fn write_vtk(
    model: &Model,
    solver: &mut dyn Solver,
    dir: &Path,
    frame: usize,
    time: f64,
    particles: &[crate::model::Particle],
    plastic: &[crate::model::PlasticState],
    parts: &mut vtk::Collection,
    nodes_pvd: Option<&mut vtk::Collection>,
) -> Result<(), RunError> {
    let io = |path: &Path, e: &dyn std::fmt::Display| RunError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    // The nodes and their diagnostics, once for both files.
    let (nodes, tags) = if nodes_pvd.is_some() {
        (Some(solver.nodes().map_err(|e| io(dir, &e))?), solver.node_tags().map_err(|e| io(dir, &e))?)
    } else {
        (None, Vec::new())
    };
    let contacts = nodes.as_deref().map(|n| vtk::contact_nodes(model, time, n, &tags, particles));
    let name = format!("{}/particles_{frame:05}.vtp", vtk::VTK_DIR);
    let path = dir.join(&name);
    write_atomic(&path, &vtk::particles_vtp(model, particles, plastic, contacts.as_deref(), time)).map_err(|e| io(&path, &e))?;
    parts.push(time, &name).map_err(|e| io(parts.path(), &e))?;
    if let (Some(c), Some(nodes), Some(contacts)) = (nodes_pvd, nodes, contacts) {
        let name = format!("{}/contact_nodes_{frame:05}.vtp", vtk::VTK_DIR);
        let path = dir.join(&name);
        write_atomic(&path, &vtk::contact_nodes_vtp(model, &nodes, &contacts, time)).map_err(|e| io(&path, &e))?;
        c.push(time, &name).map_err(|e| io(c.path(), &e))?;
    }
    Ok(())
}

/// Write history.csv and summary.json for a run kept in memory (`out_dir: None`;
/// a run with an output folder writes both itself).
pub fn write_outputs(dir: &Path, model: &Model, solver: &dyn Solver, outcome: &RunOutcome) -> Result<(), RunError> {
    let io = |path: &Path, e: std::io::Error| RunError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let hist = dir.join(run_dir::HISTORY);
    write_atomic(&hist, history::to_csv(model, &outcome.history).as_bytes()).map_err(|e| io(&hist, e))?;
    if model.scene.output.body_history {
        let path = dir.join(run_dir::BODY_HISTORY);
        let text = format!("{}\n{}", history::BODY_HEADER, history::body_rows_csv(model, &outcome.body_history));
        write_atomic(&path, text.as_bytes()).map_err(|e| io(&path, e))?;
    }
    let failure = outcome.failure.as_ref().map(|e| e.to_string());
    write_summary(dir, model, solver, outcome, outcome.status(), failure, None).map_err(|e| io(&dir.join(run_dir::SUMMARY), e))
}

/// The warning for interface nodes whose pair sees under half its bonded area.
fn interface_thin_warning(step: u64, time: f64, tally: &ContactTally, span: f64) -> String {
    format!(
        "by step {step} (t = {time:.4e} s): {:.1} interface nodes per step (of the last {span} steps) belong to a pair whose nodes see under \
         1/{} of its area at bonding (largest traction scale {:.2}, at most {}): the interface has most likely opened or slid by more than \
         about half a cell, where the two bodies stop sharing nodes, and its traction is no longer reliable; refine the grid or stiffen the \
         interface (docs/physics.md §4)",
        tally.interface_thin_nodes as f64 / span,
        crate::physics::contact::INTERFACE_THIN_SCALE,
        tally.interface_max_scale,
        crate::physics::contact::INTERFACE_AREA_CAP,
    )
}

/// The warning for nodes that held more fields than their slots.
fn slot_overflow_warning(model: &Model, step: u64, time: f64, tally: &ContactTally, span: f64) -> String {
    format!(
        "by step {step} (t = {time:.4e} s): {:.1} nodes per step (of the last {span} steps) held more than the {} fields they have slots for; \
         the fields past the last slot (the highest-numbered) were left out at those nodes, so their bodies lose mass and contact there; \
         raise slots in [multimaterial]",
        tally.slot_overflow_nodes as f64 / span,
        model.params.n_slots,
    )
}

/// summary.json, whole or not at all.
fn write_summary(
    dir: &Path,
    model: &Model,
    solver: &dyn Solver,
    outcome: &RunOutcome,
    status: &str,
    failure: Option<String>,
    backend_note: Option<&str>,
) -> std::io::Result<()> {
    let summary = serde_json::json!({
        "scene": model.scene.file,
        "backend": solver.backend(),
        "adapter": solver.adapter(),
        "backend_choice": backend_note,
        "status": status,
        "failure": failure,
        "particles": model.particles.len(),
        "nodes": model.n_nodes(),
        "fields": model.fields.len(),
        "field_slots_per_node": if model.config.sparse { Some(model.params.n_slots) } else { None },
        "slot_overflow_node_steps": outcome.contact.slot_overflow_nodes,
        "method": model.config.method.name(),
        "shape": model.config.shape.name(),
        "steps": outcome.steps,
        "dt": model.dt,
        "end_time": outcome.steps as f64 * model.dt,
        "wall_seconds": outcome.wall_seconds,
        "particle_steps_per_second": outcome.particle_steps_per_second(model),
        "contact_node_steps": outcome.contact.contact_nodes,
        "no_normal_node_steps": outcome.contact.no_normal_nodes,
        "low_mass_node_steps": outcome.contact.low_mass_nodes,
        "friction_work": outcome.contact.friction_work,
        "interface_fallback_node_steps": outcome.contact.interface_fallback_nodes,
        "interface_thin_node_steps": outcome.contact.interface_thin_nodes,
        "interface_max_area_scale": if model.has_interfaces() { Some(outcome.contact.interface_max_scale) } else { None },
        "warnings": outcome.warnings,
        "max_penetration": if model.config.contact.is_some_and(|c| c.dcheck) { Some(outcome.contact.max_penetration) } else { None },
        "snapshots": outcome.snapshots.len(),
        "vtk": outcome.vtk.iter().map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned())).collect::<Vec<_>>(),
    });
    let text = serde_json::to_string_pretty(&summary).expect("a JSON value always serialises");
    write_atomic(&dir.join(run_dir::SUMMARY), text.as_bytes())
}
