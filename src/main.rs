//! The `mmpm` command line: parse arguments, call the library, report errors.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use mmpm::cpu::CpuSolver;
use mmpm::gpu::{AtomicsMode, GpuOptions, GpuSolver};
use mmpm::sim::{self, Progress, RunOptions};
use mmpm::{Model, Scene, Solver};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(name = "mmpm", version, about = "Multimaterial MPM on the GPU (wgpu/WGSL) with a CPU reference path")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
enum Backend {
    /// A hardware GPU, else a software adapter, else the CPU path.
    Auto,
    Gpu,
    Cpu,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
enum Atomics {
    /// Native float atomics where the adapter has them, else the fallback.
    Auto,
    /// Native `atomic<f32>` adds (needs SHADER_FLOAT32_ATOMIC).
    Native,
    /// Portable compare-exchange loop on 32-bit integers.
    Cas,
}

#[derive(clap::Args)]
struct GpuArgs {
    /// Which backend runs the scene.
    #[arg(long, value_enum, default_value = "auto")]
    backend: Backend,
    /// Take the adapter whose name contains this text (see `mmpm adapters`).
    #[arg(long)]
    adapter: Option<String>,
    /// How the GPU path adds into node buffers.
    #[arg(long, value_enum, default_value = "auto")]
    atomics: Atomics,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene and write history.csv, summary.json and snapshots.
    Run {
        scene: PathBuf,
        #[command(flatten)]
        gpu: GpuArgs,
        /// Output folder (default: out/<scene name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Skip the PNG snapshots.
        #[arg(long)]
        no_snapshots: bool,
        /// Also write ParaView files: vtk/*.vtp per output time and particles.pvd
        /// (+ contact_nodes.pvd in multimaterial scenes); same as [output] vtk = true.
        #[arg(long)]
        vtk: bool,
        /// Also turn the snapshots into <out>/animation.gif (see `mmpm animate`).
        #[arg(long, conflicts_with = "no_snapshots")]
        gif: bool,
    },
    /// Turn a run's snapshots (snap_NNNNN.png, each labelled with its time) into
    /// an animated GIF or a lossless APNG.
    Animate {
        /// The run's output folder.
        dir: PathBuf,
        /// The animation to write: .gif, or .png/.apng for APNG (default <dir>/animation.gif).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Frames per second (GIF at most 50).
        #[arg(long, default_value_t = 20.0)]
        fps: f64,
        /// Play once instead of looping.
        #[arg(long)]
        once: bool,
    },
    /// Validate a scene (TOML, or a NairnMPM XML input) and print its size,
    /// time step and memory estimate.
    Check { scene: PathBuf },
    /// Convert a NairnMPM XML input into an mmpm TOML scene (SI units).
    Convert {
        input: PathBuf,
        /// The TOML file to write.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// List the GPU adapters with the features that matter to mmpm.
    Adapters,
    /// Time a generated case (or --scene) on the CPU path and each GPU adapter;
    /// --scaling sweeps the particle count and the grid and writes CSV + PNG.
    Bench(mmpm::bench::BenchArgs),
    /// Accuracy study: verification scenes over cell sizes, methods and backends
    /// (error against wall time and cell size, fitted orders) and the stability
    /// map over the time-step factor; writes CSV + PNG.
    Study(mmpm::study::StudyArgs),
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<()> {
    match Cli::parse().command {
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
            let report = mmpm::bench::run(&args, &mut |line: &str| eprintln!("mmpm bench: {line}"))?;
            print!("{report}");
            Ok(())
        }
        Command::Study(args) => {
            let command = std::iter::once("mmpm".to_string())
                .chain(std::env::args().skip(1))
                .collect::<Vec<_>>()
                .join(" ");
            let opts = mmpm::study::StudyOptions::from_args(&args, command);
            let report = mmpm::study::run_study(&opts, &mut |line: &str| eprintln!("mmpm study: {line}"))?;
            print!("{report}");
            Ok(())
        }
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

fn gpu_options(args: &GpuArgs) -> GpuOptions {
    let atomics = match args.atomics {
        Atomics::Auto => AtomicsMode::Auto,
        Atomics::Native => AtomicsMode::Native,
        Atomics::Cas => AtomicsMode::Cas,
    };
    GpuOptions {
        adapter: args.adapter.clone(),
        atomics,
        ..Default::default()
    }
}

/// The solver the arguments ask for. `auto` prefers a hardware GPU, then a
/// software adapter, then the CPU path, and says which it took and why.
fn make_solver(model: &Model, args: &GpuArgs) -> Result<Box<dyn Solver>> {
    match args.backend {
        Backend::Cpu => Ok(Box::new(CpuSolver::new(model))),
        Backend::Gpu => {
            let s = GpuSolver::new(model, &gpu_options(args)).context("--backend gpu")?;
            Ok(Box::new(s))
        }
        Backend::Auto => match GpuSolver::new(model, &gpu_options(args)) {
            Ok(s) => {
                let kind = if s.context().is_software() {
                    "software adapter (no hardware GPU found)"
                } else {
                    "hardware GPU"
                };
                eprintln!("mmpm: backend auto: took the {kind} {}", s.context().describe());
                Ok(Box::new(s))
            }
            Err(e) if args.adapter.is_some() || args.atomics != Atomics::Auto => Err(e).context("--backend auto with --adapter/--atomics"),
            Err(e) => {
                eprintln!("mmpm: backend auto: no usable GPU adapter ({e}); taking the CPU path");
                Ok(Box::new(CpuSolver::new(model)))
            }
        },
    }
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
            if done % 16 == 0 {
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
    let mut solver = make_solver(&model, gpu)?;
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
