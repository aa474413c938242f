// common.wgsl: what every kernel shares. The host builds each module as
//   prelude + common.wgsl + materials.wgsl + atomics_native.wgsl | atomics_cas.wgsl
//   | nodes_plain.wgsl + <stage>.wgsl
// (gpu::kernels::module_source) so the node buffer (binding 4) and its accessors `add_node`
// (atomics files only), `load_node`, `store_node` come from the node-access file.
//
// Every struct below mirrors one `#[repr(C)]` Rust struct in src/model/mod.rs
// (Tables mirrors `TablesGpu` in src/gpu/buffers.rs) field for field; the
// functions mirror src/physics/shape.rs and src/cpu/grid.rs operation for operation,
// in f32, so that both paths round alike.

// The constants shared with Rust (WORKGROUP_SIZE, MAX_FIELDS, TAG_*, the node
// quantities Q_*, KIND_*, LAW_*, BC_*, the codes SHAPE_*, NORMALS_* and PASS_*
// of the pipeline constants below, NO_FAULT, TALLY_*, FTALLY_*, LIST_*) are not
// declared in any file here: the host generates them from the Rust ones
// (src/gpu/prelude.rs) and puts them before this file.
//
// Status buffer slot 0: the lowest index of a faulty particle, or NO_FAULT.
//
// Tally buffer (u32 words, gpu::buffers::TALLY_WORDS): contact nodes,
// no-normal nodes, low-mass nodes, the largest penetration as f32 bits (kept
// with atomicMax on the bits, which orders like the value for f32 >= 0), the
// rigid reaction force per field group as f32 bits (x, y), then the interface
// fallback nodes, interface thin nodes, largest area scale, and the nodes
// whose fields overflowed their slots. The friction work and the interface
// energy are f32 sums of their own (`ftally`, binding 8, in the atomics file).
//
// Node list buffer (binding 7, in the node-access file; gpu::buffers::LIST_*,
// REGION_*): [LIST_COUNTER] the append counter of `contact_nodes`, [LIST_LEN]
// the length of the last list built, the box of nodes the scatters touched
// since the last reset (REGION_TOUCHED: i0, i1, j0, j1, half-open, grown by
// `note_touched`), the box the node kernels sweep (REGION_SWEPT, frozen from
// it by `region_args`), then the contact list's node indices from LIST_NODES,
// the slot tags with SPARSE (`tag_word`), and the particle bins (regression.wgsl).

// Options fixed per pipeline (PipelineCompilationOptions::constants), so a
// kernel is built for exactly the scene's options.
override SHAPE: u32 = SHAPE_LINEAR;  // SHAPE_LINEAR or SHAPE_UGIMP
// Stencil nodes per direction, from SHAPE (never set by the host): a constant
// loop bound the driver can unroll.
override STENCIL_N: u32 = select(2u, 3u, SHAPE == SHAPE_UGIMP);
override N_SLOTS: u32 = 1u;          // field slots per node (model::Params::n_slots)
override N_GROUPS: u32 = 1u;         // rows of the law table (model::Params::n_groups)
override SPARSE: bool = false;       // slots tagged with their fields (model::Params::sparse)
override NODE_STRIDE: u32 = NODE_STRIDE_SINGLE; // or NODE_STRIDE_CONTACT
override SCATTER_VOL: bool = false;  // p2g: scatter VOL (model::ContactScatter)
override SCATTER_GRAD: bool = false; // p2g: scatter GX, GY
override SCATTER_CVEC: bool = false; // p2g: scatter CX, CY
override FORCES: bool = false;       // p2g: scatter internal forces (USL)
override POSITION_VECTOR: bool = false; // contact vector: x (true) or x - x0
override NORMALS: u32 = NORMALS_AVGGRAD; // contact normals, NORMALS_*
override RIGID_GEOMETRY: bool = false; // contact: rigid partners' normals and gaps from their exact shapes (geometry.wgsl)
override RIGID_PARTICLE_GAP: bool = false; // contact: gaps to rigid surfaces from the particles (regression.wgsl)
override REGRESSION: bool = false;   // contact: deformable partners' normals and gaps from the particles (regression.wgsl)
override DCHECK: bool = false;       // contact gap check
override COMPACT: bool = false;      // contact_correct: one thread per listed node (indirect dispatch)
override MAX_GROUPS: u32 = 65535u;   // contact_args: workgroups per dispatch dimension
override FRACTION: f32 = 1.0;        // update_stress: fraction of dt
override PLASTIC: bool = false;      // p2g (with FORCES), grid_forces, update_stress: mean dilatation of plastic particles (cells, binding 11)
override REGION: bool = false;       // node kernels: over the swept box (indirect dispatch), not the whole grid
override RESET: bool = false;        // region_args: for reset_grid (and empty the touched box)

