//! The `mmpm` command line: parse arguments, call the library, report errors.

mod cli;

use anyhow::{bail, Context, Result};
use cli::{BenchArgs, Command, GpuArgs, StudyArgs};
use mmpm::gpu::{AtomicsMode, BackendChoice, GpuOptions};
use mmpm::sim::{self, Progress, RunControl, RunOptions};
use mmpm::{Model, Scene};
use mmpm_cli::{bench, study};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The exit status of a run stopped by SIGINT (128 + 2); SIGTERM gives 143.
const EXIT_INTERRUPTED: i32 = 130;

fn main() {
    quiet_adapter_probes();
    if let Err(e) = real_main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Mesa's EGL prints "error: XDG_RUNTIME_DIR is invalid or not set" on every
/// GL adapter probe when the variable is unset (containers, cron, ssh without
/// a session). Point it at a private folder of this user's before any thread
/// or wgpu instance exists; a value already set is left as it is.
fn quiet_adapter_probes() {
    #[cfg(unix)]
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        use std::os::unix::fs::DirBuilderExt;
        // SAFETY: getuid has no preconditions and cannot fail.
        let uid = unsafe { libc::getuid() };
        let dir = std::env::temp_dir().join(format!("mmpm-runtime-{uid}"));
        let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
        // Single-threaded here: nothing reads the environment concurrently.
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

fn real_main() -> Result<()> {
    match cli::parse() {
        Command::Run {
            scene,
            gpu,
            out,
            no_snapshots,
            vtk,
            gif,
        } => run(&scene, &gpu, out, no_snapshots, vtk, gif),
        Command::Convert { input, output, force } => convert(&input, &output, force),
        Command::Animate { dir, output, fps, once } => {
            let out = output.unwrap_or_else(|| dir.join("animation.gif"));
            animate(&dir, &out, fps, !once)
        }
        Command::Check { scene } => check(&scene),
        Command::Adapters => adapters(),
        Command::Bench(args) => {
            let report = bench::run(&bench_config(args)?, &mut |line: &str| eprintln!("mmpm bench: {line}"))?;
            print!("{report}");
            Ok(())
        }
        Command::Study(args) => {
            let report = study::run_study(&study_options(args), &mut |line: &str| eprintln!("mmpm study: {line}"))?;
            print!("{report}");
            Ok(())
        }
    }
}

/// The command line as typed ("mmpm bench --scaling ..."), for figure labels.
fn command_line() -> String {
    std::iter::once("mmpm".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ")
}

fn bench_config(args: BenchArgs) -> Result<bench::BenchConfig> {
    let method = bench::parse_method(&args.method)?;
    let atomics: AtomicsMode = args.atomics.parse().map_err(anyhow::Error::msg)?;
    let gpu_api: BackendChoice = args.gpu_api.parse().map_err(anyhow::Error::msg)?;
    Ok(bench::BenchConfig {
        cases: args.case.cases(),
        scene: args.scene,
        particles: args.particles,
        steps: args.steps,
        warmup: args.warmup,
        repeat: args.repeat,
        method,
        backends: args.backend.into(),
        adapter: args.adapter,
        gpu_api,
        atomics,
        scaling: args.scaling,
        sizes: args.sizes,
        grid_scales: args.grid_scales,
        out: args.out,
        csv: args.csv,
        command: command_line(),
    })
}

fn study_options(args: StudyArgs) -> study::StudyOptions {
    study::StudyOptions {
        quick: args.quick,
        backends: args.backend.into(),
        gpu: GpuOptions {
            adapter: args.adapter,
            ..Default::default()
        },
        out_dir: args.out.unwrap_or_else(|| PathBuf::from("out").join("study")),
        command: command_line(),
    }
}

fn load(path: &Path) -> Result<Model> {
    build(&load_scene(path)?)
}

/// The validated scene, its notes said.
fn load_scene(path: &Path) -> Result<Scene> {
    let scene = Scene::load(path)?;
    for n in &scene.notices {
        eprintln!("mmpm: note: {n}");
    }
    Ok(scene)
}

fn build(scene: &Scene) -> Result<Model> {
    Ok(Model::build(scene).map_err(|e| scene.locate(e))?)
}

fn convert(input: &Path, output: &Path, force: bool) -> Result<()> {
    let file = input.display().to_string();
    // Refused before anything is read: the input itself, then any existing file without --force.
    if let (Ok(a), Ok(b)) = (input.canonicalize(), output.canonicalize()) {
        if a == b {
            bail!(
                "{}: is the input; convert would replace the NairnMPM file with TOML\n  fix: write the scene to another file, e.g. -o {}",
                output.display(),
                input.with_extension("toml").display()
            );
        }
    }
    if !force && (output.exists() || output.is_symlink()) {
        bail!("{}: already exists\n  fix: pass --force to replace it, or choose another -o", output.display());
    }
    let text = std::fs::read_to_string(input).with_context(|| format!("{file}: cannot read the input"))?;
    let (toml, scene) = Scene::convert_nairn_xml(&text, &file)?;
    // The converted scene must also discretise (bodies inside the grid, sizes).
    Model::build(&scene).map_err(|e| scene.locate(e))?;
    for n in &scene.notices {
        eprintln!("mmpm: note: {n}");
    }
    mmpm::output::write_atomic(output, toml.as_bytes()).with_context(|| format!("{}: cannot write the scene", output.display()))?;
    eprintln!("mmpm: wrote {} (run it with `mmpm run {}`)", output.display(), output.display());
    Ok(())
}

fn check(path: &Path) -> Result<()> {
    // The estimate comes from the shapes' areas, before any particle is built,
    // so it is printed even for a scene that is then refused over budget.
    let scene = load_scene(path)?;
    println!("scene      {}", scene.file);
    let budget = mmpm::model::memory_budget(&scene.file)?;
    println!(
        "estimate   {} (budget {}: {})",
        mmpm::model::memory_estimate(&scene),
        mmpm::model::bytes(budget.bytes),
        budget.source
    );
    let m = build(&scene)?;
    let s = &m.scene;
    println!("particles  {}", m.particles.len());
    println!(
        "grid       {} × {} cells of {} × {} m ({} nodes with the ghost layer)",
        s.grid.cells[0],
        s.grid.cells[1],
        s.grid.cell[0],
        s.grid.cell[1],
        m.n_nodes()
    );
    let fields: Vec<String> = m
        .fields
        .iter()
        .map(|f| if f.rigid { format!("{} (rigid)", f.name) } else { f.name.clone() })
        .collect();
    // Many bodies: the first and the last few, and the node layout.
    let named = if fields.len() > 12 {
        format!("{}, … {}", fields[..8].join(", "), fields[fields.len() - 2..].join(", "))
    } else {
        fields.join(", ")
    };
    let layout = if m.config.sparse {
        format!("; {} tagged slots a node", m.params.n_slots)
    } else {
        String::new()
    };
    println!("fields     {} ({named}){layout}", m.fields.len());
    println!(
        "method     {}, {} shape functions, flip {}",
        m.config.method.name(),
        m.config.shape.name(),
        s.run.flip
    );
    println!("wave speed {:.6e} m/s (fastest material)", s.max_wave_speed());
    println!(
        "dt         {:.6e} s ({:.3} of the stable limit {:.6e} s)",
        m.dt,
        m.dt / s.stable_dt(),
        s.stable_dt()
    );
    println!("steps      {} to t = {} s, output every {} s", m.n_steps, s.run.end_time, m.output_interval);
    println!(
        "memory     {:.2} MiB on the device ({} B per particle, {} B per node and {})",
        m.device_bytes() as f64 / (1 << 20) as f64,
        m.bytes_per_particle(),
        m.bytes_per_node_slot(),
        if m.config.sparse { "slot, its tag included" } else { "field" }
    );
    if let Some((seconds, rate, timed)) = estimate_wall_time(&m) {
        println!(
            "wall time  about {} on the CPU path here ({rate:.3e} particle-steps/s over {timed} steps); `mmpm run` shows its ETA as it goes",
            human_duration(seconds)
        );
    }
    Ok(())
}

/// The whole run's wall time on the CPU path, from a few steps timed here
/// (a quarter of a second, at least 2 steps): seconds, particle-steps/s and
/// the steps timed. `None` when there is nothing to run or a step fails.
fn estimate_wall_time(m: &Model) -> Option<(f64, f64, u64)> {
    if m.n_steps == 0 || m.particles.is_empty() {
        return None;
    }
    let mut solver = mmpm::backend::Device::CPU.solver(m).ok()?;
    let t0 = std::time::Instant::now();
    let mut timed = 0u64;
    while timed < m.n_steps && timed < 1000 && (timed < 2 || t0.elapsed().as_secs_f64() < 0.25) {
        solver.step().ok()?;
        timed += 1;
    }
    let per_step = t0.elapsed().as_secs_f64() / timed as f64;
    Some((per_step * m.n_steps as f64, m.particles.len() as f64 / per_step.max(1e-12), timed))
}

/// "0.4 s", "12 s", "3.5 min", "2.1 h", "4.0 days".
fn human_duration(s: f64) -> String {
    match s {
        s if s < 10.0 => format!("{s:.1} s"),
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.1} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.1} days", s / 86_400.0),
    }
}

fn adapters() -> Result<()> {
    print!("{}", mmpm::gpu::format_adapters());
    Ok(())
}

struct Bar(Option<indicatif::ProgressBar>);

impl Progress for Bar {
    fn start(&self, total: u64) {
        if let Some(b) = &self.0 {
            b.set_length(total);
        }
    }
    fn advance(&self, done: u64) {
        if let Some(b) = &self.0 {
            if done.is_multiple_of(16) {
                b.set_position(done);
            }
        }
    }
    fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

fn animate(dir: &Path, out: &Path, fps: f64, loop_forever: bool) -> Result<()> {
    use mmpm::output::animate::{self, AnimateOptions, AnimationFormat};
    let format = AnimationFormat::from_path(out).with_context(|| format!("{}: the animation must end in .gif, or .png/.apng for APNG", out.display()))?;
    let frames = animate::snapshot_frames(dir)?;
    let n = animate::animate(&frames, out, &AnimateOptions { fps, format, loop_forever })?;
    eprintln!("mmpm: wrote {} ({n} frames at {fps} fps)", out.display());
    Ok(())
}

/// SIGINT and SIGTERM: the first sets `stop` (the run ends at the next step
/// boundary and writes its outputs) and records which signal in `signal`; a
/// second exits at once with 128 + the signal number.
fn stop_on_signals() -> Result<(Arc<AtomicBool>, Arc<AtomicUsize>)> {
    let stop = Arc::new(AtomicBool::new(false));
    let signal = Arc::new(AtomicUsize::new(0));
    #[cfg(unix)]
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        use signal_hook::flag;
        // In order: exit if already set (a second signal), then set.
        flag::register_conditional_shutdown(sig, 128 + sig, stop.clone()).context("cannot install the SIGINT/SIGTERM handler")?;
        flag::register_usize(sig, signal.clone(), sig as usize).context("cannot install the SIGINT/SIGTERM handler")?;
        flag::register(sig, stop.clone()).context("cannot install the SIGINT/SIGTERM handler")?;
    }
    Ok((stop, signal))
}

fn run(path: &Path, gpu: &GpuArgs, out: Option<PathBuf>, no_snapshots: bool, vtk: bool, gif: bool) -> Result<()> {
    // Everything that can fail on input fails before the output folder exists.
    let model = load(path)?;
    let (mut solver, opened) = mmpm::open_solver(&model, &gpu.backend_options())?;
    if let Some(note) = &opened.note {
        eprintln!("mmpm: {note}");
    }
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(path.file_stem().unwrap_or_default()));
    eprintln!(
        "mmpm: {} on {} — {} particles, {} fields, {} steps of {:.3e} s",
        model.scene.file,
        solver.backend(),
        model.particles.len(),
        model.fields.len(),
        model.n_steps,
        model.dt
    );
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(model.n_steps);
        b.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {per_sec}  eta {eta}").expect("static template"));
        Bar(Some(b))
    } else {
        Bar(None)
    };
    let opts = RunOptions {
        out_dir: Some(&out),
        snapshots: !no_snapshots,
        vtk,
        max_steps: None,
    };
    let (stop, signal) = stop_on_signals()?;
    let control = RunControl {
        stop: Some(&stop),
        backend_note: opened.note.as_deref(),
    };
    // The driver creates the folder, removes an earlier run's outputs and
    // writes summary.json ("running") and history.csv's header before the first step.
    let outcome = sim::run_with(&model, solver.as_mut(), &opts, &control, &bar)?;
    if outcome.cleared > 0 {
        eprintln!("mmpm: removed {} output files of an earlier run from {}", outcome.cleared, out.display());
    }
    for w in &outcome.warnings {
        eprintln!("mmpm: warning: {w}");
    }
    if outcome.interrupted {
        let sig = signal.load(Ordering::Relaxed) as i32;
        let name = signal_name(sig);
        eprintln!(
            "mmpm: {name}: stopped after step {} of {}; history.csv to then and summary.json (\"status\": \"interrupted\") are in {}",
            outcome.steps,
            model.n_steps,
            out.display()
        );
        std::process::exit(if sig > 0 { 128 + sig } else { EXIT_INTERRUPTED });
    }
    eprintln!(
        "mmpm: {} steps in {:.2} s ({:.3e} particle-steps/s); outputs in {}",
        outcome.steps,
        outcome.wall_seconds,
        outcome.particle_steps_per_second(&model),
        out.display()
    );
    if gif && !outcome.snapshots.is_empty() {
        animate(&out, &out.join(mmpm::output::run_dir::ANIMATION), 20.0, true)?;
    } else if gif {
        eprintln!("mmpm: --gif: the scene writes no snapshots ([output] snapshots = false), so there is no animation");
    }
    if let Some(f) = outcome.failure {
        bail!("{f}\n  (outputs up to the failure are in {})", out.display());
    }
    Ok(())
}

/// The signal that stopped a run, by its number.
fn signal_name(sig: i32) -> &'static str {
    #[cfg(unix)]
    if sig == signal_hook::consts::SIGTERM {
        return "SIGTERM";
    }
    let _ = sig;
    "SIGINT"
}
