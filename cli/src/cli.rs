//! The command line's grammar (clap), and how its choices map onto the
//! library's and the harness's types. Nothing outside this module sees clap.

use clap::{Parser, Subcommand, ValueEnum};
use mmpm::backend::{Backend, BackendOptions};
use mmpm::gpu::{AtomicsMode, GpuOptions};
use mmpm_cli::bench::Case;
use mmpm_cli::common::Backends;
use std::path::PathBuf;

/// The command this process was asked to run.
pub fn parse() -> Command {
    Cli::parse().command
}

#[derive(Parser)]
#[command(name = "mmpm", version, about = "Multimaterial MPM on the GPU (wgpu/WGSL) with a CPU reference path")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// A hardware GPU, else the CPU path (faster than a software adapter).
    Auto,
    /// A GPU adapter, software ones (lavapipe, llvmpipe) included.
    Gpu,
    /// The CPU reference path.
    Cpu,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
pub enum Atomics {
    /// Native float atomics where the adapter has them, else the fallback.
    Auto,
    /// Native `atomic<f32>` adds (needs SHADER_FLOAT32_ATOMIC).
    Native,
    /// Portable compare-exchange loop on 32-bit integers.
    Cas,
}

#[derive(clap::Args)]
pub struct GpuArgs {
    /// Which backend runs the scene.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// Take the adapter whose name contains this text (see `mmpm adapters`).
    #[arg(long)]
    adapter: Option<String>,
    /// How the GPU path adds into node buffers.
    #[arg(long, value_enum, default_value = "auto")]
    atomics: Atomics,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run a scene and write history.csv, summary.json and snapshots.
    ///
    /// The output folder: a run first removes the files an earlier run wrote
    /// there (history.csv, summary.json, snap_NNNNN.png, animation.gif,
    /// particles.pvd, contact_nodes.pvd, vtk/particles_NNNNN.vtp and
    /// vtk/contact_nodes_NNNNN.vtp) and leaves every other file alone, so two
    /// runs never mix. It writes summary.json ("status": "running") and the
    /// header of history.csv before the first step (an unwritable folder stops
    /// it there), then history.csv as it goes, flushed at each output time.
    ///
    /// Ctrl-C or SIGTERM stops the run at the next step boundary: outputs so far
    /// are kept, summary.json says "interrupted", and the exit status is 130
    /// (SIGINT) or 143 (SIGTERM). A second signal exits at once.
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
        /// The TOML file to write (never the input; an existing file only with --force).
        #[arg(short, long)]
        output: PathBuf,
        /// Replace an existing output file.
        #[arg(long)]
        force: bool,
    },
    /// List the GPU adapters with the features that matter to mmpm.
    Adapters,
    /// Time a generated case (or --scene) on the CPU path and each GPU adapter;
    /// --scaling sweeps the particle count and the grid and writes CSV + PNG.
    Bench(BenchArgs),
    /// Accuracy study: verification scenes over cell sizes, methods and backends
    /// (error against wall time and cell size, fitted orders) and the stability
    /// map over the time-step factor; writes CSV + PNG.
    Study(StudyArgs),
}

impl GpuArgs {
    /// The backend and adapter options the library opens a solver with.
    pub fn backend_options(&self) -> BackendOptions {
        let backend = match self.backend {
            BackendArg::Auto => Backend::Auto,
            BackendArg::Gpu => Backend::Gpu,
            BackendArg::Cpu => Backend::Cpu,
        };
        let atomics = match self.atomics {
            Atomics::Auto => AtomicsMode::Auto,
            Atomics::Native => AtomicsMode::Native,
            Atomics::Cas => AtomicsMode::Cas,
        };
        BackendOptions {
            backend,
            gpu: GpuOptions {
                adapter: self.adapter.clone(),
                atomics,
                ..Default::default()
            },
        }
    }
}

