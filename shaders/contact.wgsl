// contact.wgsl: `contact_correct` at nodes with several fields (physics.md
// sections 2-3), mirroring src/cpu/contact.rs step for step: `contact_normals`,
// `contact_pair`, `interface_pair`, `correct_node`. One thread per node; it owns every field of
// its node, so only the tally needs atomics. NORMALS, DCHECK, RIGID_GEOMETRY,
// RIGID_PARTICLE_GAP and REGRESSION are pipeline constants; the pass is the
// `contact_pass` uniform (common.wgsl).
// A node's fields are its slots (the arrays below are indexed by slot, the
// partner masks have a bit per slot); the per-group tables (laws, rigid
// velocities, shifts, surfaces, reactions, interface areas) are read by the
// slot's group.
//
// Stream compaction (GPU only): `contact_nodes` lists the nodes where two or
// more fields are present (the first test of `correct_node`), `contact_args`
// turns the list's length into the indirect dispatch of `contact_correct`
// (COMPACT), which then runs one thread per listed node instead of per grid
// node. Without COMPACT (adapters without indirect dispatch, or on request) it
// runs over every node: of the swept box with REGION, as the CPU loops over its
// active region, else of the whole grid. `contact_nodes` sweeps the same way.

// One (field, node) as the contact code reads it (physics::contact::Side).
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

// The partner's contact vector less a's, per unit mass: the jump in
// displacement (or position) across the interface, [u] = dx_b - dx_a.
fn contact_jump(a: Side, b: Side) -> vec2<f32> {
    return vec2<f32>(b.c.x / b.m - a.c.x / a.m, b.c.y / b.m - a.c.y / a.m);
}

// The grid spacing along the normal, h_perp.
fn perp_spacing(n: vec2<f32>) -> f32 {
    let hx = params.cell_x * n.x;
    let hy = params.cell_y * n.y;
    return sqrt(hx * hx + hy * hy);
}

