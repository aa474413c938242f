// stress.wgsl: `update_stress` (deformation gradient and stress from the grid
// velocity gradient over FRACTION dt, src/cpu/stress.rs; the laws are in
// materials.wgsl). One thread per particle.

@compute @workgroup_size(WORKGROUP_SIZE)
fn update_stress(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi >= params.n_particles {
        return;
    }
    let p = particles[pi];
    let mat = tables.materials[p.material];
    if mat.kind == KIND_RIGID {
        return;
    }
    let st = stencil(p);
    if !st.ok {
        return;
    }
    var l = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    for (var b = 0u; b < STENCIL_N; b++) {
        for (var a = 0u; a < STENCIL_N; a++) {
            let n = stencil_node(st, a, b);
            let wg = stencil_weight(st, a, b);
            let gx = wg.y;
            let gy = wg.z;
            let o = node_offset(n, p.field);
            let v = node_velocity(load_node(o + Q_MASS), load_node(o + Q_PX), load_node(o + Q_PY), n);
            l.x += v.x * gx;
            l.y += v.x * gy;
            l.z += v.y * gx;
            l.w += v.y * gy;
        }
    }
    let nh = advance_disp_grad(p.disp_grad, l, step_params.dt * FRACTION);
    particles[pi].disp_grad = nh;
    particles[pi].stress = stress(mat, nh);
}
