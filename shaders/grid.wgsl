// grid.wgsl: node stages, mirroring src/cpu/grid.rs: `reset_grid`,
// `update_momenta`, `grid_bc`; and `region_args`, which sizes them to the box
// of nodes the scatters touched (cpu::grid::Region).
//
// With REGION (adapters with indirect dispatch) the node kernels run over the
// swept box (`node_sweep`), dispatched indirectly with the arguments
// `region_args` wrote from it; every node outside the box is zero, so the
// result is that of the whole grid. Without REGION they run over the whole grid.

// One thread, before a node kernel that follows a scatter: freeze the touched
// box into the swept one and write the dispatches over it, per node word, per
// (node, slot) and per node. With RESET (before `reset_grid`) also empty the
// touched box: the next scatters grow it from nothing, and the reset clears the
// box the previous ones touched.
@compute @workgroup_size(1)
fn region_args() {
    let b = load_box(REGION_TOUCHED);
    store_box(REGION_SWEPT, b);
    if RESET {
        store_box(REGION_TOUCHED, vec4<u32>(BOX_EMPTY_LO, BOX_EMPTY_HI, BOX_EMPTY_LO, BOX_EMPTY_HI));
    }
    var nodes = 0u;
    var rows = 0u;
    if !box_is_empty(b) {
        rows = b.w - b.z;
        nodes = (b.y - b.x) * rows;
    }
    let chunks = ((b.y - b.x) * N_SLOTS * NODE_STRIDE + RESET_WORDS - 1u) / RESET_WORDS;
    write_dispatch(DISPATCH_WORDS, rows * chunks);
    write_dispatch(DISPATCH_SLOTS, nodes * N_SLOTS);
    write_dispatch(DISPATCH_NODES, nodes);
}

// One thread per RESET_WORDS consecutive words of the node buffer (of each row
// of the swept box with REGION): fewer threads to find their place in the box.
// With SPARSE, the thread holding a node's first word also empties its tags:
// the box swept covers every node claimed since the last reset (claims and
// scatters use the same stencils).
@compute @workgroup_size(WORKGROUP_SIZE)
fn reset_grid(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = thread_index(gid, nwg);
    let len = N_SLOTS * NODE_STRIDE;
    var first = k * RESET_WORDS;
    var end = params.n_nodes * len;
    if REGION {
        let b = load_box(REGION_SWEPT);
        if box_is_empty(b) {
            return;
        }
        let row_words = (b.y - b.x) * len;
        let chunks = (row_words + RESET_WORDS - 1u) / RESET_WORDS;
        let r = k / chunks;
        if r >= b.w - b.z {
            return;
        }
        let row = ((b.z + r) * params.nodes_x + b.x) * len;
        first = row + (k - r * chunks) * RESET_WORDS;
        end = row + row_words;
    }
    let last = min(first + RESET_WORDS, end);
    for (var i = first; i < last; i++) {
        store_node(i, 0.0);
    }
    // The tags of the nodes whose first word this thread cleared (found once,
    // not by a remainder at every word).
    if SPARSE {
        for (var n = (first + len - 1u) / len; n * len < last; n++) {
            for (var s = 0u; s <= N_SLOTS; s++) {
                store_list(tag_word(n, s), 0u);
            }
        }
    }
}

// One thread per (node, slot): p <- p + (f + m g) dt; rigid fields move as
// prescribed (their "mass" is volume) and carry no force.
@compute @workgroup_size(WORKGROUP_SIZE)
fn update_momenta(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let w = node_sweep(thread_index(gid, nwg), N_SLOTS);
    if !w.ok {
        return;
    }
    let k = w.index;
    let o = k * NODE_STRIDE;
    let m = load_node(o + Q_MASS);
    if m == 0.0 {
        return;
    }
    // A slot with mass holds a field: its tag is set.
    let fv = step_params.field_velocity[slot_group(k / N_SLOTS, k % N_SLOTS)];
    if fv.z != 0.0 {
        store_node(o + Q_PX, m * fv.x);
        store_node(o + Q_PY, m * fv.y);
        store_node(o + Q_FX, 0.0);
        store_node(o + Q_FY, 0.0);
        return;
    }
    let dt = step_params.dt;
    let fx = load_node(o + Q_FX) + m * step_params.gravity_x;
    let fy = load_node(o + Q_FY) + m * step_params.gravity_y;
    store_node(o + Q_FX, fx);
    store_node(o + Q_FY, fy);
    store_node(o + Q_PX, load_node(o + Q_PX) + fx * dt);
    store_node(o + Q_PY, load_node(o + Q_PY) + fy * dt);
}

// One thread per node: zero the held momentum components of every deformable
// slot and give the force that change, so the FLIP update sees the same
// acceleration the grid did.
@compute @workgroup_size(WORKGROUP_SIZE)
fn grid_bc(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let w = node_sweep(thread_index(gid, nwg), 1u);
    if !w.ok {
        return;
    }
    let n = w.index;
    let h = bc_mask(n);
    if !(h.x || h.y) {
        return;
    }
    let dt = step_params.dt;
    for (var s = 0u; s < N_SLOTS; s++) {
        if slot_rigid(n, s) {
            continue;
        }
        let o = node_offset(n, s);
        if h.x {
            store_node(o + Q_FX, load_node(o + Q_FX) - load_node(o + Q_PX) / dt);
            store_node(o + Q_PX, 0.0);
        }
        if h.y {
            store_node(o + Q_FY, load_node(o + Q_FY) - load_node(o + Q_PY) / dt);
            store_node(o + Q_PY, 0.0);
        }
    }
}
