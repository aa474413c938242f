//! WGSL sources, the kernel each stage runs (entry point and pipeline
//! constants), pipelines (built once per distinct kernel and cached per
//! device), and dispatch sizes.

use super::context::AtomicsMode;
use super::prelude::wgsl_prelude;
use super::GpuError;
use crate::model::{StepConfig, MAX_FIELDS};
use crate::scene::ShapeFunction;
use crate::step::Stage;
use std::collections::HashMap;

/// Threads per workgroup of every kernel but `contact_args` and `region_args` (WORKGROUP_SIZE in
/// the WGSL prelude), and the unit of the dispatch sizes.
pub const WORKGROUP_SIZE: u32 = 64;

/// Consecutive node words each `reset_grid` thread zeroes (RESET_WORDS in the
/// WGSL prelude).
pub const RESET_WORDS: u32 = 4;

pub const COMMON_WGSL: &str = include_str!("../../shaders/common.wgsl");
pub const MATERIALS_WGSL: &str = include_str!("../../shaders/materials.wgsl");
/// The rigid surfaces (binding 9): only the contact module reads them.
pub const GEOMETRY_WGSL: &str = include_str!("../../shaders/geometry.wgsl");
/// Regression normals and `bin_particles`: contact module only.
pub const REGRESSION_WGSL: &str = include_str!("../../shaders/regression.wgsl");
pub const ATOMICS_NATIVE_WGSL: &str = include_str!("../../shaders/atomics_native.wgsl");
pub const ATOMICS_CAS_WGSL: &str = include_str!("../../shaders/atomics_cas.wgsl");
pub const NODES_PLAIN_WGSL: &str = include_str!("../../shaders/nodes_plain.wgsl");

/// One stage family: one .wgsl file, named like the CPU module it mirrors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShaderFile {
    Grid,
    P2g,
    Contact,
    Stress,
    G2p,
}

impl ShaderFile {
    pub const ALL: [ShaderFile; 5] = [ShaderFile::Grid, ShaderFile::P2g, ShaderFile::Contact, ShaderFile::Stress, ShaderFile::G2p];

    pub fn file_name(self) -> &'static str {
        match self {
            ShaderFile::Grid => "grid.wgsl",
            ShaderFile::P2g => "p2g.wgsl",
            ShaderFile::Contact => "contact.wgsl",
            ShaderFile::Stress => "stress.wgsl",
            ShaderFile::G2p => "g2p.wgsl",
        }
    }

    pub fn source(self) -> &'static str {
        match self {
            ShaderFile::Grid => include_str!("../../shaders/grid.wgsl"),
            ShaderFile::P2g => include_str!("../../shaders/p2g.wgsl"),
            ShaderFile::Contact => include_str!("../../shaders/contact.wgsl"),
            ShaderFile::Stress => include_str!("../../shaders/stress.wgsl"),
            ShaderFile::G2p => include_str!("../../shaders/g2p.wgsl"),
        }
    }

    /// Whether a kernel of the file adds into the node buffer (or the f32
    /// tallies) from several threads at once: then it needs the atomics
    /// variant; the others read and write plain f32 (`NodeAccess::Plain`).
    pub fn scatters(self) -> bool {
        match self {
            ShaderFile::P2g => true,
            // contact_correct adds to the f32 tallies (add_ftally).
            ShaderFile::Contact => true,
            ShaderFile::Grid | ShaderFile::Stress | ShaderFile::G2p => false,
        }
    }

    /// The file holding a stage's kernel; the kernel's entry point is `stage.name()`.
    pub fn of_stage(stage: Stage) -> ShaderFile {
        match stage {
            Stage::ResetGrid | Stage::UpdateMomenta | Stage::GridBc => ShaderFile::Grid,
            // claim_slots (cpu::grid) needs the atomic node list buffer of the scatters.
            Stage::ClaimSlots | Stage::P2g { .. } | Stage::GridForces | Stage::CellDilatation | Stage::CellStress => ShaderFile::P2g,
            Stage::ContactCorrect(_) | Stage::BinParticles => ShaderFile::Contact,
            Stage::UpdateStress { .. } => ShaderFile::Stress,
            Stage::G2p | Stage::StressG2p | Stage::KeepPositions | Stage::SwapPositions => ShaderFile::G2p,
        }
    }

    /// The entry points the file defines: its stages' kernels, and the contact
    /// list builders in contact.wgsl.
    pub fn entry_points(self) -> Vec<&'static str> {
        let mut names: Vec<&'static str> = Stage::EACH.iter().filter(|s| ShaderFile::of_stage(**s) == self).map(|s| s.name()).collect();
        if self == ShaderFile::Contact {
            names.extend([CONTACT_NODES, CONTACT_ARGS]);
        }
        if self == ShaderFile::Grid {
            names.push(REGION_ARGS);
        }
        names
    }
}

