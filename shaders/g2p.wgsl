// g2p.wgsl: grid -> particle gathers, mirroring src/cpu/g2p.rs: `g2p`
// (velocities by the FLIP/PIC blend, and positions) and `stress_g2p` (USL-: the
// stress update over the whole step and G2P from one gather of the nodes).
// Then the fault check: the lowest index of a particle outside the grid,
// non-finite, inverted or moving more than a cell per step goes into status[0]
// (initialised to NO_FAULT) by atomicMin. One thread per particle.

fn gather(pi: u32, with_stress: bool) {
    var p = particles[pi];
    let dt = step_params.dt;
    let flip = params.flip;
    let lo = vec2<f32>(params.origin_x, params.origin_y);
    let hi = vec2<f32>(lo.x + params.cell_x * f32(params.cells_x), lo.y + params.cell_y * f32(params.cells_y));
    let mat = tables.materials[p.material];
    let group = particle_group(p);
    if mat.kind == KIND_RIGID {
        let v = step_params.field_velocity[group];
        p.v = vec2<f32>(v.x, v.y);
        p.u.x += dt * v.x;
        p.u.y += dt * v.y;
        particles[pi].v = p.v;
        particles[pi].u = p.u;
    } else {
        let st = stencil(p);
        if st.ok {
            var a = vec2<f32>(0.0, 0.0);
            var vn = vec2<f32>(0.0, 0.0);
            var l = vec4<f32>(0.0, 0.0, 0.0, 0.0);
            for (var b = 0u; b < STENCIL_N; b++) {
                for (var ia = 0u; ia < STENCIL_N; ia++) {
                    let n = stencil_node(st, ia, b);
                    // No slot for the field here (the node overflowed): no contribution.
                    let slot = field_slot(n, p.field, group);
                    if slot == NO_SLOT {
                        continue;
                    }
                    let o = node_offset(n, slot);
                    let m = load_node(o + Q_MASS);
                    if m > params.mass_floor {
                        let inv_m = 1.0 / m;
                        let vel = vec2<f32>(load_node(o + Q_PX) * inv_m, load_node(o + Q_PY) * inv_m);
                        let acc = vec2<f32>(load_node(o + Q_FX) * inv_m, load_node(o + Q_FY) * inv_m);
                        let wg = stencil_weight(st, ia, b);
                        a += wg.x * acc;
                        vn += wg.x * vel;
                        if with_stress {
                            l += vec4<f32>(vel.x * wg.y, vel.x * wg.z, vel.y * wg.y, vel.y * wg.z);
                        }
                    }
                }
            }
            if with_stress {
                p.disp_grad = advance_disp_grad(p.disp_grad, l, dt);
                p.stress = stress(mat, p.disp_grad);
                particles[pi].disp_grad = p.disp_grad;
                particles[pi].stress = p.stress;
            }
            p.v.x = flip * (p.v.x + dt * a.x) + (1.0 - flip) * vn.x;
            p.u.x += dt * vn.x;
            p.v.y = flip * (p.v.y + dt * a.y) + (1.0 - flip) * vn.y;
            p.u.y += dt * vn.y;
            particles[pi].v = p.v;
            particles[pi].u = p.u;
        }
    }
    if !particle_ok(p, lo, hi, dt, vec2<f32>(params.cell_x, params.cell_y)) {
        atomicMin(&status[0], pi);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn g2p(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi < params.n_particles {
        gather(pi, false);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn stress_g2p(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi < params.n_particles {
        gather(pi, true);
    }
}

// USL+, USAVG+ (cpu::g2p keep_positions, swap_positions): the displacement
// each particle had when the step began, so that the re-extrapolation and the
// second strain update see it there (NairnMPM's UpdateStrainsLast).
@group(0) @binding(13) var<storage, read_write> kept_positions: array<vec2<f32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn keep_positions(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi < params.n_particles {
        kept_positions[pi] = particles[pi].u;
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn swap_positions(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi < params.n_particles {
        let u = particles[pi].u;
        particles[pi].u = kept_positions[pi];
        kept_positions[pi] = u;
    }
}
