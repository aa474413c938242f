// stress.wgsl: `update_stress` (deformation gradient and stress from the grid
// velocity gradient over FRACTION dt, src/cpu/stress.rs; the laws are in
// materials.wgsl). One thread per particle.

// model::PlasticState per particle (binding 10): one per particle in scenes
// with a plastic material, a single unused entry otherwise.
@group(0) @binding(10) var<storage, read_write> plastic: array<vec4<f32>>;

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
    var l = velocity_gradient(st, p.field, particle_group(p));
    let plastic_particle = PLASTIC && mat.kind == KIND_PLASTIC;
    if plastic_particle {
        let c = cell_offset(p);
        l = mean_dilatation(l, cell_mean(load_cell(c + CELL_DIL), load_cell(c + CELL_DIL_VOL), l.x + l.w));
    }
    let nh = advance_disp_grad(p.disp_grad, l, step_params.dt * FRACTION);
    particles[pi].disp_grad = nh;
    if plastic_particle {
        let r = update_plastic(mat, plastic[pi], l, step_params.dt * FRACTION, nh);
        plastic[pi] = r.state;
        particles[pi].stress = r.stress;
    } else {
        particles[pi].stress = stress(mat, nh);
    }
}
