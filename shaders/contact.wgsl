// contact.wgsl: `contact_correct` at nodes with several fields (physics.md
// sections 2-3), mirroring src/cpu/contact.rs step for step: `contact_normals`,
// `contact_pair`, `correct_node`. One thread per node; it owns every field of
// its node, so only the tally needs atomics. NORMALS, DCHECK and PASS are
// pipeline constants.

// One (field, node) as the contact code reads it (cpu::contact::Side).
struct Side {
    m: f32,
    p: vec2<f32>,
    f: vec2<f32>,
    vol: f32,
    g: vec2<f32>,
    c: vec2<f32>,
}

fn read_side(o: u32) -> Side {
    var s: Side;
    s.m = load_node(o + Q_MASS);
    s.p = vec2<f32>(load_node(o + Q_PX), load_node(o + Q_PY));
    s.f = vec2<f32>(load_node(o + Q_FX), load_node(o + Q_FY));
    s.vol = load_node(o + Q_VOL);
    s.g = vec2<f32>(load_node(o + Q_GX), load_node(o + Q_GY));
    s.c = vec2<f32>(load_node(o + Q_CX), load_node(o + Q_CY));
    return s;
}

fn side_add(s: Side, o: Side) -> Side {
    var r = s;
    r.m = s.m + o.m;
    r.vol = s.vol + o.vol;
    r.p = vec2<f32>(s.p.x + o.p.x, s.p.y + o.p.y);
    r.f = vec2<f32>(s.f.x + o.f.x, s.f.y + o.f.y);
    r.g = vec2<f32>(s.g.x + o.g.x, s.g.y + o.g.y);
    r.c = vec2<f32>(s.c.x + o.c.x, s.c.y + o.c.y);
    return r;
}

fn dot2(a: vec2<f32>, b: vec2<f32>) -> f32 {
    return a.x * b.x + a.y * b.y;
}

fn len2(a: vec2<f32>) -> f32 {
    return sqrt(dot2(a, a));
}

// A unit vector, or none (ok = false) for a zero or non-finite one.
struct MaybeUnit {
    v: vec2<f32>,
    ok: bool,
}

fn unit(a: vec2<f32>) -> MaybeUnit {
    let l = len2(a);
    if l > 0.0 && is_finite_f32(l) {
        return MaybeUnit(vec2<f32>(a.x / l, a.y / l), true);
    }
    return MaybeUnit(vec2<f32>(0.0, 0.0), false);
}

// The surface normal from material a into its partner b (physics.md section 2).
fn contact_normals(a: Side, b: Side, b_rigid: bool) -> MaybeUnit {
    let ga = a.g;
    let gb = b.g;
    let rigid_bias = params.rigid_bias;
    if b_rigid {
        // Rigid particles do not deform: their normal wins unless a's is clearly better.
        switch NORMALS {
            case NORMALS_OWNGRAD: {
                return unit(ga);
            }
            case NORMALS_MAXGRAD: {
                if len2(ga) >= rigid_bias * len2(gb) {
                    return unit(ga);
                }
                return unit(-gb);
            }
            case NORMALS_MAXVOL: {
                if a.vol >= rigid_bias * b.vol {
                    return unit(ga);
                }
                return unit(-gb);
            }
            default: {
                let d = vec2<f32>(ga.x - gb.x, ga.y - gb.y);
                if len2(d) / (a.vol + b.vol) >= rigid_bias * len2(gb) / b.vol {
                    return unit(d);
                }
                return unit(-gb);
            }
        }
    }
    switch NORMALS {
        case NORMALS_MAXGRAD: {
            if len2(ga) >= len2(gb) {
                return unit(ga);
            }
            return unit(-gb);
        }
        case NORMALS_MAXVOL: {
            if a.vol >= b.vol {
                return unit(ga);
            }
            return unit(-gb);
        }
        case NORMALS_OWNGRAD: {
            return unit(ga);
        }
        default: {
            return unit(vec2<f32>(ga.x - gb.x, ga.y - gb.y));
        }
    }
}

const PAIR_APPLY: u32 = 0u;
const PAIR_SEPARATE: u32 = 1u;
const PAIR_NO_NORMAL: u32 = 2u;

struct PairResult {
    kind: u32,
    d: vec2<f32>,
}

// The momentum change of `a` against partner `b` (a rigid field moving at vr,
// or the lumped rest of the deformable fields) under the pair's law.
fn contact_pair(a: Side, b: Side, b_rigid: bool, vr: vec2<f32>, pair_law: u32) -> PairResult {
    var dp: vec2<f32>;
    var m_red: f32;
    var df: vec2<f32>;
    var big_m: f32;
    if b_rigid {
        dp = vec2<f32>(a.m * vr.x - a.p.x, a.m * vr.y - a.p.y);
        m_red = a.m;
        df = -a.f;
        big_m = a.m;
    } else {
        // (m_a/M) P - p_a written as (m_a p_b - m_b p_a)/M: the same in exact
        // arithmetic, without the cancellation when m_a/M rounds near 1.
        big_m = a.m + b.m;
        dp = vec2<f32>((a.m * b.p.x - b.m * a.p.x) / big_m, (a.m * b.p.y - b.m * a.p.y) / big_m);
        m_red = a.m * b.m / big_m;
        df = vec2<f32>((a.m * b.f.x - b.m * a.f.x) / big_m, (a.m * b.f.y - b.m * a.f.y) / big_m);
    }
    if pair_law == LAW_SINGLE {
        return PairResult(PAIR_APPLY, dp);
    }
    // Stick: only while the surfaces approach (and overlap, when checked).
    let nn = contact_normals(a, b, b_rigid);
    if !nn.ok {
        return PairResult(PAIR_NO_NORMAL, vec2<f32>(0.0, 0.0));
    }
    let n = nn.v;
    let dn = dot2(dp, n);
    if !(dn < 0.0) {
        return PairResult(PAIR_SEPARATE, vec2<f32>(0.0, 0.0));
    }
    if DCHECK {
        if !b_rigid {
            let frac = a.m / big_m;
            if !(frac >= 1e-5f && frac <= 1.0f - 1e-5f) {
                return PairResult(PAIR_SEPARATE, vec2<f32>(0.0, 0.0));
            }
        }
        let delta = vec2<f32>(b.c.x / b.m - a.c.x / a.m, b.c.y / b.m - a.c.y / a.m);
        var gap = dot2(delta, n);
        if params.contact_position > 0.0 {
            let hx = params.cell_x * n.x;
            let hy = params.cell_y * n.y;
            let h_perp = sqrt(hx * hx + hy * hy);
            gap -= params.contact_position * h_perp;
        }
        if PASS == 2u {
            let dt = step_params.dt;
            gap += dt * (dn - 0.5 * dot2(df, n) * dt) / m_red;
        }
        if !(gap < 0.0) {
            return PairResult(PAIR_SEPARATE, vec2<f32>(0.0, 0.0));
        }
    }
    return PairResult(PAIR_APPLY, dp);
}

