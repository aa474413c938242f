//! Device buffers of one solver, their bind group, and readbacks.
//!
//! Bindings (group 0), shared by every kernel (shaders/common.wgsl):
//! 0 `Params` (uniform), 1 `StepParams` (uniform), 2 `Tables` (uniform),
//! 3 particles, 4 nodes, 5 status, 6 tally, 7 node list (the touched and swept
//! boxes of nodes, the contact node list, the sparse slot tags, the particle
//! bins), 8 f32 tally, 9 rigid surfaces (read only), 10 plastic states, 11
//! cell sums (storage), 12 the contact pass (uniform), 13 the kept particle
//! displacements of USL+ and USAVG+ (storage; one unused entry otherwise).
//! Group 1, bound only by `contact_args` and `region_args`: 0 the indirect
//! dispatch arguments of the compacted contact pass and of the node kernels
//! over the swept box (a buffer cannot be storage and INDIRECT in one
//! dispatch, so it stays out of group 0). Ten storage buffers per kernel,
//! eleven for `contact_args` and `region_args`
//! (gpu::context::STORAGE_BUFFERS_NEEDED): the slot tags share the node list
//! buffer rather than take another.

use super::GpuError;
use crate::model::{MaterialGpu, Model, NodeSlots, PairLaw, Params, Particle, PlasticState, StepConfig, StepParams, MAX_FIELDS, MAX_MATERIALS};
use crate::model::{RigidGeometry, RigidSurface, KEPT_POSITION_BYTES, MAX_RIGID_SURFACES};
use crate::step::ContactPass;
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// Material table and group-pair contact laws. Mirrors `struct Tables` in
/// shaders/common.wgsl: `law(a, b) = laws[a n_groups + b]`; a `PairLaw` is 48
/// bytes, a multiple of the 16 that uniform array strides need (3.25 KiB in
/// all, within GL's 16 KiB uniform block minimum).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct TablesGpu {
    pub materials: [MaterialGpu; MAX_MATERIALS],
    pub laws: [PairLaw; MAX_FIELDS * MAX_FIELDS],
}

impl TablesGpu {
    pub fn new(model: &Model) -> TablesGpu {
        let mut t = TablesGpu::zeroed();
        for (i, m) in model.materials.iter().enumerate().take(MAX_MATERIALS) {
            t.materials[i] = *m;
        }
        for (k, l) in model.laws.iter().enumerate().take(MAX_FIELDS * MAX_FIELDS) {
            t.laws[k] = *l;
        }
        t
    }
}

/// The rigid surfaces as geometry.wgsl reads them (binding 9): the table,
/// then the polygons' vertices (`struct Geometry`).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct GeometryGpu {
    pub surfaces: [RigidSurface; MAX_RIGID_SURFACES],
    pub n_surfaces: u32,
    pub _pad: u32,
}

impl GeometryGpu {
    /// The whole buffer: the table and the vertices after it (one, unused,
    /// where there are none: a binding cannot be empty).
    pub fn bytes(g: &RigidGeometry) -> Vec<u8> {
        let mut t = GeometryGpu::zeroed();
        for (k, s) in g.surfaces.iter().enumerate().take(MAX_RIGID_SURFACES) {
            t.surfaces[k] = *s;
        }
        t.n_surfaces = g.surfaces.len().min(MAX_RIGID_SURFACES) as u32;
        let mut out = bytemuck::bytes_of(&t).to_vec();
        let none = [[0.0f32; 2]];
        out.extend_from_slice(bytemuck::cast_slice(if g.vertices.is_empty() { &none[..] } else { &g.vertices[..] }));
        out
    }
}