/// The kernel of no stage of its own that sizes the node kernels to the box of
/// nodes the scatters touched (see `region_kernels`).
pub const REGION_ARGS: &str = "region_args";

/// The two kernels of no stage of their own that build the contact list (see
/// `compaction_kernels`).
pub const CONTACT_NODES: &str = "contact_nodes";
pub const CONTACT_ARGS: &str = "contact_args";

/// How a module reaches the node buffer (binding 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NodeAccess {
    /// `atomic<f32>` (atomics_native.wgsl).
    Native,
    /// `atomic<u32>` holding f32 bits, adds by compare-exchange (atomics_cas.wgsl).
    Cas,
    /// Plain `array<f32>` (nodes_plain.wgsl), for the files that never add
    /// concurrently: no atomic per load and store (lavapipe scalarises them).
    Plain,
}

impl NodeAccess {
    /// The access of `file` on a device with atomics mode `atomics` (resolved:
    /// `Native` or `Cas`).
    pub fn of(file: ShaderFile, atomics: AtomicsMode) -> NodeAccess {
        match atomics {
            _ if !file.scatters() => NodeAccess::Plain,
            AtomicsMode::Native => NodeAccess::Native,
            AtomicsMode::Cas | AtomicsMode::Auto => NodeAccess::Cas,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            NodeAccess::Native => "native",
            NodeAccess::Cas => "cas",
            NodeAccess::Plain => "plain",
        }
    }
}

/// The module the device compiles: the generated prelude (gpu::prelude) +
/// common + materials + node-buffer accessors + stage file, with per-slot
/// arrays of `MAX_FIELDS` (the module that holds any node layout).
pub fn module_source(file: ShaderFile, nodes: NodeAccess) -> String {
    module_source_with(file, nodes, MAX_FIELDS as u32)
}

/// The size of `correct_node`'s private per-slot arrays (`SLOT_CAP` in
/// contact.wgsl) for nodes of `n_slots` slots: the power of two at or above
/// it, from 2 to MAX_FIELDS, so that a few module texts serve every layout.
/// lavapipe compiled `contact_correct` for interface_shear.toml (3 slots) in
/// 3.35 s with arrays of MAX_FIELDS = 16 and in 1.31 s with 4
/// (docs/benchmarks.md).
pub fn slot_cap(n_slots: u32) -> u32 {
    n_slots.clamp(2, MAX_FIELDS as u32).next_power_of_two()
}

/// `module_source` with the contact file's per-slot arrays sized `slot_cap`.
pub fn module_source_with(file: ShaderFile, nodes: NodeAccess, slot_cap: u32) -> String {
    let nodes_src = match nodes {
        NodeAccess::Native => ATOMICS_NATIVE_WGSL,
        NodeAccess::Cas => ATOMICS_CAS_WGSL,
        NodeAccess::Plain => NODES_PLAIN_WGSL,
    };
    let (geometry, regression, cap) = if file == ShaderFile::Contact {
        (GEOMETRY_WGSL, REGRESSION_WGSL, format!("const SLOT_CAP: u32 = {slot_cap}u;\n"))
    } else {
        ("", "", String::new())
    };
    format!(
        "{}\n{cap}{COMMON_WGSL}\n{MATERIALS_WGSL}\n{nodes_src}\n{geometry}\n{}\n{regression}",
        wgsl_prelude(),
        file.source()
    )
}

