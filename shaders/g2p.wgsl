// g2p.wgsl: grid -> particle gather, mirroring src/cpu/g2p.rs: velocities
// (FLIP/PIC blend) and positions, then the fault check: the lowest index of a
// particle outside the grid, non-finite, inverted or moving more than a cell
// per step goes into status[0]
// (initialised to NO_FAULT) by atomicMin. One thread per particle.

@compute @workgroup_size(WORKGROUP_SIZE)
fn g2p(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pi = thread_index(gid, nwg);
    if pi >= params.n_particles {
        return;
    }
    var p = particles[pi];
    let dt = step_params.dt;
    let flip = params.flip;
    let lo = vec2<f32>(params.origin_x, params.origin_y);
    let hi = vec2<f32>(lo.x + params.cell_x * f32(params.cells_x), lo.y + params.cell_y * f32(params.cells_y));
    if tables.materials[p.material].kind == KIND_RIGID {
        let v = step_params.field_velocity[p.field];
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
            for (var b = 0u; b < st.n; b++) {
                for (var ia = 0u; ia < st.n; ia++) {
                    let n = stencil_node(st, ia, b);
                    let w = stencil_weight(st, ia, b).x;
                    let o = node_offset(n, p.field);
                    let m = load_node(o + Q_MASS);
                    if m > params.mass_floor {
                        let wm = w / m;
                        a.x += wm * load_node(o + Q_FX);
                        a.y += wm * load_node(o + Q_FY);
                        vn.x += wm * load_node(o + Q_PX);
                        vn.y += wm * load_node(o + Q_PY);
                    }
                }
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
