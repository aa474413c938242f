//! The memory a scene needs, worked out from the scene alone before anything
//! large is allocated, and the budget it must fit (docs: scenes/README.md).

use super::{node, Particle};
use crate::scene::{BodySpec, Scene, SceneError};

/// The environment variable that sets the memory budget (see scenes/README.md).
pub const MEMORY_LIMIT_VAR: &str = "MMPM_MEMORY_LIMIT";
/// Share of the machine's available memory a run may plan to use.
pub const MEMORY_FRACTION: f64 = 0.8;
/// The budget when the available memory cannot be read (no /proc/meminfo).
pub const DEFAULT_MEMORY: u64 = 8 << 30;

/// What a scene will need in memory, worked out from the scene alone (the
/// shapes' areas and the lattice spacing, the grid's nodes and fields), before
/// anything large is allocated. Particle counts are estimates (within a few
/// per cent for bodies several cells across); everything else is exact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemoryEstimate {
    /// Particles over all bodies, and those of the body with the most.
    pub particles: u64,
    pub largest_body: (usize, u64),
    /// Bytes of one particle: 80, and 16 more for a plastic state in scenes
    /// with a plastic material.
    pub bytes_per_particle: u64,
    /// Bytes of one copy of the particles.
    pub particle_bytes: u64,
    /// Grid nodes (with the ghost layer), velocity fields and values per (field, node).
    pub nodes: u64,
    pub fields: u64,
    pub node_stride: u64,
    /// Bytes of one copy of the node storage (f32 values).
    pub grid_bytes: u64,
    /// Worker threads of the CPU path: each keeps its own scratch copy of the grid.
    pub threads: u64,
    /// Output rows kept in memory (every material at every output time), in bytes.
    pub history_bytes: u64,
    /// One snapshot image, in bytes (0 without snapshots).
    pub snapshot_bytes: u64,
    /// Host memory of the CPU path: the particles of the model, the solver and
    /// an output read-back (and in the sparse layout each particle's stencil
    /// and slots), the grid and one scratch grid per thread, history, image.
    pub cpu_bytes: u64,
    /// Device buffers of the GPU path (particles, nodes, contact node list).
    pub gpu_device_bytes: u64,
    /// Host memory of the GPU path besides its device buffers (the model's
    /// particles, a read-back, history, image); a software adapter keeps the
    /// device buffers in host memory too.
    pub gpu_host_bytes: u64,
}

impl MemoryEstimate {
    /// The most host memory either path may take (the GPU path's device
    /// buffers counted as host memory, as on a software or integrated adapter).
    pub fn host_bytes(&self) -> u64 {
        self.cpu_bytes.max(self.gpu_host_bytes.saturating_add(self.gpu_device_bytes))
    }

