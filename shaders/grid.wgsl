// grid.wgsl: node stages, mirroring src/cpu/grid.rs: `reset_grid`,
// `update_momenta`, `grid_bc`.

// One thread per node buffer word.
@compute @workgroup_size(WORKGROUP_SIZE)
fn reset_grid(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if i >= params.n_nodes * N_FIELDS * NODE_STRIDE {
        return;
    }
    store_node(i, 0.0);
}

// One thread per (node, field): p <- p + (f + m g) dt; rigid fields move as
// prescribed (their "mass" is volume) and carry no force.
@compute @workgroup_size(WORKGROUP_SIZE)
fn update_momenta(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = thread_index(gid, nwg);
    if k >= params.n_nodes * N_FIELDS {
        return;
    }
    let f = k % N_FIELDS;
    let o = k * NODE_STRIDE;
    let m = load_node(o + Q_MASS);
    if m == 0.0 {
        return;
    }
    let fv = step_params.field_velocity[f];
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
// field and give the force that change, so the FLIP update sees the same
// acceleration the grid did.
@compute @workgroup_size(WORKGROUP_SIZE)
fn grid_bc(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let n = thread_index(gid, nwg);
    if n >= params.n_nodes {
        return;
    }
    let h = bc_mask(n);
    if !(h.x || h.y) {
        return;
    }
    let dt = step_params.dt;
    for (var f = 0u; f < N_FIELDS; f++) {
        if step_params.field_velocity[f].z != 0.0 {
            continue;
        }
        let o = node_offset(n, f);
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