/// What a stage's kernel loops over, one thread each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Threads {
    Particles,
    Nodes,
    /// (node, slot) pairs.
    NodeSlots,
    /// The words of the node buffer, `RESET_WORDS` consecutive ones a thread.
    NodeWords,
    /// The nodes of the contact list: an indirect dispatch whose size the GPU
    /// wrote (`contact_args`); the whole grid where it falls back to a direct one.
    ContactList,
    /// A single thread.
    One,
}

/// One kernel: entry point and the pipeline constants it is built with.
#[derive(Debug, Clone, PartialEq)]
pub struct KernelSpec {
    pub file: ShaderFile,
    pub entry: &'static str,
    pub constants: Vec<(&'static str, f64)>,
    pub threads: Threads,
    /// Binds group 1 (the indirect dispatch arguments) besides group 0.
    pub dispatch_args: bool,
}

impl KernelSpec {
    /// Unique per (module, entry, constants): the pipeline cache key.
    pub fn key(&self, nodes: NodeAccess) -> String {
        let mut k = format!("{}:{}:{}", self.file.file_name(), self.entry, nodes.name());
        for (n, v) in &self.constants {
            k += &format!(":{n}={v}");
        }
        k
    }
}

fn b(v: bool) -> f64 {
    if v {
        1.0
    } else {
        0.0
    }
}

/// The value of the SHAPE pipeline constant (SHAPE_* in the WGSL prelude).
pub fn shape_code(shape: ShapeFunction) -> u32 {
    match shape {
        ShapeFunction::Linear => 0,
        ShapeFunction::Ugimp => 1,
    }
}

/// The pipeline constants of the node layout, which every kernel that reads
/// nodes, slot tags or particle bins is built with (model::Params::n_slots,
/// n_groups, sparse, node_stride).
pub fn layout_constants(config: &StepConfig) -> Vec<(&'static str, f64)> {
    vec![
        ("N_SLOTS", config.n_slots as f64),
        ("N_GROUPS", config.n_groups as f64),
        ("SPARSE", b(config.sparse)),
        ("NODE_STRIDE", config.node_stride() as f64),
    ]
}

/// The kernel of one stage for a step configuration; `None` for a stage that
/// does nothing in it (contact correction without contact, slot claims in
/// the dense layout).
pub fn stage_kernel(stage: Stage, config: &StepConfig) -> Option<KernelSpec> {
    let shape = shape_code(config.shape) as f64;
    let grid = layout_constants(config);
    let with = |extra: &[(&'static str, f64)]| {
        let mut c = grid.clone();
        c.extend_from_slice(extra);
        c
    };
    let (constants, threads) = match stage {
        Stage::ResetGrid => (grid.clone(), Threads::NodeWords),
        Stage::UpdateMomenta => (grid.clone(), Threads::NodeSlots),
        Stage::GridBc => (grid.clone(), Threads::Nodes),
        Stage::P2g { forces } => {
            let position = config.contact.is_some_and(|c| c.contact_position.is_some());
            let scatter = [
                ("SHAPE", shape),
                ("SCATTER_VOL", b(config.scatter.volume)),
                ("SCATTER_GRAD", b(config.scatter.gradient)),
                ("SCATTER_CVEC", b(config.scatter.vector)),
                ("FORCES", b(forces)),
                ("POSITION_VECTOR", b(position)),
                ("PLASTIC", b(config.plastic && forces)),
            ];
            (with(&scatter), Threads::Particles)
        }
        Stage::ClaimSlots if !config.sparse => return None,
        Stage::ClaimSlots => (with(&[("SHAPE", shape)]), Threads::Particles),
        Stage::GridForces => (with(&[("SHAPE", shape), ("PLASTIC", b(config.plastic))]), Threads::Particles),
        Stage::CellDilatation | Stage::CellStress => (with(&[("SHAPE", shape)]), Threads::Particles),
        Stage::BinParticles => (grid.clone(), Threads::Particles),
        // The pass is read from the `contact_pass` uniform: one pipeline for all three.
        Stage::ContactCorrect(_) => {
            let c = config.contact?;
            let options = [
                ("SHAPE", shape),
                ("NORMALS", c.normals.index() as f64),
                ("RIGID_GEOMETRY", b(config.rigid_geometry)),
                ("REGRESSION", b(config.regression)),
                ("RIGID_PARTICLE_GAP", b(config.rigid_particle_gap)),
                ("DCHECK", b(c.dcheck)),
                ("COMPACT", 1.0),
            ];
            (with(&options), Threads::ContactList)
        }
        Stage::UpdateStress { fraction } => (
            with(&[("SHAPE", shape), ("FRACTION", fraction as f64), ("PLASTIC", b(config.plastic))]),
            Threads::Particles,
        ),
        Stage::G2p | Stage::StressG2p => (with(&[("SHAPE", shape)]), Threads::Particles),
        Stage::KeepPositions | Stage::SwapPositions => (grid.clone(), Threads::Particles),
    };
    Some(KernelSpec {
        file: ShaderFile::of_stage(stage),
        entry: stage.name(),
        constants,
        threads,
        dispatch_args: false,
    })
}

/// `contact_correct` over the whole grid instead of the contact list (the
/// fallback where indirect dispatch is missing, and for comparisons).
pub fn full_grid(mut spec: KernelSpec) -> KernelSpec {
    if spec.threads == Threads::ContactList {
        for (n, v) in &mut spec.constants {
            if *n == "COMPACT" {
                *v = 0.0;
            }
        }
        spec.threads = Threads::Nodes;
    }
    spec
}

/// The two kernels that build the contact list of a compacted contact pass:
/// `contact_nodes` (one thread per node, appends the nodes with two or more
/// fields (slots) present) and `contact_args` (one thread: the indirect dispatch
/// arguments, rows of at most `max_groups` workgroups). `None` without contact.
pub fn compaction_kernels(config: &StepConfig, max_groups: u32) -> Option<[KernelSpec; 2]> {
    config.contact?;
    let grid = layout_constants(config);
    Some([
        KernelSpec {
            file: ShaderFile::Contact,
            entry: CONTACT_NODES,
            constants: grid,
            threads: Threads::Nodes,
            dispatch_args: false,
        },
        KernelSpec {
            file: ShaderFile::Contact,
            entry: CONTACT_ARGS,
            constants: vec![("MAX_GROUPS", max_groups as f64)],
            threads: Threads::One,
            dispatch_args: true,
        },
    ])
}

/// A node kernel (one thread per node, (node, slot) or node word) over the
/// box of nodes the scatters touched instead of the whole grid (the REGION
/// pipeline constant): dispatched indirectly with the arguments `region_args`
/// wrote, at the word of `dispatch_args` that `region_slot` gives. Other
/// kernels are returned as they are.
pub fn over_region(mut spec: KernelSpec) -> KernelSpec {
    if region_slot(spec.threads).is_some() {
        spec.constants.push(("REGION", 1.0));
    }
    spec
}

/// The word of `dispatch_args` (gpu::buffers::DISPATCH_*) holding the
/// dispatch over the swept box of a node kernel that runs `threads`; `None`
/// for kernels that are not per node.
pub fn region_slot(threads: Threads) -> Option<usize> {
    use super::buffers::{DISPATCH_NODES, DISPATCH_SLOTS, DISPATCH_WORDS};
    match threads {
        Threads::NodeWords => Some(DISPATCH_WORDS),
        Threads::NodeSlots => Some(DISPATCH_SLOTS),
        Threads::Nodes => Some(DISPATCH_NODES),
        _ => None,
    }
}

/// The two variants of `region_args` (one thread; rows of at most
/// `max_groups` workgroups): `[freeze, reset]`. The first, before the first node
/// kernel after a scatter, copies the touched box into the swept one and writes
/// the dispatches over it; the second, before `reset_grid`, also empties the
/// touched box.
pub fn region_kernels(config: &StepConfig, max_groups: u32) -> [KernelSpec; 2] {
    let spec = |reset: bool| KernelSpec {
        file: ShaderFile::Grid,
        entry: REGION_ARGS,
        constants: [layout_constants(config), vec![("MAX_GROUPS", max_groups as f64), ("RESET", b(reset))]].concat(),
        threads: Threads::One,
        dispatch_args: true,
    };
    [spec(false), spec(true)]
}

/// Workgroups for `threads` threads: one row while it fits the per-dimension
/// limit, else rows of `max_dim` workgroups (the kernels fold gid.y back in).
pub fn dispatch_size(threads: u32, max_dim: u32) -> Result<(u32, u32), GpuError> {
    let groups = threads.div_ceil(WORKGROUP_SIZE);
    if groups <= max_dim {
        return Ok((groups, 1));
    }
    let y = groups.div_ceil(max_dim);
    if y > max_dim {
        return Err(GpuError::Unsupported(format!("{threads} threads need more than {max_dim}² workgroups")));
    }
    Ok((max_dim, y))
}

/// Shader modules and pipelines of one device, built on first use.
pub(crate) struct KernelCache {
    pub layout: wgpu::BindGroupLayout,
    pub args_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    /// Groups 0 and 1, for `contact_args`.
    args_pipeline_layout: wgpu::PipelineLayout,
    /// The device's atomics mode: `Native` or `Cas`.
    atomics: AtomicsMode,
    /// By file, node access and `slot_cap` (MAX_FIELDS outside contact.wgsl).
    modules: HashMap<(ShaderFile, NodeAccess, u32), wgpu::ShaderModule>,
    pipelines: HashMap<String, wgpu::ComputePipeline>,
}

impl KernelCache {
    pub fn new(device: &wgpu::Device, atomics: AtomicsMode) -> KernelCache {
        let layout = super::buffers::bind_group_layout(device);
        let args_layout = super::buffers::args_bind_group_layout(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mmpm pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let args_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mmpm dispatch-args pipeline layout"),
            bind_group_layouts: &[Some(&layout), Some(&args_layout)],
            immediate_size: 0,
        });
        KernelCache {
            layout,
            args_layout,
            pipeline_layout,
            args_pipeline_layout,
            atomics,
            modules: HashMap::new(),
            pipelines: HashMap::new(),
        }
    }

    pub fn pipeline(&mut self, device: &wgpu::Device, spec: &KernelSpec) -> Result<wgpu::ComputePipeline, GpuError> {
        let nodes = NodeAccess::of(spec.file, self.atomics);
        let key = spec.key(nodes);
        if let Some(p) = self.pipelines.get(&key) {
            return Ok(p.clone());
        }
        let n_slots = spec.constants.iter().find(|(n, _)| *n == "N_SLOTS").map(|&(_, v)| v as u32);
        let cap = match (spec.file, n_slots) {
            (ShaderFile::Contact, Some(n)) => slot_cap(n),
            _ => MAX_FIELDS as u32,
        };
        if let std::collections::hash_map::Entry::Vacant(slot) = self.modules.entry((spec.file, nodes, cap)) {
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            let label = format!("{} ({})", spec.file.file_name(), nodes.name());
            let desc = wgpu::ShaderModuleDescriptor {
                label: Some(&label),
                source: wgpu::ShaderSource::Wgsl(module_source_with(spec.file, nodes, cap).into()),
            };
            // SAFETY: our own kernels, not user code. Every index they form is
            // in range by construction — particle indices below n_particles,
            // node indices from stencils inside the grid (`stencil` refuses a
            // particle outside it, NaN included) or below n_nodes, table indices
            // from validated materials and fields — every loop is bounded or is
            // a compare-exchange retry that ends, and no divisor is zero (the
            // grid has nodes). naga's injected bounds checks and loop counters
            // would otherwise guard every access (lavapipe: measured in
            // docs/benchmarks.md); the driver's own robust buffer access, where
            // it has one, still applies.
            let module = unsafe { device.create_shader_module_trusted(desc, wgpu::ShaderRuntimeChecks::unchecked()) };
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(GpuError::Shader {
                    kernel: label,
                    message: e.to_string(),
                });
            }
            slot.insert(module);
        }
        let module = &self.modules[&(spec.file, nodes, cap)];
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&key),
            layout: Some(if spec.dispatch_args {
                &self.args_pipeline_layout
            } else {
                &self.pipeline_layout
            }),
            module,
            entry_point: Some(spec.entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &spec.constants,
                zero_initialize_workgroup_memory: false,
            },
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader {
                kernel: key,
                message: e.to_string(),
            });
        }
        self.pipelines.insert(key, pipeline.clone());
        Ok(pipeline)
    }

    pub fn n_pipelines(&self) -> usize {
        self.pipelines.len()
    }
}