    /// What takes most of the memory: "particles" or "grid".
    pub fn main_consumer(&self) -> &'static str {
        let particles = self.particle_bytes.saturating_mul(3);
        let grid = self.grid_bytes.saturating_mul(1 + self.threads);
        if particles >= grid && particles >= self.history_bytes {
            "particles"
        } else if grid >= self.history_bytes {
            "grid"
        } else {
            "history"
        }
    }

    /// The most particles the filling may produce within `budget` (the
    /// estimate's particles are below it when [`check`](Self::check) passed;
    /// this bounds the filling even where the estimate is off).
    pub fn particle_limit(&self, budget: &MemoryBudget) -> usize {
        let other = self.host_bytes().saturating_sub(self.particle_bytes.saturating_mul(3));
        let per = 3 * self.bytes_per_particle;
        // A filling a little above the estimate is not refused for it.
        let floor = self.particles.saturating_add(self.particles / 10).saturating_add(1024);
        (budget.bytes.saturating_sub(other) / per).max(floor).min(usize::MAX as u64) as usize
    }

    /// Refuse a scene whose estimate is over the budget, with the numbers and the fix.
    pub fn check(&self, scene: &Scene, budget: &MemoryBudget) -> Result<(), SceneError> {
        let need = self.host_bytes();
        if need <= budget.bytes {
            return Ok(());
        }
        let g = &scene.grid;
        let (key, fix) = match self.main_consumer() {
            "particles" => (
                format!("body[{}]", self.largest_body.0),
                format!(
                    "use fewer particles: a coarser grid.cell, a lower particles_per_cell or smaller bodies (body[{}] holds about {} of them); or raise the budget with the environment variable {MEMORY_LIMIT_VAR} (e.g. {MEMORY_LIMIT_VAR}=64GiB) if the machine has the memory",
                    self.largest_body.0, self.largest_body.1
                ),
            ),
            "grid" => (
                "grid.cell".to_string(),
                format!(
                    "use a coarser grid.cell or a smaller grid.size ({} × {} cells now); or raise the budget with the environment variable {MEMORY_LIMIT_VAR} (e.g. {MEMORY_LIMIT_VAR}=64GiB) if the machine has the memory",
                    g.cells[0], g.cells[1]
                ),
            ),
            _ => (
                "run.output_interval".to_string(),
                format!("write fewer outputs: a longer run.output_interval; or raise the budget with the environment variable {MEMORY_LIMIT_VAR}"),
            ),
        };
        Err(SceneError::Invalid {
            file: scene.file.clone(),
            key,
            problem: format!(
                "the run needs about {} of memory, more than the budget of {} ({}); main consumer: {} ({self})",
                bytes(need),
                bytes(budget.bytes),
                budget.source,
                self.main_consumer()
            ),
            fix,
        })
    }
}

impl std::fmt::Display for MemoryEstimate {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "particles: about {} × {} B = {}, 3 copies on the CPU path; grid: {} nodes × {} field slot{} × {} values × 4 B = {}, {} copies on the CPU path (the grid and one scratch copy per thread, {} threads); history {}; CPU path {}, GPU path {} on the device and {} on the host",
            self.particles,
            self.bytes_per_particle,
            bytes(self.particle_bytes),
            self.nodes,
            self.fields,
            if self.fields == 1 { "" } else { "s" },
            self.node_stride,
            bytes(self.grid_bytes),
            1 + self.threads,
            self.threads,
            bytes(self.history_bytes),
            bytes(self.cpu_bytes),
            bytes(self.gpu_device_bytes),
            bytes(self.gpu_host_bytes),
        )
    }
}

/// A byte count for messages: "1.50 GiB".
pub fn bytes(b: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b as f64;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < UNITS.len() {
        v /= 1024.0;
        k += 1;
    }
    if k == 0 {
        format!("{b} B")
    } else {
        format!("{v:.2} {}", UNITS[k])
    }
}

/// The memory a run may plan to use, and where the figure comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct MemoryBudget {
    pub bytes: u64,
    pub source: String,
}

impl MemoryBudget {
    /// From the value of MMPM_MEMORY_LIMIT (if set) and the text of
    /// /proc/meminfo (if readable); see [`memory_budget`].
    pub fn from_sources(limit: Option<&str>, meminfo: Option<&str>) -> Result<MemoryBudget, String> {
        if let Some(v) = limit {
            let bytes = parse_memory_size(v).ok_or_else(|| format!("'{v}' is not a memory size"))?;
            return Ok(MemoryBudget {
                bytes,
                source: format!("{MEMORY_LIMIT_VAR}={v}"),
            });
        }
        let available = meminfo.and_then(|m| {
            m.lines()
                .find_map(|l| l.strip_prefix("MemAvailable:"))
                .and_then(|r| r.trim().strip_suffix("kB"))
                .and_then(|k| k.trim().parse::<u64>().ok())
                .map(|k| k.saturating_mul(1024))
        });
        Ok(match available {
            Some(a) => MemoryBudget {
                bytes: (a as f64 * MEMORY_FRACTION) as u64,
                source: format!("{:.0}% of the {} available (MemAvailable in /proc/meminfo)", 100.0 * MEMORY_FRACTION, bytes(a)),
            },
            None => MemoryBudget {
                bytes: DEFAULT_MEMORY,
                source: format!("the default {}: the available memory could not be read", bytes(DEFAULT_MEMORY)),
            },
        })
    }
}