/// Words in the tally buffer: contact nodes, no-normal nodes, low-mass nodes,
/// the largest penetration as f32 bits, the reaction (x, y) per field group as
/// f32 bits, then the interface fallback nodes, the interface nodes past
/// `INTERFACE_THIN_SCALE`, the largest interface area scale as f32 bits and
/// the nodes whose fields overflowed their slots (`claim_slots`).
/// (`TALLY_*` in the WGSL prelude, gpu::prelude.)
pub const TALLY_WORDS: usize = 8 + 2 * MAX_FIELDS;
pub const TALLY_CONTACT: usize = 0;
pub const TALLY_NO_NORMAL: usize = 1;
pub const TALLY_LOW_MASS: usize = 2;
pub const TALLY_MAX_PENETRATION: usize = 3;
pub const TALLY_REACTION: usize = 4;
pub const TALLY_INTERFACE_FALLBACK: usize = TALLY_REACTION + 2 * MAX_FIELDS;
pub const TALLY_INTERFACE_THIN: usize = TALLY_INTERFACE_FALLBACK + 1;
pub const TALLY_INTERFACE_MAX_SCALE: usize = TALLY_INTERFACE_FALLBACK + 2;
pub const TALLY_SLOT_OVERFLOW: usize = TALLY_INTERFACE_FALLBACK + 3;
/// The f32 tally buffer: [0] the friction work, [1] the interface energy (the
/// first `FTALLY_TALLY_WORDS`, read and emptied with the tally); then per pair
/// of groups (a·ng + b) this step's interface areas (A_c and gradient area,
/// from FTALLY_AREA_NOW, emptied before each first contact pass) and the
/// areas at bonding (from FTALLY_AREA_BOND, kept). (`FTALLY_*` in the WGSL prelude.)
pub const FTALLY_TALLY_WORDS: usize = 4;
pub const FTALLY_FRICTION_WORK: usize = 0;
pub const FTALLY_INTERFACE_ENERGY: usize = 1;
pub const FTALLY_AREA_NOW: usize = FTALLY_TALLY_WORDS;
pub const FTALLY_AREA_BOND: usize = FTALLY_AREA_NOW + 2 * MAX_FIELDS * MAX_FIELDS;
pub const FTALLY_WORDS: usize = FTALLY_AREA_BOND + MAX_FIELDS * MAX_FIELDS;
/// Node list buffer (binding 7): [LIST_COUNTER] the append counter of the
/// contact list, [LIST_LEN] the length of the last list, the two boxes of nodes
/// from REGION_TOUCHED and REGION_SWEPT, then the contact list's node indices
/// from LIST_NODES (contact mode only), the slot tags from [`tags_start`]
/// (sparse layout only) and the particle bins from [`bins_head`].
pub const LIST_COUNTER: usize = 0;
pub const LIST_LEN: usize = 1;
/// The box of nodes the scatters touched since the last reset: i0, i1, j0, j1
/// (grid indices with the ghost layer, half-open), grown by atomicMin/Max
/// (`note_touched` in shaders/common.wgsl); [`EMPTY_BOX`] after a reset.
pub const REGION_TOUCHED: usize = 2;
/// The box the node kernels sweep, as `region_args` last froze it from
/// REGION_TOUCHED, in the same layout.
pub const REGION_SWEPT: usize = 6;
pub const LIST_NODES: usize = 10;
/// In the sparse layout, the slot tags follow the contact list (sparse
/// implies contact): `model::NodeSlots::words(n_slots)` a node from this word
/// (`tag_word` in shaders/common.wgsl).
pub fn tags_start(n_nodes: usize) -> usize {
    LIST_NODES + n_nodes
}
/// Words of the slot tags: none in the dense layout.
pub fn tag_words(config: &StepConfig, n_nodes: usize) -> usize {
    if config.sparse {
        n_nodes * NodeSlots::words(config.n_slots as usize)
    } else {
        0
    }
}
/// With regression normals, the particle bins follow the tags
/// (shaders/regression.wgsl): `n_nodes` heads from this word, then one word
/// per particle.
pub fn bins_head(n_nodes: usize, tag_words: usize) -> usize {
    tags_start(n_nodes) + tag_words
}
/// A box holding no node (i0 > i1, j0 > j1): what atomicMin/Max grow from.
pub const EMPTY_BOX: [u32; 4] = [u32::MAX, 0, u32::MAX, 0];
/// Indirect dispatch arguments (x, y, z, pad) in the `dispatch_args` buffer,
/// as word offsets: the compacted `contact_correct` (written by
/// `contact_args`), then the node kernels over the swept box, one thread per
/// node word, per (node, slot) and per node (written by `region_args`).
pub const DISPATCH_CONTACT: usize = 0;
pub const DISPATCH_WORDS: usize = 4;
pub const DISPATCH_SLOTS: usize = 8;
pub const DISPATCH_NODES: usize = 12;
pub const DISPATCH_ARGS_WORDS: usize = 16;
/// The indirect dispatch arguments before any list or box is frozen: no workgroups.
pub const NO_DISPATCH: [u32; 4] = [0, 1, 1, 0];
/// Bytes of the `contact_pass` uniform (binding 12): the pass number
/// (step::ContactPass) and padding to a uniform's 16 bytes.
pub const CONTACT_PASS_BYTES: u64 = 16;
/// Words in the status buffer: [0] first faulty particle (or u32::MAX).
pub const STATUS_WORDS: usize = 4;
pub const NO_FAULT: u32 = u32::MAX;

