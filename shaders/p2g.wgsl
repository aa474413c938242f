// p2g.wgsl: particle -> grid scatters, mirroring src/cpu/p2g.rs: `p2g` (mass,
// momentum, the contact quantities a scene reads (SCATTER_*), the internal force when
// FORCES) and `grid_forces` (internal force alone, added to the grid as is).
// One thread per particle; sums meet in `add_node` (atomics), so their order,
// and the last bits of each sum, differ from the CPU's. Also `claim_slots`
// (its CPU twin is in src/cpu/grid.rs), here because it needs the atomic
// node list buffer. A particle adds nothing to a node where its field has no
// slot (`field_slot`: the node overflowed).

// Grow the touched box to hold an n × n stencil from grid index `base`
// (cpu::grid::Region::add). The box only grows between resets, so a word that
// already holds the value needs no read-modify-write: one load each, and an
// atomic only while the box is still growing (few per P2G), not one per thread.
fn note_touched(base: vec2<u32>, n: u32) {
    let t = REGION_TOUCHED;
    if base.x < atomicLoad(&contact_list[t]) {
        atomicMin(&contact_list[t], base.x);
    }
    if base.x + n > atomicLoad(&contact_list[t + 1u]) {
        atomicMax(&contact_list[t + 1u], base.x + n);
    }
    if base.y < atomicLoad(&contact_list[t + 2u]) {
        atomicMin(&contact_list[t + 2u], base.y);
    }
    if base.y + n > atomicLoad(&contact_list[t + 3u]) {
        atomicMax(&contact_list[t + 3u], base.y + n);
    }
}

// Insert `tag` into node n's slots (cpu::grid::claim_slots): an atomic-max
// cascade that carries the smaller of each slot's tag and ours on, so a node
// keeps its highest tags (lowest fields) in descending order whatever the
// order of arrival. A tag pushed past the last slot marks the node overflowed,
// counted once.
fn claim_slot(n: u32, tag: u32) {
    var t = tag;
    for (var s = 0u; s < N_SLOTS; s++) {
        // Most particles find their field there already: a load, not an RMW.
        let seen = atomicLoad(&contact_list[tag_word(n, s)]);
        if seen == t {
            t = 0u;
            break;
        }
        if seen > t {
            continue;
        }
        let old = atomicMax(&contact_list[tag_word(n, s)], t);
        if old == t || old == 0u {
            t = 0u;
            break;
        }
        t = min(old, t);
    }
    if t != 0u {
        if atomicMax(&contact_list[tag_word(n, N_SLOTS)], 1u) == 0u {
            atomicAdd(&tally[TALLY_SLOT_OVERFLOW], 1u);
        }
    }
}

// One thread per particle (rigid ones too): claim a slot for its field at
// every node of the stencil P2G scatters it to.
@compute @workgroup_size(WORKGROUP_SIZE)
fn claim_slots(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi >= params.n_particles {
        return;
    }
    let p = particles[pi];
    let st = stencil(p);
    if !st.ok {
        return;
    }
    let tag = slot_tag(p.field, particle_group(p));
    for (var b = 0u; b < STENCIL_N; b++) {
        for (var a = 0u; a < STENCIL_N; a++) {
            claim_slot(stencil_node(st, a, b), tag);
        }
    }
}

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
    let group = particle_group(p);
    var m = p.mass;
    var v = p.v;
    if rigid {
        let fv = step_params.field_velocity[group];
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
            let slot = field_slot(n, p.field, group);
            if slot == NO_SLOT {
                continue;
            }
            let wg = stencil_weight(st, a, b);
            let w = wg.x;
            let gx = wg.y;
            let gy = wg.z;
            let o = node_offset(n, slot);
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
    let group = particle_group(p);
    for (var b = 0u; b < STENCIL_N; b++) {
        for (var a = 0u; a < STENCIL_N; a++) {
            let n = stencil_node(st, a, b);
            let slot = field_slot(n, p.field, group);
            if slot == NO_SLOT {
                continue;
            }
            let wg = stencil_weight(st, a, b);
            let gx = wg.y;
            let gy = wg.z;
            let o = node_offset(n, slot);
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
    let l = velocity_gradient(st, p.field, particle_group(p));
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
