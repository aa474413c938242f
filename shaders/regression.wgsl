// regression.wgsl: regression normals (normals = "logistic"), the twin of
// src/physics/regression.rs function for function: `bin_particles` lists each
// particle under its nearest node, and `regression_normal` fits the line
// between field a's particles and its partner's that a contact node sees,
// with the gap between their surfaces; `rigid_particle_gap` measures the gap
// between a's particles and a rigid body's exact surface. Only the contact
// module includes it.
//
// The particle bins live in the node list buffer (binding 7) after the
// contact list and the slot tags (gpu::buffers::bins_head): n_nodes heads (1 +
// the first particle of a node's list, 0: empty; cleared before each
// `bin_particles`), then one "next" word per particle (1 + the particle after
// it, 0: the end).

fn bins_head(k: u32) -> u32 {
    return LIST_NODES + params.n_nodes + tag_words() + k;
}

fn bins_next(p: u32) -> u32 {
    return LIST_NODES + 2u * params.n_nodes + tag_words() + p;
}

// The grid index of the node nearest to x, or none (ok = false) outside the
// region the stencils cover.
struct Nearest {
    index: u32,
    ok: bool,
}

fn nearest_node(x: vec2<f32>) -> Nearest {
    let xi = vec2<f32>((x.x - params.origin_x) / params.cell_x, (x.y - params.origin_y) / params.cell_y);
    let inside = xi.x >= -0.5 && xi.x < f32(params.cells_x) + 0.5 && xi.y >= -0.5 && xi.y < f32(params.cells_y) + 0.5;
    if !inside {
        return Nearest(0u, false);
    }
    let i = u32(floor(xi.x + 0.5)) + 1u;
    let j = u32(floor(xi.y + 0.5)) + 1u;
    return Nearest(j * params.nodes_x + i, true);
}

// One thread per particle: push it onto its nearest node's list.
@compute @workgroup_size(WORKGROUP_SIZE)
fn bin_particles(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = thread_index(gid, nwg);
    if p >= params.n_particles {
        return;
    }
    let k = nearest_node(position(particles[p]));
    if !k.ok {
        return;
    }
    let before = atomicExchange(&contact_list[bins_head(k.index)], p + 1u);
    atomicStore(&contact_list[bins_next(p)], before);
}

// physics::regression::LinkedQuery::for_each's walk over the lists of the
// 3 x 3 nodes around node n, in the same order (rows of nodes, then along a
// row, then along each list): `walk_next` gives 1 + the next particle, 0 at
// the end.
struct Walk {
    bi0: u32,
    bi1: u32,
    bj1: u32,
    bi: u32,
    bj: u32,
    q: u32,
}

fn walk_start(n: u32) -> Walk {
    let ki = n % params.nodes_x;
    let kj = n / params.nodes_x;
    let bi0 = max(ki, 1u) - 1u;
    let bj0 = max(kj, 1u) - 1u;
    let q = atomicLoad(&contact_list[bins_head(bj0 * params.nodes_x + bi0)]);
    return Walk(bi0, min(ki + 1u, params.nodes_x - 1u), min(kj + 1u, params.nodes_y - 1u), bi0, bj0, q);
}

fn walk_next(w: ptr<function, Walk>) -> u32 {
    loop {
        let p = (*w).q;
        if p != 0u {
            (*w).q = atomicLoad(&contact_list[bins_next(p - 1u)]);
            return p;
        }
        if (*w).bi < (*w).bi1 {
            (*w).bi += 1u;
        } else if (*w).bj < (*w).bj1 {
            (*w).bj += 1u;
            (*w).bi = (*w).bi0;
        } else {
            return 0u;
        }
        (*w).q = atomicLoad(&contact_list[bins_head((*w).bj * params.nodes_x + (*w).bi)]);
    }
    // Not reached (the loop returns); naga wants a return after it.
    return 0u;
}

// physics::regression::Linked: a particle the node sees, side 0 when it
// takes no part in the fit (another field, no slot at the node, or its shape
// function is zero there).
struct Linked {
    rel: vec2<f32>,
    side: f32,
    half: vec2<f32>,
    disp_grad: vec4<f32>,
}

