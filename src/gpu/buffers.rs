//! Device buffers of one solver, their bind group, and readbacks.
//!
//! Bindings (group 0), shared by every kernel (shaders/common.wgsl):
//! 0 `Params` (uniform), 1 `StepParams` (uniform), 2 `Tables` (uniform),
//! 3 particles, 4 nodes, 5 status, 6 tally (storage). Four storage buffers per
//! kernel: within the minimum GL ES 3.1 allows.

use super::GpuError;
use crate::model::{MaterialGpu, Model, Params, Particle, StepParams, MAX_FIELDS, MAX_MATERIALS};
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// Material table and field-pair contact laws. Mirrors `struct Tables` in
/// shaders/common.wgsl: laws are packed four to a 16-byte row, as uniform
/// arrays need, `law(a, b) = laws[k / 4][k % 4]` with `k = a n_fields + b`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct TablesGpu {
    pub materials: [MaterialGpu; MAX_MATERIALS],
    pub laws: [[u32; 4]; MAX_FIELDS * MAX_FIELDS / 4],
}

impl TablesGpu {
    pub fn new(model: &Model) -> TablesGpu {
        let mut t = TablesGpu::zeroed();
        for (i, m) in model.materials.iter().enumerate().take(MAX_MATERIALS) {
            t.materials[i] = *m;
        }
        for (k, l) in model.laws.iter().enumerate().take(MAX_FIELDS * MAX_FIELDS) {
            t.laws[k / 4][k % 4] = *l;
        }
        t
    }
}

/// Words in the tally buffer: contact nodes, no-normal nodes, reaction (x, y)
/// per field as f32 bits.
pub const TALLY_WORDS: usize = 2 + 2 * MAX_FIELDS;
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
    pub layout: wgpu::BindGroupLayout,
    pub bind_group: wgpu::BindGroup,
    pub n_particles: usize,
    /// f32 words in the node buffer.
    pub node_words: usize,
}

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
        count: None,
    }
}

fn storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Storage { read_only: false }, has_dynamic_offset: false, min_binding_size: None },
        count: None,
    }
}

/// The one bind group layout every kernel uses.
pub fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("mmpm bindings"),
        entries: &[uniform_entry(0), uniform_entry(1), uniform_entry(2), storage_entry(3), storage_entry(4), storage_entry(5), storage_entry(6)],
    })
}

impl GpuBuffers {
    pub fn new(device: &wgpu::Device, limits: &wgpu::Limits, layout: &wgpu::BindGroupLayout, model: &Model) -> Result<GpuBuffers, GpuError> {
        if model.materials.len() > MAX_MATERIALS || model.fields.len() > MAX_FIELDS {
            return Err(GpuError::Unsupported(format!(
                "{} materials and {} fields: the kernels' tables hold {MAX_MATERIALS} and {MAX_FIELDS}",
                model.materials.len(),
                model.fields.len()
            )));
        }
        let node_words = model.n_nodes() * model.fields.len() * model.config.node_stride();
        let sizes = [("particle", model.particles.len() * std::mem::size_of::<Particle>()), ("node", node_words * 4)];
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
        let init = |label: &str, contents: &[u8], usage| device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage });
        let params = init("params", bytemuck::bytes_of(&model.params), uniform);
        let step = init("step params", bytemuck::bytes_of(&model.step_params(0.0)), uniform);
        let tables = init("tables", bytemuck::bytes_of(&TablesGpu::new(model)), uniform);
        let particles = init("particles", bytemuck::cast_slice(&model.particles), storage);
        let nodes = device.create_buffer(&wgpu::BufferDescriptor { label: Some("nodes"), size: (node_words.max(1) * 4) as u64, usage: storage, mapped_at_creation: false });
        let status = init("status", bytemuck::cast_slice(&[NO_FAULT; STATUS_WORDS]), storage);
        let tally = init("tally", bytemuck::cast_slice(&[0u32; TALLY_WORDS]), storage);
        fn entry(binding: u32, b: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
            wgpu::BindGroupEntry { binding, resource: b.as_entire_binding() }
        }
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mmpm bind group"),
            layout,
            entries: &[entry(0, &params), entry(1, &step), entry(2, &tables), entry(3, &particles), entry(4, &nodes), entry(5, &status), entry(6, &tally)],
        });
        Ok(GpuBuffers { params, step, tables, particles, nodes, status, tally, layout: layout.clone(), bind_group, n_particles: model.particles.len(), node_words })
    }

    pub fn write_step(&self, queue: &wgpu::Queue, sp: &StepParams) {
        queue.write_buffer(&self.step, 0, bytemuck::bytes_of(sp));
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
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Device(format!("waiting for the GPU: {e}")))?;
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
            let view = b.slice(..).get_mapped_range().map_err(|e| GpuError::Device(format!("reading a mapped buffer: {e}")))?;
            view[..*size as usize].to_vec()
        };
        b.unmap();
        out.push(bytes);
    }
    Ok(out)
}