pub struct GpuBuffers {
    pub params: wgpu::Buffer,
    pub step: wgpu::Buffer,
    pub tables: wgpu::Buffer,
    pub particles: wgpu::Buffer,
    pub nodes: wgpu::Buffer,
    pub status: wgpu::Buffer,
    pub tally: wgpu::Buffer,
    /// The node list buffer: the touched and swept boxes, the contact node
    /// list (contact mode; the header alone otherwise), the slot tags (sparse
    /// layout) and the particle bins (`StepConfig::bins`).
    pub contact_list: wgpu::Buffer,
    pub ftally: wgpu::Buffer,
    pub geometry: wgpu::Buffer,
    /// model::PlasticState per particle (binding 10), one unused entry in
    /// scenes without a plastic material.
    pub plastic: wgpu::Buffer,
    /// The mean-dilatation sums (binding 11, model::cell), one unused word
    /// without a plastic material.
    pub cells: wgpu::Buffer,
    /// Indirect dispatch arguments of the compacted `contact_correct` and of
    /// the node kernels over the swept box (DISPATCH_*).
    pub dispatch_args: wgpu::Buffer,
    /// The contact pass now running (binding 12), copied from `pass_values`
    /// before each `contact_correct` dispatch, so that the three passes share
    /// one pipeline instead of one each (lavapipe compiles the kernel at its
    /// first dispatch, then about 4 s a pass; docs/benchmarks.md).
    pub contact_pass: wgpu::Buffer,
    /// `CONTACT_PASS_BYTES` per pass number 1, 2, 3, the copies' source.
    pub pass_values: wgpu::Buffer,
    pub layout: wgpu::BindGroupLayout,
    pub bind_group: wgpu::BindGroup,
    /// Group 1 of `contact_args`: `dispatch_args` as storage.
    pub args_bind_group: wgpu::BindGroup,
    pub n_particles: usize,
    /// f32 words in the node buffer.
    pub node_words: usize,
    /// u32 words of slot tags in the node list buffer, from `tags_start`.
    pub tag_words: usize,
}

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: false },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn read_only_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    let mut e = storage_entry(binding);
    e.ty = wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only: true },
        has_dynamic_offset: false,
        min_binding_size: None,
    };
    e
}

/// The bind group layout every kernel uses (group 0).
pub fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("mmpm bindings"),
        entries: &[
            uniform_entry(0),
            uniform_entry(1),
            uniform_entry(2),
            storage_entry(3),
            storage_entry(4),
            storage_entry(5),
            storage_entry(6),
            storage_entry(7),
            storage_entry(8),
            read_only_entry(9),
            storage_entry(10),
            storage_entry(11),
            uniform_entry(12),
            storage_entry(13),
        ],
    })
}

/// Group 1 of `contact_args` alone: the indirect dispatch arguments.
pub fn args_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("mmpm dispatch args"),
        entries: &[storage_entry(0)],
    })
}