/// The budget for this process: `MMPM_MEMORY_LIMIT` when set, else 80% of
/// MemAvailable from /proc/meminfo, else 8 GiB. `file` names the scene in the
/// error for a malformed variable.
pub fn memory_budget(file: &str) -> Result<MemoryBudget, SceneError> {
    let limit = std::env::var(MEMORY_LIMIT_VAR).ok();
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    MemoryBudget::from_sources(limit.as_deref(), meminfo.as_deref()).map_err(|problem| SceneError::Invalid {
        file: file.to_string(),
        key: MEMORY_LIMIT_VAR.to_string(),
        problem: format!("{problem} (environment variable)"),
        fix: format!("give a size such as {MEMORY_LIMIT_VAR}=2GiB, 500MB or 1073741824 (bytes), or unlimited; or unset it to use 80% of the available memory"),
    })
}

/// "2GiB", "500MB", "1.5 G", "1073741824", "unlimited": bytes. Binary units
/// (KiB, MiB, GiB, TiB) and their one-letter forms (K, M, G, T) are powers of
/// 1024; decimal units (kB, MB, GB, TB) powers of 1000.
pub fn parse_memory_size(s: &str) -> Option<u64> {
    let s = s.trim();
    if s.eq_ignore_ascii_case("unlimited") {
        return Some(u64::MAX);
    }
    let split = s.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(s.len());
    let (num, unit) = s.split_at(split);
    let v: f64 = num.parse().ok()?;
    let k: f64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kib" => 1024.0,
        "m" | "mib" => 1024f64.powi(2),
        "g" | "gib" => 1024f64.powi(3),
        "t" | "tib" => 1024f64.powi(4),
        "kb" => 1e3,
        "mb" => 1e6,
        "gb" => 1e9,
        "tb" => 1e12,
        _ => return None,
    };
    let b = v * k;
    (b.is_finite() && b >= 1.0 && b < u64::MAX as f64).then_some(b as u64)
}

/// Worker threads the CPU path will use, without starting rayon's pool (a
/// caller may still configure it): the current pool's inside one, else
/// RAYON_NUM_THREADS, else the machine's parallelism.
fn cpu_threads() -> u64 {
    if rayon::current_thread_index().is_some() {
        return rayon::current_num_threads().max(1) as u64;
    }
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get() as u64))
}

/// The particles a body's lattice puts into its shape: its area over the
/// area per particle (within a few per cent where the body spans several cells).
pub fn estimate_body_particles(b: &BodySpec, g: &crate::scene::GridSpec) -> f64 {
    let n = b.particles_per_cell as f64;
    let per = (g.cell[0] / n) * (g.cell[1] / n);
    let area = b.shape.area();
    // The lattice stays inside the grid (bodies are validated to lie within it).
    let grid_area = g.cell[0] * g.cells[0] as f64 * g.cell[1] * g.cells[1] as f64;
    (area.min(grid_area) / per).round().max(1.0)
}

/// One particle's bytes in `scene`: the particle, and a plastic state where
/// some material is plastic.
pub fn bytes_per_particle(scene: &Scene) -> u64 {
    (std::mem::size_of::<Particle>() + if scene.has_plastic() { std::mem::size_of::<super::PlasticState>() } else { 0 }) as u64
}