// The surface normal from material a into its partner b (physics.md section 2).
fn contact_normals(a: Side, b: Side, b_rigid: bool) -> MaybeUnit {
    let ga = a.g;
    let gb = b.g;
    let rigid_bias = params.rigid_bias;
    if b_rigid {
        // Rigid particles do not deform: their normal wins unless a's is clearly better.
        switch NORMALS {
            case NORMALS_OWNGRAD, NORMALS_SPECIFIED: {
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
        case NORMALS_OWNGRAD, NORMALS_SPECIFIED: {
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
const PAIR_LOW_MASS: u32 = 3u;
const PAIR_INTERFACE: u32 = 4u;

// physics::contact::PairResult: for PAIR_APPLY the momentum change of a, the
// kinetic energy its tangential part removes, and the penetration (-gap); for
// PAIR_INTERFACE the momentum change of the perfect directions, the traction
// force on a (-force on the partner) of the imperfect ones, their elastic
// energy, and whether a direction too stiff for the time step fell back to
// perfect. The fields a kind does not use are zero.
struct PairResult {
    kind: u32,
    d: vec2<f32>,
    friction_work: f32,
    penetration: f32,
    force: vec2<f32>,
    energy: f32,
    fallback: bool,
    // Interfaces: the node's area A_c before scaling, its gradient area, the scale.
    area: f32,
    grad_area: f32,
    scale: f32,
}

fn pair_result(kind: u32) -> PairResult {
    return PairResult(kind, vec2<f32>(0.0, 0.0), 0.0, 0.0, vec2<f32>(0.0, 0.0), 0.0, false, 0.0, 0.0, 0.0);
}

fn pair_apply(d: vec2<f32>, friction_work: f32, penetration: f32) -> PairResult {
    return PairResult(PAIR_APPLY, d, friction_work, penetration, vec2<f32>(0.0, 0.0), 0.0, false, 0.0, 0.0, 0.0);
}

// Position of grid node n (index 0 is the ghost node left of and below the origin).
fn node_position(n: u32) -> vec2<f32> {
    let i = f32(n % params.nodes_x) - 1.0;
    let j = f32(n / params.nodes_x) - 1.0;
    return vec2<f32>(params.origin_x + i * params.cell_x, params.origin_y + j * params.cell_y);
}

// physics::contact::rigid_normal: the normal from the deformable fields into
// rigid group r and the signed distance at node position x, once per node.
fn rigid_normal(r: u32, x: vec2<f32>) -> MaybeSurface {
    let sh = step_params.field_shift[r];
    let at = rigid_surface(r, vec2<f32>(sh.x, sh.y), x);
    return MaybeSurface(SurfacePoint(at.s.distance, -at.s.normal), at.ok);
}

// physics::contact::rigid_bond_holds: a `single` bond to the rigid field acts
// at nodes inside it or within RIGID_BOND_REACH spacings outside it.
fn rigid_bond_holds(at: MaybeSurface) -> bool {
    return !at.ok || at.s.distance < RIGID_BOND_REACH * perp_spacing(at.s.normal);
}

// physics::contact::Face: a field's face against its partner from geometry
// (a rigid body's exact surface, `rigid_face`, or the particles' regression,
// `regression_normal` in regression.wgsl); `present` is the Rust Option.
struct Face {
    present: bool,
    has_normal: bool,
    normal: vec2<f32>,
    has_gap: bool,
    gap: f32,
    extrapolate: bool,
}

fn no_face() -> Face {
    return Face(false, false, vec2<f32>(0.0, 0.0), false, 0.0, false);
}

// The gap check by displacements (RIGID_PARTICLE_GAP) takes the gap from a's
// particles at node n (`rigid_particle_gap`); by positions, from its centre of
// mass. `af` is a's slot, `r` the rigid partner's group.
fn rigid_face(n: u32, af: u32, r: u32, nn: MaybeUnit, a: Side) -> Face {
    var face = Face(true, nn.ok, nn.v, false, 0.0, true);
    if nn.ok && RIGID_PARTICLE_GAP {
        let g = rigid_particle_gap(n, af, r, nn.v);
        face.has_gap = true;
        face.gap = select(F32_MAX, g.gap, g.ok);
    } else if nn.ok && params.dcheck != 0u && params.contact_position > 0.0 && a.m > 0.0 {
        let sh = step_params.field_shift[r];
        let ca = rigid_surface(r, vec2<f32>(sh.x, sh.y), vec2<f32>(a.c.x / a.m, a.c.y / a.m));
        if ca.ok {
            face.has_gap = true;
            face.gap = ca.s.distance - 0.5 * params.contact_position * perp_spacing(nn.v);
        }
    }
    return face;
}

// The gap along n between a and its partner (negative: overlap): a face's
// own where it has one, else the jump in contact vectors less the cutoff of
// the position check.
fn contact_gap(a: Side, b: Side, n: vec2<f32>, face: Face) -> f32 {
    if face.has_gap {
        return face.gap;
    }
    var gap = dot2(contact_jump(a, b), n);
    if params.contact_position > 0.0 {
        gap -= params.contact_position * perp_spacing(n);
    }
    return gap;
}

// The normal a pair's correction uses: the law's specified one, else the
// face's (a rigid partner's exact surface, or the particles' regression),
// else the normal method's.
fn pair_normal(pl: PairLaw, face: Face, a: Side, b: Side, b_rigid: bool) -> MaybeUnit {
    if pl.specified != 0u {
        return MaybeUnit(pl.normal, true);
    }
    if face.present {
        return MaybeUnit(face.normal, face.has_normal);
    }
    return contact_normals(a, b, b_rigid);
}

// The momentum change of `a` against partner `b` (a rigid field moving at vr,
// or the lumped rest of the deformable fields) under the pair's law.
fn contact_pair(a: Side, b: Side, b_rigid: bool, vr: vec2<f32>, face: Face, pl: PairLaw, area_scale: f32) -> PairResult {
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
    if pl.law == LAW_SINGLE {
        return pair_apply(dp, 0.0, 0.0);
    }
    let nn = pair_normal(pl, face, a, b, b_rigid);
    if !nn.ok {
        return pair_result(PAIR_NO_NORMAL);
    }
    let n = nn.v;
    if pl.law == LAW_INTERFACE {
        return interface_pair(a, b, dp, m_red, n, pl, area_scale);
    }
    // In contact only while approaching (and overlapping, when checked).
    let dn = dot2(dp, n);
    if !(dn < 0.0) {
        return pair_result(PAIR_SEPARATE);
    }
    var penetration = 0.0f;
    if DCHECK {
        if !b_rigid {
            let frac = a.m / big_m;
            if !(frac >= LOW_MASS_FRACTION && frac <= 1.0f - LOW_MASS_FRACTION) {
                return pair_result(PAIR_LOW_MASS);
            }
        }
        let now = contact_gap(a, b, n, face);
        var gap = now;
        let extrapolate = !face.present || !face.has_gap || face.extrapolate;
        if contact_pass.number == PASS_POST_UPDATE && extrapolate {
            let dt = step_params.dt;
            gap += dt * (dn - 0.5 * dot2(df, n) * dt) / m_red;
        }
        if !(gap < 0.0) {
            return pair_result(PAIR_SEPARATE);
        }
        // The overlap as it is, not as predicted: at a node where one side
        // has a sliver of mass the prediction's acceleration is unbounded.
        penetration = max(-now, 0.0);
    }
    // Tangential part of the stick change, and the change the law allows.
    let tan = vec2<f32>(dp.x - dn * n.x, dp.y - dn * n.y);
    let dt_mag = len2(tan);
    var change = dp;
    if pl.law == LAW_FRICTIONLESS {
        change = vec2<f32>(dn * n.x, dn * n.y);
    } else if pl.law == LAW_COULOMB && dt_mag > pl.static_friction * -dn {
        let s = pl.friction * -dn / dt_mag;
        change = vec2<f32>(dn * n.x + s * tan.x, dn * n.y + s * tan.y);
    }
    // Kinetic energy the tangential part removes from the pair: (ct.tan - |ct|^2/2)/m_red.
    let ct = vec2<f32>(change.x - dn * n.x, change.y - dn * n.y);
    let friction_work = (dot2(ct, tan) - 0.5 * dot2(ct, ct)) / m_red;
    return pair_apply(change, friction_work, penetration);
}

// An imperfect interface (Nairn 2013, physics.md section 4) between a and its
// partner: no detection (the bodies are joined). A perfect direction (D = -1)
// takes the stick change in that direction: the normal one in compression
// (approaching) when `dn_compression` is -1 and in tension (separating) when
// `dn_tension` is; an imperfect one (D >= 0) gets no momentum change but, after
// the momentum update (PASS_POST_UPDATE), the traction D [u] A_c from the opening
// [u] = dx_b - dx_a, with `dn_tension` or `dn_compression` by the sign of the
// normal opening. Where D A_c dt^2 / m_red > 1.5^2 the explicit traction would
// be unstable: that direction is taken as perfect instead, and the node counted.
fn interface_pair(a: Side, b: Side, dp: vec2<f32>, m_red: f32, n: vec2<f32>, pl: PairLaw, area_scale: f32) -> PairResult {
    let dn = dot2(dp, n);
    let tan = vec2<f32>(dp.x - dn * n.x, dp.y - dn * n.y);
    var normal_perfect: bool;
    if dn < 0.0 {
        normal_perfect = pl.dn_compression == -1.0;
    } else {
        normal_perfect = pl.dn_tension == -1.0;
    }
    var change = vec2<f32>(0.0, 0.0);
    var take_normal = normal_perfect;
    var take_tangent = pl.dt == -1.0;
    var force = vec2<f32>(0.0, 0.0);
    var energy = 0.0f;
    var fallback = false;
    let node_area = sqrt(2.0 * min(a.vol, b.vol) * (a.vol + b.vol)) / perp_spacing(n);
    if contact_pass.number == PASS_POST_UPDATE {
        let delta = contact_jump(a, b);
        let open_n = dot2(delta, n);
        let open_t = vec2<f32>(delta.x - open_n * n.x, delta.y - open_n * n.y);
        let area = node_area * area_scale;
        let step_dt = step_params.dt;
        let limit = 2.25 * m_red / (step_dt * step_dt);
        if !normal_perfect {
            var d: f32;
            if open_n > 0.0 {
                d = pl.dn_tension;
            } else {
                d = pl.dn_compression;
            }
            if d > 0.0 {
                if d * area > limit {
                    take_normal = true;
                    fallback = true;
                } else {
                    let s = d * open_n * area;
                    force = vec2<f32>(s * n.x, s * n.y);
                    energy += 0.5 * d * area * open_n * open_n;
                }
            }
        }
        if pl.dt > 0.0 {
            if pl.dt * area > limit {
                take_tangent = true;
                fallback = true;
            } else {
                let s = pl.dt * area;
                force = vec2<f32>(force.x + s * open_t.x, force.y + s * open_t.y);
                energy += 0.5 * s * dot2(open_t, open_t);
            }
        }
    }
    if take_normal {
        change = vec2<f32>(dn * n.x, dn * n.y);
    }
    if take_tangent {
        change = vec2<f32>(change.x + tan.x, change.y + tan.y);
    }
    let grad_area = 0.5 * (abs(dot2(a.g, n)) + abs(dot2(b.g, n)));
    return PairResult(PAIR_INTERFACE, change, 0.0, 0.0, force, energy, fallback, node_area, grad_area, area_scale);
}

// The area scale of interface pair `key` (physics::contact::interface_area_scale):
// the gradient area at bonding over the A_c its nodes see in this step's first
// pass. The first post-update pass that sees the pair stores its bond; every
// thread stores the same sum, and all find the scale 1 then.
fn interface_area_scale(key: u32) -> f32 {
    if contact_pass.number != PASS_POST_UPDATE {
        return 1.0;
    }
    let now = load_ftally(FTALLY_AREA_NOW + 2u * key);
    if !(now > 0.0) {
        return 1.0;
    }
    var bond = load_ftally(FTALLY_AREA_BOND + key);
    if bond == 0.0 {
        bond = load_ftally(FTALLY_AREA_NOW + 2u * key + 1u);
        store_ftally(FTALLY_AREA_BOND + key, bond);
    }
    if !(bond > 0.0) {
        return 1.0;
    }
    return min(bond / now, INTERFACE_AREA_CAP);
}

// The area scale of group pair (a, b) where its law is an interface, else 1.
// (Interfaces only occur where every group is one field.)
fn area_scale(a: u32, b: u32) -> f32 {
    if law(a, b).law != LAW_INTERFACE {
        return 1.0;
    }
    return interface_area_scale(a * N_GROUPS + b);
}

// In the first pass, add an interface pair's areas to this step's sums.
fn sum_interface_area(a: u32, b: u32, res: PairResult) {
    if contact_pass.number == PASS_POST_EXTRAPOLATION && res.kind == PAIR_INTERFACE {
        let key = a * N_GROUPS + b;
        add_ftally(FTALLY_AREA_NOW + 2u * key, res.area);
        add_ftally(FTALLY_AREA_NOW + 2u * key + 1u, res.grad_area);
    }
}

// What `correct_node` gathers from its pairs (the CPU's `record` closure).
struct Record {
    applied: bool,
    no_normal: bool,
    low_mass: bool,
    fallback: bool,
    work: f32,
    penetration: f32,
    energy: f32,
    thin: bool,
    max_scale: f32,
}

// Whether the pair changes a's momentum or force (the CPU's Apply and Interface).
fn pair_changes(res: PairResult) -> bool {
    return res.kind == PAIR_APPLY || res.kind == PAIR_INTERFACE;
}

fn record(r: Record, res: PairResult) -> Record {
    var o = r;
    if res.kind == PAIR_APPLY {
        o.applied = true;
        o.work = r.work + res.friction_work;
        o.penetration = max(r.penetration, res.penetration);
    } else if res.kind == PAIR_INTERFACE {
        o.applied = true;
        o.energy = r.energy + res.energy;
        o.fallback = r.fallback || res.fallback;
        o.thin = r.thin || res.scale > INTERFACE_THIN_SCALE;
        o.max_scale = max(r.max_scale, res.scale);
    } else if res.kind == PAIR_NO_NORMAL {
        o.no_normal = true;
    } else if res.kind == PAIR_LOW_MASS {
        o.low_mass = true;
    }
    return o;
}

// physics::contact::conserve_momentum: the changes against each lumped rest
// (and the interface forces) need not sum to zero; take their sum back from
// every deformable field in proportion to its mass, the least change of
// kinetic energy that conserves momentum.
fn conserve_momentum(
    side: ptr<function, array<Side, SLOT_CAP>>,
    deformable: ptr<function, array<u32, SLOT_CAP>>,
    nd: u32,
    change: ptr<function, array<vec2<f32>, SLOT_CAP>>,
    force: ptr<function, array<vec2<f32>, SLOT_CAP>>,
) {
    var mt = 0.0;
    var sd = vec2<f32>(0.0, 0.0);
    var sf = vec2<f32>(0.0, 0.0);
    for (var k = 0u; k < nd; k++) {
        let a = (*deformable)[k];
        mt += (*side)[a].m;
        sd += (*change)[a];
        sf += (*force)[a];
    }
    for (var k = 0u; k < nd; k++) {
        let a = (*deformable)[k];
        let w = (*side)[a].m / mt;
        (*change)[a] = (*change)[a] - w * sd;
        (*force)[a] = (*force)[a] - w * sf;
    }
}

// Correct one node's fields (its slots) in place. The per-slot arrays hold
// SLOT_CAP entries (gpu::kernels::slot_cap, at least N_SLOTS; prepended to
// this module): sized MAX_FIELDS, they made lavapipe's compile of this
// kernel 1.4 to 3.4 times as long (docs/benchmarks.md).
fn correct_node(n: u32) {
    var side: array<Side, SLOT_CAP>;
    var present: array<bool, SLOT_CAP>;
    var is_rigid: array<bool, SLOT_CAP>;
    var group: array<u32, SLOT_CAP>;
    var count = 0u;
    var total_vol = 0.0;
    var rigid = -1;
    for (var f = 0u; f < N_SLOTS; f++) {
        side[f] = read_side(node_offset(n, f));
        group[f] = slot_group(n, f);
        is_rigid[f] = slot_rigid(n, f);
        let thresh = select(params.mass_floor, params.volume_floor, is_rigid[f]);
        present[f] = side[f].m > thresh;
        if present[f] {
            count += 1u;
            total_vol += side[f].vol;
            if is_rigid[f] && (rigid < 0 || side[f].vol > side[rigid].vol) {
                rigid = i32(f);
            }
        }
    }
    if count < 2u || total_vol < params.vmin_volume {
        return;
    }
    var deformable: array<u32, SLOT_CAP>;
    var nd = 0u;
    for (var f = 0u; f < N_SLOTS; f++) {
        if present[f] && !is_rigid[f] {
            deformable[nd] = f;
            nd += 1u;
        }
    }
    if nd == 0u {
        return;
    }
    // The rigid field's exact surface at the node, once (without exact
    // surfaces `at` is not ok: no normal, and the bond holds).
    // physics::contact::NodeFaces::acting_rigid: a rigid field bonded
    // (`single`) to every deformable one here, by a bond that does not reach
    // this node, leaves them to each other's laws.
    var at = MaybeSurface(SurfacePoint(0.0, vec2<f32>(0.0, 0.0)), false);
    if rigid >= 0 && RIGID_GEOMETRY {
        at = rigid_normal(group[u32(rigid)], node_position(n));
    }
    let bond_holds = rigid_bond_holds(at);
    if rigid >= 0 && !bond_holds {
        var bonded_to_all = true;
        for (var k = 0u; k < nd; k++) {
            if law(group[deformable[k]], group[u32(rigid)]).law != LAW_SINGLE {
                bonded_to_all = false;
            }
        }
        if bonded_to_all {
            rigid = -1;
        }
    }
    if rigid < 0 && nd < 2u {
        return;
    }
    var change: array<vec2<f32>, SLOT_CAP>;
    var force: array<vec2<f32>, SLOT_CAP>;
    var rec = Record(false, false, false, false, 0.0, 0.0, 0.0, false, 0.0);
    if rigid >= 0 {
        let r = u32(rigid);
        let gr = group[r];
        let vr = step_params.field_velocity[gr];
        let normal = MaybeUnit(at.s.normal, at.ok);
        for (var k = 0u; k < nd; k++) {
            let a = deformable[k];
            let ga = group[a];
            if law(ga, gr).law == LAW_SINGLE && !bond_holds {
                continue;
            }
            var face = no_face();
            if RIGID_GEOMETRY {
                face = rigid_face(n, a, gr, normal, side[a]);
            } else if REGRESSION {
                face = regression_normal(n, a, 1u << r);
            }
            let res = contact_pair(side[a], side[r], true, vec2<f32>(vr.x, vr.y), face, law(ga, gr), area_scale(ga, gr));
            sum_interface_area(ga, gr, res);
            rec = record(rec, res);
            if pair_changes(res) {
                change[a] = res.d;
                force[a] = res.force;
            }
        }
    } else if nd == 2u && NORMALS != NORMALS_OWNGRAD {
        // One pair, computed once and applied with opposite signs: momentum is
        // conserved to round-off.
        let a = deformable[0];
        let b = deformable[1];
        var d = vec2<f32>(0.0, 0.0);
        var fa = vec2<f32>(0.0, 0.0);
        var face = no_face();
        if REGRESSION {
            face = regression_normal(n, a, 1u << b);
        }
        let res = contact_pair(side[a], side[b], false, vec2<f32>(0.0, 0.0), face, law(group[a], group[b]), area_scale(group[a], group[b]));
        sum_interface_area(group[a], group[b], res);
        rec = record(rec, res);
        if pair_changes(res) {
            d = res.d;
            fa = res.force;
        }
        change[a] = d;
        change[b] = -d;
        force[a] = fa;
        force[b] = -fa;
    } else {
        // Each against the lumped rest, from the uncorrected momenta.
        for (var k = 0u; k < nd; k++) {
            let a = deformable[k];
            var rest: Side;
            var main_b = a;
            var others = 0u;
            for (var k2 = 0u; k2 < nd; k2++) {
                let b = deformable[k2];
                if b != a {
                    rest = side_add(rest, side[b]);
                    others |= 1u << b;
                    if main_b == a || side[b].m > side[main_b].m {
                        main_b = b;
                    }
                }
            }
            var face = no_face();
            if REGRESSION {
                face = regression_normal(n, a, others);
            }
            let ga = group[a];
            let gb = group[main_b];
            let res = contact_pair(side[a], rest, false, vec2<f32>(0.0, 0.0), face, law(ga, gb), area_scale(ga, gb));
            sum_interface_area(ga, gb, res);
            rec = record(rec, res);
            if pair_changes(res) {
                change[a] = res.d;
                force[a] = res.force;
            }
        }
        // Not for owngrad, which by its definition (NairnMPM's) leaves each
        // field to its own normal.
        if NORMALS != NORMALS_OWNGRAD {
            conserve_momentum(&side, &deformable, nd, &change, &force);
        }
    }
    // The tally keeps the post-update pass only, as cpu::CpuSolver::contact_correct
    // does (it adds the node tallies of pass 2 alone, penetration included).
    if contact_pass.number == PASS_POST_UPDATE {
        if rec.no_normal {
            atomicAdd(&tally[TALLY_NO_NORMAL], 1u);
        }
        if rec.low_mass {
            atomicAdd(&tally[TALLY_LOW_MASS], 1u);
        }
    }
    if !rec.applied {
        return;
    }
    if contact_pass.number == PASS_POST_UPDATE {
        atomicAdd(&tally[TALLY_CONTACT], 1u);
        // Penetrations are >= 0 (and +0.0 has bits 0): the bits order like the values.
        if rec.penetration > 0.0 {
            atomicMax(&tally[TALLY_MAX_PENETRATION], bitcast<u32>(rec.penetration));
        }
        // Adding 0 changes no sum: skip the atomic (frictionless and single pairs).
        if rec.work != 0.0 {
            add_ftally(FTALLY_FRICTION_WORK, rec.work);
        }
        // Likewise the interface energy, 0 under every other law.
        if rec.energy != 0.0 {
            add_ftally(FTALLY_INTERFACE_ENERGY, rec.energy);
        }
        if rec.fallback {
            atomicAdd(&tally[TALLY_INTERFACE_FALLBACK], 1u);
        }
        if rec.thin {
            atomicAdd(&tally[TALLY_INTERFACE_THIN], 1u);
        }
        // Scales are >= 0: the bits order like the values.
        if rec.max_scale > 0.0 {
            atomicMax(&tally[TALLY_INTERFACE_MAX_SCALE], bitcast<u32>(rec.max_scale));
        }
    }
    let dt = step_params.dt;
    for (var k = 0u; k < nd; k++) {
        let a = deformable[k];
        let o = node_offset(n, a);
        if contact_pass.number == PASS_POST_UPDATE {
            // The momentum change and, for interfaces, the traction over the step.
            let d = change[a];
            let fi = force[a];
            let f = vec2<f32>(d.x / dt + fi.x, d.y / dt + fi.y);
            store_node(o + Q_PX, side[a].p.x + (d.x + fi.x * dt));
            store_node(o + Q_PY, side[a].p.y + (d.y + fi.y * dt));
            store_node(o + Q_FX, side[a].f.x + f.x);
            store_node(o + Q_FY, side[a].f.y + f.y);
            if rigid >= 0 {
                let gr = group[u32(rigid)];
                tally_add_f32(TALLY_REACTION + 2u * gr, -f.x);
                tally_add_f32(TALLY_REACTION + 2u * gr + 1u, -f.y);
            }
        } else {
            store_node(o + Q_PX, side[a].p.x + change[a].x);
            store_node(o + Q_PY, side[a].p.y + change[a].y);
        }
    }
}

// One thread per listed contact node (COMPACT, dispatched indirectly with the
// arguments `contact_args` wrote), or per grid node (of the swept box with REGION).
@compute @workgroup_size(WORKGROUP_SIZE)
fn contact_correct(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if COMPACT {
        if i >= atomicLoad(&contact_list[LIST_LEN]) {
            return;
        }
        correct_node(atomicLoad(&contact_list[LIST_NODES + i]));
    } else {
        let w = node_sweep(i, 1u);
        if !w.ok {
            return;
        }
        correct_node(w.index);
    }
}

// ---------------------------------------------------------------- compaction

// The first test of `correct_node`: two or more slots above their floor
// (mass_floor for deformable fields, volume_floor for rigid ones).
fn is_contact_node(n: u32) -> bool {
    var count = 0u;
    for (var f = 0u; f < N_SLOTS; f++) {
        let thresh = select(params.mass_floor, params.volume_floor, slot_rigid(n, f));
        if load_node(node_offset(n, f) + Q_MASS) > thresh {
            count += 1u;
        }
    }
    return count >= 2u;
}

// One thread per grid node (of the swept box with REGION): append the contact
// nodes to the list (in no particular order; each node is corrected independently).
@compute @workgroup_size(WORKGROUP_SIZE)
fn contact_nodes(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let w = node_sweep(thread_index(gid, nwg), 1u);
    if !w.ok {
        return;
    }
    let n = w.index;
    if is_contact_node(n) {
        let k = atomicAdd(&contact_list[LIST_COUNTER], 1u);
        atomicStore(&contact_list[LIST_NODES + k], n);
    }
}

// One thread, after `contact_nodes`: freeze the list's length, rearm the
// counter for the next list, and write the dispatch of `contact_correct` over it.
@compute @workgroup_size(1)
fn contact_args() {
    let count = atomicLoad(&contact_list[LIST_COUNTER]);
    atomicStore(&contact_list[LIST_LEN], count);
    atomicStore(&contact_list[LIST_COUNTER], 0u);
    write_dispatch(DISPATCH_CONTACT, count);
}