// physics::regression::LinkedQuery::for_each's test of one particle at node
// n: side a if its field's slot there is slot a, the partner's if that slot's
// bit is in `partner`.
fn linked_particle(n: u32, p: u32, x_node: vec2<f32>, a: u32, partner: u32) -> Linked {
    let part = particles[p];
    let s = field_slot(n, part.field, particle_group(part));
    var side = 0.0;
    if s == a {
        side = -1.0;
    } else if s != NO_SLOT && (partner & (1u << s)) != 0u {
        side = 1.0;
    }
    let x = position(part);
    let rel = vec2<f32>(x.x - x_node.x, x.y - x_node.y);
    var reach = vec2<f32>(params.cell_x, params.cell_y);
    if SHAPE == SHAPE_UGIMP {
        reach = vec2<f32>(params.cell_x + part.half.x, params.cell_y + part.half.y);
    }
    if !(abs(rel.x) < reach.x && abs(rel.y) < reach.y) {
        side = 0.0;
    }
    return Linked(rel, side, part.half, part.disp_grad);
}

// physics::regression::RegressionSums.
struct RegressionSums {
    m: array<f32, 6>,
    r: vec3<f32>,
    count: vec2<u32>,
}

fn regression_add(s: RegressionSums, x: vec2<f32>, side: f32, logistic: bool, beta: vec3<f32>) -> RegressionSums {
    var w = 1.0;
    var r = side;
    if logistic {
        let z = clamp(beta.x * x.x + beta.y * x.y + beta.z, -REGRESSION_EXP_LIMIT, REGRESSION_EXP_LIMIT);
        let sigma = 1.0 / (1.0 + exp(-z));
        // f = 2 sigma - 1 and its derivative phi = 2 sigma (1 - sigma).
        let phi = 2.0 * sigma * (1.0 - sigma);
        w = phi * phi;
        r = (side - (2.0 * sigma - 1.0)) * phi;
    }
    var o = s;
    o.m[0] = s.m[0] + w * x.x * x.x;
    o.m[1] = s.m[1] + w * x.x * x.y;
    o.m[2] = s.m[2] + w * x.x;
    o.m[3] = s.m[3] + w * x.y * x.y;
    o.m[4] = s.m[4] + w * x.y;
    o.m[5] = s.m[5] + w;
    o.r = vec3<f32>(s.r.x + r * x.x, s.r.y + r * x.y, s.r.z + r);
    if side > 0.0 {
        o.count.y = s.count.y + 1u;
    } else {
        o.count.x = s.count.x + 1u;
    }
    return o;
}

// The solution of (M + ridge) d = r - ridge beta; ok = false where singular.
struct Solved {
    x: vec3<f32>,
    ok: bool,
}

fn regression_solve(s: RegressionSums, beta: vec3<f32>) -> Solved {
    let a = s.m[0] + REGRESSION_RIDGE;
    let b = s.m[1];
    let c = s.m[2];
    let d = s.m[3] + REGRESSION_RIDGE;
    let e = s.m[4];
    let f = s.m[5];
    let r = vec3<f32>(s.r.x - REGRESSION_RIDGE * beta.x, s.r.y - REGRESSION_RIDGE * beta.y, s.r.z);
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let det = a * c00 + b * c01 + c * c02;
    if !(abs(det) > 0.0 && is_finite_f32(det)) {
        return Solved(vec3<f32>(0.0, 0.0, 0.0), false);
    }
    let x = vec3<f32>(
        (c00 * r.x + c01 * r.y + c02 * r.z) / det,
        (c01 * r.x + c11 * r.y + c12 * r.z) / det,
        (c02 * r.x + c12 * r.y + c22 * r.z) / det,
    );
    return Solved(x, is_finite_f32(x.x) && is_finite_f32(x.y) && is_finite_f32(x.z));
}

fn beta_normal(beta: vec3<f32>) -> MaybeUnit {
    return unit(vec2<f32>(beta.x / params.cell_x, beta.y / params.cell_y));
}

// physics::regression::centroid_normal: from a's particle centroid to the
// partner's, out of the linear pass's sums.
fn centroid_normal(s: RegressionSums) -> MaybeUnit {
    let na = f32(s.count.x);
    let nb = f32(s.count.y);
    let ca = vec2<f32>((s.m[2] - s.r.x) / (2.0 * na), (s.m[4] - s.r.y) / (2.0 * na));
    let cb = vec2<f32>((s.m[2] + s.r.x) / (2.0 * nb), (s.m[4] + s.r.y) / (2.0 * nb));
    return unit(vec2<f32>((cb.x - ca.x) * params.cell_x, (cb.y - ca.y) * params.cell_y));
}