impl GpuBuffers {
    pub fn new(
        device: &wgpu::Device,
        limits: &wgpu::Limits,
        layout: &wgpu::BindGroupLayout,
        args_layout: &wgpu::BindGroupLayout,
        model: &Model,
    ) -> Result<GpuBuffers, GpuError> {
        let (groups, slots) = (model.config.n_groups as usize, model.config.n_slots as usize);
        if model.materials.len() > MAX_MATERIALS || groups > MAX_FIELDS || slots > MAX_FIELDS {
            return Err(GpuError::Unsupported(format!(
                "{} materials, {groups} field groups and {slots} field slots a node: the kernels' tables hold {MAX_MATERIALS}, {MAX_FIELDS} and {MAX_FIELDS}",
                model.materials.len(),
            )));
        }
        let n_nodes = model.n_nodes();
        let node_words = n_nodes * slots * model.config.node_stride();
        let tag_words = tag_words(&model.config, n_nodes);
        let c = &model.config;
        let list_words = if c.contact.is_some() && c.bins() {
            bins_head(n_nodes, tag_words) + n_nodes + model.particles.len()
        } else if c.contact.is_some() || c.sparse {
            tags_start(n_nodes) + tag_words
        } else {
            LIST_NODES
        };
        let sizes = [
            ("particle", model.particles.len() * std::mem::size_of::<Particle>()),
            ("node", node_words * 4),
            ("node list", list_words * 4),
            (
                "plastic state",
                model.particles.len() * std::mem::size_of::<PlasticState>() * model.has_plastic() as usize,
            ),
            ("cell", model.cell_words() * 4),
        ];
        for (what, bytes) in sizes {
            let max = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
            if bytes as u64 > max {
                return Err(GpuError::Unsupported(format!(
                    "the {what} buffer needs {bytes} bytes, more than the adapter binds in one storage buffer ({max} bytes): use a coarser grid or fewer particles"
                )));
            }
        }
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let uniform = wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST;
        let init = |label: &str, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let params = init("params", bytemuck::bytes_of(&model.params), uniform);
        let step = init("step params", bytemuck::bytes_of(&model.step_params(0.0)), uniform);
        let tables = init("tables", bytemuck::bytes_of(&TablesGpu::new(model)), uniform);
        let particles = init("particles", bytemuck::cast_slice(&model.particles), storage);
        let nodes = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("nodes"),
            size: (node_words.max(1) * 4) as u64,
            usage: storage,
            mapped_at_creation: false,
        });
        let status = init("status", bytemuck::cast_slice(&[NO_FAULT; STATUS_WORDS]), storage);
        let tally = init("tally", bytemuck::cast_slice(&[0u32; TALLY_WORDS]), storage);
        let mut list = vec![0u32; list_words];
        list[REGION_TOUCHED..REGION_TOUCHED + 4].copy_from_slice(&EMPTY_BOX);
        list[REGION_SWEPT..REGION_SWEPT + 4].copy_from_slice(&EMPTY_BOX);
        let contact_list = init("node list", bytemuck::cast_slice(&list), storage);
        let ftally = init("f32 tally", bytemuck::cast_slice(&[0u32; FTALLY_WORDS]), storage);
        let geometry = init("rigid surfaces", &GeometryGpu::bytes(&model.geometry), storage);
        let initial_plastic = model.initial_plastic();
        let plastic = init(
            "plastic state",
            bytemuck::cast_slice(if initial_plastic.is_empty() { &[[0.0f32; 4]] } else { &initial_plastic[..] }),
            storage,
        );
        let cells = init("cells", bytemuck::cast_slice(&vec![0.0f32; model.cell_words().max(1)]), storage);
        // Written by keep_positions before it is read: no upload.
        let kept = if model.config.keeps_positions() { model.particles.len() } else { 0 };
        let kept_positions = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("kept positions"),
            size: (kept.max(1) * KEPT_POSITION_BYTES) as u64,
            usage: storage,
            mapped_at_creation: false,
        });
        let dispatch_args = init(
            "dispatch args",
            bytemuck::cast_slice(&NO_DISPATCH.repeat(DISPATCH_ARGS_WORDS / 4)),
            storage | wgpu::BufferUsages::INDIRECT,
        );
        let contact_pass = init("contact pass", &[0u8; CONTACT_PASS_BYTES as usize], uniform);
        let words: Vec<u32> = [ContactPass::PostExtrapolation, ContactPass::PostUpdate, ContactPass::Reextrapolation]
            .iter()
            .flat_map(|&p| [p as u32, 0, 0, 0])
            .collect();
        let pass_values = init("contact pass values", bytemuck::cast_slice(&words), wgpu::BufferUsages::COPY_SRC);
        fn entry(binding: u32, b: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
            wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            }
        }
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mmpm bind group"),
            layout,
            entries: &[
                entry(0, &params),
                entry(1, &step),
                entry(2, &tables),
                entry(3, &particles),
                entry(4, &nodes),
                entry(5, &status),
                entry(6, &tally),
                entry(7, &contact_list),
                entry(8, &ftally),
                entry(9, &geometry),
                entry(10, &plastic),
                entry(11, &cells),
                entry(12, &contact_pass),
                entry(13, &kept_positions),
            ],
        });
        let args_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mmpm dispatch args"),
            layout: args_layout,
            entries: &[entry(0, &dispatch_args)],
        });
        Ok(GpuBuffers {
            params,
            step,
            tables,
            particles,
            nodes,
            status,
            tally,
            contact_list,
            ftally,
            geometry,
            plastic,
            cells,
            dispatch_args,
            contact_pass,
            pass_values,
            layout: layout.clone(),
            bind_group,
            args_bind_group,
            n_particles: model.particles.len(),
            node_words,
            tag_words,
        })
    }

    pub fn write_step(&self, queue: &wgpu::Queue, sp: &StepParams) {
        queue.write_buffer(&self.step, 0, bytemuck::bytes_of(sp));
    }

    /// Encode the copy that makes `pass` the one `contact_correct` runs next.
    pub fn set_contact_pass(&self, encoder: &mut wgpu::CommandEncoder, pass: ContactPass) {
        let from = (pass as u64 - ContactPass::PostExtrapolation as u64) * CONTACT_PASS_BYTES;
        encoder.copy_buffer_to_buffer(&self.pass_values, from, &self.contact_pass, 0, CONTACT_PASS_BYTES);
    }

    pub fn write_params(&self, queue: &wgpu::Queue, p: &Params) {
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(p));
    }
}