// Correct one node's fields in place.
fn correct_node(n: u32) {
    var side: array<Side, 8>;
    var present: array<bool, 8>;
    var count = 0u;
    var total_vol = 0.0;
    var rigid = -1;
    for (var f = 0u; f < N_FIELDS; f++) {
        side[f] = read_side(node_offset(n, f));
        let is_rigid = step_params.field_velocity[f].z != 0.0;
        let thresh = select(params.mass_floor, params.volume_floor, is_rigid);
        present[f] = side[f].m > thresh;
        if present[f] {
            count += 1u;
            total_vol += side[f].vol;
            if is_rigid && (rigid < 0 || side[f].vol > side[rigid].vol) {
                rigid = i32(f);
            }
        }
    }
    if count < 2u || total_vol < params.vmin_volume {
        return;
    }
    var deformable: array<u32, 8>;
    var nd = 0u;
    for (var f = 0u; f < N_FIELDS; f++) {
        if present[f] && step_params.field_velocity[f].z == 0.0 {
            deformable[nd] = f;
            nd += 1u;
        }
    }
    if nd == 0u {
        return;
    }
    var change: array<vec2<f32>, 8>;
    var applied = false;
    var no_normal = false;
    if rigid >= 0 {
        let r = u32(rigid);
        let vr = step_params.field_velocity[r];
        for (var k = 0u; k < nd; k++) {
            let a = deformable[k];
            let res = contact_pair(side[a], side[r], true, vec2<f32>(vr.x, vr.y), law(a, r));
            if res.kind == PAIR_APPLY {
                change[a] = res.d;
                applied = true;
            } else if res.kind == PAIR_NO_NORMAL {
                no_normal = true;
            }
        }
    } else if nd == 2u && NORMALS != NORMALS_OWNGRAD {
        // One pair, computed once and applied with opposite signs: momentum is
        // conserved to round-off.
        let a = deformable[0];
        let b = deformable[1];
        var d = vec2<f32>(0.0, 0.0);
        let res = contact_pair(side[a], side[b], false, vec2<f32>(0.0, 0.0), law(a, b));
        if res.kind == PAIR_APPLY {
            d = res.d;
            applied = true;
        } else if res.kind == PAIR_NO_NORMAL {
            no_normal = true;
        }
        change[a] = d;
        change[b] = -d;
    } else {
        // Each against the lumped rest, from the uncorrected momenta.
        for (var k = 0u; k < nd; k++) {
            let a = deformable[k];
            var rest: Side;
            var main_b = a;
            for (var k2 = 0u; k2 < nd; k2++) {
                let b = deformable[k2];
                if b != a {
                    rest = side_add(rest, side[b]);
                    if main_b == a || side[b].m > side[main_b].m {
                        main_b = b;
                    }
                }
            }
            let res = contact_pair(side[a], rest, false, vec2<f32>(0.0, 0.0), law(a, main_b));
            if res.kind == PAIR_APPLY {
                change[a] = res.d;
                applied = true;
            } else if res.kind == PAIR_NO_NORMAL {
                no_normal = true;
            }
        }
    }
    // The tally counts the post-update pass only, as the CPU does.
    if no_normal && PASS == 2u {
        atomicAdd(&tally[TALLY_NO_NORMAL], 1u);
    }
    if !applied {
        return;
    }
    if PASS == 2u {
        atomicAdd(&tally[TALLY_CONTACT], 1u);
    }
    let dt = step_params.dt;
    for (var k = 0u; k < nd; k++) {
        let a = deformable[k];
        let d = change[a];
        let o = node_offset(n, a);
        store_node(o + Q_PX, side[a].p.x + d.x);
        store_node(o + Q_PY, side[a].p.y + d.y);
        if PASS == 2u {
            store_node(o + Q_FX, side[a].f.x + d.x / dt);
            store_node(o + Q_FY, side[a].f.y + d.y / dt);
            if rigid >= 0 {
                let r = u32(rigid);
                tally_add_f32(TALLY_REACTION + 2u * r, -(d.x / dt));
                tally_add_f32(TALLY_REACTION + 2u * r + 1u, -(d.y / dt));
            }
        }
    }
}

@compute @workgroup_size(64)
fn contact_correct(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let n = thread_index(gid, nwg);
    if n >= params.n_nodes {
        return;
    }
    correct_node(n);
}
