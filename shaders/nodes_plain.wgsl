// nodes_plain.wgsl: the node buffer as plain f32, for the files whose kernels
// never add into it from several threads at once (gpu::kernels::ShaderFile::scatters):
// the gathers read it, the node kernels read and write their own words. Plain
// loads and stores need no atomic instruction (which lavapipe scalarises) and
// no float atomics. No f32 tallies here: a kernel that adds to them scatters.
// The mean-dilatation cell sums (binding 11) are read here, added to in p2g.wgsl.
// The node list buffer (binding 7) is plain u32 here too: these kernels only
// load and store its boxes and slot tags.

@group(0) @binding(11) var<storage, read_write> cells: array<f32>;
@group(0) @binding(4) var<storage, read_write> nodes: array<f32>;
@group(0) @binding(7) var<storage, read_write> contact_list: array<u32>;

fn load_node(idx: u32) -> f32 {
    return nodes[idx];
}

fn store_node(idx: u32, v: f32) {
    nodes[idx] = v;
}

fn load_cell(idx: u32) -> f32 {
    return cells[idx];
}

// The node list buffer (binding 7) word by word: the boxes, the slot tags.
fn load_list(idx: u32) -> u32 {
    return contact_list[idx];
}

fn store_list(idx: u32, v: u32) {
    contact_list[idx] = v;
}