// One pass of the fit over the particles node n sees: the lists of the
// 3 x 3 nodes around it.
fn regression_sums(n: u32, a: u32, partner: u32, logistic: bool, beta: vec3<f32>) -> RegressionSums {
    var s: RegressionSums;
    let x_node = node_position(n);
    let inv_h = vec2<f32>(1.0 / params.cell_x, 1.0 / params.cell_y);
    var w = walk_start(n);
    loop {
        let p = walk_next(&w);
        if p == 0u {
            break;
        }
        let l = linked_particle(n, p - 1u, x_node, a, partner);
        if l.side != 0.0 {
            s = regression_add(s, vec2<f32>(l.rel.x * inv_h.x, l.rel.y * inv_h.y), l.side, logistic, beta);
        }
    }
    return s;
}

fn particle_radius(n: vec2<f32>, half: vec2<f32>, h: vec4<f32>) -> f32 {
    let f = vec4<f32>(1.0 + h.x, h.y, h.z, 1.0 + h.w);
    let det = f.x * f.w - f.y * f.z;
    let n0 = vec2<f32>((f.w * n.x - f.y * n.y) / det, (f.x * n.y - f.z * n.x) / det);
    let u = n0.x / half.x;
    let v = n0.y / half.y;
    return 1.0 / sqrt(u * u + v * v);
}

fn regression_separation(n: u32, a: u32, partner: u32, nv: vec2<f32>) -> f32 {
    var a_far = -3.0e38;
    var b_near = 3.0e38;
    let x_node = node_position(n);
    var w = walk_start(n);
    loop {
        let p = walk_next(&w);
        if p == 0u {
            break;
        }
        let l = linked_particle(n, p - 1u, x_node, a, partner);
        if l.side == 0.0 {
            continue;
        }
        let t = l.rel.x * nv.x + l.rel.y * nv.y;
        let r = particle_radius(nv, l.half, l.disp_grad);
        if l.side < 0.0 {
            a_far = max(a_far, t + r);
        } else {
            b_near = min(b_near, t - r);
        }
    }
    return b_near - a_far;
}

// The regression face of slot a against the slots in `partner` (a bit
// each) at node n; not present where a side has no particle or the fit is
// singular (the caller falls back to volume gradients).
fn regression_normal(n: u32, a: u32, partner: u32) -> Face {
    let zero = vec3<f32>(0.0, 0.0, 0.0);
    let s = regression_sums(n, a, partner, false, zero);
    if s.count.x == 0u || s.count.y == 0u {
        return no_face();
    }
    let lin = regression_solve(s, zero);
    var ln = MaybeUnit(vec2<f32>(0.0, 0.0), false);
    if lin.ok {
        ln = beta_normal(lin.x);
    }
    if !ln.ok {
        // No fit: the line between the sides' centroids, and the gap along it.
        let c = centroid_normal(s);
        if !c.ok {
            return no_face();
        }
        return Face(true, true, c.v, true, regression_separation(n, a, partner, c.v), false);
    }
    var beta = lin.x * REGRESSION_START;
    var nv = ln.v;
    for (var it = 0u; it < REGRESSION_ITERATIONS; it++) {
        let step = regression_sums(n, a, partner, true, beta);
        let d = regression_solve(step, beta);
        if !d.ok {
            break;
        }
        let next = beta + d.x;
        let m = beta_normal(next);
        if !m.ok {
            break;
        }
        beta = next;
        let turned = 1.0 - (m.v.x * nv.x + m.v.y * nv.y);
        nv = m.v;
        if !(turned > REGRESSION_TOLERANCE) {
            break;
        }
    }
    return Face(true, true, nv, true, regression_separation(n, a, partner, nv), false);
}

// physics::regression::rigid_particle_gap: the gap at node n between slot
// a's particles in the strip across the node's normal nv and rigid group r's
// exact surface; ok = false where no particle of a is in the strip.
struct Gap {
    gap: f32,
    ok: bool,
}

fn rigid_particle_gap(n: u32, a: u32, r: u32, nv: vec2<f32>) -> Gap {
    let x_node = node_position(n);
    let t = vec2<f32>(-nv.y, nv.x);
    let strip = 0.5 * perp_spacing(t);
    let sh = step_params.field_shift[r];
    var gap = 3.0e38;
    var found = false;
    var w = walk_start(n);
    loop {
        let p = walk_next(&w);
        if p == 0u {
            break;
        }
        let l = linked_particle(n, p - 1u, x_node, a, 0u);
        if l.side < 0.0 && abs(l.rel.x * t.x + l.rel.y * t.y) < strip {
            let at = rigid_surface(r, vec2<f32>(sh.x, sh.y), vec2<f32>(x_node.x + l.rel.x, x_node.y + l.rel.y));
            if at.ok {
                gap = min(gap, at.s.distance - particle_radius(nv, l.half, l.disp_grad));
                found = true;
            }
        }
    }
    return Gap(gap, found);
}
