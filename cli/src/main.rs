//! The `mmpm` command line: parse arguments, call the library, report errors.

mod cli;

use anyhow::{bail, Context, Result};
use cli::{BenchArgs, Command, GpuArgs, StudyArgs};
use mmpm::gpu::{AtomicsMode, BackendChoice, GpuOptions};
use mmpm::sim::{self, Progress, RunOptions};
use mmpm::{Model, Scene};
use mmpm_cli::{bench, study};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

fn main() {
    if let Err(e) = real_main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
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
        Command::Animate { dir, output, fps, once } => {
            let out = output.unwrap_or_else(|| dir.join("animation.gif"));
            animate(&dir, &out, fps, !once)
        }
        Command::Check { scene } => check(&scene),
        Command::Convert { input, output } => convert(&input, &output),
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
    let scene = Scene::load(path)?;
    for n in &scene.notices {
        eprintln!("mmpm: note: {n}");
    }
    Ok(Model::build(&scene).map_err(|e| scene.locate(e))?)
}

fn convert(input: &Path, output: &Path) -> Result<()> {
    let file = input.display().to_string();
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
    let m = load(path)?;
    let s = &m.scene;
    println!("scene      {}", s.file);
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
    println!("fields     {} ({})", m.fields.len(), fields.join(", "));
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
        "memory     {:.2} MiB on the device ({} B per particle, {} B per node and field)",
        m.device_bytes() as f64 / (1 << 20) as f64,
        Model::bytes_per_particle(),
        m.bytes_per_node_field()
    );
    Ok(())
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

fn run(path: &Path, gpu: &GpuArgs, out: Option<PathBuf>, no_snapshots: bool, vtk: bool, gif: bool) -> Result<()> {
    // Everything that can fail on input fails before the output folder exists.
    let model = load(path)?;
    let (mut solver, opened) = mmpm::open_solver(&model, &gpu.backend_options())?;
    if let Some(note) = opened.note {
        eprintln!("mmpm: {note}");
    }
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(path.file_stem().unwrap_or_default()));
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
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
    let outcome = sim::run(&model, solver.as_mut(), &opts, &bar)?;
    sim::write_outputs(&out, &model, solver.as_ref(), &outcome)?;
    eprintln!(
        "mmpm: {} steps in {:.2} s ({:.3e} particle-steps/s); outputs in {}",
        outcome.steps,
        outcome.wall_seconds,
        outcome.particle_steps_per_second(&model),
        out.display()
    );
    if gif && !outcome.snapshots.is_empty() {
        animate(&out, &out.join("animation.gif"), 20.0, true)?;
    } else if gif {
        eprintln!("mmpm: --gif: the scene writes no snapshots ([output] snapshots = false), so there is no animation");
    }
    if let Some(f) = outcome.failure {
        bail!("{f}\n  (outputs up to the failure are in {})", out.display());
    }
    Ok(())
}