/// Copy `size` bytes of `src` into a fresh staging buffer, wait, and return them.
pub fn read_buffer(device: &wgpu::Device, queue: &wgpu::Queue, src: &wgpu::Buffer, size: u64) -> Result<Vec<u8>, GpuError> {
    read_buffers(device, queue, &[(src, size)]).map(|mut v| v.remove(0))
}

/// Several readbacks with one submit and one wait.
pub fn read_buffers(device: &wgpu::Device, queue: &wgpu::Queue, srcs: &[(&wgpu::Buffer, u64)]) -> Result<Vec<Vec<u8>>, GpuError> {
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
    let staging: Vec<wgpu::Buffer> = srcs
        .iter()
        .map(|(src, size)| {
            let size = size.div_ceil(4) * 4;
            let b = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("staging"),
                size: size.max(4),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            if size > 0 {
                encoder.copy_buffer_to_buffer(src, 0, &b, 0, size);
            }
            b
        })
        .collect();
    queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    for (i, b) in staging.iter().enumerate() {
        let tx = tx.clone();
        b.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send((i, r));
        });
    }
    drop(tx);
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Device(format!("waiting for the GPU: {e}")))?;
    for _ in 0..staging.len() {
        match rx.recv() {
            Ok((_, Ok(()))) => {}
            Ok((i, Err(e))) => return Err(GpuError::Device(format!("mapping readback buffer {i}: {e}"))),
            Err(_) => return Err(GpuError::Device("a readback never completed".into())),
        }
    }
    let mut out = Vec::with_capacity(staging.len());
    for (b, (_, size)) in staging.iter().zip(srcs) {
        let bytes = {
            let view = b
                .slice(..)
                .get_mapped_range()
                .map_err(|e| GpuError::Device(format!("reading a mapped buffer: {e}")))?;
            view[..*size as usize].to_vec()
        };
        b.unmap();
        out.push(bytes);
    }
    Ok(out)
}