// model::Particle (80 bytes).
struct Particle {
    u: vec2<f32>,         // displacement from x0: the position is x0 + u
    v: vec2<f32>,
    x0: vec2<f32>,
    half: vec2<f32>,
    disp_grad: vec4<f32>, // H = F - I: Hxx, Hxy, Hyx, Hyy
    stress: vec4<f32>,    // xx, yy, xy, zz
    mass: f32,
    vol0: f32,
    material: u32,
    field: u32,
}

// model::MaterialGpu (32 bytes).
struct Material {
    lambda: f32,
    mu: f32,
    kind: u32,
    field: u32,
    yield_stress: f32, // KIND_PLASTIC: sigma_y = yield_stress (1 + hard_k ep)^hard_n
    hard_k: f32,
    hard_n: f32,
    _pad: f32,
}

// model::Params (112 bytes, scalars only).
struct Params {
    origin_x: f32,
    origin_y: f32,
    cell_x: f32,
    cell_y: f32,
    nodes_x: u32,
    nodes_y: u32,
    cells_x: u32,
    cells_y: u32,
    n_particles: u32,
    n_nodes: u32,
    n_slots: u32,
    node_stride: u32,
    bc_left: u32,
    bc_right: u32,
    bc_bottom: u32,
    bc_top: u32,
    thickness: f32,
    flip: f32,
    mass_floor: f32,
    vmin_volume: f32,
    rigid_bias: f32,
    contact_position: f32,
    volume_floor: f32,
    dcheck: u32,
    n_groups: u32,
    sparse: u32,
    _pad0: u32,
    _pad1: u32,
}

// model::StepParams (272 bytes).
struct StepParams {
    time: f32,
    dt: f32,
    gravity_x: f32,
    gravity_y: f32,
    field_velocity: array<vec4<f32>, MAX_FIELDS>,  // per group: (vx, vy, 1 if rigid, 0)
    field_shift: array<vec4<f32>, MAX_FIELDS>,     // per rigid group: displacement since t = 0 (dx, dy, 0, 0)
}

