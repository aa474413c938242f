// atomics_cas.wgsl: the portable fallback for adapters without float atomics
// (GL, older Vulkan drivers). The node buffer holds f32 bits in u32 atomics;
// an add is a compare-exchange loop on the bit pattern. So are the f32 tally
// sums (binding 8, `ftally`) and the mean-dilatation cell sums (binding 11,
// `cells`).
// The node list buffer (binding 7) is u32 atomics, as its appends and
// the slot claims need.

@group(0) @binding(11) var<storage, read_write> cells: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> nodes: array<atomic<u32>>;
@group(0) @binding(8) var<storage, read_write> ftally: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read_write> contact_list: array<atomic<u32>>;

fn add_node(idx: u32, v: f32) {
    var old = atomicLoad(&nodes[idx]);
    loop {
        let new_bits = bitcast<u32>(bitcast<f32>(old) + v);
        let r = atomicCompareExchangeWeak(&nodes[idx], old, new_bits);
        if r.exchanged {
            break;
        }
        old = r.old_value;
    }
}

fn add_ftally(idx: u32, v: f32) {
    var old = atomicLoad(&ftally[idx]);
    loop {
        let new_bits = bitcast<u32>(bitcast<f32>(old) + v);
        let r = atomicCompareExchangeWeak(&ftally[idx], old, new_bits);
        if r.exchanged {
            break;
        }
        old = r.old_value;
    }
}

fn load_node(idx: u32) -> f32 {
    return bitcast<f32>(atomicLoad(&nodes[idx]));
}

fn store_node(idx: u32, v: f32) {
    atomicStore(&nodes[idx], bitcast<u32>(v));
}

fn load_ftally(idx: u32) -> f32 {
    return bitcast<f32>(atomicLoad(&ftally[idx]));
}

fn store_ftally(idx: u32, v: f32) {
    atomicStore(&ftally[idx], bitcast<u32>(v));
}

fn add_cell(idx: u32, v: f32) {
    var old = atomicLoad(&cells[idx]);
    loop {
        let new_bits = bitcast<u32>(bitcast<f32>(old) + v);
        let r = atomicCompareExchangeWeak(&cells[idx], old, new_bits);
        if r.exchanged {
            break;
        }
        old = r.old_value;
    }
}

fn load_cell(idx: u32) -> f32 {
    return bitcast<f32>(atomicLoad(&cells[idx]));
}

// The node list buffer (binding 7) word by word.
fn load_list(idx: u32) -> u32 {
    return atomicLoad(&contact_list[idx]);
}

fn store_list(idx: u32, v: u32) {
    atomicStore(&contact_list[idx], v);
}