/// The memory a scene needs, before building anything: see [`MemoryEstimate`].
pub fn memory_estimate(scene: &Scene) -> MemoryEstimate {
    let g = &scene.grid;
    let counts: Vec<u64> = scene.bodies.iter().map(|b| estimate_body_particles(b, g) as u64).collect();
    let particles = counts.iter().fold(0u64, |a, c| a.saturating_add(*c));
    let largest_body = counts.iter().copied().enumerate().max_by_key(|&(_, c)| c).unwrap_or((0, 0));
    let bytes_per_particle = bytes_per_particle(scene);
    let particle_bytes = particles.saturating_mul(bytes_per_particle);
    let nodes = (g.cells[0] as u64 + 3) * (g.cells[1] as u64 + 3);
    // Field slots per node as the model lays them out (more than MAX_FIELDS
    // dense fields are refused before anything is built); a sparse slot has a
    // 4 B tag too.
    let all_fields = scene.field_names().len().max(1) as u64;
    let contact = scene.multimaterial.is_some() && all_fields > 1;
    let sparse_slots = scene.multimaterial.and_then(|m| m.slots).map(u64::from).filter(|&k| all_fields > k);
    let fields = sparse_slots.unwrap_or(all_fields);
    let tag_words = if sparse_slots.is_some() { 1 } else { 0 };
    let node_stride = if contact { node::STRIDE_CONTACT } else { node::STRIDE_SINGLE } as u64;
    // With a plastic material, the mean-dilatation cell sums (model::cell) too.
    let cell_words = if scene.has_plastic() { super::cell::STRIDE as u64 } else { 0 };
    // The sparse layout's overflow word per node besides the slots' tags.
    let grid_bytes = nodes
        .saturating_mul(fields.saturating_mul(node_stride + cell_words + tag_words).saturating_add(tag_words))
        .saturating_mul(4);
    let threads = cpu_threads();
    // Output rows: every material at the first, each interval's and the last step.
    let outputs = ((scene.run.end_time / scene.run.output_interval).floor() + 2.0).min(1e18) as u64;
    // A history row held in memory (output::history::HistoryRow, under 256 B) and
    // its CSV text: a round bound, so the model does not depend on the outputs.
    let row = 512;
    let history_bytes = outputs.saturating_mul(scene.materials.len() as u64).saturating_mul(row);
    let snapshot_bytes = if scene.output.snapshots {
        let (lx, ly) = ((g.cell[0] * g.cells[0] as f64), (g.cell[1] * g.cells[1] as f64));
        let w = scene.output.width as f64;
        let h = (w * ly / lx).min(16384.0) + 0.25 * w;
        (4.0 * w * h) as u64
    } else {
        0
    };
    let extra = history_bytes.saturating_add(snapshot_bytes);
    // The CPU path's sparse layout records each particle's stencil (first
    // node and tag, 8 B) and its slot at each stencil node (1 B a node).
    let stencil_nodes = (scene.run.shape.stencil_width() * scene.run.shape.stencil_width()) as u64;
    let sparse_particle_bytes = if sparse_slots.is_some() {
        particles.saturating_mul(8 + stencil_nodes)
    } else {
        0
    };
    // USL+ and USAVG+ keep each particle's start-of-step displacement on
    // either path (step::Stage::SwapPositions).
    let kept_bytes = if scene.run.method.keeps_positions() {
        particles.saturating_mul(super::KEPT_POSITION_BYTES as u64)
    } else {
        0
    };
    let cpu_bytes = particle_bytes
        .saturating_mul(3)
        .saturating_add(sparse_particle_bytes)
        .saturating_add(kept_bytes)
        .saturating_add(grid_bytes.saturating_mul(1 + threads))
        .saturating_add(extra);
    // The contact list, and with regression normals the particle bins
    // (a head per node, a link per particle) after it.
    // (Rigid particle gaps need them too: rigid bodies, gaps by displacement.)
    let rigid = scene.materials.iter().any(|m| m.is_rigid());
    let regression = contact
        && scene
            .multimaterial
            .is_some_and(|m| m.normals == crate::scene::Normals::Logistic || (rigid && m.dcheck && m.contact_position.is_none()));
    let list_bytes = match (contact, regression) {
        (true, true) => nodes.saturating_mul(8).saturating_add(particles.saturating_mul(4)),
        (true, false) => nodes.saturating_mul(4),
        _ => 0,
    };
    let gpu_device_bytes = particle_bytes.saturating_add(grid_bytes).saturating_add(list_bytes).saturating_add(kept_bytes);
    let gpu_host_bytes = particle_bytes.saturating_mul(2).saturating_add(extra);
    MemoryEstimate {
        particles,
        largest_body,
        bytes_per_particle,
        particle_bytes,
        nodes,
        fields,
        node_stride,
        grid_bytes,
        threads,
        history_bytes,
        snapshot_bytes,
        cpu_bytes,
        gpu_device_bytes,
        gpu_host_bytes,
    }
}