/// What `mmpm bench` was asked for.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Generated case(s) to bench (ignored with --scene).
    #[arg(long, value_enum, default_value = "both")]
    pub case: CaseArg,
    /// Bench this scene file instead of a generated case.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Particles of the generated case (about; the block is whole cells).
    /// Default 262144; in the scaling mode, the grid sweep's (default 65536).
    #[arg(long)]
    pub particles: Option<usize>,
    /// Timed steps per round (default 40). Scaling mode: the most steps per
    /// point (default 400; each point runs about 1e7 particle-steps).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Untimed steps before timing.
    #[arg(long, default_value_t = 5)]
    pub warmup: u64,
    /// Timed rounds; the fastest is reported.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Update method of the generated cases (USF, USL-, USL+, USAVG+).
    #[arg(long, default_value = "USL-")]
    pub method: String,
    /// Which backends run: the CPU path, every GPU adapter, or both.
    #[arg(long, value_enum, default_value = "all")]
    pub backend: BenchBackends,
    /// Only GPU adapters whose name contains this text.
    #[arg(long)]
    pub adapter: Option<String>,
    /// Only GPU adapters on this graphics API: any, vulkan or gl.
    #[arg(long, default_value = "any")]
    pub gpu_api: String,
    /// How the GPU path adds into node buffers: auto, native or cas.
    #[arg(long, default_value = "auto")]
    pub atomics: String,
    /// Sweep the particle count (1e3..1e6) and the empty grid around a fixed
    /// block; write bench_scaling.csv, bench_scaling.png, bench_grid.png to --out.
    #[arg(long)]
    pub scaling: bool,
    /// Particle counts of the scaling sweep (default 1000,4096,16384,65536,262144,1048576).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Vec<usize>,
    /// Grid scales (per direction) of the grid sweep at --particles (default 1,2,4,8).
    #[arg(long, value_delimiter = ',')]
    pub grid_scales: Vec<f64>,
    /// Output folder of the scaling mode.
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
    /// Also write the results as CSV to this file (bench_scaling.csv's
    /// columns; sweep "none" outside --scaling), for scripts to read.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CaseArg {
    Single,
    Contact,
    /// The contact case's block cut into 1,000 bodies, each its own field.
    Bodies,
    Both,
}

impl CaseArg {
    pub fn cases(self) -> Vec<Case> {
        match self {
            CaseArg::Single => vec![Case::Single],
            CaseArg::Contact => vec![Case::Contact],
            CaseArg::Bodies => vec![Case::Bodies],
            CaseArg::Both => vec![Case::Single, Case::Contact],
        }
    }
}

/// Which paths `mmpm bench` times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchBackends {
    /// The CPU path and every GPU adapter.
    All,
    Cpu,
    /// Every GPU adapter (or the one `--adapter` names).
    Gpu,
}

impl From<BenchBackends> for Backends {
    fn from(b: BenchBackends) -> Backends {
        match b {
            BenchBackends::All => Backends::Both,
            BenchBackends::Cpu => Backends::Cpu,
            BenchBackends::Gpu => Backends::Gpu,
        }
    }
}

/// Which paths run the study's convergence series (the stability map always
/// runs on the CPU path).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StudyBackends {
    Cpu,
    Gpu,
    /// The CPU path and a GPU adapter (CPU only, with a note, when none opens).
    Both,
}

/// `mmpm study` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct StudyArgs {
    /// The coarse subset the tests run (seconds) instead of the full study (minutes).
    #[arg(long)]
    pub quick: bool,
    /// Which backends run the convergence series.
    #[arg(long, value_enum, default_value = "both")]
    pub backend: StudyBackends,
    /// Take the GPU adapter whose name contains this text (see `mmpm adapters`).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Output folder for the CSV files and charts (default: out/study).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl From<StudyBackends> for Backends {
    fn from(b: StudyBackends) -> Backends {
        match b {
            StudyBackends::Cpu => Backends::Cpu,
            StudyBackends::Gpu => Backends::Gpu,
            StudyBackends::Both => Backends::Both,
        }
    }
}