// model::PairLaw (48 bytes): the contact law of one ordered group pair (a, b).
// Rust's `_pad: [f32; 3]` is three scalars here: an array<f32, 3> would need a
// 16-byte stride in a uniform, and a vec3 would move to offset 48.
struct PairLaw {
    law: u32,
    friction: f32,        // dynamic Coulomb coefficient
    static_friction: f32,
    specified: u32,       // 1: use `normal` instead of the normal method
    normal: vec2<f32>,    // from field a into field b
    dt: f32,              // interface stiffnesses (stress per length; -1 perfect, 0 free):
    dn_tension: f32,      //   tangential, normal in tension, normal in compression
    dn_compression: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

// gpu::buffers::TablesGpu (3584 bytes): material table and the contact law of
// each ordered group pair, law(a, b) = laws[a N_GROUPS + b].
struct Tables {
    materials: array<Material, MAX_MATERIALS>,
    laws: array<PairLaw, MAX_FIELDS * MAX_FIELDS>,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> step_params: StepParams;
@group(0) @binding(2) var<uniform> tables: Tables;
@group(0) @binding(3) var<storage, read_write> particles: array<Particle>;
// @group(0) @binding(4): nodes, in the atomics file.
@group(0) @binding(5) var<storage, read_write> status: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> tally: array<atomic<u32>>;
// @group(0) @binding(7): the node list buffer, in the node-access file (plain
// where the module never adds, so the gathers read the tags without atomics).
// @group(0) @binding(8): ftally, in the atomics file.
// @group(0) @binding(9): the rigid surfaces, in geometry.wgsl (contact module only).
// @group(0) @binding(10): the plastic states, in stress.wgsl.
// @group(0) @binding(11): the mean-dilatation cell sums (model::cell), in the node-access file.

// The contact pass now running (PASS_*), copied in before each
// `contact_correct` dispatch (gpu::buffers::GpuBuffers::set_contact_pass):
// a uniform rather than a pipeline constant, so the three passes share one
// pipeline (gpu::buffers::CONTACT_PASS_BYTES).
struct ContactPassNow {
    number: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}
@group(0) @binding(12) var<uniform> contact_pass: ContactPassNow;

// The indirect dispatch arguments (DISPATCH_*: x, y, z, pad each), bound
// (group 1) only to `contact_args` and `region_args`: a buffer may not be
// written as storage in the dispatch that reads it as INDIRECT.
@group(1) @binding(0) var<storage, read_write> dispatch_args: array<u32>;

// The dispatch of `threads` threads in WORKGROUP_SIZE-wide workgroups at word
// `at` of dispatch_args, folded into rows of MAX_GROUPS as
// gpu::kernels::dispatch_size does.
fn write_dispatch(at: u32, threads: u32) {
    let groups = (threads + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE;
    var x = groups;
    var y = 1u;
    if groups > MAX_GROUPS {
        x = MAX_GROUPS;
        y = (groups + MAX_GROUPS - 1u) / MAX_GROUPS;
    }
    dispatch_args[at] = x;
    dispatch_args[at + 1u] = y;
    dispatch_args[at + 2u] = 1u;
}

// A box of nodes (i0, i1, j0, j1), half-open, kept at word `at` of the node
// list buffer (REGION_TOUCHED or REGION_SWEPT).
fn load_box(at: u32) -> vec4<u32> {
    return vec4<u32>(load_list(at), load_list(at + 1u), load_list(at + 2u), load_list(at + 3u));
}

fn store_box(at: u32, b: vec4<u32>) {
    store_list(at, b.x);
    store_list(at + 1u, b.y);
    store_list(at + 2u, b.z);
    store_list(at + 3u, b.w);
}

fn box_is_empty(b: vec4<u32>) -> bool {
    return b.y <= b.x || b.w <= b.z;
}

// What thread k of a node kernel works on, in units of `per` consecutive
// values a node (its words, its slots, or 1: the node): k itself over the
// whole grid, or with REGION the k-th of the swept box, row by row.
struct Swept {
    index: u32,
    ok: bool,
}

fn node_sweep(k: u32, per: u32) -> Swept {
    if !REGION {
        return Swept(k, k < params.n_nodes * per);
    }
    let b = load_box(REGION_SWEPT);
    if box_is_empty(b) {
        return Swept(0u, false);
    }
    let row = (b.y - b.x) * per;
    let r = k / row;
    return Swept(((b.z + r) * params.nodes_x + b.x) * per + (k - r * row), r < b.w - b.z);
}

// The flat thread index of a 1D or 2D dispatch of WORKGROUP_SIZE-wide workgroups (the host
// folds dispatches over 65535 workgroups into rows).
fn thread_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WORKGROUP_SIZE;
}

// First quantity of (node, slot) in the node-major buffer.
fn node_offset(node: u32, slot: u32) -> u32 {
    return (node * N_SLOTS + slot) * NODE_STRIDE;
}

// The law of group pair (a, b).
fn law(a: u32, b: u32) -> PairLaw {
    return tables.laws[a * N_GROUPS + b];
}

// model::particle_group: the group of a particle's field (its material's
// with SPARSE, where every field holds one material; else its field).
fn particle_group(p: Particle) -> u32 {
    if SPARSE {
        return tables.materials[p.material].field;
    }
    return p.field;
}

// model::slot_tag, tag_group, tag_field (0: an empty slot).
fn slot_tag(field: u32, group: u32) -> u32 {
    return ((TAG_FIELD_END - field) << TAG_GROUP_BITS) | group;
}

fn tag_group(t: u32) -> u32 {
    return t & ((1u << TAG_GROUP_BITS) - 1u);
}

fn tag_field(t: u32) -> u32 {
    return TAG_FIELD_END - (t >> TAG_GROUP_BITS);
}

// What `field_slot` returns for a field without a slot at the node (overflow).
const NO_SLOT: u32 = 0xffffffffu;

// Word of node n's tag of slot s (s = N_SLOTS: its overflow flag) in the node
// list buffer: after the contact list (gpu::buffers::tags_start).
fn tag_word(n: u32, s: u32) -> u32 {
    return LIST_NODES + params.n_nodes + n * (N_SLOTS + 1u) + s;
}

// Words of the tags (none without SPARSE), before the particle bins.
fn tag_words() -> u32 {
    return select(0u, params.n_nodes * (N_SLOTS + 1u), SPARSE);
}

// model::NodeSlots::slot: the slot of `field` (of `group`) at node n, or
// NO_SLOT where the node overflowed without it.
fn field_slot(n: u32, field: u32, group: u32) -> u32 {
    if !SPARSE {
        return field;
    }
    let t = slot_tag(field, group);
    for (var s = 0u; s < N_SLOTS; s++) {
        if load_list(tag_word(n, s)) == t {
            return s;
        }
    }
    return NO_SLOT;
}

// model::NodeSlots::group: the group of slot s at node n; 0 for an empty
// slot, which has no mass (`slot_rigid` takes it as deformable).
fn slot_group(n: u32, s: u32) -> u32 {
    if !SPARSE {
        return s;
    }
    return tag_group(load_list(tag_word(n, s)));
}

// model::NodeSlots::field (an empty slot: TAG_FIELD_END).
fn slot_field(n: u32, s: u32) -> u32 {
    if !SPARSE {
        return s;
    }
    return tag_field(load_list(tag_word(n, s)));
}

// Whether slot s of node n holds a rigid group (an empty slot does not).
fn slot_rigid(n: u32, s: u32) -> bool {
    if !SPARSE {
        return step_params.field_velocity[s].z != 0.0;
    }
    let t = load_list(tag_word(n, s));
    return t != 0u && step_params.field_velocity[tag_group(t)].z != 0.0;
}

// Finite without relying on NaN/Inf comparisons surviving the driver.
fn is_finite_f32(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

// Add to an f32 kept as bits in the u32 tally buffer (portable, no float atomics).
fn tally_add_f32(idx: u32, v: f32) {
    var old = atomicLoad(&tally[idx]);
    loop {
        let new_bits = bitcast<u32>(bitcast<f32>(old) + v);
        let r = atomicCompareExchangeWeak(&tally[idx], old, new_bits);
        if r.exchanged {
            break;
        }
        old = r.old_value;
    }
}

// physics::shape::Stencil: STENCIL_N × STENCIL_N nodes from grid index `base`
// (ghost layer included), 1D weights and derivatives per direction.
struct Stencil {
    base: vec2<u32>,
    ok: bool,
    w: array<vec3<f32>, 2>,
    dw: array<vec3<f32>, 2>,
}

// physics::shape::ugimp_centre: (weight, derivative per cell) of the node
// nearest the particle, xi cells away (|xi| <= 1/2), for a particle half-width of
// lam cells and inv_lam = 1/lam. Both pieces computed, one selected.
fn ugimp_centre(xi: f32, lam: f32, inv_lam: f32) -> vec2<f32> {
    let t = abs(xi);
    let sg = select(1.0, -1.0, xi < 0.0);
    let inner = vec2<f32>(1.0 - (xi * xi + lam * lam) * (inv_lam * 0.5), -xi * inv_lam);
    let mid = vec2<f32>(1.0 - t, -sg);
    return select(mid, inner, t < lam);
}

// physics::shape::ugimp_side: the same for a neighbour, 1/2 <= |xi| <= 3/2.
fn ugimp_side(xi: f32, lam: f32, inv_lam: f32) -> vec2<f32> {
    let t = abs(xi);
    let sg = select(1.0, -1.0, xi < 0.0);
    let d = max(1.0 + lam - t, 0.0);
    let mid = vec2<f32>(1.0 - t, -sg);
    let outer = vec2<f32>(d * d * (inv_lam * 0.25), -sg * d * (inv_lam * 0.5));
    return select(outer, mid, t <= 1.0 - lam);
}

// physics::shape::stencil; `ok` is false when the particle is outside the region
// the ghost layer covers.
fn stencil(p: Particle) -> Stencil {
    var st: Stencil;
    st.ok = true;
    let origin = vec2<f32>(params.origin_x, params.origin_y);
    let h = vec2<f32>(params.cell_x, params.cell_y);
    let cells = vec2<f32>(f32(params.cells_x), f32(params.cells_y));
    let x = position(p);
    for (var k = 0u; k < 2u; k++) {
        let inv_h = 1.0 / h[k];
        let xi = (x[k] - origin[k]) * inv_h;
        if !(xi >= -0.5 && xi < cells[k] + 0.5) {
            st.ok = false;
            return st;
        }
        if SHAPE == SHAPE_LINEAR {
            let i = floor(xi);
            let fr = xi - i;
            // +1: node index 0 is the ghost node left of the origin.
            st.base[k] = u32(i32(i) + 1);
            st.w[k] = vec3<f32>(1.0 - fr, fr, 0.0);
            st.dw[k] = vec3<f32>(-inv_h, inv_h, 0.0);
        } else {
            // The nearest node is i + 1; the particle is within half a cell of it.
            let i = floor(xi + 0.5) - 1.0;
            st.base[k] = u32(i32(i) + 1);
            let lam = p.half[k] * inv_h;
            let inv_lam = 1.0 / lam;
            let r = xi - (i + 1.0);
            let w0 = ugimp_side(r + 1.0, lam, inv_lam);
            let w1 = ugimp_centre(r, lam, inv_lam);
            let w2 = ugimp_side(r - 1.0, lam, inv_lam);
            st.w[k] = vec3<f32>(w0.x, w1.x, w2.x);
            st.dw[k] = vec3<f32>(w0.y, w1.y, w2.y) * inv_h;
        }
    }
    return st;
}

// Linear node index of stencil entry (a, b).
fn stencil_node(st: Stencil, a: u32, b: u32) -> u32 {
    return (st.base.y + b) * params.nodes_x + st.base.x + a;
}

// (S, dS/dx, dS/dy) of stencil entry (a, b), as Stencil::for_each.
fn stencil_weight(st: Stencil, a: u32, b: u32) -> vec3<f32> {
    return vec3<f32>(st.w[0][a] * st.w[1][b], st.dw[0][a] * st.w[1][b], st.w[0][a] * st.dw[1][b]);
}

fn bc_hold(bc: u32, normal_is_x: bool) -> vec2<bool> {
    if bc == BC_FIXED {
        return vec2<bool>(true, true);
    }
    if bc == BC_SLIP {
        return vec2<bool>(normal_is_x, !normal_is_x);
    }
    return vec2<bool>(false, false);
}

// cpu::grid::bc_mask: (x held, y held) at a node.
fn bc_mask(node_index: u32) -> vec2<bool> {
    let nx = params.nodes_x;
    let i = i32(node_index % nx) - 1;
    let j = i32(node_index / nx) - 1;
    var hx = false;
    var hy = false;
    if i <= 0 {
        let h = bc_hold(params.bc_left, true);
        hx = hx || h.x;
        hy = hy || h.y;
    }
    if i >= i32(params.cells_x) {
        let h = bc_hold(params.bc_right, true);
        hx = hx || h.x;
        hy = hy || h.y;
    }
    if j <= 0 {
        let h = bc_hold(params.bc_bottom, false);
        hx = hx || h.x;
        hy = hy || h.y;
    }
    if j >= i32(params.cells_y) {
        let h = bc_hold(params.bc_top, false);
        hx = hx || h.x;
        hy = hy || h.y;
    }
    return vec2<bool>(hx, hy);
}

// cpu::grid::node_velocity: velocity of one (field, node) from its mass and
// momentum with the boundary conditions applied; zero without mass.
fn node_velocity(m: f32, px: f32, py: f32, node_index: u32) -> vec2<f32> {
    if !(m > params.mass_floor) {
        return vec2<f32>(0.0, 0.0);
    }
    let h = bc_mask(node_index);
    return vec2<f32>(select(px / m, 0.0, h.x), select(py / m, 0.0, h.y));
}

// cpu::g2p::particle_ok: inside the grid, finite, not inverted, and moving at
// most a cell (`reach`) per step of `dt` in each direction.
fn particle_ok(p: Particle, lo: vec2<f32>, hi: vec2<f32>, dt: f32, reach: vec2<f32>) -> bool {
    let j = jacobian(p.disp_grad);
    let x = position(p);
    let inside = x.x >= lo.x && x.x <= hi.x && x.y >= lo.y && x.y <= hi.y;
    let slow = abs(p.v.x * dt) <= reach.x && abs(p.v.y * dt) <= reach.y;
    let finite = is_finite_f32(p.v.x) && is_finite_f32(p.v.y) && is_finite_f32(p.stress.x) && is_finite_f32(p.stress.y)
        && is_finite_f32(p.stress.z) && is_finite_f32(p.stress.w);
    return inside && slow && finite && j > 0.0;
}

// J - 1 = det(I + H) - 1, exact in the small terms (src/physics/materials.rs).
fn jacobian_minus_one(h: vec4<f32>) -> f32 {
    return (h.x + h.w) + (h.x * h.w - h.y * h.z);
}

fn jacobian(h: vec4<f32>) -> f32 {
    return 1.0 + jacobian_minus_one(h);
}

// Current position x0 + u (model::Particle::position).
fn position(p: Particle) -> vec2<f32> {
    return vec2<f32>(p.x0.x + p.u.x, p.x0.y + p.u.y);
}

// L = sum of v_i (x) grad N_i over the particle's field, (Lxx, Lxy, Lyx, Lyy)
// (cpu::stress::velocity_gradient); nodes where the field has no slot add nothing.
fn velocity_gradient(st: Stencil, field: u32, group: u32) -> vec4<f32> {
    var l = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    for (var b = 0u; b < STENCIL_N; b++) {
        for (var a = 0u; a < STENCIL_N; a++) {
            let n = stencil_node(st, a, b);
            let s = field_slot(n, field, group);
            if s == NO_SLOT {
                continue;
            }
            let wg = stencil_weight(st, a, b);
            let o = node_offset(n, s);
            let v = node_velocity(load_node(o + Q_MASS), load_node(o + Q_PX), load_node(o + Q_PY), n);
            l.x += v.x * wg.y;
            l.y += v.x * wg.z;
            l.z += v.y * wg.y;
            l.w += v.y * wg.z;
        }
    }
    return l;
}

// Word of the (cell, group) sums of particle p in the cell buffer; cells are
// numbered by their lower-left node (physics::shape::GridFrame::cell).
fn cell_offset(p: Particle) -> u32 {
    let origin = vec2<f32>(params.origin_x, params.origin_y);
    let h = vec2<f32>(params.cell_x, params.cell_y);
    let x = position(p);
    let i = u32(i32(floor((x.x - origin.x) * (1.0 / h.x))) + 1);
    let j = u32(i32(floor((x.y - origin.y) * (1.0 / h.y))) + 1);
    return ((j * params.nodes_x + i) * N_GROUPS + particle_group(p)) * CELL_STRIDE;
}

// A cell's volume-weighted mean, `own` where the cell has none (cpu::stress::cell_mean).
fn cell_mean(sum: f32, vol: f32, own: f32) -> f32 {
    if vol > 0.0 {
        return sum / vol;
    }
    return own;
}
