// p2g.wgsl: particle -> grid scatters, mirroring src/cpu/p2g.rs: `p2g` (mass,
// momentum, the contact quantities a scene reads (SCATTER_*), the internal force when
// FORCES) and `grid_forces` (internal force alone, added to the grid as is).
// One thread per particle; sums meet in `add_node` (atomics), so their order,
// and the last bits of each sum, differ from the CPU's.

// The stress a particle spreads as internal force: its own, or for a plastic
// particle the one whose in-plane mean is its cell's (cpu::stress::force_stress).
fn force_stress(p: Particle, kind: u32) -> vec4<f32> {
    if PLASTIC && kind == KIND_PLASTIC {
        let c = cell_offset(p);
        return mean_dilatation_stress(p.stress, cell_mean(load_cell(c + CELL_STRESS), load_cell(c + CELL_STRESS_VOL), 0.5 * (p.stress.x + p.stress.y)));
    }
    return p.stress;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn p2g(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi >= params.n_particles {
        return;
    }
    let p = particles[pi];
    let st = stencil(p);
    if !st.ok {
        return;
    }
    note_touched(st.base, STENCIL_N);
    let mat = tables.materials[p.material];
    let rigid = mat.kind == KIND_RIGID;
    let vol = jacobian(p.disp_grad) * p.vol0;
    // A rigid particle carries its volume as mass and moves at the field's velocity.
    var m = p.mass;
    var v = p.v;
    if rigid {
        let fv = step_params.field_velocity[p.field];
        m = p.vol0;
        v = vec2<f32>(fv.x, fv.y);
    }
    var c = p.u;
    if POSITION_VECTOR {
        c = position(p);
    }
    let s = force_stress(p, mat.kind);
    let mv = m * v;
    // -V sigma by rows: (xx, xy) and (xy, yy).
    let fx = vec2<f32>(-vol * s.x, -vol * s.z);
    let fy = vec2<f32>(-vol * s.z, -vol * s.y);
    for (var b = 0u; b < STENCIL_N; b++) {
        for (var a = 0u; a < STENCIL_N; a++) {
            let n = stencil_node(st, a, b);
            let wg = stencil_weight(st, a, b);
            let w = wg.x;
            let gx = wg.y;
            let gy = wg.z;
            let o = node_offset(n, p.field);
            let wm = w * m;
            // The CPU's lanes: w (m, m v) and gx fx + gy fy with f = -V sigma.
            add_node(o + Q_MASS, wm);
            add_node(o + Q_PX, w * mv.x);
            add_node(o + Q_PY, w * mv.y);
            if FORCES && !rigid {
                add_node(o + Q_FX, gx * fx.x + gy * fx.y);
                add_node(o + Q_FY, gx * fy.x + gy * fy.y);
            }
            if SCATTER_VOL {
                add_node(o + Q_VOL, w * vol);
            }
            if SCATTER_GRAD {
                add_node(o + Q_GX, gx * vol);
                add_node(o + Q_GY, gy * vol);
            }
            if SCATTER_CVEC {
                add_node(o + Q_CX, wm * c.x);
                add_node(o + Q_CY, wm * c.y);
            }
        }
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn grid_forces(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi >= params.n_particles {
        return;
    }
    let p = particles[pi];
    let kind = tables.materials[p.material].kind;
    if kind == KIND_RIGID {
        return;
    }
    let st = stencil(p);
    if !st.ok {
        return;
    }
    note_touched(st.base, STENCIL_N);
    let vol = jacobian(p.disp_grad) * p.vol0;
    let s = force_stress(p, kind);
    for (var b = 0u; b < STENCIL_N; b++) {
        for (var a = 0u; a < STENCIL_N; a++) {
            let n = stencil_node(st, a, b);
            let wg = stencil_weight(st, a, b);
            let gx = wg.y;
            let gy = wg.z;
            let o = node_offset(n, p.field);
            add_node(o + Q_FX, -(vol * (s.x * gx + s.z * gy)));
            add_node(o + Q_FY, -(vol * (s.z * gx + s.y * gy)));
        }
    }
}

// Each plastic particle adds its volume and volume x tr L to its cell's sums
// (cpu::p2g cell_dilatation).
@compute @workgroup_size(WORKGROUP_SIZE)
fn cell_dilatation(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi >= params.n_particles {
        return;
    }
    let p = particles[pi];
    if tables.materials[p.material].kind != KIND_PLASTIC {
        return;
    }
    let st = stencil(p);
    if !st.ok {
        return;
    }
    let l = velocity_gradient(st, p.field);
    let vol = jacobian(p.disp_grad) * p.vol0;
    let c = cell_offset(p);
    add_cell(c + CELL_DIL_VOL, vol);
    add_cell(c + CELL_DIL, vol * (l.x + l.w));
}

// Each plastic particle adds its volume and volume x in-plane mean stress to
// its cell's sums (cpu::p2g cell_stress).
@compute @workgroup_size(WORKGROUP_SIZE)
fn cell_stress(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi >= params.n_particles {
        return;
    }
    let p = particles[pi];
    if tables.materials[p.material].kind != KIND_PLASTIC {
        return;
    }
    let st = stencil(p);
    if !st.ok {
        return;
    }
    let vol = jacobian(p.disp_grad) * p.vol0;
    let c = cell_offset(p);
    add_cell(c + CELL_STRESS_VOL, vol);
    add_cell(c + CELL_STRESS, vol * 0.5 * (p.stress.x + p.stress.y));
}
