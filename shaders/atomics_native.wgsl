// atomics_native.wgsl: the node buffer as native f32 atomics (needs
// SHADER_FLOAT32_ATOMIC; a module that declares atomic<f32> does not validate
// without it, so the portable fallback is its own file, atomics_cas.wgsl).
// Scatters add with atomicAdd; node kernels read and write one (node, field)
// per thread through relaxed atomic loads and stores. The f32 tally sums
// (binding 8, `ftally`) and the mean-dilatation cell sums (binding 11,
// `cells`, model::cell) add the same way.
// The node list buffer (binding 7) is u32 atomics, as its appends and
// the slot claims need.

@group(0) @binding(11) var<storage, read_write> cells: array<atomic<f32>>;
@group(0) @binding(4) var<storage, read_write> nodes: array<atomic<f32>>;
@group(0) @binding(8) var<storage, read_write> ftally: array<atomic<f32>>;
@group(0) @binding(7) var<storage, read_write> contact_list: array<atomic<u32>>;

fn add_node(idx: u32, v: f32) {
    atomicAdd(&nodes[idx], v);
}

fn load_node(idx: u32) -> f32 {
    return atomicLoad(&nodes[idx]);
}

fn store_node(idx: u32, v: f32) {
    atomicStore(&nodes[idx], v);
}

fn add_ftally(idx: u32, v: f32) {
    atomicAdd(&ftally[idx], v);
}

fn load_ftally(idx: u32) -> f32 {
    return atomicLoad(&ftally[idx]);
}

fn store_ftally(idx: u32, v: f32) {
    atomicStore(&ftally[idx], v);
}

fn add_cell(idx: u32, v: f32) {
    atomicAdd(&cells[idx], v);
}

fn load_cell(idx: u32) -> f32 {
    return atomicLoad(&cells[idx]);
}

// The node list buffer (binding 7) word by word.
fn load_list(idx: u32) -> u32 {
    return atomicLoad(&contact_list[idx]);
}

fn store_list(idx: u32, v: u32) {
    atomicStore(&contact_list[idx], v);
}
